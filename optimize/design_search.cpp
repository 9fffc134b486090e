#include "optimize/design_search.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <Eigen/Core>

#include "common/checkpoint.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "common/random.hpp"
#include "optimize/cmaes.hpp"
#include "optimize/nlopt_adapter.hpp"

namespace fizzy::optimize {

namespace {

const checkpoint::Format kCheckpointFormat{"fizzy-design-search", 1};
// Sub-streams of the run seed: the optimizer's own draws and the trial sets.
constexpr std::uint64_t kOptimizerStream = 1;
constexpr std::uint64_t kTrialStream = 2;

// Thrown from inside the NLopt objective to stop a run after `stop_after` generations; the
// adapter passes foreign exceptions through.
struct StopRun {};

// Shortest decimal that parses back to the same double: history.csv is byte-identical
// between an uninterrupted and a resumed run.
std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

Eigen::VectorXd to_vec(const DesignParams& p) {
  return Eigen::Map<const Eigen::VectorXd>(p.data(), kNumDesignParams);
}
DesignParams to_params(const Eigen::VectorXd& v) {
  DesignParams p{};
  for (int i = 0; i < kNumDesignParams; ++i) p[i] = v[i];
  return p;
}

std::uint64_t generation_seed(const DesignSearchOptions& o, int generation) {
  const std::uint64_t base = derive_seed(o.seed, kTrialStream);
  return o.fixed_trials || o.algorithm != "cmaes"
             ? base
             : derive_seed(base, static_cast<std::uint64_t>(generation));
}

// Scores of one batch: penalized and non-physical candidates get `penalty` without being
// passed to the objective; the others are scored together on the trial set of `seed`.
std::vector<double> score_batch(const DesignSearchOptions& o, const BatchObjective& objective,
                                const std::vector<DesignParams>& thetas, std::uint64_t seed,
                                int* penalized) {
  std::vector<double> scores(thetas.size(), o.penalty);
  std::vector<Model> feasible;
  std::vector<std::size_t> index;
  for (std::size_t k = 0; k < thetas.size(); ++k) {
    if (auto m = admissible_model(o.base, thetas[k], o.clearance)) {
      feasible.push_back(std::move(*m));
      index.push_back(k);
    }
  }
  *penalized = static_cast<int>(thetas.size() - feasible.size());
  if (feasible.empty()) return scores;
  const std::vector<double> f = objective(feasible, seed);
  if (f.size() != feasible.size()) {
    throw std::runtime_error("design objective returned " + std::to_string(f.size()) +
                             " scores for " + std::to_string(feasible.size()) + " designs");
  }
  for (std::size_t k = 0; k < f.size(); ++k) {
    if (!std::isfinite(f[k])) throw std::runtime_error("design objective returned a non-finite score");
    scores[index[k]] = f[k];
  }
  return scores;
}

nlohmann::json settings_json(const DesignSearchOptions& o) { return json_fields::fields_to_json(o); }

nlohmann::json record_json(const GenerationRecord& r) {
  return {{"generation", r.generation}, {"evaluations", r.evaluations},
          {"best", r.best},             {"best_so_far", r.best_so_far},
          {"mean", r.mean},             {"std", r.std},
          {"sigma", r.sigma ? nlohmann::json(*r.sigma) : nlohmann::json(nullptr)},
          {"penalized", r.penalized},   {"wall_s", r.wall_s}};
}

GenerationRecord record_from_json(const nlohmann::json& j) {
  GenerationRecord r;
  r.generation = j.at("generation").get<int>();
  r.evaluations = j.at("evaluations").get<long>();
  r.best = j.at("best").get<double>();
  r.best_so_far = j.at("best_so_far").get<double>();
  r.mean = j.at("mean").get<double>();
  r.std = j.at("std").get<double>();
  if (!j.at("sigma").is_null()) r.sigma = j.at("sigma").get<double>();
  r.penalized = j.at("penalized").get<int>();
  r.wall_s = j.at("wall_s").get<double>();
  return r;
}

// Running state shared by both algorithms.
struct Run {
  const DesignSearchOptions& o;
  const std::filesystem::path& dir;
  DesignSearchResult result;
  bool have_best = false;
  RunClock clock;  // wall time over all sessions (the earlier ones from the checkpoint)
  int ran_this_session = 0;

