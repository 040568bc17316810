// Seeded generator of valid random tasks, for property tests and benchmarks.
#pragma once

#include <cstdint>
#include <string>

#include "planner/task.hpp"

namespace vap::planner::testing {

struct RandomTaskOptions {
  int subtasks = 6;            // switchable subtasks (plus `fixed_subtasks`)
  int fixed_subtasks = 1;      // subtasks with one module only
  int nodes_per_subtask = 2;   // about how many graph nodes run each subtask
  double goto_probability = 0.3;  // chance that a failure transition has a goto
  bool backward_gotos = true;  // gotos may point back (failure loops); else forward only
  bool conditions = true;      // groups with `when`
  bool explicit_p = true;      // groups with explicit per-mode probabilities
  bool allow_infeasible = true;  // dead ends and zero-probability loops may occur
};

// A valid task (it passes every rule of docs/task-files.md §3), the same for a seed.
Task random_task(std::uint64_t seed, const RandomTaskOptions& options = {});

// The task as vap-task/1 YAML text that parse_task() accepts and that parses
// back to an equivalent task.
std::string to_yaml(const Task& task);

}  // namespace vap::planner::testing
