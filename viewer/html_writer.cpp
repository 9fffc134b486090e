#include "viewer/html_writer.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/io.hpp"
#include "dynamics/model.hpp"
#include "viewer/assets.hpp"

#ifndef FIZZY_THREE_DIR
#error "FIZZY_THREE_DIR (Debian libjs-three's folder) must be defined by the build"
#endif

namespace fizzy::viewer {

namespace fs = std::filesystem;
using nlohmann::json;

Layout parse_layout(const std::string& s) {
  if (s == "overlay") return Layout::kOverlay;
  if (s == "side") return Layout::kSideBySide;
  throw InputError("layout '" + s + "': expected overlay or side");
}

ViewOptions::ViewOptions()
    : three_js(fs::path(FIZZY_THREE_DIR) / "three.min.js"),
      orbit_controls_js(fs::path(FIZZY_THREE_DIR) / "examples/js/controls/OrbitControls.js") {}

bool ViewOptions::IsValid(std::string* why) const {
  auto no = [&](const std::string& w) {
    if (why) *why = w;
    return false;
  };
  if (inputs.empty()) return no("inputs: at least one trajectory is needed");
  if (!(success_radius > 0.0) || !std::isfinite(success_radius)) return no("success_radius must be > 0");
  if (max_rows < 1) return no("max_rows must be >= 1");
  if (goal && !goal->allFinite()) return no("goal must be finite");
  for (const ViewInput& in : inputs) {
    if (in.design && in.case_file) {
      return no("inputs: '" + in.trajectory.string() + "' has both a design and a case file");
    }
  }
  return true;
}

namespace {

constexpr const char* kPresets[] = {"original", "optimized"};
constexpr double kGoalAgreement = 1e-9;  // m: --goal and a recorded target are the same point

std::string describe_goal(const Vec2& g) {
  std::ostringstream o;
  o << "(" << g.x() << ", " << g.y() << ")";
  return o.str();
}

std::string default_label(const ViewTrial& v) {
  std::ostringstream o;
  o << v.trial.source.substr(v.trial.source.find_last_of('/') + 1);
  if (v.trial.index >= 0) o << " trial " << v.trial.index;
  o << ", " << v.design_name;
  if (v.trial.success) {
    o.precision(3);
    if (*v.trial.success) {
      o << ", reached in " << std::fixed << v.trial.t.back() << " s";
    } else {
      o << ", timeout";
    }
  }
  return o.str();
}

// JSON safe to place inside <script>: '<', '>' and '&' only occur inside strings, where
// \u escapes mean the same characters.
std::string script_safe_json(const json& j) {
  const std::string s = j.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    if (c == '<') out += "\\u003c";
    else if (c == '>') out += "\\u003e";
    else if (c == '&') out += "\\u0026";
    else out += c;
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// A library inlined in <script> must not end the element early.
void check_inlinable(const std::string& js, const std::string& what) {
  std::string lower(js.size(), ' ');
  std::transform(js.begin(), js.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower.find("</script") != std::string::npos) {
    throw std::runtime_error(what + " contains '</script' and cannot be inlined");
  }
}

json column(const std::vector<double>& v) {
  if (v.empty()) return nullptr;
  json a = json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? json(x) : json(nullptr));  // inf -> null
  return a;
}

json spans_json(const std::vector<Span>& spans) {
  json a = json::array();
  for (const Span& s : spans) a.push_back({s.t0, s.t1, s.what});
  return a;
}

json trial_json(const ViewTrial& v) {
  const Trial& t = v.trial;
  const Design& d = v.design;
  json j;
  j["label"] = v.label;
  j["design_name"] = v.design_name;
  j["design"] = {{"R", d.R}, {"m_s", d.m_s}, {"m_a", d.m_a}, {"m_b", d.m_b},
                 {"a", d.a}, {"r", d.r},     {"b", d.b}};
  j["goal"] = v.goal ? json::array({v.goal->x(), v.goal->y()}) : json(nullptr);
  j["success"] = t.success ? json(*t.success) : json(nullptr);
  j["index"] = t.index;
  const std::pair<const char*, const std::vector<double>*> cols[] = {
      {"t", &t.t},           {"x", &t.x},         {"y", &t.y},
      {"qw", &t.qw},         {"qx", &t.qx},       {"qy", &t.qy},
      {"qz", &t.qz},         {"phi", &t.phi},     {"wx", &t.wx},
      {"wy", &t.wy},         {"wz", &t.wz},       {"phidot", &t.phidot},
      {"u", &t.u},           {"energy", &t.energy}, {"normal_force", &t.normal_force},
      {"friction_ratio", &t.friction_ratio},      {"z", &t.z},
      {"vx", &t.vx},         {"vy", &t.vy},       {"vz", &t.vz},
  };
  for (const auto& [name, v2] : cols) j[name] = column(*v2);
  j["mode"] = t.mode.empty() ? json(nullptr) : json(t.mode);
  j["flags"] = spans_json(v.flags);
  j["modes"] = spans_json(v.modes);
  return j;
}

// Replaces each {{NAME}} of the template once, in order, never rescanning inserted text.
std::string fill_template(const std::string& tpl,
                          const std::vector<std::pair<std::string, const std::string*>>& parts) {
  std::string out;
  std::size_t pos = 0;
  for (const auto& [name, text] : parts) {
    const std::string key = "{{" + name + "}}";
    const std::size_t at = tpl.find(key, pos);
    if (at == std::string::npos) throw std::logic_error("page template lacks " + key);
    out.append(tpl, pos, at - pos);
    out += *text;
    pos = at + key.size();
  }
  out.append(tpl, pos, std::string::npos);
  return out;
}

}  // namespace

std::vector<ViewTrial> load_view_trials(const ViewOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("view options: " + why);
  std::vector<ViewTrial> out;
  std::size_t rows = 0;
  for (const ViewInput& in : options.inputs) {
    ViewTrial v;
    v.trial = read_trial(in.trajectory, in.trial);
    const std::string file = in.trajectory.string();
    std::optional<SimulationCase> sim_case;
    if (in.case_file) {
      sim_case = simulation_case_from_json(read_json_file(*in.case_file));
      v.design = sim_case->design;
      v.design_name = "case " + in.case_file->filename().string();
    } else if (in.design) {
      v.design = load_design_arg(*in.design);
      v.design_name = fs::path(*in.design).filename().string();
    } else {
      if (v.trial.energy.empty() || v.trial.wx.empty()) {
        throw InputError("'" + file + "' has no energy column to tell its design by: pass --design");
      }
      std::string tried;
      for (const char* p : kPresets) {
        const Design d = preset_design(p);
        const std::string m = design_mismatch(v.trial, Model(d));
        if (m.empty()) {
          v.design = d;
          v.design_name = p;
          break;
        }
        tried += std::string(tried.empty() ? "" : "; ") + p + ": " + m;
      }
      if (v.design_name.empty()) {
        throw InputError("'" + file + "' matches no preset design (" + tried + "): pass --design");
      }
    }
    const Model model(v.design);
    if (const std::string m = design_mismatch(v.trial, model); !m.empty()) {
      throw InputError("design " + v.design_name + " does not match '" + file + "': " + m);
    }
    // A simulate CSV has no command column; the case's zero-order-hold profile gives it.
    if (v.trial.u.empty() && sim_case) {
      for (double t : v.trial.t) v.trial.u.push_back(profile_command(sim_case->torque_profile, t));
    }
    if (v.trial.target && options.goal &&
        (*v.trial.target - *options.goal).norm() > kGoalAgreement) {
      throw InputError("--goal " + describe_goal(*options.goal) + " differs from the target " +
                       describe_goal(*v.trial.target) + " recorded in '" + file + "'");
    }
    v.goal = v.trial.target ? v.trial.target : options.goal;
    v.flags = contact_flag_spans(v.trial);
    v.modes = mode_spans(v.trial);
    v.label = in.label.empty() ? default_label(v) : in.label;
    rows += v.trial.rows();
    if (rows > options.max_rows) {
      throw InputError("the trajectories hold more than " + std::to_string(options.max_rows) +
                       " rows together, too many for one page: record them with a larger dt_out");
    }
    out.push_back(std::move(v));
  }
  return out;
}

std::string view_html(const std::vector<ViewTrial>& trials, const ViewOptions& options,
                      const std::string& three_js, const std::string& orbit_js) {
  check_inlinable(three_js, "three.js");
  check_inlinable(orbit_js, "OrbitControls.js");
  check_inlinable(assets::kViewerJs, "viewer.js");
  json data;
  data["title"] = options.title;
  data["layout"] = options.layout == Layout::kOverlay ? "overlay" : "side";
  data["success_radius"] = options.success_radius;
  data["trials"] = json::array();
  for (const ViewTrial& v : trials) data["trials"].push_back(trial_json(v));
  const std::string title = html_escape(options.title);
  const std::string payload = script_safe_json(data);
  const std::string css = assets::kViewerCss;
  const std::string app = assets::kViewerJs;
  return fill_template(assets::kPageHtml, {{"TITLE", &title},
                                           {"CSS", &css},
                                           {"DATA", &payload},
                                           {"THREE", &three_js},
                                           {"ORBIT", &orbit_js},
                                           {"APP", &app}});
}

std::string ViewSummary::BriefReport() const {
  std::ostringstream o;
  o << trials << (trials == 1 ? " trial, " : " trials, ") << rows << " rows, " << duration
    << " s, " << (bytes + 512) / 1024 << " KiB";
  return o.str();
}

ViewSummary write_view(const ViewOptions& options, const fs::path& out) {
  const std::vector<ViewTrial> trials = load_view_trials(options);
  auto read_library = [](const fs::path& p) {
    if (!fs::exists(p)) {
      throw std::runtime_error("three.js not found at '" + p.string() +
                               "': install Debian's libjs-three (scripts/install-deps.sh)");
    }
    return read_text_file(p);
  };
  const std::string page =
      view_html(trials, options, read_library(options.three_js), read_library(options.orbit_controls_js));
  write_text_atomic(out, page);
  ViewSummary s;
  s.trials = static_cast<long>(trials.size());
  for (const ViewTrial& v : trials) {
    s.rows += static_cast<long>(v.trial.rows());
    s.duration = std::max(s.duration, v.trial.t.back());
  }
  s.bytes = page.size();
  return s;
}

}  // namespace fizzy::viewer
