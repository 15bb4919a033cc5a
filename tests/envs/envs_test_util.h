// Helpers shared by the environment's tests.
#pragma once

#include <stdexcept>
#include <string>

namespace formation::envs::testing {

// The message of the std::invalid_argument `f` throws, or "(no error)".
template <class F>
std::string message_of_call(const F& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace formation::envs::testing
