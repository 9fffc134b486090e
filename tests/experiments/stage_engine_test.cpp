// The stage engine through /bin/sh stages: cache, dependants, resume, corrupted records,
// finished checkpoints, the folder lock and children dying with their parent.
#include "experiments/stage_engine.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "common/folder_lock.hpp"
#include "tests/scratch.hpp"

namespace fs = std::filesystem;
using fizzy::experiments::EngineOptions;
using fizzy::experiments::Stage;
using fizzy::experiments::StageEngine;

namespace {

struct Scratch : fizzy::test::ScratchDir {
  Scratch() : ScratchDir("engine") {}
};
using fizzy::test::slurp;

// Stage "a" prints {"a": A}; "b" reads a's result and prints it with B; "c" is independent.
// Every run of a stage appends its name to runs.log, so the test sees what ran.
struct ThreeStages {
  explicit ThreeStages(fs::path r) : root(std::move(r)) {}
  fs::path root;
  int a = 1, b = 2, c = 3;
  std::ostringstream log;

  StageEngine engine() {
    log.str("");
    StageEngine e(EngineOptions{root, "/bin/sh", "test-1", "test", &log});
    const std::string runs = (root / "runs.log").string();
    Stage sa;
    sa.name = "a";
    sa.args = {"-c", "echo a >> '" + runs + "'; echo '{\"a\": " + std::to_string(a) + "}'"};
    sa.json_stdout = true;
    e.add(sa);
    Stage sb;
    sb.name = "b";
    sb.args = {"-c", "echo b >> '" + runs + "'; printf '{\"from_a\": %s, \"b\": " + std::to_string(b) +
                         "}' \"$(cat {stages}/a/result.json)\""};
    sb.deps = {"a"};
    sb.json_stdout = true;
    e.add(sb);
    Stage sc;
    sc.name = "c";
    sc.args = {"-c", "echo c >> '" + runs + "'; echo " + std::to_string(c) + " > {dir}/value.txt"};
    sc.outputs = {"value.txt"};
    e.add(sc);
    return e;
  }
  std::string runs() const { return slurp(root / "runs.log"); }
  void clear_runs() const { fs::remove(root / "runs.log"); }
};

}  // namespace

TEST_CASE("stage engine: second run is cached; a changed setting reruns only dependants", "[experiments]") {
  Scratch s;
  ThreeStages p(s.dir);
  {
    StageEngine e = p.engine();
    e.run();
    CHECK(p.runs() == "a\nb\nc\n");
    CHECK(e.result("b")["from_a"]["a"] == 1);
    CHECK(e.outcome("a") == "ran");
  }
  p.clear_runs();
  {
    StageEngine e = p.engine();
    e.run();
    CHECK_FALSE(fs::exists(s.dir / "runs.log"));
    CHECK(e.outcome("a") == "cached");
    CHECK(p.log.str().find("a cached") != std::string::npos);
  }
  // a's setting changes: a and its dependant b rerun, c does not.
  p.a = 10;
  {
    StageEngine e = p.engine();
    e.run();
    CHECK(p.runs() == "a\nb\n");
    CHECK(e.result("b")["from_a"]["a"] == 10);
    CHECK(e.outcome("c") == "cached");
  }
  p.clear_runs();
  // b's setting changes: only b reruns.
  p.b = 20;
  {
    StageEngine e = p.engine();
    e.run();
    CHECK(p.runs() == "b\n");
  }
}

TEST_CASE("stage engine: corrupted or truncated records and outputs are rerun, never trusted", "[experiments]") {
  Scratch s;
  ThreeStages p(s.dir);
  p.engine().run();
  const fs::path rec = s.dir / "stages" / "a" / "stage.json";
  const std::string good = slurp(rec);
  struct Damage {
    const char* what;
    std::function<void()> apply;
  };
  const std::vector<Damage> damages = {
      {"truncated record", [&] { std::ofstream(rec) << good.substr(0, good.size() / 2); }},
      {"empty record", [&] { std::ofstream(rec) << ""; }},
      {"record of another format", [&] { std::ofstream(rec) << "{\"key\": \"x\", \"complete\": true}"; }},
      {"wrong type", [&] {
         std::string t = good;
         t.replace(t.find("\"complete\": true"), 16, "\"complete\": \"yes\"");
         std::ofstream(rec) << t;
       }},
      {"truncated result", [&] { std::ofstream(s.dir / "stages" / "a" / "result.json") << "{\"a\""; }},
      {"edited result", [&] { std::ofstream(s.dir / "stages" / "a" / "result.json") << "{\"a\": 2}\n"; }},
      {"missing result", [&] { fs::remove(s.dir / "stages" / "a" / "result.json"); }},
  };
  for (const auto& d : damages) {
    INFO(d.what);
    p.engine().run();  // repair the previous damage
    p.clear_runs();
    d.apply();
    StageEngine e = p.engine();
    e.run();
    CHECK(e.outcome("a") == "ran");
    CHECK(e.result("a")["a"] == 1);
    // b depends on a's key, which did not change: b's cached result stays valid.
    CHECK(e.outcome("b") == "cached");
    CHECK(p.runs() == "a\n");
  }
  // A damaged output declared by a non-JSON stage is detected the same way.
  p.clear_runs();
  std::ofstream(s.dir / "stages" / "c" / "value.txt") << "4\n";
  StageEngine e = p.engine();
  e.run();
  CHECK(e.outcome("c") == "ran");
  CHECK(slurp(s.dir / "stages" / "c" / "value.txt") == "3\n");
}

