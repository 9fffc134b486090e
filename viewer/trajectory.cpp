#include "viewer/trajectory.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <sstream>

#include "common/error.hpp"
#include "common/io.hpp"

namespace fizzy::viewer {

namespace {

// The columns a trajectory CSV may have, and what each must hold.
enum class Kind { kNumber, kNumberOrInf, kInteger, kFlag, kMode };
struct ColumnSpec {
  const char* name;
  Kind kind;
  bool pose;  // required
};
constexpr ColumnSpec kColumns[] = {
    {"trial", Kind::kInteger, false},      {"goal", Kind::kInteger, false},
    {"success", Kind::kFlag, false},       {"target_x", Kind::kNumber, false},
    {"target_y", Kind::kNumber, false},    {"tick", Kind::kInteger, false},
    {"t", Kind::kNumber, true},            {"x", Kind::kNumber, true},
    {"y", Kind::kNumber, true},            {"qw", Kind::kNumber, true},
    {"qx", Kind::kNumber, true},           {"qy", Kind::kNumber, true},
    {"qz", Kind::kNumber, true},           {"phi", Kind::kNumber, true},
    {"wx", Kind::kNumber, false},          {"wy", Kind::kNumber, false},
    {"wz", Kind::kNumber, false},          {"phidot", Kind::kNumber, false},
    {"u", Kind::kNumber, false},           {"energy", Kind::kNumber, false},
    {"normal_force", Kind::kNumber, false}, {"friction_ratio", Kind::kNumberOrInf, false},
    {"mode", Kind::kMode, false},          {"z", Kind::kNumber, false},
    {"vx", Kind::kNumber, false},          {"vy", Kind::kNumber, false},
    {"vz", Kind::kNumber, false},
};
// Columns that come as a group: all or none.
const std::vector<std::vector<std::string>> kGroups = {
    {"trial", "goal", "success", "target_x", "target_y", "tick"},
    {"wx", "wy", "wz", "phidot"},
    {"normal_force", "friction_ratio"},
    {"mode", "z", "vx", "vy", "vz"},
};
constexpr double kUnitQuaternionTol = 1e-6;

std::vector<double>* numeric_column(Trial& tr, const std::string& c) {
  if (c == "t") return &tr.t;
  if (c == "x") return &tr.x;
  if (c == "y") return &tr.y;
  if (c == "qw") return &tr.qw;
  if (c == "qx") return &tr.qx;
  if (c == "qy") return &tr.qy;
  if (c == "qz") return &tr.qz;
  if (c == "phi") return &tr.phi;
  if (c == "wx") return &tr.wx;
  if (c == "wy") return &tr.wy;
  if (c == "wz") return &tr.wz;
  if (c == "phidot") return &tr.phidot;
  if (c == "u") return &tr.u;
  if (c == "energy") return &tr.energy;
  if (c == "normal_force") return &tr.normal_force;
  if (c == "friction_ratio") return &tr.friction_ratio;
  if (c == "z") return &tr.z;
  if (c == "vx") return &tr.vx;
  if (c == "vy") return &tr.vy;
  if (c == "vz") return &tr.vz;
  return nullptr;
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> f;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    f.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return f;
}

// Whole-field number; "inf" only where allowed (std::from_chars reads inf and nan).
bool parse_number(const std::string& s, bool allow_inf, double& v) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  const auto [p, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || p != e) return false;
  if (std::isnan(v)) return false;
  if (std::isinf(v)) return allow_inf && v > 0;
  return true;
}

bool parse_integer(const std::string& s, long& v) {
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

}  // namespace

StateVector Trial::state(std::size_t k) const {
  StateVector s = StateVector::Zero();
  s[kX] = x[k];
  s[kY] = y[k];
  s[kQw] = qw[k];
  s[kQx] = qx[k];
  s[kQy] = qy[k];
  s[kQz] = qz[k];
  s[kPhi] = phi[k];
  if (!wx.empty()) {
    s[kWx] = wx[k];
    s[kWy] = wy[k];
    s[kWz] = wz[k];
    s[kPhidot] = phidot[k];
  }
  return s;
}

std::vector<Trial> parse_trajectory_csv(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  std::string line;
  long line_no = 0;
  auto fail = [&](const std::string& what) -> InputError {
    return InputError("'" + name + "' line " + std::to_string(line_no) + ": " + what);
  };
  auto next_line = [&]() -> bool {
    if (!std::getline(in, line)) return false;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return true;
  };
  if (!next_line() || line.empty()) {
    throw InputError("'" + name + "' is not a trajectory CSV: no header line");
  }
  if (line.find('"') != std::string::npos) throw fail("quoted fields are not supported");
  const std::vector<std::string> header = split_fields(line);
  std::vector<const ColumnSpec*> spec(header.size(), nullptr);
  std::map<std::string, std::size_t> where;
  for (std::size_t i = 0; i < header.size(); ++i) {
    for (const ColumnSpec& c : kColumns) {
      if (header[i] == c.name) spec[i] = &c;
    }
    if (!spec[i]) {
      throw fail("unknown column '" + header[i] +
                 "' (expected the columns of fizzy simulate or fizzy evaluate --trajectories)");
    }
    if (!where.emplace(header[i], i).second) throw fail("column '" + header[i] + "' appears twice");
  }
  for (const ColumnSpec& c : kColumns) {
    if (c.pose && !where.count(c.name)) {
      const bool path_only = where.count("trial") && !where.count("qw");
      throw fail(std::string("no column '") + c.name + "'" +
                 (path_only ? ": this is a path-only trajectories file; rerun fizzy evaluate "
                              "--trajectories to record the full state"
                            : ""));
    }
  }
  for (const auto& group : kGroups) {
    const auto n = std::count_if(group.begin(), group.end(),
                                 [&](const std::string& c) { return where.count(c) > 0; });
    if (n != 0 && n != static_cast<long>(group.size())) {
      for (const auto& c : group) {
        if (!where.count(c)) throw fail("has '" + group.front() + "' but not '" + c + "'");
      }
    }
  }
  const bool per_trial = where.count("trial") > 0;

  std::vector<Trial> trials;
  std::vector<long> seen;  // trial numbers already closed
  std::vector<double> num(header.size(), 0.0);
  std::vector<long> ints(header.size(), 0);
  std::vector<std::string> fields;
  while (next_line()) {
    if (line.empty()) {
      // Only a final empty line is allowed.
      std::string rest;
      while (std::getline(in, rest)) {
        ++line_no;
        if (!rest.empty() && rest != "\r") throw fail("empty line inside the data");
      }
      break;
    }
    fields = split_fields(line);
    if (fields.size() != header.size()) {
      throw fail(std::to_string(fields.size()) + " fields, the header has " +
                 std::to_string(header.size()));
    }
    std::string mode_value;
    for (std::size_t i = 0; i < fields.size(); ++i) {
      const ColumnSpec& c = *spec[i];
      const std::string& f = fields[i];
      switch (c.kind) {
        case Kind::kNumber:
        case Kind::kNumberOrInf:
          if (!parse_number(f, c.kind == Kind::kNumberOrInf, num[i])) {
            throw fail(std::string("column '") + c.name + "': '" + f + "' is not a finite number");
          }
          break;
        case Kind::kInteger:
          if (!parse_integer(f, ints[i]) || ints[i] < 0) {
            throw fail(std::string("column '") + c.name + "': '" + f +
                       "' is not a non-negative integer");
          }
          break;
        case Kind::kFlag:
          if (f != "0" && f != "1") throw fail(std::string("column '") + c.name + "': '" + f + "' is not 0 or 1");
          ints[i] = f == "1";
          break;
        case Kind::kMode:
          if (f != "rolling" && f != "sliding" && f != "flight") {
            throw fail("column 'mode': '" + f + "' is not rolling, sliding or flight");
          }
          mode_value = f;
          break;
      }
    }
    const long trial_no = per_trial ? ints[where.at("trial")] : -1;
    if (trials.empty() || trials.back().index != trial_no) {
      if (std::find(seen.begin(), seen.end(), trial_no) != seen.end()) {
        throw fail("trial " + std::to_string(trial_no) + " resumes after other trials' rows");
      }
      seen.push_back(trial_no);
      Trial tr;
      tr.source = name;
      tr.index = trial_no;
      if (per_trial) {
        tr.goal = static_cast<int>(ints[where.at("goal")]);
        tr.success = ints[where.at("success")] == 1;
        tr.target = Vec2(num[where.at("target_x")], num[where.at("target_y")]);
      }
      trials.push_back(std::move(tr));
    }
    Trial& tr = trials.back();
    if (per_trial) {
      if (ints[where.at("tick")] != static_cast<long>(tr.rows())) {
        throw fail("trial " + std::to_string(trial_no) + ": tick " +
                   std::to_string(ints[where.at("tick")]) + " where " +
                   std::to_string(tr.rows()) + " was expected");
      }
      if (*tr.goal != ints[where.at("goal")] || *tr.success != (ints[where.at("success")] == 1) ||
          tr.target->x() != num[where.at("target_x")] || tr.target->y() != num[where.at("target_y")]) {
        throw fail("trial " + std::to_string(trial_no) + ": goal, success or target changes within the trial");
      }
    }
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (auto* col = numeric_column(tr, header[i])) col->push_back(num[i]);
    }
    if (!mode_value.empty()) tr.mode.push_back(mode_value);
    const std::size_t k = tr.rows() - 1;
    if (tr.t[k] < 0.0) throw fail("time " + fields[where.at("t")] + " is negative");
    if (k > 0 && !(tr.t[k] > tr.t[k - 1])) throw fail("time does not increase");
    const double qn = std::sqrt(tr.qw[k] * tr.qw[k] + tr.qx[k] * tr.qx[k] + tr.qy[k] * tr.qy[k] +
                                tr.qz[k] * tr.qz[k]);
    if (std::abs(qn - 1.0) > kUnitQuaternionTol) {
      throw fail("quaternion (qw, qx, qy, qz) has norm " + std::to_string(qn) + ", not 1");
    }
  }
  if (trials.empty()) throw InputError("'" + name + "' has a header but no rows");
  return trials;
}

