#include "learning/policy.hpp"

#include <stdexcept>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/json_fields.hpp"

namespace fizzy::learning {

nlohmann::json vector_to_json(const Vector& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

Vector vector_from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array()) throw InputError("'" + where + "' must be an array of numbers");
  Vector v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number()) throw InputError("'" + where + "' must be an array of numbers");
    v[static_cast<Eigen::Index>(i)] = j[i].get<double>();
  }
  return v;
}

Policy::Policy(std::string algorithm, std::string env, Network actor, ObsNormalizer normalizer,
               Vector action_low, Vector action_high, bool squashed)
    : algorithm_(std::move(algorithm)),
      env_(std::move(env)),
      actor_(std::move(actor)),
      normalizer_(std::move(normalizer)),
      low_(std::move(action_low)),
      high_(std::move(action_high)),
      squashed_(squashed) {
  if (low_.size() != high_.size() || low_.size() < 1 || actor_.output_dim() < low_.size()) {
    throw InputError("policy: action bounds do not match the actor's output");
  }
  if (normalizer_.enabled && normalizer_.rms.dim() != actor_.input_dim()) {
    throw InputError("policy: observation normalizer size does not match the actor's input");
  }
}

Matrix Policy::actions(const Eigen::Ref<const Matrix>& obs) const {
  if (obs.rows() != obs_dim()) {
    throw InputError("policy: observation has " + std::to_string(obs.rows()) +
                     " numbers, the policy expects " + std::to_string(obs_dim()));
  }
  Matrix x(obs.rows(), obs.cols());
  normalizer_.normalize(obs, x);
  NetworkWorkspace ws;
  actor_.forward(x, ws);
  const auto mean = ws.output().topRows(act_dim());
  Matrix a(act_dim(), obs.cols());
  if (squashed_) {
    const Eigen::ArrayXd half_range = 0.5 * (high_ - low_).array();
    a = ((mean.array().tanh() + 1.0).colwise() * half_range).colwise() + low_.array();
  } else {
    a = mean.array().max(low_.replicate(1, obs.cols()).array()).min(
        high_.replicate(1, obs.cols()).array());
  }
  return a;
}

Vector Policy::action(const Eigen::Ref<const Vector>& obs) const { return actions(obs).col(0); }

double Policy::act(const Eigen::Ref<const Vector>& obs) const {
  if (act_dim() != 1) throw std::logic_error("Policy::act needs a one-dimensional action");
  return actions(obs)(0, 0);
}

nlohmann::json Policy::ToJson() const {
  nlohmann::json j;
  j["format"] = "fizzy-policy";
  j["version"] = kPolicyFormatVersion;
  j["algorithm"] = algorithm_;
  j["env"] = env_;
  j["obs_dim"] = obs_dim();
  j["act_dim"] = act_dim();
  j["action_low"] = vector_to_json(low_);
  j["action_high"] = vector_to_json(high_);
  j["squashed"] = squashed_;
  j["obs_normalizer"] = normalizer_.ToJson();
  j["actor"] = {{"spec", actor_.spec().ToJson()}, {"params", vector_to_json(actor_.params())}};
  return j;
}

Policy Policy::FromJson(const nlohmann::json& j) {
  try {
    if (!j.is_object() || j.value("format", "") != "fizzy-policy") {
      throw InputError("not a fizzy policy file (missing \"format\": \"fizzy-policy\")");
    }
    // Unknown keys are refused like everywhere else (a typo must not load silently).
    json_fields::check_keys(j, "policy", {"format", "version", "algorithm", "env", "obs_dim", "act_dim",
                                          "action_low", "action_high", "squashed", "obs_normalizer", "actor"});
    json_fields::check_keys(j.at("actor"), "policy.actor", {"spec", "params"});
    const int version = j.at("version").get<int>();
    if (version != kPolicyFormatVersion) {
      throw InputError("policy file version " + std::to_string(version) +
                       " is not supported (this build reads version " +
                       std::to_string(kPolicyFormatVersion) + ")");
    }
    Network actor(NetworkSpec::FromJson(j.at("actor").at("spec"), "actor.spec"));
    actor.set_params(vector_from_json(j.at("actor").at("params"), "actor.params"));
    ObsNormalizer norm = ObsNormalizer::FromJson(j.at("obs_normalizer"), "obs_normalizer");
    Policy p(j.at("algorithm").get<std::string>(), j.at("env").get<std::string>(),
             std::move(actor), std::move(norm), vector_from_json(j.at("action_low"), "action_low"),
             vector_from_json(j.at("action_high"), "action_high"), j.at("squashed").get<bool>());
    if (p.obs_dim() != j.at("obs_dim").get<int>() || p.act_dim() != j.at("act_dim").get<int>()) {
      throw InputError("policy file: obs_dim/act_dim do not match the network");
    }
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("policy file: ") + e.what());
  }
}

void Policy::Save(const std::filesystem::path& path) const {
  write_text_atomic(path, ToJson().dump() + "\n");
}

std::unique_ptr<Policy> load_policy(const std::filesystem::path& path) {
  const std::filesystem::path file =
      std::filesystem::is_directory(path) ? path / "policy.json" : path;
  try {
    return std::make_unique<Policy>(Policy::FromJson(read_json_file(file)));
  } catch (const InputError& e) {
    throw InputError("'" + file.string() + "': " + e.what());
  }
}

}  // namespace fizzy::learning
