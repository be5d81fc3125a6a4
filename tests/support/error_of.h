#pragma once

// The message of the exception of type E that `f` throws, for tests that check what an error says.

#include <exception>
#include <functional>
#include <string>

namespace rgbdhand::test {

/// e.what() when f throws E; "(other exception) ..." for another exception; "(no error)" otherwise.
template <typename E>
std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("(other exception) ") + e.what();
  }
  return "(no error)";
}

}  // namespace rgbdhand::test
