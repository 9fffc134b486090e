// Reliability table (issue 13, docs/reliability.md): hostile inputs to every subcommand,
// through the real binary. Each row: the command, the exit status the README promises
// (2: one line on stderr naming the problem, nothing written; 1: one line for a runtime
// failure), and a phrase of the message. Small and fast: every row is refused before any
// long computation starts.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "tests/cli_runner.hpp"

using fizzy::test::CliScratch;
namespace fs = std::filesystem;

namespace {

const char* kCase = R"({"design": {"preset": "original"},
  "state": {"position": [0, 0], "quaternion": [1, 0, 0, 0], "motor_angle": 0,
            "angular_velocity": [0, 0, 0], "motor_rate": 0},
  "torque_profile": [[0, 0.1]], "duration": 0.05, "dt_out": 0.01})";

struct Row {
  std::string args;    // after `fizzy`; {D} is the scratch folder
  int status;          // expected exit status
  std::string phrase;  // expected in the one stderr line
};

std::string expand(std::string s, const std::string& dir) {
  for (std::size_t at; (at = s.find("{D}")) != std::string::npos;) s.replace(at, 3, dir);
  return s;
}

// Files in the scratch folder apart from the fixtures and the runner's own capture files.
std::vector<std::string> leftovers(const CliScratch& s, const std::vector<std::string>& fixtures) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(s.path(""))) {
    const std::string rel = fs::relative(e.path(), s.path("")).string();
    bool known = rel == "stdout" || rel == "stderr";
    for (const auto& f : fixtures) known = known || rel == f || rel.rfind(f + "/", 0) == 0;
    if (!known) out.push_back(rel);
  }
  return out;
}

}  // namespace