TEST_CASE("stage engine: a killed resumable stage resumes; a finished one is recorded done", "[experiments]") {
  Scratch s;
  const fs::path root = s.dir;
  // A "trainer" that counts to 3, checkpointing each step, and fails (as if killed) after
  // step 2 on its first session when told so. Resumed with --resume DIR, it continues.
  auto engine = [&](std::ostringstream& log) {
    StageEngine e(EngineOptions{root, "/bin/sh", "t", "test", &log});
    Stage st;
    st.name = "train";
    const std::string script =
        "d={dir}; n=0; if [ \"$1\" = --resume ]; then n=$(cat $d/checkpoint.json); echo resumed >> $d/../../sessions; fi;"
        " while [ $n -lt 3 ]; do n=$((n+1)); echo $n > $d/checkpoint.json;"
        " if [ -e $d/../../kill_at_$n ]; then rm $d/../../kill_at_$n; exit 9; fi; done;"
        " echo done > $d/out.txt";
    st.args = {"-c", script, "sh"};
    st.resumable = true;
    st.outputs = {"out.txt"};
    st.finished = [](const fs::path& d) {
      std::ifstream in(d / "checkpoint.json");
      int n = 0;
      in >> n;
      if (n < 3) return false;
      std::ofstream(d / "out.txt") << "done\n";  // the probe completes the output
      return true;
    };
    e.add(st);
    return e;
  };
  std::ofstream(root / "kill_at_2");
  std::ostringstream log1;
  CHECK_THROWS_WITH(engine(log1).run(), Catch::Contains("stage 'train' failed (exit 9)"));
  CHECK(slurp(root / "stages/train/checkpoint.json") == "2\n");
  std::ostringstream log2;
  StageEngine e2 = engine(log2);
  e2.run();
  CHECK(e2.outcome("train") == "resumed");
  CHECK(log2.str().find("train resuming") != std::string::npos);
  CHECK(slurp(root / "sessions") == "resumed\n");
  CHECK(slurp(root / "stages/train/out.txt") == "done\n");

  // Killed after the last checkpoint, before the record says complete: the finished probe
  // completes the stage without rerunning it (a rerun would have nothing left to do).
  fs::remove_all(root / "stages");
  fs::remove(root / "sessions");
  std::ofstream(root / "kill_at_3");
  std::ostringstream log3;
  CHECK_THROWS(engine(log3).run());
  std::ostringstream log4;
  StageEngine e4 = engine(log4);
  e4.run();
  CHECK(e4.outcome("train") == "completed");
  CHECK_FALSE(fs::exists(root / "sessions"));
  std::ostringstream log5;
  StageEngine e5 = engine(log5);
  e5.run();
  CHECK(e5.outcome("train") == "cached");
}

TEST_CASE("stage engine: a resumable stage may name its own resume marker", "[experiments]") {
  // The proxy-fidelity study keeps study.json, not checkpoint.json: with resume_marker set,
  // a killed study stage is rerun with --resume DIR and keeps its folder (its design cache).
  Scratch s;
  const fs::path root = s.dir;
  auto engine = [&](std::ostringstream& log) {
    StageEngine e(EngineOptions{root, "/bin/sh", "t", "test", &log});
    Stage st;
    st.name = "study";
    st.args = {"-c",
               "d={dir}; if [ \"$1\" = --resume ]; then echo resumed >> $d/../../sessions; fi;"
               " [ -e $d/study.json ] || echo '{}' > $d/study.json; echo record >> $d/designs;"
               " if [ -e $d/../../kill ]; then rm $d/../../kill; exit 9; fi; echo done > $d/out.txt",
               "sh"};
    st.resumable = true;
    st.resume_marker = "study.json";
    st.outputs = {"out.txt"};
    e.add(st);
    return e;
  };
  std::ofstream(root / "kill");
  std::ostringstream log1, log2;
  CHECK_THROWS(engine(log1).run());
  StageEngine e2 = engine(log2);
  e2.run();
  CHECK(e2.outcome("study") == "resumed");
  CHECK(slurp(root / "sessions") == "resumed\n");
  CHECK(slurp(root / "stages/study/designs") == "record\nrecord\n");  // the first session's record kept
}

