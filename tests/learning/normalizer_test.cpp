#include <catch2/catch.hpp>

#include "common/random.hpp"
#include "learning/normalizer.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::learning;

TEST_CASE("RunningMeanStd: batch merging equals one merge, and matches the closed form",
          "[learning][normalizer]") {
  Rng rng(3);
  Eigen::MatrixXd data(2, 1000);
  for (Eigen::Index j = 0; j < data.cols(); ++j) {
    data(0, j) = rng.normal(3.0, 2.0);
    data(1, j) = rng.uniform(-1.0, 5.0);
  }
  RunningMeanStd one(2), many(2);
  one.update(data);
  for (int k = 0; k < 10; ++k) many.update(data.middleCols(100 * k, 100));
  CHECK((one.mean() - many.mean()).norm() < test::kMergeRel * one.mean().norm());
  CHECK((one.var() - many.var()).norm() < test::kMergeRel * one.var().norm());
  CHECK(one.count() == Approx(1000.0001));
  // Closed form: the data pooled with the prior pseudo-sample (mean 0, var 1, count 1e-4).
  const double c0 = 1e-4, n = 1000.0;
  const Eigen::VectorXd m = data.rowwise().mean();
  const Eigen::VectorXd v = (data.colwise() - m).array().square().rowwise().sum() / n;
  const Eigen::VectorXd mean = m * n / (n + c0);
  const Eigen::VectorXd var = (c0 * Eigen::VectorXd::Ones(2) + v * n + m.cwiseAbs2() * c0 * n / (n + c0)) / (n + c0);
  CHECK((one.mean() - mean).norm() < test::kMergeRel * mean.norm());
  CHECK((one.var() - var).norm() < test::kMergeRel * var.norm());
}

TEST_CASE("Observation normalizer standardizes and clips", "[learning][normalizer]") {
  ObsNormalizer n(1, true);
  Eigen::MatrixXd batch(1, 4);
  batch << 1.0, 2.0, 3.0, 4.0;
  n.update(batch);
  Eigen::MatrixXd out(1, 4);
  n.normalize(batch, out);
  CHECK(out.mean() == Approx(0.0).margin(test::kPriorRel));
  CHECK(out.array().square().mean() == Approx(1.0).epsilon(test::kPriorRel));
  Eigen::MatrixXd far(1, 1), far_out(1, 1);
  far << 1e6;
  n.normalize(far, far_out);
  CHECK(far_out(0, 0) == NormalizerConstants::kClip);
  ObsNormalizer off(1, false);
  off.update(batch);
  off.normalize(batch, out);
  CHECK(out == batch);
}

TEST_CASE("Reward normalizer follows the discounted return", "[learning][normalizer]") {
  // Two envs, γ = 0.5. Returns: tick 1 (1, 2), env 0 ends; tick 2 (0 + 3, 0.5*2 + 1).
  RewardNormalizer rn(2, 0.5, true);
  Eigen::VectorXd r(2);
  r << 1.0, 2.0;
  rn.update(r, {1, 0});
  r << 3.0, 1.0;
  rn.update(r, {0, 0});
  RunningMeanStd expected(1);
  Eigen::MatrixXd a(1, 2), b(1, 2);
  a << 1.0, 2.0;
  b << 3.0, 2.0;
  expected.update(a);
  expected.update(b);
  CHECK(rn.stats().var()[0] == Approx(expected.var()[0]).epsilon(test::kMergeRel));
  CHECK(rn.normalize(2.0) ==
        Approx(2.0 / std::sqrt(expected.var()[0] + NormalizerConstants::kEpsilon)));
}
