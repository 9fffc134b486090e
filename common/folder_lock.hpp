#pragma once
// An exclusive advisory lock on a run folder, so that two processes never write the same
// run (two `fizzy reproduce` on one --out, or a rerun while an orphaned trainer still writes).
//
// flock(2) on a lock file (DIR/.lock by default): the kernel drops the lock when the last descriptor closes, i.e. when
// every process holding it has exited, however it died (no stale lock files to clean up).
// The descriptor is deliberately inherited across fork/exec (no O_CLOEXEC): a child started
// for the run (a stage's subprocess) keeps the folder locked for as long as it lives.
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include "common/error.hpp"

namespace fizzy {

class FolderLock {
 public:
  FolderLock() = default;
  // Locks `dir` (which must exist) through dir/<lock_name>, or throws InputError "'DIR' is
  // in use by another fizzy process" naming `what` (e.g. "--out"). A lock file outside the
  // folder (lock_name "../NAME.lock") leaves the folder itself free for a child that locks it.
  FolderLock(const std::filesystem::path& dir, const std::string& what,
             const std::string& lock_name = ".lock") {
    const std::string file = (dir / lock_name).lexically_normal().string();
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT, 0644);
    if (fd_ < 0) {
      throw InputError(what + ": cannot create lock file '" + file + "': " + std::strerror(errno));
    }
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      if (err == EWOULDBLOCK) {
        throw InputError(what + ": '" + dir.string() + "' is in use by another fizzy process");
      }
      throw InputError(what + ": cannot lock '" + file + "': " + std::strerror(err));
    }
  }
  FolderLock(FolderLock&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  FolderLock& operator=(FolderLock&& o) noexcept {
    if (this != &o) {
      release();
      fd_ = o.fd_;
      o.fd_ = -1;
    }
    return *this;
  }
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  ~FolderLock() { release(); }

  bool held() const { return fd_ >= 0; }
  void release() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

}  // namespace fizzy
