// Per-node estimates (estimate_nodes) and writing them into a task file as
// explicit edge probabilities (write_estimates_into with node estimates):
// counts worked out by hand, the exact text the writer makes of flow and
// block edges, share groups and an author's explicit-p group, and the
// written file's expected costs against a task written by hand with those p.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "planner/evaluator.hpp"
#include "planner/report.hpp"
#include "planner/session_stats.hpp"
#include "planner/task_loader.hpp"
#include "run_process.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

using testing::evidence;
using testing::node_evidence;

constexpr Mode A = Mode::Autonomous, M = Mode::Manual;
constexpr ModuleOutcome S = ModuleOutcome::Success, E = ModuleOutcome::SoftError, H = ModuleOutcome::HardFault;

// Lower then rotate (H1 -> Y2) or rotate then lower (Y1 -> H2), then grasp:
// height and yaw each run at two nodes, grasp at one.
const char* const kOrderTask = R"(format: vap-task/1
subtasks:
  - id: height
    autonomous: {p: 0.9, cost: 4}
    manual: {p: 0.9, cost: 6}
  - id: yaw
    autonomous: {p: 0.9, cost: 5}
    manual: {p: 0.9, cost: 3}
  - id: grasp
    manual: {p: 0.8, cost: 4}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next:
        - {to: H1}   # lower, then rotate
        - {to: Y1}   # rotate, then lower
    - id: H1
      subtask: height
      next: [{to: Y2}]
      on_failure: {cost: 3, goto: S}
    - id: Y2
      subtask: yaw
      next: [{to: GR}]
      on_failure: {cost: 3, goto: S}
    - id: Y1
      subtask: yaw
      next: [{to: H2}]
      on_failure: {cost: 3, goto: S}
    - id: H2
      subtask: height
      next: [{to: GR}]
      on_failure: {cost: 3, goto: S}
    - id: GR
      subtask: grasp
      next: [{to: G}]
      on_failure: {cost: 3, goto: S}
    - id: G
)";

ModuleRun run(const char* node, const char* subtask, ModuleOutcome outcome, double duration, Mode mode = M) {
  return ModuleRun{subtask, mode, outcome, duration, node};
}

// By hand (manual runs):
//   trial 1: H1 ok | Y2 soft error, Y2 hard fault (folded: one failed run) | H1 ok | Y2 ok | GR ok
//   trial 2: Y1 ok | H2 soft error, H2 ok (folded: one run, ok) | GR hard fault  -> failure
//   trial 3: aborted (H1 hard fault): ignored
//   trial 4: height at node Z, which the task lacks: in the module estimate only
std::vector<TrialRecord> order_trials() {
  std::vector<TrialRecord> t(4);
  t[0].runs = {run("H1", "height", S, 6), run("Y2", "yaw", E, 1), run("Y2", "yaw", H, 2),
               run("H1", "height", S, 5), run("Y2", "yaw", S, 3), run("GR", "grasp", S, 4)};
  t[1].runs = {run("Y1", "yaw", S, 3), run("H2", "height", E, 2), run("H2", "height", S, 4), run("GR", "grasp", H, 4)};
  t[1].outcome = TrialOutcome::Failure;
  t[2].runs = {run("H1", "height", H, 9)};
  t[2].outcome = TrialOutcome::Aborted;
  t[3].runs = {run("Z", "height", S, 6)};
  return t;
}

std::vector<const TrialRecord*> pointers(const std::vector<TrialRecord>& trials) {
  std::vector<const TrialRecord*> out;
  for (const TrialRecord& t : trials) out.push_back(&t);
  return out;
}

struct Count {
  std::string node;
  int n, failures;
};

