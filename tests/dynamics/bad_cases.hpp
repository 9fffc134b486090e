#pragma once
// One valid `fizzy simulate` case and every bad variant issue 2 lists, each with the text
// its one-line error must contain. Shared by the parser test and the CLI test.
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fizzy::test {

inline nlohmann::json valid_case_json() {
  return nlohmann::json::parse(R"({
    "design": {"preset": "original", "m_b": 0.2},
    "state": {"position": [0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0],
              "motor_angle": 0.0, "angular_velocity": [0.0, 2.0, 0.0], "motor_rate": 0.0},
    "torque_profile": [[0.0, 0.1], [0.5, -0.1]],
    "duration": 1.0,
    "dt_out": 0.25
  })");
}

struct BadCase {
  std::string what;                        // what is wrong
  std::function<nlohmann::json()> make;    // the bad case
  std::string expect;                      // text the error must contain (names the field)
};

inline std::vector<BadCase> bad_cases() {
  using J = nlohmann::json;
  auto with = [](std::function<void(J&)> edit) {
    return [edit] {
      J j = valid_case_json();
      edit(j);
      return j;
    };
  };
  const double inf = std::numeric_limits<double>::infinity();
  return {
      // Unknown keys.
      {"unknown top-level key", with([](J& j) { j["speed"] = 1; }), "case.speed"},
      {"unknown design key", with([](J& j) { j["design"]["mass"] = 1; }), "design.mass"},
      {"unknown state key", with([](J& j) { j["state"]["velocity"] = 1; }), "state.velocity"},
      // Wrong types.
      {"case not an object", [] { return J::array({1, 2}); }, "must be a JSON object"},
      {"design field a string", with([](J& j) { j["design"]["m_b"] = "heavy"; }), "design.m_b"},
      {"duration a string", with([](J& j) { j["duration"] = "long"; }), "duration"},
      {"position of 3 numbers", with([](J& j) { j["state"]["position"] = {0, 0, 0}; }),
       "state.position"},
      {"quaternion not an array", with([](J& j) { j["state"]["quaternion"] = 1.0; }),
       "state.quaternion"},
      {"quaternion entry a string", with([](J& j) { j["state"]["quaternion"][2] = "x"; }),
       "state.quaternion[2]"},
      {"profile not an array", with([](J& j) { j["torque_profile"] = 0.5; }), "torque_profile"},
      {"profile entry not a pair", with([](J& j) { j["torque_profile"][1] = {0.5}; }),
       "torque_profile[1]"},
      {"profile command a string", with([](J& j) { j["torque_profile"][0][1] = "full"; }),
       "torque_profile[0][1]"},
      {"shell_inertia unknown", with([](J& j) { j["design"]["shell_inertia"] = "hollow"; }),
       "design.shell_inertia"},
      {"motor_locked not boolean", with([](J& j) { j["design"]["motor_locked"] = 1; }),
       "design.motor_locked"},
      {"preset unknown", with([](J& j) { j["design"]["preset"] = "fast"; }), "preset 'fast'"},
      // Missing fields.
      {"no design", with([](J& j) { j.erase("design"); }), "missing field 'design'"},
      {"no state", with([](J& j) { j.erase("state"); }), "missing field 'state'"},
      {"no duration", with([](J& j) { j.erase("duration"); }), "missing field 'duration'"},
      {"no dt_out", with([](J& j) { j.erase("dt_out"); }), "missing field 'dt_out'"},
      {"no motor_rate", with([](J& j) { j["state"].erase("motor_rate"); }),
       "missing field 'state.motor_rate'"},
      {"explicit design without tau_max",
       with([](J& j) {
         j["design"] = {{"R", 0.1}, {"m_s", 0.15}, {"m_a", 0.027}, {"m_b", 0.15},
                        {"a", 0.0136}, {"r", 0.0316}, {"b", 0.0248}};
       }),
       "missing field 'design.tau_max'"},
      // Non-finite numbers (JSON text cannot spell them; the CLI test covers 1e999).
      {"infinite design number", with([inf](J& j) { j["design"]["a"] = inf; }), "design.a"},
      {"NaN angular velocity", with([](J& j) { j["state"]["angular_velocity"][1] = std::nan(""); }),
       "state.angular_velocity[1]"},
      {"infinite duration", with([inf](J& j) { j["duration"] = inf; }), "duration"},
      // Non-physical designs (SPEC §2).
      {"block can leave the shell", with([](J& j) { j["design"]["b"] = 0.09; }), "leave the shell"},
      {"negative mass", with([](J& j) { j["design"]["m_s"] = -0.1; }), "m_s must be > 0"},
      {"zero radius", with([](J& j) { j["design"]["R"] = 0.0; }), "R must be > 0"},
      {"zero arm", with([](J& j) { j["design"]["r"] = 0.0; }), "r must be > 0"},
      {"axle outside", with([](J& j) { j["design"]["b"] = 0.1; }), "b must be < R"},
      {"zero no-load speed", with([](J& j) { j["design"]["no_load_speed"] = 0.0; }),
       "no_load_speed must be > 0"},
      // State, times and the profile.
      {"zero quaternion", with([](J& j) { j["state"]["quaternion"] = {0, 0, 0, 0}; }),
       "'state.quaternion' must not be zero"},
      {"zero duration", with([](J& j) { j["duration"] = 0.0; }), "'duration' must be > 0"},
      {"negative duration", with([](J& j) { j["duration"] = -1.0; }), "'duration' must be > 0"},
      {"zero dt_out", with([](J& j) { j["dt_out"] = 0.0; }), "'dt_out' must be > 0"},
      {"negative dt_out", with([](J& j) { j["dt_out"] = -0.1; }), "'dt_out' must be > 0"},
      {"negative profile time", with([](J& j) { j["torque_profile"][0][0] = -0.1; }),
       "torque_profile[0]' time must be >= 0"},
      {"repeated profile time", with([](J& j) { j["torque_profile"][1][0] = 0.0; }),
       "torque_profile[1]' time must be strictly greater"},
      {"decreasing profile time",
       with([](J& j) { j["torque_profile"] = {{0.5, 1.0}, {0.2, 0.0}}; }),
       "torque_profile[1]' time must be strictly greater"},
  };
}

}  // namespace fizzy::test
