// Written from docs/task-files.md §4-5 alone (not from evaluator.cpp).
//
// 1. Feasibility by graph search: a node is feasible when some policy ends the
//    trial (at the goal, or by a failure without `goto`) with probability 1.
//    That is almost-sure reachability: repeatedly drop the nodes that cannot
//    reach an ending with positive probability using only groups that never
//    step to a dropped node. The same search over zero-cost groups alone finds
//    the nodes whose cost is exactly 0.
// 2. Expected costs by Gauss-Seidel value iteration on the other feasible
//    nodes, started above the solution (from twice the cost of a proper
//    policy), so that zero-cost loops that never end converge to the cost of
//    the best policy that does end them, not to 0.
#include "reference_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace vap::planner::testing {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kConverged = 1e-15;           // relative change per sweep
constexpr long kMaxNodeUpdates = 400'000'000;  // gives up (unconverged) after this much work

// One outcome of running a group: with `p` go on at `to`, or end the trial
// when `to` is kNoNode. `cost` is paid on top of the module cost.
struct Outcome {
  double p;
  int to;
  double cost;
};

// A group enabled under the plan, reduced to its outcomes of positive probability.
struct Choice {
  double cost;
  std::vector<Outcome> outcomes;
};

bool enabled(const Group& g, const Plan& plan) {
  for (const Condition& c : g.when) {
    if (plan[c.subtask] != c.mode) return false;
  }
  return true;
}

std::vector<Choice> reference_choices(const Task& task, const Node& node, const Plan& plan) {
  double p = 1.0, cost = 0.0;  // a node without a subtask costs 0 and succeeds
  int m = 0;                   // both entries are equal for such a node
  if (node.subtask >= 0) {
    const Mode mode = plan[node.subtask];
    m = index_of(mode);
    const Module& module = *task.subtasks[node.subtask].module(mode);
    p = module.p;
    cost = module.cost;
  }
  std::vector<Choice> out;
  for (const Group& g : node.groups) {
    if (!enabled(g, plan)) continue;
    Choice c{cost, {}};
    double success = 0.0;
    for (const Edge& e : g.edges) {
      const double q = g.explicit_p ? e.p[m] : p * e.share;
      success += q;
      if (q > 0.0) c.outcomes.push_back({q, e.to, 0.0});
    }
    const double fail = 1.0 - success;
    if (fail > 0.0) c.outcomes.push_back({fail, g.on_failure[m].goto_node, g.on_failure[m].cost});
    out.push_back(std::move(c));
  }
  return out;
}

// The enabled groups of every node, and the nodes in reverse topological
// order of the success edges, so that a sweep carries values from the goal
// back to the start in one pass where there is no loop.
struct Problem {
  const Task& task;
  std::vector<std::vector<Choice>> choices;
  std::vector<int> order;

  Problem(const Task& t, const Plan& plan) : task(t), choices(t.nodes.size()) {
    const int n = static_cast<int>(t.nodes.size());
    for (int i = 0; i < n; ++i) {
      if (i != t.goal) choices[i] = reference_choices(t, t.nodes[i], plan);
    }
    std::vector<int> indegree(n, 0);
    for (const Node& node : t.nodes) {
      for (const Group& g : node.groups) {
        for (const Edge& e : g.edges) ++indegree[e.to];
      }
    }
    for (int i = 0; i < n; ++i) {
      if (indegree[i] == 0) order.push_back(i);
    }
    for (std::size_t k = 0; k < order.size(); ++k) {
      for (const Group& g : t.nodes[order[k]].groups) {
        for (const Edge& e : g.edges) {
          if (--indegree[e.to] == 0) order.push_back(e.to);
        }
      }
    }
    std::reverse(order.begin(), order.end());
  }

  bool ends(int to) const { return to == kNoNode || to == task.goal; }
};

// Almost-sure reachability of an ending with the choices `usable` accepts:
// repeatedly keep only the nodes that reach an ending with positive
// probability through choices that never step outside the kept nodes.
struct Reach {
  std::vector<std::uint8_t> alive;  // an ending is reached with probability 1
  std::vector<int> proper;          // per alive node but the goal: a choice of a proper policy
};

