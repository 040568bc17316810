// Properties of the evaluator and the analyses on seeded random tasks: the
// values solve the equations of docs/task-files.md §4-5, agree with the independent
// reference solver, survive incremental updates, and the exact and greedy
// searches keep their promises (§5).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "planner/analysis.hpp"
#include "planner/evaluator.hpp"
#include "random_task.hpp"
#include "reference_solver.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

using testing::at_most;
using testing::near_relative;

constexpr double kTolerance = 1e-9;

struct Case {
  std::uint64_t seed;
  testing::RandomTaskOptions options;
};

std::string describe(const Case& c) {
  const auto& o = c.options;
  return "seed " + std::to_string(c.seed) + " subtasks " + std::to_string(o.subtasks) + "+" +
         std::to_string(o.fixed_subtasks) + " nodes/subtask " + std::to_string(o.nodes_per_subtask) + " goto " +
         std::to_string(o.goto_probability) + (o.backward_gotos ? " backward" : " forward") +
         (o.conditions ? " when" : "") + (o.explicit_p ? " explicit-p" : "") +
         (o.allow_infeasible ? " may-be-infeasible" : " feasible");
}

// 240 tasks over a spread of options, small enough to enumerate every plan.
std::vector<Case> cases() {
  std::vector<Case> out;
  for (std::uint64_t seed = 1; seed <= 240; ++seed) {
    testing::RandomTaskOptions o;
    o.subtasks = 1 + static_cast<int>(seed % 7);               // 1..7 switchable
    o.fixed_subtasks = static_cast<int>(seed / 7 % 3);         // 0..2 fixed
    o.nodes_per_subtask = 1 + static_cast<int>(seed / 3 % 3);  // 1..3
    o.goto_probability = std::vector<double>{0.0, 0.3, 0.6, 0.9}[seed / 5 % 4];
    o.backward_gotos = seed % 4 != 0;
    o.conditions = seed % 5 != 0;
    o.explicit_p = seed % 6 != 0;
    o.allow_infeasible = seed % 3 != 0;
    out.push_back({seed, o});
  }
  return out;
}

std::uint64_t plan_count(const Task& task) { return std::uint64_t{1} << task.switchable().size(); }

// The plans to check on a task: all of them when there are few, else a sample.
std::vector<Plan> plans_to_check(const Task& task, std::uint64_t seed) {
  std::vector<Plan> plans;
  if (plan_count(task) <= 16) {
    for (std::uint64_t m = 0; m < plan_count(task); ++m) plans.push_back(testing::plan_of_mask(task, m));
    return plans;
  }
  std::mt19937_64 rng(seed);
  plans.push_back(all_manual_plan(task));
  plans.push_back(plan_with_autonomous(task, task.switchable()));
  for (int i = 0; i < 10; ++i) plans.push_back(testing::random_plan(task, rng));
  return plans;
}

// E(n | g) of §3 recomputed from the given node values; +inf when an outcome
// of positive probability has an infinite value.
double group_value(const Task& task, const Plan& plan, const Node& node, const Group& g,
                   const std::vector<double>& value) {
  double p = 1.0, cost = 0.0;
  int m = 0;
  if (node.subtask >= 0) {
    m = index_of(plan[node.subtask]);
    p = task.subtasks[node.subtask].modules[m]->p;
    cost = task.subtasks[node.subtask].modules[m]->cost;
  }
  double total = cost, success = 0.0;
  for (const Edge& e : g.edges) {
    const double q = g.explicit_p ? e.p[m] : p * e.share;
    success += q;
    if (q > 0.0) total += q * value[e.to];
  }
  const double fail = 1.0 - success;
  const FailureTransition& f = g.on_failure[m];
  if (fail > 0.0) total += fail * (f.cost + (f.goto_node == kNoNode ? 0.0 : value[f.goto_node]));
  return total;
}

bool enabled(const Group& g, const Plan& plan) {
  return std::all_of(g.when.begin(), g.when.end(), [&](const Condition& c) { return plan[c.subtask] == c.mode; });
}

