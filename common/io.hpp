#pragma once
// File output that never leaves a half-written result: write to a temporary file in
// the same folder, then rename over the target (atomic on POSIX file systems).
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/json_reader.hpp"

namespace fizzy {

// Calls `write` on a stream for a temporary file, then renames it to `path`.
inline void write_file_atomic(const std::filesystem::path& path,
                              const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path tmp = path.string() + ".tmp";
  if (path.has_parent_path() && !fs::exists(path.parent_path())) {
    throw InputError("cannot write '" + path.string() + "': folder does not exist");
  }
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError("cannot write '" + path.string() + "'");
    write(out);
    out.flush();
    if (!out) throw std::runtime_error("write failed for '" + path.string() + "'");
  }
  fs::rename(tmp, path);
}

inline void write_text_atomic(const std::filesystem::path& path, const std::string& text) {
  write_file_atomic(path, [&](std::ostream& o) { o << text; });
}

inline void write_json_atomic(const std::filesystem::path& path, const nlohmann::json& j) {
  write_text_atomic(path, j.dump(2) + "\n");
}

// Reads a whole text file (at most kJsonMaxBytes; folders and missing files are InputErrors).
inline std::string read_text_file(const std::filesystem::path& path) {
  return read_text_file_bounded(path, kJsonMaxBytes);
}

// read_json_file (the one JSON reader, with its size and depth policy) is in
// common/json_reader.hpp, included above.

}  // namespace fizzy
