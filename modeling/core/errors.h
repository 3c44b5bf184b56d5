#pragma once
/// \file Error types. Bad input that breaks a documented precondition throws one of
/// these; only cli/ catches them and turns them into exit codes.

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace sartor {

/// Input that breaks a documented precondition (a scan with no body in it, a
/// measurement outside any plausible range, a malformed file).
class InvalidInputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A file or database could not be read or written.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A numerical solve failed to produce a usable answer.
class SolverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

[[noreturn]] inline void assert_fail(const char* expr, const char* file, int line,
                                     const std::string& msg) {
  std::fprintf(stderr, "sartor: internal error at %s:%d: %s %s\n", file, line, expr,
               msg.c_str());
  std::abort();
}

}  // namespace sartor

/// Broken internal invariant: report file:line and abort. Not for user input.
#define SARTOR_ASSERT(cond, ...)                                                   \
  do {                                                                             \
    if (!(cond)) ::sartor::assert_fail(#cond, __FILE__, __LINE__, std::string{__VA_ARGS__}); \
  } while (0)
