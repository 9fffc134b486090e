#pragma once
// Singular configurations of the one-motor ball (paper §II-B): the axle aligned with the
// goal (|s| -> 1), where the virtual spring has no moment about the axle. This study runs
// VMC trials with and without the 1/(1 - |s| + eps) stiffening and measures how success
// and time to target depend on the initial |s|, and how often trials enter and escape the
// singular region |s| > threshold.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "controllers/evaluation.hpp"

namespace fizzy {

struct SingularityOptions {
  int trials = 500;
  std::uint64_t seed = 0;
  int threads = 0;
  double threshold = 0.9;  // |s| above this counts as singular
  // Upper edges of the initial-|s| bins (the first bin starts at 0).
  std::vector<double> bin_edges = {0.2, 0.4, 0.6, 0.8, 0.9, 1.0};
  VmcOptions vmc;          // `stiffen` is overridden: both settings are run
  TaskOptions task;
  IntegratorOptions integrator = rollout_integrator();
  bool IsValid(std::string* why = nullptr) const;
};

struct SingularityTrial {
  double initial_abs_s = 0.0;
  bool success = false;
  double time = 0.0;
  int ticks = 0;
  int singular_ticks = 0;    // ticks ending with |s| > threshold
  int entries = 0;           // times the trial entered the singular region
  int escapes = 0;           // ... and left it again
  bool stuck_at_end = false; // in the region when the trial ended
};

struct SingularityBin {
  double lo = 0.0, hi = 0.0;
  long trials = 0;
  double success_rate = 0.0;
  double median_time = 0.0;
};

struct SingularityRun {
  bool stiffen = true;
  std::vector<SingularityTrial> trials;
  std::vector<SingularityBin> bins;
  double entered_rate = 0.0;        // share of trials that were ever singular
  double escape_rate = 0.0;         // escapes / entries
  double singular_time_share = 0.0; // share of all ticks spent singular
  double success_rate = 0.0;
  double median_time = 0.0;
  double success_if_entered = 0.0;  // success rate among trials that entered
  double success_if_never = 0.0;    // ... and among those that never did
};

// Runs the study on one design with stiffening on, then off (same trials).
std::vector<SingularityRun> singularity_study(const Design& design, const SingularityOptions& o);
nlohmann::json to_json(const SingularityRun& run);

}  // namespace fizzy
