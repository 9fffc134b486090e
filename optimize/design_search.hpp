#pragma once
// The design search of paper §II-E / SPEC §6: minimize a proxy score (the mean VMC time to
// target) over the six design parameters, with CMA-ES or an NLopt method, in the Table III
// box normalized to [0, 1]⁶, with a checkpoint after every generation so that a killed run
// resumes and ends with exactly the result of an uninterrupted one.
//
// The objective is injected as a batch function, so the run machinery does not depend on
// the controller: candidates of one generation are scored together (in parallel by the
// objective) on the trial set drawn from `generation_seed`.
//
// Files in the output folder (all written atomically, after every generation):
//   checkpoint.json   settings, optimizer state, history, best so far (format in docs/optimization.md)
//   history.csv       one row per generation (columns in kHistoryHeader)
//   best_design.json  {"design": {...}, "score": ..., ...}, accepted by every --design FILE
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "common/paper.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"

namespace fizzy::optimize {

// Scores (lower is better) of the admissible candidates, all on the trial set of
// generation_seed (common random numbers). The candidates arrive as models, built and
// checked once by admissible_model; design_params(m.design()) is the candidate θ. Must
// return one finite score per candidate.
using BatchObjective = std::function<std::vector<double>(
    const std::vector<Model>& candidates, std::uint64_t generation_seed)>;

// u = (θ − lower) / (upper − lower), Table III bounds (dynamics/design.hpp).
DesignParams normalize_design(const DesignParams& theta);
DesignParams denormalize_design(const DesignParams& u);

struct GenerationRecord;

struct DesignSearchOptions {
  std::string algorithm = "cmaes";  // cmaes or an NLopt name (optimize/nlopt_adapter.hpp)
  Design base;                      // everything but the six parameters (R, motor, ...); default `original`
  DesignParams start = design_params(Design{});  // x0 in physical units; default `original`
  double sigma0 = 0.1;              // CMA-ES σ⁽⁰⁾ / NLopt initial step, normalized units
  int population = 200;             // CMA-ES λ; for NLopt the evaluations per history row
  int generations = 50;             // budget: population × generations evaluations
  std::uint64_t seed = 0;           // drives the optimizer and the trial sets
  bool fixed_trials = false;        // one trial set for the whole run (always so for NLopt)
  bool active = true;               // CMA-ES negative weights
  double clearance = 0.013;         // m: sqrt(a² + (b + r)²) > R − clearance scores `penalty`
  double penalty = paper::kTimeLimitS;  // score of a penalized or non-physical design (the time limit)
  nlohmann::json objective_info = nlohmann::json::object();  // describes the objective; a resume must match
  // Stop (as if killed) once this many generations have been run by this call; 0: run to the end.
  int stop_after = 0;
  // Called after each generation (progress output); not part of the result.
  std::function<void(const GenerationRecord&, int total_generations)> on_generation;

  bool IsValid(std::string* why = nullptr) const;
  // The settings a checkpoint records and a resume must match, once (common/field_list.hpp);
  // generations (which may grow), stop_after and on_generation are not among them.
  static constexpr auto Fields() {
    using F = DesignSearchOptions;
    using json_fields::field;
    return std::tuple{field("algorithm", &F::algorithm),
                      field("seed", &F::seed),
                      field("population", &F::population),
                      field("sigma0", &F::sigma0),
                      field("fixed_trials", &F::fixed_trials),
                      field("active", &F::active),
                      field("clearance", &F::clearance),
                      field("penalty", &F::penalty),
                      field("start", &F::start),
                      json_fields::custom("base", &F::base, &base_to_json, &base_from_json),
                      field("objective", &F::objective_info)};
  }

 private:
  static nlohmann::json base_to_json(const Design& d) { return design_to_json(d); }
  static Design base_from_json(const nlohmann::json& j, const std::string& where) {
    return design_from_json(j, where);
  }
};

// One history row. best/mean/std are over the generation's `population` scores (penalized
// candidates count with the penalty, as Figure 3 averages the sampled population).
struct GenerationRecord {
  int generation = 0;          // 1-based
  long evaluations = 0;        // cumulative
  double best = 0.0;           // best score of this generation
  double best_so_far = 0.0;
  double mean = 0.0;
  double std = 0.0;            // population standard deviation (divide by N)
  std::optional<double> sigma; // CMA-ES σ after the update (none for NLopt)
  int penalized = 0;           // candidates scored `penalty` without simulating
  double wall_s = 0.0;         // cumulative wall time of the run (over all sessions), s
};

inline constexpr const char* kHistoryHeader =
    "generation,evaluations,best,best_so_far,mean,std,sigma,penalized,wall_s";

struct DesignSearchResult {
  DesignParams best{};          // best candidate scored (physical units)
  double best_score = 0.0;
  int best_generation = 0;      // generation that scored it (1-based)
  DesignParams final_mean{};    // CMA-ES distribution mean at the end (NLopt: = best)
  long evaluations = 0;
  int generations_done = 0;
  bool finished = false;        // false when stopped by stop_after
  std::vector<GenerationRecord> history;
  double wall_s = 0.0;
};

// Penalty rule of SPEC §6: the model of the design built from `base` and θ, or std::nullopt
// when it scores `penalty` without simulating (block closer than `clearance` to the shell,
// or non-physical: design_error, no exception).
std::optional<Model> admissible_model(const Design& base, const DesignParams& theta, double clearance);

// Runs (or, with resume, continues from out_dir/checkpoint.json) the search, writing the
// files listed above into out_dir (which must exist). On resume, the checkpoint's settings
// must equal those of `options` except `generations` (which may grow), else InputError naming
// the field. Throws InputError for invalid options or a malformed checkpoint.
DesignSearchResult run_design_search(const DesignSearchOptions& options,
                                     const BatchObjective& objective,
                                     const std::filesystem::path& out_dir, bool resume);

// The settings a checkpoint was written with (for a resume that gives no flags), and the
// checkpoint itself. Throw InputError when the folder holds no valid checkpoint.
nlohmann::json read_checkpoint(const std::filesystem::path& out_dir);
DesignSearchOptions options_from_checkpoint(const nlohmann::json& checkpoint);

// history.csv text and best_design.json content, as written.
std::string history_csv(const std::vector<GenerationRecord>& history);
nlohmann::json best_design_json(const DesignSearchOptions& options, const DesignSearchResult& r);

}  // namespace fizzy::optimize
