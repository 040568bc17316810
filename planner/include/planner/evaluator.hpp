// Expected cost of a plan (docs/task-files.md §4-5, thesis eq. 3.8, 3.9, 3.14, 3.15).
//
// The task graph is compiled once into flat arrays and split into strongly
// connected components over success and `goto` edges. Components are solved
// children first: a single node in one pass, a failure loop exactly as a
// stochastic shortest-path problem (almost-sure reachability, then policy
// iteration with sparse LU solves). Changing one subtask's mode re-solves only
// the components that can reach its nodes (thesis lemma 1), which is what
// makes VAP+ and the exact search fast.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "planner/task.hpp"

namespace vap::planner {

constexpr double kInfeasible = std::numeric_limits<double>::infinity();

class Evaluator {
 public:
  explicit Evaluator(const Task& task);
  ~Evaluator();
  Evaluator(Evaluator&&) noexcept;
  Evaluator& operator=(Evaluator&&) noexcept;

  // Solves the whole graph under `plan`; returns E(S) (kInfeasible when the
  // goal cannot be reached with certainty).
  double evaluate(const Plan& plan);

  // After evaluate(): E(S) of the current plan with the switchable `subtask`
  // run in the other mode, leaving the current plan and values untouched.
  double try_flip(int subtask);
  // After evaluate(): switch `subtask` to the other mode and update values.
  double flip(int subtask);
  // After evaluate(): a cheap lower bound on try_flip(subtask), or -inf where
  // none is known (failure loops of several nodes, infeasible values).
  // E(S) can fall by at most each changed node's own improvement, judged on
  // the current values, times the most probability any policy gives to
  // reaching it (the performance-difference lemma over an acyclic graph).
  double flip_lower_bound(int subtask);

  const Plan& plan() const { return plan_; }
  double expected_cost() const { return value_[start_]; }
  // E(n) per node (file order) and the minimising group (file order within
  // the node; -1 for the goal and for dead ends).
  const std::vector<double>& node_costs() const { return value_; }
  const std::vector<int>& node_groups() const { return group_; }

 private:
  struct CompiledEdge {
    int to;
    double q[2];  // transition probability per mode
  };
  struct CompiledGroup {
    int first_edge, edge_count;
    int first_condition, condition_count;
    double base[2];     // module cost + failure probability * failure cost
    double fail_p[2];   // failure probability of the group
    int fail_goto[2];   // kNoNode: the failure ends the trial
  };
  struct CompiledNode {
    int subtask;  // -1: no module runs (start, goal, pass-through)
    int first_group, group_count;
  };
  struct Component {
    int first_member, member_count;
    bool loop;  // needs the stochastic shortest-path solver
    int first_parent, parent_count;
  };

  void compile(const Task& task);
  void find_components();
  int mode_index(int node) const;
  bool enabled(const CompiledGroup& g) const;
  // Value of a group of `node` given the current values of its targets.
  double group_value(const CompiledGroup& g, int mode, int node) const;
  // Recomputes one component; returns whether any value changed.
  bool solve_component(int component);
  bool solve_node(int node);
  bool solve_loop(const Component& c);
  double propagate(int subtask, bool keep);
  void prepare_bounds();
  void group_transfers(const CompiledGroup& g, int mode, int node, std::vector<std::pair<int, double>>& out) const;
  void set_value(int node, double value, int group);

  std::vector<CompiledNode> nodes_;
  std::vector<CompiledGroup> groups_;
  std::vector<CompiledEdge> edges_;
  std::vector<Condition> conditions_;
  // Nodes whose value depends on a subtask's mode: they run it, or a group's
  // `when` names it.
  std::vector<std::vector<int>> subtask_nodes_;
  std::vector<std::uint8_t> switchable_;
  std::vector<std::array<bool, 2>> has_mode_;
  int start_ = kNoNode, goal_ = kNoNode;

  std::vector<Component> components_;  // children before parents
  std::vector<int> members_;
  std::vector<int> parents_;            // component indices
  std::vector<int> component_of_;

  Plan plan_;
  std::vector<double> value_;
  std::vector<int> group_;

  // Incremental state: components to re-solve (bit per component) and the
  // undo log of try_flip.
  std::vector<std::uint64_t> dirty_;
  bool logging_ = false;
  struct Saved {
    int node;
    double value;
    int group;
  };
  std::vector<Saved> undo_;
  std::vector<std::uint8_t> saved_;  // node already in undo_

  // flip_lower_bound: per node, an upper bound on the probability that a
  // trial reaches it under any policy (valid while bounds_ready_).
  bool bounds_ready_ = false;
  bool has_loops_ = false;
  std::vector<double> reach_bound_;
  std::vector<std::pair<int, double>> transfers_;

  // Scratch space of solve_loop, kept to avoid allocating per solve.
  struct Action {
    int member, group;
    double constant;  // cost plus the expected value of leaving the loop
    bool exits;       // leaves the component with positive probability
    bool usable;      // no positive probability of an infeasible node outside
    int first_internal, internal_count;
  };
  struct Internal {
    int member;
    double p;
  };
  std::vector<int> local_of_;
  std::vector<Action> actions_;
  std::vector<Internal> internal_;
  std::vector<int> first_action_;
  std::vector<std::uint8_t> in_, reach_;
  std::vector<int> policy_, solved_, row_of_;
  struct LinearScratch;
  std::unique_ptr<LinearScratch> linear_;
};

// One-shot evaluation with the full per-node result.
struct Evaluation {
  double expected_cost = kInfeasible;
  std::vector<double> node_costs;
  std::vector<int> node_groups;
  bool feasible() const { return expected_cost < kInfeasible; }
};
Evaluation evaluate_plan(const Task& task, const Plan& plan);

}  // namespace vap::planner
