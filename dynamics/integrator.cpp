#include "dynamics/integrator.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/error.hpp"
#include "dynamics/cvode_handle.hpp"

namespace fizzy {

IntegrationMethod parse_integration_method(const std::string& name) {
  if (name == "adams") return IntegrationMethod::kCvodeAdams;
  if (name == "bdf") return IntegrationMethod::kCvodeBdf;
  if (name == "rk4") return IntegrationMethod::kRk4;
  throw InputError("unknown integration method '" + name + "' (allowed: adams, bdf, rk4)");
}

std::string to_string(IntegrationMethod m) {
  switch (m) {
    case IntegrationMethod::kCvodeAdams: return "adams";
    case IntegrationMethod::kCvodeBdf: return "bdf";
    case IntegrationMethod::kRk4: return "rk4";
  }
  return "?";
}

bool IntegratorOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(rtol > 0 && rtol < 1)) return fail("rtol must be in (0, 1)");
  if (!(atol > 0 && std::isfinite(atol))) return fail("atol must be > 0");
  // Lower bound 1e-6 s: below it a 20 s rollout needs over 2e7 steps per output interval
  // and the step count overflows for absurd values (1e-300 silently became one step).
  if (!(rk4_step >= 1e-6 && rk4_step <= 0.1)) return fail("rk4_step must be in [1e-6, 0.1] s");
  if (!(rk4_stiffness_limit > 0 && rk4_stiffness_limit <= 2.5)) {
    return fail("rk4_stiffness_limit must be in (0, 2.5] (RK4 is unstable beyond 2.78)");
  }
  if (max_steps <= 0) return fail("max_steps must be > 0");
  if (!(event_time_tol > 0)) return fail("event_time_tol must be > 0");
  return true;
}

// ---------------------------------------------------------------------------------------
// CVODE state and callbacks.

struct Integrator::Cvode : CvodeHandle {
  explicit Cvode(bool use_adams) : CvodeHandle(11, use_adams) {
    dky = N_VClone(y);
    if (!dky) throw std::runtime_error("CVODE allocation failed");
  }
  ~Cvode() { N_VDestroy(dky); }
  N_Vector dky = nullptr;  // scratch for the interpolated derivative (root function)
  // CVODE's Nordsieck entry z_1 = h y' (CVodeGetNonlinearSystemData). CVodeInit allocates
  // the Nordsieck vectors once for the life of the memory (CVodeReInit keeps them), so the
  // pointer is looked up once.
  N_Vector zn1 = nullptr;
  StateVector x = StateVector::Zero(), rates = StateVector::Zero();  // root-function scratch
  bool initialized = false;
  int n_roots = -1;          // root functions CVODE currently knows (-1: none set)
  bool stop_roots = false;   // the last of them is the stop slot
  const StopFunction* stop = nullptr;  // active during advance_cvode()
};