void expect_counts(const std::vector<NodeEstimate>& got, const std::vector<Count>& want, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].node, want[i].node) << what << " " << i;
    EXPECT_EQ(got[i].mode, M) << what << " " << i;
    EXPECT_EQ(got[i].n, want[i].n) << what << " " << want[i].node;
    EXPECT_EQ(got[i].failures, want[i].failures) << what << " " << want[i].node;
    EXPECT_DOUBLE_EQ(got[i].p, 1.0 - static_cast<double>(want[i].failures) / want[i].n) << what;
    const Interval ci = wilson_interval(want[i].n - want[i].failures, want[i].n);
    EXPECT_DOUBLE_EQ(got[i].p_low, ci.low) << what;
    EXPECT_DOUBLE_EQ(got[i].p_high, ci.high) << what;
  }
}

TEST(NodeEstimates, CountPerNodeUnderTheBlameAndSoftErrorRules) {
  const Task task = testing::parse(kOrderTask);
  const std::vector<TrialRecord> trials = order_trials();
  const std::vector<const TrialRecord*> all = pointers(trials);

  // Fold and blame last (vap-study's rules): task node order; no grasp (one node).
  const std::vector<NodeEstimate> last = estimate_nodes(all, Blame::Last, task, SoftErrors::Fold);
  expect_counts(last, {{"H1", 2, 0}, {"Y2", 2, 1}, {"Y1", 1, 0}, {"H2", 1, 0}}, "fold, last");
  EXPECT_EQ(last[0].subtask, "height");
  EXPECT_EQ(last[1].subtask, "yaw");
  // The nodes split the module's executions (the run at Z aside), under the same rules.
  const Estimates pooled = estimate(all, Blame::Last, &task, SoftErrors::Fold);
  ASSERT_EQ(pooled.modules.size(), 3u);  // the manual modules, in task order
  EXPECT_EQ(pooled.modules[0].subtask, "height");
  EXPECT_EQ(pooled.modules[0].n, 2 + 1 + 1);
  EXPECT_EQ(pooled.modules[1].subtask, "yaw");
  EXPECT_EQ(pooled.modules[1].n, 2 + 1);
  EXPECT_EQ(pooled.modules[1].failures, 1);

  // Blame all: every run before a trial's last hard fault fails too.
  expect_counts(estimate_nodes(all, Blame::All, task, SoftErrors::Fold),
                {{"H1", 2, 1}, {"Y2", 2, 1}, {"Y1", 1, 1}, {"H2", 1, 1}}, "fold, all");
  // Soft errors as failures: each is an execution of its own.
  expect_counts(estimate_nodes(all, Blame::Last, task, SoftErrors::Fail),
                {{"H1", 2, 0}, {"Y2", 3, 2}, {"Y1", 1, 0}, {"H2", 2, 1}}, "fail, last");
}

TEST(NodeEstimates, IgnoreRunsAtNodesOfAnotherSubtaskAndAutonomousComesFirst) {
  const Task task = testing::parse(kOrderTask);
  std::vector<TrialRecord> trials(1);
  trials[0].runs = {run("H1", "yaw", S, 1), run("H1", "height", S, 2, A), run("H1", "height", H, 3)};
  const std::vector<NodeEstimate> got = estimate_nodes(pointers(trials), Blame::Last, task, SoftErrors::Fold);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].mode, A);
  EXPECT_EQ(got[0].n, 1);
  EXPECT_EQ(got[1].mode, M);
  EXPECT_EQ(got[1].failures, 1);
}

// Subtask a runs at A1 (flow edges) and A2 (a block edge and a share group);
// b at B1 and B2, whose group gives its own p.
const char* const kEdgesTask = R"(format: vap-task/1
subtasks:
  - id: a
    autonomous: {p: 0.9, cost: 2}
    manual: {p: 0.8, cost: 3}
  - id: b
    manual: {p: 0.7, cost: 1}
