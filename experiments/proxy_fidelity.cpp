#include "experiments/proxy_fidelity.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <ostream>
#include <sstream>

#include <Eigen/Core>

#include "common/error.hpp"
#include "common/folder_lock.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "common/run_clock.hpp"
#include "dynamics/simulator.hpp"
#include "experiments/design_objectives.hpp"
#include "experiments/figures.hpp"
#include "experiments/jobs.hpp"
#include "experiments/rank_stats.hpp"
#include "optimize/cmaes.hpp"
#include "optimize/design_search.hpp"

namespace fizzy::experiments {

namespace {

constexpr const char* kFormat = "fizzy-proxy-fidelity";
constexpr int kVersion = 1;
constexpr std::uint64_t kLhsStream = 1, kPathStream = 2, kProxyStream = 3, kTrialStream = 4, kBootStream = 6;
constexpr double kPathSigma0 = 0.1;   // the paper's search setting

// The design search's defaults (optimize/design_search.hpp): its clearance, and its penalty
// (the score of a penalized design, the time limit).
const optimize::DesignSearchOptions& search_defaults() {
  static const optimize::DesignSearchOptions o;
  return o;
}

std::string fmt(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}

std::string two(int k) {
  char b[16];
  std::snprintf(b, sizeof b, "%02d", k);
  return b;
}

// A Latin hypercube of n points in [0, 1]^6: in every coordinate each of the n strata
// [k/n, (k+1)/n) holds one point, u = (π_d(k) + U) / n with π_d a seeded permutation.
std::vector<DesignParams> latin_hypercube(int n, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<DesignParams> u(static_cast<std::size_t>(n));
  for (int d = 0; d < kNumDesignParams; ++d) {
    std::vector<int> perm(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) perm[k] = k;
    for (int k = n - 1; k > 0; --k) {  // Fisher-Yates
      const int j = static_cast<int>(rng.uniform() * (k + 1));
      std::swap(perm[k], perm[std::min(j, k)]);
    }
    for (int k = 0; k < n; ++k) u[k][d] = (perm[k] + rng.uniform()) / n;
  }
  return u;
}

// The proxy of the measurements, under the study's contact model.
optimize::ProxyOptions proxy_options(const ProxyFidelityOptions& o) {
  optimize::ProxyOptions p;
  p.n_trials = o.proxy_trials;
  p.integrator.contact = o.contact;
  return p;
}

// The proxy of the path search: always the rolling model, so the designs do not depend on
// the contact model measured.
optimize::ProxyOptions path_proxy_options(const ProxyFidelityOptions& o) {
  optimize::ProxyOptions p = proxy_options(o);
  p.integrator.contact = ContactModel::kRolling;
  return p;
}

learning::DesignTrainingOptions training_options(const ProxyFidelityOptions& o) {
  learning::DesignTrainingOptions t;
  t.steps = o.ppo_steps;
  t.envs = o.ppo_envs;
  t.eval_trials = o.trials;
  t.contact = o.contact;
  return t;
}

// A number of a summary, NaN where null (or where the summary is null: a diverged training).
double num(const nlohmann::json& j, const char* k) {
  return j.is_null() || j.at(k).is_null() ? std::nan("") : j.at(k).get<double>();
}

nlohmann::json interval_json(const Interval& i) {
  auto n = [](double x) { return std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr); };
  return {{"estimate", n(i.estimate)}, {"ci95", {n(i.low), n(i.high)}}, {"resamples", i.resamples}};
}

}  // namespace

bool ProxyFidelityOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (designs < 0 || designs > 10000) return fail("--designs must be in [0, 10000]");
  if (path_designs < 0 || path_designs > path_generations) return fail("--path-designs must be in [0, --path-generations]");
  if (path_population < 2) return fail("--path-population must be >= 2");
  if (path_generations < 1) return fail("--path-generations must be >= 1");
  if (ppo_steps < 1) return fail("--ppo-steps must be >= 1");
  if (ppo_envs < 1 || ppo_envs > 4096) return fail("--ppo-envs must be in [1, 4096]");
  if (trials < 1) return fail("--trials must be >= 1");
  if (proxy_trials < 1) return fail("--proxy-trials must be >= 1");
  if (bootstrap < 0) return fail("--bootstrap must be >= 0");
  if (!(top_fraction > 0.0 && top_fraction <= 1.0)) return fail("top fraction must be in (0, 1]");
  if (threads < 0) return fail("--threads must be >= 0");
  if (designs + 2 + path_designs < 3) return fail("the study needs at least 3 designs (raise --designs)");
  return true;
}

