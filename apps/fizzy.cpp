// `fizzy`: the toolkit's single command. Thin main: parse, dispatch, map errors to exit
// status (0 ok, 2 bad usage or input, 1 runtime failure), SPEC §7.
#include <cstdlib>
#include <exception>
#include <string>
#include <iostream>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"

int main(int argc, char** argv) {
  // Under mpirun every rank parses the same flags; only rank 0 reports (one line, not K).
  const char* rank = std::getenv("OMPI_COMM_WORLD_RANK");
  if (rank && std::string(rank) != "0") std::cerr.setstate(std::ios::failbit);
  CLI::App app{"Fizzy co-design toolkit: simulate, control, learn and optimize a one-motor robot ball"};
  app.require_subcommand(1);
  fizzy::apps::add_simulate_command(app);
  fizzy::apps::add_evaluate_command(app);
  fizzy::apps::add_singularity_command(app);
  fizzy::apps::add_reproduce_command(app);
  fizzy::apps::add_optimize_command(app);
  fizzy::apps::add_validate_command(app);
  fizzy::apps::add_train_command(app);
  fizzy::apps::add_bench_command(app);
  fizzy::apps::add_view_command(app);
  fizzy::apps::add_study_command(app);
  fizzy::apps::add_codesign_command(app);
  fizzy::apps::add_calibrate_command(app);
  fizzy::apps::harden_flags(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "fizzy: " << e.what() << "\n";
    return 2;
  } catch (const fizzy::InputError& e) {
    std::cerr << "fizzy: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "fizzy: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
