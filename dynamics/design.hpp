#pragma once
// The Fizzy design: physical parameters of shell, axle, block and motor (SPEC §2).
//
// A Design is plain data as the user writes it (JSON "design" object). It is checked by
// validate() and turned into a const Model (dynamics/model.hpp) that also holds the
// derived inertias; nothing is ever simulated from an unchecked Design.
#include <array>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace fizzy {

enum class ShellInertia { kSolid, kThin };  // 2/5 m R^2 (MuJoCo sphere) or 2/3 m R^2

struct Design {
  // Geometry and masses (SI). The six optimized parameters are m_s, m_a, m_b, a, r, b.
  double R = 0.1;      // shell radius, m
  double m_s = 0.150;  // shell mass, kg
  double m_a = 0.027;  // axle (slender rod along e1 at b*e2) mass, kg
  double m_b = 0.150;  // block point mass, kg
  double a = 0.0136;   // block offset along the axle, m
  double r = 0.0316;   // block distance from the axle, m
  double b = 0.0248;   // axle distance from the shell centre, m
  ShellInertia shell_inertia = ShellInertia::kSolid;

  // Motor. tau = tau_max*u (ideal source) when no_load_speed is absent; otherwise the DC
  // model tau = clip(tau_max*(u - phidot/no_load_speed), -tau_max, tau_max).
  double tau_max = 0.2;                 // N m
  std::optional<double> no_load_speed;  // rad/s
  double motor_damping = 0.0;           // viscous, N m s/rad (tau -= c*phidot)
  // A locked (braked) motor holds phi fixed: the ball is one rigid unbalanced body.
  // Used for the analytic rigid-ball checks; not a SPEC field of the presets.
  bool motor_locked = false;

  // Environment.
  double mu = 1.0;   // floor friction coefficient (monitor; the hybrid model's Coulomb law)
  // Impact restitution of the hybrid contact model (dynamics/hybrid_ball.hpp), in [0, 1]:
  // 0 is a plastic touchdown.
  double restitution = 0.0;
  double g = 9.81;   // gravity, m/s^2
};

// The six design parameters in optimizer order, with the paper's Table III bounds.
inline constexpr int kNumDesignParams = 6;
inline constexpr std::array<const char*, kNumDesignParams> kDesignParamNames = {
    "m_s", "m_a", "m_b", "a", "r", "b"};
inline constexpr std::array<double, kNumDesignParams> kDesignLower = {0.05, 0.01, 0.05,
                                                                      0.0,  0.01, 0.0};
inline constexpr std::array<double, kNumDesignParams> kDesignUpper = {0.5,  0.2,  0.3,
                                                                      0.04, 0.05, 0.05};
using DesignParams = std::array<double, kNumDesignParams>;

DesignParams design_params(const Design& d);
Design with_design_params(Design base, const DesignParams& theta);

// The motor constants the paper did not publish, as a --constants preset gives them to the
// design presets (controllers/constants.hpp; docs/calibration.md). Defaults: SPEC §2.
struct MotorConstants {
  double tau_max = 0.2;         // N m
  double no_load_speed = 20.0;  // rad/s
};

// "original" or "optimized" (paper Table II, SI), DC motor with `motor`'s tau_max and
// no_load_speed (default 0.2 N m, 20 rad/s). Throws InputError for an unknown name.
Design preset_design(const std::string& name, const MotorConstants& motor = {});

// Throws InputError naming the field and the rule when the design is non-physical:
// non-finite numbers, non-positive masses, R or r, negative a or b, b >= R, the block
// able to leave the shell (sqrt(a^2 + (b + r)^2) >= R), non-positive tau_max or
// no_load_speed, negative damping or mu, restitution outside [0, 1], non-positive g.
void validate(const Design& d);
// The rule validate() would name (without the "non-physical design: " prefix), or "" when
// the design is physical: for callers that skip non-physical designs rather than fail.
std::string design_error(const Design& d);

// Block reach from the centre: max over phi of |P| = sqrt(a^2 + (b + r)^2).
double block_reach(const Design& d);

// JSON in the SPEC §7 form: either all of R, m_s, m_a, m_b, a, r, b, tau_max (plus
// optional shell_inertia, no_load_speed, motor_damping, mu, restitution, g, motor_locked), or
// "preset" with any of those as overrides. Unknown keys and wrong types are errors.
// `where` names the object in error messages ("design").
// A "preset" object takes `motor`'s constants unless it overrides tau_max / no_load_speed
// itself; an explicit design (no "preset") is complete and keeps its own motor fields.
Design design_from_json(const nlohmann::json& j, const std::string& where = "design",
                        const MotorConstants& motor = {});
nlohmann::json design_to_json(const Design& d);

// --design argument: a preset name or a JSON file holding a design object (or an object
// with a "design" field, as `fizzy optimize` writes). Validated. A preset name, or a file's
// "preset" object, gets `motor`'s constants; a file's explicit motor fields win.
Design load_design_arg(const std::string& arg, const MotorConstants& motor = {});

}  // namespace fizzy
