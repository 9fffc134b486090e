#pragma once
// The design-conditioned goal task of the learner route (issue 12 §4; Schaff et al. 2019):
// one policy for every body. Each episode the environment draws its body from the design
// distribution (learning/design_distribution.hpp), so a vector environment of N of them
// holds one design per lane, redrawn at every reset; the observation tells the policy which
// body it drives.
//
// Observation (18 numbers), the goal task's 12 with the design inserted before the goal:
//   [0, 3)   accelerometer, IMU frame        [3, 6)   gyroscope, IMU frame
//   [6, 10)  IMU quaternion w, x, y, z       [10, 16) z: m_s, m_a, m_b, a, r, b in the
//   [16, 18) goal vector target − O, world x, y        Table III box normalized to [0, 1]
// The goal stays last, so the paper's two-branch network (learning/network.hpp, goal_dim 2)
// applies unchanged: the design joins the state-feature branch (256 → 128).
//
// Bodies. A draw z is turned into a body by the injected `DesignBody` (the co-design layer
// composes normalize/denormalize and the design search's clearance rule, SPEC §6). A draw
// without a body (penalized) is recorded as an episode of return `penalty_return` without
// simulating — the distribution learns to avoid it, as the search's penalty does — and the
// lane draws again, up to kMaxDraws times, then falls back to `fallback_z`.
//
// Determinism: the draw uses Rng(derive_seed(episode seed, kDesignStream)), the task the
// episode seed itself (as FizzyEnv), and the distribution is only read during a rollout, so a
// VecEnv of these gives the same episodes for any thread count.
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "controllers/controller.hpp"
#include "controllers/goal_task.hpp"
#include "dynamics/design.hpp"
#include "dynamics/integrator.hpp"
#include "dynamics/simulator.hpp"
#include "learning/design_distribution.hpp"
#include "learning/env.hpp"
#include "learning/policy.hpp"

namespace fizzy::learning {

inline constexpr int kDesignObsDim = kObsDim + kNumDesignParams;  // 18
inline constexpr int kDesignObsOffset = kObsDim - 2;              // z starts after the quaternion

// The simulator of the design-conditioned env and of every stage of `fizzy codesign`
// (docs/codesign.md): the bulk-rollout integrator on the run's contact model (`codesign
// --contact`, recorded in its settings; runs that name none were rolling).
IntegratorOptions codesign_integrator(ContactModel contact);

// Writes the 18-number observation from the task's 12 and the box point z.
void design_observation(const Eigen::Ref<const Eigen::VectorXd>& task_obs, const DesignParams& z,
                        Eigen::Ref<Eigen::VectorXd> out);

// Box point -> body, or std::nullopt when the design is penalized (scored without simulating).
using DesignBody = std::function<std::optional<Design>(const DesignParams& z)>;

// One finished (or penalized) episode of a lane.
struct DesignEpisode {
  DesignParams z{};    // box point of the body
  DesignParams eps{};  // the distribution's ε for z
  double ret = 0.0;    // undiscounted return
  bool success = false;
  bool penalized = false;  // no body: recorded at the draw, not simulated
};

class DesignConditionedEnv final : public Env {
 public:
  static constexpr int kMaxDraws = 100;
  static constexpr std::uint64_t kDesignStream = 0x64657369676eULL;  // "design"

  // `distribution` must outlive the env and not change during a rollout.
  DesignConditionedEnv(const DesignDistribution& distribution, DesignBody body, const DesignParams& fallback_z,
                       const TaskOptions& task, double penalty_return,
                       ContactModel contact = kTaskContactModel);
  int obs_dim() const override { return kDesignObsDim; }
  int act_dim() const override { return 1; }
  Eigen::VectorXd action_low() const override { return Eigen::VectorXd::Constant(1, -1.0); }
  Eigen::VectorXd action_high() const override { return Eigen::VectorXd::Constant(1, 1.0); }
  std::string name() const override { return "fizzy-design"; }
  void reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) override;
  EnvStepInfo step(const Eigen::Ref<const Eigen::VectorXd>& action, Eigen::Ref<Eigen::VectorXd> obs) override;

  const DesignParams& design() const { return z_; }  // the current episode's body
  // Episodes finished (and penalized draws) since the last call, in order.
  std::vector<DesignEpisode> take_episodes();

 private:
  const DesignDistribution& dist_;
  DesignBody body_;
  DesignParams fallback_z_{};
  TaskOptions task_options_;
  double penalty_return_ = 0.0;
  ContactModel contact_ = kTaskContactModel;
  std::unique_ptr<Model> model_;
  std::unique_ptr<GoalTask> task_;
  DesignParams z_{}, eps_{};
  double ret_ = 0.0;
  std::vector<DesignEpisode> episodes_;
};

// A design-conditioned policy driving one fixed body z (the evaluation harness's Controller):
// u = policy(design_observation(task.observation(), z)).
class DesignConditionedController final : public Controller {
 public:
  // `policy` must outlive the controller and take kDesignObsDim observations.
  DesignConditionedController(const Policy& policy, const DesignParams& z);
  double command(const GoalTask& task) override;
  std::string name() const override { return policy_.algorithm() + "-design"; }

 private:
  const Policy& policy_;
  DesignParams z_;
  Eigen::VectorXd obs_;
};

// One controller per worker; checks the policy's shape on the caller's thread.
ControllerFactory design_conditioned_controller_factory(const Policy& policy, const DesignParams& z);

}  // namespace fizzy::learning
