// VAP (docs/task-files.md §6, thesis alg. 2.1), VAP+ greedy levels (§5, thesis
// alg. 3.1) and the exact optimum over all 2^K plans (thesis §7.3).
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "planner/evaluator.hpp"
#include "planner/task.hpp"

namespace vap::planner {

// Relative tolerance under which two expected costs count as a tie.
constexpr double kTieTolerance = 1e-12;
bool same_cost(double a, double b);

struct LevelPlan {
  int level = 0;
  std::vector<int> autonomous;  // subtask indices, file order
  double expected_cost = kInfeasible;
};

// Switchable subtasks by autonomous success probability, highest first;
// ties: lower autonomous cost, then file order.
std::vector<int> vap_ranking(const Task& task);
// Level k runs the first k of the ranking autonomously, k = 0..K.
std::vector<LevelPlan> vap_levels(const Task& task, const std::vector<int>& ranking, Evaluator& evaluator);

struct VapPlusLevel : LevelPlan {
  int flipped = -1;  // the subtask made autonomous to reach this level; -1 at level 0
};
struct VapPlus {
  std::vector<VapPlusLevel> levels;  // 0..K
  int optimal_level = -1;            // -1 when every level is infeasible
  bool convex = true;
  int convexity_fails_at = -1;       // first level whose second difference is negative
};
// Each level flips the subtask with the least E(S); of those within the tie
// tolerance of the least, the first in file order.
VapPlus vap_plus(const Task& task, Evaluator& evaluator);

struct ExactOptimum {
  std::vector<int> autonomous;
  double expected_cost = kInfeasible;
  std::uint64_t plans_evaluated = 0;
};
// Least E(S) over all plans; ties: more autonomous subtasks, then the
// autonomous set that comes first in file order.
ExactOptimum exact_optimum(const Task& task, Evaluator& evaluator);

struct AnalysisOptions {
  bool exact = true;
  int exact_limit = 22;  // largest K for the exact search
};

struct Analysis {
  std::vector<int> switchable;
  double all_manual = kInfeasible;
  double all_autonomous = kInfeasible;
  std::vector<int> vap_ranking;
  std::vector<LevelPlan> vap_levels;
  VapPlus vap_plus;
  std::optional<ExactOptimum> exact;  // empty when disabled or K is above the limit
  // (greedy optimum - exact) / exact; empty without an exact result or when
  // it is not a finite number.
  std::optional<double> greedy_gap;
};
Analysis analyze(const Task& task, const AnalysisOptions& options);

}  // namespace vap::planner
