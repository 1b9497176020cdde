// Errors of the ilc tool and the exit statuses they map to.
#pragma once

#include <ilc/types.hpp>
#include <stdexcept>
#include <string>

namespace ilc::app {

/// Bad input from the user (a file, a job key, a command-line value): exit status 2. The
/// message is one line naming the file, the line and column or the key, the bad value and what
/// was expected.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Any other failure (I/O, SQLite, a refused update under --strict, a non-finite result, a
/// store locked for too long): exit status 1.
class Failure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Runs f and rethrows a library argument error (bad data reaching the library) as an input
/// error, its message prefixed with the context ("job.yaml: axis x: ...").
template <class F>
auto library_call(const std::string& context, F&& f) {
  try {
    return f();
  } catch (const ilc::InvalidArgument& e) {
    throw InputError(context + ": " + e.what());
  }
}

inline constexpr int exit_ok = 0;
inline constexpr int exit_failure = 1;
inline constexpr int exit_bad_input = 2;

/// Every error line starts with this; main prints the message through escape_for_message
/// (numbers.hpp), so a byte read from a file never reaches the terminal raw.
inline constexpr const char* error_prefix = "ilc: error: ";

}  // namespace ilc::app
