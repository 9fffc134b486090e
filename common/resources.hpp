#pragma once
// Where the toolkit's data files (the matplotlib figure scripts of scripts/) are at run
// time, without compiling a source path into any binary: the build copies scripts/ to
// <build>/share/fizzy/scripts and `cmake --install` to <prefix>/share/fizzy/scripts, so
// the same relative lookup works in the build tree, in an installed prefix, and for the
// Python module, whichever folder they were moved to.
//
// Lookup order (docs/python.md, "Finding the figure scripts"):
//   1. $FIZZY_SCRIPTS_DIR, when set (an override; used as given even if absent);
//   2. share/fizzy/scripts in the folder of the binary holding this code (the `fizzy`
//      executable, the Python module's .so) or in one of its first four parent folders:
//      <build>/apps/fizzy -> <build>/share, <prefix>/bin/fizzy -> <prefix>/share,
//      <build>/python/fizzy/_fizzy*.so -> <build>/share.
//   3. otherwise empty: callers report "script not found" and go on without the figure.
#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace fizzy {

namespace resources_detail {
// Internal linkage: its address lies in whichever binary (executable or shared module)
// this header was compiled into, which is what dladdr must name.
[[maybe_unused]] static void anchor() {}
}  // namespace resources_detail

// The folder of the binary that holds the calling code ("" if the loader cannot say).
inline std::filesystem::path this_binary_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&resources_detail::anchor), &info) == 0 || !info.dli_fname) {
    return {};
  }
  std::error_code ec;
  std::filesystem::path p = std::filesystem::canonical(info.dli_fname, ec);
  if (ec) {
    // dli_fname of the main program may be a bare argv[0]; /proc/self/exe is exact.
    p = std::filesystem::canonical("/proc/self/exe", ec);
    if (ec) return {};
  }
  return p.parent_path();
}

// The scripts folder by the lookup above, or an empty path when none is found.
inline std::filesystem::path scripts_dir() {
  if (const char* env = std::getenv("FIZZY_SCRIPTS_DIR"); env && *env) return env;
  std::filesystem::path dir = this_binary_dir();
  for (int up = 0; up <= 4 && !dir.empty(); ++up) {
    const std::filesystem::path candidate = dir / "share" / "fizzy" / "scripts";
    std::error_code ec;
    if (std::filesystem::is_directory(candidate, ec)) return candidate;
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return {};
}

// scripts_dir()/name; when no folder was found, just `name` (callers test existence and
// then say which file is missing).
inline std::filesystem::path script_path(const std::string& name) {
  const std::filesystem::path dir = scripts_dir();
  return dir.empty() ? std::filesystem::path(name) : dir / name;
}

}  // namespace fizzy
