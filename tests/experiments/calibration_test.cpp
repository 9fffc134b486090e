// The calibration of the unpublished constants (experiments/calibration.hpp): the objective
// is the same bits for any thread count; it is exactly zero at a constant set whose own
// rows are the targets, and the fit finds that set again from the SPEC's; a stopped and
// resumed run ends with the uninterrupted run's result; the residual scales; the
// `--constants` presets and the `fizzy calibrate` contract (exit 2, one line, nothing
// written).
#include "experiments/calibration.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <sstream>

#include "common/error.hpp"
#include "common/io.hpp"
#include "tests/cli_runner.hpp"
#include "tests/scratch.hpp"

namespace fizzy::experiments {
namespace {

namespace fs = std::filesystem;

// Every file under dir with its text (a run folder before and after a refused command).
std::map<std::string, std::string> folder_text(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    out[fs::relative(e.path(), dir).string()] = e.is_regular_file() ? test::slurp(e.path()) : "(folder)";
  }
  return out;
}

// A small run: few trials, a short search, 3-point profiles.
CalibrationOptions tiny(const fs::path& dir) {
  CalibrationOptions o;
  o.dir = dir;
  o.trials = 16;
  o.population = 4;
  o.generations = 3;
  o.profile_points = 3;
  o.free = {true, false, true, false, false};  // tau_max and K
  o.threads = 2;
  o.plot = false;
  return o;
}

// The text of a CSV without its last column (wall time, which differs between sessions).
std::string without_last_column(const std::string& csv) {
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

TEST_CASE("calibration objective: the same bits for any thread count, F = sum of r^2", "[calibration]") {
  test::ScratchDir scratch("calib_threads");
  CalibrationOptions o = tiny(scratch.dir);
  o.trials = 24;
  ModelConstants other;
  other.tau_max = 0.07;
  other.K = 12.0;
  other.carrot = 2.0;
  const std::vector<ModelConstants> cands = {ModelConstants{}, other};
  o.threads = 1;
  const auto a = evaluate_constants(cands, 5, o);
  o.threads = 2;
  const auto b = evaluate_constants(cands, 5, o);
  o.threads = 3;
  const auto c = evaluate_constants(cands, 5, o);
  REQUIRE(a.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(a[k].objective == b[k].objective);
    CHECK(a[k].objective == c[k].objective);
    CHECK(a[k].residuals == b[k].residuals);
    double f = 0.0;
    for (double r : a[k].residuals) f += r * r;
    CHECK(a[k].objective == f);
  }
  // A batch of one scores as it does inside a batch (the trial set is common).
  CHECK(evaluate_constants({other}, 5, o).at(0).objective == a[1].objective);
  // The two sets do differ (the objective sees the constants).
  CHECK(a[0].objective != a[1].objective);
}

TEST_CASE("calibration rows: quantiles and their order-statistic errors, residual scales", "[calibration]") {
  std::vector<double> t;
  std::vector<char> s;
  for (int i = 1; i <= 100; ++i) {
    t.push_back(i <= 60 ? 0.1 * i : 20.0);
    s.push_back(i <= 60);
  }
  const CalibrationRow r = calibration_row(t, s);
  CHECK(r.successes == 60);
  CHECK(r.success_rate == Approx(0.6));
  CHECK(r.median == Approx(0.5 * (5.0 + 5.1)));
  // h = sqrt(0.25 / 100) = 0.05: (x(0.55) - x(0.45)) / 2 by numpy's interpolation.
  CHECK(r.se_median == Approx(0.5 * (5.545 - 4.555)));
  // The 95 % quantile sits on the 20 s cap, and so do its neighbours: no spread.
  CHECK(r.p95 == 20.0);
  CHECK(r.se_p95 == 0.0);
  // Residuals against a target of the same size: pooled binomial SE, quantile SE with floor.
  const paper::TableIRow target{0.5, 6.0, 0.5, 20.0};
  const auto res = row_residuals(r, target, 100, 0.05);
  const double pbar = 0.55;
  CHECK(res[0] == Approx(0.1 / std::sqrt(pbar * (1 - pbar) * 0.02)));
  CHECK(res[1] == Approx((r.median - 6.0) / std::sqrt(2 * r.se_median * r.se_median + 0.0025)));
  CHECK(res[3] == 0.0);
}

TEST_CASE("calibration censored residuals: the share arrived by each paper quantile, no cliff at the cap",
          "[calibration]") {
  // 100 trials: 60 arrive at 0.2 i s (i = 1..60), 40 fail at the 20 s limit.
  std::vector<double> t;
  std::vector<char> s;
  for (int i = 1; i <= 100; ++i) {
    t.push_back(i <= 60 ? 0.2 * i : 20.0);
    s.push_back(i <= 60);
  }
  // Quantiles in the gaps between arrival times (so F̂ is the same at q ± 0.05): F̂(10.1) =
  // 50/100, F̂(1.1) = 5/100; the p95 at the cap is dropped. Every residual is exactly zero.
  const paper::TableIRow exact{0.6, 10.1, 1.1, 20.0};
  for (double r : censored_residuals(t, s, exact, 100, 0.05)) CHECK(r == 0.0);
  // The median at 6.1 s: 30 of 100 arrived by then, r = (0.3 − 0.5) / sqrt(0.25 (2/100)).
  const paper::TableIRow early{0.6, 6.1, 1.1, 12.1};
  const auto r = censored_residuals(t, s, early, 100, 0.05);
  CHECK(r[1] == Approx(-0.2 / std::sqrt(0.25 * 0.02)));
  // p95 below the cap is kept: 60 of 100 by 12.1 s against 95 %.
  CHECK(r[3] == Approx((0.6 - 0.95) / std::sqrt(0.95 * 0.05 * 0.02)));
  // On a rounding boundary (q = 10.0, an arrival time), F̂ is averaged at q ± 0.05.
  const auto on = censored_residuals(t, s, paper::TableIRow{0.6, 10.0, 1.1, 20.0}, 100, 0.05);
  CHECK(on[1] == Approx((0.495 - 0.5) / std::sqrt(0.25 * 0.02)));
  // No cliff: the last arrival (12.0 s) turned into a failure moves r_p only, by one trial,
  // and the quantile residuals below it not at all.
  std::vector<double> t2 = t;
  std::vector<char> s2 = s;
  t2[59] = 20.0;
  s2[59] = 0;
  const auto r2 = censored_residuals(t2, s2, exact, 100, 0.05);
  CHECK(r2[0] < 0.0);
  CHECK(r2[0] > -0.3);
  CHECK(r2[1] == 0.0);
  CHECK(r2[2] == 0.0);
  CHECK(r2[3] == 0.0);
}

TEST_CASE("calibration: zero residual at the set whose rows are the targets, and the fit recovers it",
          "[calibration]") {
  test::ScratchDir scratch("calib_recover");
  CalibrationOptions o = tiny(scratch.dir / "run");
  // The search machinery is what is tested; its budget (40 trials, 14 generations) was sized
  // under the rolling model, where tau_max is recovered within 15 % (under hybrid this budget
  // finds F < 1 at tau_max 0.054: less determined there at 40 trials).
  o.contact = ContactModel::kRolling;
  o.trials = 40;
  o.population = 6;
  o.generations = 14;
  o.sigma0 = 0.25;
  o.free = {true, false, false, false, false};
  ModelConstants truth;
  truth.tau_max = 0.08;
  o.free = {true, false, true, false, false};
  truth.K = 12.0;
  const CalibrationPoint measured = evaluate_constants({truth}, calibration_trial_seed(o.seed), o).at(0);
  auto as_target = [](const CalibrationRow& r) {
    return paper::TableIRow{r.success_rate, r.median, r.p05, r.p95};
  };
  o.target_original = as_target(measured.original);
  o.target_optimized = as_target(measured.optimized);
  o.target_trials = o.trials;
  // Same trials, same constants: every residual is exactly zero.
  const CalibrationPoint again = evaluate_constants({truth}, calibration_trial_seed(o.seed), o).at(0);
  for (double r : again.residuals) CHECK(r == 0.0);
  CHECK(again.objective == 0.0);
  // The SPEC set (tau_max 0.2, K 30), where the search starts, is far off ...
  const double f_spec = evaluate_constants({ModelConstants{}}, calibration_trial_seed(o.seed), o).at(0).objective;
  CHECK(f_spec > 10.0);
  // ... and the fit comes back to the truth.
  std::ostringstream log;
  const CalibrationResult r = run_calibration(o, log);
  REQUIRE(r.finished);
  CHECK(r.best.objective < 1.0);
  CHECK(r.best.constants.tau_max == Approx(truth.tau_max).epsilon(0.15));
  CHECK(r.best.constants.K == Approx(truth.K).epsilon(0.5));
  // The held constants stay at the start.
  CHECK(r.best.constants.no_load_speed == ModelConstants{}.no_load_speed);
  CHECK(r.best.constants.epsilon == ModelConstants{}.epsilon);
  // Profiles of the two fitted constants, each through the fit.
  REQUIRE(r.profiles.size() == 2);
  CHECK(r.profiles[0].lo <= r.best.constants.tau_max);
  CHECK(r.profiles[0].hi >= r.best.constants.tau_max);
  CHECK(fs::exists(o.dir / "calibration.json"));
  CHECK(fs::exists(o.dir / "convergence.csv"));
  CHECK(fs::exists(o.dir / "profile.csv"));
  // Under the censored residual the truth scores near zero (its own sample's quantiles are
  // matched up to a trial of rank and the rounding average) and the SPEC set far from it.
  CalibrationOptions c = o;
  c.residual = "censored";
  const CalibrationPoint at_truth = evaluate_constants({truth}, calibration_trial_seed(c.seed), c).at(0);
  for (double res : at_truth.residuals) CHECK(std::abs(res) < 0.5);
  CHECK(evaluate_constants({ModelConstants{}}, calibration_trial_seed(c.seed), c).at(0).objective > 10.0);
}

TEST_CASE("calibration --residual censored is recorded, resumed, and absent from quantile runs", "[calibration]") {
  test::ScratchDir scratch("calib_censored");
  std::ostringstream log;
  CalibrationOptions a = tiny(scratch.dir / "a");
  a.residual = "censored";
  a.stop_after = 1;
  CHECK_FALSE(run_calibration(a, log).finished);
  CHECK(read_json_file(a.dir / "checkpoint.json").at("settings").at("residual") == "censored");
  CalibrationOptions b = calibration_options_from_checkpoint(a.dir);
  CHECK(b.residual == "censored");
  b.plot = false;
  REQUIRE(run_calibration(b, log).finished);
  // The default run's settings keep the record of runs written before the option.
  CalibrationOptions q = tiny(scratch.dir / "q");
  q.stop_after = 1;
  CHECK_FALSE(run_calibration(q, log).finished);
  CHECK_FALSE(read_json_file(q.dir / "checkpoint.json").at("settings").contains("residual"));
  CHECK(calibration_options_from_checkpoint(q.dir).residual == "quantile");
  // A resume under the other residual is refused, naming it.
  CalibrationOptions x = calibration_options_from_checkpoint(q.dir);
  x.residual = "censored";
  CHECK_THROWS_WITH(run_calibration(x, log), Catch::Contains("residual"));
  CalibrationOptions bad = tiny(scratch.dir / "bad");
  bad.residual = "median";
  std::string why;
  CHECK_FALSE(bad.IsValid(&why));
  CHECK(why.find("residual") != std::string::npos);
}

TEST_CASE("calibration: a stopped and resumed run ends with the uninterrupted result", "[calibration]") {
  test::ScratchDir scratch("calib_resume");
  std::ostringstream log;
  const CalibrationOptions a = tiny(scratch.dir / "a");
  const CalibrationResult whole = run_calibration(a, log);
  REQUIRE(whole.finished);

  CalibrationOptions b = tiny(scratch.dir / "b");
  for (int stop : {2, 2}) {  // stop in the search, then in the profiles
    b.stop_after = stop;
    CHECK_FALSE(run_calibration(b, log).finished);
    b = calibration_options_from_checkpoint(b.dir);
    b.threads = 1;  // the thread count may change on resume
    b.plot = false;
  }
  const CalibrationResult resumed = run_calibration(b, log);
  REQUIRE(resumed.finished);
  auto strip = [](nlohmann::json j) {
    j.erase("wall_s");
    return j;
  };
  CHECK(strip(read_json_file(a.dir / "calibration.json")) == strip(read_json_file(b.dir / "calibration.json")));
  CHECK(without_last_column(test::slurp(a.dir / "convergence.csv")) ==
        without_last_column(test::slurp(b.dir / "convergence.csv")));
  CHECK(test::slurp(a.dir / "profile.csv") == test::slurp(b.dir / "profile.csv"));
  // A resume with another setting is refused, naming it.
  CalibrationOptions c = calibration_options_from_checkpoint(b.dir);
  c.plot = false;
  c.trials = 17;
  CHECK_THROWS_WITH(run_calibration(c, log), Catch::Contains("trials 17 (checkpoint: 16)"));
  // A new run onto a folder holding one is refused.
  CalibrationOptions d = tiny(a.dir);
  CHECK_THROWS_AS(run_calibration(d, log), InputError);
}

// Records of a checkpoint as the hand-written writers wrote them (this session's binary
// before the field lists: `fizzy calibrate --trials 20 --population 4 --generations 3
// --profile-points 3 --stop-after 4`, the first history row and profile, the best point, the
// settings), byte for byte. The field lists read them and write the same bytes.
TEST_CASE("calibration records written before the field lists load and write back the same bytes",
          "[calibration]") {
  const std::string history =
      R"({"best":12.510531042010005,"best_so_far":12.510531042010005,"constants":{"K":46.94710282287283,)"
      R"("carrot":0.5953325005137321,"epsilon":0.5501715399457312,"no_load_speed":6.325383234036676,)"
      R"("tau_max":0.6379312585159146},"evaluations":4,"generation":1,"mean":46996.80525176679,)"
      R"("sigma":0.18163271223689312,"wall_s":0.326536727})";
  const std::string profile =
      R"({"constant":"tau_max","hi":0.7855165240719066,"index":0,"lo":0.6207002854312507,)"
      R"("objectives":[30.97775597773778,12.510531042010005,16.812511586949178],"open_high":false,)"
      R"("open_low":false,"values":[0.31972300269995535,0.6379312585159146,1.272840199657474]})";
  const std::string best =
      R"({"constants":{"K":46.94710282287283,"carrot":0.5953325005137321,"epsilon":0.5501715399457312,)"
      R"("no_load_speed":6.325383234036676,"tau_max":0.6379312585159146},"objective":12.510531042010005,)"
      R"("optimized":{"median_time_s":5.592304386505175,"p05_time_s":1.7340654750079632,)"
      R"("p95_time_s":11.684712422639112,"se_median_s":0.7795553023011035,"se_p05_s":1.0324496019181955,)"
      R"("se_p95_s":4.4079613481599065,"success_rate":0.95,"successes":19,"trials":20},)"
      R"("original":{"median_time_s":20.0,"p05_time_s":4.389177623066004,"p95_time_s":20.0,)"
      R"("se_median_s":0.47834896820124406,"se_p05_s":3.216384193667108,"se_p95_s":0.0,"success_rate":0.45,)"
      R"("successes":9,"trials":20},"residuals":[-0.08806318298990816,0.0,0.9416897426383867,0.0,)"
      R"(-1.1696040313695115,3.0032783334607918,0.6015329681308019,0.930859869283365]})";
  const std::string settings =
      R"({"free":{"K":true,"carrot":true,"epsilon":true,"no_load_speed":true,"tau_max":true},)"
      R"("lower":{"K":1.0,"carrot":0.1,"epsilon":0.01,"no_load_speed":2.0,"tau_max":0.02},"population":4,)"
      R"("profile_halfwidth":0.15,"profile_points":3,"proxy":{"name":"vmc_proxy","rk4_step_s":0.01,)"
      R"("time_limit_s":20.0,"trials":20,"vmc":{"K":30.0,"carrot":1.0,"epsilon":0.5,"stiffen":true}},)"
      R"("quantile_floor_s":0.05,"seed":1,"sigma0":0.2,"start":{"K":30.0,"carrot":1.0,"epsilon":0.5,)"
      R"("no_load_speed":20.0,"tau_max":0.2},"target_optimized":{"median_time_s":3.2,"p05_time_s":1.1,)"
      R"("p95_time_s":7.5,"success_rate":0.994},"target_original":{"median_time_s":20.0,"p05_time_s":1.3,)"
      R"("p95_time_s":20.0,"success_rate":0.46},"target_trials":500,"trials":20,"upper":{"K":1000.0,)"
      R"("carrot":5.0,"epsilon":0.99,"no_load_speed":200.0,"tau_max":2.0}})";
  auto round_trip = [](auto record, const std::string& text) {
    json_fields::fields_from_json(nlohmann::json::parse(text), "record", record, json_fields::Missing::kRefuse);
    return json_fields::fields_to_json(record).dump();
  };
  CHECK(round_trip(ConvergenceRow{}, history) == history);
  CHECK(round_trip(ConstantProfile{}, profile) == profile);
  CHECK(round_trip(CalibrationPoint{}, best) == best);
  ConstantProfile p;
  json_fields::fields_from_json(nlohmann::json::parse(profile), "profile", p, json_fields::Missing::kRefuse);
  CHECK((p.index == 0 && p.values.size() == 3 && p.objectives[1] == 12.510531042010005 && !p.open_low));

  // The settings through the resume path (calibration_options_from_checkpoint).
  test::ScratchDir scratch("calib_fixture");
  const nlohmann::json ck = {{"format", "fizzy-calibration"}, {"version", 1},
                             {"settings", nlohmann::json::parse(settings)}, {"generations", 3},
                             {"state", nlohmann::json::object()}, {"history", nlohmann::json::array()},
                             {"profiles", nlohmann::json::array()}, {"optimizer", nlohmann::json::object()}};
  write_json_atomic(scratch.dir / "checkpoint.json", ck);
  const CalibrationOptions o = calibration_options_from_checkpoint(scratch.dir);
  CHECK((o.trials == 20 && o.population == 4 && o.generations == 3 && o.target_optimized.success_rate == 0.994));
  CHECK(o.contact == ContactModel::kRolling);  // names no model: written before the flag, rolling
  CHECK(calibration_settings_json(o).dump() == settings);
  // A malformed contact model: refused naming file and record, as every resuming command
  // words it, when the options are read and when the run itself resumes.
  {
    nlohmann::json bad = ck;
    bad["settings"]["contact"] = "soft";
    write_json_atomic(scratch.dir / "checkpoint.json", bad);
    const std::string want = resume_record_where(scratch.dir / "checkpoint.json", "settings") +
                             ": \"contact\" must be \"rolling\" or \"hybrid\" (absent: rolling), not \"soft\"";
    CHECK_THROWS_WITH(calibration_options_from_checkpoint(scratch.dir), want);
    CalibrationOptions x = o;
    std::ostringstream log;
    CHECK_THROWS_WITH(run_calibration(x, log), want);
    write_json_atomic(scratch.dir / "checkpoint.json", ck);
  }

  // Whole records only, and a constant is named by its name.
  auto message = [&](const std::string& key, const nlohmann::json& value, bool erase = false) {
    nlohmann::json j = nlohmann::json::parse(profile);
    if (erase) j.erase(key); else j[key] = value;
    try {
      ConstantProfile q;
      json_fields::fields_from_json(j, "profiles", q, json_fields::Missing::kRefuse);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(message("values", nullptr, true) == "missing field 'profiles.values'");
  CHECK(message("constant", "mass") == "'profiles.constant' must be one of tau_max, no_load_speed, K, epsilon, carrot");
  CHECK(message("objectives", {1.0, "x"}) == "'profiles.objectives[1]' must be a number");
  CHECK(message("extra", 1).rfind("unknown field 'profiles.extra'", 0) == 0);
}

TEST_CASE("calibration --contact reaches the simulator; rolling keeps the published rows", "[calibration]") {
  test::ScratchDir scratch("calib_contact_rows");
  // The SPEC set on the fit's trial set (seed 1: trial seed 5135510087813718029), 500 trials
  // per body under rolling: docs/calibration.md's "SPEC" row of the seed-1 fit, measured before
  // the task's default became hybrid (57.8 %, 15.91 s [2.21, 20.00]; 86.6 %, 5.03 s [1.44, 20.00]).
  CalibrationOptions o = tiny(scratch.dir);
  o.trials = 500;
  o.contact = ContactModel::kRolling;
  REQUIRE(calibration_trial_seed(1) == 5135510087813718029ULL);
  const CalibrationPoint rolling = evaluate_constants({ModelConstants{}}, calibration_trial_seed(1), o).at(0);
  CHECK(rolling.original.successes == 289);
  CHECK(rolling.original.median == Approx(15.91).margin(0.005));
  CHECK(rolling.original.p05 == Approx(2.21).margin(0.005));
  CHECK(rolling.optimized.successes == 433);
  CHECK(rolling.optimized.median == Approx(5.03).margin(0.005));
  CHECK(rolling.optimized.p05 == Approx(1.44).margin(0.005));
  // The same trials under hybrid (the default) are other trajectories: other rows.
  o.contact = ContactModel::kHybrid;
  const CalibrationPoint hybrid = evaluate_constants({ModelConstants{}}, calibration_trial_seed(1), o).at(0);
  CHECK(CalibrationOptions{}.contact == kTaskContactModel);
  CHECK(hybrid.original.median != rolling.original.median);
  CHECK(hybrid.optimized.median != rolling.optimized.median);
  CHECK(hybrid.objective != rolling.objective);
}

TEST_CASE("calibration --contact is recorded; a file without it resumes as rolling; another model is refused",
          "[calibration]") {
  test::ScratchDir scratch("calib_contact");
  std::ostringstream log;
  // A hybrid run names its model (in the settings and in the proxy's record) ...
  CalibrationOptions h = tiny(scratch.dir / "h");
  h.contact = ContactModel::kHybrid;
  h.stop_after = 1;
  CHECK_FALSE(run_calibration(h, log).finished);
  const nlohmann::json hs = read_json_file(h.dir / "checkpoint.json").at("settings");
  CHECK(hs.at("contact") == "hybrid");
  CHECK(hs.at("proxy").at("contact") == "hybrid");
  CHECK(calibration_options_from_checkpoint(h.dir).contact == ContactModel::kHybrid);
  // ... a rolling run writes the record of the runs from before the flag (no "contact"),
  // which reads as rolling.
  CalibrationOptions r = tiny(scratch.dir / "r");
  r.contact = ContactModel::kRolling;
  r.stop_after = 1;
  CHECK_FALSE(run_calibration(r, log).finished);
  const nlohmann::json rs = read_json_file(r.dir / "checkpoint.json").at("settings");
  CHECK_FALSE(rs.contains("contact"));
  CHECK_FALSE(rs.at("proxy").contains("contact"));
  CalibrationOptions back = calibration_options_from_checkpoint(r.dir);
  CHECK(back.contact == ContactModel::kRolling);
  // Resumed under its own model it ends as the uninterrupted rolling run.
  back.plot = false;
  REQUIRE(run_calibration(back, log).finished);
  CalibrationOptions whole = tiny(scratch.dir / "whole");
  whole.contact = ContactModel::kRolling;
  REQUIRE(run_calibration(whole, log).finished);
  nlohmann::json a = read_json_file(back.dir / "calibration.json"), b = read_json_file(whole.dir / "calibration.json");
  CHECK(a.at("contact") == "rolling");
  a.erase("wall_s");
  b.erase("wall_s");
  CHECK(a == b);
  // A resume under the other model: one line naming both, nothing written.
  for (const auto& [dir, asked] : {std::pair{h.dir, ContactModel::kRolling}, std::pair{r.dir, ContactModel::kHybrid}}) {
    const auto before = folder_text(dir);
    CalibrationOptions x = calibration_options_from_checkpoint(dir);
    x.contact = asked;
    const std::string want = "--contact " + to_string(asked) + ": the run in '" + dir.string() +
                             "' is under --contact " + to_string(asked == ContactModel::kRolling
                                                                     ? ContactModel::kHybrid
                                                                     : ContactModel::kRolling);
    CHECK_THROWS_WITH(run_calibration(x, log), Catch::StartsWith(want));
    CHECK(folder_text(dir) == before);
  }
}

TEST_CASE("calibration options: the validity rules name the field", "[calibration]") {
  CalibrationOptions o;
  o.dir = "x";
  std::string why;
  CHECK(o.IsValid(&why));
  CalibrationOptions bad = o;
  bad.lower.tau_max = 3.0;
  CHECK_FALSE(bad.IsValid(&why));
  CHECK(why == "lower.tau_max must be < upper.tau_max");
  bad = o;
  bad.start.K = 5000.0;
  CHECK_FALSE(bad.IsValid(&why));
  CHECK(why.find("start.K") != std::string::npos);
  bad = o;
  bad.free = {false, false, false, false, false};
  CHECK_FALSE(bad.IsValid(&why));
  bad = o;
  bad.profile_points = 4;
  CHECK_FALSE(bad.IsValid(&why));
  bad = o;
  bad.upper.epsilon = 1.5;
  CHECK_FALSE(bad.IsValid(&why));
  // The unit map is log scale for tau_max and linear for epsilon, and inverts.
  CHECK(to_unit(o, 0, std::sqrt(o.lower.tau_max * o.upper.tau_max)) == Approx(0.5));
  CHECK(to_unit(o, 3, 0.5 * (o.lower.epsilon + o.upper.epsilon)) == Approx(0.5));
  CHECK(from_unit(o, 2, to_unit(o, 2, 37.0)) == Approx(37.0));
}

TEST_CASE("fizzy calibrate: bad input exits 2 with one line and writes nothing; a tiny run completes",
          "[calibration][cli]") {
  test::CliScratch s("calib_cli");
  const std::string out = s.path("run").string();
  for (const std::string& bad : std::vector<std::string>{"--out " + out + " --start nope", "--out " + out + " --bounds tau_max=2:0.1",
        "--out " + out + " --bounds tau=0.1:2", "--out " + out + " --bounds tau_max=a:b",
        "--out " + out + " --trials 5", "--out " + out + " --generations 0", "--out " + out + " --fix nope",
        "--out " + out + " --profile-points 4", "--out " + out + " --threads -1", "--out " + out + " --contact soft",
        "", "--resume " + out,
        "--out " + out + " --resume " + out}) {
    INFO(bad);
    const test::CliRun r = s.fizzy("calibrate " + bad);
    CHECK(r.status == 2);
    CHECK(test::count_lines(r.err) == 1);
    CHECK_FALSE(fs::exists(out));
  }
  const test::CliRun r = s.fizzy("calibrate --out " + out +
                                 " --trials 10 --population 3 --generations 2 --profile-points 3 --fix no_load_speed "
                                 "--fix epsilon --fix carrot --fix K --threads 2 --no-plot --json");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json j = nlohmann::json::parse(r.out);
  CHECK(j.at("constants").at("K") == 30.0);
  CHECK(j.at("profiles").size() == 1);
  CHECK(fs::exists(s.path("run/calibration.json")));
  // The fit is a --constants file for every command.
  const test::CliRun e =
      s.fizzy("evaluate --controller vmc --design original --trials 4 --constants " + out + "/calibration.json --json");
  CHECK(e.status == 0);
  // An unknown --constants name is bad input on every command that takes it: exit 2, one
  // line, nothing written.
  const std::string junk = s.path("junk").string();
  for (const std::string& bad : std::vector<std::string>{
           "evaluate --trials 4 --constants nope", "optimize --out " + junk + " --constants nope",
           "train --algorithm ppo --env fizzy --steps 1000 --out " + junk + " --constants nope",
           "reproduce --out " + junk + " --constants nope",
           "simulate --case " + s.write("case.json", R"({"design": {"preset": "original"}, "state": {"position": [0, 0], "quaternion": [1, 0, 0, 0], "motor_angle": 0, "angular_velocity": [0, 0, 0], "motor_rate": 0}, "duration": 0.1, "dt_out": 0.05})").string() +
               " --output " + junk + " --constants nope"}) {
    INFO(bad);
    const test::CliRun refused = s.fizzy(bad);
    CHECK(refused.status == 2);
    CHECK(test::count_lines(refused.err) == 1);
    CHECK_FALSE(fs::exists(junk));
  }
  // --resume refuses a changed setting flag.
  const test::CliRun again = s.fizzy("calibrate --resume " + out + " --trials 12");
  CHECK(again.status == 2);
  CHECK(test::count_lines(again.err) == 1);

  // --contact: --help names the default; the run above (no flag) ran under it.
  const test::CliRun help = s.fizzy("calibrate --help");
  CHECK(help.out.find("--contact TEXT=hybrid") != std::string::npos);
  CHECK(j.at("contact") == "hybrid");
  CHECK(j.at("settings").at("contact") == "hybrid");
  // A rolling run stopped after one generation: a resume with another --contact exits 2 with
  // one line naming both and writes nothing; without --contact it continues under rolling.
  const std::string roll = s.path("roll").string();
  const std::string tiny_run = " --trials 10 --population 3 --generations 2 --profile-points 3 --fix no_load_speed "
                               "--fix epsilon --fix carrot --fix K --threads 1 --no-plot --json";
  REQUIRE(s.fizzy("calibrate --out " + roll + " --contact rolling --stop-after 1" + tiny_run).status == 0);
  const auto before = folder_text(roll);
  const test::CliRun mismatch = s.fizzy("calibrate --resume " + roll + " --contact hybrid");
  CHECK(mismatch.status == 2);
  CHECK(test::count_lines(mismatch.err) == 1);
  CHECK(mismatch.err.find("--contact hybrid: the run in '" + roll + "' is under --contact rolling") !=
        std::string::npos);
  CHECK(folder_text(roll) == before);
  const test::CliRun resumed = s.fizzy("calibrate --resume " + roll + " --threads 2 --no-plot --json");
  INFO(resumed.err);
  REQUIRE(resumed.status == 0);
  const nlohmann::json rj = nlohmann::json::parse(resumed.out);
  CHECK(rj.at("contact") == "rolling");
  CHECK_FALSE(rj.at("settings").contains("contact"));
  CHECK(rj.at("fit") != j.at("fit"));  // the same flags under hybrid fitted other rows
  // The flag agreeing with the run is accepted (the run is finished: nothing left to do).
  CHECK(s.fizzy("calibrate --resume " + roll + " --contact rolling --no-plot").status == 0);
}

}  // namespace
}  // namespace fizzy::experiments
