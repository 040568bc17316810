// How sure a predicted cost is: a Monte Carlo interval that propagates the
// uncertainty of the estimated module statistics into a plan's expected cost
// (docs/uncertainty.md). Each draw takes every estimated module's success
// probability from its Beta posterior and its mean cost from the sampling
// distribution of a mean, evaluates the plan on the drawn task, and the
// interval is the central quantiles of the draws. Modules without evidence
// keep the task file's values.
//
// The model of one draw, per module with evidence (n runs, f failures, mean
// cost c, sample SD sd):
// - p ~ Beta(n - f + 1, f + 1): the posterior of a binomial success
//   probability under the uniform prior Beta(1, 1);
// - cost ~ Normal(c, sd / sqrt(n)) truncated at 0 (a duration is never
//   negative), the sampling distribution of a mean by the central limit
//   theorem. With n = 1 the SD is undefined and the cost is held at c (the
//   interval then shows only the uncertainty of p; CostInterval::fixed_cost
//   counts such modules).
//
// With node evidence (estimate_nodes: a module's success at one task graph
// node, written into the task as explicit edge p by write_estimates_into),
// each draw also takes each node estimate's p from its Beta(n - f + 1, f + 1)
// posterior and scales that node's explicit edge probabilities for that mode
// by drawn / point (point = 1 - f/n; at a point of 0 the drawn p is split
// equally over the group's edges). At a node without evidence for a mode, the
// explicit edges that carry the module's point p (write_estimates_into writes
// it there) follow the module's draw the same way. Only groups whose edges sum
// to that point are drawn: any other explicit p is the task author's
// transition model and stays. The evaluator takes an explicit edge p instead
// of the module's p (docs/task-files.md §5), so otherwise such edges would not
// vary at all.
#pragma once

#include <cstdint>
#include <vector>

#include "planner/session_stats.hpp"
#include "planner/task.hpp"

namespace vap::planner {

struct UncertaintyOptions {
  int samples = 2000;      // Monte Carlo draws (>= 100)
  std::uint64_t seed = 1;  // the same seed gives the same interval
  double level = 0.95;     // central coverage of the interval, (0, 1)
};

struct CostInterval {
  double point = 0.0;  // the plan's expected cost with the point estimates
  double low = 0.0;    // central interval of the draws' expected costs
  double high = 0.0;
  int samples = 0;     // draws made
  int infeasible = 0;  // draws whose plan could not reach the goal (cost infinite)
  // Share of the draws in which this plan was the cheapest feasible one of
  // the plans evaluated together (predicted_cost_intervals; ties go to the
  // plan given first). For a plan evaluated alone: its share of feasible draws.
  double p_best = 1.0;
  int fixed_cost = 0;  // modules with evidence of n = 1, whose cost is not varied
};

// Throws std::invalid_argument for bad options, a plan that does not fit the
// task, or evidence that names a subtask or mode the task does not have (or a
// module twice, or impossible counts); node evidence likewise, and when it
// names a node the task lacks or one that runs another subtask. Empty node
// evidence gives exactly the interval without it.
CostInterval predicted_cost_interval(const Task& task, const Plan& plan, const std::vector<ModuleEstimate>& evidence,
                                     const UncertaintyOptions& options = {},
                                     const std::vector<NodeEstimate>& node_evidence = {});

// The intervals of several plans from the same draws (common random numbers,
// so their differences are not blurred by independent sampling noise), with
// each plan's p_best. Element i belongs to plans[i].
std::vector<CostInterval> predicted_cost_intervals(const Task& task, const std::vector<Plan>& plans,
                                                   const std::vector<ModuleEstimate>& evidence,
                                                   const UncertaintyOptions& options = {},
                                                   const std::vector<NodeEstimate>& node_evidence = {});

}  // namespace vap::planner
