// `fizzy simulate` and `fizzy bench` through the real binary (SPEC §7): exit status 0 / 2,
// one line on stderr naming the field, and no CSV written on bad input.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "tests/cli_runner.hpp"
#include "tests/dynamics/bad_cases.hpp"
#include "tests/tolerances.hpp"

namespace fs = std::filesystem;
using namespace fizzy::test;

namespace {
using Run = CliRun;
// Scratch folder and runner shared by every CLI test (tests/cli_runner.hpp).
struct Scratch : CliScratch {
  Scratch() : CliScratch("cli_test") {}
};
}  // namespace

TEST_CASE("fizzy simulate writes the SPEC CSV", "[cli]") {
  Scratch s;
  const fs::path c = s.write("case.json", valid_case_json().dump());
  const fs::path csv = s.path("out.csv");
  // The rolling model's run is silent on a case that never leaves rolling (the hybrid
  // default prints its time per mode).
  const Run r = s.fizzy("simulate --case '" + c.string() + "' --contact rolling --output '" + csv.string() + "'");
  INFO(r.err);
  REQUIRE(r.status == 0);
  REQUIRE(r.err.empty());
  const std::string text = slurp(csv);
  REQUIRE(text.rfind("t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,energy,normal_force,friction_ratio,"
                     "mode,z,vx,vy,vz\n", 0) == 0);
  REQUIRE(count_lines(text) == 1 + 5);  // header + t = 0, 0.25, ..., 1
  // Without --output the CSV goes to standard output.
  const Run r2 = s.fizzy("simulate --case '" + c.string() + "' --rtol 1e-9 --atol 1e-11");
  REQUIRE(r2.status == 0);
  REQUIRE(count_lines(r2.out) == 6);
}

namespace {
// A simulate CSV as header names and rows of fields.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    FAIL("no column " << name);
    return -1;
  }
};
Csv read_csv(const std::string& text) {
  Csv c;
  std::istringstream in(text);
  std::string line;
  auto split = [](const std::string& l) {
    std::vector<std::string> f;
    std::stringstream ss(l);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    return f;
  };
  std::getline(in, line);
  c.header = split(line);
  while (std::getline(in, line)) c.rows.push_back(split(line));
  return c;
}
double num(const std::string& s) { return s == "inf" ? INFINITY : std::stod(s); }

// The ideal-source case of docs/validation.md §4 that lifts off under a held full command.
nlohmann::json lift_off_case() {
  nlohmann::json j = valid_case_json();
  j["design"] = {{"R", 0.1}, {"m_s", 0.05}, {"m_a", 0.01}, {"m_b", 0.3}, {"a", 0.0},
                 {"r", 0.05}, {"b", 0.02}, {"tau_max", 0.2}};
  j["torque_profile"] = {{0.0, 1.0}};
  j["duration"] = 2.0;
  j["dt_out"] = 0.01;
  return j;
}
}  // namespace

TEST_CASE("fizzy simulate --contact hybrid: a rolling run is the rolling model's run",
          "[cli][hybrid]") {
  Scratch s;
  nlohmann::json j = valid_case_json();
  j["dt_out"] = 0.05;
  const fs::path c = s.write("case.json", j.dump());
  for (const std::string method : {"adams", "rk4"}) {
    const std::string base = "simulate --case '" + c.string() + "' --method " + method;
    const Run roll = s.fizzy(base + " --contact rolling");
    const Run hyb = s.fizzy(base + " --contact hybrid");
    INFO(method << "\n" << roll.err << hyb.err);
    REQUIRE(roll.status == 0);
    REQUIRE(hyb.status == 0);
    CHECK(roll.err.empty());  // the case never leaves rolling (no monitor warning)...
    CHECK_THAT(hyb.err, Catch::Contains("sliding 0 s, flight 0 s; 0 mode changes"));
    const Csv a = read_csv(roll.out), b = read_csv(hyb.out);
    REQUIRE(a.header == b.header);
    REQUIRE(a.rows.size() == 21);
    REQUIRE(b.rows.size() == a.rows.size());
    // ...so hybrid equals it: RK4 the same arithmetic (to the CSV's 12 digits), CVODE to
    // its tolerance (the extra components change the step sequence).
    const double tol = method == "rk4" ? fizzy::test::kRoundoffRel : 1e-6;
    const double R = 0.1;  // the original preset's shell radius
    for (std::size_t i = 0; i < a.rows.size(); ++i) {
      for (std::size_t k = 0; k < a.header.size(); ++k) {
        if (a.header[k] == "mode") {
          CHECK(a.rows[i][k] == "rolling");
          CHECK(b.rows[i][k] == "rolling");
          continue;
        }
        const double x = num(a.rows[i][k]), y = num(b.rows[i][k]);
        INFO("row " << i << " column " << a.header[k]);
        CHECK(std::abs(x - y) <= tol * std::max(1.0, std::abs(x)));
      }
      CHECK(num(b.rows[i][b.col("z")]) == R);
      CHECK(num(b.rows[i][b.col("vz")]) == 0.0);
    }
  }
}

