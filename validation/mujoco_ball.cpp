#include "validation/mujoco_ball.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <mujoco/mujoco.h>

#include "common/error.hpp"

namespace fizzy {

MjState reduced_to_mujoco(const Model& model, const StateVector& x, double z_O) {
  const double R = model.design().R;
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(x[kQw], x[kQx], x[kQy], x[kQz]).normalized();
  const Vec3 w_W = x.segment<3>(kWx);
  const Vec3 v_WO = w_W.cross(Vec3(0, 0, R));  // rolling: v_O = w x (R e_z)
  const Vec3 w_B = q.toRotationMatrix().transpose() * w_W;
  MjState s;
  s.qpos[0] = x[kX];
  s.qpos[1] = x[kY];
  s.qpos[2] = z_O;
  s.qpos[3] = q.w();
  s.qpos[4] = q.x();
  s.qpos[5] = q.y();
  s.qpos[6] = q.z();
  s.qpos[7] = x[kPhi];
  for (int i = 0; i < 3; ++i) {
    s.qvel[i] = v_WO[i];
    s.qvel[3 + i] = w_B[i];
  }
  s.qvel[6] = x[kPhidot];
  return s;
}

StateVector mujoco_to_reduced(const double* qpos, const double* qvel) {
  const Eigen::Quaterniond q(qpos[3], qpos[4], qpos[5], qpos[6]);
  const Vec3 w_W = q.normalized().toRotationMatrix() * Vec3(qvel[3], qvel[4], qvel[5]);
  StateVector x;
  x << qpos[0], qpos[1], qpos[3], qpos[4], qpos[5], qpos[6], qpos[7], w_W.x(), w_W.y(),
      w_W.z(), qvel[6];
  normalize_quaternion(x);
  return x;
}

MujocoBall::MujocoBall(const Model& model, const MujocoOptions& options)
    : model_(model), options_(options) {
  m_ = load_mjcf_string(build_mjcf(model_, options_));
  if (m_->nq != 8 || m_->nv != 7 || m_->nu != 1) {
    mj_deleteModel(m_);
    throw std::logic_error("MuJoCo model has an unexpected layout");
  }
  d_ = mj_makeData(m_);
  if (!d_) {
    mj_deleteModel(m_);
    throw std::runtime_error("mj_makeData failed");
  }
  StateVector x0 = StateVector::Zero();
  x0[kQw] = 1.0;
  reset(x0, 0.0);
}

MujocoBall::~MujocoBall() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

double MujocoBall::find_equilibrium_height(const StateVector& x) {
  // Bisection on z_O for zero vertical acceleration at this pose and rolling velocity.
  // Above z = R there is no contact (acceleration -g < 0); deep enough the soft contact
  // pushes up (> 0). 60 halvings of a 1 cm bracket reach below 1e-17 m.
  const double R = model_.design().R;
  auto accel_z = [&](double z) {
    const MjState s = reduced_to_mujoco(model_, x, z);
    std::copy(s.qpos, s.qpos + 8, d_->qpos);
    std::copy(s.qvel, s.qvel + 7, d_->qvel);
    mj_forward(m_, d_);
    return d_->qacc[2];
  };
  double hi = R, lo = R - std::min(0.01, 0.5 * R);
  if (accel_z(lo) < 0.0) return lo;  // softer than any sensible setting: start deep
  for (int i = 0; i < 60 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    (accel_z(mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

void MujocoBall::reset(const StateVector& x, double t) {
  mj_resetData(m_, d_);
  x_ = x;
  normalize_quaternion(x_);
  const double z = find_equilibrium_height(x_);
  depth_ = model_.design().R - z;
  const MjState s = reduced_to_mujoco(model_, x_, z);
  std::copy(s.qpos, s.qpos + 8, d_->qpos);
  std::copy(s.qvel, s.qvel + 7, d_->qvel);
  d_->ctrl[0] = 0.0;
  d_->time = t;
  mj_forward(m_, d_);
  t_ = t_int_ = t_hold_ = t;
  u_ = 0.0;
  events_ = ContactEvents{};
  stats_ = ContactStats{};
  record_contact(t);
}

void MujocoBall::set_control(double u, double t_hold) {
  if (!(t_hold >= t_)) throw std::invalid_argument("set_control: t_hold before current time");
  u_ = u;
  t_hold_ = t_hold;
  d_->ctrl[0] = std::clamp(u, -1.0, 1.0);
  // Refresh the contact force for the new command (a sample at this instant reports it).
  mj_forward(m_, d_);
  record_contact(t_int_);
}

double MujocoBall::height() const { return d_->qpos[2]; }

CentreMotion MujocoBall::centre_motion() const {
  CentreMotion c;
  c.mode = normal_ <= 0.0 ? ContactMode::kFlight
                          : (slip_speed() > options_.skid_speed ? ContactMode::kSliding
                                                                : ContactMode::kRolling);
  c.z = height();
  c.v = centre_velocity();
  return c;
}

Vec3 MujocoBall::centre_velocity() const { return Vec3(d_->qvel[0], d_->qvel[1], d_->qvel[2]); }

double MujocoBall::slip_speed() const {
  // Shell point at the contact: p_C - p_O = -R e_z; v_C = v_O + w x (-R e_z).
  const Eigen::Quaterniond q(d_->qpos[3], d_->qpos[4], d_->qpos[5], d_->qpos[6]);
  const Vec3 w_W = q.normalized().toRotationMatrix() * Vec3(d_->qvel[3], d_->qvel[4], d_->qvel[5]);
  const Vec3 v_C = centre_velocity() + w_W.cross(Vec3(0, 0, -model_.design().R));
  return std::hypot(v_C.x(), v_C.y());
}

double MujocoBall::energy() const {
  mj_forward(m_, d_);  // refreshes d_->energy for the current qpos/qvel; state unchanged
  return d_->energy[0] + d_->energy[1];
}

ContactForce MujocoBall::floor_force() const {
  ContactForce cf;
  cf.normal = normal_;
  cf.friction_ratio = friction_ratio_;
  return cf;
}

std::optional<MeasuredContact> MujocoBall::measured_contact() const {
  MeasuredContact m;
  m.slip_speed = slip_speed();
  m.hop = height() - model_.design().R;
  m.energy = energy();
  m.stats = stats_;
  return m;
}

void MujocoBall::record_contact(double t) {
  // d_->contact and efc_force describe the state at the start of the last mj_step (or
  // after mj_forward at reset), time t.
  double N = 0.0, Ft = 0.0;
  bool touching = false;
  for (int i = 0; i < d_->ncon; ++i) {
    if (d_->contact[i].efc_address < 0) continue;
    double f[6];
    mj_contactForce(m_, d_, i, f);
    N += f[0];
    Ft += std::hypot(f[1], f[2]);
    touching = true;
  }
  const double mu = model_.design().mu;
  normal_ = touching ? N : 0.0;
  friction_ratio_ = touching && N > 0.0 ? Ft / (mu * N) : std::numeric_limits<double>::infinity();
  events_.min_normal = std::min(events_.min_normal, touching ? N : 0.0);
  if (touching && N > 0.0) {
    events_.max_friction_ratio = std::max(events_.max_friction_ratio, Ft / (mu * N));
  }
  if ((!touching || N <= 0.0) && !events_.lift_off) {
    events_.lift_off = true;
    events_.lift_off_time = t;
  }
  const double slip = slip_speed();
  if (slip > options_.skid_speed && !events_.friction_exceeded) {
    events_.friction_exceeded = true;
    events_.friction_time = t;
  }
  const double R = model_.design().R;
  stats_.max_slip_speed = std::max(stats_.max_slip_speed, slip);
  stats_.max_hop = std::max(stats_.max_hop, height() - R);
  stats_.max_depth = std::max(stats_.max_depth, R - height());
}

void MujocoBall::step(double h) {
  const double t0 = t_int_;
  const bool shortened = h < m_->opt.timestep;
  const double dt = m_->opt.timestep;
  if (shortened) m_->opt.timestep = h;
  // MuJoCo resets the data silently (with a printed warning) when an acceleration blows
  // up; a reset ball would be a wrong result, so it becomes an error here.
  const int bad_before = d_->warning[mjWARN_BADQACC].number;
  mj_step(m_, d_);
  if (d_->warning[mjWARN_BADQACC].number != bad_before) {
    if (shortened) m_->opt.timestep = dt;
    throw std::runtime_error("MuJoCo became unstable (bad acceleration) at t = " +
                             std::to_string(t0) + " s; reduce the timestep");
  }
  if (shortened) m_->opt.timestep = dt;
  t_int_ = t0 + h;
  ++stats_.steps;
  // Contact arrays now describe the step's start; airborne time counts that interval.
  bool touching = false;
  for (int i = 0; i < d_->ncon; ++i) touching = touching || d_->contact[i].efc_address >= 0;
  if (!touching) stats_.airborne_time += h;
  stats_.slip_distance += slip_speed() * h;
  record_contact(t0);
}

bool MujocoBall::advance(double t_target, const StopFunction* stop) {
  if (t_target > t_hold_ + 1e-12) {
    throw std::invalid_argument("advance: target beyond the held command's interval");
  }
  const double dt = m_->opt.timestep;
  // Steps shorter than this fraction of dt are absorbed (round-off of t_target).
  constexpr double kTimeSnap = 1e-9;
  double g_prev = stop ? (*stop)(x_) : 1.0;
  while (t_target - t_int_ > kTimeSnap * dt) {
    const double h = std::min(dt, t_target - t_int_);
    const StateVector x_prev = mujoco_to_reduced(d_->qpos, d_->qvel);
    const double t_prev = t_int_;
    step(h);
    if (!std::isfinite(d_->qpos[0]) || !std::isfinite(d_->qvel[0])) {
      throw std::runtime_error("MuJoCo state became non-finite at t = " + std::to_string(t_int_));
    }
    x_ = mujoco_to_reduced(d_->qpos, d_->qvel);
    t_ = t_int_;
    if (stop) {
      const double g_new = (*stop)(x_);
      if (g_prev > 0.0 && g_new <= 0.0) {
        const double s = g_prev / (g_prev - g_new);
        StateVector xi = x_prev + s * (x_ - x_prev);
        normalize_quaternion(xi);
        x_ = xi;
        t_ = t_prev + s * h;
        return true;
      }
      g_prev = g_new;
    }
  }
  t_ = t_int_ = std::max(t_int_, t_target);
  return false;
}

}  // namespace fizzy
