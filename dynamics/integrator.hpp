#pragma once
// Time integration of the reduced model with a zero-order-hold command.
//
// Two paths behind one interface:
//  - CVODE (SUNDIALS): variable-order Adams with fixed-point iteration (non-stiff), or BDF
//    with Newton/dense LU, with root finding for a stop event (goal reached) and for the
//    contact monitor (N = 0, |F_t| = mu N). Restarted (CVodeReInit) at every command.
//  - Fixed-step classical RK4 for bulk rollouts (design search, training). Hand-written
//    rather than ARKODE ERK: at 11 states the N_Vector and per-step bookkeeping of a
//    general solver cost more than the right-hand side itself. A stop event is located
//    inside the step on the cubic Hermite interpolant by bisection.
//
// The quaternion is renormalized at every restart (CVODE) or every step (RK4), and
// state() always returns it normalized.
#include <functional>
#include <limits>
#include <memory>
#include <string>

#include "dynamics/rolling_ball.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy {

enum class IntegrationMethod { kCvodeAdams, kCvodeBdf, kRk4 };

// "adams", "bdf", "rk4".
IntegrationMethod parse_integration_method(const std::string& name);
std::string to_string(IntegrationMethod m);

struct IntegratorOptions {
  IntegrationMethod method = IntegrationMethod::kCvodeAdams;
  double rtol = 1e-6;               // CVODE relative tolerance
  double atol = 1e-8;               // CVODE absolute tolerance (all components)
  // CVODE's error weight is 1/(rtol*s_i + atol) with s_i = |x_i|, except s_i = 1 rad for
  // the quaternion and phi (an angle's error matters absolutely, not relative to how many
  // turns it has made).
  double rk4_step = 0.005;          // RK4 step, s
  // RK4 steps are shortened so that lambda h <= this, lambda = motor_rate_stiffness at
  // the start of each advance(): the back-EMF mode of a light block is stiff.
  double rk4_stiffness_limit = 1.0;
  long max_steps = 1000000;         // CVODE steps allowed per advance() call
  bool monitor_contact = true;      // track lift-off / friction demand
  double event_time_tol = 1e-9;     // RK4 stop-event location tolerance, s
  // The contact model of the analytic simulator built from these options
  // (make_analytic_simulator, dynamics/hybrid_ball.hpp); Integrator itself is rolling.
  ContactModel contact = ContactModel::kRolling;

  // False (with a reason) when a value is out of range.
  bool IsValid(std::string* why = nullptr) const;
};

class Integrator final : public BallSimulator {
 public:
  Integrator(const Model& model, const IntegratorOptions& options);
  ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  // Sets the state at time t (quaternion normalized) and clears the contact record.
  void reset(const StateVector& x, double t = 0.0) override;
  void set_control(double u, double t_hold) override;
  bool advance(double t_target, const StopFunction* stop = nullptr) override;

  const StateVector& state() const override { return x_; }
  double time() const override { return t_; }
  double control() const override { return u_; }
  const ContactEvents& contact_events() const override { return contact_; }
  long rhs_evaluations() const override { return n_rhs_; }
  Integrator* lane_integrator() override { return this; }
  const Model& model() const override { return model_; }
  const IntegratorOptions& options() const { return options_; }

  // RK4's advance() in three parts, for the SIMD lanes (dynamics/lanes.hpp) that
  // evaluate the right-hand sides of several integrators at once: begin_advance() starts
  // it, pending_stage() is the state whose derivative is needed next (null once the
  // advance is complete; *with_contact: also the contact force there), feed_stage() takes
  // that derivative, advance_result() is what advance() would have returned. advance()
  // itself is this loop with the scalar right-hand side, so both give the same bits.
  void begin_advance(double t_target, const StopFunction* stop = nullptr);
  const StateVector* pending_stage(bool* with_contact = nullptr) const {  // inline: per stage
    if (!rk4_.active) return nullptr;
    if (with_contact) *with_contact = rk4_.stage == 0 && options_.monitor_contact;
    return &rk4_.xs;
  }
  void feed_stage(const StateVector& x_dot, const ContactForce* cf = nullptr);
  bool advance_result() const { return rk4_.hit; }

  // The same advance one whole RK4 step at a time, for the structure-of-arrays lanes
  // (dynamics/lanes.cpp), which form the stages, the combination and the quaternion
  // normalization of four integrators together in the order feed_stage() does. Between
  // begin_advance() and the end of the advance: rk4_active(), the step rk4_step_size()
  // once the steps are sized (rk4_steps_sized(): the stiffness screen at the advance's
  // start, which the first stage's derivative does not need; feed_stage() sizes them at
  // stage 0, the lanes from that stage's LDL^T pivot, size_steps_from_pivot), and per
  // step the first stage's contact force (stage_contact, when monitor_contact) and the
  // step's end (end_step: x_new normalized, k1 the first stage's derivative with
  // k1_stride doubles between entries). end_step returns rk4_active().
  bool rk4_active() const { return rk4_.active; }
  bool rk4_steps_sized() const { return rk4_.sized; }
  void size_steps_from_pivot(double pivot);
  double rk4_step_size() const { return rk4_.h; }
  void stage_contact(const ContactForce& cf) { record_contact(cf, t_); }
  bool end_step(const StateVector& x_new, const double* k1, int k1_stride);

 private:
  struct Cvode;  // SUNDIALS handles
  // One RK4 advance in progress (lane protocol above).
  struct Rk4Run {
    bool active = false, hit = false, sized = false;
    const StopFunction* stop = nullptr;
    int n = 0, i = 0, stage = 0;  // steps, steps done, stage of the current step (0-3)
    double h = 0.0, t_target = 0.0, g_prev = 1.0, span = 0.0;
    StateVector xs = StateVector::Zero(), k1 = StateVector::Zero(),
                k2 = StateVector::Zero(), k3 = StateVector::Zero();
  };
  void begin_checks(double t_target, bool record_start = true);
  void size_steps(double h_max);
  bool advance_cvode(double t_target, const StopFunction* stop);
  void record_contact(const ContactForce& cf, double t);
  void set_roots(const StopFunction* stop);

  const Model& model_;
  IntegratorOptions options_;
  StateVector x_ = StateVector::Zero();
  double t_ = 0.0, u_ = 0.0, t_hold_ = 0.0;
  bool need_restart_ = true;
  ContactEvents contact_;
  long n_rhs_ = 0;
  Rk4Run rk4_;
  std::unique_ptr<Cvode> cv_;
  friend struct CvodeCallbacks;
};


// One lane run with the scalar right-hand side: what the lanes do for W integrators at once,
// for one (Integrator and HybridIntegrator's RK4 advance(), so both give the lanes' bits).
template <class LaneIntegrator>
bool advance_one_lane(LaneIntegrator& sim, const Model& model, double u, double t_target,
                      const StopFunction* stop) {
  sim.begin_advance(t_target, stop);
  StateVector k;
  ContactForce cf;
  bool with_contact = false;
  while (const StateVector* xs = sim.pending_stage(&with_contact)) {
    state_derivative(model, *xs, u, k, with_contact ? &cf : nullptr);
    sim.feed_stage(k, with_contact ? &cf : nullptr);
  }
  return sim.advance_result();
}

}  // namespace fizzy