graph:
  start: S
  goal: G
  nodes:
    - id: S
      next:
        - {to: A1}
        - {to: A2}
    - id: A1                   # a, flow edges
      subtask: a
      next:
        - {to: B1}             # a single edge
        - {to: "B2", when: {b: 'manual'} }   # a {brace} in a comment
      on_failure: {cost: 1, goto: S}
    - id: A2                   # a, block edges
      subtask: a
      next:
        - to: B1
          when:
            b: manual

        # a comment line inside the group
        - edges:
            - to: B1
              share: 0.75      # most go on
            - {to: B2, share: 0.25}
      on_failure: {cost: 1, goto: S}
    - id: B1
      subtask: b
      next: [{to: G}]
      on_failure: {cost: 1, goto: S}
    - id: B2
      subtask: b
      next:
        - {to: G, p: 0.6}      # the author's own p
      on_failure: {cost: 1, goto: S}
    - id: G
)";

// Pooled: a autonomous 0.75, a manual 0.5, b manual 0.5. At A1: autonomous
// 0.5, manual 0.25; at A2: manual 1 (autonomous: the pooled 0.75); at B2:
// manual 2/3, not written (the author's p).
const std::vector<ModuleEstimate> kPooled = {evidence("a", A, 4, 1, 2.5), evidence("a", M, 8, 4, 3.5),
                                             evidence("b", M, 6, 3, 1.5)};
const std::vector<NodeEstimate> kNodes = {node_evidence("A1", "a", A, 2, 1), node_evidence("A1", "a", M, 4, 3),
                                          node_evidence("A2", "a", M, 4, 0), node_evidence("B2", "b", M, 3, 1)};

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST(NodeEstimatesInto, WritesFlowAndBlockEdgesKeepingCommentsAndLayout) {
  const Task task = parse_task(kEdgesTask, "edges.yaml");
  const IntoResult r = write_estimates_into(kEdgesTask, task, kPooled, "note", kNodes);
  std::string expected = std::string("# note\n") + kEdgesTask;
  expected = replaced(expected, "autonomous: {p: 0.9, cost: 2}", "autonomous: {p: 0.75, cost: 2.5}");
  expected = replaced(expected, "manual: {p: 0.8, cost: 3}", "manual: {p: 0.5, cost: 3.5}");
  expected = replaced(expected, "manual: {p: 0.7, cost: 1}", "manual: {p: 0.5, cost: 1.5}");
  expected = replaced(expected, "{to: B1}             # a single edge",
                      "{to: B1, p: {autonomous: 0.5, manual: 0.25}}             # a single edge");
  expected = replaced(expected, "{to: \"B2\", when: {b: 'manual'} }",
                      "{to: \"B2\", when: {b: 'manual'}, p: {autonomous: 0.5, manual: 0.25} }");
  expected = replaced(expected, "            b: manual\n",
                      "            b: manual\n          p: {autonomous: 0.75, manual: 1.0}\n");
  expected = replaced(expected, "              share: 0.75      # most go on",
                      "              p: {autonomous: 0.5625, manual: 0.75}      # most go on");
  expected = replaced(expected, "{to: B2, share: 0.25}", "{to: B2, p: {autonomous: 0.1875, manual: 0.25}}");
  EXPECT_EQ(r.text, expected);
  EXPECT_EQ(r.nodes, (std::vector<std::string>{"A1", "A2"}));
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0],
            "group 1 of node 'B2' (line 42) gives its own edge p, the author's transition model: left as it is");
  EXPECT_EQ(r.replaced.size(), 3u);
}

// The per-mode p of every edge of node `id` in `task`, group by group.
std::vector<std::vector<std::array<double, 2>>> edge_p(const Task& task, const std::string& id) {
  std::vector<std::vector<std::array<double, 2>>> out;
  for (const Group& g : task.nodes[static_cast<std::size_t>(task.node_index(id))].groups) {
    EXPECT_TRUE(g.explicit_p) << id;
    out.emplace_back();
    for (const Edge& e : g.edges) out.back().push_back(e.p);
  }
  return out;
}

