#pragma once
// Cost of the hybrid contact model (issue 15 target: the hybrid 20-trial VMC proxy costs at
// most 1.5x the rolling one on `original`).
//
// Work: the 20-trial VMC design-search proxy (SPEC §6) on `original`, single thread, on the
// proxy integrator (RK4 0.01 s, monitor off) with --contact rolling and --contact hybrid,
// both in SIMD lanes as the search runs them, and the hybrid one also on one lane (its
// path before it ran in lanes); the repeats interleaved in one process (same load for
// all), the ratio taken per repeat and its median reported. Also the
// right-hand-side evaluations per simulated second, and both proxy values (the hybrid
// model changes the score where the ball would hop or skid).
#include "bench/bench_section.hpp"

namespace fizzy::bench {

// The section for `fizzy bench` ("hybrid").
BenchReport hybrid_section(const BenchConfig& config);

}  // namespace fizzy::bench
