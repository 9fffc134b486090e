#include "experiments/process.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>

using namespace fizzy::experiments;

TEST_CASE("process: arguments reach the child verbatim, without a shell", "[experiments][process]") {
  const auto dir = std::filesystem::temp_directory_path() / ("fizzy_process_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string out = (dir / "out.txt").string();
  // Quotes, spaces, $ and ; would all be shell syntax; here they are plain argument text.
  ProcessOptions po;
  po.stdout_file = out;
  const ProcessResult r = run_process({"/bin/echo", "it's", "$HOME; ls", "a  b"}, po);
  CHECK(r.ok());
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  CHECK(ss.str() == "it's $HOME; ls a  b\n");
  CHECK(run_process({"/bin/sh", "-c", "exit 3"}).exit_code == 3);
  CHECK(run_process({"/bin/sh", "-c", "exit 3"}).describe() == "exit 3");
  const ProcessResult killed = run_process({"/bin/sh", "-c", "kill -9 $$"});
  CHECK(killed.signal == 9);
  CHECK(killed.describe() == "killed by signal 9");
  CHECK(run_process({(dir / "no_such_program").string()}).exit_code == 127);
  ProcessOptions bad;
  bad.stdout_file = (dir / "missing" / "x").string();
  CHECK_THROWS_AS(run_process({"/bin/true"}, bad), std::runtime_error);
  CHECK(display_command({"/bin/echo", "it's"}) == "'/bin/echo' 'it'\\''s'");
  std::filesystem::remove_all(dir);
}
