#pragma once
// One checkpoint module for every long run (training, design search, pipeline stages).
//
// A checkpoint is one JSON object
//   {"format": NAME, "version": V, "settings": {...}, "wall_seconds": W,
//    "files": {"progress.csv": "...", ...}, ...run-specific state...}
// where
//   format/version  say which run wrote it; anything else is refused on resume;
//   settings        everything that must be the same when the run continues (a resume
//                   that changes one is refused with a readable diff of all of them);
//   wall_seconds    wall time of all earlier sessions, so progress and summaries report
//                   the run's total (RunClock, common/run_clock.hpp);
//   files           the text of the run's companion files (progress CSV, history) as they
//                   were at this checkpoint.
// The checkpoint is the commit point: write_checkpoint writes the companions first and the
// checkpoint last, each atomically (temporary file + rename). A kill before the last rename
// leaves the previous checkpoint, and restore_files() rewrites the companions from it, so a
// companion can never be ahead of, behind, or missing rows of its checkpoint.
#include <filesystem>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/io.hpp"
#include "common/run_clock.hpp"

namespace fizzy::checkpoint {

struct Format {
  std::string name;  // e.g. "fizzy-checkpoint" (training), "fizzy-design-search"
  int version = 1;
};

// Reads `file` and checks that it is a JSON object of `format` holding every key of
// `required`. InputError naming the file otherwise (prefixed by `flag`, e.g. "--resume").
inline nlohmann::json read_checkpoint(const std::filesystem::path& file, const Format& format,
                                      std::initializer_list<const char*> required,
                                      const std::string& flag = "--resume") {
  if (!std::filesystem::exists(file)) {
    throw InputError(flag + ": '" + file.parent_path().string() + "' holds no " + file.filename().string());
  }
  nlohmann::json j;
  try {
    j = read_json_file(file);
  } catch (const InputError& e) {
    throw InputError(flag + ": " + e.what());
  }
  const auto* name = j.is_object() && j.contains("format") ? &j.at("format") : nullptr;
  const auto* version = j.is_object() && j.contains("version") ? &j.at("version") : nullptr;
  if (!name || !name->is_string() || name->get<std::string>() != format.name || !version ||
      !version->is_number_integer() || version->get<long long>() != format.version) {
    throw InputError(flag + ": '" + file.string() + "' is not a " + format.name + " checkpoint (version " +
                     std::to_string(format.version) + ")");
  }
  for (const char* key : required) {
    if (!j.contains(key)) throw InputError(flag + ": checkpoint '" + file.string() + "' lacks '" + key + "'");
  }
  return j;
}

// Differences between the settings a checkpoint was written with and the ones given now,
// one readable entry per top-level field: "seed 4 (checkpoint: 3)". Fields present on one
// side only count as differences. Empty when they match.
inline std::vector<std::string> settings_diff(const nlohmann::json& saved, const nlohmann::json& now) {
  std::vector<std::string> out;
  auto show = [](const nlohmann::json& j, const std::string& key) {
    return j.contains(key) ? j.at(key).dump() : std::string("(missing)");
  };
  for (const auto& [key, value] : now.items()) {
    if (!saved.contains(key) || saved.at(key) != value) {
      out.push_back(key + " " + show(now, key) + " (checkpoint: " + show(saved, key) + ")");
    }
  }
  for (const auto& [key, value] : saved.items()) {
    if (!now.contains(key)) out.push_back(key + " (missing) (checkpoint: " + value.dump() + ")");
  }
  return out;
}

// InputError "--resume: settings differ from the checkpoint: a 2 (checkpoint: 1); b ..."
// unless `now` equals `saved` field for field.
inline void require_same_settings(const nlohmann::json& saved, const nlohmann::json& now,
                                  const std::string& flag = "--resume") {
  const std::vector<std::string> diff = settings_diff(saved, now);
  if (diff.empty()) return;
  std::string text;
  for (const auto& d : diff) text += (text.empty() ? "" : "; ") + d;
  throw InputError(flag + ": settings differ from the checkpoint: " + text);
}

// A companion file of a checkpoint: its name in the run folder and its full text.
using Companion = std::pair<std::string, std::string>;

// Writes the companions, then `checkpoint` (with the companions' text under "files") as
// dir/<file>, each atomically; the checkpoint's rename is the commit point.
inline void write_checkpoint(const std::filesystem::path& dir, nlohmann::json checkpoint,
                             const std::vector<Companion>& companions,
                             const std::string& file = "checkpoint.json") {
  nlohmann::json files = nlohmann::json::object();
  for (const auto& [name, text] : companions) {
    write_text_atomic(dir / name, text);
    files[name] = text;
  }
  checkpoint["files"] = std::move(files);
  write_text_atomic(dir / file, checkpoint.dump() + "\n");
}

// The text of companion `name` as of this checkpoint, or "" when the checkpoint predates
// stored companions (then the caller reads the file itself).
inline std::string companion_text(const nlohmann::json& checkpoint, const std::string& name) {
  if (!checkpoint.contains("files") || !checkpoint.at("files").is_object()) return "";
  const nlohmann::json& files = checkpoint.at("files");
  if (!files.contains(name) || !files.at(name).is_string()) return "";
  return files.at(name).get<std::string>();
}

// Rewrites every companion stored in `checkpoint` into dir (the state of the files at the
// commit point, whatever a kill left behind).
inline void restore_files(const std::filesystem::path& dir, const nlohmann::json& checkpoint) {
  if (!checkpoint.contains("files") || !checkpoint.at("files").is_object()) return;
  for (const auto& [name, text] : checkpoint.at("files").items()) {
    if (!text.is_string()) throw InputError("--resume: checkpoint field 'files." + name + "' must be a string");
    if (std::filesystem::path(name).has_parent_path() || name.empty() || name == "." || name == "..") {
      throw InputError("--resume: checkpoint names a companion file outside its folder: '" + name + "'");
    }
    write_text_atomic(dir / name, text.get<std::string>());
  }
}

}  // namespace fizzy::checkpoint
