#pragma once
// The design-search run of `fizzy optimize` (without --benchmark): one run folder, the options
// of a fresh run or those of the checkpoint being resumed (settings given again must agree
// with it), the objective (the VMC proxy on one rank or spread over a JobPool's ranks, or PPO
// trained per design), the search itself (optimize/design_search.hpp), Figure 3 and Table II.
//
// Each settings field below is set by the `fizzy optimize` flag of the same name
// (population -> --population), so errors that depend on the checkpoint name that flag
// ("--resume: --trials 5 conflicts with the checkpoint's 3"); the flag-only checks
// (--out vs --resume, --benchmark flags) stay in apps/cmd_optimize.cpp.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "experiments/job_pool.hpp"
#include "optimize/design_search.hpp"

namespace fizzy::experiments {

struct DesignSearchRunOptions {
  std::filesystem::path dir;  // the run folder (created for a fresh run)
  bool resume = false;        // continue the checkpoint in `dir`
  // Settings; unset: a fresh run's default, or on resume the checkpoint's value.
  std::optional<std::string> algorithm;     // cmaes or an NLopt name
  std::optional<std::uint64_t> seed;
  std::optional<int> population;
  std::optional<int> generations;
  std::optional<double> sigma0;
  std::optional<bool> fixed_trials;
  std::optional<bool> active;
  std::optional<double> clearance;
  std::optional<std::string> design;        // start design: preset or JSON file (default original)
  std::optional<std::string> objective;     // vmc (default) or ppo
  std::optional<int> trials;                // vmc: proxy trials per design (default 20)
  // --contact of the objective (VMC proxy or PPO): absent, the task's (hybrid) for a new
  // run and the checkpoint's for a resume (rolling if its record names none).
  std::optional<std::string> contact;
  // --constants spec|paper-calibrated|FILE (controllers/constants.hpp): the start design's
  // motor (a design file's own motor fields win) and the VMC proxy's K, epsilon, carrot.
  // Unset: spec, or on resume the checkpoint's (which the settings diff then compares).
  std::optional<std::string> constants;
  std::optional<std::int64_t> ppo_steps;    // ppo: training budget per design
  std::optional<int> ppo_trials;            // ppo: trials of the fixed evaluation set
  std::optional<int> ppo_envs;              // ppo: vector-environment lanes
  // Not settings (a resume may change them).
  int threads = 0;      // worker threads per rank (0: all cores)
  int stop_after = 0;   // stop after this many generations of this call, as if killed; 0: never
  bool plot = true;     // draw DIR/figure3.png when finished

  // The rules that need no checkpoint: dir given, trials >= 1, threads >= 0, objective
  // vmc or ppo, stop_after >= 0.
  bool IsValid(std::string* why = nullptr) const;
};

struct DesignSearchRunResult {
  optimize::DesignSearchOptions options;   // as run (after the checkpoint merge)
  optimize::DesignSearchResult result;
  nlohmann::json table_ii;                 // paper Table II: original, paper optimized, found
  nlohmann::json summary;                  // what `fizzy optimize --json` prints
};

// Checks everything before writing anything (InputError, nothing created), then runs or
// resumes the search; one progress line per generation to `log`.
DesignSearchRunResult run_design_search_folder(const DesignSearchRunOptions& options, JobPool& pool,
                                               std::ostream& log);

// Table II as {"m_s": {"unit": "g", "original": ..., "paper_optimized": ..., "found": ...}, ...}
// (masses in g, lengths in cm), and as the aligned text `fizzy optimize` prints.
nlohmann::json table_ii(const DesignParams& found);
std::string table_ii_text(const nlohmann::json& table);

}  // namespace fizzy::experiments
