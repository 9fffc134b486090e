#include "experiments/stage_engine.hpp"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <optional>
#include <stdexcept>

#include "common/checkpoint.hpp"
#include "common/error.hpp"
#include "common/folder_lock.hpp"
#include "common/io.hpp"
#include "experiments/process.hpp"

namespace fizzy::experiments {

namespace fs = std::filesystem;
using nlohmann::json;

std::string fnv1a_hex(const std::string& text) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) h = (h ^ c) * 0x100000001b3ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {

// A stage's record, read back. std::nullopt when missing, unreadable or malformed: the stage
// is then treated as never run (its folder is cleared), never trusted.
struct Record {
  std::string key;
  bool complete = false;
  double seconds = 0.0;
  std::map<std::string, std::string> hashes;  // output file -> fnv1a_hex of its content
};

std::optional<Record> read_record(const fs::path& file, std::ostream& log, const std::string& prefix) {
  if (!fs::exists(file)) return std::nullopt;
  try {
    const json j = checkpoint::read_checkpoint(
        file, {StageEngine::kRecordFormat, StageEngine::kRecordVersion}, {"key", "complete"}, "stage record");
    Record r;
    r.key = j.at("key").get<std::string>();
    r.complete = j.at("complete").get<bool>();
    if (r.complete) {
      r.seconds = j.at("seconds").get<double>();
      for (const auto& [name, h] : j.at("outputs").items()) r.hashes[name] = h.get<std::string>();
    }
    return r;
  } catch (const std::exception& e) {
    log << prefix << ":        unreadable stage record, rerunning the stage (" << e.what() << ")\n";
    return std::nullopt;
  }
}

std::vector<std::string> output_files(const Stage& s) {
  std::vector<std::string> files = s.outputs;
  if (s.json_stdout && std::find(files.begin(), files.end(), "result.json") == files.end()) {
    files.insert(files.begin(), "result.json");
  }
  return files;
}

// Content hash of one output, or "" when the file is missing.
std::string file_hash(const fs::path& file) {
  if (!fs::is_regular_file(file)) return "";
  return fnv1a_hex(read_text_file(file));
}

bool outputs_intact(const Stage& s, const fs::path& d, const Record& r) {
  for (const auto& name : output_files(s)) {
    const auto it = r.hashes.find(name);
    if (it == r.hashes.end() || file_hash(d / name) != it->second) return false;
  }
  return true;
}

std::string substitute(std::string a, const fs::path& dir, const fs::path& stages) {
  for (std::size_t p; (p = a.find("{dir}")) != std::string::npos;) a.replace(p, 5, dir.string());
  for (std::size_t p; (p = a.find("{stages}")) != std::string::npos;) a.replace(p, 8, stages.string());
  return a;
}

}  // namespace

StageEngine::StageEngine(EngineOptions options) : o_(std::move(options)) {
  if (!o_.log) o_.log = &std::cerr;
}

void StageEngine::add(Stage stage) {
  if (stage.name.empty() || stage.name.find('/') != std::string::npos || stage.name[0] == '.') {
    throw std::invalid_argument("stage name '" + stage.name + "' is not a plain folder name");
  }
  for (const auto& s : stages_) {
    if (s.name == stage.name) throw std::invalid_argument("duplicate stage '" + stage.name + "'");
  }
  for (const auto& dep : stage.deps) {
    bool known = false;
    for (const auto& s : stages_) known = known || s.name == dep;
    if (!known) throw std::invalid_argument("stage '" + stage.name + "' depends on unknown stage '" + dep + "'");
  }
  stages_.push_back(std::move(stage));
}

fs::path StageEngine::dir(const std::string& name) const { return o_.root / "stages" / name; }

json StageEngine::result(const std::string& name) const { return read_json_file(dir(name) / "result.json"); }

double StageEngine::seconds(const std::string& name) const { return seconds_.at(name); }

const std::string& StageEngine::key(const std::string& name) const { return keys_.at(name); }

const std::string& StageEngine::outcome(const std::string& name) const { return outcome_.at(name); }

std::string StageEngine::stage_key(const Stage& s) const {
  // The layout of this text is the cache format: changing it reruns every cached stage.
  std::string text = o_.key_salt + "|";
  for (const auto& a : s.args) text += a + "\x1f";
  if (!s.inputs.empty()) text += "inputs=" + s.inputs + "\x1f";
  for (const auto& dep : s.deps) text += dep + "=" + keys_.at(dep) + ";";
  return fnv1a_hex(text);
}

