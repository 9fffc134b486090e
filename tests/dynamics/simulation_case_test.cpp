// The `fizzy simulate` case: strict parsing (every bad input of issue 2), sampling at the
// multiples of dt_out, the zero-order-hold profile and the CSV.
#include <catch2/catch.hpp>

#include <sstream>

#include "common/error.hpp"
#include "dynamics/simulation_case.hpp"
#include "tests/dynamics/bad_cases.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::test;

TEST_CASE("a valid case parses with presets, overrides and defaults", "[simulation_case]") {
  const SimulationCase c = simulation_case_from_json(valid_case_json());
  CHECK(c.design.m_b == Approx(0.2));  // override on the preset
  CHECK(c.design.no_load_speed.has_value());
  CHECK(c.duration == 1.0);
  CHECK(c.dt_out == 0.25);
  REQUIRE(c.torque_profile.size() == 2);
  CHECK(c.state.q_WB.norm() == Approx(1.0));
  nlohmann::json j = valid_case_json();
  j.erase("torque_profile");
  CHECK(simulation_case_from_json(j).torque_profile.empty());
  // A non-unit quaternion is normalized, not rejected.
  j["state"]["quaternion"] = {2.0, 0.0, 0.0, 0.0};
  CHECK(simulation_case_from_json(j).state.q_WB.w() == Approx(1.0));
}

TEST_CASE("every bad input is rejected with the field named", "[simulation_case][bad_input]") {
  for (const BadCase& bad : bad_cases()) {
    INFO("case: " << bad.what);
    const nlohmann::json j = bad.make();
    try {
      simulation_case_from_json(j);
      FAIL("accepted: " << j.dump());
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains(bad.expect));
      CHECK(std::string(e.what()).find('\n') == std::string::npos);  // one line
    }
  }
}

TEST_CASE("the command profile is a zero-order hold, zero before its first time",
          "[simulation_case]") {
  const std::vector<std::pair<double, double>> p = {{0.5, 0.3}, {1.0, -0.7}};
  CHECK(profile_command(p, 0.0) == 0.0);
  CHECK(profile_command(p, 0.4999) == 0.0);
  CHECK(profile_command(p, 0.5) == 0.3);
  CHECK(profile_command(p, 0.99) == 0.3);
  CHECK(profile_command(p, 1.0) == -0.7);
  CHECK(profile_command(p, 7.0) == -0.7);
  CHECK(profile_command({}, 1.0) == 0.0);
}

TEST_CASE("rows at every multiple of dt_out, and the same numbers as a hand-driven integrator",
          "[simulation_case]") {
  SimulationCase c = simulation_case_from_json(valid_case_json());
  c.torque_profile = {{0.0, 0.5}, {0.3, -1.0}, {0.62, 0.25}};  // a switch between samples
  c.duration = 1.0;
  c.dt_out = 0.1;
  IntegratorOptions o;
  o.rtol = 1e-10;
  o.atol = 1e-12;
  const SimulationResult r = run_simulation(c, o);
  REQUIRE(r.rows.size() == 11);
  for (std::size_t i = 0; i < r.rows.size(); ++i) CHECK(r.rows[i].t == Approx(0.1 * i).margin(1e-15));
  CHECK(r.rows.back().t == 1.0);
  // The same schedule by hand: switches at 0.3 and 0.62.
  const Model m(c.design);
  Integrator sim(m, o);
  sim.reset(to_vector(c.state));
  sim.set_control(0.5, 0.3);
  sim.advance(0.3);
  sim.set_control(-1.0, 0.62);
  sim.advance(0.62);
  sim.set_control(0.25, 1.0);
  sim.advance(1.0);
  CHECK((r.rows.back().x - sim.state()).norm() < 1e-8);  // both at rtol 1e-10
  // Energy and contact columns are those of the row's state.
  for (const SampleRow& row : r.rows) {
    CHECK(row.energy == Approx(energy(m, row.x)).epsilon(kRoundoffRel));
  }
  const ContactForce cf = contact_force(m, r.rows.back().x, 0.25);
  CHECK(r.rows.back().normal_force == Approx(cf.normal).epsilon(kRoundoffRel));
  CHECK(r.rows.back().friction_ratio == Approx(cf.friction_ratio).epsilon(kRoundoffRel));
  // A duration that is not a multiple of dt_out ends at the last multiple.
  c.duration = 0.95;
  CHECK(run_simulation(c, o).rows.size() == 10);
}

TEST_CASE("CSV has the SPEC header and one line per row", "[simulation_case]") {
  SimulationCase c = simulation_case_from_json(valid_case_json());
  const SimulationResult r = run_simulation(c, IntegratorOptions{});
  std::ostringstream out;
  write_simulation_csv(out, r);
  std::istringstream in(out.str());
  std::string header;
  std::getline(in, header);
  // The SPEC's columns first, then the contact mode and the centre's height and velocity.
  CHECK(header == "t,x,y,qw,qx,qy,qz,phi,wx,wy,wz,phidot,energy,normal_force,friction_ratio,"
                  "mode,z,vx,vy,vz");
  int lines = 0;
  for (std::string line; std::getline(in, line);) {
    ++lines;
    CHECK(std::count(line.begin(), line.end(), ',') == 19);
    CHECK(line.find(",rolling,0.1,") != std::string::npos);  // the rolling model: z = R
  }
  CHECK(lines == static_cast<int>(r.rows.size()));
  CHECK(lines == 5);  // 0, 0.25, ..., 1.0
}

TEST_CASE("A streaming run gives the rows of a collected run, in order, and keeps none", "[simulation_case]") {
  SimulationCase c = simulation_case_from_json(valid_case_json());
  c.duration = 2.0;
  for (IntegrationMethod m : {IntegrationMethod::kCvodeAdams, IntegrationMethod::kRk4}) {
    IntegratorOptions o;
    o.method = m;
    const SimulationResult collected = run_simulation(c, o);
    std::ostringstream streamed, whole;
    streamed << simulation_csv_header() << "\n";
    long rows = 0;
    const SimulationResult r = run_simulation(c, o, [&](const SampleRow& row) {
      ++rows;
      write_simulation_csv_row(streamed, row);
    });
    CHECK(r.rows.empty());
    CHECK(rows == static_cast<long>(collected.rows.size()));
    CHECK(r.rhs_evaluations == collected.rhs_evaluations);
    write_simulation_csv(whole, collected);
    CHECK(streamed.str() == whole.str());
  }
}
