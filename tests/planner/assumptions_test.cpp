// check_assumptions and Fisher's exact test (docs/uncertainty.md). The
// p-values are worked out by hand from the hypergeometric distribution.
#include "planner/assumptions.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace vap::planner {
namespace {

using testing::chain_yaml;
using testing::parse;

TEST(FisherExact, TextbookTables) {
  // Fisher's tea-tasting table: P(x) = C(4,x) C(4,4-x) / C(8,4) = {1, 16, 36, 16, 1} / 70;
  // tables at most as likely as x = 3: 1 + 16 + 16 + 1 = 34.
  EXPECT_NEAR(fisher_exact_two_sided(3, 1, 1, 3), 34.0 / 70.0, 1e-12);
  // Perfect separation of 6 and 6: the two extreme tables, each 1 / C(12, 6).
  EXPECT_NEAR(fisher_exact_two_sided(6, 0, 0, 6), 2.0 / 924.0, 1e-12);
  // Rows 10 and 14, columns 12 and 12: P(x) = C(10,x) C(14,12-x) / C(24,12), C(24,12) = 2704156.
  // Observed x = 1: 10 * 364 = 3640. No more likely: x = 0 (91), 1 (3640), 9 (3640), 10 (91).
  EXPECT_NEAR(fisher_exact_two_sided(1, 9, 11, 3), 7462.0 / 2704156.0, 1e-12);  // 0.002759
  // Any table with an empty margin has one possible table.
  EXPECT_DOUBLE_EQ(fisher_exact_two_sided(0, 0, 3, 4), 1.0);
  EXPECT_DOUBLE_EQ(fisher_exact_two_sided(2, 2, 2, 2), 1.0);
  EXPECT_THROW(fisher_exact_two_sided(-1, 0, 0, 0), std::invalid_argument);
}

// Two switchable subtasks a then b; a's failure resets to S, b's is retried in place.
Task two_step_task() {
  return parse(
      chain_yaml("  - id: a\n    autonomous: {p: 0.9, cost: 1}\n    manual: {p: 0.8, cost: 2}\n"
                 "  - id: b\n    autonomous: {p: 0.9, cost: 1}\n    manual: {p: 0.8, cost: 2}\n",
                 {{"a", "{cost: 1, goto: S}"}, {"b", "{cost: 0, goto: B}"}}));
}

ModuleRun run(const std::string& subtask, Mode mode, ModuleOutcome outcome = ModuleOutcome::Success) {
  return ModuleRun{subtask, mode, outcome, 1.0, ""};
}

TrialRecord trial(std::vector<ModuleRun> runs, TrialOutcome outcome = TrialOutcome::Success) {
  TrialRecord t;
  t.runs = std::move(runs);
  t.outcome = outcome;
  return t;
}

std::vector<const TrialRecord*> pointers(const std::vector<TrialRecord>& trials) {
  std::vector<const TrialRecord*> out;
  for (const TrialRecord& t : trials) out.push_back(&t);
  return out;
}

const ModeContextTest& context_of(const AssumptionReport& r, const std::string& subtask, Mode mode) {
  for (const ModeContextTest& t : r.mode_context) {
    if (t.subtask == subtask && t.mode == mode) return t;
  }
  throw std::runtime_error("no test for " + subtask);
}

TEST(CheckAssumptions, ModeContextTablesCountTheModuleBefore) {
  constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
  std::vector<TrialRecord> trials;
  // b manual always succeeds after a manual; after a autonomous it fails
  // first, then succeeds on the retry, 8 times each.
  for (int i = 0; i < 8; ++i) {
    trials.push_back(trial({run("a", M), run("b", M)}));
    trials.push_back(trial({run("a", A), run("b", M, ModuleOutcome::SoftError), run("b", M)}));
  }
  // Not counted: an aborted trial, and b right after a hard fault (a reset).
  trials.push_back(trial({run("a", A), run("b", M, ModuleOutcome::SoftError)}, TrialOutcome::Aborted));
  trials.push_back(trial({run("a", A, ModuleOutcome::HardFault), run("b", M)}));
  const AssumptionReport r = check_assumptions(two_step_task(), pointers(trials));

  // Task order, autonomous before manual; every module of the task.
  ASSERT_EQ(r.mode_context.size(), 4u);
  EXPECT_EQ(r.mode_context[0].subtask, "a");
  EXPECT_EQ(r.mode_context[0].mode, A);
  EXPECT_EQ(r.mode_context[3].subtask, "b");
  EXPECT_EQ(r.mode_context[3].mode, M);

  const ModeContextTest& b = context_of(r, "b", M);
  EXPECT_EQ(b.after_manual_success, 8);
  EXPECT_EQ(b.after_manual_failure, 0);
  // The soft-error retry keeps the context of the attempt it repeats.
  EXPECT_EQ(b.after_autonomous_success, 8);
  EXPECT_EQ(b.after_autonomous_failure, 8);
  EXPECT_TRUE(b.testable);
  // [[8, 0], [8, 8]]: P(x) = C(8,x) C(16,16-x) / C(24,16), C(24,16) = 735471; observed
  // x = 8: 12870; no more likely: x = 0 (1), 1 (128), 2 (3360), 8 (12870).
  EXPECT_NEAR(b.p_value, 16359.0 / 735471.0, 1e-12);  // 0.0222
  EXPECT_TRUE(b.violated);

  // a is always first in its trial: no context, not testable.
  EXPECT_FALSE(context_of(r, "a", A).testable);
  EXPECT_EQ(context_of(r, "a", A).after_manual_success + context_of(r, "a", A).after_autonomous_success, 0);
  EXPECT_DOUBLE_EQ(context_of(r, "a", A).p_value, 1.0);

  const std::vector<std::string> v = r.violations();
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].rfind("b (manual): success depends on the mode before it", 0), 0u) << v[0];
}

