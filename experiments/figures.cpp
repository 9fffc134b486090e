#include "experiments/figures.hpp"

#include <iostream>

#include "experiments/process.hpp"

#ifndef FIZZY_SOURCE_DIR
#error "FIZZY_SOURCE_DIR must be defined by experiments/CMakeLists.txt"
#endif

namespace fizzy::experiments {

namespace {
constexpr const char* kPython = "/usr/bin/python3";
}

std::filesystem::path figure_script_dir() { return std::filesystem::path(FIZZY_SOURCE_DIR) / "scripts"; }

bool draw_figure(const std::string& script, const std::vector<std::string>& args, std::string* why) {
  const std::filesystem::path path = figure_script_dir() / script;
  if (!std::filesystem::exists(path)) {
    if (why) *why = "plot script not found: " + path.string();
    return false;
  }
  std::vector<std::string> argv = {kPython, path.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  ProcessOptions po;
  po.stdout_null = true;
  po.stderr_null = true;
  const ProcessResult r = run_process(argv, po);
  if (!r.ok()) {
    if (why) *why = script + " " + r.describe() + " (is python3-matplotlib installed?)";
    return false;
  }
  return true;
}

bool draw_figure_or_warn(const std::string& what, const std::string& script,
                         const std::vector<std::string>& args) {
  std::string why;
  if (draw_figure(script, args, &why)) return true;
  std::cerr << "warning: " << what << " not drawn: " << why << "\n";
  return false;
}

}  // namespace fizzy::experiments
