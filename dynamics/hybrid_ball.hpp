#pragma once
// The hybrid contact model of the Fizzy ball (derivation: docs/dynamics.md §12): the ball
// rolls, slides or flies, and switches between these modes at located events.
//
// Free-body speeds nu = (v_O, w, phidot) in R^7 (v_O the shell centre's velocity, world).
// With p_i the mass points from O (O, A, P as in rolling_ball.hpp) and s = m_a p_OA + m_b p_OP:
//   M_f = [ m 1      -[s]x                       m_b t         ]
//         [ [s]x     I_s 1 + I_ax' + sum m_i(|p_i|^2 1 - p_i p_i^T)   m_b p_OP x t ]
//         [ m_b t^T  (m_b p_OP x t)^T             m_b r^2       ]                   (H1)
//   f_f = [ -m g e_z - m_a beta_A - m_b beta_P ;
//           -m_a p_OA x (g e_z + beta_A) - m_b p_OP x (g e_z + beta_P) + I_ax (e1.w)(w x e1) ;
//           -m_b t . (g e_z + beta_P) + tau ]                                         (H2)
// (beta_i of (D4)). The floor's force F acts at the shell's material point at C; the
// velocity of that point (the slip velocity) is
//   v_C = v_O + R e_z x w = J nu,   J = [ 1 | R [e_z]x | 0 ]   (constant),          (H3)
// so M_f nu' = f_f + J^T F, and the slip acceleration is J nu' (J is constant).
// With the Delassus matrix G = J M_f^-1 J^T and b = J M_f^-1 f_f:
//   flight:  F = 0;
//   sliding: F = N n, n = e_z - mu d (d the unit slip direction), N = -b_z / (G n)_z
//            from the height constraint v_z' = 0;  dissipation mu N |v_C| >= 0;       (H4)
//   rolling: v_C = 0 - the reduced model of rolling_ball.hpp, F from (D5).
// Painleve: (G n)_z <= 0 leaves no (b_z < 0) or two (b_z > 0) consistent sliding forces.
// Impact at C (touchdown, or a stick/jam resolution): Newton-type law with equal normal
// and tangential restitution e (Glocker), xi = v_C+ + e v_C-, v_C+ = v_C- + G P,
//   P in the Coulomb cone, xi_n >= 0 _|_ P_n, xi_t = 0 (stick) or P_t = -mu P_n xi_t/|xi_t|;
// it dissipates T- - T+ = -P.xi/(1+e) + (1-e)/(2(1+e)) P^T G P >= 0 for any e in [0, 1].
#include <memory>
#include <string>

#include <Eigen/Core>

#include "dynamics/integrator.hpp"
#include "dynamics/model.hpp"
#include "dynamics/rolling_ball.hpp"
#include "dynamics/simulator.hpp"

