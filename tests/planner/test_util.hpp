// Small helpers shared by the planner tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "planner/task.hpp"
#include "planner/task_loader.hpp"

namespace vap::planner::testing {

inline Task parse(const std::string& yaml) { return parse_task(yaml, "test.yaml"); }

// The plan running the named switchable subtasks autonomously, all others manually.
inline Plan plan_of(const Task& task, const std::vector<std::string>& autonomous) {
  std::vector<int> indices;
  for (const std::string& id : autonomous) {
    const int s = task.subtask_index(id);
    if (s < 0) throw std::invalid_argument("no subtask " + id);
    indices.push_back(s);
  }
  return plan_with_autonomous(task, indices);
}

// Plan number `mask` of the 2^K: bit b set runs switchable subtask b (file order) autonomously.
inline Plan plan_of_mask(const Task& task, std::uint64_t mask) {
  const std::vector<int> switchable = task.switchable();
  std::vector<int> autonomous;
  for (std::size_t b = 0; b < switchable.size(); ++b) {
    if (mask >> b & 1u) autonomous.push_back(switchable[b]);
  }
  return plan_with_autonomous(task, autonomous);
}

inline Plan random_plan(const Task& task, std::mt19937_64& rng) {
  return plan_of_mask(task, rng() & ((std::uint64_t{1} << task.switchable().size()) - 1));
}

inline Plan flipped(Plan plan, int subtask) {
  plan[subtask] = plan[subtask] == Mode::Autonomous ? Mode::Manual : Mode::Autonomous;
  return plan;
}

// Below this, a difference is rounding noise around an exact 0 (a linear
// solve over a loop cannot promise exact zeros, so relative error is moot).
constexpr double kZeroNoise = 1e-13;

// a and b agree to `tolerance` relative (or within kZeroNoise), or are both +inf.
inline ::testing::AssertionResult near_relative(double a, double b, double tolerance) {
  if (a == b) return ::testing::AssertionSuccess();
  const double d = std::fabs(a - b);
  if (std::isfinite(d) && (d <= tolerance * std::max(std::fabs(a), std::fabs(b)) || d <= kZeroNoise)) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << a << " and " << b << " differ by more than " << tolerance << " relative";
}

// a <= b within `tolerance` relative (+inf only below +inf).
inline ::testing::AssertionResult at_most(double a, double b, double tolerance) {
  if (a <= b || near_relative(a, b, tolerance)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " is above " << b;
}

}  // namespace vap::planner::testing