nlohmann::json ProxyFidelityOptions::settings() const {
  nlohmann::json j = {{"designs", designs},          {"path_designs", path_designs},  {"path_population", path_population},
                      {"path_generations", path_generations}, {"ppo_steps", ppo_steps}, {"ppo_envs", ppo_envs},
                      {"trials", trials},            {"proxy_trials", proxy_trials},  {"bootstrap", bootstrap},
                      {"top_fraction", top_fraction}, {"seed", seed}};
  // Only when not rolling: a rolling study's study.json and result.json are as before the
  // option (absent reads as rolling), and resuming one under hybrid is a difference naming
  // "contact".
  if (contact != ContactModel::kRolling) j["contact"] = to_string(contact);
  return j;
}

std::vector<StudyDesign> proxy_fidelity_designs(const ProxyFidelityOptions& o, JobPool& pool) {
  std::vector<StudyDesign> out;
  const Design base = preset_design("original");
  out.push_back({"original", "preset", base});
  out.push_back({"optimized", "preset", preset_design("optimized")});

  if (o.path_designs > 0) {
    // The paper's search (CMA-ES over the proxy from `original`), small: its means at
    // evenly spaced generations.
    optimize::CmaesOptions co;
    co.population = o.path_population;
    co.sigma0 = kPathSigma0;
    co.lower.assign(kNumDesignParams, 0.0);
    co.upper.assign(kNumDesignParams, 1.0);
    const std::uint64_t path_seed = derive_seed(o.seed, kPathStream);
    co.seed = derive_seed(path_seed, 0);
    const DesignParams u0 = optimize::normalize_design(design_params(base));
    optimize::Cmaes es(Eigen::Map<const Eigen::VectorXd>(u0.data(), kNumDesignParams), co);
    const auto objective = pooled_vmc_objective(base, path_proxy_options(o), o.threads, pool);
    std::vector<int> marks;
    for (int k = 1; k <= o.path_designs; ++k) {
      marks.push_back(static_cast<int>(std::lround(static_cast<double>(k) * o.path_generations / o.path_designs)));
    }
    for (int g = 1; g <= o.path_generations; ++g) {
      const auto us = es.ask();
      std::vector<Model> feasible;
      std::vector<std::size_t> where;
      std::vector<double> f(us.size(), search_defaults().penalty);
      for (std::size_t i = 0; i < us.size(); ++i) {
        DesignParams u{};
        for (int d = 0; d < kNumDesignParams; ++d) u[d] = us[i][d];
        const DesignParams theta = optimize::denormalize_design(u);
        if (auto m = optimize::admissible_model(base, theta, search_defaults().clearance)) {
          feasible.push_back(std::move(*m));
          where.push_back(i);
        }
      }
      if (!feasible.empty()) {
        const auto s = objective(feasible, derive_seed(path_seed, static_cast<std::uint64_t>(g)));
        for (std::size_t k = 0; k < s.size(); ++k) f[where[k]] = s[k];
      }
      es.tell(us, f);
      if (std::find(marks.begin(), marks.end(), g) != marks.end()) {
        DesignParams u{};
        for (int d = 0; d < kNumDesignParams; ++d) u[d] = es.state().mean[d];
        const DesignParams theta = optimize::denormalize_design(u);
        if (auto m = optimize::admissible_model(base, theta, search_defaults().clearance)) {
          out.push_back({"path_g" + two(g), "path", m->design()});
        }
      }
    }
  }

  const std::uint64_t lhs_seed = derive_seed(o.seed, kLhsStream);
  int kept = 0;
  for (std::uint64_t batch = 0; kept < o.designs; ++batch) {
    if (batch > 1000) throw std::runtime_error("Latin hypercube: too few admissible designs");
    for (const DesignParams& u : latin_hypercube(o.designs, derive_seed(lhs_seed, batch))) {
      if (kept == o.designs) break;
      if (auto m = optimize::admissible_model(base, optimize::denormalize_design(u), search_defaults().clearance)) {
        out.push_back({"lhs_" + two(kept), "lhs", m->design()});
        ++kept;
      }
    }
  }
  return out;
}

