// NLopt adapter: every listed algorithm runs on the unit box within the budget, seeded runs
// repeat, the stop value and exceptions from f are honoured.
#include "optimize/nlopt_adapter.hpp"

#include <stdexcept>

#include <catch2/catch.hpp>

namespace fizzy::optimize {
namespace {

// Shifted sphere with its minimum inside the box, away from the centre and the faces.
double shifted(const Eigen::VectorXd& u) { return (u.array() - 0.3).square().sum(); }

TEST_CASE("every NLopt algorithm improves a shifted sphere within the exact budget", "[nlopt]") {
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(3, 0.8);
  const double f0 = shifted(x0);
  for (const std::string& name : nlopt_algorithm_names()) {
    INFO(name);
    NloptOptions o;
    o.algorithm = name;
    o.max_evaluations = 600;
    o.seed = 4;
    long calls = 0;
    bool in_box = true;
    const MinimizeResult r = nlopt_minimize_unit_box(
        [&](const Eigen::VectorXd& u) {
          ++calls;
          in_box = in_box && (u.array() >= 0.0).all() && (u.array() <= 1.0).all();
          return shifted(u);
        },
        x0, o);
    CHECK(in_box);
    CHECK(r.evaluations == calls);
    // Restarts spend the whole budget, and never more.
    CHECK(r.evaluations == o.max_evaluations);
    // Even the weakest global method (ESCH) gains a factor 10 in 600 evaluations on this.
    CHECK(r.best_f < 0.1 * f0);
  }
}

TEST_CASE("NLopt runs repeat from the seed", "[nlopt]") {
  for (const char* name : {"GN_ISRES", "GN_CRS2_LM", "GN_ESCH"}) {
    NloptOptions o;
    o.algorithm = name;
    o.max_evaluations = 300;
    o.seed = 9;
    const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(4, 0.5);
    const MinimizeResult a = nlopt_minimize_unit_box(shifted, x0, o);
    const MinimizeResult b = nlopt_minimize_unit_box(shifted, x0, o);
    CHECK(a.best_x == b.best_x);  // exact: same seed, same arithmetic
    o.seed = 10;
    CHECK(nlopt_minimize_unit_box(shifted, x0, o).best_x != a.best_x);
  }
}

TEST_CASE("NLopt adapter stops at the stop value and passes exceptions through", "[nlopt]") {
  NloptOptions o;
  o.algorithm = "LN_BOBYQA";
  o.max_evaluations = 10000;
  o.stop_value = 1e-4;
  const MinimizeResult r = nlopt_minimize_unit_box(shifted, Eigen::VectorXd::Constant(2, 0.9), o);
  CHECK(r.reached_stop_value);
  CHECK(r.best_f < 1e-4);
  CHECK(r.evaluations < 200);

  long calls = 0;
  CHECK_THROWS_AS(nlopt_minimize_unit_box(
                      [&](const Eigen::VectorXd&) -> double {
                        if (++calls == 5) throw std::domain_error("boom");
                        return 1.0;
                      },
                      Eigen::VectorXd::Constant(2, 0.5), o),
                  std::domain_error);

  NloptOptions bad;
  bad.algorithm = "LD_LBFGS";  // gradient-based: not offered
  CHECK_FALSE(bad.IsValid());
  CHECK_THROWS_AS(nlopt_minimize_unit_box(shifted, Eigen::VectorXd::Constant(2, 0.5), bad),
                  std::invalid_argument);
}

}  // namespace
}  // namespace fizzy::optimize
