// Full-state trajectories recorded through the evaluation harness's observer: the same
// start and ticks as the harness's own path record, results unchanged by recording, and
// rows independent of the thread count.
#include <catch2/catch.hpp>

#include <sstream>

#include "controllers/trajectories.hpp"
#include "controllers/vmc.hpp"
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
