// VAP (docs/task-files.md §6), VAP+ and the exact optimum (§5) on hand-made tasks
// whose curves are known, with every tie rule.
#include "planner/analysis.hpp"

#include <gtest/gtest.h>

#include <string>

#include "test_util.hpp"

namespace vap::planner {
namespace {

using testing::chain_yaml;
using testing::near_relative;
using testing::parse;
using testing::task_yaml;

constexpr double kExact = 1e-12;

std::vector<int> indices(const Task& task, const std::vector<std::string>& ids) {
  std::vector<int> out;
  for (const std::string& id : ids) out.push_back(task.subtask_index(id));
  return out;
}

std::vector<int> flipped_order(const VapPlus& v) {
  std::vector<int> out;
  for (std::size_t j = 1; j < v.levels.size(); ++j) out.push_back(v.levels[j].flipped);
  return out;
}

// A chain S -> one node per subtask (file order) -> G; failures end the
// trial at no cost. `subtasks` is the YAML list of subtasks.
Task chain(const std::string& subtasks, const std::string& extra_groups_of_first = "") {
  const Task shape = parse(chain_yaml(subtasks, {}));
  std::vector<testing::ChainStep> steps;
  for (const Subtask& s : shape.subtasks) steps.push_back({s.id, "", steps.empty() ? extra_groups_of_first : ""});
  return parse(chain_yaml(subtasks, steps));
}

const char* const kRanking = R"(  - {id: a, autonomous: {p: 0.8, cost: 5}, manual: {p: 1, cost: 1}}
  - {id: b, autonomous: {p: 0.9, cost: 9}, manual: {p: 1, cost: 1}}
  - {id: e, autonomous: {p: 1, cost: 0}}
  - {id: c, autonomous: {p: 0.8, cost: 3}, manual: {p: 1, cost: 1}}
  - {id: d, autonomous: {p: 0.8, cost: 3}, manual: {p: 1, cost: 1}}
  - {id: f, autonomous: {p: 0.5, cost: 1}, manual: {p: 1, cost: 1}}
)";

TEST(Vap, RanksByAutonomousSuccessThenCostThenFileOrder) {
  const Task task = chain(kRanking);
  // b has the highest p; a, c, d tie on p, c and d tie on cost too; the
  // fixed subtask e is not ranked although its p is 1.
  EXPECT_EQ(vap_ranking(task), indices(task, {"b", "c", "d", "a", "f"}));
}

TEST(Vap, LevelKRunsTheFirstKOfTheRankingAutonomously) {
  const Task task = chain(kRanking);
  const std::vector<int> ranking = vap_ranking(task);
  Evaluator evaluator(task);
  const std::vector<LevelPlan> levels = vap_levels(task, ranking, evaluator);
  ASSERT_EQ(levels.size(), 6u);
  EXPECT_EQ(levels[0].expected_cost, 5.0);  // five manual steps of cost 1, e costs 0
  EXPECT_EQ(levels[1].autonomous, indices(task, {"b"}));
  EXPECT_TRUE(near_relative(levels[1].expected_cost, 1 + 9 + 0.9 * 3, kExact));
  EXPECT_EQ(levels[3].autonomous, indices(task, {"b", "c", "d"}));  // file order
  for (std::size_t k = 0; k < levels.size(); ++k) {
    EXPECT_EQ(levels[k].level, static_cast<int>(k));
    std::vector<int> first_k(ranking.begin(), ranking.begin() + static_cast<long>(k));
    std::sort(first_k.begin(), first_k.end());
    EXPECT_EQ(levels[k].autonomous, first_k);
    EXPECT_TRUE(near_relative(levels[k].expected_cost,
                              evaluate_plan(task, plan_with_autonomous(task, first_k)).expected_cost, kExact));
  }
}

TEST(VapPlus, EqualFlipsGoToTheFirstInFileOrder) {
  const Task task = chain(R"(  - {id: x, manual: {p: 1, cost: 1}}
  - {id: b, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 2}}
  - {id: a, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 2}}
)");
  Evaluator evaluator(task);
  const VapPlus v = vap_plus(task, evaluator);
  EXPECT_EQ(flipped_order(v), indices(task, {"b", "a"}));
  EXPECT_EQ(v.levels[0].expected_cost, 5.0);
  EXPECT_EQ(v.levels[1].expected_cost, 4.0);
  EXPECT_EQ(v.levels[2].expected_cost, 3.0);
  EXPECT_EQ(v.optimal_level, 2);
  EXPECT_TRUE(v.convex);
  EXPECT_EQ(v.convexity_fails_at, -1);
}

