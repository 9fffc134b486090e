#include "controllers/goal_task.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "common/error.hpp"
#include "common/random.hpp"

namespace fizzy {

bool TaskOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(control_dt > 0 && control_dt <= 1)) return fail("control_dt must be in (0, 1] s");
  if (!(time_limit > 0 && time_limit <= 1e4)) return fail("time_limit must be in (0, 1e4] s");
  if (!(success_radius > 0)) return fail("success_radius must be > 0");
  if (!(target_min >= 0 && target_max >= target_min)) return fail("need 0 <= target_min <= target_max");
  if (!(start_speed_std >= 0 && start_rate_std >= 0)) return fail("start spreads must be >= 0");
  if (!std::isfinite(progress_gain + time_penalty + arrival_bonus)) return fail("reward terms must be finite");
  return true;
}

// Random start of SPEC §4. Draw order (fixed, part of the reproducibility contract):
// orientation (3 uniforms, Shoemake's uniform quaternion), phi, v_x, v_y, w_x, w_y, w_z,
// phidot, target radius (uniform in area), target angle.
TaskStart sample_task_start(const Model& model, const TaskOptions& o, std::uint64_t seed) {
  Rng rng(seed);
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const double s1 = std::sqrt(1.0 - u1), s2 = std::sqrt(u1);
  const Eigen::Quaterniond q(s2 * std::cos(kTwoPi * u3), s1 * std::sin(kTwoPi * u2),
                             s1 * std::cos(kTwoPi * u2), s2 * std::sin(kTwoPi * u3));
  const double phi = kTwoPi * rng.uniform();
  Vec3 v_WO(rng.normal(0.0, o.start_speed_std), rng.normal(0.0, o.start_speed_std), 0.0);
  Vec3 w;
  for (int i = 0; i < 3; ++i) w[i] = rng.normal(0.0, o.start_rate_std);
  const double phidot = rng.normal(0.0, o.start_rate_std);
  const double rho = std::sqrt(rng.uniform(o.target_min * o.target_min, o.target_max * o.target_max));
  const double ang = kTwoPi * rng.uniform();
  TaskStart start;
  start.x0 = touchdown(model, Vec2::Zero(), q, phi, v_WO, w, phidot);
  start.target = Vec2(rho * std::cos(ang), rho * std::sin(ang));
  return start;
}

GoalTask::GoalTask(const Model& model, const TaskOptions& options,
                   std::unique_ptr<BallSimulator> sim)
    : model_(model), options_(options), sim_(std::move(sim)) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("task options: " + why);
  if (!sim_) throw std::invalid_argument("GoalTask: no simulator");
}

Observation GoalTask::reset(std::uint64_t seed) {
  const TaskStart s = sample_task_start(model_, options_, seed);
  return reset(s.x0, s.target);
}

Observation GoalTask::reset(const StateVector& x0, const Vec2& target) {
  // No command before the first tick: the hybrid simulator resolves the start's contact
  // mode under the command last set, which for a reused simulator (the harness's workers,
  // the learning envs) would otherwise be the previous episode's last one, and a trial
  // would depend on the one before it.
  sim_->set_control(0.0, sim_->time());
  sim_->reset(x0, 0.0);
  target_ = target;
  last_u_ = 0.0;
  done_ = false;
  return observation();
}

double GoalTask::distance() const {
  const StateVector& x = sim_->state();
  return std::hypot(x[kX] - target_.x(), x[kY] - target_.y());
}

Observation GoalTask::observation() const { return observation_from(imu(model_, sim_->state(), last_u_)); }

Observation GoalTask::observation_from(const ImuReading& m) const {
  const StateVector& x = sim_->state();
  Observation o;
  o << m.accel, m.gyro, m.q_WI.w(), m.q_WI.x(), m.q_WI.y(), m.q_WI.z(), target_.x() - x[kX],
      target_.y() - x[kY];
  return o;
}

StepResult GoalTask::step(double u) {
  const Tick tick = begin_step(u);
  return finish_step(sim_->advance(tick.t_end, tick.stop));
}

GoalTask::Tick GoalTask::begin_step(double u) {
  if (done_) throw std::logic_error("GoalTask::step after the episode ended; call reset()");
  u = std::clamp(u, -1.0, 1.0);
  d0_ = distance();
  const double t1 = std::min(sim_->time() + options_.control_dt, options_.time_limit);
  sim_->set_control(u, t1);
  last_u_ = u;
  // Squared distance minus radius^2: smooth, and zero exactly on the success circle. Only
  // `this` is captured: it fits std::function's inline storage, so a tick allocates nothing
  // (the target and the radius do not change within an episode).
  arrive_ = [this](const StateVector& x) {
    const double dx = x[kX] - target_.x(), dy = x[kY] - target_.y();
    return dx * dx + dy * dy - options_.success_radius * options_.success_radius;
  };
  return {t1, &arrive_};
}

StepResult GoalTask::finish_step(bool arrived, bool observe) {
  StepResult res;
  res.success = arrived;
  res.distance = distance();
  res.time = sim_->time();
  res.reward = options_.progress_gain * (d0_ - res.distance) - options_.time_penalty +
               (res.success ? options_.arrival_bonus : 0.0);
  res.truncated = !res.success && res.time >= options_.time_limit - 1e-9;
  res.done = res.success || res.truncated;
  done_ = res.done;
  if (observe) {
    res.obs = observation();
  } else {
    res.obs.setZero();
  }
  return res;
}

}  // namespace fizzy