namespace fizzy {

// ContactMode and ContactModel: dynamics/simulator.hpp.

using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;
using Mat73 = Eigen::Matrix<double, 7, 3>;

// Hybrid state: the 11 reduced entries in the StateVector layout, then the height z of O,
// its velocity v_O (world), and two work integrals (motor work int tau phidot dt and the
// work dissipated by slip and impacts), carried for the energy balance.
using HybridVector = Eigen::Matrix<double, 17, 1>;
enum HybridIndex : int { kZ = 11, kVx = 12, kVy = 13, kVz = 14, kWorkMotor = 15, kWorkLost = 16 };

// The rolling hybrid state for a reduced state x (z = R, v_O = w x R e_z, works 0).
HybridVector hybrid_from_rolling(const Model& m, const StateVector& x);
// Free-body speeds (v_O, w, phidot) of a hybrid state.
Vec7 free_speeds(const HybridVector& x);

// (H1), (H2) (with the motor torque for command u) at a hybrid state. With the motor
// braked, row/column 7 are the unit vector and f_7 = 0, so phi_ddot = 0 and the rest is the
// 6 x 6 system of the rigid ball.
void free_mass_matrix_and_force(const Model& m, const HybridVector& x, double u, Mat7& M,
                                Vec7& f, double* tau = nullptr);
// J of (H3) as a 3 x 7 matrix.
Eigen::Matrix<double, 3, 7> contact_jacobian(const Model& m);
// Slip velocity v_C = J nu (world; its z entry is the normal approach velocity).
Vec3 slip_velocity(const Model& m, const HybridVector& x);

// Kinetic 1/2 nu^T M_f nu plus potential g (m z + m_a p_OA,z + m_b p_OP,z).
double hybrid_energy(const Model& m, const HybridVector& x);
double hybrid_kinetic_energy(const Model& m, const HybridVector& x);
// Angular momentum of the whole ball about its centre of mass (world), and the COM.
Vec3 hybrid_com(const Model& m, const HybridVector& x);
Vec3 hybrid_com_velocity(const Model& m, const HybridVector& x);
Vec3 hybrid_angular_momentum_about_com(const Model& m, const HybridVector& x);

// The contact quantities a mode's right-hand side produces.
struct HybridContact {
  Vec3 F_C = Vec3::Zero();      // floor force at C, world
  double normal = 0.0;          // N
  double tangential = 0.0;      // |F_t|
  double friction_ratio = 0.0;  // |F_t|/(mu N), +inf when N <= 0 (rolling only)
  Vec3 slip = Vec3::Zero();     // v_C
  Vec2 slip_dir = Vec2::Zero(); // d used by the sliding law
  double painleve_denominator = 1.0;  // (G n)_z / G_zz in sliding (<= 0: Painleve)
  // Sliding only: the impulse at C that stops the slip at once, -G^-1 v_C, and the force
  // that holds C at rest, -G^-1 b (the rolling force at this state): the impulse that
  // stops the slip within a time h is P(h) = stop_impulse + h rolling_force (G, b of H4).
  Vec3 stop_impulse = Vec3::Zero();
  Vec3 rolling_force = Vec3::Zero();
  double tau = 0.0;             // motor torque (brake torque when locked)
};

// Sliding: does friction stop the slip within a time h? The impulse at C that brings v_C to
// rest by then, with the free slip acceleration b meanwhile, solves v_C + h b + G P = 0:
//   P(h) = -G^-1 (v_C + h b) = stop_impulse + h rolling_force;
// the slip stops (Moreau's time-stepping rule, the impact law's stick) where P(h) lies in
// the Coulomb cone, |P_t| <= mu P_z, and the rolling force it leaves for after the stick
// does too, |F_t| < mu F_z. Unlike the deceleration along the slip it also covers a slip
// whose direction turns as it stops (docs/dynamics.md §12.2 "Sliding near stick").
bool stick_within(const HybridContact& c, double h, double mu);

// x' in `mode` (slip_hint: the slip direction used while |v_C| is below `dir_speed`). With
// c, the contact quantities; stick_terms: also c's stop_impulse and rolling_force (sliding:
// a 3 x 3 inverse), which only the stick tests read, so the stages that check the mode's
// domain and the event location leave them out.
inline constexpr double kSlipDirSpeed = 1e-9;
void hybrid_derivative(const Model& m, const HybridVector& x, double u, ContactMode mode,
                       const Vec2& slip_hint, HybridVector& x_dot, HybridContact* c = nullptr,
                       double dir_speed = kSlipDirSpeed, bool stick_terms = true);

// The direction d on the friction circle for which a contact velocity (or acceleration)
// xi = b + N G (e_z - mu d), with xi_z = 0, is a non-negative multiple of d and N >= 0:
// the consistent initial slip direction (b = free slip acceleration) and the sliding
// impact (b = (1 + e) v_C-). Returns false when none with (G n)_z > 0 exists (Painleve).
struct FrictionDirection {
  Vec2 d = Vec2::UnitX();
  double N = 0.0;            // normal force / impulse
  double denominator = 0.0;  // (G n)_z / G_zz
};
bool friction_circle_direction(const Mat3& G, const Vec3& b, double mu, const Vec2& guess,
                               FrictionDirection& out);

// Impact at C (law in the header comment) from a state with approach velocity v_C,z < 0
// (or a stick/jam resolution at v_C,z = 0). Applies the impulse to the speeds of x.
struct ImpactResult {
  Vec3 impulse = Vec3::Zero();  // P at C, world
  bool stick = false;           // xi = 0 (inside the cone)
  bool painleve = false;        // the sliding solution needed (G n)_z <= 0
  double energy_loss = 0.0;     // T- - T+ >= 0
};
ImpactResult apply_impact(const Model& m, HybridVector& x, double e);

// Options of the hybrid simulator: the integrator's, plus the event thresholds.
struct HybridOptions {
  IntegratorOptions integrator;
  // Sliding ends (sticking is tested) when the slip speed falls to this, m/s. The residual
  // slip is removed by an impulsive stick (energy loss ~ m stick_speed^2, counted).
  double stick_speed = 1e-6;
  // RK4 only: sliding also ends in that stick where the slip is at most what its present
  // deceleration removes in this many rk4_step (at a stick event or a restart), or where an
  // impulse in the cone stops it within them (stick_within; tested at every sliding step's
  // start too). A fixed step cannot follow a slip that stops within a step (its direction
  // turns as it nears zero, at a rate ~ mu N g_t / |v_C| that makes even rk4_step / 64
  // unstable), and a time-stepping scheme sticks it within the step (Moreau). 0: the stick
  // speed alone, as CVODE.
  double rk4_stick_steps = 1.0;
  // A bounce slower than this ends in contact (plastic), m/s: no Zeno chatter of ever
  // smaller hops (a 1 mm/s hop rises 5e-8 m).
  double min_bounce_speed = 1e-3;
  // Sliding is a Painleve configuration where (G n)_z / G_zz <= this (the normal force
  // would be unbounded or negative there).
  double painleve_margin = 1e-3;
  // RK4 only: a sliding or flight step is rejected (re-done at half the step, to rk4_step /
  // 64) when its end breaks the energy balance E + W_lost − W_motor, conserved by the exact
  // flow, by more than this share of the step start's energy scale m g R + T. A fixed step
  // can go unstable where sliding starts (a slip from rest whose direction the stages turn):
  // a found-body step made 120 J from 0.55 J and the trial went to NaN. The balance error of
  // a sound step is ~1e-6 of the scale; 0.1 is a guard against such instability, not an
  // accuracy control (tighter values move trials toward CVODE's at more refinement:
  // docs/dynamics.md §12.2 "Energy test"), and leaves every published row's bits as they were.
  double rk4_energy_tol = 0.1;
  // RK4 only: a span's step is shortened so that Omega h <= this (rad), Omega = max(|phidot|,
  // |w|) at the span's start, the faster of the block's rotation on its axle and the shell's.
  // RK4 follows a rotation only while Omega h is small (it is unstable beyond 2.83), and the
  // stiffness limit does not see it: the ideal torque source (no back-EMF) spins the block to
  // 1000-4000 rad/s in flight, 10-40 rad per 0.01 s step, and the fixed step gained energy
  // (the balance B = E + W_lost - W_motor from 0.4 J to 40-130 J) until 7 of 10 VMC trials
  // went non-finite (docs/dynamics.md §12.2 "The ideal torque source"). At 1 rad B still
  // drifted by up to 23 % of the work done, at 0.5 by < 2.5 %. At 0.01 s it acts above 50
  // rad/s, which the DC motors' spans do not reach on `original`, `optimized` and the found
  // body (at most 27-38 rad/s: their trials are bit for bit as before); the 0.4 N m, 40 rad/s
  // motor reaches 53 rad/s just after impacts, and its trials moved in the last bits.
  double rk4_rotation_limit = 0.5;
  bool IsValid(std::string* why = nullptr) const;
};

// The hybrid simulator: CVODE (root finding for the mode events and the stop event) or
// RK4 (events located inside the step on the Hermite interpolant, then re-stepped).
class HybridIntegrator final : public BallSimulator {
 public:
  HybridIntegrator(const Model& model, const HybridOptions& options);
  ~HybridIntegrator();
  HybridIntegrator(const HybridIntegrator&) = delete;
  HybridIntegrator& operator=(const HybridIntegrator&) = delete;

