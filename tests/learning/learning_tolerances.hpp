#pragma once
// Named tolerances for the learning tests, with the reason each is what it is.
namespace fizzy::test {

// Central differences with h = 1e-6 on O(1) double-precision functions: truncation
// error ~h² = 1e-12, round-off ~eps/h = 1e-10; 1e-6 relative leaves ample margin.
inline constexpr double kFiniteDiffStep = 1e-6;
inline constexpr double kFiniteDiffRel = 1e-6;
// Closed forms computed in a different order than the implementation (sums of a few
// terms): round-off only.
inline constexpr double kAlgebraAbs = 1e-12;
// Running statistics merged in several batches vs. one batch (Chan's update reorders
// sums over ~1e3 samples).
inline constexpr double kMergeRel = 1e-10;

// The normalizer's prior pseudo-count (1e-4, SB3) shifts the statistics of a 4-sample
// batch by ~1e-4 relative.
inline constexpr double kPriorRel = 1e-3;

// A float32 pass against the float64 one on the paper's network (fan-in ≤ 256, O(1)
// activations): each layer adds ~sqrt(fan-in) * 6e-8 relative error, six layers.
inline constexpr double kFloat32PassRel = 1e-5;

}  // namespace fizzy::test
