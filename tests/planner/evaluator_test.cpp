// Expected cost of a plan (docs/task-files.md §4-5) on tasks small enough to solve by hand.
#include "planner/evaluator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "random_task.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

using testing::chain_yaml;
using testing::near_relative;
using testing::parse;
using testing::plan_of;
using testing::task_yaml;

constexpr double kExact = 1e-12;  // hand-computed values: only rounding differs

Evaluation evaluate(const Task& task, const std::vector<std::string>& autonomous) {
  return evaluate_plan(task, plan_of(task, autonomous));
}

int node(const Task& task, const std::string& id) { return task.node_index(id); }

// a: autonomous {0.9, 2}, manual {0.5, 1}; b, c, d fixed with p 1 and costs
// 10, 3, 1. The node A running `a` gets its groups from `a_next`.
Task three_targets(const std::string& a_next, const std::string& a_failure = "{cost: 4}") {
  return parse(task_yaml(R"(  - {id: a, autonomous: {p: 0.9, cost: 2}, manual: {p: 0.5, cost: 1}}
  - {id: b, manual: {p: 1, cost: 10}}
  - {id: c, manual: {p: 1, cost: 3}}
  - {id: d, manual: {p: 1, cost: 1}}
)",
                         "    - {id: S, next: [{to: A}]}\n    - {id: A, subtask: a, next: " + a_next +
                             ", on_failure: " + a_failure + "}\n" + R"(    - {id: B, subtask: b, next: [{to: G}]}
    - {id: C, subtask: c, next: [{to: G}]}
    - {id: D, subtask: d, next: [{to: G}]}
    - {id: G}
)"));
}

TEST(Evaluator, ModelIPicksTheCheapestSingleEdgeGroup) {
  const Task task = three_targets("[{to: B}, {to: C}]");
  const Evaluation automatic = evaluate(task, {"a"});
  // E(A) = c + p * min(E(B), E(C)) + (1 - p) * cf
  EXPECT_TRUE(near_relative(automatic.expected_cost, 2 + 0.9 * 3 + 0.1 * 4, kExact));
  EXPECT_TRUE(near_relative(automatic.node_costs[node(task, "A")], 5.1, kExact));
  EXPECT_EQ(automatic.node_costs[node(task, "B")], 10.0);
  EXPECT_EQ(automatic.node_costs[node(task, "G")], 0.0);
  EXPECT_EQ(automatic.node_groups[node(task, "A")], 1);
  EXPECT_EQ(automatic.node_groups[node(task, "S")], 0);
  EXPECT_EQ(automatic.node_groups[node(task, "G")], -1);
  EXPECT_TRUE(automatic.feasible());

  const Evaluation manual = evaluate(task, {});
  EXPECT_TRUE(near_relative(manual.expected_cost, 1 + 0.5 * 3 + 0.5 * 4, kExact));
}

TEST(Evaluator, ModelIIIWeighsTheTargetsByTheirShares) {
  const Task task = three_targets("[{edges: [{to: B, share: 0.25}, {to: C, share: 0.75}]}]");
  EXPECT_TRUE(near_relative(evaluate(task, {"a"}).expected_cost, 2 + 0.9 * (0.25 * 10 + 0.75 * 3) + 0.1 * 4, kExact));
  EXPECT_TRUE(near_relative(evaluate(task, {}).expected_cost, 1 + 0.5 * (0.25 * 10 + 0.75 * 3) + 0.5 * 4, kExact));
}

TEST(Evaluator, ModelIIIWithoutSharesSplitsEqually) {
  const Task task = three_targets("[{edges: [{to: B}, {to: C}, {to: D}]}]");
  EXPECT_TRUE(near_relative(evaluate(task, {"a"}).expected_cost, 2 + 0.9 * (10 + 3 + 1) / 3 + 0.1 * 4, kExact));
}