TEST(VapPlus, AFiniteCostBeatsAnInfeasibleOne) {
  // a and c never succeed autonomously and retry forever; b is dearer
  // autonomously but feasible.
  const Task task = parse(chain_yaml(R"(  - {id: a, autonomous: {p: 0, cost: 1}, manual: {p: 1, cost: 1}}
  - {id: b, autonomous: {p: 1, cost: 5}, manual: {p: 1, cost: 1}}
  - {id: c, autonomous: {p: 0, cost: 1}, manual: {p: 1, cost: 1}}
)",
                                     {{"a", "{goto: A}"}, {"b"}, {"c", "{goto: C}"}}));
  Evaluator evaluator(task);
  const VapPlus v = vap_plus(task, evaluator);
  // Then a and c are both infeasible: file order.
  EXPECT_EQ(flipped_order(v), indices(task, {"b", "a", "c"}));
  EXPECT_EQ(v.levels[1].expected_cost, 7.0);
  EXPECT_EQ(v.levels[2].expected_cost, kInfeasible);
  EXPECT_EQ(v.levels[3].expected_cost, kInfeasible);
  EXPECT_EQ(v.optimal_level, 0);
}

TEST(VapPlus, TiedLevelsGiveTheHigherOptimalLevel) {
  // Running b autonomously costs the same as manually.
  const Task task = chain(R"(  - {id: a, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 2}}
  - {id: b, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 1}}
)");
  Evaluator evaluator(task);
  const VapPlus v = vap_plus(task, evaluator);
  EXPECT_EQ(v.levels[1].expected_cost, 2.0);
  EXPECT_EQ(v.levels[2].expected_cost, 2.0);
  EXPECT_EQ(v.optimal_level, 2);

  const Task flat = chain(R"(  - {id: a, autonomous: {p: 0.5, cost: 1}, manual: {p: 0.5, cost: 1}}
  - {id: b, autonomous: {p: 0.5, cost: 1}, manual: {p: 0.5, cost: 1}}
  - {id: c, autonomous: {p: 0.5, cost: 1}, manual: {p: 0.5, cost: 1}}
)");
  Evaluator flat_evaluator(flat);
  EXPECT_EQ(vap_plus(flat, flat_evaluator).optimal_level, 3);
}

// a and b each cost a little more autonomously, but with both autonomous a
// shortcut from the first node straight to the goal opens.
const char* const kShortcut = R"(  - {id: a, autonomous: {p: 1, cost: 5.5}, manual: {p: 1, cost: 5}}
  - {id: b, autonomous: {p: 1, cost: 5.5}, manual: {p: 1, cost: 5}}
)";

TEST(VapPlus, DetectsANonConvexCurve) {
  const Task task = chain(kShortcut, ", {to: G, when: {a: autonomous, b: autonomous}}");
  Evaluator evaluator(task);
  const VapPlus v = vap_plus(task, evaluator);
  ASSERT_EQ(v.levels.size(), 3u);
  EXPECT_EQ(v.levels[0].expected_cost, 10.0);
  EXPECT_EQ(v.levels[1].expected_cost, 10.5);
  EXPECT_EQ(v.levels[2].expected_cost, 5.5);
  EXPECT_FALSE(v.convex);  // 10 - 2 * 10.5 + 5.5 < 0
  EXPECT_EQ(v.convexity_fails_at, 1);
  EXPECT_EQ(v.optimal_level, 2);

  // Without the shortcut the same subtasks give a convex (linear) curve.
  const Task plain = chain(kShortcut);
  Evaluator plain_evaluator(plain);
  const VapPlus p = vap_plus(plain, plain_evaluator);
  EXPECT_TRUE(p.convex);
  EXPECT_EQ(p.convexity_fails_at, -1);
  EXPECT_EQ(p.optimal_level, 0);
}

