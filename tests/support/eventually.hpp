#pragma once
// Bounded polling for tests that wait for another thread or process.

#include <chrono>
#include <functional>
#include <thread>

namespace wirefit::testing {

/// Poll `condition` every 10 ms for at most `timeout`.
inline bool eventually(std::chrono::milliseconds timeout, const std::function<bool()>& condition) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return condition();
}

}  // namespace wirefit::testing