  // A rolling start (the BallSimulator contract); the mode is then resolved under the
  // command last set (a state whose rolling contact force is not feasible starts sliding
  // or flying). A reused simulator keeps its last command: set the one the new run starts
  // with first (set_control(u, time()), as GoalTask::reset does with u = 0).
  void reset(const StateVector& x, double t = 0.0) override;
  // Any hybrid state in a given mode (z = R and v_z = 0 are imposed in contact modes).
  void reset_hybrid(const HybridVector& x, ContactMode mode, double t = 0.0);
  void set_control(double u, double t_hold) override;
  bool advance(double t_target, const StopFunction* stop = nullptr) override;

  const StateVector& state() const override { return x11_; }
  double time() const override { return t_; }
  double control() const override { return u_; }
  const ContactEvents& contact_events() const override { return events_; }
  const Model& model() const override { return model_; }

  CentreMotion centre_motion() const override;
  ContactForce floor_force() const override;  // contact() of the current mode
  double model_energy() const override;       // hybrid_energy of hybrid_state()

  const HybridVector& hybrid_state() const { return x_; }
  ContactMode mode() const { return mode_; }
  // The contact quantities of the current mode at the current state.
  HybridContact contact() const;
  long rhs_evaluations() const override { return n_rhs_; }
  const HybridOptions& options() const { return options_; }
  HybridIntegrator* hybrid_lane_integrator() override {
    return options_.integrator.method == IntegrationMethod::kRk4 ? this : nullptr;
  }

