// The viewer's trajectory reader: strict parsing, trial selection, the design check and
// the timeline spans, on CSVs written by the real simulation code.
#include <catch2/catch.hpp>

#include <sstream>

#include "common/error.hpp"
#include "dynamics/simulation_case.hpp"
#include "viewer/trajectory.hpp"

using namespace fizzy;
using namespace fizzy::viewer;

namespace {
// A short driven roll of `preset`, as `fizzy simulate` writes it.
std::string simulate_csv(const std::string& preset, double duration = 1.0) {
  SimulationCase c;
  c.design = preset_design(preset);
  c.torque_profile = {{0.0, 0.8}, {0.5, -0.8}};
  c.duration = duration;
  c.dt_out = 0.05;
  IntegratorOptions o;
  const SimulationResult r = run_simulation(c, o);
  std::ostringstream s;
  write_simulation_csv(s, r);
  return s.str();
}

std::string replace_first(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  REQUIRE(p != std::string::npos);
  return s.replace(p, from.size(), to);
}

const char* kEvalHeader =
    "trial,goal,success,target_x,target_y,tick,t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,u,energy,"
    "normal_force,friction_ratio\n";
std::string eval_row(int trial, int tick, double t, const char* tail = "0,0,1,0,0,0,0,0,0,0,0,0,0.3,4,0.1") {
  return std::to_string(trial) + ",0,1,1,2," + std::to_string(tick) + "," + std::to_string(t) + "," + tail + "\n";
}
}  // namespace

TEST_CASE("viewer trajectory: a simulate CSV parses with every column", "[viewer]") {
  const std::string csv = simulate_csv("original");
  const auto trials = parse_trajectory_csv(csv, "sim.csv");
  REQUIRE(trials.size() == 1);
  const Trial& t = trials[0];
  CHECK(t.index == -1);
  CHECK_FALSE(t.target);
  CHECK(t.rows() == 21);
  CHECK(t.t.front() == 0.0);
  CHECK(t.t.back() == Approx(1.0));
  CHECK(t.energy.size() == t.rows());
  CHECK(t.friction_ratio.size() == t.rows());
  CHECK(t.u.empty());
  // The rolling model's CSV has the mode columns too, rolling throughout.
  REQUIRE(t.mode.size() == t.rows());
  for (const std::string& m : t.mode) CHECK(m == "rolling");
  CHECK(mode_spans(t).size() == 1);
}

TEST_CASE("viewer trajectory: the design check tells the presets apart", "[viewer]") {
  for (const char* made : {"original", "optimized"}) {
    const Trial t = parse_trajectory_csv(simulate_csv(made), "sim.csv").front();
    for (const char* asked : {"original", "optimized"}) {
      const std::string why = design_mismatch(t, Model(preset_design(asked)));
      INFO(made << " vs " << asked << ": " << why);
      CHECK(why.empty() == (std::string(made) == asked));
    }
    // A small change of one geometric parameter is seen too.
    Design d = preset_design(made);
    d.r *= 1.01;
    CHECK_FALSE(design_mismatch(t, Model(d)).empty());
  }
}