TEST(NodeEstimatesInto, TheWrittenTaskHoldsTheNumbersAndCostsWhatTheHandWrittenOneCosts) {
  const Task task = parse_task(kEdgesTask, "edges.yaml");
  const Task written = parse_task(write_estimates_into(kEdgesTask, task, kPooled, "", kNodes).text, "written.yaml");
  using P = std::vector<std::vector<std::array<double, 2>>>;
  EXPECT_EQ(edge_p(written, "A1"), (P{{{0.5, 0.25}}, {{0.5, 0.25}}}));
  EXPECT_EQ(edge_p(written, "A2"), (P{{{0.75, 1.0}}, {{0.5625, 0.75}, {0.1875, 0.25}}}));
  EXPECT_EQ(edge_p(written, "B2"), (P{{{0.6, 0.6}}}));
  EXPECT_FALSE(written.nodes[static_cast<std::size_t>(written.node_index("B1"))].groups[0].explicit_p);

  // The same task written by hand with those edge p: the same expected cost of every plan.
  const Task by_hand = testing::parse(R"(format: vap-task/1
subtasks:
  - {id: a, autonomous: {p: 0.75, cost: 2.5}, manual: {p: 0.5, cost: 3.5}}
  - {id: b, manual: {p: 0.5, cost: 1.5}}
graph:
  start: S
  goal: G
  nodes:
    - {id: S, next: [{to: A1}, {to: A2}]}
    - id: A1
      subtask: a
      next:
        - {to: B1, p: {autonomous: 0.5, manual: 0.25}}
        - {to: B2, when: {b: manual}, p: {autonomous: 0.5, manual: 0.25}}
      on_failure: {cost: 1, goto: S}
    - id: A2
      subtask: a
      next:
        - {to: B1, when: {b: manual}, p: {autonomous: 0.75, manual: 1}}
        - edges: [{to: B1, p: {autonomous: 0.5625, manual: 0.75}}, {to: B2, p: {autonomous: 0.1875, manual: 0.25}}]
      on_failure: {cost: 1, goto: S}
    - {id: B1, subtask: b, next: [{to: G}], on_failure: {cost: 1, goto: S}}
    - {id: B2, subtask: b, next: [{to: G, p: 0.6}], on_failure: {cost: 1, goto: S}}
    - {id: G}
)");
  for (const Plan& plan : {all_manual_plan(written), plan_with_autonomous(written, {0})}) {
    const double cost = evaluate_plan(written, plan).expected_cost;
    EXPECT_TRUE(std::isfinite(cost));
    EXPECT_EQ(cost, evaluate_plan(by_hand, plan).expected_cost);
  }
}

TEST(NodeEstimatesInto, WithoutNodeEstimatesOnlyTheModulesChange) {
  const Task task = parse_task(kEdgesTask, "edges.yaml");
  const IntoResult r = write_estimates_into(kEdgesTask, task, kPooled);
  EXPECT_TRUE(r.nodes.empty());
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_NE(r.text.find("share: 0.75      # most go on"), std::string::npos);
  EXPECT_NE(r.text.find("{to: B1}             # a single edge"), std::string::npos);
  const Task written = parse_task(r.text, "w.yaml");
  EXPECT_FALSE(written.nodes[static_cast<std::size_t>(written.node_index("A1"))].groups[0].explicit_p);
}

TEST(NodeEstimatesInto, ANodeWithoutAnyEstimateFallsBackToTheFilesP) {
  // No pooled estimate for a: the file's p (0.9, 0.8) at A2 for the modes without a node estimate.
  const Task task = parse_task(kEdgesTask, "edges.yaml");
  const IntoResult r = write_estimates_into(kEdgesTask, task, {}, "", {node_evidence("A2", "a", M, 2, 1)});
  const Task written = parse_task(r.text, "w.yaml");
  using P = std::vector<std::vector<std::array<double, 2>>>;
  EXPECT_EQ(edge_p(written, "A2"), (P{{{0.9, 0.5}}, {{0.75 * 0.9, 0.375}, {0.25 * 0.9, 0.125}}}));
  EXPECT_EQ(r.nodes, std::vector<std::string>{"A2"});
}

