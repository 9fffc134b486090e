#pragma once
// Runs the real `fizzy` binary for command-line contract tests: exit status, stdout and
// stderr, in a scratch folder removed afterwards. FIZZY_EXE is defined by tests/CMakeLists.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/scratch.hpp"

#ifndef FIZZY_EXE
#error "FIZZY_EXE (path of the fizzy binary) must be defined by the build"
#endif

namespace fizzy::test {

struct CliRun {
  int status = -1;
  std::string out, err;
};

inline int count_lines(const std::string& s) {
  return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
}

class CliScratch : public ScratchDir {
 public:
  explicit CliScratch(const std::string& tag) : ScratchDir(tag) {}
  std::filesystem::path write(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }
  CliRun fizzy(const std::string& args) const {
    const std::string cmd = std::string("'") + FIZZY_EXE + "' " + args + " >'" +
                            path("stdout").string() + "' 2>'" + path("stderr").string() + "'";
    const int raw = std::system(cmd.c_str());
    CliRun r;
    r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
    r.out = slurp(path("stdout"));
    r.err = slurp(path("stderr"));
    return r;
  }
};

}  // namespace fizzy::test
