// fizzy._fizzy: the Python bindings (pybind11) over the toolkit's libraries. Nothing is
// re-implemented here: designs are read by design_from_json, cases by
// simulation_case_from_json, episodes are GoalTask's, the vector env is learning::VecEnv
// over learning::FizzyEnv, evaluation is run_trials + summarize, the proxy is
// optimize::vmc_proxy_design_scores. The Python layer (python/fizzy/__init__.py) adds the Gymnasium classes.
// Long C++ work runs with the GIL released; C++ exceptions become Python ones
// (InputError -> ValueError) and never reach the interpreter as a crash.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/parallel.hpp"
#include "common/random.hpp"
#include "common/resources.hpp"
#include "common/run_clock.hpp"
#include "controllers/constants.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/goal_task.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"
#include "dynamics/simulation_case.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/policy.hpp"
#include "learning/policy_controller.hpp"
#include "learning/thread_pool.hpp"
#include "learning/vec_env.hpp"
#include "optimize/vmc_objective.hpp"
#include "python/src/convert.hpp"
#include "validation/backend.hpp"
#include "validation/mujoco_ball.hpp"

namespace py = pybind11;

namespace fizzy::python {
namespace {

// ---------------------------------------------------------------------------- designs

Design design_from_kwargs(const py::kwargs& kw) {
  return design_from_json(to_json(kw, "design"), "design");
}

nlohmann::json design_json(const Design& d) { return design_to_json(d); }

std::string design_repr(const Design& d) {
  const nlohmann::json j = design_to_json(d);
  std::string s = "Design(";
  bool first = true;
  for (const char* key : {"R", "m_s", "m_a", "m_b", "a", "r", "b", "tau_max", "no_load_speed",
                          "motor_damping", "mu", "g", "shell_inertia", "motor_locked"}) {
    if (!j.contains(key)) continue;
    const nlohmann::json& v = j.at(key);
    std::string text = v.is_string() ? "'" + v.get<std::string>() + "'"
                       : v.is_boolean() ? (v.get<bool>() ? "True" : "False")
                                        : v.dump();
    s += (first ? "" : ", ") + std::string(key) + "=" + text;
    first = false;
  }
  return s + ")";
}

py::array_t<double> params_array(const Design& d) {
  const DesignParams p = design_params(d);
  py::array_t<double> a(kNumDesignParams);
  for (int i = 0; i < kNumDesignParams; ++i) a.mutable_at(i) = p[static_cast<std::size_t>(i)];
  return a;
}

DesignParams params_from(const py::handle& h) {
  auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a || a.ndim() != 1 || a.shape(0) != kNumDesignParams) {
    throw py::value_error("design parameters must be 6 numbers (m_s, m_a, m_b, a, r, b)");
  }
  DesignParams p{};
  for (int i = 0; i < kNumDesignParams; ++i) p[static_cast<std::size_t>(i)] = a.at(i);
  return p;
}

// contact=None: the task's model (kTaskContactModel, hybrid). MuJoCo's contact is its own: with
// backend="mujoco" only an explicit non-rolling model is refused (as `--contact hybrid
// --backend mujoco`), and None or "rolling" is ignored there.
ContactModel contact_arg(const std::optional<std::string>& name, Backend backend) {
  if (!name) return kTaskContactModel;
  const ContactModel c = parse_contact_model(*name);
  if (backend == Backend::kMujoco && c != ContactModel::kRolling) {
    throw InputError("contact='" + *name + "' applies to the analytic backend only (MuJoCo has its own contact)");
  }
  return c;
}

// ---------------------------------------------------------------------------- simulate

py::dict simulate(const py::object& case_arg, double rtol, double atol, const std::string& method,
                  double step, const std::string& backend_name, const std::optional<std::string>& contact_name) {
  nlohmann::json j;
  if (py::isinstance<py::dict>(case_arg)) {
    j = to_json(case_arg, "case");
  } else {
    const std::string path = py::str(py::module_::import("os").attr("fspath")(case_arg));
    if (!std::filesystem::exists(path)) {
      throw py::value_error("case file '" + path + "' does not exist");
    }
    j = read_json_file(path);
  }
  IntegratorOptions opts;
  opts.rtol = rtol;
  opts.atol = atol;
  opts.method = parse_integration_method(method);
  opts.rk4_step = step;
  const Backend backend = parse_backend(backend_name);
  opts.contact = contact_arg(contact_name, backend);
  std::string why;
  if (!opts.IsValid(&why)) throw InputError("rtol/atol/step: " + why);
  const SimulationCase c = simulation_case_from_json(j);
  SimulationResult r;
  {
    py::gil_scoped_release release;
    if (backend == Backend::kMujoco) {
      const Model model(c.design);
      MujocoBall ball(model, MujocoOptions{});
      r = run_simulation(ball, c);
    } else {
      r = run_simulation(c, opts);
    }
  }
  // One array per CSV column, in the header's order.
  const std::string header = simulation_csv_header();
  std::vector<std::string> names;
  for (std::size_t pos = 0;;) {
    const std::size_t comma = header.find(',', pos);
    names.push_back(header.substr(pos, comma - pos));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  const auto n = static_cast<py::ssize_t>(r.rows.size());
  // Every column but "mode" (text: rolling, sliding, flight) is float64.
  const std::size_t k_mode = 15;
  std::vector<py::array_t<double>> cols;
  for (std::size_t k = 0; k < names.size(); ++k) cols.emplace_back(k == k_mode ? 0 : n);
  py::list modes;
  for (py::ssize_t i = 0; i < n; ++i) {
    const SampleRow& row = r.rows[static_cast<std::size_t>(i)];
    cols[0].mutable_at(i) = row.t;
    for (int s = 0; s < 11; ++s) cols[static_cast<std::size_t>(1 + s)].mutable_at(i) = row.x[s];
    cols[12].mutable_at(i) = row.energy;
    cols[13].mutable_at(i) = row.normal_force;
    cols[14].mutable_at(i) = row.friction_ratio;
    modes.append(to_string(row.centre.mode));
    cols[16].mutable_at(i) = row.centre.z;
    for (int v = 0; v < 3; ++v) cols[static_cast<std::size_t>(17 + v)].mutable_at(i) = row.centre.v[v];
  }
  py::dict out;
  for (std::size_t k = 0; k < names.size(); ++k) {
    if (k == k_mode) {
      out[py::str(names[k])] = py::module_::import("numpy").attr("array")(modes, "U7");
    } else {
      out[py::str(names[k])] = cols[k];
    }
  }
  py::dict contact;
  contact["lift_off"] = r.contact.lift_off;
  contact["lift_off_time"] = r.contact.lift_off_time;
  contact["min_normal"] = r.contact.min_normal;
  contact["friction_exceeded"] = r.contact.friction_exceeded;
  contact["friction_time"] = r.contact.friction_time;
  contact["max_friction_ratio"] = r.contact.max_friction_ratio;
  // Hybrid contact (zero for the rolling model and MuJoCo).
  contact["time_rolling"] = r.contact.time_rolling;
  contact["time_sliding"] = r.contact.time_sliding;
  contact["time_flight"] = r.contact.time_flight;
  contact["impacts"] = r.contact.impacts;
  contact["painleve"] = r.contact.painleve;
  out["contact"] = contact;
  return out;
}

// ---------------------------------------------------------------------------- GoalEnv

py::array_t<float> obs_array(const Eigen::Ref<const Eigen::VectorXd>& o) {
  py::array_t<float> a(o.size());
  float* p = a.mutable_data();
  for (Eigen::Index i = 0; i < o.size(); ++i) p[i] = static_cast<float>(o[i]);
  return a;
}

// One goal task (the C++ GoalTask of `fizzy evaluate` and training) on either backend.
class GoalEnvCore {
 public:
  GoalEnvCore(const Design& design, const TaskOptions& task, const SimulatorOptions& sim)
      : model_(std::make_unique<Model>(design)),
        task_(std::make_unique<GoalTask>(*model_, task, make_simulator(*model_, sim))) {}

  py::array_t<float> reset(std::uint64_t seed, const std::optional<std::pair<double, double>>& target) {
    TaskStart start = sample_task_start(*model_, task_->options(), seed);
    if (target) start.target = Vec2(target->first, target->second);
    const Observation o = task_->reset(start.x0, start.target);
    last_success_ = false;
    return obs_array(o);
  }

  py::tuple step(double u) {
    if (!std::isfinite(u)) throw py::value_error("action must be finite, got " + std::to_string(u));
    if (task_->done()) {
      throw std::runtime_error("step() after the episode ended (terminated or truncated): call reset() first");
    }
    StepResult r;
    {
      py::gil_scoped_release release;
      r = task_->step(u);
    }
    last_success_ = r.success;
    return py::make_tuple(obs_array(r.obs), r.reward, r.success, r.truncated, info());
  }

  py::dict info() const {
    py::dict d;
    d["success"] = last_success_;
    d["distance"] = task_->distance();
    d["time"] = task_->time();
    d["lift_off"] = task_->contact_events().lift_off;
    d["friction_exceeded"] = task_->contact_events().friction_exceeded;
    return d;
  }

  double vmc_action(const VmcOptions& o) const { return VmcController(o).command(*task_); }
  py::array_t<double> state() const {
    const StateVector& x = task_->state();
    py::array_t<double> a(x.size());
    for (Eigen::Index i = 0; i < x.size(); ++i) a.mutable_at(i) = x[i];
    return a;
  }
  py::tuple target() const { return py::make_tuple(task_->target().x(), task_->target().y()); }
  bool done() const { return task_->done(); }
  double time_limit() const { return task_->options().time_limit; }
  double control_dt() const { return task_->options().control_dt; }

 private:
  std::unique_ptr<Model> model_;
  std::unique_ptr<GoalTask> task_;
  bool last_success_ = false;
};

// ---------------------------------------------------------------------------- VectorGoalEnv

// Gymnasium 1.x "next-step" autoreset over learning::VecEnv's same-step one: when VecEnv
// resets an env right after its episode ended, the reset is held back (the observation
// stays the final one) and done at that env's next step, which then returns the first
// observation of the new episode with reward 0 and no end flags. The episode seeds are
// the VecEnv's, drawn in the same order, so the episodes equal the C++ learners'.
class NextStepEnv final : public learning::Env {
 public:
  explicit NextStepEnv(std::unique_ptr<learning::FizzyEnv> env) : env_(std::move(env)) {}
  int obs_dim() const override { return env_->obs_dim(); }
  int act_dim() const override { return env_->act_dim(); }
  Eigen::VectorXd action_low() const override { return env_->action_low(); }
  Eigen::VectorXd action_high() const override { return env_->action_high(); }
  std::string name() const override { return env_->name(); }

  void reset(std::uint64_t seed, Eigen::Ref<Eigen::VectorXd> obs) override {
    if (just_ended_) {  // VecEnv's autoreset: defer to the next step
      pending_seed_ = seed;
      pending_ = true;
      just_ended_ = false;
      return;
    }
    env_->reset(seed, obs);
    pending_ = false;
    success_ = false;
  }
  learning::EnvStepInfo step(const Eigen::Ref<const Eigen::VectorXd>& action,
                             Eigen::Ref<Eigen::VectorXd> obs) override {
    if (pending_) {
      env_->reset(pending_seed_, obs);
      pending_ = false;
      success_ = false;
      return {};
    }
    const learning::EnvStepInfo info = env_->step(action, obs);
    just_ended_ = info.terminated || info.truncated;
    success_ = info.success;
    return info;
  }
  // Forget an end or a held-back reset (an explicit reset of the whole vector env).
  void clear() {
    just_ended_ = false;
    pending_ = false;
  }
  const GoalTask& task() const { return env_->task(); }
  bool success() const { return success_; }

 private:
  std::unique_ptr<learning::FizzyEnv> env_;
  bool just_ended_ = false, pending_ = false, success_ = false;
  std::uint64_t pending_seed_ = 0;
};

class VectorEnvCore {
 public:
  VectorEnvCore(std::vector<Design> designs, const TaskOptions& task, std::uint64_t seed, int threads,
                ContactModel contact)
      : task_(task), contact_(contact), pool_(std::make_unique<learning::ThreadPool>(resolve_threads(threads))) {
    if (designs.empty()) throw py::value_error("num_envs must be >= 1");
    for (const Design& d : designs) models_.push_back(std::make_unique<Model>(d));
    build(seed);
  }

  int num_envs() const { return static_cast<int>(models_.size()); }
  int threads() const { return pool_->threads(); }

  py::tuple reset(std::optional<std::uint64_t> seed) {
    if (seed) {
      build(*seed);
    } else {
      for (NextStepEnv* e : envs_) e->clear();
    }
    {
      py::gil_scoped_release release;
      vec_->reset();
    }
    for (NextStepEnv* e : envs_) e->clear();
    return py::make_tuple(obs(), info());
  }

  py::tuple step(const py::handle& action_arg) {
    const Eigen::RowVectorXd a = actions_from(action_arg, num_envs(), "actions");
    actions_.row(0) = a;
    {
      py::gil_scoped_release release;
      vec_->step(actions_);
    }
    const int n = num_envs();
    py::array_t<double> reward(n);
    py::array_t<bool> terminated(n), truncated(n);
    for (int i = 0; i < n; ++i) {
      reward.mutable_at(i) = vec_->rewards()[i];
      terminated.mutable_at(i) = vec_->terminated()[static_cast<std::size_t>(i)] != 0;
      truncated.mutable_at(i) = vec_->truncated()[static_cast<std::size_t>(i)] != 0;
    }
    return py::make_tuple(obs(), reward, terminated, truncated, info());
  }

  // Benchmark peer (bench/python_vec_env.py): the same stepping driven from a C++ loop
  // with the same linear tanh policy the Python benchmark evaluates in numpy.
  double bench_cpp_loop(long ticks, const py::handle& w_arg, double bias) {
    auto w = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(w_arg);
    if (!w || w.ndim() != 1 || w.shape(0) != kObsDim) throw py::value_error("w must have 12 numbers");
    Eigen::RowVectorXd wv(kObsDim);
    for (int k = 0; k < kObsDim; ++k) wv[k] = w.at(k);
    py::gil_scoped_release release;
    const auto t0 = std::chrono::steady_clock::now();
    for (long t = 0; t < ticks; ++t) {
      // obs as float32, as the Python side sees it
      actions_.row(0) = (wv * vec_->obs().cast<float>().cast<double>()).array() + bias;
      actions_ = actions_.array().tanh().matrix();
      vec_->step(actions_);
    }
    return seconds_since(t0);
  }

 private:
  void build(std::uint64_t seed) {
    std::vector<std::unique_ptr<learning::Env>> envs;
    envs_.clear();
    for (const auto& m : models_) {
      auto e = std::make_unique<NextStepEnv>(std::make_unique<learning::FizzyEnv>(*m, task_, contact_));
      envs_.push_back(e.get());
      envs.push_back(std::move(e));
    }
    vec_ = std::make_unique<learning::VecEnv>(std::move(envs), seed, *pool_);
    actions_ = Eigen::MatrixXd::Zero(1, num_envs());
  }

  py::array_t<float> obs() const {
    const int n = num_envs();
    py::array_t<float> o({n, kObsDim});
    float* p = o.mutable_data();
    const Eigen::MatrixXd& m = vec_->obs();  // kObsDim x n, column-major: row i of o
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < kObsDim; ++k) p[i * kObsDim + k] = static_cast<float>(m(k, i));
    return o;
  }

  py::dict info() const {
    const int n = num_envs();
    py::array_t<bool> success(n), lift(n), fric(n);
    py::array_t<double> dist(n), time(n);
    for (int i = 0; i < n; ++i) {
      const NextStepEnv& e = *envs_[static_cast<std::size_t>(i)];
      success.mutable_at(i) = e.success();
      dist.mutable_at(i) = e.task().distance();
      time.mutable_at(i) = e.task().time();
      lift.mutable_at(i) = e.task().contact_events().lift_off;
      fric.mutable_at(i) = e.task().contact_events().friction_exceeded;
    }
    py::dict d;
    d["success"] = success;
    d["distance"] = dist;
    d["time"] = time;
    d["lift_off"] = lift;
    d["friction_exceeded"] = fric;
    return d;
  }

  TaskOptions task_;
  ContactModel contact_ = kTaskContactModel;
  std::unique_ptr<learning::ThreadPool> pool_;
  std::vector<std::unique_ptr<Model>> models_;
  std::vector<NextStepEnv*> envs_;  // owned by vec_
  std::unique_ptr<learning::VecEnv> vec_;
  Eigen::MatrixXd actions_;
};

// ---------------------------------------------------------------------------- evaluate

// A Python callable as the controller: all trials of a chunk step in lockstep, the callable
// maps the (n_active, 12) float32 observations of the trials still running to their
// commands once per tick, and the tasks step on C++ threads with the GIL released. Each
// trial is run exactly as run_trials runs it (same start, same task, same bookkeeping),
// so a callable computing what a C++ controller computes gets the same rows.
std::vector<TrialResult> run_trials_callable(const Model& model, const py::function& fn,
                                             const SimulatorFactory& simulators,
                                             const std::vector<TrialSpec>& trials,
                                             const TaskOptions& task_options, int threads) {
  constexpr std::size_t kChunk = 4096;  // bounds memory for very long trial sets
  std::vector<TrialResult> results(trials.size());
  learning::ThreadPool pool(resolve_threads(threads));
  for (std::size_t c0 = 0; c0 < trials.size(); c0 += kChunk) {
    const std::size_t c1 = std::min(trials.size(), c0 + kChunk);
    std::vector<std::unique_ptr<GoalTask>> tasks(c1 - c0);
    {
      py::gil_scoped_release release;
      pool.parallel_for(static_cast<int>(c1 - c0), [&](int k) {
        const std::size_t i = c0 + static_cast<std::size_t>(k);
        tasks[static_cast<std::size_t>(k)] = std::make_unique<GoalTask>(model, task_options, simulators(model));
        TaskStart start = sample_task_start(model, task_options, trials[i].seed);
        if (trials[i].target) start.target = *trials[i].target;
        tasks[static_cast<std::size_t>(k)]->reset(start.x0, start.target);
        results[i].target = start.target;
        results[i].group = trials[i].group;
      });
    }
    std::vector<int> active;
    for (std::size_t k = 0; k < c1 - c0; ++k) active.push_back(static_cast<int>(k));
    while (!active.empty()) {
      const auto m = static_cast<py::ssize_t>(active.size());
      py::array_t<float> obs({m, static_cast<py::ssize_t>(kObsDim)});
      float* p = obs.mutable_data();
      for (py::ssize_t a = 0; a < m; ++a) {
        const Observation o = tasks[static_cast<std::size_t>(active[static_cast<std::size_t>(a)])]->observation();
        for (int k = 0; k < kObsDim; ++k) p[a * kObsDim + k] = static_cast<float>(o[k]);
      }
      const py::object out = fn(obs);
      const Eigen::RowVectorXd u = actions_from(out, m, "the controller's output");
      std::vector<char> finished(active.size(), 0);
      {
        py::gil_scoped_release release;
        pool.parallel_for(static_cast<int>(m), [&](int a) {
          const int k = active[static_cast<std::size_t>(a)];
          GoalTask& task = *tasks[static_cast<std::size_t>(k)];
          TrialResult& r = results[c0 + static_cast<std::size_t>(k)];
          const StepResult step = task.step(u[a]);
          r.episode_return += step.reward;
          if (!step.done) return;
          r.success = step.success;
          r.time = step.success ? step.time : task_options.time_limit;
          r.final_distance = step.distance;
          r.final_position = task.state().head<2>();
          r.lift_off = task.contact_events().lift_off;
          r.friction_exceeded = task.contact_events().friction_exceeded;
          finished[static_cast<std::size_t>(a)] = 1;
        });
      }
      std::vector<int> still;
      for (std::size_t a = 0; a < active.size(); ++a)
        if (!finished[a]) still.push_back(active[a]);
      active.swap(still);
    }
  }
  return results;
}

// ---------------------------------------------------------------------------- constants

// `constants=`: a preset name ("spec", "paper-calibrated"), a JSON file (as --constants
// FILE) or a dict of any of the five (over the SPEC set), read by the CLI's code.
ModelConstants model_constants_from(const py::handle& arg) {
  if (py::isinstance<py::dict>(arg)) return ModelConstants::FromJson(to_json(arg, "constants"), "constants");
  if (py::isinstance<py::str>(arg) || py::hasattr(arg, "__fspath__")) {
    return constants_preset(py::str(py::module_::import("os").attr("fspath")(arg)));
  }
  throw py::type_error("constants must be a preset name (" + std::string(kConstantsPresetNames) +
                       "), a JSON file path or a dict, not " + std::string(py::str(py::type::of(arg).attr("__name__"))));
}

// VMC's options under the constants, by ModelConstants::vmc's rule (a keyword given wins,
// as --vmc-* flags win over --constants); the given keys through the strict reader.
VmcOptions vmc_options_under(const ModelConstants& c, const py::dict& vmc_kw) {
  const nlohmann::json given = to_json(vmc_kw, "vmc");
  auto has = [&given](const char* key) { return given.is_object() && given.contains(key); };
  const VmcOptions v = c.vmc(vmc_options_from(given), {has("K"), has("epsilon"), has("carrot")});
  std::string why;
  if (!v.IsValid(&why)) throw InputError("vmc options: " + why);
  return v;
}

py::dict evaluate(const py::object& controller, const Design& design, int n_trials, std::uint64_t seed,
                  int threads, const std::string& backend_name, int goals, double goal_radius,
                  const std::string& method, double step, const py::dict& task_kw,
                  const py::dict& vmc_kw, bool return_trials, const std::optional<std::string>& contact_name,
                  const py::object& constants_arg) {
  const ModelConstants constants = model_constants_from(constants_arg);
  if (n_trials < 1) throw py::value_error("trials must be >= 1");
  if (threads < 0) throw py::value_error("threads must be >= 0 (0: all cores)");
  if (goals < 0) throw py::value_error("goals must be >= 0 (0: random targets)");
  if (goals > 0 && !(goal_radius > 0)) throw py::value_error("goal_radius must be > 0");
  const Model model(design);
  SimulatorOptions so;
  so.backend = parse_backend(backend_name);
  so.analytic.method = parse_integration_method(method);
  so.analytic.rk4_step = step;
  so.analytic.contact = contact_arg(contact_name, so.backend);
  std::string why;
  if (!so.IsValid(&why)) throw InputError("backend/method/step/contact: " + why);
  EvaluationOptions eo;
  eo.threads = threads;
  eo.task = task_options_from(to_json(task_kw, "task"));
  const std::vector<TrialSpec> trials = goals > 0 ? fixed_goal_trials(seed, goals, n_trials, goal_radius)
                                                  : random_trials(seed, n_trials);
  std::string controller_name;
  std::vector<TrialResult> results;
  const bool is_callable = PyCallable_Check(controller.ptr()) != 0;
  if (!vmc_kw.empty() && !(py::isinstance<py::str>(controller) && controller.cast<std::string>() == "vmc")) {
    throw py::value_error("VMC options (K, epsilon, carrot, stiffen) apply to controller='vmc' only");
  }
  if (is_callable) {
    controller_name = "python";
    results = run_trials_callable(model, controller.cast<py::function>(), simulator_factory(so), trials,
                                  eo.task, threads);
  } else {
    controller_name = py::str(py::module_::import("os").attr("fspath")(controller));
    std::unique_ptr<learning::Policy> policy;
    ControllerFactory controllers;
    if (controller_name == "vmc") {
      const VmcOptions vmc = vmc_options_under(constants, vmc_kw);
      controllers = [vmc] { return std::make_unique<VmcController>(vmc); };
    } else {
      if (!std::filesystem::exists(controller_name)) {
        throw py::value_error("controller: '" + controller_name +
                              "' is neither 'vmc', a callable, nor a policy file or training folder");
      }
      policy = learning::load_policy(controller_name);
      if (policy->obs_dim() != kObsDim || policy->act_dim() != 1) {
        throw InputError("controller: '" + controller_name + "' is not a Fizzy policy (env " + policy->env() + ")");
      }
      controllers = learning::policy_controller_factory(*policy);
    }
    py::gil_scoped_release release;
    results = run_trials(model, controllers, simulator_factory(so), trials, eo);
  }
  nlohmann::json j = to_json(summarize(results));
  j["controller"] = controller_name;
  j["design"] = design_to_json(design);
  j["seed"] = seed;
  j["backend"] = backend_name;
  j["constants"] = constants.ToJson();  // as `fizzy evaluate --json` records them
  if (so.backend == Backend::kAnalytic) j["contact"] = to_string(so.analytic.contact);
  py::dict out = to_python(j);
  if (return_trials) {
    py::list rows;
    for (const TrialResult& r : results) {
      py::dict t;
      t["success"] = r.success;
      t["time"] = r.time;
      t["final_distance"] = r.final_distance;
      t["episode_return"] = r.episode_return;
      t["target"] = py::make_tuple(r.target.x(), r.target.y());
      t["final_position"] = py::make_tuple(r.final_position.x(), r.final_position.y());
      t["group"] = r.group;
      t["lift_off"] = r.lift_off;
      t["friction_exceeded"] = r.friction_exceeded;
      t["time_sliding"] = r.time_sliding;  // hybrid contact only (0 otherwise)
      t["time_flight"] = r.time_flight;
      t["impacts"] = r.impacts;
      t["painleve"] = r.painleve;
      rows.append(t);
    }
    out["trial_results"] = rows;
  }
  return out;
}

// ---------------------------------------------------------------------------- vmc_proxy

py::array_t<double> vmc_proxy(const std::vector<Design>& designs, int n_trials, std::uint64_t seed,
                              int threads, const py::dict& vmc_kw) {
  if (threads < 0) throw py::value_error("threads must be >= 0 (0: all cores)");
  optimize::ProxyOptions o;
  o.n_trials = n_trials;
  o.vmc = vmc_options_from(to_json(vmc_kw, "vmc"));
  std::vector<double> scores;
  {
    py::gil_scoped_release release;
    scores = optimize::vmc_proxy_design_scores(designs, seed, o, threads);
  }
  py::array_t<double> out(static_cast<py::ssize_t>(scores.size()));
  for (std::size_t i = 0; i < scores.size(); ++i) out.mutable_at(static_cast<py::ssize_t>(i)) = scores[i];
  return out;
}

// Candidates as rows of the six parameters, completed with `base` and not validated: the
// design search's objective (optimize/vmc_objective.cpp), where a non-physical candidate
// scores the time limit instead of failing.
py::array_t<double> vmc_proxy_params(const Design& base, const py::handle& thetas_arg, int n_trials,
                                     std::uint64_t seed, int threads, const py::dict& vmc_kw) {
  auto t = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(thetas_arg);
  if (!t || t.ndim() != 2 || t.shape(1) != kNumDesignParams) {
    throw py::value_error("designs as an array must have shape (n, 6): columns m_s, m_a, m_b, a, r, b");
  }
  std::vector<Design> designs;
  for (py::ssize_t i = 0; i < t.shape(0); ++i) {
    DesignParams p{};
    for (int k = 0; k < kNumDesignParams; ++k) p[static_cast<std::size_t>(k)] = t.at(i, k);
    designs.push_back(with_design_params(base, p));
  }
  return vmc_proxy(designs, n_trials, seed, threads, vmc_kw);
}

}  // namespace
}  // namespace fizzy::python