// Greedy VAP+ takes c first (the largest single saving) and so never sees
// the shortcut that needs a and b autonomous and c manual.
Task greedy_trap() {
  return chain(R"(  - {id: a, autonomous: {p: 1, cost: 2}, manual: {p: 1, cost: 4}}
  - {id: b, autonomous: {p: 1, cost: 3.5}, manual: {p: 1, cost: 3}}
  - {id: c, autonomous: {p: 1, cost: 0}, manual: {p: 1, cost: 3}}
)",
               ", {to: G, when: {a: autonomous, b: autonomous, c: manual}}");
}

TEST(Analysis, ExactOptimumBeatsTheGreedyCurveAndReportsTheGap) {
  const Task task = greedy_trap();
  const Analysis a = analyze(task, {});
  EXPECT_EQ(a.switchable, indices(task, {"a", "b", "c"}));
  EXPECT_EQ(a.all_manual, 10.0);
  EXPECT_EQ(a.all_autonomous, 5.5);
  EXPECT_EQ(flipped_order(a.vap_plus), indices(task, {"c", "a", "b"}));
  std::vector<double> curve;
  for (const auto& l : a.vap_plus.levels) curve.push_back(l.expected_cost);
  EXPECT_EQ(curve, (std::vector<double>{10, 7, 5, 5.5}));
  EXPECT_EQ(a.vap_plus.optimal_level, 2);
  EXPECT_TRUE(a.vap_plus.convex);
  ASSERT_TRUE(a.exact.has_value());
  EXPECT_EQ(a.exact->autonomous, indices(task, {"a", "b"}));
  EXPECT_EQ(a.exact->expected_cost, 2.0);
  EXPECT_EQ(a.exact->plans_evaluated, 8u);
  ASSERT_TRUE(a.greedy_gap.has_value());
  EXPECT_TRUE(near_relative(*a.greedy_gap, (5.0 - 2.0) / 2.0, kExact));
}

TEST(Analysis, NoExactResultWhenDisabledOrAboveTheLimit) {
  const Task task = greedy_trap();
  AnalysisOptions off;
  off.exact = false;
  const Analysis a = analyze(task, off);
  EXPECT_FALSE(a.exact.has_value());
  EXPECT_FALSE(a.greedy_gap.has_value());
  EXPECT_EQ(a.vap_plus.levels.size(), 4u);  // the rest is still there

  AnalysisOptions low;
  low.exact_limit = 2;
  EXPECT_FALSE(analyze(task, low).exact.has_value());
  low.exact_limit = 3;
  EXPECT_TRUE(analyze(task, low).exact.has_value());
}

TEST(Analysis, GreedyGapIsZeroWhenVapPlusFindsTheOptimum) {
  const Task task = chain(kShortcut, ", {to: G, when: {a: autonomous, b: autonomous}}");
  const Analysis a = analyze(task, {});
  ASSERT_TRUE(a.greedy_gap.has_value());
  EXPECT_EQ(*a.greedy_gap, 0.0);
}

