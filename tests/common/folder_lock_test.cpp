#include "common/folder_lock.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>

#include <catch2/catch.hpp>

namespace fs = std::filesystem;

TEST_CASE("folder lock: one holder at a time, released with its holder", "[common][lock]") {
  const fs::path dir = fs::temp_directory_path() / ("fizzy_lock_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    fizzy::FolderLock a(dir, "--out");
    CHECK(a.held());
    CHECK_THROWS_WITH(fizzy::FolderLock(dir, "--out"),
                      "--out: '" + dir.string() + "' is in use by another fizzy process");
    // Another process is refused too, and the lock outlives a fork only while the child lives.
    const pid_t pid = ::fork();
    if (pid == 0) {
      try {
        fizzy::FolderLock b(dir, "--out");
        ::_exit(0);
      } catch (const fizzy::InputError&) {
        ::_exit(3);
      }
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    CHECK(WEXITSTATUS(status) == 3);
    fizzy::FolderLock moved = std::move(a);
    CHECK_FALSE(a.held());
    CHECK(moved.held());
  }
  CHECK_NOTHROW(fizzy::FolderLock(dir, "--out"));
  // A lock file beside the folder leaves the folder's own lock free.
  const fizzy::FolderLock beside(dir, "stage", "../beside.lock");
  CHECK_NOTHROW(fizzy::FolderLock(dir, "--out"));
  CHECK(fs::exists(dir.parent_path() / "beside.lock"));
  fs::remove(dir.parent_path() / "beside.lock");
  // A folder that does not exist cannot be locked.
  CHECK_THROWS_AS(fizzy::FolderLock(dir / "missing", "--out"), fizzy::InputError);
  fs::remove_all(dir);
}