TEST(Evaluator, ModelIIChoosesAmongMultiEdgeGroupsWithTheirOwnFailures) {
  // Group 1 is cheaper on success but fails expensively, so the choice
  // depends on how often the module fails.
  const Task task = three_targets("[{edges: [{to: B}, {to: C}]}, {edges: [{to: C}, {to: D}], on_failure: {cost: 30}}]");
  const Evaluation automatic = evaluate(task, {"a"});
  EXPECT_TRUE(near_relative(automatic.expected_cost, 2 + 0.9 * 2 + 0.1 * 30, kExact));  // 6.8 < 8.25
  EXPECT_EQ(automatic.node_groups[node(task, "A")], 1);
  const Evaluation manual = evaluate(task, {});
  EXPECT_TRUE(near_relative(manual.expected_cost, 1 + 0.5 * 6.5 + 0.5 * 4, kExact));  // 6.25 < 17
  EXPECT_EQ(manual.node_groups[node(task, "A")], 0);
}

TEST(Evaluator, TiesBetweenGroupsGoToTheFirst) {
  const Task task = three_targets("[{to: C}, {edges: [{to: C, share: 0.5}, {to: C, share: 0.5}]}, {to: D}]");
  EXPECT_EQ(evaluate(task, {"a"}).node_groups[node(task, "A")], 2);  // D is cheaper than C
  const Task tie = three_targets("[{to: B}, {to: C}, {edges: [{to: C, share: 0.5}, {to: C, share: 0.5}]}]");
  EXPECT_EQ(evaluate(tie, {"a"}).node_groups[node(tie, "A")], 1);
  const Task first = three_targets("[{to: D}, {to: D}]");
  EXPECT_EQ(evaluate(first, {"a"}).node_groups[node(first, "A")], 0);
}

TEST(Evaluator, TiesInsideAFailureLoopGoToTheFirstGroupToo) {
  // A's groups lead to the same step c, directly or through the free
  // pass-through B; every failure restarts at S, so A sits in a loop.
  const Task task = parse(task_yaml("  - {id: c, manual: {p: 0.5, cost: 1}}\n", R"(    - {id: S, next: [{to: A}]}
    - {id: A, next: [{to: B}, {to: C}]}
    - {id: B, next: [{to: D}]}
    - {id: C, subtask: c, next: [{to: G}], on_failure: {goto: S}}
    - {id: D, subtask: c, next: [{to: G}], on_failure: {goto: S}}
    - {id: G}
)"));
  const Evaluation e = evaluate(task, {});
  EXPECT_TRUE(near_relative(e.expected_cost, 1 / 0.5, kExact));
  EXPECT_EQ(e.node_groups[node(task, "A")], 0);
}

TEST(Evaluator, FixedSubtasksMakeNoFailureLoop) {
  // Regression: the missing autonomous module of b and c once compiled into a
  // failure edge to node 0 (S), which put S, A, B and C in a phantom loop;
  // the loop solver then settled this near-tie (1e-13 relative, below its
  // tolerance) on group 0. Without a loop, the strictly cheaper group wins.
  const Task task = parse(task_yaml(R"(  - {id: a, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 1}}
  - {id: b, manual: {p: 1, cost: 1.0000000000001}}
  - {id: c, manual: {p: 1, cost: 1}}
)",
                                    R"(    - {id: S, next: [{to: A}]}
    - {id: A, subtask: a, next: [{to: B}, {to: C}]}
    - {id: B, subtask: b, next: [{to: G}]}
    - {id: C, subtask: c, next: [{to: G}]}
    - {id: G}
)"));
  const Evaluation e = evaluate(task, {});
  EXPECT_EQ(e.expected_cost, 2.0);
  EXPECT_EQ(e.node_groups[node(task, "A")], 1);
}

TEST(Evaluator, ExplicitProbabilitiesPerModeReplaceTheModuleP) {
  const Task task =
      three_targets("[{edges: [{to: B, p: {autonomous: 0.3, manual: 0.6}}, {to: C, p: 0.2}]}]", "{cost: 5}");
  // q_e as given, failure probability 1 - sum q_e; the module's p plays no part.
  EXPECT_TRUE(near_relative(evaluate(task, {"a"}).expected_cost, 2 + 0.3 * 10 + 0.2 * 3 + 0.5 * 5, kExact));
  EXPECT_TRUE(near_relative(evaluate(task, {}).expected_cost, 1 + 0.6 * 10 + 0.2 * 3 + 0.2 * 5, kExact));
}

// a: autonomous {1, 1}, manual {1, 2}; b: {1, 1} both. Node A has a group
// enabled when b is manual and one enabled when both run autonomously.
const std::string kConditions = task_yaml(R"(  - {id: a, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 2}}
  - {id: b, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 1}}
)",
                                          R"(    - {id: S, next: [{to: A}]}
    - id: A
      subtask: a
      next:
        - {to: B, when: {b: manual}}
        - {to: G, when: {a: autonomous, b: autonomous}}
    - {id: B, subtask: b, next: [{to: G}]}
    - {id: G}
)");

