#pragma once
// Checks shared by every options struct and flag: finite range checks (a plain
// `x < lo || x > hi` lets NaN through, since every comparison with NaN is false) and size
// checks against what this machine can hold (so a huge count is refused up front with the
// limit named, instead of ending in std::bad_alloc half-way through a run).
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "common/error.hpp"

namespace fizzy {

// x is a finite number in [lo, hi].
inline bool finite_in(double x, double lo, double hi) {
  return std::isfinite(x) && x >= lo && x <= hi;
}

// x is a finite number in (lo, hi].
inline bool finite_in_open_closed(double x, double lo, double hi) {
  return std::isfinite(x) && x > lo && x <= hi;
}

// Physical memory of this machine in bytes (sysconf; 0 if unknown).
inline double physical_memory_bytes() {
  const long pages = ::sysconf(_SC_PHYS_PAGES);
  const long page = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return 0.0;
  return static_cast<double>(pages) * static_cast<double>(page);
}

// Throws an InputError naming `what` when `bytes` (an estimate of what a setting will
// allocate) exceeds half of this machine's memory: the other half is left to the OS and to
// the other processes (the machine is shared).
// The message for a setting that does not fit ("" when it does), for IsValid-style checks.
inline std::string memory_shortfall(const std::string& what, double bytes) {
  const double limit = 0.5 * physical_memory_bytes();
  if (limit > 0 && !(bytes <= limit)) {
    const auto gib = [](double b) { return std::to_string(static_cast<long long>(std::ceil(b / (1 << 30)))); };
    return what + " needs about " + gib(bytes) + " GiB, more than the " + gib(limit) +
           " GiB (half of this machine's memory) a run may take";
  }
  return "";
}

inline void check_fits_in_memory(const std::string& what, double bytes) {
  if (const std::string m = memory_shortfall(what, bytes); !m.empty()) throw InputError(m);
}

}  // namespace fizzy