  // RK4's advance() in parts, for the SIMD lanes (dynamics/lanes.hpp), with the protocol
  // of Integrator::begin_advance: while the ball rolls, the pending stages are reduced
  // states whose right-hand side is the rolling model's own (state_derivative), which the
  // lanes evaluate several at a time; sliding and flight phases, the event location and
  // the transitions run inside begin_advance() / feed_stage() on the scalar path.
  // advance() (RK4) is this loop with the scalar state_derivative, so both give the same
  // bits. Stages 0 (the step start of a re-planned span) and 4 (the step end, where the
  // events are read) want the contact force too.
  void begin_advance(double t_target, const StopFunction* stop = nullptr);
  const StateVector* pending_stage(bool* with_contact = nullptr) {  // inline: per stage
    if (!rk4_.active) return nullptr;
    if (with_contact) *with_contact = rk4_.stage == 0 || rk4_.stage == 4;
    if (rk4_.xs_deferred) rk4_stage1_state();
    return &rk4_.xs;
  }
  void feed_stage(const StateVector& x_dot, const ContactForce* cf = nullptr);
  bool advance_result() const { return rk4_.hit; }

  // Whole rolling steps in structure-of-arrays lanes (dynamics/lanes.cpp): once a rolling
  // step has begun (rk4_step_begun(): stage 1 pending), the lanes may take its stages 1-4
  // themselves from the step's start hybrid_state(), its first stage rk4_first_stage()
  // and rk4_step_size(), with feed_stage's arithmetic entry by entry, and hand over the
  // step's end: x1 and f1 = the derivative there on the entries that move while rolling
  // (kLaneEntries; element j at x1[j * kLaneStride]), the motor torque tau and the contact
  // force F_C there. The step then ends as feed_stage's stage 4 ends it (events, the next
  // step begun, transitions). Returns true when the next step of the same span has begun
  // from x1 with f1 as its first stage and the same step size (the lanes go on from their
  // own copy); otherwise the integrator's state is to be read again.
  static constexpr int kLaneEntries = 14;
  static constexpr int kLaneIndex[kLaneEntries] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10,
                                                   kVx, kVy, kWorkMotor};
  bool rk4_step_begun() const { return rk4_.active && rk4_.stage == 1; }
  double rk4_step_size() const { return rk4_.h; }
  const HybridVector& rk4_first_stage() const { return rk4_.k1; }
  // The lanes' tick start (dynamics/lanes.hpp, begin_lanes): the rolling derivative x_dot
  // and contact force cf at the reduced state x under the command u, computed outside
  // (several at a time) and offered before begin_advance(). Wherever the restart check
  // (resolve_mode) or a span's first stage needs exactly that state and command (bit for
  // bit), it takes them instead of computing them (the lanes' kernel gives the scalar
  // bits); anywhere else they are not used. begin_advance() withdraws the offer. With
  // has_pivot, pivot is the last LDL^T pivot of the mass matrix at x (the kernel's, the
  // bits of ldlt_last_pivot4 there), which sizes a rolling span's steps started at x
  // (stiffness_limited_step_from_pivot) instead of a mass matrix of its own.
  void offer_rolling_stage(const StateVector& x, double u, const StateVector& x_dot,
                           const ContactForce& cf, bool has_pivot = false, double pivot = 0.0);
  // finite: every one of the 2 x kLaneEntries numbers handed over is finite.
  bool end_lane_step(const double* x1, const double* f1, double tau, const Vec3& F_C, bool finite);
  static constexpr int kLaneStride = 4;  // end_lane_step's stride (the lanes' width)