TEST_CASE("reliability: hostile inputs to every subcommand are one line, the promised exit, nothing written",
          "[cli][reliability]") {
  CliScratch s("reliability");
  s.write("case.json", kCase);
  s.write("afile", "not a folder\n");
  fs::create_directories(s.path("adir"));
  {  // 100,000 nested objects: crashed train --options before the one JSON reader
    std::string deep;
    for (int i = 0; i < 100000; ++i) deep += "{\"a\":";
    deep += "1" + std::string(100000, '}');
    s.write("deep.json", deep);
  }
  s.write("dup.json", R"({"n_steps": 64, "n_steps": 128})");
  // Sizes that cannot fit in memory (std::bad_alloc or a run that swaps before): refused up front.
  s.write("wide.json", R"({"network": {"kind": "mlp", "hidden": [1000000, 1000000]}})");
  s.write("long_rollout.json", R"({"n_steps": 100000000})");
  s.write("huge_replay.json", R"({"buffer_size": 1000000000})");
  s.write("policy_unknown.json", R"({"format": "fizzy-policy", "version": 1, "surprise": 1})");
  // Integer fields beyond int's range or not whole: used to wrap (1e10 -> "must be >= 1").
  s.write("wrap_replay.json", R"({"buffer_size": 1e10})");
  s.write("half_batch.json", R"({"batch_size": 2.5})");
  const std::vector<std::string> fixtures = {"case.json", "afile", "adir", "deep.json", "dup.json", "wide.json",
                                             "long_rollout.json", "huge_replay.json", "policy_unknown.json",
                                             "wrap_replay.json", "half_batch.json"};
  const std::vector<Row> rows = {
      // One JSON reader, one depth and size policy.
      {"train --algorithm ppo --env pendulum --steps 1000 --options {D}/deep.json --out {D}/t1", 2, "deeper than 64"},
      {"train --algorithm ppo --env pendulum --steps 1000 --options {D}/dup.json --out {D}/t2", 2, "repeats the key"},
      {"train --algorithm ppo --env pendulum --steps 1000 --options {D}/wide.json --out {D}/t6", 2, "network.hidden needs about"},
      {"train --algorithm ppo --env fizzy --steps 1000 --options {D}/long_rollout.json --out {D}/t7", 2, "PPO rollout"},
      {"train --algorithm sac --env pendulum --steps 1000 --options {D}/huge_replay.json --out {D}/t8", 2, "replay buffer"},
      {"train --algorithm sac --env pendulum --steps 1000 --options {D}/wrap_replay.json --out {D}/t9", 2,
       "'sac.buffer_size' is out of range"},
      {"train --algorithm sac --env pendulum --steps 1000 --options {D}/half_batch.json --out {D}/t10", 2,
       "'sac.batch_size' must be a whole number"},
      {"optimize --benchmark sphere --dim 100000000 --target 1", 2, "--dim/--population: CMA-ES with dimension"},
      {"optimize --population 1000000000 --generations 1 --out {D}/o2", 2, "--population: CMA-ES"},
      {"simulate --case {D}/deep.json", 2, "deeper than 64"},
      {"evaluate --design {D}/deep.json --trials 1", 2, "deeper than 64"},
      {"simulate --case {D}/adir", 2, "it is a folder"},
      {"simulate --case /dev/zero", 2, "larger than"},
      {"evaluate --controller {D}/policy_unknown.json --trials 1", 2, "unknown field 'policy.surprise'"},
      // Output paths.
      {"simulate --case {D}/case.json --output {D}/afile/x.csv", 2, "is a file, not a folder"},
      {"simulate --case {D}/case.json --output {D}/adir", 2, "it is a folder"},
      {"simulate --case {D}/case.json --output {D}/missing/x.csv", 2, "folder does not exist"},
      {"simulate --case {D}/case.json --output /proc/fizzy_no/x.csv", 2, "cannot write"},
      {"singularity --trials 1 --out {D}/afile/sub", 2, "is a file, not a folder"},
      {"singularity --trials 1 --out /proc/fizzy_no", 2, "cannot create folder"},
      {"optimize --population 4 --generations 1 --trials 1 --out {D}/afile/o", 2, "--out"},
      {"train --algorithm ppo --env pendulum --steps 1000 --out {D}/afile/t", 2, "is a file, not a folder"},
      {"evaluate --trials 1 --trajectories {D}/adir", 2, "it is a folder"},
      // Silently accepted before: seeds, NaN, threads, absurd counts.
      {"evaluate --trials 1 --seed -1", 2, "--seed"},
      {"train --algorithm ppo --env pendulum --steps 1000 --seed -5 --out {D}/t3", 2, "--seed"},
      {"singularity --trials 1 --seed 1.5 --out {D}/s", 2, "--seed"},
      {"optimize --benchmark sphere --dim 2 --seed -1", 2, "--seed"},
      {"evaluate --goals 4 --goal-radius nan --trials 1", 2, "finite"},
      {"evaluate --trials 1 --vmc-k inf", 2, "finite"},
      {"validate trajectories --duration nan --out {D}/v", 2, "finite"},
      {"simulate --case {D}/case.json --rtol nan", 2, "finite"},
      {"optimize --benchmark sphere --dim 2 --target nan", 2, "finite"},
      {"validate stats --threads -3 --out {D}/v", 2, "--threads"},
      {"validate sensitivity --threads -1 --out {D}/v", 2, "--threads"},
      {"evaluate --trials 1 --threads -2", 2, "--threads"},
      {"train --algorithm ppo --env pendulum --steps 1e20 --out {D}/t4", 2, "--steps"},
      {"simulate --case {D}/case.json --method rk4 --step 1e-300", 2, "rk4_step"},
      // Validate everything before creating anything: a bad --design after --out.
      {"train --algorithm ppo --env fizzy --design {D}/missing.json --steps 1000 --out {D}/t5", 2, "missing.json"},
  };
  for (const Row& row : rows) {
    const std::string args = expand(row.args, s.path("").string());
    INFO("fizzy " << args << "\nstderr: " << fizzy::test::slurp(s.path("stderr")));
    const auto r = s.fizzy(args);
    INFO("stderr now: " << r.err);
    CHECK(r.status == row.status);
    CHECK(fizzy::test::count_lines(r.err) == 1);
    CHECK(r.err.find(row.phrase) != std::string::npos);
    CHECK(r.err.find("json.exception") == std::string::npos);
    CHECK(r.err.find("filesystem error") == std::string::npos);
    CHECK(leftovers(s, fixtures).empty());
  }
}

