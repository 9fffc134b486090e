// fizzy simulate --case FILE [--backend analytic|mujoco] [--rtol X] [--atol Y]
//                [--method adams|bdf|rk4] [--contact rolling|hybrid] [--output FILE]
#include <iostream>
#include <string>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"
#include "common/io.hpp"
#include "dynamics/simulation_case.hpp"
#include "validation/backend.hpp"
#include "validation/mujoco_ball.hpp"

namespace fizzy::apps {

void add_simulate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate", "Simulate one case (JSON) and write a CSV trajectory");
  struct Args {
    std::string case_file, output, method = "adams", backend = "analytic", contact = to_string(kTaskContactModel),
                constants = "spec";
    IntegratorOptions opts;
  };
  auto args = std::make_shared<Args>();
  args->opts.rtol = 1e-8;
  args->opts.atol = 1e-10;
  cmd->add_option("--case", args->case_file, "Case file: {design, state, torque_profile, duration, dt_out}")
      ->required();
  cmd->add_option("--rtol", args->opts.rtol, "Relative tolerance (CVODE)")->capture_default_str();
  cmd->add_option("--atol", args->opts.atol, "Absolute tolerance (CVODE)")->capture_default_str();
  cmd->add_option("--method", args->method, "Integrator: adams (CVODE), bdf (CVODE), rk4 (fixed step)")
      ->capture_default_str();
  cmd->add_option("--step", args->opts.rk4_step, "RK4 step, s")->capture_default_str();
  cmd->add_option("--output", args->output, "CSV file (default: standard output)");
  cmd->add_option("--backend", args->backend,
                  "Simulator: analytic (reduced model, the options above) or mujoco (reference, "
                  "docs/validation.md defaults)")
      ->capture_default_str();
  const CLI::Option* contact_flag = add_contact_option(*cmd, args->contact);
  add_constants_option(*cmd, args->constants);
  cmd->callback([args, contact_flag] {
    IntegratorOptions opts = args->opts;
    opts.method = parse_integration_method(args->method);
    opts.contact = parse_contact_model(args->contact);
    std::string why;
    if (!opts.IsValid(&why)) throw InputError("--rtol/--atol/--step: " + why);
    const Backend backend = parse_backend(args->backend);
    check_contact_for_mujoco(backend == Backend::kMujoco, contact_flag, args->contact);
    const SimulationCase c =
        simulation_case_from_json(read_json_file(args->case_file), constants_preset(args->constants).motor());
    SimulationResult r;
    // Rows are streamed (constant memory for any row count); a failure midway removes the
    // partial file (write_file_atomic).
    auto run = [&](std::ostream& o) {
      o << simulation_csv_header() << "\n";
      const RowSink sink = [&o](const SampleRow& row) { write_simulation_csv_row(o, row); };
      if (backend == Backend::kMujoco) {
        const Model model(c.design);
        MujocoBall ball(model, MujocoOptions{});
        r = run_simulation(ball, c, sink);
      } else {
        r = run_simulation(c, opts, sink);
      }
    };
    if (args->output.empty()) {
      run(std::cout);
    } else {
      write_file_atomic(args->output, run);
    }
    if (opts.contact == ContactModel::kHybrid && backend == Backend::kAnalytic) {
      // The hybrid model does what the rolling one only flags: report the modes instead.
      const ContactEvents& e = r.contact;
      std::cerr << "contact: rolling " << e.time_rolling << " s, sliding " << e.time_sliding
                << " s, flight " << e.time_flight << " s; " << e.transitions << " mode changes, "
                << e.impacts << " impacts\n";
      if (e.painleve) {
        std::cerr << "warning: Painleve configuration at t = " << e.painleve_time
                  << " s (no consistent sliding contact force; resolved as docs/dynamics.md §12 says)\n";
      }
      return;
    }
    if (r.contact.lift_off) {
      std::cerr << "warning: lift-off: the normal force reached " << r.contact.min_normal
                << " N (first at t = " << r.contact.lift_off_time
                << " s); the rolling model is not physical from there on (try --contact hybrid)\n";
    }
    if (r.contact.friction_exceeded) {
      std::cerr << "warning: friction demand |F_t|/(mu N) reached " << r.contact.max_friction_ratio
                << " (first above 1 at t = " << r.contact.friction_time
                << " s); a real ball would slip (try --contact hybrid)\n";
    }
  });
}

}  // namespace fizzy::apps