// (a) E(G) = 0 and E(n) = min over enabled groups of E(n | g), the policy
// picks a minimising group, and following the policy ends the trial with
// positive probability from every feasible node (it is a proper policy).
void expect_solves_the_equations(const Task& task, const Plan& plan, const Evaluation& e) {
  EXPECT_EQ(e.node_costs[task.goal], 0.0);
  EXPECT_EQ(e.expected_cost, e.node_costs[task.start]);
  const int n = static_cast<int>(task.nodes.size());
  for (int i = 0; i < n; ++i) {
    if (i == task.goal) continue;
    const Node& node = task.nodes[i];
    double best = kInfeasible;
    bool any = false;
    for (const Group& g : node.groups) {
      if (!enabled(g, plan)) continue;
      any = true;
      best = std::min(best, group_value(task, plan, node, g, e.node_costs));
    }
    EXPECT_TRUE(near_relative(e.node_costs[i], best, kTolerance)) << "node " << node.id;
    if (!any) {
      EXPECT_EQ(e.node_groups[i], -1) << "dead end " << node.id;
    }
    if (e.node_costs[i] < kInfeasible) {
      const int g = e.node_groups[i];
      ASSERT_TRUE(g >= 0 && g < static_cast<int>(node.groups.size())) << node.id;
      EXPECT_TRUE(enabled(node.groups[g], plan)) << node.id;
      EXPECT_TRUE(
          near_relative(group_value(task, plan, node, node.groups[g], e.node_costs), e.node_costs[i], kTolerance))
          << "the policy's group at " << node.id;
    }
  }
  // Proper policy: backwards from the endings over the chosen groups.
  std::vector<std::uint8_t> ends(n, 0);
  ends[task.goal] = 1;
  for (bool grew = true; grew;) {
    grew = false;
    for (int i = 0; i < n; ++i) {
      if (ends[i] || !(e.node_costs[i] < kInfeasible)) continue;
      const Node& node = task.nodes[i];
      const Group& g = node.groups[e.node_groups[i]];
      const int m = node.subtask >= 0 ? index_of(plan[node.subtask]) : 0;
      const double p = node.subtask >= 0 ? task.subtasks[node.subtask].modules[m]->p : 1.0;
      double success = 0.0;
      bool reaches = false;
      for (const Edge& edge : g.edges) {
        const double q = g.explicit_p ? edge.p[m] : p * edge.share;
        success += q;
        reaches = reaches || (q > 0.0 && ends[edge.to]);
      }
      const int to = g.on_failure[m].goto_node;
      reaches = reaches || (success < 1.0 && (to == kNoNode || ends[to]));
      if (reaches) {
        ends[i] = 1;
        grew = true;
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    if (e.node_costs[i] < kInfeasible) {
      EXPECT_TRUE(ends[i]) << "the policy never ends from " << task.nodes[i].id;
    }
  }
}

class RandomTasks : public ::testing::Test {
 protected:
  const std::vector<Case> cases_ = cases();
};

TEST_F(RandomTasks, GeneratorIsDeterministicAndRoundTripsThroughYaml) {
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    const std::string yaml = testing::to_yaml(task);
    EXPECT_EQ(yaml, testing::to_yaml(testing::random_task(c.seed, c.options)));
    const Task parsed = testing::parse(yaml);  // valid: passes every rule of §2
    EXPECT_EQ(testing::to_yaml(parsed), yaml);
    ASSERT_EQ(parsed.switchable(), task.switchable());
    EXPECT_EQ(static_cast<int>(task.switchable().size()), c.options.subtasks);
    EXPECT_EQ(static_cast<int>(task.subtasks.size()), c.options.subtasks + c.options.fixed_subtasks);
    for (const Plan& plan : plans_to_check(task, c.seed)) {
      const Evaluation a = evaluate_plan(task, plan), b = evaluate_plan(parsed, plan);
      EXPECT_TRUE(near_relative(a.expected_cost, b.expected_cost, 1e-15));
      EXPECT_EQ(a.node_groups, b.node_groups);
    }
  }
}

TEST_F(RandomTasks, GeneratorHonoursItsOptions) {
  int infeasible = 0, loops = 0;
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    for (int i = 0; i < static_cast<int>(task.nodes.size()); ++i) {
      for (const Group& g : task.nodes[i].groups) {
        EXPECT_TRUE(c.options.conditions || g.when.empty());
        EXPECT_TRUE(c.options.explicit_p || !g.explicit_p);
        for (const Edge& e : g.edges) EXPECT_GT(e.to, i);
        for (const FailureTransition& f : g.on_failure) {
          if (f.goto_node == kNoNode) continue;
          EXPECT_TRUE(c.options.backward_gotos || f.goto_node > i);
          loops += f.goto_node <= i;
        }
      }
    }
    for (const Plan& plan : plans_to_check(task, c.seed)) {
      const bool feasible = evaluate_plan(task, plan).feasible();
      EXPECT_TRUE(c.options.allow_infeasible || feasible);
      infeasible += !feasible;
    }
  }
  // The corpus does exercise loops and infeasible plans.
  EXPECT_GT(loops, 1000);
  EXPECT_GT(infeasible, 100);
}