TEST_CASE("reliability: --output onto a symlink writes through it and keeps the link", "[cli][reliability]") {
  CliScratch s("reliability_link");
  s.write("case.json", kCase);
  s.write("target.csv", "old\n");
  fs::create_symlink("target.csv", s.path("link.csv"));
  const auto r = s.fizzy("simulate --case '" + s.path("case.json").string() + "' --output '" +
                         s.path("link.csv").string() + "'");
  REQUIRE(r.status == 0);
  CHECK(fs::is_symlink(fs::symlink_status(s.path("link.csv"))));
  CHECK(fizzy::test::slurp(s.path("target.csv")).rfind("t,x,y,", 0) == 0);
  CHECK(!fs::exists(s.path("target.csv.tmp")));
}

TEST_CASE("reliability: train --out into another run's folder refuses and keeps its checkpoint",
          "[cli][reliability]") {
  CliScratch s("reliability_train_out");
  fs::create_directories(s.path("run"));
  s.write("run/checkpoint.json", "{\"kept\": true}\n");
  const auto r = s.fizzy("train --algorithm ppo --env pendulum --steps 1000 --out '" + s.path("run").string() + "'");
  CHECK(r.status == 2);
  CHECK(fizzy::test::count_lines(r.err) == 1);
  CHECK(r.err.find("already holds a run") != std::string::npos);
  CHECK(fizzy::test::slurp(s.path("run/checkpoint.json")) == "{\"kept\": true}\n");
}

TEST_CASE("reliability: a diverging RK4 run is an error, not a CSV of NaN", "[cli][reliability]") {
  CliScratch s("reliability_nan");
  std::string c = kCase;
  c.replace(c.find("\"angular_velocity\": [0, 0, 0]"), 29, "\"angular_velocity\": [1e6, 1e6, 1e6]");
  s.write("fast.json", c);
  // The rolling model's RK4 (the hybrid one bounds its step by the rotation rate and follows
  // even 1e6 rad/s: docs/dynamics.md §12.2 "The ideal torque source").
  const auto r = s.fizzy("simulate --case '" + s.path("fast.json").string() + "' --method rk4 --contact rolling --output '" +
                         s.path("out.csv").string() + "'");
  CHECK(r.status == 1);
  CHECK(r.err.find("non-finite") != std::string::npos);
  CHECK(!fs::exists(s.path("out.csv")));
  CHECK(!fs::exists(s.path("out.csv.tmp")));
}

TEST_CASE("reliability: training that diverges is an error, not a NaN policy", "[cli][reliability]") {
  // The original body with an ideal torque source (no no_load_speed): PPO's exploration at
  // full torque spins the block without bound and the rolling model's RK4 blows up within the
  // first rollout (the hybrid RK4 follows it: docs/dynamics.md §12.2 "The ideal torque source").
  CliScratch s("reliability_train_nan");
  s.write("ideal.json", R"({"R": 0.1, "m_s": 0.15, "m_a": 0.027, "m_b": 0.15, "a": 0.0136,
                            "r": 0.0316, "b": 0.0248, "tau_max": 0.2})");
  const auto r = s.fizzy("train --algorithm ppo --env fizzy --design '" + s.path("ideal.json").string() +
                         "' --steps 4096 --contact rolling --no-plot --out '" + s.path("run").string() + "'");
  CHECK(r.status == 1);
  CHECK(fizzy::test::count_lines(r.err) == 1);
  CHECK(r.err.find("diverged") != std::string::npos);
  CHECK(r.err.find("no_load_speed") != std::string::npos);
  CHECK(!fs::exists(s.path("run/policy.json")));
  CHECK(!fs::exists(s.path("run/checkpoint.json")));
}

