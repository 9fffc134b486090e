#pragma once
// `fizzy bench --only lanes`: the SIMD-lane paths against their one-lane selves in the same
// process (right-hand side, the 20-trial VMC proxy, cost against trials and threads, the
// learning vector environment).
#include "bench/bench_section.hpp"

namespace fizzy::bench {
BenchReport lanes_section(const BenchConfig& config);
}  // namespace fizzy::bench