TEST(Evaluator, WhenConditionsEnableAndDisableGroups) {
  const Task task = parse(kConditions);
  const int a = node(task, "A");
  const Evaluation none = evaluate(task, {});
  EXPECT_EQ(none.expected_cost, 3.0);
  EXPECT_EQ(none.node_groups[a], 0);
  const Evaluation only_a = evaluate(task, {"a"});
  EXPECT_EQ(only_a.expected_cost, 2.0);
  EXPECT_EQ(only_a.node_groups[a], 0);
  const Evaluation both = evaluate(task, {"a", "b"});
  EXPECT_EQ(both.expected_cost, 1.0);
  EXPECT_EQ(both.node_groups[a], 1);
}

TEST(Evaluator, ANodeWithNoEnabledGroupIsADeadEnd) {
  const Task task = parse(kConditions);
  const Evaluation only_b = evaluate(task, {"b"});  // neither group of A is enabled
  EXPECT_FALSE(only_b.feasible());
  EXPECT_EQ(only_b.expected_cost, kInfeasible);
  EXPECT_EQ(only_b.node_costs[node(task, "A")], kInfeasible);
  EXPECT_EQ(only_b.node_groups[node(task, "A")], -1);
  EXPECT_EQ(only_b.node_costs[node(task, "B")], 1.0);  // the rest is still solved
}

