#pragma once
// User-facing errors. InputError means "bad usage or bad input": the command line
// prints its one-line message and exits with status 2, having written nothing.
#include <stdexcept>
#include <string>

namespace fizzy {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace fizzy
