// Goal task: random start, target distribution, reward accounting, arrival time.
#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "common/random.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/goal_task.hpp"
#include "controllers/vmc.hpp"

using namespace fizzy;

namespace {
std::unique_ptr<BallSimulator> rk4(const Model& m) {
  return std::make_unique<Integrator>(m, rollout_integrator());
}
}  // namespace

TEST_CASE("starts and targets are reproducible from the seed and follow SPEC §4", "[task]") {
  const Model model(preset_design("original"));
  const TaskOptions o;
  const TaskStart a = sample_task_start(model, o, 42), b = sample_task_start(model, o, 42);
  CHECK(a.x0 == b.x0);
  CHECK(a.target == b.target);
  CHECK(sample_task_start(model, o, 43).target != a.target);
  // Uniform in area over 0.5 <= rho <= 3: half the targets inside rho^2 = (0.25 + 9) / 2.
  int inside = 0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const TaskStart s = sample_task_start(model, o, derive_seed(1, i));
    const double rho = s.target.norm();
    REQUIRE(rho >= 0.5);
    REQUIRE(rho <= 3.0);
    REQUIRE(s.x0.head<2>().norm() == 0.0);
    REQUIRE(s.x0.segment<4>(kQw).norm() == Approx(1.0));
    inside += rho * rho < (0.25 + 9.0) / 2.0;
  }
  // Binomial(4000, 0.5): 4 sigma = 0.032.
  CHECK(std::abs(inside / double(n) - 0.5) < 0.032);
}

TEST_CASE("rewards telescope: sum = 10 (d0 - d_end) - 0.5 ticks + 200 on success", "[task]") {
  const Model model(preset_design("optimized"));
  const TaskOptions o;
  VmcController vmc;
  int successes = 0;
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    GoalTask task(model, o, rk4(model));
    task.reset(seed);
    const double d0 = task.distance();
    double sum = 0.0;
    int ticks = 0;
    StepResult r;
    do {
      r = task.step(vmc.command(task));
      sum += r.reward;
      ++ticks;
      // Goal vector in the observation is target - O.
      CHECK(r.obs[10] == Approx(task.target().x() - task.state()[kX]));
      CHECK(r.obs[11] == Approx(task.target().y() - task.state()[kY]));
    } while (!r.done);
    CHECK(sum == Approx(10.0 * (d0 - r.distance) - 0.5 * ticks + (r.success ? 200.0 : 0.0)));
    if (r.success) {
      ++successes;
      // Arrival found inside the tick: exactly on the success circle, before the tick end.
      CHECK(r.distance == Approx(o.success_radius).margin(1e-6));
      CHECK(r.time <= ticks * o.control_dt + 1e-12);
      CHECK(r.time > (ticks - 1) * o.control_dt);
      CHECK_FALSE(r.truncated);
    } else {
      CHECK(r.truncated);
      CHECK(r.time == Approx(o.time_limit));
    }
    CHECK_THROWS(task.step(0.0));
  }
  CHECK(successes > 0);
}

TEST_CASE("the observation is the IMU reading plus the goal vector", "[task]") {
  const Model model(preset_design("original"));
  GoalTask task(model, TaskOptions{}, rk4(model));
  const Observation o = task.reset(9);
  const ImuReading m = imu(model, task.state(), 0.0);
  CHECK(o.head<3>() == m.accel);
  CHECK(o.segment<3>(3) == m.gyro);
  CHECK(o[6] == m.q_WI.w());
  CHECK(o.segment<4>(6).norm() == Approx(1.0));
}

TEST_CASE("bad task options are rejected", "[task]") {
  const Model model(preset_design("original"));
  TaskOptions o;
  o.control_dt = 0.0;
  CHECK_THROWS_AS(GoalTask(model, o, rk4(model)), InputError);
  o = TaskOptions{};
  o.target_min = 4.0;
  CHECK_THROWS_AS(GoalTask(model, o, rk4(model)), InputError);
}

TEST_CASE("task and VMC options: one field list each, every field under its name", "[task]") {
  // The Python keywords (python/src/convert.hpp) and the design search's record read these.
  TaskOptions t;
  t.time_limit = 12.0;
  t.arrival_bonus = 50.0;
  const nlohmann::json tj = json_fields::fields_to_json(t);
  CHECK(tj.size() == 10);
  CHECK(tj.at("time_limit") == 12.0);
  TaskOptions back;
  json_fields::fields_from_json(tj, "task", back);
  CHECK(json_fields::fields_to_json(back) == tj);
  CHECK(json_fields::field_names<TaskOptions>() ==
        "control_dt, time_limit, success_radius, target_min, target_max, start_speed_std, start_rate_std, "
        "progress_gain, time_penalty, arrival_bonus");
  VmcOptions v;
  v.stiffen = false;
  const nlohmann::json vj = json_fields::fields_to_json(v);
  CHECK(vj.dump() == R"({"K":30.0,"carrot":1.0,"epsilon":0.5,"stiffen":false})");
  CHECK(json_fields::field_names<VmcOptions>() == "K, epsilon, carrot, stiffen");
}