// X is a dead end unless `a` runs manually; C is a plain fixed step.
Task with_dead_end(const std::string& a_module, const std::string& a_next, const std::string& a_failure) {
  return parse(task_yaml(
      "  - {id: a, autonomous: " + a_module + ", manual: {p: 1, cost: 1}}\n  - {id: c, manual: {p: 1, cost: 3}}\n",
      "    - {id: S, next: [{to: A}]}\n    - {id: A, subtask: a, next: " + a_next + ", on_failure: " + a_failure +
          "}\n" + R"(    - {id: X, next: [{to: G, when: {a: manual}}]}
    - {id: C, subtask: c, next: [{to: G}]}
    - {id: G}
)"));
}

TEST(Evaluator, AGroupThatMayReachADeadEndIsInfeasible) {
  const Task only = with_dead_end("{p: 0.8, cost: 2}", "[{edges: [{to: X}, {to: C}]}]", "{cost: 1}");
  EXPECT_EQ(evaluate(only, {"a"}).expected_cost, kInfeasible);
  EXPECT_EQ(evaluate(only, {"a"}).node_costs[node(only, "X")], kInfeasible);
  EXPECT_TRUE(near_relative(evaluate(only, {}).expected_cost, 1 + 0.5 * 0 + 0.5 * 3, kExact));

  // A second group avoids it.
  const Task avoid = with_dead_end("{p: 0.8, cost: 2}", "[{edges: [{to: X}, {to: C}]}, {to: C}]", "{cost: 1}");
  const Evaluation e = evaluate(avoid, {"a"});
  EXPECT_TRUE(near_relative(e.expected_cost, 2 + 0.8 * 3 + 0.2 * 1, kExact));
  EXPECT_EQ(e.node_groups[node(avoid, "A")], 1);

  // A failure that continues at the dead end.
  const Task fail_there = with_dead_end("{p: 0.8, cost: 2}", "[{to: C}]", "{cost: 1, goto: X}");
  EXPECT_EQ(evaluate(fail_there, {"a"}).expected_cost, kInfeasible);
}

TEST(Evaluator, OutcomesOfProbabilityZeroDoNotCount) {
  // An explicit edge of p 0 into the dead end.
  const Task zero_edge = with_dead_end("{p: 0.8, cost: 2}", "[{edges: [{to: X, p: 0}, {to: C, p: 1}]}]", "{cost: 1}");
  EXPECT_TRUE(near_relative(evaluate(zero_edge, {"a"}).expected_cost, 2 + 3, kExact));
  // A module with p 0 never takes its success edge into the dead end: the
  // failure ends the trial.
  const Task never_succeeds = with_dead_end("{p: 0, cost: 2}", "[{to: X}]", "{cost: 7}");
  EXPECT_TRUE(near_relative(evaluate(never_succeeds, {"a"}).expected_cost, 2 + 7, kExact));
  // A module with p 1 never fails into the dead end.
  const Task never_fails = with_dead_end("{p: 1, cost: 2}", "[{to: C}]", "{cost: 1, goto: X}");
  EXPECT_TRUE(near_relative(evaluate(never_fails, {"a"}).expected_cost, 2 + 3, kExact));
}

TEST(Evaluator, FailureTransitionsDependOnTheModuleThatRan) {
  const Task task = parse(chain_yaml("  - {id: a, autonomous: {p: 0.5, cost: 1}, manual: {p: 0.5, cost: 1}}\n",
                                     {{"a", "{autonomous: {cost: 8, goto: S}, manual: {cost: 2}}"}}));
  EXPECT_TRUE(near_relative(evaluate(task, {"a"}).expected_cost, (1 + 0.5 * 8) / 0.5, kExact));  // retry via S
  EXPECT_TRUE(near_relative(evaluate(task, {}).expected_cost, 1 + 0.5 * 2, kExact));             // the trial ends
}

// One subtask retried on failure: E = (c + (1 - p) cf) / p.
Task retry(double p, double cost, double failure_cost) {
  return parse(chain_yaml("  - {id: a, manual: {p: " + std::to_string(p) + ", cost: " + std::to_string(cost) + "}}\n",
                          {{"a", "{cost: " + std::to_string(failure_cost) + ", goto: A}"}}));
}

TEST(Evaluator, RetryingASubtaskCostsItsCostOverP) {
  EXPECT_TRUE(near_relative(evaluate(retry(0.25, 3, 0), {}).expected_cost, 3 / 0.25, kExact));
  EXPECT_TRUE(near_relative(evaluate(retry(0.25, 3, 2), {}).expected_cost, (3 + 0.75 * 2) / 0.25, kExact));
  EXPECT_EQ(evaluate(retry(1, 3, 2), {}).expected_cost, 3.0);
}

TEST(Evaluator, AModuleThatNeverSucceedsRetriedForeverIsInfeasible) {
  for (double cost : {0.0, 3.0}) {
    const Evaluation e = evaluate(retry(0, cost, 1), {});
    EXPECT_FALSE(e.feasible());
    EXPECT_EQ(e.node_costs[1], kInfeasible);
  }
}

TEST(Evaluator, ResetToStartChainHasTheClosedForm) {
  const std::string reset = "{cost: 1.5, goto: S}";
  const Task task = parse(chain_yaml(R"(  - {id: a, autonomous: {p: 0.9, cost: 2}, manual: {p: 0.6, cost: 1}}
  - {id: b, manual: {p: 0.8, cost: 3}}
  - {id: c, autonomous: {p: 0.5, cost: 4}, manual: {p: 0.7, cost: 6}}
)",
                                     {{"a", reset}, {"b", reset}, {"c", reset}}));
  // With every failure paying r and restarting:
  // E(S) = (c1 + p1 c2 + p1 p2 c3 + r (1 - p1 p2 p3)) / (p1 p2 p3).
  auto closed_form = [](double p1, double c1, double p2, double c2, double p3, double c3, double r) {
    const double all = p1 * p2 * p3;
    return (c1 + p1 * c2 + p1 * p2 * c3 + r * (1 - all)) / all;
  };
  const Evaluation ac = evaluate(task, {"a", "c"});
  const double es = closed_form(0.9, 2, 0.8, 3, 0.5, 4, 1.5);
  EXPECT_TRUE(near_relative(ac.expected_cost, es, kExact));
  EXPECT_TRUE(near_relative(ac.node_costs[node(task, "C")], 4 + 0.5 * (1.5 + es), kExact));
  EXPECT_TRUE(near_relative(ac.node_costs[node(task, "A")], es, kExact));
  EXPECT_TRUE(near_relative(evaluate(task, {}).expected_cost, closed_form(0.6, 1, 0.8, 3, 0.7, 6, 1.5), kExact));
  EXPECT_TRUE(near_relative(evaluate(task, {"c"}).expected_cost, closed_form(0.6, 1, 0.8, 3, 0.5, 4, 1.5), kExact));
}

