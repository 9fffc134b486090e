#include "learning/design_env.hpp"

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "controllers/evaluation.hpp"
#include "dynamics/model.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/ppo.hpp"
#include "learning/thread_pool.hpp"
#include "learning/vec_env.hpp"

using namespace fizzy;
using namespace fizzy::learning;

namespace {

// Box point -> body by the Table III bounds (what the co-design layer does, without its
// clearance rule), penalizing designs with z[0] (m_s) above `cut`.
DesignBody box_body(double cut) {
  return [cut](const DesignParams& z) -> std::optional<Design> {
    if (z[0] > cut) return std::nullopt;
    DesignParams theta{};
    for (int k = 0; k < kNumDesignParams; ++k) theta[k] = kDesignLower[k] + z[k] * (kDesignUpper[k] - kDesignLower[k]);
    return with_design_params(preset_design("original"), theta);
  };
}

const DesignParams kStart = {0.2, 0.1, 0.4, 0.3, 0.4, 0.2};

}  // namespace

TEST_CASE("Design-conditioned observation: the task's 12 numbers with z before the goal", "[learning][codesign]") {
  Eigen::VectorXd task_obs(kObsDim), out(kDesignObsDim);
  for (int i = 0; i < kObsDim; ++i) task_obs[i] = 100.0 + i;
  const DesignParams z = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  design_observation(task_obs, z, out);
  CHECK(kDesignObsDim == 18);
  for (int i = 0; i < 10; ++i) CHECK(out[i] == task_obs[i]);          // accel, gyro, quaternion
  for (int k = 0; k < 6; ++k) CHECK(out[10 + k] == z[k]);              // design
  CHECK((out[16] == task_obs[10] && out[17] == task_obs[11]));         // goal last
  // The paper's network reads the last two numbers as the goal branch: the design joins the
  // state branch.
  const NetworkSpec spec = ArchitectureOptions{}.Spec(kDesignObsDim, 0, 1);
  REQUIRE(spec.branches.size() == 2);
  CHECK(spec.branches[1].inputs == std::vector<int>{16, 17});
  CHECK(spec.branches[0].inputs.size() == 16);
}

TEST_CASE("Design-conditioned env is the goal task on the drawn body", "[learning][codesign]") {
  DesignDistributionOptions o;
  const DesignDistribution dist(o, kStart);
  const DesignBody body = box_body(1.0);
  DesignConditionedEnv env(dist, body, kStart, TaskOptions{}, -100.0);  // the task's contact model
  CHECK(env.obs_dim() == kDesignObsDim);
  Eigen::VectorXd obs(kDesignObsDim), ref(kObsDim), u(1), expect(kDesignObsDim);
  // The env simulates under the contact model it is given (`codesign --contact`).
  for (const ContactModel contact : {ContactModel::kRolling, ContactModel::kHybrid}) {
    DesignConditionedEnv lane(dist, body, kStart, TaskOptions{}, -100.0, contact);
    for (std::uint64_t seed : {3ULL, 11ULL}) {
      lane.reset(seed, obs);
      const DesignParams z = lane.design();
      CHECK(z != kStart);  // drawn, not the mean
      const Model model(*body(z));
      FizzyEnv plain(model, TaskOptions{}, contact);
      plain.reset(seed, ref);
      design_observation(ref, z, expect);
      CHECK((obs - expect).norm() == 0.0);
      for (int k = 0; k < 30; ++k) {
        u << (k % 3 == 0 ? 0.9 : -0.4);
        const EnvStepInfo a = lane.step(u, obs);
        const EnvStepInfo b = plain.step(u, ref);
        design_observation(ref, z, expect);
        CHECK(a.reward == b.reward);
        CHECK((obs - expect).norm() == 0.0);
      }
    }
  }
  // Same seed, same body; the draw is the distribution's.
  Eigen::VectorXd again(kDesignObsDim);
  env.reset(3, obs);
  const DesignParams z3 = env.design();
  env.reset(3, again);
  CHECK(env.design() == z3);
  CHECK((obs - again).norm() == 0.0);
}