nlohmann::json proxy_fidelity_summary(const std::vector<double>& proxy, const std::vector<double>& vmc_mean,
                                      const std::vector<double>& ppo, const std::vector<std::string>& labels,
                                      const ProxyFidelityOptions& o) {
  const int n = static_cast<int>(ppo.size());
  const std::uint64_t bs = derive_seed(o.seed, kBootStream);
  const int k = std::max(1, static_cast<int>(std::lround(o.top_fraction * n)));
  const int best_proxy = lowest_k(proxy, 1).at(0);
  const int best_ppo = lowest_k(ppo, 1).at(0);
  const int best_vmc = lowest_k(vmc_mean, 1).at(0);
  nlohmann::json top = nlohmann::json::array();
  for (int i : lowest_k(proxy, k)) top.push_back(labels[i]);
  nlohmann::json top_ppo = nlohmann::json::array();
  for (int i : lowest_k(ppo, k)) top_ppo.push_back(labels[i]);
  int ppo_beats_vmc = 0;
  for (int i = 0; i < n; ++i) ppo_beats_vmc += ppo[i] < vmc_mean[i] ? 1 : 0;
  return {
      {"designs", n},
      {"spearman_proxy_ppo", interval_json(bootstrap_interval(proxy, ppo, spearman, o.bootstrap, derive_seed(bs, 0)))},
      {"kendall_proxy_ppo", interval_json(bootstrap_interval(proxy, ppo, kendall_tau_b, o.bootstrap, derive_seed(bs, 1)))},
      {"spearman_vmc500_ppo", interval_json(bootstrap_interval(vmc_mean, ppo, spearman, o.bootstrap, derive_seed(bs, 2)))},
      {"spearman_proxy_vmc500", interval_json(bootstrap_interval(proxy, vmc_mean, spearman, o.bootstrap, derive_seed(bs, 3)))},
      {"top_k", k},
      {"top_overlap", top_overlap(proxy, ppo, k)},
      {"top_overlap_chance", static_cast<double>(k) / n},
      {"top_by_proxy", top},
      {"top_by_ppo", top_ppo},
      {"proxy_best", labels[best_proxy]},
      {"ppo_best", labels[best_ppo]},
      {"vmc500_best", labels[best_vmc]},
      {"ppo_of_proxy_best", ppo[best_proxy]},
      {"best_ppo", ppo[best_ppo]},
      {"regret_s", ppo[best_proxy] - ppo[best_ppo]},
      {"ppo_rank_of_proxy_best", average_ranks(ppo)[best_proxy]},
      {"ppo_beats_vmc", ppo_beats_vmc}};
}