  double wall() const { return clock.total(); }

  void observe(const std::vector<DesignParams>& thetas, const std::vector<double>& scores,
               int generation) {
    for (std::size_t k = 0; k < scores.size(); ++k) {
      if (!have_best || scores[k] < result.best_score) {
        result.best = thetas[k];
        result.best_score = scores[k];
        result.best_generation = generation;
        have_best = true;
      }
    }
    result.evaluations += static_cast<long>(scores.size());
  }

  GenerationRecord add_record(int generation, const std::vector<double>& scores,
                              std::optional<double> sigma, int penalized) {
    GenerationRecord r;
    r.generation = generation;
    r.evaluations = result.evaluations;
    const Eigen::Map<const Eigen::VectorXd> s(scores.data(), static_cast<long>(scores.size()));
    r.best = s.minCoeff();
    r.best_so_far = result.best_score;
    r.mean = s.mean();
    r.std = std::sqrt((s.array() - r.mean).square().mean());
    r.sigma = sigma;
    r.penalized = penalized;
    r.wall_s = wall();
    result.history.push_back(r);
    result.generations_done = generation;
    return r;
  }

  void write(const nlohmann::json& optimizer_state) {
    nlohmann::json hist = nlohmann::json::array();
    for (const auto& r : result.history) hist.push_back(record_json(r));
    nlohmann::json best = nullptr;
    if (have_best) {
      best = {{"params", result.best}, {"score", result.best_score},
              {"generation", result.best_generation}};
    }
    const nlohmann::json ckpt = {{"format", kCheckpointFormat.name},
                                 {"version", kCheckpointFormat.version},
                                 {"settings", settings_json(o)},
                                 {"generations", o.generations},
                                 {"state",
                                  {{"generation", result.generations_done},
                                   {"evaluations", result.evaluations},
                                   {"wall_s", result.history.empty() ? 0.0 : result.history.back().wall_s},
                                   {"best", best}}},
                                 {"history", hist},
                                 {"optimizer", optimizer_state}};
    // Checkpoint last: a kill between the writes leaves the previous checkpoint consistent,
    // and the resumed run rewrites the other two files.
    write_text_atomic(dir / "history.csv", history_csv(result.history));
    if (have_best) write_json_atomic(dir / "best_design.json", best_design_json(o, result));
    write_json_atomic(dir / "checkpoint.json", ckpt);
  }

