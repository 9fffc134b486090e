#pragma once
// Trajectories as the viewer reads them: the CSV of `fizzy simulate` (SPEC §7: t, state,
// energy, contact force columns, and with the hybrid contact model mode, z, vx, vy, vz) or
// of `fizzy evaluate --trajectories` (one block of rows per trial, led by trial, goal,
// success, target_x, target_y, tick), parsed strictly; the check that a design is the one
// the trajectory was made with; and the contact flags and modes to mark on the timeline.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "dynamics/model.hpp"
#include "dynamics/rolling_ball.hpp"

namespace fizzy::viewer {

// One trial, rows in time order. A column the CSV did not have is empty; the others hold
// one entry per row. The pose columns (t, x, y, q, phi) are always present.
struct Trial {
  std::string source;              // file the rows came from (labels, messages)
  long index = -1;                 // trial number in an evaluate CSV; -1 for simulate
  std::optional<int> goal;         // goal index (evaluate)
  std::optional<bool> success;     // reached the target (evaluate)
  std::optional<Vec2> target;      // goal position, m (evaluate)

  std::vector<double> t;                  // s, strictly increasing, >= 0
  std::vector<double> x, y;               // O in the floor plane, m
  std::vector<double> qw, qx, qy, qz;     // body -> world, unit
  std::vector<double> phi;                // block angle about +e1, rad
  std::vector<double> wx, wy, wz;         // shell angular velocity, world, rad/s
  std::vector<double> phidot;             // rad/s
  std::vector<double> u;                  // motor command in force from t on, [-1, 1]
  std::vector<double> energy;             // J
  std::vector<double> normal_force;       // N (<= 0: the rolling model's ball would lift off)
  std::vector<double> friction_ratio;     // |F_t| / (mu N); +inf when N <= 0
  std::vector<std::string> mode;          // rolling | sliding | flight (hybrid contact)
  std::vector<double> z;                  // height of O, m (hybrid)
  std::vector<double> vx, vy, vz;         // velocity of O, world, m/s (hybrid)

  std::size_t rows() const { return t.size(); }
  double duration() const { return t.empty() ? 0.0 : t.back() - t.front(); }
  // The reduced state of row k (velocities zero where the CSV has none).
  StateVector state(std::size_t k) const;
};

// Parses CSV text; `name` names it in messages. Strict: the header must name known
// columns once each, with the pose columns present; every row has every field; numbers
// parse whole and are finite (friction_ratio may be inf); quaternions are unit within
// 1e-6; time increases within a trial; an evaluate CSV's trial blocks are contiguous with
// ticks 0, 1, 2, ... and one goal, success and target each. Throws InputError.
std::vector<Trial> parse_trajectory_csv(const std::string& text, const std::string& name);

// Reads `path` and returns trial `trial` (its number in the evaluate CSV); without
// `trial` the file must hold exactly one. Missing file, bad CSV, unknown trial: InputError.
Trial read_trial(const std::filesystem::path& path, std::optional<long> trial = std::nullopt);

// Does the trajectory belong to this design? The energy column is recomputed from each
// rolling row's state with the design's masses, geometry and inertias (dynamics::energy),
// and the height column (hybrid) must be R on rolling rows. Returns an empty string when
// they agree (or when the CSV carries nothing to compare), else the first disagreement.
// Motor constants and mu do not enter the energy and cannot be checked this way.
std::string design_mismatch(const Trial& trial, const Model& model);

// Relative tolerance of the energy comparison: the CSVs print 9 (evaluate) to 12
// (simulate) significant digits, so a recomputed energy agrees to ~1e-8 of the energy
// scale m_total g R; a different design differs by far more.
inline constexpr double kEnergyRelTol = 1e-6;

// A span [t0, t1] in which something held, for the timeline: from the first row where it
// held to the row after the last (each row stands for the interval up to the next).
struct Span {
  double t0 = 0.0, t1 = 0.0;
  std::string what;  // "lift_off", "friction", or a contact mode name
};
// Rows with N <= 0 (lift-off) and with friction ratio > 1 (friction excess), as spans.
std::vector<Span> contact_flag_spans(const Trial& trial);
// Contiguous runs of the same contact mode (empty without a mode column).
std::vector<Span> mode_spans(const Trial& trial);

}  // namespace fizzy::viewer
