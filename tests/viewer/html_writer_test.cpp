// The page writer: the embedded data round-trips, nothing in it can end a <script>
// element, and bad inputs are refused before anything is written. The page's behaviour in
// a browser is checked by tests/viewer/browser_test.py.
#include <catch2/catch.hpp>

#include <fstream>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "dynamics/simulation_case.hpp"
#include "tests/cli_runner.hpp"
#include "viewer/html_writer.hpp"

using namespace fizzy;
using namespace fizzy::viewer;
using fizzy::test::CliScratch;
namespace fs = std::filesystem;

namespace {
const char* kCase = R"({"design": {"preset": "optimized"},
  "state": {"position": [0.5, -0.25], "quaternion": [1, 0, 0, 0], "motor_angle": 0.3,
            "angular_velocity": [0, 0, 0], "motor_rate": 0},
  "torque_profile": [[0, 1], [0.4, -0.5]], "duration": 0.8, "dt_out": 0.1})";

nlohmann::json embedded_data(const std::string& page) {
  const std::string open = "<script type=\"application/json\" id=\"fizzy-data\">";
  const auto a = page.find(open);
  REQUIRE(a != std::string::npos);
  const auto b = page.find("</script>", a);
  return nlohmann::json::parse(page.substr(a + open.size(), b - a - open.size()));
}
}  // namespace

TEST_CASE("viewer page: data embedded from a case, command from its profile", "[viewer]") {
  CliScratch s("viewer_page");
  const fs::path case_file = s.write("case.json", kCase);
  const SimulationCase c = simulation_case_from_json(nlohmann::json::parse(kCase));
  const SimulationResult r = run_simulation(c, IntegratorOptions{});
  {
    std::ofstream out(s.path("sim.csv"));
    write_simulation_csv(out, r);
  }
  ViewOptions o;
  o.title = "a </script> <b>title</b> & more";
  o.goal = Vec2(1.0, 2.0);
  ViewInput in;
  in.trajectory = s.path("sim.csv");
  in.case_file = case_file;
  in.label = "</script><script>alert(1)</script>";
  o.inputs = {in};
  const auto trials = load_view_trials(o);
  REQUIRE(trials.size() == 1);
  const std::string page = view_html(trials, o, "var THREE = {};", "THREE.OrbitControls = 1;");
  // Only the page's own five script elements end: no label or title closes one early.
  std::size_t n_end = 0;
  for (auto p = page.find("</script>"); p != std::string::npos; p = page.find("</script>", p + 1)) ++n_end;
  CHECK(n_end == 5);
  CHECK(page.find("<title>a &lt;/script&gt; &lt;b&gt;title&lt;/b&gt; &amp; more</title>") != std::string::npos);
  const nlohmann::json d = embedded_data(page);
  REQUIRE(d["trials"].size() == 1);
  const auto& t = d["trials"][0];
  CHECK(t["label"] == in.label);
  CHECK(t["design"]["R"] == c.design.R);
  CHECK(t["design"]["b"] == c.design.b);
  CHECK(t["goal"][0] == 1.0);
  REQUIRE(t["t"].size() == r.rows.size());
  for (std::size_t k = 0; k < r.rows.size(); ++k) {
    CHECK(t["x"][k].get<double>() == Approx(r.rows[k].x[kX]).epsilon(1e-11));
    CHECK(t["u"][k].get<double>() == profile_command(c.torque_profile, r.rows[k].t));
  }
  REQUIRE(t["mode"].size() == r.rows.size());  // the simulate CSV's mode column: rolling
  CHECK(t["mode"][0] == "rolling");
  CHECK(d["layout"] == "overlay");
}

TEST_CASE("viewer page: designs inferred, refused, and per-trajectory rules", "[viewer]") {
  CliScratch s("viewer_design");
  const SimulationCase c = simulation_case_from_json(nlohmann::json::parse(kCase));
  {
    std::ofstream out(s.path("sim.csv"));
    write_simulation_csv(out, run_simulation(c, IntegratorOptions{}));
  }
  ViewOptions o;
  ViewInput in;
  in.trajectory = s.path("sim.csv");
  o.inputs = {in};
  CHECK(load_view_trials(o).front().design_name == "optimized");  // told by its energy
  o.inputs[0].design = "original";
  CHECK_THROWS_AS(load_view_trials(o), InputError);
  o.inputs[0].design.reset();
  o.inputs[0].trial = 3;
  CHECK_THROWS_AS(load_view_trials(o), InputError);  // a simulate CSV has no trials
  o.inputs[0].trial.reset();
  o.inputs[0].trajectory = s.path("missing.csv");
  CHECK_THROWS_AS(load_view_trials(o), InputError);
  o.inputs.clear();
  CHECK_FALSE(o.IsValid());
}