TEST_CASE("Design-conditioned env records episodes and penalized draws", "[learning][codesign]") {
  DesignDistributionOptions o;
  o.sigma0 = 0.3;
  const DesignDistribution dist(o, {0.5, 0.5, 0.5, 0.5, 0.5, 0.5});
  TaskOptions task;
  task.time_limit = 1.0;  // 10 ticks
  DesignConditionedEnv env(dist, box_body(0.5), {0.2, 0.5, 0.5, 0.5, 0.5, 0.5}, task, -7.0);
  Eigen::VectorXd obs(kDesignObsDim), u = Eigen::VectorXd::Zero(1);
  long penalized = 0, played = 0;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    env.reset(seed, obs);
    CHECK(env.design()[0] <= 0.5);  // the body always exists
    double ret = 0.0;
    bool done = false;
    while (!done) {
      const EnvStepInfo info = env.step(u, obs);
      ret += info.reward;
      done = info.terminated || info.truncated;
    }
    const std::vector<DesignEpisode> eps = env.take_episodes();
    REQUIRE_FALSE(eps.empty());
    for (std::size_t i = 0; i + 1 < eps.size(); ++i) {
      CHECK(eps[i].penalized);
      CHECK(eps[i].ret == -7.0);
      CHECK(eps[i].z[0] > 0.5);
      ++penalized;
    }
    CHECK_FALSE(eps.back().penalized);
    CHECK(eps.back().ret == ret);
    CHECK(eps.back().z == env.design());
    // ε is the draw that made z: z = clip(μ + σ ε).
    for (int k = 0; k < kNumDesignParams; ++k) {
      CHECK(eps.back().z[k] == std::clamp(0.5 + 0.3 * eps.back().eps[k], 0.0, 1.0));
    }
    ++played;
  }
  CHECK(penalized > 10);  // about one draw in two is above the cut
  CHECK(played == 40);
}

TEST_CASE("A vector of design-conditioned lanes is thread-count independent", "[learning][codesign]") {
  const DesignDistribution dist(DesignDistributionOptions{}, kStart);
  auto run = [&](int threads) {
    ThreadPool pool(threads);
    std::vector<std::unique_ptr<Env>> envs;
    TaskOptions task;
    task.time_limit = 2.0;
    for (int i = 0; i < 6; ++i) envs.push_back(std::make_unique<DesignConditionedEnv>(dist, box_body(1.0), kStart, task, -100.0));
    VecEnv v(std::move(envs), 4, pool);
    v.reset();
    Eigen::MatrixXd a(1, 6);
    Eigen::MatrixXd trace(kDesignObsDim, 6 * 45);
    for (int t = 0; t < 45; ++t) {
      for (int i = 0; i < 6; ++i) a(0, i) = std::sin(0.3 * t + i);
      v.step(a);
      trace.middleCols(6 * t, 6) = v.obs();
    }
    return trace;
  };
  const Eigen::MatrixXd one = run(1), two = run(2);
  CHECK((one - two).norm() == 0.0);
  // Lanes were reset (episodes of 20 ticks) and drew other bodies.
  CHECK((one.block(10, 0, 6, 1) - one.block(10, 6 * 44, 6, 1)).norm() > 0.0);
}

TEST_CASE("Design-conditioned controller feeds the policy the 18-number observation", "[learning][codesign]") {
  ArchitectureOptions arch;
  Network actor(arch.Spec(kDesignObsDim, 0, 1));
  Rng rng(4);
  actor.init_orthogonal(rng, 1.0, 1.0);
  const Policy policy("ppo", "fizzy-design", actor, ObsNormalizer(kDesignObsDim, false), Eigen::VectorXd::Constant(1, -1.0),
                      Eigen::VectorXd::Constant(1, 1.0), false);
  const DesignParams z = {0.3, 0.6, 0.1, 0.9, 0.5, 0.2};
  const Model model(preset_design("original"));
  GoalTask task(model, TaskOptions{}, analytic_simulator(rollout_integrator())(model));
  task.reset(8);
  auto controller = design_conditioned_controller_factory(policy, z)();
  Eigen::VectorXd obs(kDesignObsDim);
  design_observation(task.observation(), z, obs);
  CHECK(controller->command(task) == policy.act(obs));
  // A 12-input policy is refused, on the caller's thread.
  Network plain(arch.Spec(kObsDim, 0, 1));
  const Policy p12("ppo", "fizzy", plain, ObsNormalizer(kObsDim, false), Eigen::VectorXd::Constant(1, -1.0),
                   Eigen::VectorXd::Constant(1, 1.0), false);
  CHECK_THROWS_AS(design_conditioned_controller_factory(p12, z), InputError);
}
