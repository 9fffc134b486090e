#pragma once
// Figures come from the matplotlib scripts in scripts/; commands that produce data a person
// would rather look at call them directly. The source tree's location is compiled in
// (FIZZY_SOURCE_DIR), so this works from the build tree; a missing Python or matplotlib
// downgrades to a warning, never a failed run (the data files are already written).
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

namespace fizzy::apps {

inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs scripts/<script> with the arguments; returns true on success.
inline bool run_plot_script(const std::string& script, const std::vector<std::string>& args) {
  std::string cmd = "/usr/bin/python3 " + shell_quote(std::string(FIZZY_SOURCE_DIR) + "/scripts/" + script);
  for (const auto& a : args) cmd += " " + shell_quote(a);
  cmd += " >/dev/null";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    std::cerr << "warning: figure not drawn (" << script << " exited " << rc
              << "; is python3-matplotlib installed?)\n";
    return false;
  }
  return true;
}

}  // namespace fizzy::apps