// Four subtasks that cost nothing either way; the start offers the cheap
// fixed step W only to the plans named in `cheap_when` (a YAML list of `when`
// maps), and the dear step L to every plan.
Task cheap_for(const std::string& cheap_groups) {
  std::string subtasks;
  for (const char* id : {"a", "b", "c", "d"}) {
    subtasks += std::string("  - {id: ") + id + ", autonomous: {p: 1, cost: 0}, manual: {p: 1, cost: 0}}\n";
  }
  return parse(task_yaml(subtasks + "  - {id: w, manual: {p: 1, cost: 1}}\n  - {id: l, manual: {p: 1, cost: 5}}\n",
                         "    - id: S\n      next:\n" + cheap_groups + R"(        - {to: L}
    - {id: W, subtask: w, next: [{to: G}]}
    - {id: L, subtask: l, next: [{to: G}]}
    - {id: G}
)"));
}

TEST(ExactOptimum, TiesGoToMoreAutonomousSubtasks) {
  // {a} and {b, c} tie: the larger set wins although {a} comes first.
  const Task task = cheap_for(R"(        - {to: W, when: {a: autonomous, b: manual, c: manual, d: manual}}
        - {to: W, when: {a: manual, b: autonomous, c: autonomous, d: manual}}
)");
  Evaluator evaluator(task);
  const ExactOptimum e = exact_optimum(task, evaluator);
  EXPECT_EQ(e.expected_cost, 1.0);
  EXPECT_EQ(e.autonomous, indices(task, {"b", "c"}));
  EXPECT_EQ(e.plans_evaluated, 16u);

  // Every plan costs the same: all autonomous.
  const Task flat = cheap_for("");
  Evaluator flat_evaluator(flat);
  EXPECT_EQ(exact_optimum(flat, flat_evaluator).autonomous, indices(flat, {"a", "b", "c", "d"}));
}

TEST(ExactOptimum, TiesOfEqualSizeGoToTheSetFirstInFileOrder) {
  // {b, c} and {a, d} tie; {a, d} comes first (a before b).
  const Task task = cheap_for(R"(        - {to: W, when: {a: manual, b: autonomous, c: autonomous, d: manual}}
        - {to: W, when: {a: autonomous, b: manual, c: manual, d: autonomous}}
)");
  Evaluator evaluator(task);
  EXPECT_EQ(exact_optimum(task, evaluator).autonomous, indices(task, {"a", "d"}));
  // And {c} against {d}: c.
  const Task single = cheap_for(R"(        - {to: W, when: {a: manual, b: manual, c: manual, d: autonomous}}
        - {to: W, when: {a: manual, b: manual, c: autonomous, d: manual}}
)");
  Evaluator single_evaluator(single);
  EXPECT_EQ(exact_optimum(single, single_evaluator).autonomous, indices(single, {"c"}));
}

TEST(Analysis, ATaskWithoutSwitchableSubtasksHasOneLevel) {
  const Task task =
      parse(chain_yaml("  - {id: a, manual: {p: 0.5, cost: 2}}\n  - {id: b, autonomous: {p: 0.8, cost: 1}}\n",
                       {{"a", "{goto: A}"}, {"b"}}));
  const double cost = 2 / 0.5 + 1;
  const Analysis a = analyze(task, {});
  EXPECT_TRUE(a.switchable.empty());
  EXPECT_TRUE(a.vap_ranking.empty());
  EXPECT_TRUE(near_relative(a.all_manual, cost, kExact));
  EXPECT_EQ(a.all_manual, a.all_autonomous);
  ASSERT_EQ(a.vap_levels.size(), 1u);
  EXPECT_EQ(a.vap_levels[0].expected_cost, a.all_manual);
  ASSERT_EQ(a.vap_plus.levels.size(), 1u);
  EXPECT_EQ(a.vap_plus.levels[0].expected_cost, a.all_manual);
  EXPECT_EQ(a.vap_plus.optimal_level, 0);
  EXPECT_TRUE(a.vap_plus.convex);
  ASSERT_TRUE(a.exact.has_value());
  EXPECT_TRUE(a.exact->autonomous.empty());
  EXPECT_EQ(a.exact->expected_cost, a.all_manual);
  EXPECT_EQ(a.exact->plans_evaluated, 1u);
  ASSERT_TRUE(a.greedy_gap.has_value());
  EXPECT_EQ(*a.greedy_gap, 0.0);
}

TEST(Analysis, ATaskWhosePlansAreAllInfeasible) {
  // a never succeeds in either mode and is retried forever.
  const Task task = parse(chain_yaml(R"(  - {id: a, autonomous: {p: 0, cost: 1}, manual: {p: 0, cost: 1}}
  - {id: b, autonomous: {p: 1, cost: 1}, manual: {p: 1, cost: 2}}
)",
                                     {{"b"}, {"a", "{cost: 1, goto: A}"}}));
  const Analysis a = analyze(task, {});
  EXPECT_EQ(a.all_manual, kInfeasible);
  EXPECT_EQ(a.all_autonomous, kInfeasible);
  for (const auto& l : a.vap_levels) EXPECT_EQ(l.expected_cost, kInfeasible);
  ASSERT_EQ(a.vap_plus.levels.size(), 3u);
  for (const auto& l : a.vap_plus.levels) EXPECT_EQ(l.expected_cost, kInfeasible);
  EXPECT_EQ(flipped_order(a.vap_plus), indices(task, {"a", "b"}));  // all equal: file order
  EXPECT_EQ(a.vap_plus.optimal_level, -1);
  ASSERT_TRUE(a.exact.has_value());
  EXPECT_EQ(a.exact->expected_cost, kInfeasible);
  EXPECT_EQ(a.exact->plans_evaluated, 4u);
  EXPECT_FALSE(a.greedy_gap.has_value());
}

}  // namespace
}  // namespace vap::planner
