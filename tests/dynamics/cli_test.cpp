// `fizzy simulate` and `fizzy bench` through the real binary (SPEC §7): exit status 0 / 2,
// one line on stderr naming the field, and no CSV written on bad input.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include "tests/cli_runner.hpp"
#include "tests/dynamics/bad_cases.hpp"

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
  const Run r = s.fizzy("simulate --case '" + c.string() + "' --output '" + csv.string() + "'");
  INFO(r.err);
  REQUIRE(r.status == 0);
  REQUIRE(r.err.empty());
  const std::string text = slurp(csv);
  REQUIRE(text.rfind("t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,energy,normal_force,friction_ratio\n", 0) == 0);
  REQUIRE(count_lines(text) == 1 + 5);  // header + t = 0, 0.25, ..., 1
  // Without --output the CSV goes to standard output.
  const Run r2 = s.fizzy("simulate --case '" + c.string() + "' --rtol 1e-9 --atol 1e-11");
  REQUIRE(r2.status == 0);
  REQUIRE(count_lines(r2.out) == 6);
}

TEST_CASE("fizzy simulate warns on stderr when the ball lifts off", "[cli]") {
  Scratch s;
  nlohmann::json j = valid_case_json();
  j["design"] = {{"R", 0.1}, {"m_s", 0.05}, {"m_a", 0.01}, {"m_b", 0.3}, {"a", 0.0},
                 {"r", 0.05}, {"b", 0.02}, {"tau_max", 0.2}};  // ideal source
  j["torque_profile"] = {{0.0, 1.0}};
  j["duration"] = 2.0;
  const fs::path c = s.write("case.json", j.dump());
  const Run r = s.fizzy("simulate --case '" + c.string() + "' --output '" + s.path("o.csv").string() + "'");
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
