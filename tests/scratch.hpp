#pragma once
// A scratch folder per test (under the temp folder, named by a tag and the process id so
// that parallel test processes never share one), removed afterwards; and reading a file
// back whole. Shared by the library tests and tests/cli_runner.hpp.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fizzy::test {

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag)
      : dir(std::filesystem::temp_directory_path() / ("fizzy_" + tag + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  ~ScratchDir() { std::filesystem::remove_all(dir); }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  std::filesystem::path path(const std::string& name) const { return dir / name; }

  const std::filesystem::path dir;
};

}  // namespace fizzy::test
