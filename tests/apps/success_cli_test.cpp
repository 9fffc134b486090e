// The success paths of `fizzy simulate` on every shipped example, `fizzy validate` (all four
// studies) and `fizzy singularity`, through the real binary at small sizes: exit 0, the
// promised files, and JSON that agrees with them.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "tests/cli_runner.hpp"

#ifndef FIZZY_SOURCE_DIR
#error "FIZZY_SOURCE_DIR (the source tree, for examples/) must be defined by the build"
#endif

using fizzy::test::CliScratch;
using fizzy::test::count_lines;
using fizzy::test::slurp;
namespace fs = std::filesystem;

TEST_CASE("simulate: every examples/*.json runs and writes one row per output step", "[cli]") {
  CliScratch s("examples");
  int seen = 0;
  for (const auto& e : fs::directory_iterator(fs::path(FIZZY_SOURCE_DIR) / "examples")) {
    if (e.path().extension() != ".json") continue;
    ++seen;
    INFO(e.path());
    const nlohmann::json c = nlohmann::json::parse(slurp(e.path()));
    const fs::path csv = s.path(e.path().stem().string() + ".csv");
    const auto r = s.fizzy("simulate --case '" + e.path().string() + "' --output '" + csv.string() + "'");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const std::string text = slurp(csv);
    CHECK(text.rfind("t,x,y,", 0) == 0);
    const long rows = std::lround(c.at("duration").get<double>() / c.at("dt_out").get<double>()) + 1;
    CHECK(count_lines(text) == rows + 1);  // header + rows
  }
  CHECK(seen >= 2);
}

namespace {
nlohmann::json validate_ok(const CliScratch& s, const std::string& args) {
  const auto r = s.fizzy("validate " + args + " --out '" + s.dir.string() + "' --json");
  INFO(args << "\n" << r.err);
  REQUIRE(r.status == 0);
  return nlohmann::json::parse(r.out);
}
}  // namespace

TEST_CASE("validate: sweep, trajectories and sensitivity write what they print", "[cli]") {
  CliScratch s("validate_ok");
  auto run = [&](const std::string& args) { return validate_ok(s, args); };
  const auto sweep = run("sweep --duration 0.2");
  REQUIRE(sweep.is_array());
  CHECK_FALSE(sweep.empty());
  CHECK(nlohmann::json::parse(slurp(s.path("sweep.json"))) == sweep);
  CHECK(count_lines(slurp(s.path("sweep.csv"))) == static_cast<int>(sweep.size()) + 1);

  const auto traj = run("trajectories --duration 0.3");
  CHECK(nlohmann::json::parse(slurp(s.path("trajectories.json"))) == traj);
  CHECK(fs::file_size(s.path("trajectories.csv")) > 0);
  CHECK(fs::file_size(s.path("convergence.csv")) > 0);

  const auto sens = run("sensitivity --trials 10 --threads 2");
  CHECK(nlohmann::json::parse(slurp(s.path("sensitivity.json"))) == sens);
  CHECK(sens.at("rows").size() == 20);  // 4 tau_max x (4 speeds + the ideal source)
}