nlohmann::json run_proxy_fidelity(const ProxyFidelityOptions& o, const std::filesystem::path& dir, bool resume,
                                  bool plot, JobPool& pool, std::ostream& log) {
  namespace fs = std::filesystem;
  std::string why;
  if (!o.IsValid(&why)) throw InputError(why);
  const nlohmann::json settings = o.settings();
  const fs::path study_file = dir / "study.json";
  FolderLock lock;  // one writer per study folder, taken before anything is written
  if (resume) {
    if (!fs::exists(study_file)) throw InputError("--resume: '" + dir.string() + "' holds no study.json");
    lock = FolderLock(dir, "--resume");
    nlohmann::json then;
    try {
      then = read_json_file(study_file);
    } catch (const std::exception& e) {
      throw InputError(std::string("--resume: ") + e.what());
    }
    if (then.value("format", std::string()) != kFormat || then.value("version", -1) != kVersion) {
      throw InputError("--resume: '" + study_file.string() + "' is not a proxy-fidelity study (version 1)");
    }
    // The model first: a resume never changes model midway.
    require_resumed_contact(o.contact, then.at("settings"), study_file, dir.string());
    const std::string d = settings_differences(settings, then.at("settings"));
    if (!d.empty()) throw InputError("--resume: settings differ from the study's: " + d);
  } else {
    if (fs::exists(study_file)) {
      throw InputError("--out: '" + dir.string() + "' already holds a study; continue it with --resume " + dir.string());
    }
    if (fs::exists(dir) && !fs::is_directory(dir)) throw InputError("--out: '" + dir.string() + "' is not a folder");
    if (dir.has_parent_path() && !fs::is_directory(dir.parent_path())) {
      throw InputError("--out: parent folder of '" + dir.string() + "' does not exist");
    }
    fs::create_directories(dir);
    lock = FolderLock(dir, "--out");
    write_json_atomic(study_file, {{"format", kFormat}, {"version", kVersion}, {"settings", settings}});
  }
  // If a rank dies, the launcher stops rank 0 (job_pool.hpp): say how to finish the study.
  const std::string resume_hint = "fizzy: the MPI run was stopped by its launcher (a rank died or the job was cancelled); '" +
                                  dir.string() + "' is intact: continue with the same command, `--resume " + dir.string() +
                                  "` in place of `--out` (any number of ranks)";
  pool.set_stop_advice(study_file.string(), resume_hint, resume_hint);
  const auto t0 = std::chrono::steady_clock::now();
  auto wall = [&] { return seconds_since(t0); };

  const std::vector<StudyDesign> designs = proxy_fidelity_designs(o, pool);
  log << "proxy-fidelity: " << designs.size() << " designs (" << pool.size() << " rank"
      << (pool.size() > 1 ? "s" : "") << "), PPO " << o.ppo_steps << " steps each, contact "
      << to_string(o.contact) << "\n";
  const optimize::ProxyOptions proxy = proxy_options(o);
  const std::uint64_t proxy_seed = derive_seed(o.seed, kProxyStream);
  const std::uint64_t trial_seed = derive_seed(o.seed, kTrialStream);
  const learning::DesignTrainingOptions training = training_options(o);
  std::vector<nlohmann::json> vmc_jobs, ppo_jobs;
  for (const auto& d : designs) {
    vmc_jobs.push_back(vmc_row_job(d.design, proxy, proxy_seed, trial_seed, o.trials, o.threads));
    ppo_jobs.push_back(ppo_design_job(d.design, ppo_design_seed(o.seed, design_params(d.design)), trial_seed,
                                      training, o.threads));
  }
  const JobCache cache(dir / "designs");
  const auto vmc = cache.run(pool, vmc_jobs);
  log << "VMC rows done (" << std::fixed << std::setprecision(1) << wall() << " s)\n" << std::defaultfloat;
  // After each finished design: partial.json, the summary over the designs finished so far
  // (in study order), so a long study can be read before it ends. Not a result file.
  auto write_partial = [&] {
    std::vector<double> p, v, s;
    std::vector<std::string> labels;
    for (std::size_t i = 0; i < designs.size(); ++i) {
      const auto r = cache.find(ppo_jobs[i]);
      if (!r) continue;
      p.push_back(vmc[i].at("proxy_score").get<double>());
      v.push_back(num(vmc[i].at("summary"), "mean_time_s"));
      s.push_back(r->at("score").get<double>());
      labels.push_back(designs[i].label);
    }
    if (s.size() < 3) return;
    write_json_atomic(dir / "partial.json", {{"finished_designs", labels},
                                             {"summary", proxy_fidelity_summary(p, v, s, labels, o)}});
  };
  // Trained in the order presets, Latin hypercube, path: the unbiased LHS sample first, so
  // that partial.json of a long run is read over the spread of the box (results are in
  // study order whatever the order of training).
  std::vector<std::size_t> order;
  for (const char* g : {"preset", "lhs", "path"}) {
    for (std::size_t i = 0; i < designs.size(); ++i) {
      if (designs[i].group == g) order.push_back(i);
    }
  }
  std::vector<nlohmann::json> ppo_ordered;
  for (std::size_t i : order) ppo_ordered.push_back(ppo_jobs[i]);
  const auto ppo_run = cache.run(pool, ppo_ordered, [&](std::size_t done, std::size_t total) {
    log << "PPO designs " << done << "/" << total << " (" << std::fixed << std::setprecision(1) << wall()
        << " s)\n" << std::defaultfloat;
    log.flush();
    write_partial();
  });
  std::filesystem::remove(dir / "partial.json");
  std::vector<nlohmann::json> ppo(designs.size());
  for (std::size_t k = 0; k < order.size(); ++k) ppo[order[k]] = ppo_run[k];

  std::vector<double> p, v, s;
  std::vector<std::string> labels;
  nlohmann::json records = nlohmann::json::array();
  nlohmann::json diverged = nlohmann::json::array();  // labels whose PPO training blew up (hybrid only)
  // Wall times are not results (they differ run to run): timing.csv, apart from the
  // byte-reproducible designs.csv and result.json.
  std::ostringstream csv, timing;
  timing << "label,train_seconds,eval_seconds\n";
  csv << "label,group";
  for (const char* name : kDesignParamNames) csv << "," << name;
  csv << ",proxy,vmc_mean_time,vmc_success,vmc_median,ppo_score,ppo_success,ppo_median\n";
  for (std::size_t i = 0; i < designs.size(); ++i) {
    const nlohmann::json& vs = vmc[i].at("summary");
    const nlohmann::json& ps = ppo[i].at("summary");
    p.push_back(vmc[i].at("proxy_score").get<double>());
    v.push_back(num(vs, "mean_time_s"));
    s.push_back(ppo[i].at("score").get<double>());
    labels.push_back(designs[i].label);
    nlohmann::json ppo_record = {{"score", s.back()}, {"summary", ps}, {"steps", ppo[i].at("steps")}};
    if (ppo[i].contains("diverged")) {
      ppo_record["diverged"] = ppo[i].at("diverged");
      diverged.push_back(designs[i].label);
    }
    records.push_back({{"label", designs[i].label},
                       {"group", designs[i].group},
                       {"design", design_to_json(designs[i].design)},
                       {"proxy", p.back()},
                       {"vmc", vs},
                       {"ppo", ppo_record}});
    timing << designs[i].label << "," << fmt(ppo[i].at("train_seconds").get<double>()) << ","
           << fmt(ppo[i].at("eval_seconds").get<double>()) << "\n";
    csv << designs[i].label << "," << designs[i].group;
    for (double x : design_params(designs[i].design)) csv << "," << fmt(x);
    csv << "," << fmt(p.back()) << "," << fmt(v.back()) << "," << fmt(num(vs, "success_rate")) << ","
        << fmt(num(vs, "median_time_s")) << "," << fmt(s.back()) << "," << fmt(num(ps, "success_rate")) << ","
        << fmt(num(ps, "median_time_s")) << "\n";
  }
  nlohmann::json result = {{"format", kFormat},
                           {"version", kVersion},
                           {"settings", settings},
                           {"summary", proxy_fidelity_summary(p, v, s, labels, o)},
                           {"designs", records}};
  // Designs scored the time limit because their PPO training diverged (jobs.cpp): named, so
  // that a reader can redo the statistics without them. Not in a rolling study (its
  // training stops on a divergence instead), whose record is unchanged.
  if (o.contact != ContactModel::kRolling) result["summary"]["ppo_diverged"] = diverged;
  write_text_atomic(dir / "designs.csv", csv.str());
  write_text_atomic(dir / "timing.csv", timing.str());
  write_json_atomic(dir / "result.json", result);
  if (plot) {
    std::string plot_why;
    if (!draw_figure("plot_proxy_fidelity.py",
                     {"--csv", (dir / "designs.csv").string(), "--out", (dir / "proxy_fidelity.png").string()},
                     &plot_why)) {
      log << "warning: proxy-fidelity figure not drawn: " << plot_why << "\n";
    }
  }
  log << "proxy-fidelity done in " << std::fixed << std::setprecision(1) << wall() << " s\n" << std::defaultfloat;
  return result;
}

}  // namespace fizzy::experiments