TEST_F(RandomTasks, GeneratorScales) {
  testing::RandomTaskOptions o;
  o.subtasks = 1000;
  o.nodes_per_subtask = 5;
  const Task task = testing::random_task(5, o);
  EXPECT_NEAR(static_cast<double>(task.nodes.size()), 1001 * 5, 10);
  EXPECT_NO_THROW(testing::parse(testing::to_yaml(task)));
}

TEST_F(RandomTasks, ValuesSolveTheEquationsAndMatchTheReferenceSolver) {
  int compared = 0;
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    for (const Plan& plan : plans_to_check(task, c.seed)) {
      const Evaluation e = evaluate_plan(task, plan);
      expect_solves_the_equations(task, plan, e);  // (a)
      const testing::ReferenceResult ref = testing::reference_solve(task, plan);
      EXPECT_TRUE(near_relative(e.expected_cost, ref.expected_cost, kTolerance));  // (b)
      for (std::size_t n = 0; n < task.nodes.size(); ++n) {
        EXPECT_TRUE(near_relative(e.node_costs[n], ref.node_costs[n], kTolerance)) << "node " << task.nodes[n].id;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 1000);
}

TEST_F(RandomTasks, IncrementalUpdatesMatchAFreshEvaluation) {  // (c)
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    const std::vector<int> switchable = task.switchable();
    std::mt19937_64 rng(c.seed);
    Evaluator evaluator(task);
    evaluator.evaluate(testing::random_plan(task, rng));
    for (int step = 0; step < 16; ++step) {
      const int s = switchable[rng() % switchable.size()];
      const Plan next = testing::flipped(evaluator.plan(), s);
      const Evaluation fresh = evaluate_plan(task, next);
      const std::vector<double> values = evaluator.node_costs();
      const std::vector<int> groups = evaluator.node_groups();
      const Plan plan = evaluator.plan();
      EXPECT_TRUE(near_relative(evaluator.try_flip(s), fresh.expected_cost, kTolerance));
      EXPECT_EQ(evaluator.node_costs(), values);
      EXPECT_EQ(evaluator.node_groups(), groups);
      EXPECT_EQ(evaluator.plan(), plan);
      EXPECT_TRUE(near_relative(evaluator.flip(s), fresh.expected_cost, kTolerance));
      EXPECT_EQ(evaluator.plan(), next);
      for (std::size_t n = 0; n < task.nodes.size(); ++n) {
        EXPECT_TRUE(near_relative(evaluator.node_costs()[n], fresh.node_costs[n], kTolerance))
            << "step " << step << " node " << task.nodes[n].id;
      }
    }
  }
}

// VAP+ prunes candidates with flip_lower_bound, so it must never exceed the
// cost the flip really gives, and it must know something on acyclic graphs.
TEST_F(RandomTasks, FlipLowerBoundNeverExceedsTheFlippedCost) {
  int informative = 0, compared = 0;
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    std::mt19937_64 rng(c.seed + 1);
    Evaluator evaluator(task);
    for (int round = 0; round < 4; ++round) {
      evaluator.evaluate(testing::random_plan(task, rng));
      for (int s : task.switchable()) {
        const double bound = evaluator.flip_lower_bound(s);
        const double cost = evaluator.try_flip(s);
        ++compared;
        if (bound > -kInfeasible) ++informative;
        EXPECT_TRUE(at_most(bound, cost, kTolerance)) << "subtask " << task.subtasks[s].id << " round " << round;
      }
    }
  }
  EXPECT_GT(compared, 1000);
  EXPECT_GT(informative, compared / 10);
}