TEST_CASE("fizzy view: bad input is one line on stderr, exit 2, no page written", "[viewer][cli]") {
  CliScratch s("viewer_cli");
  const fs::path case_file = s.write("case.json", kCase);
  REQUIRE(s.fizzy("simulate --case '" + case_file.string() + "' --output '" + s.path("sim.csv").string() + "'").status == 0);
  s.write("bad.csv", "t,x,y,qw,qx,qy,qz,phi\n0,0,0,1,0,0,0,zero\n");
  const std::string out = s.path("ball.html").string();
  const std::string sim = s.path("sim.csv").string();
  struct Bad {
    std::string args, says;
  };
  const Bad bad[] = {
      {"view --trajectory '" + s.path("nope.csv").string() + "' --out '" + out + "'", "nope.csv"},
      {"view --trajectory '" + s.path("bad.csv").string() + "' --out '" + out + "'", "'phi'"},
      {"view --trajectory '" + sim + "' --design original --out '" + out + "'", "does not match"},
      {"view --trajectory '" + sim + "' --trial 2 --out '" + out + "'", "--trial"},
      {"view --trajectory '" + sim + "' --goal 1,x --out '" + out + "'", "--goal"},
      {"view --trajectory '" + sim + "' --trajectory '" + sim + "' --design optimized --design optimized"
       " --design original --out '" + out + "'", "--design"},
      {"view --trajectory '" + sim + "' --layout grid --out '" + out + "'", "--layout"},
      {"view --trajectory '" + sim + "' --out '" + s.path("no/such/dir/ball.html").string() + "'", "folder"},
  };
  for (const Bad& b : bad) {
    const auto r = s.fizzy(b.args);
    INFO(b.args << " -> " << r.err);
    CHECK(r.status == 2);
    CHECK(fizzy::test::count_lines(r.err) == 1);
    CHECK(r.err.find(b.says) != std::string::npos);
    CHECK_FALSE(fs::exists(out));
    CHECK_FALSE(fs::exists(out + ".tmp"));
  }
  const auto ok = s.fizzy("view --trajectory '" + sim + "' --case '" + case_file.string() + "' --out '" + out + "'");
  INFO(ok.err);
  CHECK(ok.status == 0);
  CHECK(fs::file_size(out) > 500000);  // three.js inlined
}

TEST_CASE("fizzy evaluate --trajectories feeds fizzy view; --animation's bad input", "[viewer][cli]") {
  CliScratch s("viewer_eval");
  const std::string csv = s.path("t.csv").string();
  const auto r = s.fizzy("evaluate --design optimized --goals 2 --trials 2 --seed 3 --trajectories '" + csv + "'");
  REQUIRE(r.status == 0);
  // Every trial parses strictly and its energy column matches the design it ran on.
  const auto trials = parse_trajectory_csv(fizzy::test::slurp(csv), csv);
  REQUIRE(trials.size() == 4);
  const Model optimized(preset_design("optimized")), original(preset_design("original"));
  for (const Trial& t : trials) {
    CHECK(design_mismatch(t, optimized).empty());
    CHECK_FALSE(design_mismatch(t, original).empty());
    CHECK(t.u.size() == t.rows());
    CHECK(t.target);
  }
  const std::string out = s.path("v.html").string();
  const auto v = s.fizzy("view --trajectory '" + csv + "' --trial 1 --trial 3 --out '" + out + "'");
  INFO(v.err);
  REQUIRE(v.status == 0);
  const nlohmann::json d = embedded_data(fizzy::test::slurp(out));
  REQUIRE(d["trials"].size() == 2);
  CHECK(d["trials"][1]["index"] == 3);
  CHECK(d["trials"][1]["design_name"] == "optimized");  // told by the energy column
  CHECK(d["trials"][1]["goal"][0].get<double>() == Approx(trials[3].target->x()));

  struct Bad {
    std::string args, says;
  };
  const std::string anim = s.path("a.gif").string();
  const Bad bad[] = {
      {"evaluate --trials 2 --animation '" + anim + "'", "--trajectories"},
      {"evaluate --trials 2 --trajectories '" + s.path("u.csv").string() + "' --animation '" +
           s.path("a.png").string() + "'", "a.png"},
      {"evaluate --trials 2 --trajectories '" + s.path("u.csv").string() + "' --animation '" + anim +
           "' --animation-trials 0", "--animation-trials"},
  };
  for (const Bad& b : bad) {
    const auto e = s.fizzy(b.args);
    INFO(b.args << " -> " << e.err);
    CHECK(e.status == 2);
    CHECK(fizzy::test::count_lines(e.err) == 1);
    CHECK(e.err.find(b.says) != std::string::npos);
    CHECK_FALSE(fs::exists(s.path("u.csv")));
    CHECK_FALSE(fs::exists(anim));
  }
}