Trial read_trial(const std::filesystem::path& path, std::optional<long> trial) {
  const std::vector<Trial> all = parse_trajectory_csv(read_text_file(path), path.string());
  if (!trial) {
    if (all.size() != 1) {
      throw InputError("'" + path.string() + "' holds " + std::to_string(all.size()) +
                       " trials (0.." + std::to_string(all.back().index) +
                       "): pick one with --trial K");
    }
    return all.front();
  }
  for (const Trial& t : all) {
    if (t.index == *trial) return t;
  }
  if (all.front().index < 0) {
    throw InputError("--trial " + std::to_string(*trial) + ": '" + path.string() +
                     "' is a single-run CSV (fizzy simulate) without trials");
  }
  throw InputError("--trial " + std::to_string(*trial) + ": '" + path.string() + "' has trials 0.." +
                   std::to_string(all.back().index));
}

std::string design_mismatch(const Trial& tr, const Model& model) {
  const Design& d = model.design();
  // Energy scale: the potential energy of the whole ball lifted by R.
  const double scale = model.m_total() * d.g * d.R;
  for (std::size_t k = 0; k < tr.rows(); ++k) {
    if (!tr.mode.empty() && tr.mode[k] != "rolling") continue;
    if (!tr.z.empty() && std::abs(tr.z[k] - d.R) > kEnergyRelTol * d.R) {
      std::ostringstream o;
      o << "at t = " << tr.t[k] << " s the centre is at height " << tr.z[k]
        << " m while rolling, but the design's radius R is " << d.R << " m";
      return o.str();
    }
    if (tr.energy.empty() || tr.wx.empty()) continue;
    const double e = energy(model, tr.state(k));
    if (std::abs(e - tr.energy[k]) > kEnergyRelTol * (scale + std::abs(e))) {
      std::ostringstream o;
      o.precision(9);
      o << "at t = " << tr.t[k] << " s the recorded energy is " << tr.energy[k]
        << " J but this design gives " << e << " J for the same state";
      return o.str();
    }
  }
  return {};
}

