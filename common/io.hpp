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

inline std::string read_text_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "': no such file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Parses a JSON file; a syntax error, or a number too large for a double (1e999, the
// only way JSON text can spell a non-finite number), becomes an InputError naming the file.
inline nlohmann::json read_json_file(const std::filesystem::path& path) {
  const std::string text = read_text_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError("'" + path.string() + "' is not valid JSON: " + e.what());
  } catch (const nlohmann::json::out_of_range& e) {
    throw InputError("'" + path.string() + "' holds a non-finite number: " + e.what());
  }
}

}  // namespace fizzy
