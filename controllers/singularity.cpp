#include "controllers/singularity.hpp"

#include <cmath>

#include "common/error.hpp"

namespace fizzy {

bool SingularityOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (trials <= 0) return fail("trials must be > 0");
  if (!(threshold > 0 && threshold < 1)) return fail("threshold must be in (0, 1)");
  if (bin_edges.empty() || bin_edges.back() < 1.0) return fail("the last bin edge must be >= 1");
  for (std::size_t i = 0; i < bin_edges.size(); ++i) {
    if (bin_edges[i] <= (i ? bin_edges[i - 1] : 0.0)) return fail("bin edges must increase from 0");
  }
  return vmc.IsValid(why) && task.IsValid(why) && integrator.IsValid(why);
}

namespace {
SingularityRun run_one(const Model& model, const SingularityOptions& o, bool stiffen) {
  SingularityRun run;
  run.stiffen = stiffen;
  VmcOptions vmc = o.vmc;
  vmc.stiffen = stiffen;
  const std::vector<TrialSpec> specs = random_trials(o.seed, o.trials);
  run.trials.resize(specs.size());
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const TaskStart s = sample_task_start(model, o.task, specs[i].seed);
    run.trials[i].initial_abs_s = std::abs(vmc_terms(model, vmc, s.x0, s.target).s);
  }
  EvaluationOptions eo;
  eo.task = o.task;
  eo.threads = o.threads;
  // Each trial writes only its own slot: safe with any thread count.
  std::vector<char> inside(specs.size(), 0);
  for (std::size_t i = 0; i < specs.size(); ++i) inside[i] = run.trials[i].initial_abs_s > o.threshold;
  for (std::size_t i = 0; i < specs.size(); ++i) run.trials[i].entries = inside[i];
  eo.on_tick = [&](long i, const GoalTask& task, double) {
    SingularityTrial& t = run.trials[static_cast<std::size_t>(i)];
    const bool now = std::abs(vmc_terms(model, vmc, task.state(), task.target()).s) > o.threshold;
    ++t.ticks;
    t.singular_ticks += now;
    if (now && !inside[i]) ++t.entries;
    if (!now && inside[i]) ++t.escapes;
    inside[i] = now;
  };
  const auto results = run_trials(model, [vmc] { return std::make_unique<VmcController>(vmc); },
                                  analytic_simulator(o.integrator), specs, eo);
  long entered = 0, entries = 0, escapes = 0, sing_ticks = 0, ticks = 0;
  long succ_entered = 0, succ_never = 0;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    SingularityTrial& t = run.trials[i];
    t.success = results[i].success;
    t.time = results[i].time;
    t.stuck_at_end = inside[i];
    entered += t.entries > 0;
    entries += t.entries;
    escapes += t.escapes;
    sing_ticks += t.singular_ticks;
    ticks += t.ticks;
    (t.entries > 0 ? succ_entered : succ_never) += t.success;
  }
  const EvaluationSummary all = summarize(results);
  run.success_rate = all.success_rate;
  run.median_time = all.median_time;
  const double n = static_cast<double>(specs.size());
  run.entered_rate = entered / n;
  run.escape_rate = entries ? static_cast<double>(escapes) / entries : 0.0;
  run.singular_time_share = ticks ? static_cast<double>(sing_ticks) / ticks : 0.0;
  run.success_if_entered = entered ? static_cast<double>(succ_entered) / entered : 0.0;
  run.success_if_never = entered < n ? succ_never / (n - entered) : 0.0;
  double lo = 0.0;
  for (double hi : o.bin_edges) {
    SingularityBin b;
    b.lo = lo;
    b.hi = hi;
    std::vector<double> times;
    long succ = 0;
    for (const auto& t : run.trials) {
      const bool last = hi >= o.bin_edges.back();
      if (t.initial_abs_s >= lo && (t.initial_abs_s < hi || last)) {
        times.push_back(t.time);
        succ += t.success;
      }
    }
    b.trials = static_cast<long>(times.size());
    b.success_rate = times.empty() ? 0.0 : static_cast<double>(succ) / times.size();
    b.median_time = times.empty() ? std::nan("") : percentile(times, 50.0);
    run.bins.push_back(b);
    lo = hi;
  }
  return run;
}
}  // namespace

std::vector<SingularityRun> singularity_study(const Design& design, const SingularityOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("singularity options: " + why);
  const Model model(design);
  return {run_one(model, o, true), run_one(model, o, false)};
}

nlohmann::json to_json(const SingularityRun& r) {
  nlohmann::json bins = nlohmann::json::array();
  for (const auto& b : r.bins) {
    bins.push_back({{"abs_s_lo", b.lo}, {"abs_s_hi", b.hi}, {"trials", b.trials},
                    {"success_rate", b.success_rate},
                    {"median_time_s", std::isfinite(b.median_time) ? nlohmann::json(b.median_time) : nlohmann::json()}});
  }
  return {{"stiffen", r.stiffen},
          {"success_rate", r.success_rate},
          {"median_time_s", r.median_time},
          {"entered_rate", r.entered_rate},
          {"escape_rate", r.escape_rate},
          {"singular_time_share", r.singular_time_share},
          {"success_if_entered", r.success_if_entered},
          {"success_if_never", r.success_if_never},
          {"bins", bins}};
}

}  // namespace fizzy
