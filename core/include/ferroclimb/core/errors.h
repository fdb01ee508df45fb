#pragma once
// Errors that cross part boundaries. InputError is bad input from a user (a file, a flag, a value):
// the program exits 2 with its message, which names the file and what is wrong. RunError is a run
// that failed on good input (no plan, a fall, a solver that gave up): exit 1.

#include <stdexcept>
#include <string>

namespace ferroclimb {

/// Bad input: a missing, malformed or invalid file, flag or value. The message names the source and
/// the problem.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A run that could not do its job on valid input.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace ferroclimb
