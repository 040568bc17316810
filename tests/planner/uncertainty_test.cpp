// predicted_cost_interval (docs/uncertainty.md): checked against exact
// distributions computed here independently of the code under test: a module
// retried until it succeeds costs E = c / p, so with a fixed cost the
// interval's ends are c over the Beta posterior's quantiles; a module whose
// failure ends the trial costs E = c whatever p is, so the interval is that of
// the (truncated) normal sampling distribution of the mean cost.
#include "planner/uncertainty.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "planner/evaluator.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

using testing::chain_yaml;
using testing::evidence;
using testing::node_evidence;
using testing::parse;

// One manual module retried in place until it succeeds: E = c / p.
Task retry_task() {
  return parse(chain_yaml("  - id: a\n    manual: {p: 0.5, cost: 1}\n", {{"a", "{cost: 0, goto: A}"}}));
}
// One module whose failure ends the trial: E = c, whatever p is.
Task one_shot_task() { return parse(chain_yaml("  - id: a\n    manual: {p: 0.5, cost: 1}\n", {{"a"}})); }

// The regularised incomplete beta function for whole a and b:
// I_x(a, b) = P(Binomial(a + b - 1, x) >= a).
double beta_cdf(double x, int a, int b) {
  const int m = a + b - 1;
  double sum = 0.0;
  for (int j = a; j <= m; ++j) {
    sum += std::exp(std::lgamma(m + 1.0) - std::lgamma(j + 1.0) - std::lgamma(m - j + 1.0) + j * std::log(x) +
                    (m - j) * std::log1p(-x));
  }
  return sum;
}

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// The x in [lo, hi] with cdf(x) = q, by bisection (cdf increasing).
template <class Cdf>
double invert(Cdf cdf, double q, double lo, double hi) {
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

UncertaintyOptions draws(int samples, std::uint64_t seed = 1) {
  UncertaintyOptions o;
  o.samples = samples;
  o.seed = seed;
  return o;
}

TEST(PredictedCostInterval, RetriedModuleMatchesTheExactDistributionOfCOverP) {
  const Task task = retry_task();
  const Plan plan = all_manual_plan(task);
  // 15 successes, 5 failures, every run 4 s: p ~ Beta(16, 6), E = 4 / p.
  const CostInterval c =
      predicted_cost_interval(task, plan, {evidence("a", Mode::Manual, 20, 5, 4.0, 0.0)}, draws(20000));
  EXPECT_DOUBLE_EQ(c.point, 4.0 / 0.75);
  EXPECT_EQ(c.samples, 20000);
  EXPECT_EQ(c.infeasible, 0);
  auto cdf = [](double x) { return beta_cdf(x, 16, 6); };
  const double p_high = invert(cdf, 0.975, 0.0, 1.0), p_low = invert(cdf, 0.025, 0.0, 1.0);
  EXPECT_NEAR(c.low, 4.0 / p_high, 0.02);
  EXPECT_NEAR(c.high, 4.0 / p_low, 0.06);
  // The exact probability of the interval: E in [low, high] iff p in [4/high, 4/low].
  const double coverage = cdf(4.0 / c.low) - cdf(4.0 / c.high);
  EXPECT_NEAR(coverage, 0.95, 0.008);
}

TEST(PredictedCostInterval, CostOnlyModuleMatchesTheNormalSamplingDistribution) {
  const Task task = one_shot_task();
  const Plan plan = all_manual_plan(task);
  // Mean 10 s, SD 4 s over 16 runs: standard error 1 s.
  const CostInterval c =
      predicted_cost_interval(task, plan, {evidence("a", Mode::Manual, 16, 4, 10.0, 4.0)}, draws(20000));
  EXPECT_DOUBLE_EQ(c.point, 10.0);
  EXPECT_NEAR(c.low, 10.0 - 1.959964, 0.08);
  EXPECT_NEAR(c.high, 10.0 + 1.959964, 0.08);
}

TEST(PredictedCostInterval, MeanCostIsTruncatedAtZero) {
  const Task task = one_shot_task();
  // Mean 0.5 s, standard error 2 s: Normal(0.5, 2) conditioned on >= 0.
  const CostInterval c =
      predicted_cost_interval(task, all_manual_plan(task), {evidence("a", Mode::Manual, 4, 0, 0.5, 4.0)}, draws(20000));
  const double below_zero = normal_cdf(-0.25);
  auto cdf = [&](double x) { return (normal_cdf((x - 0.5) / 2.0) - below_zero) / (1.0 - below_zero); };
  EXPECT_GE(c.low, 0.0);
  EXPECT_NEAR(c.low, invert(cdf, 0.025, 0.0, 20.0), 0.02);
  EXPECT_NEAR(c.high, invert(cdf, 0.975, 0.0, 20.0), 0.15);
}

TEST(PredictedCostInterval, ShrinksWithTheNumberOfRunsAndContainsThePoint) {
  const Task task = retry_task();
  const Plan plan = all_manual_plan(task);
  std::vector<double> widths;
  for (int n : {8, 32, 128, 512}) {
    const CostInterval c = predicted_cost_interval(task, plan, {evidence("a", Mode::Manual, n, n / 4, 4.0, 1.0)});
    EXPECT_LE(c.low, c.point) << n;
    EXPECT_GE(c.high, c.point) << n;
    widths.push_back(c.high - c.low);
  }
  for (std::size_t i = 1; i < widths.size(); ++i) EXPECT_LT(widths[i], widths[i - 1]) << i;
  // Four times the runs, half the width (both spreads fall as 1 / sqrt(n)).
  EXPECT_NEAR(widths[3] / widths[2], 0.5, 0.1);
}

TEST(PredictedCostInterval, TheSameSeedGivesTheSameInterval) {
  const Task task = retry_task();
  const Plan plan = all_manual_plan(task);
  const std::vector<ModuleEstimate> e{evidence("a", Mode::Manual, 10, 3, 4.0, 1.5)};
  const CostInterval a = predicted_cost_interval(task, plan, e, draws(500, 7));
  const CostInterval b = predicted_cost_interval(task, plan, e, draws(500, 7));
  const CostInterval other = predicted_cost_interval(task, plan, e, draws(500, 8));
  EXPECT_EQ(a.low, b.low);
  EXPECT_EQ(a.high, b.high);
  EXPECT_NE(a.low, other.low);
  EXPECT_NE(a.high, other.high);
}

TEST(PredictedCostInterval, WithoutEvidenceTheTaskValuesStand) {
  const Task task = retry_task();
  const CostInterval c = predicted_cost_interval(task, all_manual_plan(task), {});
  EXPECT_DOUBLE_EQ(c.point, 2.0);  // 1 / 0.5
  EXPECT_DOUBLE_EQ(c.low, 2.0);
  EXPECT_DOUBLE_EQ(c.high, 2.0);
  EXPECT_EQ(c.fixed_cost, 0);
}

TEST(PredictedCostInterval, OneRunHoldsTheCostFixed) {
  const Task task = one_shot_task();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const CostInterval c =
      predicted_cost_interval(task, all_manual_plan(task), {evidence("a", Mode::Manual, 1, 0, 7.0, nan)});
  EXPECT_EQ(c.fixed_cost, 1);
  EXPECT_DOUBLE_EQ(c.low, 7.0);
  EXPECT_DOUBLE_EQ(c.high, 7.0);
}

TEST(PredictedCostInterval, SharesOfBeingCheapestComeFromTheSameDraws) {
  const Task task =
      parse(chain_yaml("  - id: a\n    autonomous: {p: 0.5, cost: 1}\n    manual: {p: 0.5, cost: 1}\n", {{"a"}}));
  const std::vector<Plan> plans{plan_with_autonomous(task, {0}), all_manual_plan(task)};
  // Far apart: the autonomous module is always cheaper.
  std::vector<CostInterval> c = predicted_cost_intervals(
      task, plans, {evidence("a", Mode::Autonomous, 10, 0, 1.0, 0.5), evidence("a", Mode::Manual, 10, 0, 10.0, 0.5)});
  ASSERT_EQ(c.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].p_best, 1.0);
  EXPECT_DOUBLE_EQ(c[1].p_best, 0.0);
  EXPECT_DOUBLE_EQ(c[1].point, 10.0);
  // Equal means and spreads: each is cheapest about half the time.
  c = predicted_cost_intervals(
      task, plans, {evidence("a", Mode::Autonomous, 10, 0, 5.0, 1.0), evidence("a", Mode::Manual, 10, 0, 5.0, 1.0)},
      draws(4000));
  EXPECT_NEAR(c[0].p_best, 0.5, 0.05);
  EXPECT_DOUBLE_EQ(c[0].p_best + c[1].p_best, 1.0);
}