TEST_CASE("reliability: simulate streams its rows (memory does not grow with the row count)", "[cli][reliability]") {
  // 150,000 rows: held in memory they took ~160 bytes each (24 MB) before the file was
  // written; streamed, the process stays at its baseline (~10 MB on this machine). The
  // child's peak resident set comes from wait4, so no other process's usage counts.
  CliScratch s("reliability_stream");
  std::string c = kCase;
  c.replace(c.find("\"duration\": 0.05"), 16, "\"duration\": 1500");
  s.write("long.json", c);
  const std::string out = s.path("long.csv").string(), cs = s.path("long.json").string();
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 2);
    ::execl(FIZZY_EXE, FIZZY_EXE, "simulate", "--case", cs.c_str(), "--method", "rk4", "--step", "0.01",
            "--output", out.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  struct rusage usage = {};
  REQUIRE(::wait4(pid, &status, 0, &usage) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(fizzy::test::count_lines(fizzy::test::slurp(s.path("long.csv"))) == 150002);  // header + t = 0..1500
  const double peak_mb = usage.ru_maxrss / 1024.0;  // ru_maxrss is in KiB on Linux
  INFO("peak resident set " << peak_mb << " MB");
  CHECK(peak_mb < 20.0);
}

TEST_CASE("reliability: the disk failing mid-write is one line, exit 1, no partial file", "[cli][reliability]") {
  // A file-size limit (ulimit -f, SIGXFSZ ignored) makes write(2) fail with EFBIG partway,
  // the same path a full disk (ENOSPC) or EIO takes, without mounting a small file system.
  CliScratch s("reliability_disk");
  std::string c = kCase;
  c.replace(c.find("\"duration\": 0.05"), 16, "\"duration\": 20");
  s.write("case.json", c);
  const std::string out = s.path("out.csv").string();
  const std::string cmd = "trap '' XFSZ; ulimit -f 8; exec '" + std::string(FIZZY_EXE) + "' simulate --case '" +
                          s.path("case.json").string() + "' --output '" + out + "' 2>'" +
                          s.path("stderr").string() + "'";
  const int raw = std::system(("bash -c \"" + cmd + "\"").c_str());
  REQUIRE(WIFEXITED(raw));
  CHECK(WEXITSTATUS(raw) == 1);
  const std::string err = fizzy::test::slurp(s.path("stderr"));
  CHECK(fizzy::test::count_lines(err) == 1);
  CHECK(err.find("cannot write '" + out + "'") != std::string::npos);
  CHECK(err.find("File too large") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  CHECK_FALSE(fs::exists(out + ".tmp"));
}

TEST_CASE("reliability: a 1e5-entry torque profile costs n log n, not n^2", "[cli][reliability]") {
  // Not a timing test: the run must simply finish inside ctest's default timeout, which
  // the quadratic scan (1e5 x 1e5 / 2 comparisons per output row... ) did not for 1e6.
  CliScratch s("reliability_profile");
  std::string c = kCase;
  std::string prof = "[";
  for (int i = 0; i < 100000; ++i) prof += (i ? ",[" : "[") + std::to_string(i * 1e-6) + ",0.1]";
  prof += "]";
  c.replace(c.find("[[0, 0.1]]"), 10, prof);
  s.write("prof.json", c);
  const auto r = s.fizzy("simulate --case '" + s.path("prof.json").string() + "' --method rk4 --output '" +
                         s.path("out.csv").string() + "'");
  CHECK(r.status == 0);
  CHECK(fizzy::test::count_lines(fizzy::test::slurp(s.path("out.csv"))) == 7);
}
