#pragma once
// `fizzy bench` is a list of sections, one per area (dynamics, MuJoCo, pipeline...). Each
// area's library exposes a function BenchConfig -> BenchReport, and apps/cmd_bench.cpp
// lists it once; the command prints the text reports or, with --json, one object
// {"machine": ..., "<section>": {...}, ...}.
#include <cstdint>
#include <ctime>
#include <fstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

namespace fizzy::bench {

struct BenchConfig {
  int repeats = 5;         // timings are the best (and median) of this many runs
  std::uint64_t seed = 1;  // for random commands and states
};

struct BenchReport {
  nlohmann::json json;  // machine-readable figures of the section
  std::string text;     // the same, for people
};

// CPU model ("model name" in /proc/cpuinfo) and hardware thread count.
inline nlohmann::json machine_info() {
  std::string model = "unknown";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) model = line.substr(line.find_first_not_of(' ', colon + 1));
      break;
    }
  }
  // The load when the section list starts (1, 5, 15 min): wall times on a shared machine
  // are stretched by it, CPU times (cpu_time_ms) much less.
  std::ifstream load("/proc/loadavg");
  double l1 = -1, l5 = -1, l15 = -1;
  load >> l1 >> l5 >> l15;
  return {{"cpu", model},
          {"hardware_threads", std::thread::hardware_concurrency()},
          {"load_average", {l1, l5, l15}}};
}

// CPU time of the process so far, ms (all its threads, std::clock). Reported beside wall
// times: on a loaded machine wall >> CPU means the process waited for a core, and the CPU
// figure is the one to compare across runs.
inline double cpu_time_ms() { return 1e3 * static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

}  // namespace fizzy::bench
