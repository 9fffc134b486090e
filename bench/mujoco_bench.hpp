#pragma once
// The same work on both backends (issue 4 target: the analytic backend >= 30x faster than
// MuJoCo at equal or better accuracy against the tight-tolerance reference).
//
// Work: the 20-trial VMC design-search proxy (SPEC §6) on one design, single thread, on
// the analytic rollout integrator and on MuJoCo at its sweep-chosen settings; simulated
// seconds per wall second over those trials. Accuracy: max position error against the
// CVODE rtol 1e-11 reference over the four unflagged validation cases (5 s each), for
// MuJoCo, the analytic rollout step, and the analytic step that matches MuJoCo's accuracy.
#include <string>

#include "bench/bench_section.hpp"

namespace fizzy::bench {

// The section for `fizzy bench` ("mujoco").
BenchReport mujoco_section(const BenchConfig& config);

}  // namespace fizzy::bench
