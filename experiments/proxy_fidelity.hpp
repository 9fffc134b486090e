#pragma once
// `fizzy study proxy-fidelity` (issue 12 §3): is the VMC proxy, which the paper's design
// search minimizes because training a learner per design "would take 139 days" (§II-E), a
// faithful stand-in for the learned controller? For a set of designs it measures
//   proxy   the VMC proxy as the search sees it (mean time to target, 20 trials),
//   vmc     the VMC Table I row on `trials` (500) trials,
//   ppo     PPO trained from scratch on the design for `ppo_steps` (the measured recipe of
//           docs/learning.md), its Table I row on the same `trials` trials; its mean time to
//           target (failures count 20 s) is the PPO score, same meaning and sign as the proxy,
// and how well the proxy ranks designs as PPO does: Spearman ρ and Kendall τ_b with
// bootstrap 95 % intervals, the overlap of the top 20 % under each, and the regret of the
// proxy (PPO score of the proxy's best design − the best PPO score).
//
// Designs: `original`, `optimized`, `path_designs` CMA-ES means along a VMC-proxy search
// from `original` (population path_population, sigma0 0.1, a fresh 20-trial set per
// generation, as the paper's search), and `designs` admissible points of a seeded Latin
// hypercube over the Table III box (batches of `designs` LHS points are drawn until that
// many pass the search's clearance rule; the first in draw order are kept).
//
// Contact (`contact`, --contact rolling|hybrid): the analytic contact model under which the
// proxy, the VMC row and PPO's training and score are measured. The designs are the same
// under either: the path is the search path of the *rolling* proxy, so that a hybrid study
// scores the bodies of the rolling one, label for label (the LHS does not depend on it).
// settings() names the contact only when not rolling: a rolling study's files keep their
// bytes, and a resume under the other model is refused naming "contact". Under hybrid, a
// design whose PPO training diverges (a non-finite simulation: experiments/jobs.cpp) is
// scored the time limit, its record says "diverged", and result.json's summary lists such
// designs ("ppo_diverged") so that the statistics can be redone without them.
//
// Seeds (sub-streams of `seed`): 1 LHS, 2 the CMA-ES path, 3 the 20-trial proxy set, 4 the
// 500-trial set (VMC and PPO see the same trials), PPO training per design as
// experiments/design_objectives.hpp (ppo_design_seed), 6 the bootstrap.
//
// Files in the output folder:
//   study.json          the settings (a --resume must match them; the differing one is named)
//   designs/<key>.json  one record per finished job (VMC row, PPO training); reused on resume
//   designs.csv         one row per design: label, group, the six parameters, every score
//   result.json         every design's record and the summary
//   partial.json        while PPO runs: the summary over the designs finished so far (removed at the end)
//   timing.csv          wall seconds of each PPO training and evaluation (not a result)
//   proxy_fidelity.png  PPO score against VMC proxy, presets and path marked
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dynamics/design.hpp"
#include "dynamics/simulator.hpp"
#include "experiments/job_pool.hpp"

namespace fizzy::experiments {

struct ProxyFidelityOptions {
  int designs = 24;                 // Latin-hypercube designs (admissible)
  int path_designs = 6;             // CMA-ES means along the VMC search path
  int path_population = 16;
  int path_generations = 12;
  std::int64_t ppo_steps = 1'000'000;
  int ppo_envs = 16;
  int trials = 500;                 // Table I rows and the PPO score
  int proxy_trials = 20;            // the proxy as the search sees it
  int bootstrap = 2000;             // resamples of the designs
  double top_fraction = 0.2;        // "top 20 %"
  std::uint64_t seed = 0;
  ContactModel contact = kTaskContactModel;  // of every measurement (not of the designs)
  int threads = 1;                  // per rank; results do not depend on it

  bool IsValid(std::string* why = nullptr) const;
  nlohmann::json settings() const;  // everything that changes a result (not threads)
};

struct StudyDesign {
  std::string label;   // "original", "optimized", "path_g4", "lhs_07"
  std::string group;   // preset | path | lhs
  Design design;
};

// The designs of the study in order (presets, path, LHS); the path runs VMC-proxy jobs on `pool`.
std::vector<StudyDesign> proxy_fidelity_designs(const ProxyFidelityOptions& o, JobPool& pool);

// The summary of result.json from per-design scores (exposed for tests).
nlohmann::json proxy_fidelity_summary(const std::vector<double>& proxy, const std::vector<double>& vmc_mean,
                                      const std::vector<double>& ppo, const std::vector<std::string>& labels,
                                      const ProxyFidelityOptions& o);

// Runs (or with resume continues) the study into out_dir; returns result.json's content.
// InputError for invalid options, an existing run without --resume, or a resume whose
// settings differ (named).
nlohmann::json run_proxy_fidelity(const ProxyFidelityOptions& o, const std::filesystem::path& out_dir, bool resume,
                                  bool plot, JobPool& pool, std::ostream& log);

}  // namespace fizzy::experiments