struct CvodeCallbacks {
  static int rhs(realtype, N_Vector y, N_Vector ydot, void* user) {
    auto* self = static_cast<Integrator*>(user);
    const Eigen::Map<const StateVector> x(NV_DATA_S(y));
    Eigen::Map<StateVector> xd(NV_DATA_S(ydot));
    StateVector out;
    state_derivative(self->model_, x, self->u_, out);
    xd = out;
    ++self->n_rhs_;
    return 0;
  }
  // Error weights W_i = 1 / (rtol s_i + atol) with s_i = |y_i|, except for the angles:
  // the quaternion components and phi enter the dynamics only through rotations, so
  // their error is measured against their natural scale of one radian. Left to |y_i|,
  // the unbounded angle phi (hundreds of radians after a few seconds of spinning) would
  // get an error allowance that grows with every revolution, and the energy drift with it
  // (20 s at rtol 1e-12: 1.3e-9 with plain |y_i|, 2e-10 with this weighting).
  // The one-radian scale is raised where it would ask phi for less than 100 units in the
  // last place of the stored number (thousands of turns at rtol 1e-12), which CVODE
  // would refuse as "too much accuracy requested".
  static int error_weights(N_Vector y, N_Vector w, void* user) {
    const auto* self = static_cast<const Integrator*>(user);
    const double rtol = self->options_.rtol, atol = self->options_.atol;
    const double* Y = NV_DATA_S(y);
    double* W = NV_DATA_S(w);
    constexpr double kUlps = 100.0 * std::numeric_limits<double>::epsilon();
    for (int i = 0; i < 11; ++i) {
      double scale = std::abs(Y[i]);
      if (i >= kQw && i <= kPhi) scale = std::max(1.0, kUlps * scale / rtol);
      W[i] = 1.0 / (rtol * scale + atol);
    }
    return 0;
  }
  // With the monitor: g0 = N (lift-off), g1 = mu N - |F_t| (friction), then g2 = stop(x);
  // without it only the stop function (and no root function at all without a stop).
  //
  // The contact force needs the accelerations at (t, y). Solving the mass matrix again
  // here would cost a whole right-hand side per step (CVODE calls g at every step end and
  // at the interpolated points of a root search), so the accelerations are read from the
  // derivative of CVODE's own interpolating polynomial instead (CVodeGetDky, k = 1): it
  // equals f(t, y) to the integration tolerance, which is as exact as the state itself.
  // Where the interpolant is not available (a perturbed point just past the last step),
  // the force is solved in full.
  //
  // Most calls come at the end of a step, t = t_n, where the derivative of the
  // interpolant is z_1 / h (z_1 = h y' in CVODE's Nordsieck array, h the step just taken):
  // CVodeGetDky forms it as sum_j c_j z_j with c_1 = 1 and c_j = j s^(j-1) = 0 for j > 1
  // (s = 0), then scales by 1/h. Adding those zeros changes no entry of z_1 unless the
  // entry is -0 (then -0 + +0 = +0), so with no -0 in z_1 the product z_1 (1/h) has
  // CVodeGetDky's bits and the library's general combination (compiled without
  // optimization in Debian, ~800 instructions a call) is skipped. Right after a (re)start
  // CVODE's last step is 0 and the library is asked.
  static bool dky_at_step_end(Integrator::Cvode& c, realtype t) {
    if (!c.zn1) {
      realtype tn = 0.0, gamma = 0.0, rl1 = 0.0;
      N_Vector ypred = nullptr, yn = nullptr, fn = nullptr;
      void* user = nullptr;
      if (CVodeGetNonlinearSystemData(c.mem, &tn, &ypred, &yn, &fn, &gamma, &rl1, &c.zn1, &user) != CV_SUCCESS) {
        c.zn1 = nullptr;
        return false;
      }
    }
    realtype tn = 0.0, hu = 0.0;
    if (CVodeGetCurrentTime(c.mem, &tn) != CV_SUCCESS || t != tn ||
        CVodeGetLastStep(c.mem, &hu) != CV_SUCCESS || hu == 0.0) {
      return false;
    }
    const double* z = NV_DATA_S(c.zn1);
    const double r = 1.0 / hu;  // SUNRpowerI(h, -1)
    // One pass: the product and the check for an entry that is -0 or not finite (its bits
    // with the sign cleared are 0, or at least those of +inf).
    bool plain = true;
    for (int i = 0; i < 11; ++i) {
      const std::uint64_t b = std::bit_cast<std::uint64_t>(z[i]);
      const std::uint64_t mag = b & 0x7fffffffffffffffULL;
      plain &= (b != 0x8000000000000000ULL) & (mag < 0x7ff0000000000000ULL);
      c.rates[i] = z[i] * r;
    }
    return plain;
  }
  static int roots(realtype t, N_Vector y, realtype* g, void* user) {
    auto* self = static_cast<Integrator*>(user);
    Integrator::Cvode& c = *self->cv_;
    c.x = Eigen::Map<const StateVector>(NV_DATA_S(y));
    int i = 0;
    if (self->options_.monitor_contact) {
      ContactForce cf;
      if (dky_at_step_end(c, t)) {
        cf = contact_force_from_rates(self->model_, c.x, c.rates);
      } else if (CVodeGetDky(c.mem, t, 1, c.dky) == CV_SUCCESS) {
        c.rates = Eigen::Map<const StateVector>(NV_DATA_S(c.dky));
        cf = contact_force_from_rates(self->model_, c.x, c.rates);
      } else {
        cf = contact_force(self->model_, c.x, self->u_);
        ++self->n_rhs_;
      }
      self->record_contact(cf, t);
      g[i++] = cf.normal;
      g[i++] = self->model_.design().mu * cf.normal - cf.tangential;
    }
    // The stop slot stays after its stop function went (same hold, no restart): inert.
    if (c.stop_roots) g[i] = c.stop ? (*c.stop)(c.x) : 1.0;
    return 0;
  }
};


