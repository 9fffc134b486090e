// A callgrind driver (not a test, not part of `fizzy bench`): one 20-trial VMC proxy on a
// preset design, as the design search runs it (RK4, one thread, SIMD lanes), repeated.
//   proxy_driver rolling|hybrid [design=original] [repeats=1] [lanes=4] [seed=1]
//   valgrind --tool=callgrind --toggle-collect='fizzy::run_trials*' build/bench/proxy_driver hybrid
// prints, per repeat, the proxy value (mean trial time), a checksum of the trial results (to
// compare two builds bit for bit) and the process CPU time of the repeat.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"

int main(int argc, char** argv) {
  using namespace fizzy;
  if (argc < 2 || (std::strcmp(argv[1], "rolling") != 0 && std::strcmp(argv[1], "hybrid") != 0)) {
    std::fprintf(stderr, "usage: proxy_driver rolling|hybrid [design] [repeats] [lanes] [seed]\n");
    return 2;
  }
  const std::string design = argc > 2 ? argv[2] : "original";
  const int repeats = argc > 3 ? std::atoi(argv[3]) : 1;
  const int lanes = argc > 4 ? std::atoi(argv[4]) : kLaneWidth;
  const unsigned long seed = argc > 5 ? std::strtoul(argv[5], nullptr, 10) : 1;
  const Model model(preset_design(design));
  IntegratorOptions io = proxy_integrator();
  io.contact = std::strcmp(argv[1], "hybrid") == 0 ? ContactModel::kHybrid : ContactModel::kRolling;
  const std::vector<TrialSpec> trials = random_trials(seed, 20);
  EvaluationOptions eo;
  eo.threads = 1;
  eo.lanes = lanes;
  for (int rep = 0; rep < repeats; ++rep) {
    const std::clock_t c0 = std::clock();
    const auto res = run_trials(model, [] { return std::make_unique<VmcController>(); },
                                analytic_simulator(io), trials, eo);
    const double cpu_ms = 1e3 * static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    double sum = 0.0, check = 0.0;
    for (const auto& r : res) {
      sum += r.time;
      check = check * 1.0000001 + r.time + r.final_distance + r.time_sliding + r.time_flight;
    }
    std::printf("%s %s: proxy %.17g s, checksum %.17g, CPU %.3f ms\n", argv[1], design.c_str(),
                sum / static_cast<double>(res.size()), check, cpu_ms);
  }
  return 0;
}