TEST(CheckAssumptions, IndependentOutcomesAreNotFlagged) {
  constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
  std::vector<TrialRecord> trials;
  for (int i = 0; i < 4; ++i) {
    trials.push_back(trial({run("a", M), run("b", A)}));
    trials.push_back(trial({run("a", A), run("b", A)}));
  }
  trials.push_back(trial({run("a", M), run("b", A, ModuleOutcome::SoftError), run("b", A)}));
  trials.push_back(trial({run("a", A), run("b", A, ModuleOutcome::SoftError), run("b", A)}));
  const AssumptionReport r = check_assumptions(two_step_task(), pointers(trials));
  const ModeContextTest& b = context_of(r, "b", A);
  EXPECT_TRUE(b.testable);
  EXPECT_DOUBLE_EQ(b.p_value, 1.0);  // [[5, 1], [5, 1]]: the observed table is the likeliest
  EXPECT_FALSE(b.violated);
  EXPECT_TRUE(r.violations().empty());
}

// A module that fails the same way again after the reset (3 trials: three
// hard faults, then success) against first tries that mostly succeed.
TEST(CheckAssumptions, RetriesThatFailMoreThanFirstTriesAreFlagged) {
  constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
  std::vector<TrialRecord> trials;
  for (int i = 0; i < 12; ++i) trials.push_back(trial({run("a", A), run("b", M)}));
  for (int i = 0; i < 3; ++i) {
    trials.push_back(trial({run("a", A, ModuleOutcome::HardFault), run("a", A, ModuleOutcome::HardFault),
                            run("a", A, ModuleOutcome::HardFault), run("a", A), run("b", M)}));
  }
  const AssumptionReport r = check_assumptions(two_step_task(), pointers(trials));
  ASSERT_EQ(r.retries.size(), 4u);
  const RetryTest& a = r.retries[0];
  EXPECT_EQ(a.subtask, "a");
  EXPECT_EQ(a.mode, A);
  EXPECT_EQ(a.first_success, 12);
  EXPECT_EQ(a.first_failure, 3);
  EXPECT_EQ(a.retry_success, 3);
  EXPECT_EQ(a.retry_failure, 6);
  ASSERT_TRUE(a.testable);
  // [[12, 3], [3, 6]]: P(x) = C(15,x) C(9,15-x) / C(24,15), C(24,15) = 1307504; observed
  // x = 12: 455 * 84 = 38220; no more likely: x = 6 (5005), 12, 13 (3780), 14 (135), 15 (1).
  EXPECT_NEAR(a.p_value, 47141.0 / 1307504.0, 1e-12);  // 0.0361
  EXPECT_TRUE(a.violated);
  EXPECT_FALSE(r.retries[3].testable);  // b (manual) never faulted: no retry
  const std::vector<std::string> v = r.violations();
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].rfind("a (autonomous): retries after a hard fault succeed less often than first tries", 0), 0u)
      << v[0];
}