TEST_F(RandomTasks, ExactOptimumIsTheBruteForceMinimumAndBoundsEveryLevel) {  // (d)
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    const Analysis a = analyze(task, {});
    ASSERT_TRUE(a.exact.has_value());
    EXPECT_EQ(a.exact->plans_evaluated, plan_count(task));
    double brute = kInfeasible;
    for (std::uint64_t m = 0; m < plan_count(task); ++m) {
      brute = std::min(brute, evaluate_plan(task, testing::plan_of_mask(task, m)).expected_cost);
    }
    EXPECT_TRUE(near_relative(a.exact->expected_cost, brute, kTolerance));
    EXPECT_TRUE(near_relative(evaluate_plan(task, plan_with_autonomous(task, a.exact->autonomous)).expected_cost,
                              a.exact->expected_cost, kTolerance));
    for (const LevelPlan& l : a.vap_plus.levels)
      EXPECT_TRUE(at_most(a.exact->expected_cost, l.expected_cost, kTolerance));
    for (const LevelPlan& l : a.vap_levels) EXPECT_TRUE(at_most(a.exact->expected_cost, l.expected_cost, kTolerance));
    // The Evaluator-level entry point agrees with analyze().
    Evaluator evaluator(task);
    const ExactOptimum direct = exact_optimum(task, evaluator);
    EXPECT_EQ(direct.autonomous, a.exact->autonomous);
    EXPECT_EQ(direct.plans_evaluated, a.exact->plans_evaluated);
  }
}

TEST_F(RandomTasks, VapPlusFlipsTheBestSubtaskAtEveryLevel) {  // (e)
  for (const Case& c : cases_) {
    SCOPED_TRACE(describe(c));
    const Task task = testing::random_task(c.seed, c.options);
    const std::vector<int> switchable = task.switchable();
    Evaluator evaluator(task);
    const VapPlus v = vap_plus(task, evaluator);
    ASSERT_EQ(v.levels.size(), switchable.size() + 1);
    EXPECT_TRUE(v.levels[0].autonomous.empty());
    EXPECT_EQ(v.levels[0].flipped, -1);
    for (std::size_t j = 0; j < v.levels.size(); ++j) {
      const VapPlusLevel& l = v.levels[j];
      EXPECT_EQ(l.level, static_cast<int>(j));
      EXPECT_TRUE(std::is_sorted(l.autonomous.begin(), l.autonomous.end()));
      EXPECT_TRUE(near_relative(
          l.expected_cost, evaluate_plan(task, plan_with_autonomous(task, l.autonomous)).expected_cost, kTolerance));
      if (j == 0) continue;
      // One more autonomous subtask than the level before: the flipped one.
      std::vector<int> expected = v.levels[j - 1].autonomous;
      ASSERT_EQ(std::count(expected.begin(), expected.end(), l.flipped), 0);
      ASSERT_NE(std::find(switchable.begin(), switchable.end(), l.flipped), switchable.end());
      expected.push_back(l.flipped);
      std::sort(expected.begin(), expected.end());
      EXPECT_EQ(l.autonomous, expected);
      // No candidate was cheaper; earlier candidates in file order were dearer.
      for (int s : switchable) {
        const std::vector<int>& before = v.levels[j - 1].autonomous;
        if (s == l.flipped || std::count(before.begin(), before.end(), s)) continue;
        std::vector<int> with = before;
        with.push_back(s);
        const double cost = evaluate_plan(task, plan_with_autonomous(task, with)).expected_cost;
        EXPECT_TRUE(at_most(l.expected_cost, cost, kTolerance)) << "level " << j << " candidate " << s;
        if (s < l.flipped && cost < kInfeasible) {
          EXPECT_FALSE(same_cost(cost, l.expected_cost)) << "tie at " << j;
        }
      }
    }
    // The optimal level: least cost, ties to the higher level.
    if (v.optimal_level < 0) {
      for (const VapPlusLevel& l : v.levels) EXPECT_EQ(l.expected_cost, kInfeasible);
      continue;
    }
    const double best = v.levels[v.optimal_level].expected_cost;
    EXPECT_LT(best, kInfeasible);
    for (const VapPlusLevel& l : v.levels) {
      if (l.level > v.optimal_level) {
        EXPECT_TRUE(l.expected_cost > best && !same_cost(l.expected_cost, best));
      }
      if (l.level < v.optimal_level) {
        EXPECT_TRUE(l.expected_cost >= best || same_cost(l.expected_cost, best));
      }
    }
  }
}

}  // namespace
}  // namespace vap::planner