TEST_CASE("viewer trajectory: evaluate CSV trials, selection and their checks", "[viewer]") {
  std::string csv = kEvalHeader;
  csv += eval_row(0, 0, 0.0) + eval_row(0, 1, 0.1) + eval_row(1, 0, 0.0) + eval_row(1, 1, 0.1) +
         eval_row(1, 2, 0.15);
  const auto trials = parse_trajectory_csv(csv, "e.csv");
  REQUIRE(trials.size() == 2);
  CHECK(trials[1].index == 1);
  CHECK(trials[1].rows() == 3);
  CHECK(trials[1].target->x() == 1.0);
  CHECK(trials[1].u.size() == 3);
  CHECK(*trials[0].success);

  auto fails_with = [](const std::string& text, const std::string& says) {
    try {
      parse_trajectory_csv(text, "bad.csv");
      FAIL("accepted: " << says);
    } catch (const InputError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(says) != std::string::npos);
      CHECK(std::string(e.what()).find("bad.csv") != std::string::npos);
    }
  };
  const std::string head = kEvalHeader;
  fails_with(head + eval_row(0, 0, 0) + eval_row(0, 2, 0.1), "tick 2");
  fails_with(head + eval_row(0, 0, 0) + eval_row(1, 0, 0) + eval_row(0, 1, 0.1), "resumes");
  fails_with(head + eval_row(0, 0, 0.1) + eval_row(0, 1, 0.1), "does not increase");
  fails_with(head + eval_row(0, 0, 0, "0,0,0.9,0,0,0,0,0,0,0,0,0,0.3,4,0.1"), "norm");
  fails_with(head + eval_row(0, 0, 0, "0,nan,1,0,0,0,0,0,0,0,0,0,0.3,4,0.1"), "not a finite number");
  fails_with(head + eval_row(0, 0, 0, "0,0,1,0,0,0,0,0,0,0,0,0,0.3,4"), "fields");
  fails_with(head + "0,0,1,1,2,0,0,0,0,1,0,0,0,0,0,0,0,0,0,0.3,inf,0.1\n", "not a finite number");
  fails_with("trial,goal,success,target_x,target_y,tick,t,x,y\n0,0,1,1,2,0,0,0,0\n", "path-only");
  fails_with("t,x,y,qw,qx,qy,qz,phi,speed\n", "unknown column 'speed'");
  fails_with("t,x,y,qw,qx,qy,qz,phi,t\n", "twice");
  fails_with("t,x,y,qw,qx,qy,qz,phi,wx\n", "not 'wy'");
  fails_with("t,x,y,qw,qx,qy,qz,phi\n", "no rows");
  fails_with("", "no header");
  fails_with("t,x,y,qw,qx,qy,qz,phi\n0,0,0,1,0,0,0,0\n\n1,0,0,1,0,0,0,0\n", "empty line");
  // inf is the friction ratio's way of saying N <= 0, and allowed there only.
  CHECK(parse_trajectory_csv(head + "0,0,1,1,2,0,0,0,0,1,0,0,0,0,0,0,0,0,0,0.3,-1,inf\n", "ok.csv")
            .front().friction_ratio[0] > 1e300);
}

TEST_CASE("viewer trajectory: hybrid columns, rolling rows checked, spans", "[viewer]") {
  // Rows of the hybrid model: rolling (checked against R), then flight (not checked).
  const Design d = preset_design("original");
  const std::string head =
      "t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,energy,normal_force,friction_ratio,mode,z,vx,vy,vz\n";
  auto row = [&](double t, const char* mode, double z, double n, const char* ratio) {
    std::ostringstream o;
    o.precision(12);
    StateVector x = StateVector::Zero();
    x[kQw] = 1.0;
    o << t << ",0,0,1,0,0,0,0,0,0,0,0," << energy(Model(d), x) << "," << n << "," << ratio << ","
      << mode << "," << z << ",0,0,0\n";
    return o.str();
  };
  const std::string csv = head + row(0.0, "rolling", 0.1, 3, "0.5") + row(0.1, "rolling", 0.1, 2, "1.5") +
                          row(0.2, "flight", 0.13, 0, "inf") + row(0.3, "flight", 0.12, 0, "inf") +
                          row(0.4, "rolling", 0.1, 3, "0.2");
  const Trial t = parse_trajectory_csv(csv, "h.csv").front();
  CHECK(design_mismatch(t, Model(d)).empty());
  Design bigger = d;
  bigger.R = 0.11;
  CHECK(design_mismatch(t, Model(bigger)).find("height") != std::string::npos);
  const auto modes = mode_spans(t);
  REQUIRE(modes.size() == 3);
  CHECK(modes[1].what == "flight");
  CHECK(modes[1].t0 == Approx(0.2));
  CHECK(modes[1].t1 == Approx(0.4));  // up to the next row
  const auto flags = contact_flag_spans(t);
  REQUIRE(flags.size() == 1);  // the friction excess while rolling; flight is a mode, not a flag
  CHECK(flags[0].what == "friction");
  CHECK(flags[0].t0 == Approx(0.1));
  CHECK(flags[0].t1 == Approx(0.2));
  CHECK_THROWS_AS(parse_trajectory_csv(replace_first(csv, "flight", "hovering"), "h.csv"), InputError);
}
