// common/checks.hpp: range checks that refuse NaN, and the memory check's message.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "common/checks.hpp"
#include "common/error.hpp"

using namespace fizzy;

TEST_CASE("finite range checks refuse NaN and infinities", "[common][checks]") {
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  CHECK(finite_in(0.0, 0.0, 1.0));
  CHECK(finite_in(1.0, 0.0, 1.0));
  CHECK_FALSE(finite_in(nan, 0.0, 1.0));
  CHECK_FALSE(finite_in(inf, 0.0, inf));
  CHECK_FALSE(finite_in(1.5, 0.0, 1.0));
  CHECK(finite_in_open_closed(1.0, 0.0, 1.0));
  CHECK_FALSE(finite_in_open_closed(0.0, 0.0, 1.0));
  CHECK_FALSE(finite_in_open_closed(nan, 0.0, 1.0));
}

TEST_CASE("memory_shortfall names the setting and the limit; small settings fit", "[common][checks]") {
  REQUIRE(physical_memory_bytes() > 0);
  CHECK(memory_shortfall("--buffer-size 10", 1e6).empty());
  const std::string m = memory_shortfall("--buffer-size 1e12", 1e18);
  CHECK(m.rfind("--buffer-size 1e12 needs about ", 0) == 0);
  CHECK(m.find("GiB (half of this machine's memory) a run may take") != std::string::npos);
  CHECK_THROWS_AS(check_fits_in_memory("x", 1e18), InputError);
  CHECK_NOTHROW(check_fits_in_memory("x", 1.0));
}
