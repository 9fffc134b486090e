#pragma once
// Flags shared by several subcommands: VMC parameters and the rollout integrator.
#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>

#include "common/checks.hpp"
#include "common/error.hpp"
#include "controllers/constants.hpp"
#include "controllers/evaluation.hpp"
#include "controllers/vmc.hpp"

namespace fizzy::apps {

struct VmcArgs {
  VmcOptions o;
  bool no_stiffen = false;
  CLI::Option *k_flag = nullptr, *eps_flag = nullptr, *carrot_flag = nullptr;
  // The flags' values; a --vmc-* flag not given takes the --constants preset's value
  // (the SPEC set by default, which is VmcOptions' defaults).
  VmcOptions options(const ModelConstants& preset = {}) const {
    VmcOptions v = o;
    v.stiffen = !no_stiffen;
    auto given = [](const CLI::Option* f) { return f && f->count() > 0; };
    v = preset.vmc(v, {given(k_flag), given(eps_flag), given(carrot_flag)});
    std::string why;
    if (!v.IsValid(&why)) throw InputError("--vmc-*: " + why);
    return v;
  }
};

inline void add_vmc_options(CLI::App& cmd, VmcArgs& a) {
  a.k_flag = cmd.add_option("--vmc-k", a.o.K, "VMC nominal stiffness K (default: the --constants preset's)")
                 ->capture_default_str();
  a.eps_flag = cmd.add_option("--vmc-eps", a.o.epsilon, "VMC singularity epsilon, in (0, 1) (default: the preset's)")
                   ->capture_default_str();
  a.carrot_flag = cmd.add_option("--vmc-carrot", a.o.carrot, "VMC carrot distance, m (default: the preset's)")
                      ->capture_default_str();
  cmd.add_flag("--no-stiffen", a.no_stiffen, "Drop the 1/(1 - |s| + eps) stiffening");
}

// --constants spec|paper-calibrated|FILE (controllers/constants.hpp, docs/calibration.md):
// the motor's tau_max and no_load_speed for the design presets (a design file's explicit
// motor fields win) and VMC's K, epsilon and carrot (explicit --vmc-* flags win). Checked
// when used, so that a bad name is constants_preset's one-line input error.
inline void add_constants_option(CLI::App& cmd, std::string& name) {
  cmd.add_option("--constants", name,
                 "Unpublished constants: spec (SPEC set), paper-calibrated (fitted to the paper's VMC rows, "
                 "docs/calibration.md) or a JSON file")
      ->capture_default_str();
}

// --contact rolling|hybrid (dynamics/simulator.hpp ContactModel), checked when used so
// that a bad value is the one-line input error of parse_contact_model. `contact` holds the
// default shown by --help (the task's, kTaskContactModel, unless a command keeps another);
// the returned option's count() says whether the user gave the flag.
inline CLI::Option* add_contact_option(CLI::App& cmd, std::string& contact) {
  return cmd
      .add_option("--contact", contact,
                  "Analytic contact model: hybrid (rolls, slides and flies; the task's default, "
                  "docs/dynamics.md §12) or rolling (the reduced model; lift-off and slip only flagged)")
      ->capture_default_str();
}

// --contact with --backend mujoco: MuJoCo's contact is its own, so the analytic model's flag
// does not apply. Only an explicit non-rolling request is refused (a mistake, not a no-op);
// without the flag, or with `--contact rolling` (what MuJoCo is compared against since
// before the hybrid model), the MuJoCo run goes ahead.
inline void check_contact_for_mujoco(bool mujoco, const CLI::Option* flag, const std::string& contact) {
  if (mujoco && flag && flag->count() > 0 && parse_contact_model(contact) != ContactModel::kRolling) {
    throw InputError("--contact " + contact + " applies to the analytic backend only (MuJoCo has its own contact)");
  }
}

struct RolloutArgs {
  IntegratorOptions o = rollout_integrator();
  std::string method = to_string(rollout_integrator().method);
  std::string contact = to_string(kTaskContactModel);
  const CLI::Option* contact_flag = nullptr;  // set by add_rollout_options
  IntegratorOptions options() const {
    IntegratorOptions v = o;
    v.method = parse_integration_method(method);
    v.contact = parse_contact_model(contact);
    std::string why;
    if (!v.IsValid(&why)) throw InputError("--method/--step/--rtol: " + why);
    return v;
  }
};

inline void add_rollout_options(CLI::App& cmd, RolloutArgs& a) {
  cmd.add_option("--method", a.method, "Integrator: rk4 (fixed step), adams or bdf (CVODE)")->capture_default_str();
  cmd.add_option("--step", a.o.rk4_step, "RK4 step, s")->capture_default_str();
  cmd.add_option("--rtol", a.o.rtol, "CVODE relative tolerance")->capture_default_str();
  cmd.add_option("--atol", a.o.atol, "CVODE absolute tolerance")->capture_default_str();
  a.contact_flag = add_contact_option(cmd, a.contact);
}

// Rules every flag of every subcommand obeys, applied once to the whole command tree after
// the subcommands are registered (so a new flag cannot forget them):
//   * a FLOAT flag takes a finite number (CLI11 parses "nan" and "inf", and range checks
//     written as `x < lo || x > hi` let NaN through);
//   * --seed takes a whole number in [0, 2^64 - 1] (CLI11 clamps "-1" to 2^64 - 1);
//   * --threads takes 0 (all cores) to 1024.
inline void harden_flags(CLI::App& app) {
  const CLI::Validator finite(
      [](std::string& s) -> std::string {
        double x = 0;
        if (!CLI::detail::lexical_cast(s, x)) return "'" + s + "' is not a number";
        if (!std::isfinite(x)) return "must be a finite number, not '" + s + "'";
        return "";
      },
      "", "finite");
  const CLI::Validator seed(
      [](std::string& s) -> std::string {
        const bool digits = !s.empty() && s.size() <= 20 &&
                            s.find_first_not_of("0123456789") == std::string::npos;
        std::uint64_t v = 0;
        if (!digits || !CLI::detail::lexical_cast(s, v)) {
          return "must be a whole number in [0, 18446744073709551615], not '" + s + "'";
        }
        return "";
      },
      "", "seed");
  for (CLI::Option* opt : app.get_options()) {
    const std::string type = opt->get_type_name();
    if (type.rfind("FLOAT", 0) == 0) opt->check(finite);
    if (opt->check_lname("seed")) opt->check(seed);
    if (opt->check_lname("threads")) opt->check(CLI::Range(0, 1024));
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) harden_flags(*sub);
}

}  // namespace fizzy::apps