  // After a generation's files are written: progress, and the stop_after check.
  bool should_stop(const GenerationRecord& r) {
    if (o.on_generation) o.on_generation(r, o.generations);
    ++ran_this_session;
    return o.stop_after > 0 && ran_this_session >= o.stop_after && r.generation < o.generations;
  }
};

void restore_common(Run& run, const nlohmann::json& ckpt) {
  const nlohmann::json& st = ckpt.at("state");
  run.result.generations_done = st.at("generation").get<int>();
  run.result.evaluations = st.at("evaluations").get<long>();
  const double wall_before = st.at("wall_s").get<double>();
  if (!std::isfinite(wall_before) || wall_before < 0.0) {
    throw InputError("--resume: checkpoint field 'state.wall_s' must be >= 0");
  }
  run.clock = RunClock(wall_before);
  if (!st.at("best").is_null()) {
    run.have_best = true;
    run.result.best = st.at("best").at("params").get<DesignParams>();
    run.result.best_score = st.at("best").at("score").get<double>();
    run.result.best_generation = st.at("best").at("generation").get<int>();
  }
  for (const auto& r : ckpt.at("history")) run.result.history.push_back(record_from_json(r));
  if (run.result.generations_done < 0 || run.result.evaluations < 0 ||
      static_cast<int>(run.result.history.size()) != run.result.generations_done) {
    throw InputError("--resume: checkpoint history and generation count disagree");
  }
  // history.csv and best_design.json are rebuilt from the checkpoint (the commit point):
  // whatever a kill between the renames left in the folder is replaced.
  write_text_atomic(run.dir / "history.csv", history_csv(run.result.history));
  if (run.have_best) write_json_atomic(run.dir / "best_design.json", best_design_json(run.o, run.result));
}

// Every setting must equal the checkpoint's (one readable diff of all that differ); only
// the generation budget may grow.
void check_resume_settings(const DesignSearchOptions& o, const nlohmann::json& ckpt) {
  checkpoint::require_same_settings(ckpt.at("settings"), settings_json(o));
  const int done = ckpt.at("state").at("generation").get<int>();
  if (o.generations < done) {
    throw InputError("--generations " + std::to_string(o.generations) +
                     " is below the checkpoint's completed " + std::to_string(done));
  }
}

void run_cmaes(Run& run, const BatchObjective& objective, const nlohmann::json* ckpt) {
  const DesignSearchOptions& o = run.o;
  std::optional<Cmaes> es;
  if (ckpt) {
    try {
      es = Cmaes::from_json(ckpt->at("optimizer"));
    } catch (const std::exception& e) {
      throw InputError(std::string("--resume: ") + e.what());
    }
    if (es->state().generation != run.result.generations_done) {
      throw InputError("--resume: optimizer state and history disagree on the generation");
    }
  } else {
    CmaesOptions co;
    co.population = o.population;
    co.sigma0 = o.sigma0;
    co.active = o.active;
    co.lower.assign(kNumDesignParams, 0.0);
    co.upper.assign(kNumDesignParams, 1.0);
    co.seed = derive_seed(o.seed, kOptimizerStream);
    es.emplace(to_vec(normalize_design(o.start)), co);
  }
  while (run.result.generations_done < o.generations) {
    const int g = run.result.generations_done + 1;
    const std::vector<Eigen::VectorXd> us = es->ask();
    std::vector<DesignParams> thetas;
    for (const auto& u : us) thetas.push_back(denormalize_design(to_params(u)));
    int penalized = 0;
    const std::vector<double> scores = score_batch(o, objective, thetas, generation_seed(o, g), &penalized);
    es->tell(us, scores);
    run.observe(thetas, scores, g);
    const GenerationRecord r = run.add_record(g, scores, es->state().sigma, penalized);
    run.write(es->to_json());
    if (run.should_stop(r)) return;
  }
  run.result.final_mean = denormalize_design(to_params(es->state().mean));
  run.result.finished = true;
}

// NLopt has no state to save; its run is a deterministic function of its seed and the values
// returned. The checkpoint keeps every (u, score) pair and a resume replays them: NLopt is
// restarted from scratch and fed the logged scores (checked bit for bit against the points it
// asks for) until it reaches the first unlogged evaluation.
void run_nlopt(Run& run, const BatchObjective& objective, const nlohmann::json* ckpt) {
  const DesignSearchOptions& o = run.o;
  struct Entry {
    DesignParams u;
    double score;
    int penalized;
  };
  std::vector<Entry> log;
  if (ckpt) {
    for (const auto& e : ckpt->at("optimizer").at("log")) {
      log.push_back({e.at(0).get<DesignParams>(), e.at(1).get<double>(), e.at(2).get<int>()});
    }
    if (static_cast<long>(log.size()) != run.result.evaluations) {
      throw InputError("--resume: NLopt evaluation log and evaluation count disagree");
    }
  }
  auto state_json = [&] {
    nlohmann::json l = nlohmann::json::array();
    for (const auto& e : log) l.push_back({e.u, e.score, e.penalized});
    return nlohmann::json{{"algorithm", o.algorithm}, {"log", l}};
  };
  const long budget = static_cast<long>(o.population) * o.generations;
  std::size_t calls = 0;
  auto finish_block = [&](std::size_t begin) {
    std::vector<double> scores;
    int penalized = 0;
    for (std::size_t k = begin; k < log.size(); ++k) {
      scores.push_back(log[k].score);
      penalized += log[k].penalized;
    }
    const GenerationRecord r = run.add_record(run.result.generations_done + 1, scores, std::nullopt, penalized);
    run.write(state_json());
    if (run.should_stop(r)) throw StopRun{};
  };
  auto f = [&](const Eigen::VectorXd& u_vec) -> double {
    const DesignParams u = to_params(u_vec);
    const std::size_t idx = calls++;
    if (idx < log.size()) {
      if (log[idx].u != u) throw std::runtime_error("--resume: NLopt replay diverged from the checkpoint");
      return log[idx].score;
    }
    const DesignParams theta = denormalize_design(u);
    int penalized = 0;
    const double score = score_batch(o, objective, {theta}, generation_seed(o, 0), &penalized)[0];
    log.push_back({u, score, penalized});
    run.observe({theta}, {score}, run.result.generations_done + 1);
    if (log.size() % static_cast<std::size_t>(o.population) == 0) finish_block(log.size() - o.population);
    return score;
  };
  NloptOptions no;
  no.algorithm = o.algorithm;
  no.max_evaluations = budget;
  no.seed = derive_seed(o.seed, kOptimizerStream);
  no.initial_step = o.sigma0;
  if (static_cast<long>(log.size()) < budget) {
    try {
      nlopt_minimize_unit_box(f, to_vec(normalize_design(o.start)), no);
    } catch (const StopRun&) {
      return;
    }
    // A method that ends inside a block (no evaluations left to restart with) closes it here.
    const std::size_t rows_done = static_cast<std::size_t>(run.result.generations_done);
    const std::size_t covered = rows_done * static_cast<std::size_t>(o.population);
    if (log.size() > covered) {
      try {
        finish_block(covered);
      } catch (const StopRun&) {
        return;
      }
    }
  }
  run.result.final_mean = run.result.best;
  run.result.finished = true;
}

}  // namespace

DesignParams normalize_design(const DesignParams& theta) {
  DesignParams u{};
  for (int i = 0; i < kNumDesignParams; ++i) {
    u[i] = (theta[i] - kDesignLower[i]) / (kDesignUpper[i] - kDesignLower[i]);
  }
  return u;
}

DesignParams denormalize_design(const DesignParams& u) {
  DesignParams theta{};
  for (int i = 0; i < kNumDesignParams; ++i) {
    theta[i] = kDesignLower[i] + u[i] * (kDesignUpper[i] - kDesignLower[i]);
  }
  return theta;
}

bool DesignSearchOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (algorithm != "cmaes" && !is_nlopt_algorithm(algorithm)) {
    return fail("--algorithm: unknown algorithm '" + algorithm + "' (cmaes or an NLopt name)");
  }
  if (population < 2) return fail("--population must be >= 2 (got " + std::to_string(population) + ")");
  if (const std::string m = cmaes_memory_shortfall(kNumDesignParams, population); !m.empty()) {
    return fail("--population: " + m);
  }
  if (generations < 1) return fail("--generations must be >= 1 (got " + std::to_string(generations) + ")");
  if (!(sigma0 > 0.0 && sigma0 <= 1.0)) return fail("--sigma0 must be in (0, 1] (normalized box units)");
  if (!(clearance >= 0.0) || !std::isfinite(clearance)) return fail("--clearance must be >= 0");
  if (!std::isfinite(penalty)) return fail("penalty must be finite");
  if (stop_after < 0) return fail("--stop-after must be >= 0");
  for (int i = 0; i < kNumDesignParams; ++i) {
    if (!(start[i] >= kDesignLower[i] && start[i] <= kDesignUpper[i])) {
      return fail(std::string("start design: ") + kDesignParamNames[i] + " = " + fmt(start[i]) +
                  " is outside the search bounds [" + fmt(kDesignLower[i]) + ", " +
                  fmt(kDesignUpper[i]) + "]");
    }
  }
  return true;
}

