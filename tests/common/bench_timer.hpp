// Timing helper shared by the benchmark executables (never used in tests:
// timings are printed, not asserted).
#pragma once

#include <chrono>
#include <functional>

namespace vap::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Runs `op` once to warm up (allocations, caches), then repeatedly for at
// least `min_seconds`; returns seconds per call.
inline double seconds_per_call(const std::function<void()>& op, double min_seconds) {
  op();
  long calls = 0;
  const auto t0 = Clock::now();
  double elapsed = 0.0;
  do {
    op();
    ++calls;
    elapsed = seconds_since(t0);
  } while (elapsed < min_seconds);
  return elapsed / static_cast<double>(calls);
}

}  // namespace vap::bench