TEST_CASE("fizzy simulate --contact hybrid: the lift-off case flies", "[cli][hybrid]") {
  Scratch s;
  const fs::path c = s.write("case.json", lift_off_case().dump());
  const Run roll = s.fizzy("simulate --case '" + c.string() + "' --contact rolling");
  const Run hyb = s.fizzy("simulate --case '" + c.string() + "' --contact hybrid");
  INFO(roll.err << hyb.err);
  REQUIRE(roll.status == 0);
  REQUIRE(hyb.status == 0);
  CHECK_THAT(roll.err, Catch::Contains("lift-off"));
  CHECK_THAT(hyb.err, Catch::Contains("contact: rolling"));
  CHECK_THAT(hyb.err, !Catch::Contains("warning: lift-off"));
  const Csv roll_csv = read_csv(roll.out), b = read_csv(hyb.out);
  const int mode = b.col("mode"), z = b.col("z"), vz = b.col("vz"), N = b.col("normal_force");
  const double R = 0.1;
  int flight = 0;
  double z_max = 0.0;
  for (const auto& row : b.rows) {
    const double zi = num(row[z]);
    if (row[mode] == "flight") {
      ++flight;
      CHECK(zi >= R);
      CHECK(num(row[N]) == 0.0);  // no floor force in the air
      z_max = std::max(z_max, zi);
    } else {
      CHECK(zi == R);  // contact modes hold O at the rolling height
      CHECK(num(row[vz]) == 0.0);
      CHECK((row[mode] == "rolling" || row[mode] == "sliding"));
    }
  }
  CHECK(flight > 0);
  CHECK(z_max > R);
  // The rolling model keeps O at R throughout, in rolling mode.
  for (const auto& row : roll_csv.rows) {
    CHECK(row[roll_csv.col("mode")] == "rolling");
    CHECK(num(row[roll_csv.col("z")]) == R);
  }
}

TEST_CASE("fizzy simulate warns on stderr when the ball lifts off", "[cli]") {
  Scratch s;
  nlohmann::json j = valid_case_json();
  j["design"] = {{"R", 0.1}, {"m_s", 0.05}, {"m_a", 0.01}, {"m_b", 0.3}, {"a", 0.0},
                 {"r", 0.05}, {"b", 0.02}, {"tau_max", 0.2}};  // ideal source
  j["torque_profile"] = {{0.0, 1.0}};
  j["duration"] = 2.0;
  const fs::path c = s.write("case.json", j.dump());
  const Run r = s.fizzy("simulate --case '" + c.string() + "' --contact rolling --output '" + s.path("o.csv").string() + "'");
  REQUIRE(r.status == 0);
  REQUIRE_THAT(r.err, Catch::Contains("lift-off"));
}

TEST_CASE("fizzy simulate rejects every bad case: exit 2, one line naming the field, no CSV",
          "[cli][bad_input]") {
  Scratch s;
  const fs::path csv = s.path("out.csv");
  auto check_bad = [&](const std::string& file_text, const std::string& expect,
                       const std::string& extra = "") {
    const fs::path c = s.write("bad.json", file_text);
    fs::remove(csv);
    const Run r = s.fizzy("simulate --case '" + c.string() + "' --output '" + csv.string() + "'" + extra);
    INFO("input: " << file_text << extra << "\nstderr: " << r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_THAT(r.err, Catch::Contains(expect));
    CHECK_FALSE(fs::exists(csv));
    CHECK_FALSE(fs::exists(csv.string() + ".tmp"));
    CHECK(r.out.empty());
  };
  for (const BadCase& bad : bad_cases()) {
    const nlohmann::json j = bad.make();
    const std::string text = j.dump();
    if (text.find("null") != std::string::npos) continue;  // NaN/inf: not JSON text
    check_bad(text, bad.expect);
  }
  // What only a file can say.
  check_bad(R"({"design": {"preset": "original", "a": 1e999}})", "non-finite");
  check_bad("{ not json", "not valid JSON");
  // Bad flags.
  check_bad(valid_case_json().dump(), "rtol", " --rtol 0");
  check_bad(valid_case_json().dump(), "integration method", " --method euler");
  check_bad(valid_case_json().dump(), "rk4_step", " --method rk4 --step 1");
  check_bad(valid_case_json().dump(), "--contact: unknown contact model 'sticky'", " --contact sticky");
  check_bad(valid_case_json().dump(), "analytic backend only", " --contact hybrid --backend mujoco");
  fs::remove(csv);
  const Run missing = s.fizzy("simulate --case '" + s.path("nope.json").string() + "'");
  CHECK(missing.status == 2);
  CHECK_THAT(missing.err, Catch::Contains("nope.json"));
  const Run no_case = s.fizzy("simulate");
  CHECK(no_case.status == 2);
  CHECK_THAT(no_case.err, Catch::Contains("--case"));
}

TEST_CASE("fizzy simulate --help and fizzy bench --help", "[cli]") {
  Scratch s;
  const Run r = s.fizzy("simulate --help");
  REQUIRE(r.status == 0);
  REQUIRE_THAT(r.out, Catch::Contains("--case"));
  const Run b = s.fizzy("bench --help");
  REQUIRE(b.status == 0);
  REQUIRE_THAT(b.out, Catch::Contains("--repeats"));
  const Run bad = s.fizzy("bench --only nothing");
  REQUIRE(bad.status == 2);
  REQUIRE_THAT(bad.err, Catch::Contains("nothing"));
}

TEST_CASE("fizzy bench --json reports the dynamics section with the machine named",
          "[cli][slow]") {
  Scratch s;
  const Run r = s.fizzy("bench --json --repeats 1 --only dynamics");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  REQUIRE(j["machine"]["cpu"].is_string());
  REQUIRE(j["dynamics"]["rhs_ns_best"].get<double>() > 0.0);
  REQUIRE(j["dynamics"]["rollouts"].size() == 6);
}
