// Design-search machinery on a cheap analytic objective over DesignParams: normalization,
// the clearance penalty, common random numbers per generation, convergence, and a stopped
// and resumed run that ends byte for byte like an uninterrupted one.
#include "optimize/design_search.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/random.hpp"

namespace fizzy::optimize {
namespace {

namespace fs = std::filesystem;

// Normalization is a scale and shift of numbers of order 0.01-0.5.
constexpr double kRoundTripTol = 1e-15;

// Target of the analytic objective: a feasible design (reach 0.066 m < R − clearance).
DesignParams target_params() { return {0.10, 0.05, 0.20, 0.005, 0.04, 0.02}; }

// 1 + 10 ‖u − u*‖² plus a generation offset drawn from the trial seed: the offset is common to
// all candidates of a generation (as common random numbers are), so ranking is noise-free.
struct Analytic {
  std::vector<std::uint64_t> seeds;  // seed of each call
  std::vector<DesignParams> seen;    // every design passed in
  BatchObjective fn() {
    return [this](const std::vector<Model>& c, std::uint64_t seed) {
      seeds.push_back(seed);
      const DesignParams ustar = normalize_design(target_params());
      const double offset = Rng(seed).uniform();
      std::vector<double> f;
      for (const Model& m : c) {
        const DesignParams theta = design_params(m.design());
        seen.push_back(theta);
        const DesignParams u = normalize_design(theta);
        double s = 0.0;
        for (int i = 0; i < kNumDesignParams; ++i) s += (u[i] - ustar[i]) * (u[i] - ustar[i]);
        f.push_back(1.0 + 10.0 * s + offset);
      }
      return f;
    };
  }
};

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("fizzy_design_search_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string read(const fs::path& p) { return read_text_file(p); }

// history.csv without its last column (wall time, which differs between sessions).
std::string without_wall(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

nlohmann::json without_wall(nlohmann::json ckpt) {
  ckpt["state"].erase("wall_s");
  for (auto& r : ckpt["history"]) r.erase("wall_s");
  return ckpt;
}

DesignSearchOptions small_options(const std::string& algorithm) {
  DesignSearchOptions o;
  o.algorithm = algorithm;
  o.population = 12;
  o.generations = 7;
  o.seed = 21;
  o.objective_info = {{"name", "analytic"}};
  return o;
}

TEST_CASE("the Table III box maps onto [0, 1]^6 and back", "[design_search]") {
  const DesignParams lo = normalize_design(DesignParams(kDesignLower));
  const DesignParams hi = normalize_design(DesignParams(kDesignUpper));
  const DesignParams t = target_params();
  const DesignParams back = denormalize_design(normalize_design(t));
  for (int i = 0; i < kNumDesignParams; ++i) {
    CHECK(lo[i] == Approx(0.0).margin(kRoundTripTol));
    CHECK(hi[i] == Approx(1.0).margin(kRoundTripTol));
    CHECK(back[i] == Approx(t[i]).margin(kRoundTripTol));
  }
}

TEST_CASE("clearance penalty and non-physical designs are scored without simulating", "[design_search]") {
  const Design base;
  CHECK(admissible_model(base, design_params(base), 0.013));
  // Reach sqrt(a² + (b + r)²) = sqrt(0.01² + 0.085²) = 0.0856 < 0.087: admissible ...
  CHECK(admissible_model(base, {0.1, 0.05, 0.1, 0.01, 0.045, 0.04}, 0.013));
  // ... but not with 2 mm more clearance, nor a reach of 0.09.
  CHECK_FALSE(admissible_model(base, {0.1, 0.05, 0.1, 0.01, 0.045, 0.04}, 0.015));
  CHECK_FALSE(admissible_model(base, {0.1, 0.05, 0.1, 0.0, 0.045, 0.045}, 0.013));
  CHECK_FALSE(admissible_model(base, {-0.1, 0.05, 0.1, 0.01, 0.03, 0.02}, 0.013));  // negative mass

  // A search from a corner where most samples violate the clearance: the objective sees none.
  DesignSearchOptions o = small_options("cmaes");
  o.start = {0.3, 0.1, 0.2, 0.04, 0.05, 0.05};
  o.sigma0 = 0.3;
  o.generations = 3;
  Analytic a;
  const DesignSearchResult r = run_design_search(o, a.fn(), fresh_dir("penalty"), false);
  for (const auto& theta : a.seen) CHECK(admissible_model(o.base, theta, o.clearance));
  int penalized = 0;
  for (const auto& h : r.history) penalized += h.penalized;
  CHECK(penalized > 0);
  CHECK(static_cast<long>(a.seen.size()) + penalized == r.evaluations);
}

TEST_CASE("CMA-ES design search converges on the analytic objective", "[design_search]") {
  DesignSearchOptions o = small_options("cmaes");
  o.population = 16;
  o.generations = 60;
  Analytic a;
  const DesignSearchResult r = run_design_search(o, a.fn(), fresh_dir("converge"), false);
  CHECK(r.finished);
  CHECK(r.evaluations == 16 * 60);
  const DesignParams u = normalize_design(r.final_mean);
  const DesignParams ustar = normalize_design(target_params());
  for (int i = 0; i < kNumDesignParams; ++i) CHECK(u[i] == Approx(ustar[i]).margin(1e-3));
  // Population mean per generation falls (Figure 3 shape): last below first by far.
  CHECK(r.history.back().mean < r.history.front().mean - 0.5);
}

TEST_CASE("each generation gets a fresh common trial set, or one fixed set", "[design_search]") {
  DesignSearchOptions o = small_options("cmaes");
  Analytic fresh;
  run_design_search(o, fresh.fn(), fresh_dir("crn_fresh"), false);
  CHECK(fresh.seeds.size() == 7u);  // one batch call per generation: all candidates share its set
  CHECK(std::set<std::uint64_t>(fresh.seeds.begin(), fresh.seeds.end()).size() == 7u);

  o.fixed_trials = true;
  Analytic fixed;
  run_design_search(o, fixed.fn(), fresh_dir("crn_fixed"), false);
  CHECK(std::set<std::uint64_t>(fixed.seeds.begin(), fixed.seeds.end()).size() == 1u);

  o.fixed_trials = false;
  o.seed = 22;
  Analytic other;
  run_design_search(o, other.fn(), fresh_dir("crn_other"), false);
  CHECK(other.seeds != fresh.seeds);
}

void check_resume_matches(const std::string& algorithm) {
  const DesignSearchOptions o = small_options(algorithm);
  Analytic a;
  const fs::path straight = fresh_dir(algorithm + "_straight");
  const DesignSearchResult full = run_design_search(o, a.fn(), straight, false);
  REQUIRE(full.finished);

  const fs::path resumed = fresh_dir(algorithm + "_resumed");
  DesignSearchOptions first = o;
  first.stop_after = 2;
  Analytic b;
  const DesignSearchResult part = run_design_search(first, b.fn(), resumed, false);
  CHECK_FALSE(part.finished);
  CHECK(part.generations_done == 2);
  DesignSearchOptions second = o;
  second.stop_after = 3;
  CHECK(run_design_search(second, b.fn(), resumed, true).generations_done == 5);
  const DesignSearchResult rest = run_design_search(o, b.fn(), resumed, true);
  CHECK(rest.finished);

  CHECK(read(resumed / "best_design.json") == read(straight / "best_design.json"));
  CHECK(without_wall(read(resumed / "history.csv")) == without_wall(read(straight / "history.csv")));
  CHECK(without_wall(read_json_file(resumed / "checkpoint.json")).dump() ==
        without_wall(read_json_file(straight / "checkpoint.json")).dump());
  // The resumed run evaluated exactly the designs the straight run did.
  CHECK(b.seen == a.seen);
}

TEST_CASE("a stopped CMA-ES run resumes to exactly the uninterrupted result", "[design_search]") {
  check_resume_matches("cmaes");
}

TEST_CASE("a stopped NLopt run resumes to exactly the uninterrupted result", "[design_search]") {
  check_resume_matches("GN_CRS2_LM");
  check_resume_matches("LN_BOBYQA");
}

TEST_CASE("resume rejects conflicting settings and malformed folders", "[design_search]") {
  DesignSearchOptions o = small_options("cmaes");
  o.stop_after = 1;
  Analytic a;
  const fs::path dir = fresh_dir("conflict");
  run_design_search(o, a.fn(), dir, false);
  const std::string before = read(dir / "checkpoint.json");

  DesignSearchOptions c = o;
  c.population = 13;
  CHECK_THROWS_AS(run_design_search(c, a.fn(), dir, true), InputError);
  // All differing settings in one readable line.
  c.seed = o.seed + 1;
  CHECK_THROWS_WITH(run_design_search(c, a.fn(), dir, true),
                    "--resume: settings differ from the checkpoint: population 13 (checkpoint: " +
                        std::to_string(o.population) + "); seed " + std::to_string(o.seed + 1) +
                        " (checkpoint: " + std::to_string(o.seed) + ")");
  c = o;
  c.seed = 99;
  CHECK_THROWS_AS(run_design_search(c, a.fn(), dir, true), InputError);
  c = o;
  c.objective_info = {{"name", "other"}};
  CHECK_THROWS_AS(run_design_search(c, a.fn(), dir, true), InputError);
  CHECK(read(dir / "checkpoint.json") == before);  // nothing written

  // history.csv damaged by a kill between renames (or by hand) is rebuilt from the
  // checkpoint on resume, so the finished run's file is whole.
  write_text_atomic(dir / "history.csv", "generation,evalu");
  // More generations than planned is a valid continuation.
  c = o;
  c.generations = 9;
  c.stop_after = 0;
  CHECK(run_design_search(c, a.fn(), dir, true).generations_done == 9);
  const std::string history = read(dir / "history.csv");
  CHECK(std::count(history.begin(), history.end(), '\n') == 10);  // header + 9 rows

  const fs::path empty = fresh_dir("empty");
  CHECK_THROWS_AS(run_design_search(o, a.fn(), empty, true), InputError);
  write_text_atomic(empty / "checkpoint.json", "{not json");
  CHECK_THROWS_AS(read_checkpoint(empty), InputError);
  write_text_atomic(empty / "checkpoint.json", R"({"format": "fizzy-design-search", "version": 1})");
  CHECK_THROWS_AS(read_checkpoint(empty), InputError);
  CHECK_THROWS_AS(run_design_search(o, a.fn(), empty / "missing", false), InputError);

  DesignSearchOptions bad = o;
  bad.algorithm = "simulated_annealing";
  CHECK_FALSE(bad.IsValid());
  bad = o;
  bad.population = 1;
  CHECK_FALSE(bad.IsValid());
  bad = o;
  bad.start[0] = 1.0;  // m_s above its 0.5 kg bound
  CHECK_FALSE(bad.IsValid());
}

TEST_CASE("settings as checkpoints before the field list wrote them load and write back the same bytes",
          "[design_search]") {
  // checkpoint.settings of `fizzy optimize --generations 2 --population 4 --trials 3 --seed 5`,
  // written by this session's binary before the change.
  const std::string before =
      R"({"active":true,"algorithm":"cmaes","base":{"R":0.1,"a":0.0136,"b":0.0248,"g":9.81,"m_a":0.027,"m_b":0.15,"m_s":0.15,"mu":1.0,"no_load_speed":20.0,"r":0.0316,"shell_inertia":"solid","tau_max":0.2},"clearance":0.013,"fixed_trials":false,"objective":{"name":"vmc_proxy","rk4_step_s":0.01,"time_limit_s":20.0,"trials":3,"vmc":{"K":30.0,"carrot":1.0,"epsilon":0.5,"stiffen":true}},"penalty":20.0,"population":4,"seed":5,"sigma0":0.1,"start":[0.15,0.027,0.15,0.0136,0.0316,0.0248]})";
  const nlohmann::json ckpt = {{"settings", nlohmann::json::parse(before)}, {"generations", 2}};
  const DesignSearchOptions o = options_from_checkpoint(ckpt);
  CHECK((o.algorithm == "cmaes" && o.seed == 5 && o.population == 4 && o.generations == 2));
  CHECK(o.penalty == paper::kTimeLimitS);
  CHECK(o.start == design_params(Design{}));
  CHECK(json_fields::fields_to_json(o).dump() == before);
  nlohmann::json broken = ckpt;
  broken["settings"].erase("clearance");
  CHECK_THROWS_WITH(options_from_checkpoint(broken), "missing field 'checkpoint.settings.clearance'");
  broken = ckpt;
  broken["settings"]["base"]["m_b"] = -1.0;
  CHECK_THROWS_WITH(options_from_checkpoint(broken), Catch::Contains("m_b"));
}

}  // namespace
}  // namespace fizzy::optimize
