#pragma once
// `fizzy bench` is a list of sections, one per area (dynamics, MuJoCo, pipeline...). Each
// area's library exposes a function BenchConfig -> BenchReport, and apps/cmd_bench.cpp
// lists it once; the command prints the text reports or, with --json, one object
// {"machine": ..., "<section>": {...}, ...}.
#include <cstdint>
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
  return {{"cpu", model}, {"hardware_threads", std::thread::hardware_concurrency()}};
}

}  // namespace fizzy::bench