TEST_CASE("stage engine: a second engine on the same folder is refused", "[experiments]") {
  Scratch s;
  ThreeStages p(s.dir);
  {
    const fizzy::FolderLock held(s.dir, "--out");
    StageEngine e = p.engine();
    CHECK_THROWS_AS(e.run(), fizzy::InputError);
    CHECK_THROWS_WITH(e.run(), Catch::Contains("in use by another fizzy process"));
    CHECK_FALSE(fs::exists(s.dir / "runs.log"));
  }
  // A writer left in one stage's folder (an orphan of an earlier engine) blocks that stage.
  fs::create_directories(s.dir / "stages");
  const fizzy::FolderLock stage_held(s.dir / "stages", "stage", "b.lock");
  StageEngine e2 = p.engine();
  CHECK_THROWS_WITH(e2.run(), Catch::Contains("in use by another fizzy process"));
  CHECK(p.runs() == "a\n");
}

TEST_CASE("stage engine: a stage's child dies with the engine", "[experiments]") {
  Scratch s;
  const fs::path pidfile = s.dir / "child.pid";
  const pid_t engine_pid = ::fork();
  REQUIRE(engine_pid >= 0);
  if (engine_pid == 0) {
    // The engine process: its one stage runs a long sleep and records the child's pid.
    try {
      std::ostringstream log;
      StageEngine e(EngineOptions{s.dir, "/bin/sh", "t", "test", &log});
      Stage st;
      st.name = "long";
      st.args = {"-c", "echo $$ > '" + pidfile.string() + "'; exec sleep 60"};
      e.add(st);
      e.run();
    } catch (...) {
    }
    ::_exit(0);
  }
  pid_t child = 0;
  for (int i = 0; i < 500 && child == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::ifstream in(pidfile);
    in >> child;
  }
  REQUIRE(child > 0);
  CHECK(::kill(child, 0) == 0);  // running
  ::kill(engine_pid, SIGKILL);
  ::waitpid(engine_pid, nullptr, 0);
  bool gone = false;
  for (int i = 0; i < 500 && !gone; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    // The orphan is reparented and reaped by init (or a subreaper); kill(0) then fails.
    gone = ::kill(child, 0) != 0;
    if (!gone) {
      // A zombie still answers kill(0); look at its state.
      std::ifstream stat("/proc/" + std::to_string(child) + "/stat");
      std::string pid_s, comm, state;
      stat >> pid_s >> comm >> state;
      gone = state == "Z" || state.empty();
    }
  }
  CHECK(gone);
  // The stage folder is free again: the lock went with the processes.
  std::ostringstream log;
  StageEngine e(EngineOptions{s.dir, "/bin/sh", "t", "test", &log});
  Stage st;
  st.name = "long";
  st.args = {"-c", "true"};
  e.add(st);
  CHECK_NOTHROW(e.run());
}

TEST_CASE("stage engine: bad pipelines are refused when built", "[experiments]") {
  Scratch s;
  StageEngine e(EngineOptions{s.dir, "/bin/sh", "t", "test", nullptr});
  Stage a;
  a.name = "a";
  e.add(a);
  CHECK_THROWS_AS(e.add(a), std::invalid_argument);
  Stage b;
  b.name = "b";
  b.deps = {"zzz"};
  CHECK_THROWS_AS(e.add(b), std::invalid_argument);
  Stage bad;
  bad.name = "../x";
  CHECK_THROWS_AS(e.add(bad), std::invalid_argument);
}

TEST_CASE("stage engine: in-process stages are cached like child stages", "[experiments]") {
  Scratch s;
  int calls = 0;
  auto engine = [&](int setting) {
    StageEngine e(EngineOptions{s.dir, "", "t", "test", nullptr});
    Stage st;
    st.name = "fn";
    st.args = {"setting=" + std::to_string(setting)};
    st.outputs = {"result.json"};
    st.run = [&calls, setting](const fs::path& d, bool) {
      ++calls;
      std::ofstream(d / "result.json") << "{\"v\": " << setting << "}\n";
    };
    e.add(st);
    return e;
  };
  engine(1).run();
  engine(1).run();
  CHECK(calls == 1);
  StageEngine e = engine(2);
  e.run();
  CHECK(calls == 2);
  CHECK(e.result("fn")["v"] == 2);
}