std::optional<Model> admissible_model(const Design& base, const DesignParams& theta,
                                      double clearance) {
  const Design d = with_design_params(base, theta);
  if (!(block_reach(d) <= d.R - clearance)) return std::nullopt;  // also catches NaN
  if (!design_error(d).empty()) return std::nullopt;
  return Model(d);
}

std::string history_csv(const std::vector<GenerationRecord>& history) {
  std::ostringstream out;
  out << kHistoryHeader << "\n";
  for (const auto& r : history) {
    out << r.generation << "," << r.evaluations << "," << fmt(r.best) << "," << fmt(r.best_so_far)
        << "," << fmt(r.mean) << "," << fmt(r.std) << "," << (r.sigma ? fmt(*r.sigma) : "") << ","
        << r.penalized << "," << fmt(r.wall_s) << "\n";
  }
  return out.str();
}

nlohmann::json best_design_json(const DesignSearchOptions& o, const DesignSearchResult& r) {
  nlohmann::json final_mean = nlohmann::json::object();
  if (r.finished) {
    for (int i = 0; i < kNumDesignParams; ++i) final_mean[kDesignParamNames[i]] = r.final_mean[i];
  }
  return {{"design", design_to_json(with_design_params(o.base, r.best))},
          {"score", r.best_score},
          {"score_generation", r.best_generation},
          {"evaluations", r.evaluations},
          {"generations_done", r.generations_done},
          {"finished", r.finished},
          {"algorithm", o.algorithm},
          {"seed", o.seed},
          {"objective", o.objective_info},
          {"final_mean", final_mean}};
}

