#pragma once
// One way to write a number into a CSV cell, for every CSV the toolkit writes
// (progress.csv of `fizzy train`, the co-design and calibration CSVs): printf's %.10g, i.e.
// ten significant digits, the shortest of fixed and exponent form, no trailing zeros
// ("0.25", "1e-07", "123456.789"). Ten digits are the files' historical precision: plots and
// tables read them, and the JSON records beside them keep the exact doubles. A value that
// is not finite is an empty cell (a column that has no value in this row, e.g. an
// evaluation that did not run; pandas and numpy's genfromtxt read it as NaN).
#include <cmath>
#include <cstdio>
#include <string>

namespace fizzy {

inline std::string csv_number(double x) {
  if (!std::isfinite(x)) return "";
  char b[32];  // %.10g needs at most 17 characters ("-1.234567891e-308")
  std::snprintf(b, sizeof b, "%.10g", x);
  return b;
}

}  // namespace fizzy
