#pragma once
// The one place that draws figures: the matplotlib scripts in scripts/ run with Debian's
// /usr/bin/python3 (where python3-matplotlib is installed; a pyenv `python3` on PATH lacks
// it). Numerics libraries never start Python; reports, studies and apps call this.
//
// A figure is a convenience over data files already written: a missing script, Python or
// matplotlib is a `false` return with the reason, never a failed run.
#include <filesystem>
#include <string>
#include <vector>

namespace fizzy::experiments {

// The figure scripts folder found at run time (common/resources.hpp: beside the binary in
// the build or install tree, or $FIZZY_SCRIPTS_DIR); empty when none is found.
std::filesystem::path figure_script_dir();

// Runs `/usr/bin/python3 scripts/<script> args...` (no shell), its stdout and stderr
// discarded; true on success, else false with the reason in *why.
bool draw_figure(const std::string& script, const std::vector<std::string>& args,
                 std::string* why = nullptr);

// draw_figure, printing "warning: <what> not drawn: <why>" to stderr on failure.
bool draw_figure_or_warn(const std::string& what, const std::string& script,
                         const std::vector<std::string>& args);

}  // namespace fizzy::experiments
