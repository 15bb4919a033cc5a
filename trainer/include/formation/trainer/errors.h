// The one error kind the CLI turns into "one line on stderr, exit code 2": a bad flag, config
// value or file. The message already names the key or file and the valid range.
#pragma once

#include <stdexcept>
#include <string>

namespace formation::trainer {

struct UsageError : std::runtime_error {
  explicit UsageError(const std::string& message) : std::runtime_error(message) {}
};

// Another failure (exit code 1) that every rank of an MPI run raised together, before anything
// was written: the CLI prints it once and all ranks leave together, like an agreed UsageError.
struct AgreedFailure : std::runtime_error {
  explicit AgreedFailure(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace formation::trainer
