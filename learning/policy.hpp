#pragma once
// Trained policies: the versioned policy file and deterministic actions for evaluation.
//
// For the evaluation harness (controllers/, `fizzy evaluate --controller FILE`):
//
//   #include "learning/policy.hpp"
//   std::unique_ptr<fizzy::learning::Policy> p = fizzy::learning::load_policy(path);
//   double u = p->act(task.observation());   // u in [-1, 1] for Fizzy
//
// `path` is a policy file (DIR/policy.json written by `fizzy train`) or a training folder
// holding one. act() and action() are const and thread-safe (each call uses its own small
// scratch), so one loaded policy can serve all evaluation threads.
//
// Deterministic action: PPO a = clip(μ(s), low, high); SAC a = low + (tanh μ(s) + 1)/2
// (high − low); s is the observation normalized with the statistics saved in the file.
//
// File format "fizzy-policy" version 1 (JSON; doubles printed round-trip exact):
//   {"format": "fizzy-policy", "version": 1, "algorithm": "ppo"|"sac", "env": NAME,
//    "obs_dim": n, "act_dim": m, "action_low": [m], "action_high": [m],
//    "squashed": bool, "obs_normalizer": {"enabled", "mean", "var", "count", ...},
//    "actor": {"spec": NetworkSpec, "params": [...]}}
#include <filesystem>
#include <memory>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "learning/network.hpp"
#include "learning/normalizer.hpp"

namespace fizzy::learning {

inline constexpr int kPolicyFormatVersion = 1;

class Policy {
 public:
  // `actor` outputs at least act_dim numbers; the first act_dim are the mean.
  Policy(std::string algorithm, std::string env, Network actor, ObsNormalizer normalizer,
         Vector action_low, Vector action_high, bool squashed);

  const std::string& algorithm() const { return algorithm_; }
  const std::string& env() const { return env_; }
  int obs_dim() const { return actor_.input_dim(); }
  int act_dim() const { return static_cast<int>(low_.size()); }

  Vector action(const Eigen::Ref<const Vector>& obs) const;
  // Batch version: obs (obs_dim x B) -> actions (act_dim x B).
  Matrix actions(const Eigen::Ref<const Matrix>& obs) const;
  // One-dimensional action (Fizzy's u); throws std::logic_error if act_dim != 1.
  double act(const Eigen::Ref<const Vector>& obs) const;

  nlohmann::json ToJson() const;
  static Policy FromJson(const nlohmann::json& j);  // InputError on a malformed file
  void Save(const std::filesystem::path& path) const;

 private:
  std::string algorithm_, env_;
  Network actor_;
  ObsNormalizer normalizer_;
  Vector low_, high_;
  bool squashed_ = false;
};

// Loads a policy file, or DIR/policy.json if `path` is a folder.
std::unique_ptr<Policy> load_policy(const std::filesystem::path& path);

// JSON helpers shared by the policy and checkpoint files.
nlohmann::json vector_to_json(const Vector& v);
Vector vector_from_json(const nlohmann::json& j, const std::string& where);

}  // namespace fizzy::learning