nlohmann::json read_checkpoint(const std::filesystem::path& out_dir) {
  if (!std::filesystem::is_directory(out_dir)) {
    throw InputError("--resume: '" + out_dir.string() + "' is not a folder");
  }
  return checkpoint::read_checkpoint(out_dir / "checkpoint.json", kCheckpointFormat,
                                     {"settings", "generations", "state", "history", "optimizer"});
}

DesignSearchOptions options_from_checkpoint(const nlohmann::json& ckpt) {
  DesignSearchOptions o;
  try {
    // InputError naming checkpoint.settings.<field> for a missing or wrong setting.
    json_fields::fields_from_json(ckpt.at("settings"), "checkpoint.settings", o, json_fields::Missing::kRefuse);
    o.generations = ckpt.at("generations").get<int>();
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("--resume: malformed checkpoint: ") + e.what());
  }
  return o;
}

DesignSearchResult run_design_search(const DesignSearchOptions& options,
                                     const BatchObjective& objective,
                                     const std::filesystem::path& out_dir, bool resume) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  if (!std::filesystem::is_directory(out_dir)) {
    throw InputError("output folder '" + out_dir.string() + "' does not exist");
  }
  Run run{options, out_dir, {}, false, {}, 0};
  nlohmann::json ckpt;
  if (resume) {
    ckpt = read_checkpoint(out_dir);
    check_resume_settings(options, ckpt);
    try {
      restore_common(run, ckpt);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(std::string("--resume: malformed checkpoint: ") + e.what());
    }
  }
  try {
    if (options.algorithm == "cmaes") {
      run_cmaes(run, objective, resume ? &ckpt : nullptr);
    } else {
      run_nlopt(run, objective, resume ? &ckpt : nullptr);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InputError(std::string("--resume: malformed checkpoint: ") + e.what());
  }
  if (run.result.finished && run.have_best) {
    // Final files: best_design.json now carries the final mean and finished = true.
    write_json_atomic(out_dir / "best_design.json", best_design_json(options, run.result));
  }
  run.result.wall_s = run.wall();
  return run.result;
}

}  // namespace fizzy::optimize
