// Full-state trajectories recorded through the evaluation harness's observer: the same
// start and ticks as the harness's own path record, results unchanged by recording, and
// rows independent of the thread count.
#include <catch2/catch.hpp>

#include <sstream>

#include "controllers/trajectories.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/hybrid_ball.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;

namespace {
struct Run {
  std::vector<TrialResult> results;
  std::string csv;
};
Run run(const Model& model, const std::vector<TrialSpec>& trials, int threads, bool record_paths) {
  EvaluationOptions eo;
  eo.threads = threads;
  eo.record_paths = record_paths;
  TrajectoryRecorder rec(model, eo.task, trials);
  eo.on_tick = rec.observer();
  const ControllerFactory vmc = [] { return std::make_unique<VmcController>(VmcOptions{}); };
  Run r;
  r.results = run_trials(model, vmc, analytic_simulator(rollout_integrator()), trials, eo);
  std::ostringstream o;
  write_trajectories_csv(o, model, r.results, rec, eo.task.control_dt);
  r.csv = o.str();
  // The recorder's states are the harness's own path, from the start on.
  for (std::size_t i = 0; record_paths && i < trials.size(); ++i) {
    const auto& path = r.results[i].path;
    REQUIRE(rec.states(i).size() == path.size());
    REQUIRE(rec.commands(i).size() + 1 == path.size());
    for (std::size_t k = 0; k < path.size(); ++k) {
      CHECK(rec.states(i)[k].head<2>() == path[k]);
      CHECK(std::abs(rec.states(i)[k].segment<4>(kQw).norm() - 1.0) < fizzy::test::kQuatNorm);
    }
  }
  return r;
}
}  // namespace

TEST_CASE("trajectories: recorded states are the harness's path; thread count and recording change nothing", "[trajectories]") {
  const Model model(preset_design("original"));
  const auto trials = fixed_goal_trials(4, 2, 3, 1.5);
  const Run one = run(model, trials, 1, true);
  const Run two = run(model, trials, 2, false);
  CHECK(one.csv == two.csv);
  for (std::size_t i = 0; i < trials.size(); ++i) {
    CHECK(one.results[i].time == two.results[i].time);
    CHECK(one.results[i].success == two.results[i].success);
  }
  // Header and one row per recorded state (tests/viewer parses the rows and checks their energy).
  std::istringstream in(one.csv);
  std::string line;
  std::getline(in, line);
  CHECK(line.rfind("trial,goal,success,target_x,target_y,tick,t,x,y,qw,", 0) == 0);
  long rows = 0;
  while (std::getline(in, line)) ++rows;
  long expected = 0;
  for (const auto& r : one.results) expected += static_cast<long>(r.path.size());
  CHECK(rows == expected);
}

namespace {
std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  return f;
}
}  // namespace

TEST_CASE("trajectories under the hybrid model: mode columns are the simulator's own, contact columns its modes'",
          "[trajectories][hybrid]") {
  // `optimized` (heavy block): VMC there leaves rolling in most trials; on `original` it
  // rolls throughout once RK4 no longer chatters in sliding (docs/dynamics.md §12.2).
  const Model model(preset_design("optimized"));
  const double R = model.design().R;
  const auto trials = fixed_goal_trials(7, 2, 3, 2.0);
  IntegratorOptions io = rollout_integrator();
  io.contact = ContactModel::kHybrid;
  auto record = [&](int threads, std::vector<TrialResult>* results) {
    EvaluationOptions eo;
    eo.threads = threads;
    TrajectoryRecorder rec(model, eo.task, trials, ContactModel::kHybrid);
    eo.on_tick = rec.observer();
    const ControllerFactory vmc = [] { return std::make_unique<VmcController>(VmcOptions{}); };
    *results = run_trials(model, vmc, analytic_simulator(io), trials, eo);
    std::ostringstream o;
    write_trajectories_csv(o, model, *results, rec, eo.task.control_dt);
    return o.str();
  };
  std::vector<TrialResult> results, results2;
  const std::string csv = record(1, &results);
  CHECK(record(2, &results2) == csv);  // thread count changes nothing

  // An independent run of trial 0..n-1: the task and the hybrid simulator stepped by hand.
  std::vector<std::vector<CentreMotion>> direct(trials.size());
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const TaskOptions topt;
    TaskStart start = sample_task_start(model, topt, trials[i].seed);
    GoalTask task(model, topt, make_analytic_simulator(model, io));
    task.reset(start.x0, *trials[i].target);
    VmcController vmc(VmcOptions{});
    vmc.reset();
    while (!task.done()) {
      task.step(vmc.command(task));
      direct[i].push_back(task.simulator().centre_motion());
    }
  }

  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  const auto header = fields_of(line);
  REQUIRE(header.size() == 27);
  CHECK(std::vector<std::string>(header.end() - 5, header.end()) ==
        std::vector<std::string>{"mode", "z", "vx", "vy", "vz"});
  long rows = 0, rolling = 0, sliding = 0, flight = 0;
  double u_before = 0.0;  // the command the row's mode was resolved with
  while (std::getline(in, line)) {
    const auto f = fields_of(line);
    REQUIRE(f.size() == 27);
    ++rows;
    const std::size_t trial = std::stoul(f[0]), tick = std::stoul(f[5]);
    const std::string& mode = f[22];
    const double z = std::stod(f[23]), N = std::stod(f[20]);
    StateVector x;
    for (int j = 0; j < 11; ++j) x[j] = std::stod(f[7 + j]);
    if (tick == 0) {
      u_before = 0.0;
      CHECK(mode == "rolling");  // the touchdown start
    } else {
      REQUIRE(tick - 1 < direct[trial].size());
      const CentreMotion& c = direct[trial][tick - 1];
      INFO("trial " << trial << " tick " << tick);
      CHECK(mode == to_string(c.mode));
      CHECK(std::abs(z - c.z) <= fizzy::test::kCsvRoundTripRel * R);
      for (int j = 0; j < 3; ++j) CHECK(std::abs(std::stod(f[24 + j]) - c.v[j]) <= fizzy::test::kCsvRoundTripRel * std::max(1.0, std::abs(c.v[j])));
    }
    if (mode == "rolling") {
      ++rolling;
      CHECK(std::abs(z - R) <= 1e-12);
      // On rolling rows the hybrid energy and force are the reduced model's.
      const double e = energy(model, x);
      CHECK(std::abs(std::stod(f[19]) - e) <= fizzy::test::kCsvRecomputedRel * std::max(1.0, std::abs(e)));
      CHECK(std::abs(N - contact_force(model, x, u_before).normal) <= fizzy::test::kCsvRecomputedRel * std::max(1.0, std::abs(N)));
    } else if (mode == "sliding") {
      ++sliding;
      CHECK(std::abs(z - R) <= 1e-12);
      CHECK(N >= 0.0);
      CHECK(std::stod(f[21]) == 1.0);  // Coulomb: |F_t| = mu N while sliding
    } else {
      ++flight;
      CHECK(mode == "flight");
      CHECK(z >= R - 1e-9);
      CHECK(N == 0.0);
      CHECK(f[21] == "inf");
    }
    u_before = std::stod(f[18]);
  }
  long expected = 0;
  for (const auto& d : direct) expected += 1 + static_cast<long>(d.size());
  CHECK(rows == expected);
  INFO("rolling " << rolling << ", sliding " << sliding << ", flight " << flight);
  CHECK(rolling > 0);
  CHECK(sliding + flight > 0);  // VMC on original leaves rolling (docs/dynamics.md §12.3)
}
