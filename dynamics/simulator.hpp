#pragma once
// The interface every simulator backend offers to the task, the controllers and the
// evaluation harness: the analytic Integrator (dynamics/integrator.hpp) and the MuJoCo
// reference (validation/). States are always in the reduced convention of
// dynamics/rolling_ball.hpp, whatever the backend stores internally.
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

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
// The contact model a settings or options record names (a checkpoint's settings, a proxy's
// or a training record): its "contact", written only when not rolling, so absent (as in every
// file from before the hybrid model, and a record that is not an object) reads as rolling,
// whatever kTaskContactModel is now. A value other than "rolling" or "hybrid" is an
// InputError naming `where` (the record and its file), the field and the allowed values.
ContactModel recorded_contact(const nlohmann::json& record, std::string_view where);
// recorded_contact's `where` for a resumed run: "--resume: 'FILE' RECORD", the run's file and
// the record inside it ("settings", "config", "settings.objective.training"). The one wording
// of every command that resumes (calibrate, codesign, optimize, train, study proxy-fidelity).
std::string resume_record_where(const std::filesystem::path& file, std::string_view record);
// A resumed run keeps the contact model it was started under: `asked` (the --contact given,
// or the recorded one when none was) other than `recorded` is an InputError naming both and
// how to resume the run in `run_dir`. The one wording of every command that resumes.
void require_recorded_contact(ContactModel asked, ContactModel recorded, std::string_view run_dir);
// Both for a run whose `file` holds its "settings" record (calibrate, codesign, study
// proxy-fidelity): the model read there (a malformed one named with the file), then the
// refusal of another. Called before the other settings are compared: the model in its own line.
void require_resumed_contact(ContactModel asked, const nlohmann::json& settings,
                             const std::filesystem::path& file, std::string_view run_dir);
// The contact model of the goal-reaching task, in this one place (docs/dynamics.md §12.4,
// docs/architecture.md): the task's integrators (rollout_integrator(), proxy_integrator() in
// controllers/evaluation.hpp, hence the evaluation harness, the design-search proxy, the
// learning env), every `fizzy` command's `--contact` default and the Python module's use it.
// The hybrid model met issue 15's two conditions (tracks MuJoCo, proxy <= 1.5x rolling).
// IntegratorOptions{} itself stays the integrator of the reduced rolling model, and a file
// written without a "contact" field (before the hybrid model) means rolling.
inline constexpr ContactModel kTaskContactModel = ContactModel::kHybrid;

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

// What a backend with contact physics of its own (MuJoCo's soft contact) measured since
// reset(), beyond the reduced state: the quantities the rolling constraint rules out.
struct ContactStats {
  long steps = 0;
  double max_slip_speed = 0.0;     // m/s, horizontal speed of the shell point at the contact
  double slip_distance = 0.0;      // m, integral of that speed over time
  double max_hop = 0.0;            // m, max of z_O - R over time (> 0: above rolling height)
  double airborne_time = 0.0;      // s with no active contact or N <= 0
  double max_depth = 0.0;          // m, max of R - z_O (soft-contact sink)
};

// Such a backend's measurement at its current data (BallSimulator::measured_contact).
struct MeasuredContact {
  double slip_speed = 0.0;  // m/s, contact-point slip speed now
  double hop = 0.0;         // m, z_O - R now
  double energy = 0.0;      // J, the backend's own energy (its own height and velocity of O)
  ContactStats stats;       // since reset()
};

class Integrator;        // dynamics/integrator.hpp
class HybridIntegrator;  // dynamics/hybrid_ball.hpp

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
  // The floor force at the contact now (its normal and friction_ratio feed the contact
  // columns of `fizzy simulate`): by default the reduced model's contact_force (D5) at
  // state() under control(); the hybrid model's of its current mode; MuJoCo's measured one.
  virtual ContactForce floor_force() const { return contact_force(model(), state(), control()); }
  // Energy of the analytic model at the current state: the reduced model's energy() by
  // default (MuJoCo too: of its projected state), the hybrid model's (height and velocity
  // of O included) for the hybrid simulator. MuJoCo's own is in measured_contact().
  virtual double model_energy() const { return energy(model(), state()); }
  // What a backend with contact physics of its own measured (MuJoCo); none by default, the
  // analytic models keep or resolve the contact themselves.
  virtual std::optional<MeasuredContact> measured_contact() const { return std::nullopt; }
  // Right-hand-side evaluations since construction; 0 for a backend that does not count
  // them (MuJoCo).
  virtual long rhs_evaluations() const { return 0; }
  // The rolling analytic Integrator itself, whose RK4 steps controllers/lanes.hpp batches
  // in SIMD lanes; nullptr for every other backend (hybrid, MuJoCo).
  virtual Integrator* lane_integrator() { return nullptr; }
  // The hybrid contact simulator on RK4, whose rolling phases run in the same lanes;
  // nullptr for every other backend.
  virtual HybridIntegrator* hybrid_lane_integrator() { return nullptr; }
};

}  // namespace fizzy
