#pragma once
// `fizzy view`: one self-contained HTML page that shows trajectories in 3D in a browser
// opened from disk (no server, no network). three.js r111 and its OrbitControls from
// Debian's libjs-three are inlined, the trajectories are embedded as JSON, and a small
// page script (viewer/assets/viewer.js) draws the floor, the translucent shell with
// markings, the axle and the block at the design's true geometry (SPEC §2), the goal and
// the path so far, with play/pause, speed, a time slider, orbit and follow cameras, live
// plots of u, phidot, N and the friction ratio, and contact flags and modes on the
// timeline. Several trials are overlaid in one scene or drawn side by side.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dynamics/design.hpp"
#include "dynamics/simulation_case.hpp"
#include "viewer/trajectory.hpp"

namespace fizzy::viewer {

enum class Layout { kOverlay, kSideBySide };
Layout parse_layout(const std::string& s);  // "overlay" | "side"; InputError otherwise

// One trajectory to show, as the user named it.
struct ViewInput {
  std::filesystem::path trajectory;        // CSV of fizzy simulate or fizzy evaluate
  std::optional<long> trial;               // trial number in an evaluate CSV
  // Design: from `case_file` (which also gives the command profile of a simulate CSV),
  // else `design` (preset name or JSON file), else the preset whose energy matches.
  std::optional<std::string> design;
  std::optional<std::filesystem::path> case_file;
  std::string label;                       // empty: made from the file, trial and design
};

struct ViewOptions {
  std::vector<ViewInput> inputs;
  std::optional<Vec2> goal;                // drawn when a trajectory carries no target
  Layout layout = Layout::kOverlay;        // initial layout (the page can switch)
  std::string title = "Fizzy trajectory viewer";
  double success_radius = 0.2;             // m, radius of the goal disc (SPEC §4)
  std::size_t max_rows = 200000;           // page size guard (all trials together, ~40 MB)
  // Debian libjs-three (found by CMake; FIZZY_THREE_DIR at build time).
  std::filesystem::path three_js;
  std::filesystem::path orbit_controls_js;

  ViewOptions();
  bool IsValid(std::string* why = nullptr) const;
};

// One trial ready for the page: rows, design, label, command and timeline marks.
struct ViewTrial {
  Trial trial;
  Design design;
  std::string design_name;                 // preset name, file, or "case FILE"
  std::string label;
  std::optional<Vec2> goal;
  std::vector<Span> flags;                 // contact_flag_spans
  std::vector<Span> modes;                 // mode_spans
};

// Loads, checks and labels every input (InputError for a missing or malformed file, an
// unknown trial, a design that does not match its trajectory).
std::vector<ViewTrial> load_view_trials(const ViewOptions& options);

// The page for these trials (pure: the same trials and options give the same bytes).
// `three_js` and `orbit_js` are the library sources to inline.
std::string view_html(const std::vector<ViewTrial>& trials, const ViewOptions& options,
                      const std::string& three_js, const std::string& orbit_js);

struct ViewSummary {
  long trials = 0;
  long rows = 0;
  double duration = 0.0;  // s, the longest trial
  std::size_t bytes = 0;
  std::string BriefReport() const;
};

// load_view_trials + view_html, written atomically to `out` (nothing on failure).
ViewSummary write_view(const ViewOptions& options, const std::filesystem::path& out);

}  // namespace fizzy::viewer
