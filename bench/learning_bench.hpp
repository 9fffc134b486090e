#pragma once
// `fizzy bench --only learning`: the learners' speed on Fizzy with the paper's settings
// (16 envs, two-branch networks, SPEC §5): one network pass in float32 beside float64
// (the peer run in the same process), PPO and SAC environment steps per second for
// rollout alone and for training (rollout + updates), and the wall time the paper's 5M
// steps would take at that rate beside the paper's 5–30 minutes per PPO run.
#include "bench/bench_section.hpp"

namespace fizzy::bench {

BenchReport learning_section(const BenchConfig& config);

}  // namespace fizzy::bench
