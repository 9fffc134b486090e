// common/csv.hpp: the one CSV number formatter. It replaced three (learning/train.cpp and
// experiments/codesign.cpp printed through an ostream at precision 10, experiments/
// calibration.cpp through snprintf "%.10g"); the files they wrote must keep their bytes, so
// the formatter is checked against both former forms.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include "common/csv.hpp"

using fizzy::csv_number;

namespace {
std::string former_stream(double x) {  // train.cpp / codesign.cpp before
  std::ostringstream o;
  o << std::setprecision(10) << x;
  return o.str();
}
std::string former_printf(double x) {  // calibration.cpp before
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", x);
  return b;
}
}  // namespace

TEST_CASE("csv_number: ten significant digits, shortest form, no trailing zeros", "[common]") {
  CHECK(csv_number(0.0) == "0");
  CHECK(csv_number(-0.0) == "-0");
  CHECK(csv_number(0.25) == "0.25");
  CHECK(csv_number(20.0) == "20");
  CHECK(csv_number(1e-7) == "1e-07");
  CHECK(csv_number(123456.789) == "123456.789");
  CHECK(csv_number(1.0 / 3.0) == "0.3333333333");
  CHECK(csv_number(6004736.0) == "6004736");
  CHECK(csv_number(12345678901.0) == "1.23456789e+10");
  CHECK(csv_number(-std::numeric_limits<double>::max()) == "-1.797693135e+308");
  CHECK(csv_number(std::numeric_limits<double>::denorm_min()) == "4.940656458e-324");
}

TEST_CASE("csv_number: a value that is not finite is an empty cell", "[common]") {
  CHECK(csv_number(std::numeric_limits<double>::quiet_NaN()).empty());
  CHECK(csv_number(std::numeric_limits<double>::infinity()).empty());
  CHECK(csv_number(-std::numeric_limits<double>::infinity()).empty());
}

TEST_CASE("csv_number: the same bytes as both formatters it replaced, for any finite double", "[common]") {
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> mantissa(-10.0, 10.0);
  std::uniform_int_distribution<int> exponent(-320, 308);
  std::uniform_int_distribution<std::uint64_t> bits;
  for (int i = 0; i < 20000; ++i) {
    // Decimal-looking values over the whole exponent range, and arbitrary bit patterns.
    double x = mantissa(rng) * std::pow(10.0, exponent(rng));
    if (i % 2 == 1) {
      const std::uint64_t b = bits(rng);
      std::memcpy(&x, &b, sizeof x);
    }
    if (!std::isfinite(x)) continue;
    INFO(former_printf(x));
    REQUIRE(csv_number(x) == former_printf(x));
    REQUIRE(csv_number(x) == former_stream(x));
  }
  for (double x : {1.0, 0.1, 0.5, 9.999999999, 9.9999999995, 99999.99999, 1e15, 1e16, 5e-5, 1e-4}) {
    CHECK(csv_number(x) == former_stream(x));
    CHECK(csv_number(x) == former_printf(x));
  }
}