TEST(PredictedCostInterval, BadInputIsRefused) {
  const Task task = retry_task();
  const Plan plan = all_manual_plan(task);
  const ModuleEstimate good = evidence("a", Mode::Manual, 10, 2, 4.0, 1.0);
  auto refused = [&](const std::vector<ModuleEstimate>& e, const UncertaintyOptions& o, const Plan& p) {
    try {
      predicted_cost_interval(task, p, e, o);
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  UncertaintyOptions o;
  o.samples = 99;
  EXPECT_NE(refused({good}, o, plan).find("samples must be at least 100"), std::string::npos);
  for (double level : {0.0, 1.0, -0.5, std::nan("")}) {
    o = {};
    o.level = level;
    EXPECT_NE(refused({good}, o, plan).find("level must be inside (0, 1)"), std::string::npos) << level;
  }
  EXPECT_NE(refused({evidence("zz", Mode::Manual, 10, 2, 4.0, 1.0)}, {}, plan).find("no subtask 'zz'"),
            std::string::npos);
  EXPECT_NE(refused({evidence("a", Mode::Autonomous, 10, 2, 4.0, 1.0)}, {}, plan).find("no 'a' autonomous module"),
            std::string::npos);
  EXPECT_NE(refused({good, good}, {}, plan).find("'a' manual twice"), std::string::npos);
  ModuleEstimate bad = good;
  bad.failures = 11;
  EXPECT_NE(refused({bad}, {}, plan).find("11 failures in 10 runs"), std::string::npos);
  bad = good;
  bad.cost = -1.0;
  EXPECT_NE(refused({bad}, {}, plan).find("invalid cost"), std::string::npos);
  EXPECT_NE(refused({good}, {}, Plan{}).find("the plan has 0 modes"), std::string::npos);
  EXPECT_NE(refused({good}, {}, Plan{Mode::Autonomous}).find("runs 'a' autonomous"), std::string::npos);
}

// ---- Node evidence (estimate_nodes, written as explicit edge p)

// Subtask a at A1 and then at A2, each retried in place, with explicit edge
// p: E = 1 / p1 + 1 / p2 with the cost of 1 s held fixed.
Task two_node_task() {
  return parse(testing::task_yaml("  - id: a\n    manual: {p: 0.5, cost: 1}\n",
                                  "    - {id: S, next: [{to: A1}]}\n"
                                  "    - {id: A1, subtask: a, next: [{to: A2, p: {manual: 0.75}}], "
                                  "on_failure: {cost: 0, goto: A1}}\n"
                                  "    - {id: A2, subtask: a, next: [{to: G, p: 0.5}], "
                                  "on_failure: {cost: 0, goto: A2}}\n"
                                  "    - {id: G}\n"));
}

TEST(PredictedCostInterval, NodeEvidenceDrawsTheNodesEdgesFromTheirPosterior) {
  const Task task = two_node_task();
  const Plan plan = all_manual_plan(task);
  // 15 successes, 5 failures at A1: p1 ~ Beta(16, 6); A2 has no node evidence and keeps 0.5.
  const CostInterval c = predicted_cost_interval(task, plan, {evidence("a", Mode::Manual, 40, 10, 1.0, 0.0)},
                                                 draws(20000), {node_evidence("A1", "a", Mode::Manual, 20, 5)});
  EXPECT_DOUBLE_EQ(c.point, 1.0 / 0.75 + 2.0);
  auto cdf = [](double x) { return beta_cdf(x, 16, 6); };
  EXPECT_NEAR(c.low, 1.0 / invert(cdf, 0.975, 0.0, 1.0) + 2.0, 0.005);
  EXPECT_NEAR(c.high, 1.0 / invert(cdf, 0.025, 0.0, 1.0) + 2.0, 0.015);
  // Without node evidence A1's edge (0.75, the module's point p, as
  // write_estimates_into writes it) follows the module's Beta(31, 11); A2's
  // 0.5 is the author's and stays.
  const CostInterval pooled =
      predicted_cost_interval(task, plan, {evidence("a", Mode::Manual, 40, 10, 1.0, 0.0)}, draws(20000));
  auto module_cdf = [](double x) { return beta_cdf(x, 31, 11); };
  EXPECT_NEAR(pooled.low, 1.0 / invert(module_cdf, 0.975, 0.0, 1.0) + 2.0, 0.005);
  EXPECT_NEAR(pooled.high, 1.0 / invert(module_cdf, 0.025, 0.0, 1.0) + 2.0, 0.01);
}

TEST(PredictedCostInterval, NodeEvidenceWidensTheIntervalWhereNodesDiffer) {
  // a runs at A1 or A2, a failure restarts; estimated 0.6 at A1, 0.9 at A2
  // (written as the edges' p), pooled 0.75.
  const Task task = parse(testing::task_yaml(
      "  - id: a\n    manual: {p: 0.75, cost: 4}\n",
      "    - {id: S, next: [{to: A1}, {to: A2}]}\n"
      "    - {id: A1, subtask: a, next: [{to: G, p: 0.6}], on_failure: {cost: 3, goto: S}}\n"
      "    - {id: A2, subtask: a, next: [{to: G, p: 0.9}], on_failure: {cost: 3, goto: S}}\n    - {id: G}\n"));
  const Plan plan = all_manual_plan(task);
  const std::vector<ModuleEstimate> pooled{evidence("a", Mode::Manual, 20, 5, 4.0, 1.0)};
  const std::vector<NodeEstimate> nodes{node_evidence("A1", "a", Mode::Manual, 10, 4),
                                        node_evidence("A2", "a", Mode::Manual, 10, 1)};
  const CostInterval without = predicted_cost_interval(task, plan, pooled, draws(4000));
  const CostInterval with = predicted_cost_interval(task, plan, pooled, draws(4000), nodes);
  EXPECT_DOUBLE_EQ(with.point, without.point);
  EXPECT_GT(with.high - with.low, 2.0 * (without.high - without.low));
}

// A2's group of two edges was written at p = 0 (node evidence 0 of 3): a
// draw splits its Beta(1, 4) p equally over them. A1's group sums to 0.9, not
// its node's point 0.5: the author's transition model, never drawn. So
// E = 1 / 0.9 + 0.45 / 0.9 x 1 / p2 (A1 retried until it succeeds, then A2
// half the time).
TEST(PredictedCostInterval, NodeEvidenceAtZeroSplitsEquallyAndLeavesTheAuthorsGroups) {
  const Task task = parse(testing::task_yaml(
      "  - id: a\n    manual: {p: 0.5, cost: 1}\n",
      "    - {id: S, next: [{to: A1}]}\n"
      "    - {id: A1, subtask: a, next: [{edges: [{to: A2, p: 0.45}, {to: G, p: 0.45}]}], "
      "on_failure: {cost: 0, goto: A1}}\n"
      "    - {id: A2, subtask: a, next: [{edges: [{to: G, p: 0}, {to: G, p: 0}]}], on_failure: {cost: 0, goto: A2}}\n"
      "    - {id: G}\n"));
  const CostInterval c = predicted_cost_interval(
      task, all_manual_plan(task), {}, draws(20000),
      {node_evidence("A1", "a", Mode::Manual, 2, 1), node_evidence("A2", "a", Mode::Manual, 3, 3)});
  EXPECT_EQ(c.infeasible, 0);  // A2's edges take the drawn p, not 0
  // Beta(1, 4): the quantile u is 1 - (1 - u)^(1/4).
  auto cost = [](double p2) { return 1.0 / 0.9 + 0.5 / p2; };
  EXPECT_NEAR(c.low, cost(1.0 - std::pow(0.025, 0.25)), 0.01);
  EXPECT_NEAR(c.high / cost(1.0 - std::pow(0.975, 0.25)), 1.0, 0.1);
}

TEST(PredictedCostInterval, BadNodeEvidenceIsRefused) {
  const Task task = two_node_task();
  const Plan plan = all_manual_plan(task);
  auto refused = [&](const std::vector<NodeEstimate>& nodes) {
    try {
      predicted_cost_interval(task, plan, {}, {}, nodes);
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  const NodeEstimate good = node_evidence("A1", "a", Mode::Manual, 10, 2);
  EXPECT_EQ(refused({good}), "accepted");
  EXPECT_NE(refused({node_evidence("Q", "a", Mode::Manual, 10, 2)}).find("no node 'Q'"), std::string::npos);
  EXPECT_NE(refused({node_evidence("S", "a", Mode::Manual, 10, 2)}).find("node 'S' does not run subtask 'a'"),
            std::string::npos);
  EXPECT_NE(refused({node_evidence("A1", "a", Mode::Autonomous, 10, 2)}).find("no 'a' autonomous module"),
            std::string::npos);
  EXPECT_NE(refused({good, good}).find("node 'A1' manual twice"), std::string::npos);
  NodeEstimate bad = good;
  bad.failures = 11;
  EXPECT_NE(refused({bad}).find("11 failures in 10 runs"), std::string::npos);
}

}  // namespace
}  // namespace vap::planner
