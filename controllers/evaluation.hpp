#pragma once
// Evaluation at scale: many goal-task trials side by side on all cores, with results that
// depend only on the seeds (never on thread count) and the Table I metrics. The
// design-search proxy built on them is optimize/vmc_objective.hpp.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/controller.hpp"
#include "controllers/goal_task.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/lanes.hpp"

namespace fizzy {

// Builds the simulator backend for one model (one per worker).
using SimulatorFactory = std::function<std::unique_ptr<BallSimulator>(const Model&)>;
SimulatorFactory analytic_simulator(const IntegratorOptions& options);

// The integrator used for bulk rollouts (evaluation, design search, training): RK4 at a
// step chosen by the accuracy sweep in docs/vmc.md, under the task's contact model
// (kTaskContactModel: hybrid; IntegratorOptions{} alone is the reduced rolling model's).
IntegratorOptions rollout_integrator();
// The same without the contact monitor: the design-search proxy (optimize/vmc_objective.hpp)
// scores time to target only.
IntegratorOptions proxy_integrator();

// One trial: the seed draws the random start (and the target unless one is fixed).
struct TrialSpec {
  std::uint64_t seed = 0;
  std::optional<Vec2> target;  // fixed goal (figures); otherwise sampled from the seed
  int group = 0;               // goal index for fixed-goal figures
};
std::vector<TrialSpec> random_trials(std::uint64_t seed, int n);
// n_goals goals evenly spaced on a circle of `radius`, per_goal random starts each.
std::vector<TrialSpec> fixed_goal_trials(std::uint64_t seed, int n_goals, int per_goal,
                                         double radius);

struct TrialResult {
  bool success = false;
  double time = 0.0;            // arrival time, or the time limit on failure
  double final_distance = 0.0;
  double episode_return = 0.0;
  Vec2 target = Vec2::Zero();
  Vec2 final_position = Vec2::Zero();
  int group = 0;
  bool lift_off = false;           // the analytic contact monitor fired during the trial
  bool friction_exceeded = false;  // (hybrid contact: the trial entered flight / sliding)
  // Hybrid contact only (zero otherwise): time in each mode, impacts, Painleve met.
  double time_rolling = 0.0, time_sliding = 0.0, time_flight = 0.0;
  long impacts = 0;
  bool painleve = false;
  std::vector<Vec2> path;          // O at every tick (only when recording)
};

// Optional per-tick hook: (trial index, task after the tick, command applied).
using TickObserver = std::function<void(long, const GoalTask&, double)>;

struct EvaluationOptions {
  TaskOptions task;
  int threads = 0;            // 0: all cores
  bool record_paths = false;  // fill TrialResult::path
  // Called as trials complete (done, total), serialized; for progress output.
  std::function<void(long, long)> progress;
  TickObserver on_tick;       // must be thread-safe if threads > 1; with lanes the ticks
                              // of a worker's trials interleave (each trial's in order)
  // Trials in flight per worker, their RK4 right-hand sides in SIMD lanes
  // (controllers/lanes.hpp); 1: one trial at a time. Results are the same either way.
  int lanes = kLaneWidth;

  bool IsValid(std::string* why = nullptr) const;
};

std::vector<TrialResult> run_trials(const Model& model, const ControllerFactory& controllers,
                                    const SimulatorFactory& simulators,
                                    const std::vector<TrialSpec>& trials,
                                    const EvaluationOptions& options);

// Table I metrics. Times of failed trials count as the time limit (paper §II-F).
struct EvaluationSummary {
  long trials = 0;
  double success_rate = 0.0;
  double median_time = 0.0;
  double p05_time = 0.0;
  double p95_time = 0.0;
  double mean_time = 0.0;
  double mean_return = 0.0;
  double contact_flag_rate = 0.0;  // share of trials with lift-off or excess friction
  double lift_off_rate = 0.0;
  double friction_rate = 0.0;
  // Hybrid contact (ContactModel::kHybrid): share of all simulated time spent rolling,
  // sliding and flying, impacts per trial, share of trials meeting a Painleve
  // configuration. has_modes is false for a backend without modes (then all zero).
  bool has_modes = false;
  double rolling_share = 0.0, sliding_share = 0.0, flight_share = 0.0;
  double impacts_per_trial = 0.0;
  double painleve_rate = 0.0;
};
EvaluationSummary summarize(const std::vector<TrialResult>& results);
nlohmann::json to_json(const EvaluationSummary& s);
// "success 46.0%  time 20.00 s [1.30, 20.00]" as in Table I.
std::string table_row(const EvaluationSummary& s);
// "modes: rolling 93.1%, sliding 5.2%, flight 1.7% of the time; 0.8 impacts per trial"
// (empty without modes).
std::string mode_row(const EvaluationSummary& s);
// Copies the simulator's contact record into a finished trial's result.
void record_contact(const ContactEvents& e, TrialResult& r);

// Percentile with linear interpolation between order statistics (numpy's default).
double percentile(std::vector<double> values, double p);

}  // namespace fizzy
