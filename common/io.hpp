#pragma once
// Output that never leaves a half-written result and refuses a bad path in one line.
//   * write_file_atomic writes to PATH.tmp in the target's folder, then renames it over the
//     target (atomic on POSIX file systems); on any failure the .tmp is removed.
//   * An output path that is a symlink is written THROUGH: the link is kept and its target
//     replaced atomically (the user named the link as the place for the result; replacing
//     the link by a regular file would silently detach whatever it pointed into).
//   * ensure_output_folder creates an output folder, naming why it cannot.
// Exit status (SPEC §7): a path the user chose that cannot hold the output (missing folder,
// a folder under a file, an existing folder as the file, permission denied, a read-only or
// virtual file system such as /proc) is bad input: InputError, exit 2. A failure of the
// disk itself while writing (ENOSPC, EIO, quota) is a runtime failure: std::runtime_error,
// exit 1. Both name the path and the reason in one line.
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/json_reader.hpp"

namespace fizzy {

namespace io_detail {

// The first existing ancestor of p that is not a folder (a file in the middle of the path).
inline std::filesystem::path file_in_path(const std::filesystem::path& p) {
  namespace fs = std::filesystem;
  fs::path acc;
  for (const auto& part : p) {
    acc /= part;
    std::error_code ec;
    const auto st = fs::status(acc, ec);
    if (ec || !fs::exists(st)) return {};
    if (!fs::is_directory(st)) return acc;
  }
  return {};
}

// One-line reason for errno-style failure `e` on `p`; throws the error of the right kind.
[[noreturn]] inline void fail_path(const std::string& action, const std::filesystem::path& p, int e) {
  const std::string what = "cannot " + action + " '" + p.string() + "': ";
  if (e == ENOSPC || e == EIO || e == EDQUOT || e == ENOMEM) {
    throw std::runtime_error(what + std::strerror(e));
  }
  const std::filesystem::path file = file_in_path(p);
  if (!file.empty() && file != p) throw InputError(what + "'" + file.string() + "' is a file, not a folder");
  if (e == EACCES || e == EPERM) throw InputError(what + "permission denied");
  if (e == EROFS) throw InputError(what + "read-only file system");
  if (e == ENOENT) throw InputError(what + "folder does not exist");
  throw InputError(what + std::strerror(e));
}

}  // namespace io_detail

// Creates `dir` (and its parents) for output; `flag` names it in messages ("--out").
inline void ensure_output_folder(const std::filesystem::path& dir, const std::string& flag = "") {
  namespace fs = std::filesystem;
  const std::string name = flag.empty() ? "" : flag + ": ";
  std::error_code ec;
  if (fs::is_directory(dir, ec)) return;
  if (fs::exists(dir, ec)) throw InputError(name + "cannot create folder '" + dir.string() + "': it is a file");
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    try {
      io_detail::fail_path("create folder", dir, ec ? ec.value() : ENOTDIR);
    } catch (const InputError& e) {
      throw InputError(name + e.what());
    }
  }
}

// Where writing to `path` really goes: the link's target for a symlink (chains followed),
// the path itself otherwise.
inline std::filesystem::path resolve_output_path(const std::filesystem::path& path) {
  namespace fs = std::filesystem;
  fs::path p = path;
  for (int hops = 0; hops < 40; ++hops) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p;
    const fs::path target = fs::read_symlink(p, ec);
    if (ec) return p;
    p = target.is_absolute() ? target : p.parent_path() / target;
  }
  throw InputError("cannot write '" + path.string() + "': too many levels of symbolic links");
}

namespace io_detail {

// Kill points for the reliability tests (docs/reliability.md, "Kills"): with the
// environment variable FIZZY_KILL_AT_WRITE=N this process sends itself SIGKILL at its N-th
// atomic file write (N >= 1) — right after the rename ("N" or "N:after"), or with the
// temporary file written but not yet renamed ("N:before"). A real kill can land anywhere,
// but between two commit points nothing durable happens, so these two places per write
// cover every state a kill can leave on disk. Unset (outside the tests) it costs one
// getenv per file written.
enum class KillPoint { kBeforeRename, kAfterRename };

inline void kill_point(KillPoint at) {
  static std::atomic<long> writes{0};
  const char* spec = std::getenv("FIZZY_KILL_AT_WRITE");
  if (spec == nullptr || *spec == '\0') return;
  char* end = nullptr;
  const long n = std::strtol(spec, &end, 10);
  const bool before = std::strcmp(end, ":before") == 0;
  const long k = at == KillPoint::kBeforeRename ? writes.fetch_add(1) + 1 : writes.load();
  if (k == n && before == (at == KillPoint::kBeforeRename)) std::raise(SIGKILL);
}

}  // namespace io_detail

// Calls `write` on a stream for a temporary file, then renames it over `path` (see above).
// If `write` throws, nothing is left behind and the exception propagates.
inline void write_file_atomic(const std::filesystem::path& path,
                              const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  const fs::path target = resolve_output_path(path);
  std::error_code ec;
  if (fs::is_directory(target, ec)) {
    throw InputError("cannot write '" + path.string() + "': it is a folder");
  }
  // Renaming over a device or a FIFO would replace it by a regular file.
  if (fs::exists(target, ec) && !fs::is_regular_file(target, ec)) {
    throw InputError("cannot write '" + path.string() + "': not a regular file");
  }
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec)) io_detail::fail_path("write", path, fs::exists(parent, ec) ? ENOTDIR : ENOENT);
  const fs::path tmp = target.string() + ".tmp";
  auto remove_tmp = [&] {
    std::error_code ignore;
    fs::remove(tmp, ignore);
  };
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) io_detail::fail_path("write", path, errno);
    write(out);
    out.flush();
    if (!out) {
      const int e = errno;
      throw std::runtime_error("cannot write '" + path.string() + "': " +
                               (e ? std::strerror(e) : "write failed (disk full?)"));
    }
    out.close();
    if (!out) throw std::runtime_error("cannot write '" + path.string() + "': close failed");
  } catch (...) {
    remove_tmp();
    throw;
  }
  io_detail::kill_point(io_detail::KillPoint::kBeforeRename);
  fs::rename(tmp, target, ec);
  if (ec) {
    remove_tmp();
    io_detail::fail_path("write", path, ec.value());
  }
  io_detail::kill_point(io_detail::KillPoint::kAfterRename);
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
