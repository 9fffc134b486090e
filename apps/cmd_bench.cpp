// fizzy bench [--json] [--repeats N] [--seed S] [--only SECTION]
// Speed figures, one section per area, with the machine named. An area adds its section
// to kSections below (bench/bench_section.hpp).
#include <algorithm>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "bench/bench_section.hpp"
#include "bench/lanes_bench.hpp"
#include "bench/learning_bench.hpp"
#include "bench/dynamics_bench.hpp"
#include "bench/hybrid_bench.hpp"
#include "bench/mujoco_bench.hpp"
#include "common/error.hpp"

namespace fizzy::apps {

namespace {
struct Section {
  const char* name;
  std::function<bench::BenchReport(const bench::BenchConfig&)> run;
};
const std::vector<Section>& sections() {
  static const std::vector<Section> kSections = {
      {"dynamics", bench::dynamics_section},
      {"mujoco", bench::mujoco_section},
      {"learning", bench::learning_section},
      {"hybrid", bench::hybrid_section},
      {"lanes", bench::lanes_section},
  };
  return kSections;
}
}  // namespace

void add_bench_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("bench", "Measure the speed of the toolkit on this machine");
  struct Args {
    bool json = false;
    bench::BenchConfig config;
    std::vector<std::string> only;
  };
  auto args = std::make_shared<Args>();
  cmd->add_flag("--json", args->json, "Print one JSON object instead of text");
  cmd->add_option("--repeats", args->config.repeats, "Timed runs per figure (best and median reported)")
      ->capture_default_str();
  cmd->add_option("--seed", args->config.seed, "Seed of the random commands")->capture_default_str();
  std::string names;
  for (const Section& s : sections()) names += std::string(names.empty() ? "" : ", ") + s.name;
  cmd->add_option("--only", args->only, "Run only these sections (" + names + ")");
  cmd->callback([args] {
    if (args->config.repeats < 1 || args->config.repeats > 1000) {
      throw InputError("--repeats must be in [1, 1000]");
    }
    for (const std::string& n : args->only) {
      bool known = false;
      for (const Section& s : sections()) known = known || n == s.name;
      if (!known) throw InputError("--only: unknown section '" + n + "'");
    }
    nlohmann::json out = {{"machine", bench::machine_info()}};
    if (!args->json) {
      std::cout << "machine: " << out["machine"]["cpu"].get<std::string>() << ", "
                << out["machine"]["hardware_threads"] << " hardware threads\n";
    }
    for (const Section& s : sections()) {
      if (!args->only.empty() &&
          std::find(args->only.begin(), args->only.end(), s.name) == args->only.end()) {
        continue;
      }
      const bench::BenchReport rep = s.run(args->config);
      out[s.name] = rep.json;
      if (!args->json) std::cout << rep.text << std::flush;
    }
    if (args->json) std::cout << out.dump(2) << "\n";
  });
}

}  // namespace fizzy::apps