PYBIND11_MODULE(_fizzy, m) {
  using namespace fizzy;
  using namespace fizzy::python;
  m.doc() = "C++ core of the fizzy Python module (use `import fizzy`).";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const nlohmann::json::exception& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  py::class_<Design>(m, "Design", R"doc(A Fizzy body (SPEC §2): shell, axle, block and motor, in SI units.

Always valid: every way to make one runs the checks of the command line (`fizzy
simulate`, `--design FILE`), and a bad value raises ValueError naming the field and the
rule, e.g. "non-physical design: b must be < R (the axle must lie inside the shell)".

    Design.preset("original")                 # paper Table II, DC motor 0.2 N m, 20 rad/s
    Design.preset("optimized", m_b=0.25)      # a preset with overrides
    Design.from_file("design.json")           # a design object, or {"design": {...}}
    Design(R=0.1, m_s=0.15, m_a=0.027, m_b=0.15, a=0.0136, r=0.0316, b=0.0248, tau_max=0.2)
                                              # explicit: all eight fields (ideal motor
                                              # unless no_load_speed is given)

Optional fields: shell_inertia ("solid" or "thin"), no_load_speed (rad/s), motor_damping,
mu, g, motor_locked. Designs are immutable; replace(**fields) and with_params(theta) return
new validated ones. They compare with == (all fields exactly), hash, print and pickle.)doc")
      .def(py::init(&design_from_kwargs), "Explicit design from keyword fields (see the class doc).")
      .def_static(
          "preset",
          [](const std::string& name, const py::kwargs& overrides) {
            nlohmann::json j = to_json(overrides, "design");
            if (j.contains("preset")) throw py::value_error("give the preset name once");
            j["preset"] = name;
            return design_from_json(j, "design");
          },
          py::arg("name"),
          "A preset ('original' or 'optimized', paper Table II with the SPEC's DC motor), with\n"
          "optional field overrides. ValueError for an unknown name or a non-physical result.")
      .def_static(
          "from_file",
          [](const py::object& path_arg) {
            const std::string path = py::str(py::module_::import("os").attr("fspath")(path_arg));
            if (!std::filesystem::is_regular_file(path)) {
              throw py::value_error("design file '" + path + "' does not exist");
            }
            return load_design_arg(path);
          },
          py::arg("path"),
          "Reads a design JSON file (a design object, or an object with a 'design' field as\n"
          "`fizzy optimize` writes), validated as `--design FILE` is.")
      .def_static(
          "from_dict", [](const py::dict& d) { return design_from_json(to_json(d, "design"), "design"); },
          py::arg("fields"), "From a dict in the SPEC §7 'design' form (the inverse of to_dict()).")
      .def("to_dict", [](const Design& d) { return to_python(design_json(d)); },
           "The design as a dict in the SPEC §7 'design' form (as `fizzy` writes it).")
      .def(
          "replace",
          [](const Design& d, const py::kwargs& kw) {
            nlohmann::json j = design_json(d);
            const nlohmann::json changes = to_json(kw, "design");
            for (const auto& [k, v] : changes.items()) j[k] = v;
            return design_from_json(j, "design");
          },
          "A copy with some fields changed, validated.")
      .def_property_readonly("params", &params_array,
                             "The six optimized parameters (m_s, m_a, m_b, a, r, b) as a numpy array.")
      .def(
          "with_params",
          [](const Design& d, const py::handle& theta) {
            Design out = with_design_params(d, params_from(theta));
            validate(out);
            return out;
          },
          py::arg("theta"), "A copy with the six parameters (m_s, m_a, m_b, a, r, b) replaced, validated.")
      .def_readonly("R", &Design::R, "shell radius, m")
      .def_readonly("m_s", &Design::m_s, "shell mass, kg")
      .def_readonly("m_a", &Design::m_a, "axle mass, kg")
      .def_readonly("m_b", &Design::m_b, "block mass, kg")
      .def_readonly("a", &Design::a, "block offset along the axle, m")
      .def_readonly("r", &Design::r, "block distance from the axle, m")
      .def_readonly("b", &Design::b, "axle distance from the shell centre, m")
      .def_readonly("tau_max", &Design::tau_max, "motor torque limit, N m")
      .def_property_readonly(
          "no_load_speed",
          [](const Design& d) { return d.no_load_speed ? py::object(py::float_(*d.no_load_speed)) : py::object(py::none()); },
          "DC motor no-load speed, rad/s (None: ideal source)")
      .def_readonly("motor_damping", &Design::motor_damping, "viscous motor damping, N m s/rad")
      .def_readonly("motor_locked", &Design::motor_locked, "motor braked (rigid-ball checks)")
      .def_readonly("mu", &Design::mu, "floor friction coefficient")
      .def_readonly("g", &Design::g, "gravity, m/s^2")
      .def_property_readonly(
          "shell_inertia", [](const Design& d) { return d.shell_inertia == ShellInertia::kThin ? "thin" : "solid"; },
          "'solid' (2/5 m R^2) or 'thin' (2/3 m R^2)")
      .def("__repr__", &design_repr)
      .def("__eq__", [](const Design& a, const Design& b) { return design_json(a) == design_json(b); },
           py::is_operator())
      .def("__eq__", [](const Design&, const py::object&) { return false; })
      .def("__hash__", [](const Design& d) { return py::hash(py::str(design_json(d).dump())); })
      .def(py::pickle([](const Design& d) { return py::str(design_json(d).dump()); },
                      [](const py::str& s) {
                        return design_from_json(nlohmann::json::parse(s.cast<std::string>()), "design");
                      }));
  m.attr("DESIGN_PARAM_NAMES") = py::make_tuple("m_s", "m_a", "m_b", "a", "r", "b");
  {
    py::list lo, hi;
    for (int i = 0; i < kNumDesignParams; ++i) {
      lo.append(kDesignLower[static_cast<std::size_t>(i)]);
      hi.append(kDesignUpper[static_cast<std::size_t>(i)]);
    }
    m.attr("DESIGN_LOWER") = py::tuple(lo);
    m.attr("DESIGN_UPPER") = py::tuple(hi);
  }

  m.def("simulate", &simulate, py::arg("case"), py::arg("rtol") = 1e-8, py::arg("atol") = 1e-10,
        py::arg("method") = "adams", py::arg("step") = 0.01, py::arg("backend") = "analytic",
        py::arg("contact") = py::none());
  m.def("simulation_csv_header", &simulation_csv_header);
  m.attr("TASK_CONTACT") = to_string(kTaskContactModel);  // the default of every contact= below

  py::class_<GoalEnvCore>(m, "GoalEnvCore")
      .def(py::init([](const Design& d, const py::dict& task_kw, const std::string& backend,
                       const std::optional<std::string>& contact) {
             SimulatorOptions so;
             so.backend = parse_backend(backend);
             so.analytic.contact = contact_arg(contact, so.backend);
             std::string why;
             if (!so.IsValid(&why)) throw InputError(why);
             return std::make_unique<GoalEnvCore>(d, task_options_from(to_json(task_kw, "task")), so);
           }),
           py::arg("design"), py::arg("task"), py::arg("backend"), py::arg("contact") = py::none())
      .def("reset", &GoalEnvCore::reset, py::arg("seed"), py::arg("target") = py::none())
      .def("step", &GoalEnvCore::step, py::arg("u"))
      .def("info", &GoalEnvCore::info)
      .def("vmc_action", [](const GoalEnvCore& e, const py::dict& kw) {
        return e.vmc_action(vmc_options_from(to_json(kw, "vmc")));
      })
      .def("state", &GoalEnvCore::state)
      .def("target", &GoalEnvCore::target)
      .def("done", &GoalEnvCore::done)
      .def_property_readonly("time_limit", &GoalEnvCore::time_limit)
      .def_property_readonly("control_dt", &GoalEnvCore::control_dt);

  py::class_<VectorEnvCore>(m, "VectorEnvCore")
      .def(py::init([](const std::vector<Design>& designs, const py::dict& task_kw, std::uint64_t seed,
                       int threads, const std::optional<std::string>& contact) {
             if (threads < 0) throw py::value_error("threads must be >= 0 (0: all cores)");
             return std::make_unique<VectorEnvCore>(designs, task_options_from(to_json(task_kw, "task")), seed,
                                                    threads, contact_arg(contact, Backend::kAnalytic));
           }),
           py::arg("designs"), py::arg("task"), py::arg("seed"), py::arg("threads"), py::arg("contact") = py::none())
      .def("reset", &VectorEnvCore::reset, py::arg("seed") = py::none())
      .def("step", &VectorEnvCore::step, py::arg("actions"))
      .def("bench_cpp_loop", &VectorEnvCore::bench_cpp_loop, py::arg("ticks"), py::arg("w"), py::arg("bias"))
      .def_property_readonly("num_envs", &VectorEnvCore::num_envs)
      .def_property_readonly("threads", &VectorEnvCore::threads);

  m.def("evaluate", &evaluate, py::arg("controller"), py::arg("design"), py::arg("trials"), py::arg("seed"),
        py::arg("threads"), py::arg("backend"), py::arg("goals"), py::arg("goal_radius"), py::arg("method"),
        py::arg("step"), py::arg("task"), py::arg("vmc"), py::arg("return_trials"),
        py::arg("contact") = py::none(), py::arg("constants") = "spec");
  m.def(
      "model_constants", [](const py::object& arg) { return to_python(model_constants_from(arg).ToJson()); },
      py::arg("constants"),
      "The five unpublished constants (tau_max, no_load_speed, K, epsilon, carrot) of a preset name,\n"
      "a JSON file or a dict, as `--constants` reads them (docs/calibration.md).");
  m.def(
      "vmc_options_under",
      [](const py::object& constants_arg, const py::dict& kw) {
        return to_python(json_fields::fields_to_json(vmc_options_under(model_constants_from(constants_arg), kw)));
      },
      py::arg("constants"), py::arg("vmc"),
      "VMC's options (K, epsilon, carrot, stiffen) under the constants: their K, epsilon and\n"
      "carrot unless given in `vmc` (a keyword wins, as --vmc-* flags win over --constants).");
  m.def(
      "load_design",
      [](const py::object& arg, const py::object& constants_arg) {
        const MotorConstants motor = model_constants_from(constants_arg).motor();
        if (py::isinstance<py::dict>(arg)) return design_from_json(to_json(arg, "design"), "design", motor);
        return load_design_arg(py::str(py::module_::import("os").attr("fspath")(arg)), motor);
      },
      py::arg("design"), py::arg("constants"),
      "A preset name, design file or design dict as `--design` reads it under `--constants`: a\n"
      "preset (or a 'preset' object) takes the constants' motor unless it overrides it; a\n"
      "complete design keeps its own.");
  m.def("vmc_proxy_params", &vmc_proxy_params, py::arg("base"), py::arg("thetas"), py::arg("trials"),
        py::arg("seed"), py::arg("threads"), py::arg("vmc"));
  m.def("vmc_proxy", &vmc_proxy, py::arg("designs"), py::arg("trials"), py::arg("seed"), py::arg("threads"),
        py::arg("vmc"));

  py::class_<learning::Policy>(m, "Policy")
      .def_static("load", [](const py::object& path_arg) {
        const std::string path = py::str(py::module_::import("os").attr("fspath")(path_arg));
        if (!std::filesystem::exists(path)) throw py::value_error("policy '" + path + "' does not exist");
        return learning::load_policy(path);
      })
      .def_property_readonly("algorithm", &learning::Policy::algorithm)
      .def_property_readonly("env", &learning::Policy::env)
      .def_property_readonly("obs_dim", &learning::Policy::obs_dim)
      .def_property_readonly("act_dim", &learning::Policy::act_dim)
      .def("actions", [](const learning::Policy& p, const py::handle& obs_arg) {
        auto obs = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(obs_arg);
        if (!obs || obs.ndim() != 2 || obs.shape(1) != p.obs_dim()) {
          throw py::value_error("observations must have shape (batch, " + std::to_string(p.obs_dim()) + ")");
        }
        const auto b = obs.shape(0);
        // (batch, obs_dim) row-major is obs_dim x batch column-major
        const Eigen::Map<const Eigen::MatrixXd> in(obs.data(), p.obs_dim(), b);
        Eigen::MatrixXd out;
        {
          py::gil_scoped_release release;
          out = p.actions(in);
        }
        py::array_t<double> a({b, static_cast<py::ssize_t>(p.act_dim())});
        for (py::ssize_t i = 0; i < b; ++i)
          for (int k = 0; k < p.act_dim(); ++k) a.mutable_at(i, k) = out(k, i);
        return a;
      });

  m.def("trial_seeds", [](std::uint64_t seed, int n) {
    if (n < 0) throw py::value_error("n must be >= 0");
    py::array_t<std::uint64_t> a(n);
    for (int i = 0; i < n; ++i) a.mutable_at(i) = derive_seed(seed, static_cast<std::uint64_t>(i));
    return a;
  });
  py::class_<Rng>(m, "Rng", "The toolkit's seeded stream (common/random.hpp).")
      .def(py::init<std::uint64_t>(), py::arg("seed"))
      .def("next", &Rng::next, "The next 64-bit draw.");
  m.def("scripts_dir", [] { return scripts_dir().string(); });
}
