// fizzy view --trajectory FILE.csv [--trajectory FILE2.csv ...] [--trial K ...]
//            [--design D ...] [--case FILE ...] [--label TEXT ...] [--goal x,y]
//            [--layout overlay|side] [--title TEXT] --out ball.html
// Per-trajectory flags are given once (for every trajectory) or once per trajectory;
// with one trajectory and several --trial, each trial of that file is shown.
#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "common/error.hpp"
#include "viewer/html_writer.hpp"

namespace fizzy::apps {

namespace {
template <class T>
const T* pick(const std::vector<T>& v, std::size_t i, std::size_t n, const char* flag) {
  if (v.empty()) return nullptr;
  if (v.size() == 1) return &v[0];
  if (v.size() != n) {
    throw InputError(std::string(flag) + " is given " + std::to_string(v.size()) +
                     " times: give it once or once per trajectory (" + std::to_string(n) + ")");
  }
  return &v[i];
}

Vec2 parse_goal(const std::string& s) {
  std::istringstream in(s);
  double x = 0, y = 0;
  char comma = 0;
  if (!(in >> x >> comma >> y) || comma != ',' || !(in >> std::ws).eof() || !std::isfinite(x) ||
      !std::isfinite(y)) {
    throw InputError("--goal '" + s + "': expected x,y in metres, e.g. --goal 1.5,-0.5");
  }
  return Vec2(x, y);
}
}  // namespace

void add_view_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("view", "Write a self-contained 3D trajectory viewer page (HTML, opens from disk)");
  struct Args {
    std::vector<std::string> trajectories, designs, cases, labels;
    std::vector<long> trials;
    std::string goal, layout = "overlay", title = "Fizzy trajectory viewer", out;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--trajectory", a->trajectories, "CSV of fizzy simulate or fizzy evaluate --trajectories (repeat to compare)")
      ->required();
  cmd->add_option("--trial", a->trials, "Trial number in an evaluate CSV (once, or per trajectory; repeat with one file to show several)")
      ->check(CLI::Range(0L, 1000000000L));
  cmd->add_option("--design", a->designs, "Preset or design JSON (default: the preset whose energy matches the CSV)");
  cmd->add_option("--case", a->cases, "Simulation case JSON of a simulate CSV: its design and command profile");
  cmd->add_option("--label", a->labels, "Label of a trajectory (once per trajectory)");
  cmd->add_option("--goal", a->goal, "Goal x,y (m) for trajectories that carry none");
  cmd->add_option("--layout", a->layout, "Several trajectories: overlay (one scene) or side (side by side)")
      ->capture_default_str()->check(CLI::IsMember({"overlay", "side"}));
  cmd->add_option("--title", a->title, "Page title")->capture_default_str();
  cmd->add_option("--out", a->out, "Output HTML file")->required();
  cmd->callback([a] {
    viewer::ViewOptions o;
    o.layout = viewer::parse_layout(a->layout);
    o.title = a->title;
    if (!a->goal.empty()) o.goal = parse_goal(a->goal);
    // One file with several trials: one input per trial.
    std::vector<std::string> files = a->trajectories;
    if (files.size() == 1 && a->trials.size() > 1) files.assign(a->trials.size(), files[0]);
    const std::size_t n = files.size();
    if (!a->labels.empty() && a->labels.size() != n) {
      throw InputError("--label is given " + std::to_string(a->labels.size()) +
                       " times: give it once per trajectory (" + std::to_string(n) + ")");
    }
    for (std::size_t i = 0; i < n; ++i) {
      viewer::ViewInput in;
      in.trajectory = files[i];
      if (const long* t = pick(a->trials, i, n, "--trial")) in.trial = *t;
      if (const std::string* d = pick(a->designs, i, n, "--design")) in.design = *d;
      if (const std::string* c = pick(a->cases, i, n, "--case")) in.case_file = *c;
      if (in.design && in.case_file) throw InputError("--design and --case both give the design: use one");
      if (!a->labels.empty()) in.label = a->labels[i];
      o.inputs.push_back(in);
    }
    const viewer::ViewSummary s = viewer::write_view(o, a->out);
    std::cerr << "view: wrote " << a->out << " (" << s.BriefReport() << ")\n";
  });
}

}  // namespace fizzy::apps
