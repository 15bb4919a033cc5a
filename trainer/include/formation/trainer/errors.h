// The one error kind the CLI turns into "one line on stderr, exit code 2": a bad flag, config
// value or file. The message already names the key or file and the valid range.
#pragma once

#include <stdexcept>
#include <string>

namespace formation::trainer {

struct UsageError : std::runtime_error {
  explicit UsageError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace formation::trainer