namespace {
// Spans of consecutive rows where pred(k) holds, from the first such row's time to the
// next row's (a sampled state stands for the interval up to the next sample).
template <class Pred>
void add_spans(const Trial& tr, const std::string& what, Pred pred, std::vector<Span>& out) {
  std::size_t k = 0;
  while (k < tr.rows()) {
    if (!pred(k)) {
      ++k;
      continue;
    }
    const std::size_t k0 = k;
    while (k + 1 < tr.rows() && pred(k + 1)) ++k;
    out.push_back({tr.t[k0], tr.t[std::min(k + 1, tr.rows() - 1)], what});
    ++k;
  }
}
}  // namespace

std::vector<Span> contact_flag_spans(const Trial& tr) {
  std::vector<Span> out;
  if (tr.normal_force.empty()) return out;
  // With the hybrid model's modes the flags mean the rolling model's demand on rolling
  // rows only; elsewhere the mode itself says what happens.
  auto rolling = [&](std::size_t k) { return tr.mode.empty() || tr.mode[k] == "rolling"; };
  add_spans(tr, "lift_off", [&](std::size_t k) { return rolling(k) && tr.normal_force[k] <= 0.0; }, out);
  add_spans(tr, "friction", [&](std::size_t k) {
    return rolling(k) && tr.normal_force[k] > 0.0 && tr.friction_ratio[k] > 1.0;
  }, out);
  std::sort(out.begin(), out.end(), [](const Span& a, const Span& b) { return a.t0 < b.t0; });
  return out;
}

std::vector<Span> mode_spans(const Trial& tr) {
  std::vector<Span> out;
  std::size_t k = 0;
  while (k < tr.mode.size()) {
    const std::size_t k0 = k;
    while (k + 1 < tr.mode.size() && tr.mode[k + 1] == tr.mode[k0]) ++k;
    out.push_back({tr.t[k0], tr.t[std::min(k + 1, tr.rows() - 1)], tr.mode[k0]});
    ++k;
  }
  return out;
}

}  // namespace fizzy::viewer