TEST(Evaluator, FallingBackToTheSubtaskBeforeHasTheClosedForm) {
  const Task task = parse(chain_yaml("  - {id: a, manual: {p: 0.5, cost: 2}}\n  - {id: b, manual: {p: 0.5, cost: 4}}\n",
                                     {{"a"}, {"b", "{goto: A}"}}));
  // E_A = c_a + p_a E_B (a failure of a ends the trial), E_B = c_b + (1 - p_b) E_A.
  const double ea = (2 + 0.5 * 4) / (1 - 0.5 * 0.5);
  const Evaluation e = evaluate(task, {});
  EXPECT_TRUE(near_relative(e.expected_cost, ea, kExact));
  EXPECT_TRUE(near_relative(e.node_costs[node(task, "B")], 4 + 0.5 * ea, kExact));
}

// X passes through; its group 0 never succeeds (explicit p 0) and its failure
// goes back to S for free: a zero-cost loop that never ends. `more_groups` of
// X follow.
Task zero_cost_loop(const std::string& more_groups) {
  return parse(
      task_yaml("  - {id: w, manual: {p: 1, cost: 5}}\n",
                "    - {id: S, next: [{to: X}]}\n    - {id: X, next: [{edges: [{to: G, p: 0}], on_failure: {goto: S}}" +
                    more_groups + "]}\n    - {id: W, subtask: w, next: [{to: G}]}\n    - {id: G}\n"));
}

TEST(Evaluator, AZeroCostLoopThatNeverEndsIsInfeasible) {
  const Task task = zero_cost_loop("");
  const Evaluation e = evaluate(task, {});
  EXPECT_FALSE(e.feasible());
  EXPECT_EQ(e.node_costs[node(task, "X")], kInfeasible);
}

TEST(Evaluator, AZeroCostLoopWithAnExitTakesTheExit) {
  // Looping costs nothing, but only the exit ever reaches the goal. Both
  // groups satisfy E(X) = E(X | g); the first would never end the trial.
  const Task task = zero_cost_loop(", {to: W}");
  const Evaluation e = evaluate(task, {});
  EXPECT_EQ(e.expected_cost, 5.0);
  EXPECT_EQ(e.node_groups[node(task, "X")], 1);
}

TEST(Evaluator, AFailureMayGoToTheGoal) {
  const Task task = three_targets("[{to: C}]", "{cost: 4, goto: G}");
  EXPECT_TRUE(near_relative(evaluate(task, {"a"}).expected_cost, 2 + 0.9 * 3 + 0.1 * 4, kExact));
}

