#pragma once
// Child processes of an experiment (pipeline stages, figure scripts), started without a
// shell: the arguments go to execv(2) as they are, so no quoting exists to get wrong.
//
// A child dies with its parent: it is started with PR_SET_PDEATHSIG = SIGKILL, so killing
// the pipeline (even with SIGKILL) never leaves an orphaned trainer writing into a stage
// folder. The signal follows the *thread* that started the child; start children from the
// thread that waits for them (run_process blocks until the child exits).
#include <string>
#include <vector>

namespace fizzy::experiments {

struct ProcessOptions {
  std::string stdout_file;     // stdout into this file (created or truncated); "" keeps ours
  bool stdout_null = false;    // stdout to /dev/null (ignored when stdout_file is set)
  bool stderr_null = false;    // stderr to /dev/null
};

struct ProcessResult {
  int exit_code = -1;  // the child's exit status, or -1 when it was killed by a signal
  int signal = 0;      // the signal that ended it (0: exited)
  bool ok() const { return exit_code == 0; }
  // "exit 3", "killed by signal 9", "could not start (exit 127)"
  std::string describe() const;
};

// Runs argv[0] (a path: no PATH search) with argv; blocks until it ends.
// std::runtime_error when fork fails or an output file cannot be opened.
ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& options = {});

// argv as a line a person can paste into a shell (for error messages only).
std::string display_command(const std::vector<std::string>& argv);

}  // namespace fizzy::experiments