template <typename Usable>
Reach almost_sure(const Problem& problem, Usable usable) {
  const int n = static_cast<int>(problem.choices.size());
  const int goal = problem.task.goal;
  Reach r{std::vector<std::uint8_t>(n, 1), std::vector<int>(n, -1)};
  auto safe = [&](const Choice& c) {
    if (!usable(c)) return false;
    for (const Outcome& o : c.outcomes) {
      if (!problem.ends(o.to) && !r.alive[o.to]) return false;
    }
    return true;
  };
  for (bool changed = true; changed;) {
    std::vector<std::uint8_t> reach(n, 0);
    reach[goal] = 1;
    std::fill(r.proper.begin(), r.proper.end(), -1);
    for (bool grew = true; grew;) {
      grew = false;
      for (int i : problem.order) {
        if (reach[i] || !r.alive[i]) continue;
        const std::vector<Choice>& cs = problem.choices[i];
        for (std::size_t ci = 0; ci < cs.size() && !reach[i]; ++ci) {
          if (!safe(cs[ci])) continue;
          for (const Outcome& o : cs[ci].outcomes) {
            if (problem.ends(o.to) || reach[o.to]) {
              reach[i] = 1;
              r.proper[i] = static_cast<int>(ci);
              grew = true;
              break;
            }
          }
        }
      }
    }
    changed = false;
    for (int i = 0; i < n; ++i) {
      if (r.alive[i] && !reach[i]) {
        r.alive[i] = 0;
        changed = true;
      }
    }
  }
  return r;
}

}  // namespace

ReferenceResult reference_solve(const Task& task, const Plan& plan) {
  const Problem problem(task, plan);
  const int n = static_cast<int>(task.nodes.size());

  // 1. Feasible nodes, and among them those where the trial can be ended
  //    for free (their cost is exactly 0; iterating towards 0 would never
  //    converge in relative terms).
  const Reach feasible = almost_sure(problem, [](const Choice&) { return true; });
  const Reach free = almost_sure(problem, [](const Choice& c) {
    if (c.cost != 0.0) return false;
    for (const Outcome& o : c.outcomes) {
      if (o.cost != 0.0) return false;
    }
    return true;
  });
  // Groups that may step to an infeasible node are worth nothing.
  auto usable = [&](const Choice& c) {
    for (const Outcome& o : c.outcomes) {
      if (!problem.ends(o.to) && !feasible.alive[o.to]) return false;
    }
    return true;
  };

  std::vector<double> value(n, 0.0);
  auto choice_value = [&](const Choice& c) {
    double v = c.cost;
    for (const Outcome& o : c.outcomes) v += o.p * (o.cost + (o.to == kNoNode ? 0.0 : value[o.to]));
    return v;
  };
  // Gauss-Seidel sweeps of `update` over the feasible nodes of positive cost
  // until none moves by more than kConverged.
  long budget = kMaxNodeUpdates;
  auto iterate = [&](auto update) {
    for (bool moving = true; moving && budget > 0;) {
      moving = false;
      for (int i : problem.order) {
        if (!feasible.alive[i] || free.alive[i]) continue;  // the goal is free
        const double next = update(i);
        if (std::fabs(next - value[i]) > kConverged * std::fabs(next)) moving = true;
        value[i] = next;
      }
      budget -= n;
    }
  };

  // 2a. The cost of the proper policy (from below), then a start above the
  //     optimum: value iteration from there decreases to the least cost over
  //     the policies that end the trial.
  iterate([&](int i) { return choice_value(problem.choices[i][feasible.proper[i]]); });
  for (int i = 0; i < n; ++i) value[i] *= 2.0;
  // 2b. Value iteration.
  iterate([&](int i) {
    double best = kInf;
    for (const Choice& c : problem.choices[i]) {
      if (usable(c)) best = std::min(best, choice_value(c));
    }
    return best;
  });

  ReferenceResult result;
  result.node_costs.assign(n, kInf);
  for (int i = 0; i < n; ++i) {
    if (feasible.alive[i]) result.node_costs[i] = value[i];
  }
  result.expected_cost = result.node_costs[task.start];
  return result;
}

}  // namespace vap::planner::testing
