#include "dynamics/design.hpp"

#include <cmath>
#include <filesystem>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/json_fields.hpp"
#include "common/paper.hpp"

namespace fizzy {

DesignParams design_params(const Design& d) { return {d.m_s, d.m_a, d.m_b, d.a, d.r, d.b}; }

Design with_design_params(Design base, const DesignParams& t) {
  base.m_s = t[0];
  base.m_a = t[1];
  base.m_b = t[2];
  base.a = t[3];
  base.r = t[4];
  base.b = t[5];
  return base;
}

Design preset_design(const std::string& name, const MotorConstants& motor) {
  Design d;  // defaults are the original design; the preset DC motor from `motor`
  d.tau_max = motor.tau_max;
  d.no_load_speed = motor.no_load_speed;
  if (name == "original") return d;
  if (name == "optimized") {
    return with_design_params(d, paper::kTableIIOptimized);
  }
  throw InputError("unknown design preset '" + name + "' (allowed: original, optimized)");
}

double block_reach(const Design& d) { return std::hypot(d.a, d.b + d.r); }

// The rules are checked in order and the first one broken is reported, so that validate()
// and the non-throwing check of the design search give the same message.
std::string design_error(const Design& d) {
  std::string why;
  auto require = [&why](bool ok, const std::string& msg) {
    if (!ok && why.empty()) why = msg;
  };
  const std::pair<const char*, double> all[] = {
      {"R", d.R},   {"m_s", d.m_s}, {"m_a", d.m_a},         {"m_b", d.m_b},
      {"a", d.a},   {"r", d.r},     {"b", d.b},             {"tau_max", d.tau_max},
      {"mu", d.mu}, {"g", d.g},     {"motor_damping", d.motor_damping},
      {"restitution", d.restitution}};
  for (const auto& [name, v] : all) require(std::isfinite(v), std::string(name) + " must be finite");
  require(d.R > 0, "R must be > 0");
  require(d.m_s > 0, "m_s must be > 0");
  require(d.m_a > 0, "m_a must be > 0");
  require(d.m_b > 0, "m_b must be > 0");
  require(d.r > 0, "r must be > 0");
  require(d.a >= 0, "a must be >= 0");
  require(d.b >= 0, "b must be >= 0");
  require(d.b < d.R, "b must be < R (the axle must lie inside the shell)");
  require(block_reach(d) < d.R,
          "the block can leave the shell: sqrt(a^2 + (b + r)^2) must be < R");
  require(d.tau_max > 0, "tau_max must be > 0");
  require(d.motor_damping >= 0, "motor_damping must be >= 0");
  require(d.mu >= 0, "mu must be >= 0");
  require(d.restitution >= 0 && d.restitution <= 1, "restitution must be in [0, 1]");
  require(d.g > 0, "g must be > 0");
  if (d.no_load_speed) {
    require(std::isfinite(*d.no_load_speed), "no_load_speed must be finite");
    require(*d.no_load_speed > 0, "no_load_speed must be > 0");
  }
  return why;
}

void validate(const Design& d) {
  const std::string why = design_error(d);
  if (!why.empty()) throw InputError("non-physical design: " + why);
}

Design design_from_json(const nlohmann::json& j, const std::string& where,
                        const MotorConstants& motor) {
  namespace jf = json_fields;
  jf::check_keys(j, where,
                 {"preset", "R", "m_s", "m_a", "m_b", "a", "r", "b", "tau_max", "shell_inertia",
                  "no_load_speed", "motor_damping", "mu", "restitution", "g", "motor_locked"});
  Design d;
  const bool has_preset = j.contains("preset");
  if (has_preset) {
    d = preset_design(jf::string(j, where, "preset"), motor);
  } else {
    d.no_load_speed.reset();  // an explicit design is an ideal source unless it says so
  }
  struct Field {
    const char* key;
    double* dst;
  };
  const Field fields[] = {{"R", &d.R}, {"m_s", &d.m_s}, {"m_a", &d.m_a}, {"m_b", &d.m_b},
                          {"a", &d.a}, {"r", &d.r},     {"b", &d.b},     {"tau_max", &d.tau_max}};
  for (const auto& f : fields) {
    *f.dst = has_preset ? jf::optional_number(j, where, f.key).value_or(*f.dst)
                        : jf::number(j, where, f.key);
  }
  if (auto v = jf::optional_number(j, where, "no_load_speed")) d.no_load_speed = *v;
  if (auto v = jf::optional_number(j, where, "motor_damping")) d.motor_damping = *v;
  if (auto v = jf::optional_number(j, where, "mu")) d.mu = *v;
  if (auto v = jf::optional_number(j, where, "restitution")) d.restitution = *v;
  if (auto v = jf::optional_number(j, where, "g")) d.g = *v;
  if (j.contains("shell_inertia")) {
    const std::string s = jf::string(j, where, "shell_inertia");
    if (s == "solid") {
      d.shell_inertia = ShellInertia::kSolid;
    } else if (s == "thin") {
      d.shell_inertia = ShellInertia::kThin;
    } else {
      throw InputError("'" + jf::join(where, "shell_inertia") + "' must be \"solid\" or \"thin\"");
    }
  }
  if (j.contains("motor_locked")) {
    if (!j.at("motor_locked").is_boolean()) {
      throw InputError("'" + jf::join(where, "motor_locked") + "' must be true or false");
    }
    d.motor_locked = j.at("motor_locked").get<bool>();
  }
  validate(d);
  return d;
}

nlohmann::json design_to_json(const Design& d) {
  nlohmann::json j = {{"R", d.R},     {"m_s", d.m_s}, {"m_a", d.m_a}, {"m_b", d.m_b},
                      {"a", d.a},     {"r", d.r},     {"b", d.b},     {"tau_max", d.tau_max},
                      {"mu", d.mu},   {"g", d.g},
                      {"shell_inertia", d.shell_inertia == ShellInertia::kThin ? "thin" : "solid"}};
  if (d.no_load_speed) j["no_load_speed"] = *d.no_load_speed;
  if (d.motor_damping != 0.0) j["motor_damping"] = d.motor_damping;
  if (d.restitution != 0.0) j["restitution"] = d.restitution;
  if (d.motor_locked) j["motor_locked"] = true;
  return j;
}

Design load_design_arg(const std::string& arg, const MotorConstants& motor) {
  if (arg == "original" || arg == "optimized") return preset_design(arg, motor);
  if (!std::filesystem::exists(arg)) {
    throw InputError("--design: '" + arg + "' is neither a preset (original, optimized) nor a file");
  }
  const nlohmann::json j = read_json_file(arg);
  if (j.is_object() && j.contains("design")) return design_from_json(j.at("design"), "design", motor);
  return design_from_json(j, "design", motor);
}

}  // namespace fizzy