TEST(NodeEstimatesInto, TrailingCommasMultiLineMapsAndUnknownNodes) {
  const std::string text = testing::task_yaml(
      "  - {id: a, autonomous: {p: 0.5, cost: 1}, manual: {p: 0.5, cost: 1}}\n",
      "    - {id: S, next: [{to: A1}, {to: A2}]}\n"
      "    - {id: A1, subtask: a, next: [{to: G,}]}\n"
      "    - id: A2\n      subtask: a\n      next:\n        - {to: G,   # on\n           when: {a: manual}\n"
      "          }\n    - {id: G}\n");
  const Task task = parse_task(text, "t.yaml");
  const IntoResult r = write_estimates_into(
      text, task, {}, "",
      {node_evidence("A1", "a", M, 4, 1), node_evidence("A2", "a", A, 2, 0), node_evidence("Q", "a", M, 1, 0)});
  EXPECT_NE(r.text.find("{to: G, p: {autonomous: 0.5, manual: 0.75}}"), std::string::npos) << r.text;
  EXPECT_NE(r.text.find("{to: G,   # on\n           when: {a: manual}, p: {autonomous: 1.0, manual: 0.5}\n          }"),
            std::string::npos)
      << r.text;
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_EQ(r.warnings[0], "the task has no node 'Q' running subtask 'a': its node estimate is not written");
}

TEST(NodeEstimatesInto, RefusesEdgesSharedThroughAnAlias) {
  const std::string text = testing::task_yaml("  - {id: a, manual: {p: 0.5, cost: 1}}\n",
                                              "    - {id: S, next: [{to: A1}, {to: A2}]}\n"
                                              "    - {id: A1, subtask: a, next: [&e {to: G}]}\n"
                                              "    - {id: A2, subtask: a, next: [*e]}\n    - {id: G}\n");
  const Task task = parse_task(text, "alias.yaml");
  try {
    write_estimates_into(text, task, {}, "", {node_evidence("A1", "a", M, 4, 1), node_evidence("A2", "a", M, 2, 0)});
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("(a YAML anchor, alias or tag?)"), std::string::npos) << e.what();
  }
}

// ---- vap-stats --into --per-node

class VapStatsPerNode : public testing::TempDirTest {
 protected:
  VapStatsPerNode() : TempDirTest("vap-stats-per-node") {}
};

// An events line of a manual trial's module_end, trial_start or trial_end.
std::string module_end(int trial, const char* node, const char* subtask, const char* outcome, double duration) {
  return std::string(R"({"event":"module_end","t":1,"trial":)") + std::to_string(trial) + R"(,"node":")" + node +
         R"(","subtask":")" + subtask + R"(","mode":"manual","outcome":")" + outcome + R"(","duration":)" +
         std::to_string(duration) + "}\n";
}
std::string trial_start(int trial) {
  return R"({"event":"trial_start","t":0,"trial":)" + std::to_string(trial) +
         R"(,"level":0,"planner":"fixed","plan":{"height":"manual","yaw":"manual","grasp":"manual"}})" + "\n";
}
std::string trial_end(int trial) {
  return R"({"event":"trial_end","t":2,"trial":)" + std::to_string(trial) + R"(,"outcome":"success","duration":20})" +
         "\n";
}

// Lower first: the height fails once at H1; rotate first: it never fails at H2.
std::string order_events() {
  return trial_start(1) + module_end(1, "H1", "height", "hard_fault", 5) + module_end(1, "H1", "height", "success", 6) +
         module_end(1, "Y2", "yaw", "success", 3) + module_end(1, "GR", "grasp", "success", 4) + trial_end(1) +
         trial_start(2) + module_end(2, "Y1", "yaw", "success", 3) + module_end(2, "H2", "height", "success", 6) +
         module_end(2, "GR", "grasp", "success", 4) + trial_end(2);
}

