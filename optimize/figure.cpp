#include "optimize/figure.hpp"

#include <cstdlib>

namespace fizzy::optimize {

namespace {
// The system python: the Debian matplotlib is installed for it, not for a pyenv `python3`.
constexpr const char* kPython = "/usr/bin/python3";

// Single-quoted for /bin/sh (a ' inside becomes '\'').
std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

std::filesystem::path plot_script_path() {
  return std::filesystem::path(FIZZY_SOURCE_DIR) / "scripts" / "plot_optimization.py";
}

bool plot_history(const std::filesystem::path& history_csv, const std::filesystem::path& png,
                  std::string* why) {
  const std::filesystem::path script = plot_script_path();
  if (!std::filesystem::exists(script)) {
    if (why) *why = "plot script not found: " + script.string();
    return false;
  }
  const std::string cmd = std::string(kPython) + " " + shell_quote(script.string()) + " --history " +
                          shell_quote(history_csv.string()) + " --out " + shell_quote(png.string());
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    if (why) *why = "'" + cmd + "' failed (status " + std::to_string(rc) + ")";
    return false;
  }
  return true;
}

}  // namespace fizzy::optimize