TEST(CheckAssumptions, FailureKindsMustBeTheOnesTheTaskModels) {
  constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
  // a's failures go back to S (hard faults); b's are retried in place (soft errors).
  const std::vector<TrialRecord> trials{
      trial({run("a", A, ModuleOutcome::SoftError), run("a", A), run("b", M, ModuleOutcome::HardFault)}),
      trial({run("a", M, ModuleOutcome::HardFault), run("a", M), run("b", A, ModuleOutcome::SoftError), run("b", A)}),
  };
  const AssumptionReport r = check_assumptions(two_step_task(), pointers(trials));
  ASSERT_EQ(r.failure_model.size(), 4u);
  const FailureModelCheck& a_auto = r.failure_model[0];
  EXPECT_EQ(a_auto.subtask, "a");
  EXPECT_EQ(a_auto.soft_errors, 1);
  EXPECT_TRUE(a_auto.violated);
  EXPECT_NE(a_auto.message.find("models its failures only as hard faults"), std::string::npos) << a_auto.message;
  const FailureModelCheck& a_manual = r.failure_model[1];
  EXPECT_EQ(a_manual.hard_faults, 1);
  EXPECT_FALSE(a_manual.violated);
  EXPECT_TRUE(a_manual.message.empty());
  const FailureModelCheck& b_auto = r.failure_model[2];
  EXPECT_EQ(b_auto.soft_errors, 1);
  EXPECT_FALSE(b_auto.violated);
  const FailureModelCheck& b_manual = r.failure_model[3];
  EXPECT_EQ(b_manual.hard_faults, 1);
  EXPECT_TRUE(b_manual.violated);
  EXPECT_NE(b_manual.message.find("models its failures only as soft errors"), std::string::npos) << b_manual.message;

  const std::vector<std::string> v = r.violations();
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].rfind("a (autonomous): 1 soft errors", 0), 0u) << v[0];
  EXPECT_EQ(v[1].rfind("b (manual): 1 hard faults", 0), 0u) << v[1];
}

TEST(CheckAssumptions, BadAlphaIsRefused) {
  EXPECT_THROW(check_assumptions(two_step_task(), {}, SoftErrors::Fail, 0.0), std::invalid_argument);
  EXPECT_THROW(check_assumptions(two_step_task(), {}, SoftErrors::Fail, 1.0), std::invalid_argument);
}

TEST(CheckAssumptions, UnderFoldASoftErrorAndItsRetryAreOneExecution) {
  constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
  // a models its failures as hard faults only. Two of its soft errors are
  // retried in place (folded); the last one ends the trial with no retry.
  const std::vector<TrialRecord> trials{
      trial({run("a", A, ModuleOutcome::SoftError), run("a", A), run("b", M)}),
      trial({run("a", A, ModuleOutcome::SoftError), run("a", A, ModuleOutcome::SoftError), run("a", A),
             run("b", M)}),
      trial({run("a", A), run("b", M), run("a", A, ModuleOutcome::SoftError)}),
  };
  const AssumptionReport fail = check_assumptions(two_step_task(), pointers(trials));
  EXPECT_EQ(fail.failure_model[0].soft_errors, 4);
  EXPECT_EQ(fail.failure_model[0].folded, 0);
  EXPECT_TRUE(fail.failure_model[0].violated);

  const AssumptionReport fold = check_assumptions(two_step_task(), pointers(trials), SoftErrors::Fold);
  const FailureModelCheck& a = fold.failure_model[0];
  EXPECT_EQ(a.subtask, "a");
  EXPECT_EQ(a.folded, 3);
  EXPECT_EQ(a.soft_errors, 1);  // the one no retry followed is still a failure the task does not model
  EXPECT_TRUE(a.violated);
  EXPECT_NE(a.message.find("1 soft errors"), std::string::npos) << a.message;
  // The folded runs are what the other tests count: b (manual) ran after an
  // autonomous a three times, and every time with success.
  const ModeContextTest& b = fold.mode_context[3];
  EXPECT_EQ(b.subtask, "b");
  EXPECT_EQ(b.after_autonomous_success, 3);
  EXPECT_EQ(b.after_autonomous_failure, 0);
}

TEST(CheckAssumptions, UnderFoldRetriedSoftErrorsAreNoViolation) {
  constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
  const std::vector<TrialRecord> trials{
      trial({run("a", A, ModuleOutcome::SoftError), run("a", A), run("b", M)}),
  };
  const AssumptionReport fold = check_assumptions(two_step_task(), pointers(trials), SoftErrors::Fold);
  EXPECT_EQ(fold.failure_model[0].folded, 1);
  EXPECT_EQ(fold.failure_model[0].soft_errors, 0);
  EXPECT_FALSE(fold.failure_model[0].violated);
  EXPECT_TRUE(fold.violations().empty());
}

// a and b in either order (two model-II groups at S), and a third branch
// that runs a alone: a runs at three nodes, b at two.
Task branching_task() {
  return parse(R"(format: vap-task/1
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.8, cost: 2}
  - id: b
    manual: {p: 0.8, cost: 2}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next: [{to: a_first}, {to: b_first}, {to: a_alone}]
    - {id: a_first, subtask: a, next: [{to: b_second}], on_failure: {goto: S}}
    - {id: b_second, subtask: b, next: [{to: G}], on_failure: {goto: S}}
    - {id: b_first, subtask: b, next: [{to: a_second}], on_failure: {goto: S}}
    - {id: a_second, subtask: a, next: [{to: G}], on_failure: {goto: S}}
    - {id: a_alone, subtask: a, next: [{to: G}], on_failure: {goto: S}}
    - id: G
)");
}

