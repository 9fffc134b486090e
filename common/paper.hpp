#pragma once
// The paper's published numbers (/work/shared/paper.md), in one place for every report,
// study and preset. Constants only, no dependencies: any module may include it (it sits in
// common/ rather than experiments/ so that the design presets in dynamics/ and the studies
// in validation/ use the same values as the reports).
#include <array>

namespace fizzy::paper {

// Table I: one controller on one body. Median over 500 trials; [p05, p95] is "the range of
// 90% of the values"; failed trials count as the 20 s time limit.
struct TableIRow {
  double success_rate;
  double median_time_s;
  double p05_time_s;
  double p95_time_s;
};
inline constexpr TableIRow kTableIOriginalPpo{0.92, 9.6, 2.45, 20.0};
inline constexpr TableIRow kTableIOriginalSac{0.93, 7.3, 1.35, 20.0};
inline constexpr TableIRow kTableIOriginalVmc{0.46, 20.0, 1.3, 20.0};
inline constexpr TableIRow kTableIFoundPpo{1.0, 2.6, 1.1, 4.65};
inline constexpr TableIRow kTableIFoundSac{1.0, 2.3, 1.0, 4.1};
inline constexpr TableIRow kTableIFoundVmc{0.994, 3.2, 1.1, 7.5};
inline constexpr int kTableITrials = 500;

// Table II: the six design parameters (m_s, m_a, m_b in kg; a, r, b in m), in the order of
// dynamics/design.hpp's kDesignParamNames.
inline constexpr std::array<double, 6> kTableIIOriginal = {0.150, 0.027, 0.150, 0.0136, 0.0316, 0.0248};
inline constexpr std::array<double, 6> kTableIIOptimized = {0.0569, 0.1491, 0.2765, 0.0013, 0.0487, 0.0015};

// Table III (search bounds) lives with the design it bounds: dynamics/design.hpp
// kDesignLower / kDesignUpper.

// Appendix A-1 / §II-E: CMA-ES σ⁽⁰⁾ = 0.1, population 200, 50 iterations, 20 VMC trials per
// design. A design whose block comes too close to the shell scores a constant penalty of
// 20, "the worst possible score": the task's time limit (the clearance is SPEC §6's).
inline constexpr double kCmaesSigma0 = 0.1;
inline constexpr int kCmaesPopulation = 200;
inline constexpr int kCmaesGenerations = 50;
inline constexpr int kProxyTrials = 20;
inline constexpr double kTimeLimitS = 20.0;

// Appendix A-2: PPO and SAC are trained for 5M environment steps per agent.
inline constexpr long kTrainingSteps = 5'000'000;

// Figures 2 and 5: fixed goals and starts per goal.
inline constexpr int kFigure2Goals = 4;
inline constexpr int kFigure2PerGoal = 20;
inline constexpr int kFigure5Goals = 8;
inline constexpr int kFigure5PerGoal = 50;

}  // namespace fizzy::paper
