#pragma once
// The stage engine: a pipeline of named stages with a cache, resume after a kill, and
// progress with the time left. `fizzy reproduce` is one user; a new study adds its stages
// the same way.
//
// A stage is either one run of an executable (normally `fizzy` itself, so the pipeline runs
// exactly what a user runs by hand) or an in-process function. Its folder is
// ROOT/stages/<name>/. Each stage has a key, a hash of
//   key_salt | its arguments | `inputs` | the keys of the stages it depends on,
// recorded in <name>/stage.json. On the next run a stage whose record has the same key,
// says complete, and whose recorded output files still have the recorded content hashes is
// reused ("cached"); otherwise it runs again. So
//   - a changed setting changes that stage's key and, through `deps`, the keys of every
//     stage downstream, and only those rerun;
//   - a killed stage resumes: a `resumable` stage whose record has the right key and whose
//     folder holds checkpoint.json (or its resume_marker) is rerun with `--resume DIR` (the run continues from its
//     own checkpoint); a stage whose `finished` probe says its output is already complete
//     (killed after its last checkpoint, before the record) is recorded done without running;
//   - a record or output that cannot be read or does not match its hash (truncated,
//     corrupted) is never trusted: the stage reruns from scratch.
// Stage folders are locked (common/folder_lock.hpp) while the engine runs, so a second
// engine on the same root is refused, and a child dies with the engine (process.hpp).
//
// Example:
//   StageEngine e({.root = out, .exe = "/path/to/fizzy", .key_salt = "fizzy-0.1.0"});
//   e.add({.name = "optimize", .args = {"optimize", ..., "--out", "{dir}", "--json"},
//          .resumable = true, .json_stdout = true});
//   e.add({.name = "eval", .args = {"evaluate", "--design", "{stages}/optimize/best_design.json", ...},
//          .deps = {"optimize"}, .json_stdout = true});
//   e.run();
//   nlohmann::json r = e.result("eval");
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fizzy::experiments {

struct Stage {
  std::string name;               // folder name under ROOT/stages/; unique, no '/'
  // Arguments of `exe` (EngineOptions). "{dir}" is replaced by the stage folder, "{stages}"
  // by ROOT/stages. For an in-process stage (run set) they only enter the key.
  std::vector<std::string> args;
  std::vector<std::string> deps;  // earlier stages whose outputs this one reads
  std::string inputs;             // anything else the result depends on (enters the key)
  bool resumable = false;         // rerun with `--resume DIR` when DIR/<resume_marker> exists
  std::string resume_marker = "checkpoint.json";  // the file that makes a folder resumable
  bool json_stdout = false;       // the child's stdout is the stage's result.json
  // Output files (relative to the stage folder) hashed into the record and checked before
  // reuse; result.json is added for json_stdout stages.
  std::vector<std::string> outputs;
  // Optional: true when the folder already holds the complete output of this key (e.g. a
  // training checkpoint at its step budget); the stage is then recorded done without running.
  std::function<bool(const std::filesystem::path& dir)> finished;
  // Optional in-process stage instead of a child: run(dir, resume). It writes its outputs
  // (result.json if it has one) into dir; an exception fails the pipeline.
  std::function<void(const std::filesystem::path& dir, bool resume)> run;
  double weight = 1.0;            // expected seconds (for the time-left estimate)
};

struct EngineOptions {
  std::filesystem::path root;      // run folder; stages live in root/stages/<name>
  std::string exe;                 // executable of the stage commands (a path)
  std::string key_salt;            // enters every key (e.g. the program version)
  std::string log_prefix = "reproduce";  // progress lines: "<prefix>: [i/n] name running"
  std::ostream* log = nullptr;     // progress; nullptr: std::cerr
};

class StageEngine {
 public:
  explicit StageEngine(EngineOptions options);

  // Stages run in the order added; deps must name stages added before. std::invalid_argument
  // for a duplicate name or an unknown dependency.
  void add(Stage stage);

  // Runs or reuses every stage in order. InputError when the root is in use by another
  // engine; std::runtime_error when a stage fails (the message names it and its command).
  void run();

  std::filesystem::path dir(const std::string& name) const;
  // DIR/result.json of a stage (after run()).
  nlohmann::json result(const std::string& name) const;
  // Seconds the stage took when it ran (its recorded time when cached).
  double seconds(const std::string& name) const;
  const std::string& key(const std::string& name) const;
  // "cached", "ran", "resumed" or "completed" (finished probe) in the last run().
  const std::string& outcome(const std::string& name) const;
  const std::vector<Stage>& stages() const { return stages_; }

  // The record of one stage as stored in stage.json (exposed for tests and tools).
  static constexpr const char* kRecordFormat = "fizzy-stage";
  static constexpr int kRecordVersion = 1;

 private:
  std::string stage_key(const Stage& s) const;
  void run_stage(const Stage& s, std::size_t index, double* done_weight);
  void execute(const Stage& s, const std::filesystem::path& d, bool resume) const;

  EngineOptions o_;
  std::vector<Stage> stages_;
  std::map<std::string, std::string> keys_;
  std::map<std::string, double> seconds_;
  std::map<std::string, std::string> outcome_;
};

// FNV-1a 64-bit of `text`, as 16 hex digits: stable cache keys and content checks (not
// for security).
std::string fnv1a_hex(const std::string& text);

}  // namespace fizzy::experiments
