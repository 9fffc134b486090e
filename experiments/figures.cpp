#include "experiments/figures.hpp"

#include <iostream>

#include "common/resources.hpp"
#include "experiments/process.hpp"

namespace fizzy::experiments {

namespace {
constexpr const char* kPython = "/usr/bin/python3";
}

// Found at run time beside the binary or from $FIZZY_SCRIPTS_DIR (common/resources.hpp).
std::filesystem::path figure_script_dir() { return scripts_dir(); }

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
