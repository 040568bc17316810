// Loading task files (docs/task-files.md §2): every key parsed into the Task, and the
// validation rules of §2 that the malformed corpus (data/bad) does not cover.
#include <gtest/gtest.h>

#include <string>

#include "planner/task_loader.hpp"
#include "test_util.hpp"

namespace vap::planner {
namespace {

constexpr int A = index_of(Mode::Autonomous);
constexpr int M = index_of(Mode::Manual);

Task parse(const std::string& text) { return parse_task(text, "t.yaml"); }

// `text` marks with "@@" where the error must point; the marker is removed.
::testing::AssertionResult rejected_at_marker(std::string text, const std::string& message) {
  const std::size_t at = text.find("@@");
  if (at == std::string::npos) return ::testing::AssertionFailure() << "no @@ marker";
  text.erase(at, 2);
  int line = 1, column = 1;
  for (std::size_t i = 0; i < at; ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  try {
    parse(text);
  } catch (const TaskError& e) {
    const std::string prefix = testing::error_prefix("t.yaml", line, column);
    const std::string what = e.what();
    if (what.rfind(prefix, 0) != 0 || what.find(message) == std::string::npos) {
      return ::testing::AssertionFailure() << "got '" << what << "', want '" << prefix << "..." << message << "...'";
    }
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "accepted";
}

// Every key of §1 once (data/good/every-feature.yaml).
const std::string kFull = testing::every_feature_task();

enum NodeIndex { kS, kSelect, kXy, kA, kB, kFix, kGrasp, kG };

TEST(TaskLoader, TaskAndSubtasks) {
  const Task t = parse(kFull);
  EXPECT_EQ(t.name, "Full example");
  EXPECT_EQ(t.cost_unit, "min");
  ASSERT_EQ(t.subtasks.size(), 3u);

  const Subtask& select = t.subtasks[0];
  EXPECT_EQ(select.id, "select");
  EXPECT_EQ(select.name, "Object selection");
  EXPECT_EQ(select.behavior, "object_selection");
  ASSERT_TRUE(select.modules[A] && select.modules[M]);
  EXPECT_EQ(select.modules[A]->p, 0.7);
  EXPECT_EQ(select.modules[A]->cost, 5.4);
  EXPECT_EQ(select.modules[M]->p, 0.6);
  EXPECT_EQ(select.modules[M]->cost, 3.2);
  EXPECT_EQ(select.location.line, 5);
  EXPECT_EQ(select.location.column, 5);

  const Subtask& xy = t.subtasks[1];
  EXPECT_EQ(xy.name, "xy");  // the name defaults to the id
  EXPECT_EQ(xy.behavior, "");
  EXPECT_TRUE(xy.switchable());

  const Subtask& grasp = t.subtasks[2];
  EXPECT_FALSE(grasp.modules[A]);
  ASSERT_TRUE(grasp.modules[M]);
  EXPECT_EQ(grasp.modules[M]->p, 0.8);
  EXPECT_FALSE(grasp.switchable());
  EXPECT_EQ(grasp.only_mode(), Mode::Manual);
  EXPECT_EQ(t.switchable(), (std::vector<int>{0, 1}));
}

TEST(TaskLoader, NodesInFileOrder) {
  const Task t = parse(kFull);
  ASSERT_EQ(t.nodes.size(), 8u);
  const char* ids[] = {"S", "n_select", "n_xy", "n_a", "n_b", "n_fix", "n_grasp", "G"};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(t.nodes[i].id, ids[i]);
  EXPECT_EQ(t.start, kS);
  EXPECT_EQ(t.goal, kG);
  EXPECT_EQ(t.nodes[kS].subtask, -1);
  EXPECT_EQ(t.nodes[kSelect].subtask, 0);
  EXPECT_EQ(t.nodes[kXy].subtask, 1);
  EXPECT_EQ(t.nodes[kFix].subtask, 2);
  EXPECT_EQ(t.nodes[kA].subtask, -1);  // pass-through
  EXPECT_TRUE(t.nodes[kG].groups.empty());
  EXPECT_EQ(t.nodes[kSelect].location.line, 21);
  EXPECT_EQ(t.nodes[kSelect].location.column, 7);
}

TEST(TaskLoader, StartNodeHasOneInlineGroupWithDefaultFailure) {
  const Task t = parse(kFull);
  const Node& s = t.nodes[kS];
  ASSERT_EQ(s.groups.size(), 1u);
  const Group& g = s.groups[0];
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.edges[0].to, kSelect);
  EXPECT_EQ(g.edges[0].share, 1.0);
  EXPECT_FALSE(g.explicit_p);
  EXPECT_TRUE(g.when.empty());
  for (int m : {A, M}) {
    EXPECT_EQ(g.on_failure[m].cost, 0.0);
    EXPECT_EQ(g.on_failure[m].goto_node, kNoNode);
  }
}

TEST(TaskLoader, InlineGroupInheritsTheNodeFailure) {
  const Task t = parse(kFull);
  const Group& g = t.nodes[kSelect].groups.at(0);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.edges[0].to, kXy);
  EXPECT_EQ(g.edges[0].share, 1.0);
  for (int m : {A, M}) {
    EXPECT_EQ(g.on_failure[m].cost, 10.0);
    EXPECT_EQ(g.on_failure[m].goto_node, kS);
  }
}

TEST(TaskLoader, EdgesGroupWithSharesWhenAndOverridingFailure) {
  const Task t = parse(kFull);
  ASSERT_EQ(t.nodes[kSelect].groups.size(), 4u);
  const Group& g = t.nodes[kSelect].groups[1];
  ASSERT_EQ(g.edges.size(), 2u);
  EXPECT_EQ(g.edges[0].to, kA);
  EXPECT_EQ(g.edges[0].share, 0.6);
  EXPECT_EQ(g.edges[1].to, kB);
  EXPECT_EQ(g.edges[1].share, 0.4);
  EXPECT_FALSE(g.explicit_p);
  ASSERT_EQ(g.when.size(), 1u);
  EXPECT_EQ(g.when[0].subtask, 1);
  EXPECT_EQ(g.when[0].mode, Mode::Manual);
  // The group's on_failure replaces the node's whole transition: no goto.
  for (int m : {A, M}) {
    EXPECT_EQ(g.on_failure[m].cost, 4.0);
    EXPECT_EQ(g.on_failure[m].goto_node, kNoNode);
  }
  EXPECT_EQ(g.location.line, 25);
  EXPECT_EQ(g.location.column, 11);
}

TEST(TaskLoader, DefaultSharesSplitEqually) {
  const Task t = parse(kFull);
  const Group& g = t.nodes[kSelect].groups[2];
  ASSERT_EQ(g.edges.size(), 3u);
  for (const Edge& e : g.edges) EXPECT_DOUBLE_EQ(e.share, 1.0 / 3.0);
  EXPECT_EQ(g.edges[2].to, kXy);
  EXPECT_EQ(g.on_failure[A].cost, 10.0);
}

TEST(TaskLoader, InlineEdgeWithExplicitNumberPAndTwoConditions) {
  const Task t = parse(kFull);
  const Group& g = t.nodes[kSelect].groups[3];
  EXPECT_TRUE(g.explicit_p);
  ASSERT_EQ(g.edges.size(), 1u);
  EXPECT_EQ(g.edges[0].p[A], 0.25);
  EXPECT_EQ(g.edges[0].p[M], 0.25);
  ASSERT_EQ(g.when.size(), 2u);
  EXPECT_EQ(g.when[0].subtask, 0);
  EXPECT_EQ(g.when[0].mode, Mode::Autonomous);
  EXPECT_EQ(g.when[1].subtask, 1);
  EXPECT_EQ(g.when[1].mode, Mode::Manual);
  for (int m : {A, M}) {
    EXPECT_EQ(g.on_failure[m].cost, 1.0);
    EXPECT_EQ(g.on_failure[m].goto_node, kA);
  }
}

TEST(TaskLoader, PerModeExplicitPAndPerModeFailure) {
  const Task t = parse(kFull);
  const Node& n = t.nodes[kXy];
  ASSERT_EQ(n.groups.size(), 1u);
  const Group& g = n.groups[0];
  EXPECT_TRUE(g.explicit_p);
  ASSERT_EQ(g.edges.size(), 2u);
  EXPECT_EQ(g.edges[0].to, kGrasp);
  EXPECT_EQ(g.edges[0].p[A], 0.5);
  EXPECT_EQ(g.edges[0].p[M], 0.25);
  EXPECT_EQ(g.edges[1].to, kFix);
  EXPECT_EQ(g.edges[1].p[A], 0.25);
  EXPECT_EQ(g.edges[1].p[M], 0.5);
  EXPECT_EQ(g.edges[1].location.line, 36);
  EXPECT_EQ(g.edges[1].location.column, 15);
  EXPECT_EQ(g.on_failure[A].cost, 8.0);
  EXPECT_EQ(g.on_failure[A].goto_node, kS);
  EXPECT_EQ(g.on_failure[M].cost, 2.0);
  EXPECT_EQ(g.on_failure[M].goto_node, kNoNode);
}

TEST(TaskLoader, FailureCostDefaultsToZeroAndOneModuleSubtaskGivesOneMode) {
  const Task t = parse(kFull);
  const Group& fix = t.nodes[kFix].groups.at(0);
  for (int m : {A, M}) {
    EXPECT_EQ(fix.on_failure[m].cost, 0.0);
    EXPECT_EQ(fix.on_failure[m].goto_node, kSelect);  // a cycle through goto is allowed
  }
  const Group& grasp = t.nodes[kGrasp].groups.at(0);
  EXPECT_EQ(grasp.on_failure[M].cost, 0.5);
  EXPECT_EQ(grasp.on_failure[M].goto_node, kGrasp);  // a retry loop
}

TEST(TaskLoader, BoundaryValuesAndNumberSpellings) {
  const Task t = parse(R"(format: vap-task/1
subtasks:
  - {id: _a-b_9, autonomous: {p: 0, cost: 0}, manual: {p: 1, cost: 1e3}}
  - {id: Z, manual: {p: .5, cost: +16}}
graph:
  start: s
  goal: g
  nodes:
    - {id: s, next: [{edges: [{to: n, share: 0.1}, {to: m, share: 0.2}, {to: n, share: 0.7}]}]}
    - {id: n, subtask: _a-b_9, next: [{edges: [{to: g, p: 0.5}, {to: m, p: 0.5}]}]}
    - {id: m, subtask: Z, next: [{to: g}]}
    - {id: g}
)");
  EXPECT_TRUE(t.name.empty());
  EXPECT_TRUE(t.cost_unit.empty());
  EXPECT_EQ(t.subtasks[0].modules[A]->p, 0.0);
  EXPECT_EQ(t.subtasks[0].modules[M]->p, 1.0);
  EXPECT_EQ(t.subtasks[0].modules[M]->cost, 1000.0);
  EXPECT_EQ(t.subtasks[1].modules[M]->p, 0.5);
  EXPECT_EQ(t.subtasks[1].modules[M]->cost, 16.0);
  // 0.1 + 0.2 + 0.7 is 1 only within rounding; explicit p may sum to exactly 1.
  EXPECT_EQ(t.nodes[0].groups[0].edges.size(), 3u);
  EXPECT_EQ(t.nodes[1].groups[0].edges[1].p[M], 0.5);
}

// Up to "  nodes:", for the tests to give the nodes.
const std::string kHead = testing::task_yaml(R"(  - id: a
    autonomous: {p: 0.9, cost: 1}
    manual: {p: 0.8, cost: 2}
  - id: b
    manual: {p: 0.5, cost: 1}
)",
                                             "");

TEST(TaskLoader, SharesOutsideTheTolerance) {
  EXPECT_TRUE(rejected_at_marker(kHead + R"(    - id: S
      next: [@@{edges: [{to: n, share: 0.5}, {to: G, share: 0.500000002}]}]
    - {id: n, subtask: a, next: [{to: G}]}
    - {id: G}
)",
                                 "sum to 1.000000002, not 1"));
  EXPECT_NO_THROW(parse(kHead + R"(    - id: S
      next: [{edges: [{to: n, share: 0.5}, {to: G, share: 0.5000000005}]}]
    - {id: n, subtask: a, next: [{to: G}]}
    - {id: G}
)"));
}

struct BadCase {
  const char* name;
  const char* nodes;  // after kHead, with an @@ marker
  const char* message;
};

class TaskLoaderRejects : public ::testing::TestWithParam<BadCase> {};

TEST_P(TaskLoaderRejects, AtTheMarker) { EXPECT_TRUE(rejected_at_marker(kHead + GetParam().nodes, GetParam().message)); }

const BadCase kBadCases[] = {
    {"EmptyEdges", "    - {id: S, next: [{edges: @@[]}]}\n    - {id: G}\n", "'edges' of node 'S' is empty"},
    {"ShareAndP", "    - {id: S, next: [@@{to: G, share: 1, p: 1}]}\n    - {id: G}\n", "gives both 'share' and 'p'"},
    {"ShareOnSomeEdges", "    - {id: S, next: [@@{edges: [{to: G, share: 1}, {to: G}]}]}\n    - {id: G}\n",
     "give 'share' on every edge or on none"},
    {"POnSomeEdges", "    - {id: S, next: [@@{edges: [{to: G}, {to: G, p: 0.5}]}]}\n    - {id: G}\n",
     "give 'p' on every edge or on none"},
    {"EdgeWithoutTo", "    - {id: S, next: [{edges: [@@{share: 1}]}]}\n    - {id: G}\n", "needs 'to'"},
    {"PerModePMissingAModule",
     "    - {id: S, next: [{to: n}]}\n    - {id: n, subtask: a, next: [{to: G, p: @@{autonomous: 0.5}}]}\n    - {id: G}\n",
     "gives no 'manual' p, but subtask 'a' has that module"},
    {"PerModePForAnAbsentModule",
     "    - {id: S, next: [{to: n}]}\n    - {id: n, subtask: b, next: [{to: G, p: {autonomous: @@0.5, manual: 0.5}}]}\n"
     "    - {id: G}\n",
     "subtask 'b' has no autonomous module"},
    {"PerModePOnAPassThrough", "    - {id: S, next: [{to: G, p: @@{autonomous: 0.5, manual: 0.5}}]}\n    - {id: G}\n",
     "per-module p needs a node that names a subtask"},
    {"PerModeFailureMissingAModule",
     "    - {id: S, next: [{to: n}]}\n    - {id: n, subtask: a, next: [{to: G}], on_failure: @@{manual: {cost: 1}}}\n"
     "    - {id: G}\n",
     "gives no 'autonomous' failure, but subtask 'a' has that module"},
    {"PerModeFailureForAnAbsentModule",
     "    - {id: S, next: [{to: n}]}\n"
     "    - {id: n, subtask: b, next: [{to: G}], on_failure: {manual: {cost: 1}, autonomous: @@{cost: 1}}}\n"
     "    - {id: G}\n",
     "subtask 'b' has no autonomous module"},
    {"PerModeFailureOnAPassThrough",
     "    - {id: S, next: [{to: G}], on_failure: @@{autonomous: {cost: 1}, manual: {cost: 1}}}\n    - {id: G}\n",
     "per-module failure needs a node that names a subtask"},
    {"FailureWithUnknownKey", "    - {id: S, next: [{to: G}], on_failure: {cost: 1, @@retry: 2}}\n    - {id: G}\n",
     "unknown key 'retry' in on_failure of node 'S'"},
    {"GoalWithSubtask", "    - {id: S, next: [{to: G}]}\n    - {id: G, subtask: @@a}\n", "the goal 'G' cannot name a subtask"},
    {"GoalWithFailure", "    - {id: S, next: [{to: G}]}\n    - {id: G, on_failure: @@{cost: 1}}\n",
     "the goal 'G' cannot have 'on_failure'"},
    {"StartWithSubtask", "    - {id: S, subtask: @@a, next: [{to: G}]}\n    - {id: G}\n", "the start 'S' cannot name a subtask"},
    {"NodeWithoutId", "    - {id: S, next: [{to: G}]}\n    - @@{subtask: a, next: [{to: G}]}\n    - {id: G}\n",
     "node needs an 'id'"},
    {"SelfLoop", "    - {id: S, next: [{to: n}]}\n    - {id: n, subtask: a, next: [{to: G}, @@{to: n}]}\n    - {id: G}\n",
     "cycle through success edges ('to') alone: n -> n"},
    {"LongerCycle",
     "    - {id: S, next: [{to: x}]}\n    - {id: x, next: [{to: y}]}\n    - {id: y, next: [{to: z}]}\n"
     "    - {id: z, next: [{to: G}, @@{to: x}]}\n    - {id: G}\n",
     "x -> y -> z -> x"},
    {"DuplicateWhenSubtask", "    - {id: S, next: [{to: G, when: {a: manual, @@a: autonomous}}]}\n    - {id: G}\n",
     "duplicate subtask 'a' in 'when'"},
    {"WhenNotAMapping", "    - {id: S, next: [{to: G, when: @@[a]}]}\n    - {id: G}\n", "'when' must be a mapping"},
    {"GroupNotAMapping", "    - {id: S, next: [@@G]}\n    - {id: G}\n", "a group of node 'S' must be a mapping"},
    {"NodeIdNotAScalar", "    - {id: @@[S], next: [{to: G}]}\n    - {id: G}\n", "node id must be a scalar, found a list"},
    {"NodesNotAList", "    @@S: 1\n", "'graph' 'nodes' must be a list"},
};

std::string bad_case_name(const ::testing::TestParamInfo<BadCase>& param) { return param.param.name; }

INSTANTIATE_TEST_SUITE_P(Rules, TaskLoaderRejects, ::testing::ValuesIn(kBadCases), bad_case_name);

TEST(TaskLoader, WhenOnTheOnlyModuleIsAccepted) {
  // A `when` naming a fixed subtask's only mode always matches: valid.
  const Task t = parse(kHead + "    - {id: S, next: [{to: G, when: {b: manual}}]}\n    - {id: G}\n");
  ASSERT_EQ(t.nodes[0].groups[0].when.size(), 1u);
  EXPECT_EQ(t.nodes[0].groups[0].when[0].subtask, 1);
}

TEST(TaskLoader, TopLevelRules) {
  EXPECT_TRUE(rejected_at_marker("@@format: vap-task/1\nsubtasks: []\n", "missing 'graph'"));
  EXPECT_TRUE(rejected_at_marker("@@format: vap-task/1\ngraph: {}\n", "missing 'subtasks'"));
  EXPECT_TRUE(rejected_at_marker("format: @@[vap-task/1]\n", "'format' must be a scalar"));
  EXPECT_TRUE(rejected_at_marker("@@- format: vap-task/1\n", "the task file must be a mapping, found a list"));
  EXPECT_TRUE(rejected_at_marker("@@just text\n", "the task file must be a mapping, found a scalar"));
  EXPECT_TRUE(rejected_at_marker("format: vap-task/1\n? @@[a, b]\n: 1\n", "keys of the task file must be plain names"));
  EXPECT_TRUE(rejected_at_marker("format: vap-task/1\nsubtasks:\n  - @@{name: x, manual: {p: 1, cost: 1}}\ngraph: {}\n",
                                 "subtask needs an 'id'"));
  EXPECT_TRUE(rejected_at_marker("format: vap-task/1\nsubtasks:\n  - @@{id: x}\ngraph: {}\n",
                                 "subtask 'x' needs an 'autonomous' or a 'manual' module"));
  EXPECT_TRUE(rejected_at_marker("format: vap-task/1\nsubtasks:\n  - {id: x, manual: @@{p: 1}}\ngraph: {}\n",
                                 "manual module needs 'cost'"));
  EXPECT_TRUE(rejected_at_marker("format: vap-task/1\nsubtasks:\n  - {id: x, manual: {p: 1, cost: @@1e400}}\ngraph: {}\n",
                                 "must be a number, found '1e400'"));
  EXPECT_TRUE(rejected_at_marker(kHead + "    - {id: S, next: [{to: G}]}\n    - {id: G}\n  @@start: S\n",
                                 "duplicate key 'start' in 'graph'"));
  EXPECT_TRUE(rejected_at_marker("format: vap-task/1\nsubtasks: []\ngraph:\n  start: S\n  goal: @@S\n  nodes: [{id: S}]\n",
                                 "the goal cannot be the start node"));
}

TEST(TaskLoader, ErrorsNameTheFileGiven) {
  try {
    parse_task("format: vap-task/0\n", "some/dir/task.yaml");
    FAIL() << "accepted";
  } catch (const TaskError& e) {
    EXPECT_EQ(std::string(e.what()), "some/dir/task.yaml:1:9: error: unsupported format 'vap-task/0' (expected vap-task/1)");
    EXPECT_EQ(e.file(), "some/dir/task.yaml");
    EXPECT_EQ(e.message(), "unsupported format 'vap-task/0' (expected vap-task/1)");
    EXPECT_EQ(e.location().line, 1);
    EXPECT_EQ(e.location().column, 9);
  }
}

TEST(TaskLoader, BundledExamplesLoad) {
  for (const char* name : {"bin-picking-uncluttered-trial2.yaml", "disinfection-average.yaml"}) {
    const Task t = load_task_file(std::string(VAP_TASKS_DIR) + "/" + name);
    EXPECT_FALSE(t.subtasks.empty()) << name;
    EXPECT_EQ(t.nodes[t.goal].id, "G") << name;
    EXPECT_EQ(t.nodes[t.start].id, "S") << name;
  }
}

}  // namespace
}  // namespace vap::planner
