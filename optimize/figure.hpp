#pragma once
// The paper's Figure 3 (mean ± std of the population's score per generation) drawn from
// history.csv by scripts/plot_optimization.py with the system python (matplotlib, Agg).
#include <filesystem>
#include <string>

namespace fizzy::optimize {

// scripts/plot_optimization.py of the source tree this binary was built from.
std::filesystem::path plot_script_path();

// Runs `/usr/bin/python3 plot_optimization.py --history CSV --out PNG`; returns false (and
// the reason in *why) when the script is missing or fails. The PNG is written atomically by
// the script.
bool plot_history(const std::filesystem::path& history_csv, const std::filesystem::path& png,
                  std::string* why = nullptr);

}  // namespace fizzy::optimize