Integrator::Integrator(const Model& model, const IntegratorOptions& options)
    : model_(model), options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("integrator options: " + why);
  if (options_.method == IntegrationMethod::kRk4) return;
  // The state vector's operations are the optimized, bit-identical ones of
  // dynamics/cvode_handle.hpp, fused (one linear combination instead of several axpys).
  cv_ = std::make_unique<Cvode>(options_.method == IntegrationMethod::kCvodeAdams);
}

Integrator::~Integrator() = default;

void Integrator::record_contact(const ContactForce& cf, double t) {
  contact_.min_normal = std::min(contact_.min_normal, cf.normal);
  if (std::isfinite(cf.friction_ratio)) {
    contact_.max_friction_ratio = std::max(contact_.max_friction_ratio, cf.friction_ratio);
  }
  if (cf.normal <= 0.0 && !contact_.lift_off) {
    contact_.lift_off = true;
    contact_.lift_off_time = t;
  }
  if (cf.friction_ratio > 1.0 && !contact_.friction_exceeded) {
    contact_.friction_exceeded = true;
    contact_.friction_time = t;
  }
}

void Integrator::reset(const StateVector& x, double t) {
  x_ = x;
  normalize_quaternion(x_);
  t_ = t;
  t_hold_ = t;
  contact_ = ContactEvents{};
  need_restart_ = true;
}

void Integrator::set_control(double u, double t_hold) {
  if (!(t_hold >= t_)) throw std::invalid_argument("set_control: t_hold before current time");
  // Every command, changed or not, restarts CVODE (order 1, a small first step). Holding
  // an unchanged command without a restart is cheaper but moves the step sequence: the
  // convergence table of docs/validation.md then changes beyond its last digit (some rows
  // worse), and across a non-smooth point inside the hold (the motor's current limit, a
  // contact event) a long Adams step is less reliable than a fresh start (docs/performance.md).
  // A start's cost (order 1 rising to 5 over ~13 ms) coincides with the motor transient the
  // command jump excites; a chosen first step or other step-growth bounds saved at most 10 %
  // and moved the convergence table by up to 4x (docs/performance.md, Session 9).
  u_ = u;
  t_hold_ = t_hold;
  need_restart_ = true;
}

bool Integrator::advance(double t_target, const StopFunction* stop) {
  if (options_.method == IntegrationMethod::kRk4) {
    return advance_one_lane(*this, model_, u_, t_target, stop);  // the lanes run this code
  }
  begin_checks(t_target);
  return advance_cvode(t_target, stop);
}

void Integrator::begin_checks(double t_target, bool record_start) {
  if (t_target > t_hold_ + 1e-12) {
    throw std::invalid_argument("advance: target beyond the held command's interval");
  }
  if (need_restart_) {
    normalize_quaternion(x_);
    if (options_.monitor_contact && record_start) record_contact(contact_force(model_, x_, u_), t_);
  }
}

