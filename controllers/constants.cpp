#include "controllers/constants.hpp"

#include <cmath>
#include <filesystem>

#include "common/error.hpp"
#include "common/io.hpp"

namespace fizzy {

nlohmann::json ModelConstants::ToJson() const { return json_fields::fields_to_json(*this); }

ModelConstants ModelConstants::FromJson(const nlohmann::json& j, const std::string& where) {
  ModelConstants c;
  json_fields::fields_from_json(j, where, c);
  std::string why;
  if (!c.IsValid(&why)) throw InputError(where + ": " + why);
  return c;
}

bool ModelConstants::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(std::isfinite(tau_max) && tau_max > 0)) return fail("tau_max must be > 0");
  if (!(std::isfinite(no_load_speed) && no_load_speed > 0)) return fail("no_load_speed must be > 0");
  return vmc().IsValid(why);
}

VmcOptions ModelConstants::vmc(VmcOptions v, VmcGiven given) const {
  if (!given.K) v.K = K;
  if (!given.epsilon) v.epsilon = epsilon;
  if (!given.carrot) v.carrot = carrot;
  return v;
}

std::array<double, kNumConstants> constants_vector(const ModelConstants& c) {
  return {c.tau_max, c.no_load_speed, c.K, c.epsilon, c.carrot};
}

ModelConstants constants_from_vector(const std::array<double, kNumConstants>& v) {
  ModelConstants c;
  c.tau_max = v[0];
  c.no_load_speed = v[1];
  c.K = v[2];
  c.epsilon = v[3];
  c.carrot = v[4];
  return c;
}

ModelConstants constants_preset(const std::string& name) {
  if (name == "spec") return ModelConstants{};
  if (name == "paper-calibrated") {
    // `fizzy calibrate --out paper_s1 --trials 500 --seed 1 --population 12 --generations 40
    // --threads 1`, resumed with `--resume paper_s1 --generations 60` (docs/calibration.md):
    // the lowest objective of 795 candidates (F = 85.6; the SPEC set scores 62,675 on the
    // same trials). Not within the rows' sampling error, so not the default.
    return constants_from_vector({0.14537320341121163, 10.278097530986937, 98.79798426245958,
                                  0.5715617194905206, 0.7386889923252846});
  }
  if (!std::filesystem::is_regular_file(name)) {
    throw InputError("--constants: '" + name + "' is neither a preset (" + kConstantsPresetNames +
                     ") nor a file");
  }
  const nlohmann::json j = read_json_file(name);
  // A calibration.json (fizzy calibrate) carries its fit under "constants".
  if (j.is_object() && j.contains("constants")) return ModelConstants::FromJson(j.at("constants"), "constants");
  return ModelConstants::FromJson(j, "constants");
}

}  // namespace fizzy
