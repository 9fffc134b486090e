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

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class CliScratch {
 public:
  explicit CliScratch(const std::string& tag)
      : dir_(std::filesystem::temp_directory_path() /
             ("fizzy_" + tag + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~CliScratch() { std::filesystem::remove_all(dir_); }
  std::filesystem::path path(const std::string& name) const { return dir_ / name; }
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

 private:
  std::filesystem::path dir_;
};

}  // namespace fizzy::test
