#pragma once
// The goal-reaching task of paper §II-D / SPEC §4, one API for VMC, the learners and
// evaluation: reset from a seed, step one control tick with u, get observation, reward,
// done and info. The simulator backend (analytic or MuJoCo) is injected.
#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "common/field_list.hpp"
#include "common/paper.hpp"
#include "dynamics/model.hpp"
#include "dynamics/rolling_ball.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy {

struct TaskOptions {
  double control_dt = 0.1;       // s, zero-order-hold tick (10 Hz)
  double time_limit = paper::kTimeLimitS;  // s (paper §II-D: 20 s)
  double success_radius = 0.2;   // m, horizontal distance O-target
  double target_min = 0.5;       // m, annulus inner radius
  double target_max = 3.0;       // m, annulus outer radius
  double start_speed_std = 0.5;  // m/s, per horizontal component of v_O before touchdown
  double start_rate_std = 1.0;   // rad/s, per component of w and phidot before touchdown
  double progress_gain = 10.0;   // reward 10 (d_t - d_{t+1})
  double time_penalty = 0.5;     // reward -0.5 per tick
  double arrival_bonus = 200.0;  // reward on arrival

  bool IsValid(std::string* why = nullptr) const;
  // The JSON fields, once (common/field_list.hpp): the Python keywords read through them.
  static constexpr auto Fields() {
    using F = TaskOptions;
    using json_fields::field;
    return std::tuple{field("control_dt", &F::control_dt),           field("time_limit", &F::time_limit),
                      field("success_radius", &F::success_radius),   field("target_min", &F::target_min),
                      field("target_max", &F::target_max),           field("start_speed_std", &F::start_speed_std),
                      field("start_rate_std", &F::start_rate_std),   field("progress_gain", &F::progress_gain),
                      field("time_penalty", &F::time_penalty),       field("arrival_bonus", &F::arrival_bonus)};
  }
};

// accelerometer (3), gyroscope (3), IMU quaternion w,x,y,z (4), goal vector target - O (2)
inline constexpr int kObsDim = 12;
using Observation = Eigen::Matrix<double, kObsDim, 1>;

struct StepResult {
  Observation obs;
  double reward = 0.0;
  bool done = false;       // success or time limit
  bool success = false;    // reached the target during this tick
  bool truncated = false;  // time limit reached without success (bootstrap in RL)
  double distance = 0.0;   // horizontal distance to target after the tick, m
  double time = 0.0;       // episode time after the tick (arrival time on success), s
};

class GoalTask {
 public:
  // Takes ownership of the simulator; `model` must outlive the task.
  GoalTask(const Model& model, const TaskOptions& options, std::unique_ptr<BallSimulator> sim);

  // Randomized start (touchdown projection of the sampled state) and target, from seed.
  Observation reset(std::uint64_t seed);
  // Fixed start state and target (figures, tests, cross-validation).
  Observation reset(const StateVector& x0, const Vec2& target);
  // One control tick with command u (clipped to [-1, 1]).
  StepResult step(double u);

  // The tick in two halves, for the SIMD lanes (controllers/lanes.hpp): begin_step()
  // applies u and says how far the simulator must advance and with which stop function;
  // finish_step() takes what that advance returned. step(u) is
  // finish_step(simulator().advance(tick.t_end, tick.stop)) after tick = begin_step(u).
  // With observe false the result's obs is left zero (a caller that never reads it, such
  // as the evaluation harness and the design-search proxy, skips the IMU model per tick).
  struct Tick {
    double t_end = 0.0;
    const StopFunction* stop = nullptr;
  };
  Tick begin_step(double u);
  StepResult finish_step(bool arrived, bool observe = true);
  BallSimulator& simulator() { return *sim_; }
  const BallSimulator& simulator() const { return *sim_; }

  const StateVector& state() const { return sim_->state(); }
  const Vec2& target() const { return target_; }
  double time() const { return sim_->time(); }
  double distance() const;
  bool done() const { return done_; }
  const ContactEvents& contact_events() const { return sim_->contact_events(); }
  const Model& model() const { return model_; }
  const TaskOptions& options() const { return options_; }
  Observation observation() const;
  // The observation from the IMU reading imu(model(), state(), last_command()), for the
  // SIMD lanes that compute several readings at once (controllers/lanes.cpp).
  Observation observation_from(const ImuReading& m) const;
  double last_command() const { return last_u_; }

 private:
  const Model& model_;
  TaskOptions options_;
  std::unique_ptr<BallSimulator> sim_;
  Vec2 target_ = Vec2::Zero();
  double last_u_ = 0.0;
  double d0_ = 0.0;        // distance at the start of the tick in progress
  StopFunction arrive_;    // the tick's stop function (success circle)
  bool done_ = true;
};

// Sample of the randomized start of SPEC §4 (before the touchdown projection is applied
// by reset): exposed for tests and for the MuJoCo backend's identical starts.
struct TaskStart {
  StateVector x0;   // rolling state after touchdown
  Vec2 target;
};
TaskStart sample_task_start(const Model& model, const TaskOptions& options, std::uint64_t seed);

}  // namespace fizzy
