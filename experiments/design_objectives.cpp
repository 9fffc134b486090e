#include "experiments/design_objectives.hpp"

#include <algorithm>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "experiments/jobs.hpp"

namespace fizzy::experiments {

namespace {
constexpr std::uint64_t kPpoTrainStream = 11;
constexpr std::uint64_t kPpoTrialStream = 12;
constexpr const char* kRecordFormat = "fizzy-job-record";

nlohmann::json identity(const nlohmann::json& job) {
  nlohmann::json id = job;
  id.erase("threads");
  return id;
}
}  // namespace

std::filesystem::path JobCache::file(const nlohmann::json& job) const {
  return dir_ / (hex_key(json_key(identity(job))) + ".json");
}

std::optional<nlohmann::json> JobCache::find(const nlohmann::json& job) const {
  const auto f = file(job);
  if (!std::filesystem::exists(f)) return std::nullopt;
  try {
    const nlohmann::json rec = nlohmann::json::parse(read_text_file(f));
    if (rec.value("format", std::string()) != kRecordFormat || rec.at("job") != identity(job)) return std::nullopt;
    return rec.at("result");
  } catch (const std::exception&) {
    return std::nullopt;  // unreadable or truncated by hand: recompute, never trust
  }
}

void JobCache::store(const nlohmann::json& job, const nlohmann::json& result) const {
  std::filesystem::create_directories(dir_);
  write_json_atomic(file(job), {{"format", kRecordFormat}, {"job", identity(job)}, {"result", result}});
}

std::vector<nlohmann::json> JobCache::run(JobPool& pool, const std::vector<nlohmann::json>& jobs,
                                          const std::function<void(std::size_t, std::size_t)>& progress) const {
  std::vector<nlohmann::json> results(jobs.size());
  std::vector<nlohmann::json> todo;
  std::vector<std::size_t> where;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (auto r = find(jobs[i])) {
      results[i] = *r;
    } else {
      todo.push_back(jobs[i]);
      where.push_back(i);
    }
  }
  std::size_t done = jobs.size() - todo.size();
  if (progress && done > 0) progress(done, jobs.size());
  const auto fresh = pool.run(todo, [&](std::size_t k, const nlohmann::json& r) {
    store(todo[k], r);
    ++done;
    if (progress) progress(done, jobs.size());
  });
  for (std::size_t k = 0; k < fresh.size(); ++k) results[where[k]] = fresh[k];
  return results;
}

optimize::BatchObjective pooled_vmc_objective(const Design& base, const optimize::ProxyOptions& proxy, int threads,
                                              JobPool& pool) {
  return [base, proxy, threads, &pool](const std::vector<Model>& candidates, std::uint64_t seed) {
    // A job carries θ only (the ranks rebuild the model from base and θ).
    std::vector<DesignParams> thetas;
    for (const Model& m : candidates) thetas.push_back(design_params(m.design()));
    // One contiguous slice per rank: each design's score does not depend on its batch
    // (vmc_proxy_scores averages its own trials), so any split gives the same scores.
    const std::size_t k = static_cast<std::size_t>(pool.size());
    const std::size_t n = thetas.size();
    std::vector<nlohmann::json> jobs;
    for (std::size_t r = 0; r < k; ++r) {
      const std::size_t b = r * n / k, e = (r + 1) * n / k;
      if (b == e) continue;
      jobs.push_back(vmc_proxy_job(base, {thetas.begin() + static_cast<long>(b), thetas.begin() + static_cast<long>(e)},
                                   seed, proxy, threads));
    }
    std::vector<double> scores;
    for (const auto& r : pool.run(jobs)) {
      for (const auto& s : r.at("scores")) scores.push_back(s.get<double>());
    }
    return scores;
  };
}

std::uint64_t ppo_design_seed(std::uint64_t run_seed, const DesignParams& theta) {
  return derive_seed(derive_seed(run_seed, kPpoTrainStream), json_key(nlohmann::json(theta)));
}

std::uint64_t ppo_trial_seed(std::uint64_t run_seed) { return derive_seed(run_seed, kPpoTrialStream); }

nlohmann::json ppo_objective_info(const learning::DesignTrainingOptions& training) {
  return {{"name", "ppo"}, {"training", training.ToJson()}};
}

optimize::BatchObjective ppo_objective(const PpoObjectiveOptions& o, JobPool& pool) {
  std::string why;
  if (!o.training.IsValid(&why)) throw InputError(why);
  return [o, &pool](const std::vector<Model>& candidates, std::uint64_t /*generation_seed*/) {
    std::vector<nlohmann::json> jobs;
    for (const Model& m : candidates) {
      jobs.push_back(ppo_design_job(m.design(), ppo_design_seed(o.seed, design_params(m.design())),
                                    ppo_trial_seed(o.seed), o.training, o.threads));
    }
    const JobCache cache(o.cache_dir);
    std::vector<double> scores;
    for (const auto& r : cache.run(pool, jobs, o.progress)) scores.push_back(r.at("score").get<double>());
    return scores;
  };
}

std::string settings_differences(const nlohmann::json& now, const nlohmann::json& then, const std::string& path) {
  std::vector<std::string> out;
  auto add = [&](const std::string& d) {
    if (!d.empty()) out.push_back(d);
  };
  if (now.is_object() && then.is_object()) {
    for (const auto& [k, v] : now.items()) {
      const std::string p = path.empty() ? k : path + "." + k;
      add(then.contains(k) ? settings_differences(v, then.at(k), p) : p + " = " + v.dump() + " (checkpoint: missing)");
    }
    for (const auto& [k, v] : then.items()) {
      if (!now.contains(k)) add((path.empty() ? k : path + "." + k) + " missing (checkpoint: " + v.dump() + ")");
    }
  } else if (now != then) {
    add((path.empty() ? "value" : path) + " = " + now.dump() + " (checkpoint: " + then.dump() + ")");
  }
  std::string joined;
  for (const auto& d : out) joined += (joined.empty() ? "" : "; ") + d;
  return joined;
}

}  // namespace fizzy::experiments