bool Integrator::advance_cvode(double t_target, const StopFunction* stop) {
  Cvode& c = *cv_;
  if (need_restart_) {
    Eigen::Map<StateVector>(NV_DATA_S(c.y)) = x_;
    if (!c.initialized) {
      check_cvode_call(CVodeInit(c.mem, &CvodeCallbacks::rhs, t_, c.y), "CVodeInit");
      check_cvode_call(CVodeSetUserData(c.mem, this), "CVodeSetUserData");
      check_cvode_call(CVodeWFtolerances(c.mem, &CvodeCallbacks::error_weights), "CVodeWFtolerances");
      check_cvode_call(CVodeSetMaxNumSteps(c.mem, options_.max_steps), "CVodeSetMaxNumSteps");
      check_cvode_call(c.attach_solver(), "CVodeSetNonlinearSolver/CVodeSetLinearSolver");
      c.initialized = true;
    } else {
      check_cvode_call(CVodeReInit(c.mem, t_, c.y), "CVodeReInit");
    }
    set_roots(stop);
    check_cvode_call(CVodeSetStopTime(c.mem, t_hold_), "CVodeSetStopTime");
    need_restart_ = false;
  }
  if (stop != nullptr && !c.stop_roots) {
    // A stop function came within a hold started without one: restart with its slot.
    Eigen::Map<StateVector>(NV_DATA_S(c.y)) = x_;
    check_cvode_call(CVodeReInit(c.mem, t_, c.y), "CVodeReInit");
    check_cvode_call(CVodeSetStopTime(c.mem, t_hold_), "CVodeSetStopTime");
    set_roots(stop);
  }
  c.stop = stop;
  if (t_target <= t_) {
    c.stop = nullptr;
    return false;
  }
  for (;;) {
    realtype t_ret = t_;
    const int flag = CVode(c.mem, t_target, c.y, &t_ret, CV_NORMAL);
    check_cvode_step(flag, t_ret);
    // The visible state carries the unit quaternion; CVODE keeps integrating its own
    // copy, whose norm drifts by about rtol (the dynamics read only the rotation).
    x_ = Eigen::Map<const StateVector>(NV_DATA_S(c.y));
    normalize_quaternion(x_);
    t_ = t_ret;
    if (flag == CV_ROOT_RETURN) {
      int found[3] = {0, 0, 0};
      check_cvode_call(CVodeGetRootInfo(c.mem, found), "CVodeGetRootInfo");
      const int i_stop = options_.monitor_contact ? 2 : 0;
      // The root is returned on the far side of the crossing, where the root function
      // has already recorded it; mark it here too so that a value landing exactly on
      // zero cannot hide the event.
      if (options_.monitor_contact && found[0] != 0 && !contact_.lift_off) {
        contact_.lift_off = true;
        contact_.lift_off_time = t_;
      }
      if (options_.monitor_contact && found[1] != 0 && !contact_.friction_exceeded) {
        contact_.friction_exceeded = true;
        contact_.friction_time = t_;
      }
      if (stop && found[i_stop] != 0) {
        c.stop = nullptr;
        // The integrator continues from the root only after a restart.
        need_restart_ = true;
        return true;
      }
      continue;  // contact event recorded by the root function; keep going
    }
    // At CV_TSTOP_RETURN CVODE stands at t_hold; the next set_control restarts it.
    t_ = t_target;  // CV_NORMAL returns exactly at t_target (interpolated)
    c.stop = nullptr;
    return false;
  }
}

// Root functions for this stretch: the monitor's two (if on) and the stop function (if
// any). With neither CVODE does no root finding at all.
void Integrator::set_roots(const StopFunction* stop) {
  Cvode& c = *cv_;
  const int n = (options_.monitor_contact ? 2 : 0) + (stop ? 1 : 0);
  c.stop_roots = stop != nullptr;
  if (n == c.n_roots) return;
  check_cvode_call(CVodeRootInit(c.mem, n, n > 0 ? &CvodeCallbacks::roots : nullptr), "CVodeRootInit");
  if (n > 0) {
    int dirs[3] = {-1, -1, -1};
    check_cvode_call(CVodeSetRootDirection(c.mem, dirs), "CVodeSetRootDirection");
  }
  c.n_roots = n;
}