TEST_F(VapStatsPerNode, WritesTheEdgesAndPrintsTheNodeTable) {
  // The order task with the author's own p on Y1's edge.
  std::string task_text = kOrderTask;
  task_text = replaced(task_text, "next: [{to: H2}]", "next: [{to: H2, p: {autonomous: 0.8, manual: 0.8}}]");
  const std::string task = write("order.yaml", task_text);
  const std::string events = write("events.jsonl", order_events());
  const std::string out = (dir_ / "out.yaml").string();
  const testing::ProcessResult r =
      testing::run_process(VAP_STATS_EXE, {events, "--task", task, "--into", out, "--per-node", "--blame", "last"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Modules per node (subtasks run at several nodes)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("H1    height   manual  2         1  0.500  [0.095, 0.905]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", edge p per node at 3 nodes"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("vap-stats: warning: group 1 of node 'Y1' (line 29) gives its own edge p"), std::string::npos)
      << r.err;
  const std::string text = testing::read_file(out);
  EXPECT_EQ(text.rfind("# vap-stats --into: p and cost estimated from 2 trials (blame last) of 1 session; edge p per "
                       "node (--per-node); task file ",
                       0),
            0u)
      << text;
  // height autonomous has no data: the file's 0.9 stands beside the node's manual p.
  EXPECT_NE(text.find("next: [{to: Y2, p: {autonomous: 0.9, manual: 0.5}}]"), std::string::npos) << text;
  EXPECT_NE(text.find("next: [{to: GR, p: {autonomous: 0.9, manual: 1.0}}]"), std::string::npos) << text;
  EXPECT_NE(text.find("next: [{to: H2, p: {autonomous: 0.8, manual: 0.8}}]"), std::string::npos) << text;
  EXPECT_EQ(testing::run_process(VAP_PLAN_EXE, {out}).exit_code, 0);
}

// vap-plan --sessions --per-node plans on the task vap-stats --into
// --per-node writes from the same sessions; without --per-node the height's
// pooled p (2 of 3) stands at both nodes, and the all-manual plan costs more.
TEST_F(VapStatsPerNode, VapPlanPerNodeEvaluatesTheTaskVapStatsWrites) {
  const std::string task = write("order.yaml", kOrderTask);
  const std::string events = write("events.jsonl", order_events());
  const std::string out = (dir_ / "out.yaml").string();
  ASSERT_EQ(
      testing::run_process(VAP_STATS_EXE, {events, "--task", task, "--into", out, "--per-node", "--blame", "last"})
          .exit_code,
      0);
  const auto cost = [](const testing::ProcessResult& r) {
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::string key = "\"expected_cost\": ";
    const std::size_t at = r.out.find(key);
    return at == std::string::npos ? -1.0 : std::stod(r.out.substr(at + key.size()));
  };
  const std::vector<std::string> eval = {"--json", "--eval", "height=M,yaw=M,grasp=M"};
  std::vector<std::string> plain = {out};
  plain.insert(plain.end(), eval.begin(), eval.end());
  std::vector<std::string> per_node = {task, "--sessions", events, "--blame", "last", "--per-node"};
  per_node.insert(per_node.end(), eval.begin(), eval.end());
  std::vector<std::string> pooled = {task, "--sessions", events, "--blame", "last"};
  pooled.insert(pooled.end(), eval.begin(), eval.end());
  const double written = cost(testing::run_process(VAP_PLAN_EXE, plain));
  EXPECT_GT(written, 0.0);
  EXPECT_DOUBLE_EQ(cost(testing::run_process(VAP_PLAN_EXE, per_node)), written);
  EXPECT_GT(cost(testing::run_process(VAP_PLAN_EXE, pooled)), written);

  const testing::ProcessResult text =
      testing::run_process(VAP_PLAN_EXE, {task, "--sessions", events, "--blame", "last", "--per-node"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("(3 modules, 4 per node)"), std::string::npos) << text.out;
  const testing::ProcessResult alone = testing::run_process(VAP_PLAN_EXE, {task, "--per-node"});
  EXPECT_EQ(alone.exit_code, 2);
  EXPECT_NE(alone.err.find("--per-node needs --sessions"), std::string::npos) << alone.err;
}

}  // namespace
}  // namespace vap::planner
