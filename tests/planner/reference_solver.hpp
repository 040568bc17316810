// An independent solver for docs/task-files.md §4-5, written from the spec and not
// from evaluator.cpp: value iteration on the Task itself, with
// infeasibility decided by graph search. Slow and simple on purpose.
#pragma once

#include <vector>

#include "planner/task.hpp"

namespace vap::planner::testing {

struct ReferenceResult {
  double expected_cost;             // +inf when infeasible
  std::vector<double> node_costs;   // per node, file order
};

ReferenceResult reference_solve(const Task& task, const Plan& plan);

}  // namespace vap::planner::testing
