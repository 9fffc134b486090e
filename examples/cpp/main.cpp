// Uses the installed fizzy package: simulates a case file (SPEC §7) and evaluates VMC on
// the original design (a Table I row), printing one line each.
//
//   fizzy_consumer CASE.json [TRIALS]
#include <cstdlib>
#include <iostream>
#include <string>

#include "common/error.hpp"
#include "common/io.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"
#include "dynamics/simulation_case.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: fizzy_consumer CASE.json [TRIALS]\n";
    return 2;
  }
  try {
    // Simulate: the case as `fizzy simulate --case` reads it, CVODE Adams at 1e-8/1e-10.
    const fizzy::SimulationCase c = fizzy::simulation_case_from_json(fizzy::read_json_file(argv[1]));
    fizzy::IntegratorOptions opts;
    opts.rtol = 1e-8;
    opts.atol = 1e-10;
    const fizzy::SimulationResult r = fizzy::run_simulation(c, opts);
    const fizzy::SampleRow& last = r.rows.back();
    std::cout << "simulate: " << r.rows.size() << " rows, final x = " << last.x[fizzy::kX]
              << " m, y = " << last.x[fizzy::kY] << " m, energy " << last.energy << " J\n";

    // Evaluate VMC on the original design.
    const int trials = argc > 2 ? std::atoi(argv[2]) : 50;
    const fizzy::Model model(fizzy::preset_design("original"));
    fizzy::EvaluationOptions eo;
    eo.threads = 1;
    const auto results = fizzy::run_trials(
        model, [] { return std::make_unique<fizzy::VmcController>(); },
        fizzy::analytic_simulator(fizzy::rollout_integrator()), fizzy::random_trials(0, trials), eo);
    std::cout << "evaluate: vmc on original, " << trials << " trials: "
              << fizzy::table_row(fizzy::summarize(results)) << "\n";
  } catch (const fizzy::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