 private:
  struct Cvode;
  // One RK4 advance in progress: spans planned as in the rolling integrator (equal steps,
  // stiffness-limited at the span's start), re-planned after every event. The stage
  // sequence of a span: 0 = k1 at its start, then per step 1-3 = k2..k4 and 4 = the step
  // end (the next step's k1). active: the advance is not complete (while rolling, the
  // stage pending is xs; otherwise xs17, evaluated inside).
  struct Rk4Run {
    bool active = false, hit = false;
    const StopFunction* stop = nullptr;
    int n = 0, i = 0, stage = 0;
    double h = 0.0, t_target = 0.0, t0 = 0.0, t1 = 0.0;
    double t_span_end = 0.0;  // t_target, or the end of the interval being refined
    double g0[4] = {1.0, 1.0, 1.0, 1.0};
    int stuck = 0;
    // The span's step before refinement, min(rk4_step, rk4_stiffness_limit / lambda) with
    // lambda the stiffness estimate at the span's start.
    double h_base = 0.0;
    // Step rejection (docs/dynamics.md §12.2): a step with an inner sliding stage past the
    // lift-off (N < 0) or stick boundary (the slip reversed against the step's reference)
    // or at the Painleve margin (D of (H5)), or with a non-finite end, is rejected and the
    // interval it covered [t0, t1] is re-done at half that step; the steps after that
    // interval are planned at the step before the rejection again. Nested: level L steps
    // are h_base / 2^L, fine_end[L - 1] the end of the interval refined at level L; at level
    // kMaxLevel (rk4_step / 64) a step is accepted, its events located, except that a stage
    // at the Painleve margin there resolves the Painleve rule at the step's start. An event
    // re-plans at level 0.
    static constexpr int kMaxLevel = 6;
    int level = 0;
    double fine_end[kMaxLevel] = {};
    // Re-resolutions of the mode at one instant without an event (rk4_restart_here).
    int restarts = 0;
    double t_restart = -std::numeric_limits<double>::infinity();
    HybridVector xs17 = HybridVector::Zero(), k1 = HybridVector::Zero(),
                 k2 = HybridVector::Zero(), k3 = HybridVector::Zero(),
                 k4 = HybridVector::Zero(), x1 = HybridVector::Zero();
    HybridContact c0;
    StateVector xs = StateVector::Zero();
    // A rolling step's stage-1 state x_ + (h/2) k1 is formed only when it is asked for
    // (pending_stage): the structure-of-arrays lanes form it themselves, and most rolling
    // steps begin there.
    bool xs_deferred = false;
  };
  // The held command covers t_target (else invalid_argument); after a command change the
  // quaternion is renormalized and the mode re-resolved (both advance paths start so).
  void check_target_and_restart(double t_target);
  bool advance_cvode(double t_target, const StopFunction* stop);
  // The RK4 state machine (Rk4Run): the next span or the end of the advance (fresh: from a
  // new state, with its stiffness estimate and k1; otherwise from a step end whose k1 and
  // the span's h_base are kept, after a rejection or at the end of a refined interval); a
  // rejected step; a step's start; a stage's derivative; the non-rolling stages evaluated
  // here until a rolling one is pending or the advance is over.
  void rk4_next_span(bool fresh = true);
  void rk4_reject();
  // Counts re-resolutions at (nearly) one instant; false beyond kMaxEventsAtOneTime.
  bool rk4_restart_here();
  // RK4's stick test of a sliding contact c: stick_within rk4_stick_steps * rk4_step.
  bool rk4_stick_reachable(const HybridContact& c) const;
  // resolve_mode() at t_, then re-plan the rest of the advance at the unrefined step.
  void rk4_resolve_and_replan();
  // g_end: the event values of the step that ended here, if known (rolling, flight reuse them).
  void rk4_begin_step(const double* g_end = nullptr);
  void rk4_begin_step_rest(const double* g_end);  // (all but the rolling case with g_end)
  void rk4_stage1_state();  // rk4_.xs of a rolling step begun (xs_deferred)
  // An accepted step whose end is in x_, rk4_.k1 and rk4_.c0 (g1: its event values): the
  // time, then the next step of the span (true), or the next span or the advance's end.
  // The accept branch of both step ends (rk4_end_step and the lanes' end_lane_step).
  bool rk4_accept(const double* g1);
  void rk4_feed(const HybridVector& x_dot, const HybridContact* c);
  void rk4_end_step(const HybridVector& f1, const HybridContact& c1);
  void rk4_run_scalar();
  // The next stage's state: the reduced part only while rolling (what the lanes read; the
  // other six entries are not needed for a rolling right-hand side), all 17 otherwise.
  template <class Expr>
  void rk4_stage_state(const Expr& x) {
    if (mode_ == ContactMode::kRolling) {
      rk4_.xs = x.template head<11>();
    } else {
      rk4_.xs17 = x;
    }
    rk4_.xs_deferred = false;
  }
  // Event values (all crossings are from > 0 to <= 0): 0 lift-off / touchdown, 1 friction
  // limit / stick, 2 Painleve (sliding), 3 the stop function.
  void event_values(const HybridVector& x, const HybridContact& c, const StopFunction* stop,
                    double g[4]) const;
  // Applies the transitions the state calls for (bounded number of passes).
  void resolve_mode(double t);
  void enter(ContactMode mode, double t);
  void sync();  // x11_ from x_, quaternion normalized, contact constraint imposed
  void painleve_at(double t);
  void resolve_painleve(double t);  // the Painleve rule of sliding (flight or a stick)
  void stick_impulse(double t);     // plastic stick onto rolling (touchdown())