void Integrator::begin_advance(double t_target, const StopFunction* stop) {
  if (options_.method != IntegrationMethod::kRk4) {
    throw std::logic_error("begin_advance: the lane protocol is for RK4 only");
  }
  // The contact force at the start is recorded by the first step's first stage, at the
  // same state, command and time (the same bits: the stage's force is contact_force's
  // computation, and the lanes' is the scalar one's), so it is computed here only when no
  // step follows.
  const double span = t_target - t_;
  begin_checks(t_target, span <= 1e-14);
  need_restart_ = false;
  Rk4Run& r = rk4_;
  r = Rk4Run{};
  if (span <= 1e-14) return;
  // The steps are sized at stage 0 (size_steps), from the stiffness at x_.
  r.span = span;
  r.t_target = t_target;
  r.stop = stop;
  r.g_prev = stop ? (*stop)(x_) : 1.0;
  r.xs = x_;
  r.active = true;
}

void Integrator::size_steps(double h_max) {
  Rk4Run& r = rk4_;
  r.n = std::max(1, static_cast<int>(std::ceil(r.span / h_max - 1e-9)));
  r.h = r.span / r.n;
  r.sized = true;
}

void Integrator::size_steps_from_pivot(double pivot) {
  size_steps(stiffness_limited_step_from_pivot(model_, x_, options_.rk4_step,
                                               options_.rk4_stiffness_limit, pivot));
}

void Integrator::feed_stage(const StateVector& k, const ContactForce* cf) {
  Rk4Run& r = rk4_;
  if (r.stage == 0) {
    // An advance's steps are sized at its first stage (the lanes size them from that
    // stage's LDL^T pivot instead, size_steps_from_pivot).
    if (!r.sized) [[unlikely]] {
      size_steps(stiffness_limited_step(model_, x_, options_.rk4_step, options_.rk4_stiffness_limit));
    }
    r.k1 = k;
    if (options_.monitor_contact && cf) record_contact(*cf, t_);
    r.xs = x_ + 0.5 * r.h * r.k1;
    r.stage = 1;
    return;
  }
  const double h = r.h;
  switch (r.stage) {
    case 1:
      r.k2 = k;
      r.xs = x_ + 0.5 * h * r.k2;
      r.stage = 2;
      return;
    case 2:
      r.k3 = k;
      r.xs = x_ + h * r.k3;
      r.stage = 3;
      return;
    default:
      break;
  }
  StateVector x_new = x_ + (h / 6.0) * (r.k1 + 2.0 * r.k2 + 2.0 * r.k3 + k);
  normalize_quaternion(x_new);
  if (end_step(x_new, r.k1.data(), 1)) {
    r.stage = 0;
    r.xs = x_;
  }
}

bool Integrator::end_step(const StateVector& x_new, const double* k1, int k1_stride) {
  Rk4Run& r = rk4_;
  n_rhs_ += 4;
  const double t0 = t_;
  const double t1 = (r.i == r.n - 1) ? r.t_target : t0 + r.h;
  if (r.stop) {
    const StopFunction& stop = *r.stop;
    const double g_new = stop(x_new);
    if (r.g_prev > 0.0 && g_new <= 0.0) {
      // Cubic Hermite interpolant on [t0, t1]; bisection for the crossing.
      StateVector f0, f1;
      for (int j = 0; j < 11; ++j) f0[j] = k1[j * k1_stride];
      state_derivative(model_, x_new, u_, f1);
      ++n_rhs_;
      const double hh = t1 - t0;
      auto interp = [&](double s) {
        const double s2 = s * s, s3 = s2 * s;
        StateVector xi = (2 * s3 - 3 * s2 + 1) * x_ + (s3 - 2 * s2 + s) * hh * f0 +
                         (-2 * s3 + 3 * s2) * x_new + (s3 - s2) * hh * f1;
        normalize_quaternion(xi);
        return xi;
      };
      double lo = 0.0, hi = 1.0;
      while ((hi - lo) * hh > options_.event_time_tol) {
        const double mid = 0.5 * (lo + hi);
        (stop(interp(mid)) > 0.0 ? lo : hi) = mid;
      }
      x_ = interp(hi);
      t_ = t0 + hi * hh;
      r.hit = true;
      r.active = false;
      return false;
    }
    r.g_prev = g_new;
  }
  x_ = x_new;
  t_ = t1;
  if (++r.i == r.n) r.active = false;
  return r.active;
}

}  // namespace fizzy
