// What must hold for any task the loader accepts, whatever the input was:
// the graph's indices are in range and analysis gives costs that are >= 0 or
// +inf (infeasible), never NaN. Shared by the mutation test and the fuzz
// target; header-only so the fuzz target needs nothing but vap::planner.
#pragma once

#include <cmath>
#include <sstream>
#include <string>

#include "planner/analysis.hpp"
#include "planner/evaluator.hpp"
#include "planner/task.hpp"

namespace vap::planner::testing {

// Returns an empty string when every invariant holds, else what broke.
inline std::string check_task_invariants(const Task& task, int exact_limit) {
  std::ostringstream broken;
  auto cost_ok = [&](double cost, const char* what) {
    if (std::isnan(cost) || cost < 0.0) broken << what << " is " << cost << "; ";
  };
  const int nodes = static_cast<int>(task.nodes.size());
  const int subtasks = static_cast<int>(task.subtasks.size());
  if (task.start < 0 || task.start >= nodes || task.goal < 0 || task.goal >= nodes || task.start == task.goal) {
    broken << "start/goal out of range; ";
  }
  for (const Subtask& s : task.subtasks) {
    if (!s.modules[0] && !s.modules[1]) broken << "subtask " << s.id << " has no module; ";
    for (const auto& m : s.modules) {
      if (m && !(m->p >= 0.0 && m->p <= 1.0)) broken << "module p " << m->p << "; ";
      if (m && !(m->cost >= 0.0 && std::isfinite(m->cost))) broken << "module cost " << m->cost << "; ";
    }
  }
  for (const Node& n : task.nodes) {
    if (n.subtask < -1 || n.subtask >= subtasks) broken << "node " << n.id << " subtask index; ";
    for (const Group& g : n.groups) {
      if (g.edges.empty()) broken << "empty group at " << n.id << "; ";
      for (const Edge& e : g.edges) {
        if (e.to < 0 || e.to >= nodes) broken << "edge target at " << n.id << "; ";
        for (double p : e.p) {
          if (!(p >= 0.0 && p <= 1.0)) broken << "edge p " << p << "; ";
        }
        if (!(e.share >= 0.0 && e.share <= 1.0)) broken << "edge share " << e.share << "; ";
      }
      for (const Condition& c : g.when) {
        if (c.subtask < 0 || c.subtask >= subtasks) broken << "when subtask index; ";
      }
      for (const FailureTransition& f : g.on_failure) {
        cost_ok(f.cost, "failure cost");
        if (f.goto_node < kNoNode || f.goto_node >= nodes) broken << "goto target at " << n.id << "; ";
      }
    }
  }
  if (!broken.str().empty()) return broken.str();

  AnalysisOptions options;
  options.exact_limit = exact_limit;
  const Analysis a = analyze(task, options);
  cost_ok(a.all_manual, "all-manual cost");
  cost_ok(a.all_autonomous, "all-autonomous cost");
  for (const LevelPlan& l : a.vap_levels) cost_ok(l.expected_cost, "a VAP level's cost");
  for (const VapPlusLevel& l : a.vap_plus.levels) cost_ok(l.expected_cost, "a VAP+ level's cost");
  if (a.vap_plus.levels.size() != a.switchable.size() + 1) broken << "VAP+ has the wrong number of levels; ";
  if (a.exact) {
    cost_ok(a.exact->expected_cost, "the exact optimum");
    // The exact optimum is the least cost over all plans, so at most any level's.
    for (const VapPlusLevel& l : a.vap_plus.levels) {
      if (a.exact->expected_cost > l.expected_cost && !same_cost(a.exact->expected_cost, l.expected_cost)) {
        broken << "exact optimum " << a.exact->expected_cost << " above VAP+ level " << l.level << " ("
               << l.expected_cost << "); ";
      }
    }
  }
  if (a.greedy_gap && (std::isnan(*a.greedy_gap) || *a.greedy_gap < -1e-9)) broken << "greedy gap " << *a.greedy_gap << "; ";

  const Evaluation e = evaluate_plan(task, all_manual_plan(task));
  if (e.node_costs.size() != task.nodes.size() || e.node_groups.size() != task.nodes.size()) {
    broken << "evaluation has the wrong size; ";
    return broken.str();
  }
  for (double c : e.node_costs) cost_ok(c, "a node's cost");
  if (e.node_costs[task.goal] != 0.0) broken << "the goal costs " << e.node_costs[task.goal] << "; ";
  if (e.expected_cost != a.all_manual && !same_cost(e.expected_cost, a.all_manual)) {
    broken << "evaluate_plan (" << e.expected_cost << ") and analyze (" << a.all_manual << ") disagree on all-manual; ";
  }
  return broken.str();
}

}  // namespace vap::planner::testing