  const Model& model_;
  HybridOptions options_;
  HybridVector x_ = HybridVector::Zero();
  StateVector x11_ = StateVector::Zero();
  ContactMode mode_ = ContactMode::kRolling;
  Vec2 slip_hint_ = Vec2::UnitX();  // slip direction while |v_C| ~ 0 and the stick test's reference
  // CVODE: the slide was (re)started with the slip at or below stick_speed (a slip start
  // from rest): its stick event also fires where the rolling force re-enters the cone.
  bool slip_from_rest_ = false;
  double t_ = 0.0, u_ = 0.0, t_hold_ = 0.0;
  // The instant the last slide started from rolling (friction limit), and an instant at which
  // such a slide ended in the Painleve rule's stick before it had any extent: the rolling
  // mode does not start it again then (resolve_painleve; docs/dynamics.md §12.2).
  double t_slip_start_ = -std::numeric_limits<double>::infinity();
  double t_keep_rolling_ = -std::numeric_limits<double>::infinity();
  bool need_restart_ = true;
  ContactEvents events_;
  long n_rhs_ = 0;
  Rk4Run rk4_;
  // offer_rolling_stage's values (valid until begin_advance returns).
  struct RollingOffer {
    bool valid = false;
    double u = 0.0;
    StateVector x, x_dot;
    ContactForce cf;
    bool has_pivot = false;
    double pivot = 0.0;
  } offer_;
  bool offered(const StateVector& x) const;  // the offer is at x (bitwise) and u_
  std::unique_ptr<Cvode> cv_;
  friend struct HybridCallbacks;
};

// The analytic simulator options.contact selects: the rolling Integrator, or the hybrid
// one (default event thresholds) on the same integrator options. Both run in the RK4
// lanes of dynamics/lanes.hpp (the hybrid one in its rolling phases).
std::unique_ptr<BallSimulator> make_analytic_simulator(const Model& model,
                                                       const IntegratorOptions& options);

}  // namespace fizzy
