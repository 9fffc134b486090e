#pragma once
// Speed of the reduced-coordinate dynamics (issue 2 targets: <= 150 ns per right-hand
// side, <= 2 ms per 20 simulated seconds of the original design).
//
// Timings are wall-clock, best of `repeats` (the least disturbed by other processes on a
// shared machine) with the median beside it. Each rollout also reports its accuracy: the
// distance between its final centre position and a CVODE rtol 1e-12 reference.
#include <string>
#include <vector>

#include "bench/bench_section.hpp"

namespace fizzy::bench {

struct RhsTiming {
  double ns_best = 0, ns_median = 0;          // state_derivative alone
  double ns_contact_best = 0, ns_contact_median = 0;  // with the contact force as well
  long evaluations = 0;                       // per timed batch
};

struct RolloutTiming {
  std::string name;     // e.g. "passive/adams rtol 1e-6"
  std::string command;  // "passive" or "random 10 Hz"
  std::string method;   // "adams" or "rk4"
  double rtol = 0;      // CVODE only
  double step = 0;      // RK4 requested step, s
  double ms_best = 0, ms_median = 0;  // wall time for the whole span
  double cpu_ms_best = 0, cpu_ms_median = 0;  // process CPU time for the same
  long rhs_evaluations = 0;           // per rollout (includes contact monitoring)
  double final_position_error = 0;    // m, against the reference
};

struct DynamicsBenchResult {
  double simulated_seconds = 20.0;
  RhsTiming rhs;
  std::vector<RolloutTiming> rollouts;
};

DynamicsBenchResult run_dynamics_bench(const BenchConfig& config);
nlohmann::json to_json(const DynamicsBenchResult& r);
std::string to_text(const DynamicsBenchResult& r);

// The section for `fizzy bench`.
BenchReport dynamics_section(const BenchConfig& config);

}  // namespace fizzy::bench