TEST(Evaluator, ExpectedCostIsTheStartNodeCost) {
  const Task task = three_targets("[{to: B}, {to: C}]");
  Evaluator evaluator(task);
  const double cost = evaluator.evaluate(plan_of(task, {"a"}));
  EXPECT_EQ(cost, evaluator.expected_cost());
  EXPECT_EQ(cost, evaluator.node_costs()[task.start]);
  EXPECT_EQ(evaluator.plan(), plan_of(task, {"a"}));
}

// The evaluator's whole state, to compare bit for bit.
struct State {
  Plan plan;
  double cost;
  std::vector<double> values;
  std::vector<int> groups;
  bool operator==(const State& o) const {
    return plan == o.plan && cost == o.cost && values == o.values && groups == o.groups;
  }
};
State state_of(const Evaluator& e) { return {e.plan(), e.expected_cost(), e.node_costs(), e.node_groups()}; }

TEST(Evaluator, TryFlipLeavesTheStateUntouched) {
  const Task task = parse(kConditions);
  Evaluator evaluator(task);
  for (const Plan& plan : {plan_of(task, {}), plan_of(task, {"a"}), plan_of(task, {"b"}), plan_of(task, {"a", "b"})}) {
    evaluator.evaluate(plan);
    const State before = state_of(evaluator);
    for (int s : task.switchable()) {
      const double tried = evaluator.try_flip(s);
      EXPECT_TRUE(state_of(evaluator) == before);
      EXPECT_TRUE(near_relative(tried, evaluate_plan(task, testing::flipped(plan, s)).expected_cost, kExact));
    }
  }
}

TEST(Evaluator, TryFlipAndFlipInAFailureLoopMatchAFreshEvaluation) {
  const Task task = parse(chain_yaml(R"(  - {id: a, autonomous: {p: 0.9, cost: 2}, manual: {p: 0.6, cost: 1}}
  - {id: b, autonomous: {p: 0.3, cost: 1}, manual: {p: 0.8, cost: 3}}
)",
                                     {{"a", "{cost: 1.5, goto: S}", ", {to: G, when: {b: autonomous}}"},
                                      {"b", "{manual: {cost: 1, goto: B}, autonomous: {goto: A}}"}}));
  Evaluator evaluator(task);
  evaluator.evaluate(plan_of(task, {}));
  for (int s : {0, 1, 1, 0, 0, 1}) {
    const Plan next = testing::flipped(evaluator.plan(), s);
    const Evaluation fresh = evaluate_plan(task, next);
    const State before = state_of(evaluator);
    EXPECT_TRUE(near_relative(evaluator.try_flip(s), fresh.expected_cost, kExact));
    EXPECT_TRUE(state_of(evaluator) == before);
    EXPECT_TRUE(near_relative(evaluator.flip(s), fresh.expected_cost, kExact));
    EXPECT_EQ(evaluator.plan(), next);
    for (std::size_t n = 0; n < task.nodes.size(); ++n) {
      EXPECT_TRUE(near_relative(evaluator.node_costs()[n], fresh.node_costs[n], kExact)) << task.nodes[n].id;
    }
    EXPECT_EQ(evaluator.node_groups(), fresh.node_groups);
  }
}

TEST(Evaluator, FlipOnAnAcyclicGraphEqualsAFullEvaluationBitForBit) {
  testing::RandomTaskOptions options;
  options.backward_gotos = false;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const Task task = testing::random_task(seed, options);
    std::mt19937_64 rng(seed);
    Evaluator incremental(task);
    Evaluator fresh(task);
    incremental.evaluate(testing::random_plan(task, rng));
    const std::vector<int> switchable = task.switchable();
    for (int step = 0; step < 12; ++step) {
      const int s = switchable[rng() % switchable.size()];
      const double tried = incremental.try_flip(s);
      const double flipped = incremental.flip(s);
      fresh.evaluate(incremental.plan());
      EXPECT_TRUE(near_relative(tried, flipped, kExact));  // flip itself is exact below
      EXPECT_TRUE(state_of(incremental) == state_of(fresh)) << "seed " << seed << " step " << step;
    }
  }
}

}  // namespace
}  // namespace vap::planner
