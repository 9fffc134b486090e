// CMA-ES: strategy constants, determinism, bounds, checkpoint round trip, step-size control.
#include "optimize/cmaes.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>

#include "optimize/benchmarks.hpp"

namespace fizzy::optimize {
namespace {

// Double-precision sums of ≤ 1000 terms of size ≤ 1.
constexpr double kSumTol = 1e-12;
// μ_eff for λ = 10 as printed by the reference implementation (pycma: "mueff=3.17"); the
// closed form gives 3.16733, so 1e-4 covers only the rounding of our own hand check.
constexpr double kMuEffLambda10 = 3.16733;
constexpr double kMuEffTol = 1e-4;

double run_to_target(const CmaesOptions& o, const Eigen::VectorXd& x0, double (*f)(const Eigen::VectorXd&),
                     int generations) {
  Cmaes es(x0, o);
  for (int g = 0; g < generations; ++g) {
    const auto xs = es.ask();
    std::vector<double> fs;
    for (const auto& x : xs) fs.push_back(f(x));
    es.tell(xs, fs);
  }
  return es.state().best_f;
}

TEST_CASE("CMA-ES default constants follow the tutorial's Table 1", "[cmaes]") {
  const CmaesParameters p = cmaes_parameters(10, 10, true);
  CHECK(p.mu == 5);
  CHECK(p.mu_eff == Approx(kMuEffLambda10).margin(kMuEffTol));
  CHECK(p.weights.head(p.mu).sum() == Approx(1.0).margin(kSumTol));
  // The negative tail sums to −min(α⁻_μ, α⁻_μeff, α⁻_posdef).
  const double alpha = std::min({p.alpha_mu_minus, p.alpha_mueff_minus, p.alpha_posdef_minus});
  CHECK(p.weights.tail(p.lambda - p.mu).sum() == Approx(-alpha).margin(kSumTol));
  for (int i = 1; i < p.lambda; ++i) CHECK(p.weights[i] < p.weights[i - 1]);
  CHECK(p.c_1 == Approx(2.0 / (11.3 * 11.3 + p.mu_eff)));
  CHECK(p.c_sigma == Approx((p.mu_eff + 2.0) / (10.0 + p.mu_eff + 5.0)));
  CHECK(p.c_1 + p.c_mu <= 1.0);
  CHECK(p.chi_n == Approx(std::sqrt(10.0) * (1.0 - 1.0 / 40.0 + 1.0 / 2100.0)));
  // The tutorial's lazy schedule: max(1, ⌊1/(10 n (c_1 + c_μ))⌋).
  CHECK(p.eigen_interval == std::max(1, static_cast<int>(1.0 / (100.0 * (p.c_1 + p.c_mu)))));

  const CmaesParameters q = cmaes_parameters(10, 10, false);
  CHECK(q.weights.tail(q.lambda - q.mu).isZero());
  CHECK(q.weights.head(q.mu).isApprox(p.weights.head(p.mu)));
}

TEST_CASE("CMA-ES options are validated", "[cmaes]") {
  CmaesOptions o;
  std::string why;
  CHECK(o.IsValid(3, &why));
  o.population = 1;
  CHECK_FALSE(o.IsValid(3, &why));
  o = {};
  o.sigma0 = 0.0;
  CHECK_FALSE(o.IsValid(3, &why));
  o = {};
  o.lower = {0, 0};
  o.upper = {1, 1};
  CHECK_FALSE(o.IsValid(3, &why));  // wrong size
  o.lower = {0, 0, 1};
  o.upper = {1, 1, 1};
  CHECK_FALSE(o.IsValid(3, &why));  // empty box
  CHECK_THROWS_AS(Cmaes(Eigen::VectorXd::Constant(3, 2.0), [] {
                    CmaesOptions b;
                    b.lower = {0, 0, 0};
                    b.upper = {1, 1, 1};
                    return b;
                  }()),
                  std::invalid_argument);  // x0 outside the box
}

TEST_CASE("CMA-ES draws depend only on the seed and the state", "[cmaes]") {
  CmaesOptions o;
  o.seed = 7;
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(4, 0.5);
  Cmaes a(x0, o), b(x0, o);
  const auto xa = a.ask();
  CHECK(xa == a.ask());  // ask() does not advance the stream
  CHECK(xa == b.ask());
  o.seed = 8;
  CHECK(xa != Cmaes(x0, o).ask());
}

TEST_CASE("CMA-ES keeps candidates in the box: resample, then clip", "[cmaes]") {
  CmaesOptions o;
  o.lower = {0, 0, 0};
  o.upper = {1, 1, 1};
  o.seed = 3;
  o.population = 50;
  SECTION("small step at a corner: resampling alone keeps samples strictly inside") {
    o.sigma0 = 0.1;
    Cmaes es(Eigen::VectorXd::Zero(3), o);
    for (const auto& x : es.ask()) {
      // From a corner a sample is in the box with probability 1/8: 100 redraws almost never fail.
      CHECK((x.array() >= 0.0).all());
      CHECK((x.array() <= 1.0).all());
    }
  }
  SECTION("huge step: redraws fail and the candidate is clipped onto the faces") {
    o.sigma0 = 1e3;
    Cmaes es(Eigen::VectorXd::Constant(3, 0.5), o);
    int on_face = 0;
    for (const auto& x : es.ask()) {
      CHECK((x.array() >= 0.0).all());
      CHECK((x.array() <= 1.0).all());
      on_face += ((x.array() == 0.0) || (x.array() == 1.0)).any() ? 1 : 0;
    }
    CHECK(on_face == o.population);
  }
}

TEST_CASE("CMA-ES checkpoint round trip continues bit for bit", "[cmaes]") {
  CmaesOptions o;
  o.seed = 11;
  // Decompose every 3rd generation so the checkpoint below falls between two decompositions
  // and the stale B, D must round-trip too (the default schedule is 1 at this size).
  o.eigen_interval = 3;
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(6, 0.5);
  auto step = [](Cmaes& es) {
    const auto xs = es.ask();
    std::vector<double> fs;
    for (const auto& x : xs) fs.push_back(ellipsoid(x));
    es.tell(xs, fs);
  };
  Cmaes straight(x0, o);
  for (int g = 0; g < 40; ++g) step(straight);

  Cmaes first(x0, o);
  for (int g = 0; g < 17; ++g) step(first);  // last decomposition at 15
  Cmaes resumed = Cmaes::from_json(nlohmann::json::parse(first.to_json().dump()));
  for (int g = 17; g < 40; ++g) step(resumed);
  // Exact equality on purpose: a checkpoint must reproduce the run to the last bit.
  CHECK(resumed.state().mean == straight.state().mean);
  CHECK(resumed.state().C == straight.state().C);
  CHECK(resumed.state().sigma == straight.state().sigma);
  CHECK(resumed.to_json() == straight.to_json());

  nlohmann::json bad = first.to_json();
  bad["state"]["mean"] = {1.0, 2.0};
  CHECK_THROWS_AS(Cmaes::from_json(bad), std::invalid_argument);
  CHECK_THROWS_AS(Cmaes::from_json(nlohmann::json::object()), std::invalid_argument);
}

TEST_CASE("CMA-ES step size grows on a linear function and C stays positive definite", "[cmaes]") {
  // On f = x_1, selection pushes every generation the same way: cumulative step-size
  // adaptation must increase σ geometrically (tutorial §3: path longer than expected).
  CmaesOptions o;
  o.seed = 5;
  o.sigma0 = 1.0;
  Cmaes es(Eigen::VectorXd::Zero(8), o);
  for (int g = 0; g < 60; ++g) {
    const auto xs = es.ask();
    std::vector<double> fs;
    for (const auto& x : xs) fs.push_back(x[0]);
    es.tell(xs, fs);
  }
  CHECK(es.state().sigma > 100.0);

  // Active weights on the ellipsoid: α⁻_posdef keeps C positive definite throughout.
  Cmaes el(Eigen::VectorXd::Constant(8, 0.5), CmaesOptions{});
  for (int g = 0; g < 300; ++g) {
    const auto xs = el.ask();
    std::vector<double> fs;
    for (const auto& x : xs) fs.push_back(ellipsoid(x));
    el.tell(xs, fs);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(el.state().C);
    REQUIRE(eig.eigenvalues().minCoeff() > 0.0);
  }
  // Learned shape: C's axis ratio approaches the ellipsoid's sqrt(1e6) = 1e3 (D = sqrt(eig)).
  const Eigen::VectorXd d = el.state().D;
  CHECK(d.maxCoeff() / d.minCoeff() > 300.0);
}

TEST_CASE("CMA-ES converges in low dimension with and without active weights", "[cmaes]") {
  for (bool active : {true, false}) {
    CmaesOptions o;
    o.active = active;
    o.seed = 2;
    CHECK(run_to_target(o, Eigen::VectorXd::Constant(2, 0.5), rosenbrock, 300) < 1e-10);
    CHECK(run_to_target(o, Eigen::VectorXd::Constant(3, 0.5), ellipsoid, 300) < 1e-10);
  }
}

}  // namespace
}  // namespace fizzy::optimize