ModuleRun run_at(const std::string& node, const std::string& subtask, Mode mode,
                 ModuleOutcome outcome = ModuleOutcome::Success) {
  ModuleRun r = run(subtask, mode, outcome);
  r.node = node;
  return r;
}

const NodeTest& node_test_of(const AssumptionReport& r, const std::string& subtask, Mode mode) {
  for (const NodeTest& t : r.nodes) {
    if (t.subtask == subtask && t.mode == mode) return t;
  }
  throw std::runtime_error("no node test for " + subtask);
}

TEST(CheckAssumptions, NodeTestComparesTheNodesWhereASubtaskRuns) {
  constexpr Mode M = Mode::Manual;
  std::vector<TrialRecord> trials;
  // Manual a fails 6 times in 10 before b and never after it.
  for (int i = 0; i < 10; ++i) {
    const ModuleOutcome first = i < 6 ? ModuleOutcome::HardFault : ModuleOutcome::Success;
    trials.push_back(trial({run_at("a_first", "a", M, first), run_at("b_first", "b", M), run_at("a_second", "a", M)}));
  }
  // Not counted: an aborted trial, and a run recorded without a node of the task.
  trials.push_back(trial({run_at("a_first", "a", M, ModuleOutcome::HardFault)}, TrialOutcome::Aborted));
  trials.push_back(trial({run_at("", "a", M, ModuleOutcome::HardFault)}));
  const AssumptionReport r = check_assumptions(branching_task(), pointers(trials));
  ASSERT_EQ(r.nodes.size(), 3u);  // a autonomous, a manual, b manual: subtasks at two or more nodes
  const NodeTest& a = node_test_of(r, "a", M);
  ASSERT_EQ(a.nodes.size(), 3u);
  EXPECT_EQ(a.nodes[0].node, "a_first");
  EXPECT_EQ(a.nodes[0].success, 4);
  EXPECT_EQ(a.nodes[0].failure, 6);
  EXPECT_EQ(a.nodes[1].node, "a_second");
  EXPECT_EQ(a.nodes[1].success, 10);
  EXPECT_EQ(a.nodes[2].success + a.nodes[2].failure, 0);
  EXPECT_TRUE(a.testable);
  // Two nodes with runs: the table [[4, 6], [10, 0]], rows 10 and 10, 14 successes:
  // P(x) = C(10,x) C(10,14-x) / C(20,14); x = 4 and x = 10 are the two tables of 210 / 38760.
  EXPECT_NEAR(a.p_value, 420.0 / 38760.0, 1e-12);
  EXPECT_TRUE(a.violated);
  EXPECT_FALSE(node_test_of(r, "a", Mode::Autonomous).testable);
  const NodeTest& b = node_test_of(r, "b", M);
  EXPECT_FALSE(b.testable);  // b ran only at b_first
  EXPECT_DOUBLE_EQ(b.p_value, 1.0);
  const std::vector<std::string> v = r.violations();
  ASSERT_EQ(v.size(), 1u);
  EXPECT_NE(v[0].find("a (manual): success depends on the node it runs at"), std::string::npos) << v[0];
  EXPECT_NE(v[0].find("a_first 4/10, a_second 10/10, a_alone 0/0"), std::string::npos) << v[0];
}

TEST(CheckAssumptions, NodeTestWithThreeNodesCorrectsForItsThreeTables) {
  constexpr Mode M = Mode::Manual;
  std::vector<TrialRecord> trials;
  for (int i = 0; i < 10; ++i) {
    const ModuleOutcome first = i < 6 ? ModuleOutcome::HardFault : ModuleOutcome::Success;
    trials.push_back(trial({run_at("a_first", "a", M, first), run_at("b_first", "b", M), run_at("a_second", "a", M)}));
    trials.push_back(trial({run_at("a_alone", "a", M)}));
  }
  const NodeTest& a = node_test_of(check_assumptions(branching_task(), pointers(trials)), "a", M);
  // a_first against the rest: [[4, 6], [20, 0]], rows 10 and 20, 24 successes:
  // P(x) = C(10,x) C(20,24-x) / C(30,24) = C(10,x) C(20,24-x) / 593775; x = 4 alone is
  // no more likely than 210 / 593775. The other two tables are far weaker (44010 / 593775),
  // so p = 3 x 210 / 593775.
  EXPECT_NEAR(a.p_value, 3.0 * 210.0 / 593775.0, 1e-12);
  EXPECT_TRUE(a.violated);
}

TEST(CheckAssumptions, ASubtaskAtOneNodeHasNoNodeTest) {
  const std::vector<TrialRecord> trials{trial({run("a", Mode::Manual), run("b", Mode::Manual)})};
  EXPECT_TRUE(check_assumptions(two_step_task(), pointers(trials)).nodes.empty());
}

}  // namespace
}  // namespace vap::planner
