#pragma once
// The interface every simulator backend offers to the task, the controllers and the
// evaluation harness: the analytic Integrator (dynamics/integrator.hpp) and the MuJoCo
// reference (validation/). States are always in the reduced convention of
// dynamics/rolling_ball.hpp, whatever the backend stores internally.
#include <functional>
#include <limits>
#include <string>

#include "dynamics/model.hpp"
#include "dynamics/rolling_ball.hpp"

namespace fizzy {

// The contact modes of the hybrid model (dynamics/hybrid_ball.hpp). A backend without
// them (the reduced rolling model) is always rolling.
enum class ContactMode { kRolling = 0, kSliding = 1, kFlight = 2 };
std::string to_string(ContactMode m);  // "rolling", "sliding", "flight"

// Which analytic model `--contact` selects: the reduced rolling model, which only flags
// where a real ball would hop or skid, or the hybrid model, which does (docs/dynamics.md
// §12). The factory is make_analytic_simulator (dynamics/hybrid_ball.hpp).
enum class ContactModel { kRolling, kHybrid };
// "rolling" | "hybrid"; anything else is an InputError naming the allowed values.
ContactModel parse_contact_model(const std::string& name);
std::string to_string(ContactModel m);

// The motion of the shell centre O that the reduced state leaves out: the contact mode,
// the height z of O and its velocity v_O (world). Rolling: z = R, v_O = w x R e_z.
struct CentreMotion {
  ContactMode mode = ContactMode::kRolling;
  double z = 0.0;
  Vec3 v = Vec3::Zero();
};

// What the contact monitor saw since the last reset().
struct ContactEvents {
  static constexpr double kNever = std::numeric_limits<double>::quiet_NaN();
  bool lift_off = false;           // N <= 0 occurred
  double lift_off_time = kNever;   // first time it did
  bool friction_exceeded = false;  // |F_t| > mu N occurred
  double friction_time = kNever;
  double min_normal = std::numeric_limits<double>::infinity();  // over checked states, N
  double max_friction_ratio = 0.0;
  // The hybrid contact model (dynamics/hybrid_ball.hpp) switches mode where the rolling
  // model would flag: lift_off / friction_exceeded then mean "entered flight / sliding".
  // It also reports the time spent in each mode, the impacts, and the Painleve-type
  // configurations it met (no or two consistent sliding contact forces). Zero otherwise.
  double time_rolling = 0.0, time_sliding = 0.0, time_flight = 0.0;  // s
  long impacts = 0;      // touchdowns resolved by the impact law
  long transitions = 0;  // mode changes
  bool painleve = false;
  double painleve_time = kNever;
  bool any() const { return lift_off || friction_exceeded; }
};

// A scalar function of the state; integration stops at its first downward zero crossing
// (from positive to non-positive), e.g. distance-to-goal minus radius.
using StopFunction = std::function<double(const StateVector&)>;

class BallSimulator {
 public:
  virtual ~BallSimulator() = default;
  // Sets the state at time t (quaternion normalized) and clears the contact record.
  virtual void reset(const StateVector& x, double t = 0.0) = 0;
  // Holds command u in [-1, 1] from now until t_hold (the next possible change).
  virtual void set_control(double u, double t_hold) = 0;
  // Integrates to t_target <= t_hold. With `stop`, returns true if its zero was crossed,
  // leaving time() at the crossing; otherwise returns false at t_target.
  virtual bool advance(double t_target, const StopFunction* stop = nullptr) = 0;

  virtual const StateVector& state() const = 0;
  virtual double time() const = 0;
  virtual double control() const = 0;
  virtual const ContactEvents& contact_events() const = 0;
  virtual const Model& model() const = 0;
  // Mode, height and velocity of O now; by default those of rolling at state().
  virtual CentreMotion centre_motion() const {
    const double R = model().design().R;
    const StateVector& x = state();
    CentreMotion c;
    c.z = R;
    c.v = Vec3(R * x[kWy], -R * x[kWx], 0.0);
    return c;
  }
};

}  // namespace fizzy
