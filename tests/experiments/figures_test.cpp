#include "experiments/figures.hpp"

#include <filesystem>

#include <catch2/catch.hpp>

using namespace fizzy::experiments;

TEST_CASE("figures: scripts come from the source tree; failures are reasons, not errors", "[experiments][figures]") {
  CHECK(std::filesystem::exists(figure_script_dir() / "plot_training.py"));
  std::string why;
  CHECK_FALSE(draw_figure("no_such_script.py", {}, &why));
  CHECK(why.find("plot script not found") != std::string::npos);
  // The script runs and fails on a missing input: false with the reason, no exception.
  CHECK_FALSE(draw_figure("plot_training.py", {"/nonexistent/progress.csv", "-o", "/nonexistent/x.png"}, &why));
  CHECK(why.find("plot_training.py exit") != std::string::npos);
}