void StageEngine::run() {
  const fs::path stages_dir = o_.root / "stages";
  std::error_code ec;
  fs::create_directories(stages_dir, ec);
  if (ec) throw InputError("cannot create '" + stages_dir.string() + "': " + ec.message());
  // One engine per root; each stage folder is locked again while it runs (below), so a
  // writer that outlived an earlier engine is detected too.
  const FolderLock root_lock(o_.root, "--out");
  double total_weight = 0.0, done_weight = 0.0;
  for (const auto& s : stages_) total_weight += s.weight;
  const RunClock clock;
  for (std::size_t i = 0; i < stages_.size(); ++i) {
    run_stage(stages_[i], i, &done_weight);
    const double elapsed = clock.session();
    const double left = done_weight > 0 ? elapsed / done_weight * (total_weight - done_weight) : 0.0;
    char line[256];
    std::snprintf(line, sizeof line, "%s:        %s done; elapsed %.0f s, estimated left %.0f s\n",
                  o_.log_prefix.c_str(), stages_[i].name.c_str(), elapsed, left);
    *o_.log << line << std::flush;
  }
}

void StageEngine::run_stage(const Stage& s, std::size_t index, double* done_weight) {
  std::ostream& log = *o_.log;
  const std::string key = stage_key(s);
  keys_[s.name] = key;
  const fs::path d = dir(s.name);
  const fs::path marker = d / "stage.json";
  char head[256];
  std::snprintf(head, sizeof head, "%s: [%zu/%zu] %s ", o_.log_prefix.c_str(), index + 1, stages_.size(),
                s.name.c_str());
  log << head << std::flush;
  // The lock file sits beside the folder, so the folder can be cleared and a child may lock
  // the folder itself.
  const FolderLock lock(o_.root / "stages", "stage '" + s.name + "'", s.name + ".lock");
  std::optional<Record> rec = read_record(marker, log, o_.log_prefix);
  if (!rec && fs::exists(marker)) log << head;  // the warning ended the line
  const bool same_key = rec && rec->key == key;
  if (same_key && rec->complete && outputs_intact(s, d, *rec)) {
    seconds_[s.name] = rec->seconds;
    outcome_[s.name] = "cached";
    char line[64];
    std::snprintf(line, sizeof line, "cached (%.1f s when run)\n", rec->seconds);
    log << line << std::flush;
    *done_weight += s.weight;
    return;
  }
  const auto write_done = [&](double seconds) {
    json hashes = json::object();
    for (const auto& name : output_files(s)) {
      const std::string h = file_hash(d / name);
      if (h.empty()) {
        throw std::runtime_error("stage '" + s.name + "' did not write its output '" + name + "'");
      }
      hashes[name] = h;
    }
    write_json_atomic(marker, {{"format", kRecordFormat}, {"version", kRecordVersion}, {"key", key},
                               {"complete", true}, {"seconds", seconds}, {"args", s.args},
                               {"outputs", hashes}});
  };
  // Killed after its last checkpoint but before the record: the output is complete.
  if (same_key && !rec->complete && s.finished && s.finished(d)) {
    log << "complete in its folder; recording it\n" << std::flush;
    const double seconds = 0.0;  // the killed session's time is unknown
    write_done(seconds);
    seconds_[s.name] = seconds;
    outcome_[s.name] = "completed";
    *done_weight += s.weight;
    return;
  }
  const bool resume = s.resumable && same_key && !rec->complete && fs::exists(d / s.resume_marker);
  if (!resume && fs::exists(d)) fs::remove_all(d);
  fs::create_directories(d);
  write_json_atomic(marker, {{"format", kRecordFormat}, {"version", kRecordVersion}, {"key", key},
                             {"complete", false}, {"args", s.args}});
  log << (resume ? "resuming" : "running") << "\n" << std::flush;
  const RunClock clock;
  execute(s, d, resume);
  const double seconds = clock.session();
  write_done(seconds);
  seconds_[s.name] = seconds;
  outcome_[s.name] = resume ? "resumed" : "ran";
  *done_weight += s.weight;
}

void StageEngine::execute(const Stage& s, const fs::path& d, bool resume) const {
  if (s.run) {
    s.run(d, resume);
    return;
  }
  std::vector<std::string> argv = {o_.exe};
  for (const auto& a : s.args) argv.push_back(substitute(a, d, o_.root / "stages"));
  if (resume) argv.insert(argv.end(), {"--resume", d.string()});
  ProcessOptions po;
  const fs::path part = d / "result.json.part";
  if (s.json_stdout) po.stdout_file = part.string();
  const ProcessResult r = run_process(argv, po);
  if (!r.ok()) {
    throw std::runtime_error("stage '" + s.name + "' failed (" + r.describe() + "): " + display_command(argv));
  }
  if (s.json_stdout) fs::rename(part, d / "result.json");
}

}  // namespace fizzy::experiments
