// fizzy calibrate --out DIR [--trials N] [--seed S] [--generations G] [--population L]
//                 [--sigma0 X] [--start PRESET|FILE] [--bounds NAME=LO:HI ...] [--fix NAME ...]
//                 [--profile-points P] [--profile-halfwidth H] [--quantile-floor D]
//                 [--contact rolling|hybrid] [--threads T] [--no-plot] [--json]
// fizzy calibrate --resume DIR [--generations G] [--contact C] [--threads T] [--no-plot] [--json]
// Fits the constants the paper did not publish to its VMC rows (experiments/calibration.hpp,
// docs/calibration.md); this file parses the flags into CalibrationOptions.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "apps/common_options.hpp"
#include "common/error.hpp"
#include "controllers/constants.hpp"
#include "experiments/calibration.hpp"

namespace fizzy::apps {

namespace {

int constant_index(const std::string& name, const std::string& flag) {
  for (int i = 0; i < kNumConstants; ++i) {
    if (name == kConstantNames[i]) return i;
  }
  throw InputError(flag + ": unknown constant '" + name +
                   "' (allowed: tau_max, no_load_speed, K, epsilon, carrot)");
}

// "NAME=LO:HI" into the bounds.
void apply_bounds(const std::string& spec, experiments::CalibrationOptions& o) {
  const auto eq = spec.find('='), colon = spec.find(':');
  if (eq == std::string::npos || colon == std::string::npos || colon < eq) {
    throw InputError("--bounds: expected NAME=LO:HI, got '" + spec + "'");
  }
  const int i = constant_index(spec.substr(0, eq), "--bounds");
  double lo = 0, hi = 0;
  try {
    std::size_t a = 0, b = 0;
    const std::string ls = spec.substr(eq + 1, colon - eq - 1), hs = spec.substr(colon + 1);
    lo = std::stod(ls, &a);
    hi = std::stod(hs, &b);
    if (a != ls.size() || b != hs.size()) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw InputError("--bounds: expected numbers in NAME=LO:HI, got '" + spec + "'");
  }
  auto lower = constants_vector(o.lower), upper = constants_vector(o.upper);
  lower[i] = lo;
  upper[i] = hi;
  o.lower = constants_from_vector(lower);
  o.upper = constants_from_vector(upper);
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "calibrate", "Fit the unpublished motor and VMC constants to the paper's VMC rows (docs/calibration.md)");
  struct Args {
    experiments::CalibrationOptions o;
    std::string out, resume, start = "spec", contact = to_string(kTaskContactModel);
    std::vector<std::string> bounds, fix;
    bool no_plot = false, json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--out", a->out, "Run folder (calibration.json, convergence.csv, profile.csv, checkpoint.json)");
  cmd->add_option("--resume", a->resume, "Continue the run saved in this folder (its settings are kept)");
  auto* trials = cmd->add_option("--trials", a->o.trials, "VMC trials per body and candidate (paper: 500)")
                     ->capture_default_str()->check(CLI::Range(10, 1000000));
  auto* seed = cmd->add_option("--seed", a->o.seed, "Seed of the search and the trial set")->capture_default_str();
  auto* gens = cmd->add_option("--generations", a->o.generations, "CMA-ES generations (may grow on --resume)")
                   ->capture_default_str()->check(CLI::Range(1, 100000));
  auto* pop = cmd->add_option("--population", a->o.population, "CMA-ES population (0: 4 + 3 ln n)")
                  ->capture_default_str()->check(CLI::Range(0, 10000));
  auto* sigma = cmd->add_option("--sigma0", a->o.sigma0, "CMA-ES initial step in the normalized box")
                    ->capture_default_str()->check(CLI::Range(1e-6, 1.0));
  auto* start = cmd->add_option("--start", a->start, "Start constants: spec, paper-calibrated or a JSON file")
                    ->capture_default_str();
  auto* bounds = cmd->add_option("--bounds", a->bounds,
                                 "Search bounds NAME=LO:HI (repeatable; log scale for all but epsilon)");
  auto* fix = cmd->add_option("--fix", a->fix, "Hold this constant at its --start value (repeatable)");
  auto* pp = cmd->add_option("--profile-points", a->o.profile_points, "Profile points per constant (odd)")
                 ->capture_default_str()->check(CLI::Range(3, 1001));
  auto* ph = cmd->add_option("--profile-halfwidth", a->o.profile_halfwidth,
                             "Profile half-width around the fit, normalized units")
                 ->capture_default_str()->check(CLI::Range(1e-6, 1.0));
  auto* qf = cmd->add_option("--quantile-floor", a->o.quantile_floor_s,
                             "Floor of the quantile residuals' scale, s (the paper's rounding; with --residual "
                             "censored the half-step around each paper quantile)")
                 ->capture_default_str()->check(CLI::Range(1e-6, 20.0));
  auto* residual = cmd->add_option("--residual", a->o.residual,
                                   "Time residuals: quantile (model quantile vs paper's) or censored (model's share "
                                   "arrived by each paper quantile; docs/calibration.md)")
                       ->capture_default_str()->check(CLI::IsMember({"quantile", "censored"}));
  // The task's default for a new run; a resume continues under the checkpoint's model (none
  // named: rolling), and another --contact is refused (run_calibration).
  CLI::Option* contact = add_contact_option(*cmd, a->contact);
  contact->description(contact->get_description() + "; on --resume the run's own (rolling if it names none)");
  cmd->add_option("--threads", a->o.threads, "Worker threads (0: all cores); results do not depend on it")
      ->capture_default_str();
  cmd->add_option("--stop-after", a->o.stop_after, "Stop after K units of work, as if killed (testing resume)")
      ->capture_default_str()->check(CLI::Range(0, 1000000));
  cmd->add_flag("--no-plot", a->no_plot, "Do not draw calibration.png");
  cmd->add_flag("--json", a->json, "Print calibration.json's summary as JSON");
  cmd->callback([a, trials, seed, gens, pop, sigma, start, bounds, fix, pp, ph, qf, residual, contact] {
    if (a->out.empty() == a->resume.empty()) throw InputError("give exactly one of --out DIR and --resume DIR");
    experiments::CalibrationOptions o = a->o;
    if (!a->resume.empty()) {
      for (CLI::Option* f : {trials, seed, pop, sigma, start, bounds, fix, pp, ph, qf, residual}) {
        if (f->count() > 0) {
          throw InputError(f->get_name() + " cannot change on --resume (the checkpoint's settings are kept)");
        }
      }
      o = experiments::calibration_options_from_checkpoint(a->resume);
      if (contact->count() > 0) o.contact = parse_contact_model(a->contact);
      if (gens->count() > 0) o.generations = a->o.generations;
      o.threads = a->o.threads;
      o.stop_after = a->o.stop_after;
    } else {
      o.dir = a->out;
      o.contact = parse_contact_model(a->contact);
      o.start = constants_preset(a->start);
      for (const auto& b : a->bounds) apply_bounds(b, o);
      for (const auto& f : a->fix) o.free[constant_index(f, "--fix")] = false;
    }
    o.plot = !a->no_plot;
    const experiments::CalibrationResult r = experiments::run_calibration(o, std::cerr);
    if (!r.finished) {
      std::cerr << "calibrate: stopped after " << r.generations_done << " generations; continue with --resume "
                << o.dir.string() << "\n";
      return;
    }
    std::cerr << r.BriefReport();
    if (a->json) std::cout << r.ToJson(o).dump(2) << "\n";
  });
}

}  // namespace fizzy::apps