TEST_CASE("validate sensitivity --contact: recorded, every cell the evaluate row of its motor, a bad value refused",
          "[cli][hybrid]") {
  CliScratch s("validate_sens_contact");
  // The ideal torque source of the study: `original` with no no_load_speed (an explicit
  // design without a preset is an ideal source).
  s.write("ideal.json", R"({"R": 0.1, "m_s": 0.15, "m_a": 0.027, "m_b": 0.15, "a": 0.0136, "r": 0.0316,
                            "b": 0.0248, "tau_max": 0.2})");
  auto row_of = [](const nlohmann::json& j, double tau, const nlohmann::json& w0) {
    for (const auto& r : j.at("rows")) {
      if (r.at("tau_max").get<double>() == tau && r.at("no_load_speed") == w0) return r;
    }
    FAIL("no row tau_max " << tau << ", no_load_speed " << w0);
    return nlohmann::json();
  };
  nlohmann::json by_model[2];
  for (int k = 0; k < 2; ++k) {
    const std::string contact = k == 0 ? "rolling" : "hybrid";
    INFO(contact);
    const auto j = validate_ok(s, "sensitivity --trials 10 --seed 3 --threads 2 --contact " + contact);
    CHECK(nlohmann::json::parse(slurp(s.path("sensitivity.json"))) == j);
    CHECK(j.at("contact") == contact);
    REQUIRE(j.at("rows").size() == 20);
    // A DC-motor cell (the preset's own motor) and the ideal source's cell, each the row
    // `fizzy evaluate` gives under the same contact model (docs/validation.md §6 reproduces
    // the cells so).
    const std::string eval = "evaluate --controller vmc --trials 10 --seed 3 --threads 1 --json --contact " + contact;
    const auto dc = s.fizzy(eval + " --design original");
    const auto ideal = s.fizzy(eval + " --design '" + s.path("ideal.json").string() + "'");
    INFO(dc.err << ideal.err);
    REQUIRE(dc.status == 0);
    REQUIRE(ideal.status == 0);
    const std::pair<nlohmann::json, nlohmann::json> cells[] = {
        {row_of(j, 0.2, 20.0), nlohmann::json::parse(dc.out)},
        {row_of(j, 0.2, "ideal"), nlohmann::json::parse(ideal.out)}};
    for (const auto& [cell, ev] : cells) {
      for (const char* key : {"trials", "success_rate", "median_time_s", "p05_time_s", "p95_time_s", "mean_time_s",
                              "mean_return", "lift_off_rate", "friction_rate"}) {
        INFO(key);
        CHECK(cell.at(key) == ev.at(key));
      }
      CHECK(cell.contains("modes") == (contact == "hybrid"));
      if (contact == "hybrid") CHECK(cell.at("modes") == ev.at("modes"));
    }
    by_model[k] = j;
  }
  // Without the flag: the task's default, hybrid.
  CHECK(validate_ok(s, "sensitivity --trials 10 --seed 3 --threads 2") == by_model[1]);
  CHECK(by_model[0].at("rows") != by_model[1].at("rows"));
  // A bad value: one line naming it, exit 2, nothing written.
  fs::create_directories(s.path("bad"));
  const auto bad = s.fizzy("validate sensitivity --trials 10 --contact sticky --out '" + s.path("bad").string() + "'");
  CHECK(bad.status == 2);
  CHECK(count_lines(bad.err) == 1);
  CHECK(bad.err.find("'sticky'") != std::string::npos);
  CHECK(fs::is_empty(s.path("bad")));
}

// 40 MuJoCo goal trials at the smallest size the flags allow: ~25 s on the loaded 2 cores.
TEST_CASE("validate stats: both backends, paired comparison, written as printed", "[cli][slow]") {
  CliScratch s("validate_stats_ok");
  const auto stats = validate_ok(s, "stats --trials 10 --bootstrap 100 --threads 2");
  CHECK(nlohmann::json::parse(slurp(s.path("stats.json"))) == stats);
  for (const char* d : {"original", "optimized"}) {
    const auto& c = stats.at("designs").at(d).at("comparison");
    CHECK(c.at("mcnemar_p").get<double>() >= 0.0);
    CHECK(c.at("mcnemar_p").get<double>() <= 1.0);
  }
}

TEST_CASE("singularity: one table row, one CSV and one JSON run per design and setting", "[cli]") {
  CliScratch s("singularity_ok");
  const auto r = s.fizzy("singularity --trials 3 --seed 2 --threads 2 --out '" + s.dir.string() + "' --json");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const std::string out = r.out;
  const auto j = nlohmann::json::parse(out.substr(out.find('{')));
  CHECK(j == nlohmann::json::parse(slurp(s.path("singularity.json"))));
  for (const char* d : {"original", "optimized"}) {
    INFO(d);
    CHECK(j.at(d).at("runs").size() == 2);  // VMC with and without stiffening
    for (const char* k : {"_plain", "_stiffen"}) {
      const std::string csv = slurp(s.path(std::string("trials_") + d + k + ".csv"));
      CHECK(count_lines(csv) == 3 + 1);
    }
  }
  CHECK(j.at("trials") == 3);
}
