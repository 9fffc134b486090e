#pragma once
// The five constants the paper did not publish (docs/calibration.md): the motor's stall
// torque tau_max and no-load speed, and VMC's K, epsilon and carrot. A named set of them is
// a `--constants` preset:
//   spec               the SPEC's choice (SPEC §2 motor, docs/vmc.md sweep for VMC);
//   paper-calibrated   fitted by `fizzy calibrate` to the paper's two VMC rows of Table I
//                      (the run, its command and seed: docs/calibration.md);
// or a JSON file holding the five numbers (an object with them, or a calibration.json,
// whose "constants" field is used).
//
// tau_max / no_load_speed go to the design presets (MotorConstants, dynamics/design.hpp):
// a design file's own explicit motor fields win. K / epsilon / carrot go to VmcOptions:
// explicit --vmc-* flags win.
#include <array>
#include <string>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/design.hpp"

namespace fizzy {

// Which of VMC's three constants an explicit option set (a --vmc-* flag, a Python keyword).
struct VmcGiven {
  bool K = false, epsilon = false, carrot = false;
};

struct ModelConstants {
  double tau_max = MotorConstants{}.tau_max;              // N m, motor stall torque
  double no_load_speed = MotorConstants{}.no_load_speed;  // rad/s
  double K = VmcOptions{}.K;                              // VMC nominal stiffness
  double epsilon = VmcOptions{}.epsilon;                  // VMC singularity epsilon, (0, 1)
  double carrot = VmcOptions{}.carrot;                    // m, VMC carrot reach

  static constexpr auto Fields() {
    using F = ModelConstants;
    using json_fields::field;
    return std::tuple{field("tau_max", &F::tau_max), field("no_load_speed", &F::no_load_speed),
                      field("K", &F::K), field("epsilon", &F::epsilon), field("carrot", &F::carrot)};
  }
  nlohmann::json ToJson() const;
  // Reads the fields present over the defaults (unknown keys refused), then IsValid.
  static ModelConstants FromJson(const nlohmann::json& j, const std::string& where = "constants");
  // Positive finite tau_max, no_load_speed, K and carrot; epsilon in (0, 1).
  bool IsValid(std::string* why = nullptr) const;

  MotorConstants motor() const { return {tau_max, no_load_speed}; }
  // The one rule for VMC's options under the constants: `explicit_options` with K, epsilon
  // and carrot replaced by these constants' unless `given` says the option was set
  // explicitly (an explicit option wins, as --vmc-* flags win over --constants); stiffen
  // kept. The caller checks IsValid (its error names its own flags or keywords).
  VmcOptions vmc(VmcOptions explicit_options = {}, VmcGiven given = {}) const;
};

// The constants in a fixed order (the calibration's parameter vector) and back.
inline constexpr int kNumConstants = 5;
inline constexpr std::array<const char*, kNumConstants> kConstantNames = {
    "tau_max", "no_load_speed", "K", "epsilon", "carrot"};
std::array<double, kNumConstants> constants_vector(const ModelConstants& c);
ModelConstants constants_from_vector(const std::array<double, kNumConstants>& v);

// "spec", "paper-calibrated" or a JSON file (see above). InputError naming the argument
// and the allowed names otherwise.
ModelConstants constants_preset(const std::string& name_or_file);
inline constexpr const char* kConstantsPresetNames = "spec, paper-calibrated";

}  // namespace fizzy
