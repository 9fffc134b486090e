#pragma once
// Each `fizzy` subcommand lives in its own apps/cmd_*.cpp and registers itself here.
// Callbacks throw fizzy::InputError for bad input (exit 2) and anything else for a
// runtime failure (exit 1); main() maps them.
#include <CLI/CLI.hpp>

namespace fizzy::apps {

void add_simulate_command(CLI::App& app);
void add_evaluate_command(CLI::App& app);
void add_singularity_command(CLI::App& app);
void add_reproduce_command(CLI::App& app);
void add_optimize_command(CLI::App& app);
void add_validate_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_view_command(CLI::App& app);
void add_study_command(CLI::App& app);
void add_codesign_command(CLI::App& app);
void add_calibrate_command(CLI::App& app);

}  // namespace fizzy::apps
