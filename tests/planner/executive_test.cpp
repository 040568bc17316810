// The executive (thesis §2.2 step 3): walks of every bundled task
// under its all-manual, all-autonomous and VAP+ optimal plans, the policy,
// operator choices, soft errors, failure transitions, level changes at the
// subtask boundary, the loop limit, the events of docs/sessions.md, wrong-state
// calls, and a seeded random walk that checks the invariants.
#include "planner/executive.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "planner/analysis.hpp"
#include "planner/evaluator.hpp"
#include "planner/task_loader.hpp"
#include "test_util.hpp"

using namespace vap::planner;
using vap::planner::testing::chain_yaml;
using vap::planner::testing::parse;
using vap::planner::testing::plan_of;
using vap::planner::testing::task_yaml;

namespace {

struct Bundled {
  std::string name;
  Task task;
};

std::vector<Bundled> bundled_tasks() {
  std::vector<Bundled> out;
  for (const auto& file : vap::planner::testing::yaml_files(VAP_TASKS_DIR)) {
    out.push_back({file.stem().string(), load_task_file(file.string())});
  }
  return out;
}

bool is_bin_picking(const std::string& name) { return name.rfind("bin-picking", 0) == 0; }

PlanInfo info_of(const Task& task, const Plan& plan, const std::string& planner = "fixed") {
  return {static_cast<int>(autonomous_subtasks(task, plan).size()), planner};
}

Plan all_autonomous_plan(const Task& task) { return plan_with_autonomous(task, task.switchable()); }

Plan vap_plus_optimal_plan(const Task& task) {
  Evaluator evaluator(task);
  const VapPlus v = vap_plus(task, evaluator);
  EXPECT_GE(v.optimal_level, 0);
  return plan_with_autonomous(task, v.levels[v.optimal_level].autonomous);
}

struct NamedPlan {
  std::string name;
  Plan plan;
};
std::vector<NamedPlan> three_plans(const Task& task) {
  return {{"all manual", all_manual_plan(task)},
          {"all autonomous", all_autonomous_plan(task)},
          {"VAP+ optimal", vap_plus_optimal_plan(task)}};
}

// Independent of the executive: from `node`, follow the evaluator's groups
// through pass-through nodes to the first node that runs a subtask (or the goal).
int first_module_node(const Task& task, const Evaluation& e, int node) {
  while (node != task.goal && task.nodes[node].subtask < 0) {
    const int g = e.node_groups[node];
    EXPECT_GE(g, 0);
    EXPECT_EQ(task.nodes[node].groups[g].edges.size(), 1u);
    node = task.nodes[node].groups[g].edges[0].to;
  }
  return node;
}

// The module nodes of the policy's all-success path from the start.
std::vector<int> policy_path(const Task& task, const Plan& plan) {
  const Evaluation e = evaluate_plan(task, plan);
  std::vector<int> path;
  int node = first_module_node(task, e, task.start);
  while (node != task.goal && path.size() <= task.nodes.size()) {
    path.push_back(node);
    const int g = e.node_groups[node];
    EXPECT_GE(g, 0);
    node = first_module_node(task, e, task.nodes[node].groups[g].edges[0].to);
  }
  return path;
}

Executive started(const Task& task, const Plan& plan, ExecutiveOptions options = {}) {
  Executive x(task, options);
  x.set_plan(plan, info_of(task, plan));
  x.start_trial();
  return x;
}

// Reports success (edge 0 where a group has several) `n` times.
void succeed(Executive& x, int n) {
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(x.state().phase, Phase::Running);
    x.success(0);
  }
}

// Asserts that `call` throws std::logic_error (not std::invalid_argument)
// whose message names `name` and the state.
template <typename F>
void expect_state_error(F call, const std::string& name, const std::string& state) {
  try {
    call();
    ADD_FAILURE() << name << " did not throw";
  } catch (const std::invalid_argument& e) {
    ADD_FAILURE() << name << " threw invalid_argument: " << e.what();
  } catch (const std::logic_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(name + "()"), std::string::npos) << what;
    EXPECT_NE(what.find("'" + state + "'"), std::string::npos) << what;
  }
}

const std::string kSubtasksAB =
    "  - {id: a, autonomous: {p: 0.9, cost: 1}, manual: {p: 0.8, cost: 2}}\n"
    "  - {id: b, autonomous: {p: 0.7, cost: 3}, manual: {p: 0.9, cost: 4}}\n";

template <typename T>
const T& as(const ExecutiveEvent& e) {
  return std::get<T>(e);
}

}  // namespace

TEST(ExecutiveWalk, AllSuccessPathsReachTheGoalUnderThreePlans) {
  for (const Bundled& b : bundled_tasks()) {
    for (const NamedPlan& np : three_plans(b.task)) {
      SCOPED_TRACE(b.name + ", " + np.name);
      const Task& task = b.task;
      const std::vector<int> expected = policy_path(task, np.plan);
      ASSERT_FALSE(expected.empty());
      Executive x(task);
      x.set_plan(np.plan, info_of(task, np.plan, "vap+"));
      const TrialStart ts = x.start_trial();
      EXPECT_EQ(ts.trial, 1);
      EXPECT_TRUE(ts.feasible);
      EXPECT_DOUBLE_EQ(ts.expected_cost, evaluate_plan(task, np.plan).expected_cost);
      std::vector<int> visited;
      std::set<int> subtasks;
      while (x.state().phase == Phase::Running && visited.size() <= task.nodes.size()) {
        const ExecutiveState& s = x.state();
        visited.push_back(s.node);
        EXPECT_EQ(s.subtask, task.nodes[s.node].subtask);
        EXPECT_EQ(s.mode, np.plan[s.subtask]) << "module runs the plan's mode";
        EXPECT_EQ(s.attempt, 1);
        EXPECT_TRUE(subtasks.insert(s.subtask).second) << "subtask repeated on an all-success path";
        x.success();
      }
      EXPECT_EQ(visited, expected);
      EXPECT_EQ(x.state().phase, Phase::Ended);
      EXPECT_EQ(x.state().outcome, TrialOutcome::Success);
      EXPECT_EQ(x.state().module_runs, static_cast<int>(expected.size()));
      EXPECT_EQ(x.state().failure_cost, 0.0);
      // Every success edge taken exists in the graph, from S to G.
      const Evaluation e = evaluate_plan(task, np.plan);
      for (std::size_t i = 0; i + 1 < visited.size(); ++i) {
        const Group& g = task.nodes[visited[i]].groups[e.node_groups[visited[i]]];
        EXPECT_EQ(first_module_node(task, e, g.edges[0].to), visited[i + 1]);
      }
      // Bin picking: every path runs all five subtasks once, grasp last.
      if (is_bin_picking(b.name)) {
        EXPECT_EQ(subtasks.size(), 5u);
        EXPECT_EQ(task.subtasks[task.nodes[visited.back()].subtask].id, "grasp");
      }
    }
  }
}

TEST(ExecutiveWalk, PolicyEqualsEvaluatorNodeGroupsOnEveryPlan) {
  for (const Bundled& b : bundled_tasks()) {
    SCOPED_TRACE(b.name);
    const std::size_t k = b.task.switchable().size();
    for (std::uint64_t mask = 0; mask < (std::uint64_t{1} << k); ++mask) {
      const Plan plan = vap::planner::testing::plan_of_mask(b.task, mask);
      const Evaluation e = evaluate_plan(b.task, plan);
      Executive x = started(b.task, plan);
      EXPECT_EQ(x.policy(), e.node_groups);
      int steps = 0;
      while (x.state().phase == Phase::Running && ++steps < 100) {
        const int node = x.state().node;
        ASSERT_EQ(x.state().group, e.node_groups[node]) << "mask " << mask << " node " << b.task.nodes[node].id;
        EXPECT_EQ(x.policy_group(), e.node_groups[node]);
        EXPECT_FALSE(x.state().group_chosen);
        x.success();
      }
      EXPECT_EQ(x.state().outcome, TrialOutcome::Success) << "mask " << mask;
    }
  }
}

TEST(ExecutiveChoice, ChoosingAnEnabledAlternativeTakesTheOtherBranch) {
  for (const Bundled& b : bundled_tasks()) {
    for (const NamedPlan& np : three_plans(b.task)) {
      SCOPED_TRACE(b.name + ", " + np.name);
      const Task& task = b.task;
      const Evaluation e = evaluate_plan(task, np.plan);
      // Each position of the path where the node offers a choice.
      const std::vector<int> path = policy_path(task, np.plan);
      int choices = 0;
      for (std::size_t i = 0; i < path.size(); ++i) {
        Executive x = started(task, np.plan);
        succeed(x, static_cast<int>(i));
        ASSERT_EQ(x.state().node, path[i]);
        const std::vector<int> enabled = x.enabled_groups();
        for (int g : enabled) {
          if (g == e.node_groups[path[i]]) continue;
          ++choices;
          Executive y = x;
          y.choose_group(g);
          EXPECT_EQ(y.state().group, g);
          EXPECT_TRUE(y.state().group_chosen);
          EXPECT_EQ(y.policy_group(), e.node_groups[path[i]]) << "the policy's pick is still shown";
          y.success();
          const int target = first_module_node(task, e, task.nodes[path[i]].groups[g].edges[0].to);
          const int policy_target =
              first_module_node(task, e, task.nodes[path[i]].groups[e.node_groups[path[i]]].edges[0].to);
          EXPECT_NE(target, policy_target);
          if (target == task.goal) {
            EXPECT_EQ(y.state().outcome, TrialOutcome::Success);
          } else {
            EXPECT_EQ(y.state().node, target);
            EXPECT_FALSE(y.state().group_chosen) << "a choice holds for one node only";
          }
        }
      }
      // Bin picking: after XY and selection, "lower then rotate" or "rotate then lower" (model II).
      if (is_bin_picking(b.name)) {
        EXPECT_GE(choices, 1);
      }
    }
  }
}

TEST(ExecutiveChoice, DisabledAndUnknownGroupsAreRejected) {
  int disabled_seen = 0;
  for (const Bundled& b : bundled_tasks()) {
    for (const NamedPlan& np : three_plans(b.task)) {
      SCOPED_TRACE(b.name + ", " + np.name);
      Executive x = started(b.task, np.plan);
      while (x.state().phase == Phase::Running) {
        const Node& node = b.task.nodes[x.state().node];
        const std::vector<int> enabled = x.enabled_groups();
        for (int g = 0; g < static_cast<int>(node.groups.size()); ++g) {
          bool on = true;
          for (const Condition& c : node.groups[g].when) on = on && np.plan[c.subtask] == c.mode;
          EXPECT_EQ(std::count(enabled.begin(), enabled.end(), g), on ? 1 : 0);
          if (on) continue;
          ++disabled_seen;
          const int before = x.state().group;
          EXPECT_THROW(x.choose_group(g), std::invalid_argument);
          EXPECT_EQ(x.state().group, before);
          EXPECT_FALSE(x.state().group_chosen);
        }
        EXPECT_THROW(x.choose_group(-1), std::invalid_argument);
        EXPECT_THROW(x.choose_group(static_cast<int>(node.groups.size())), std::invalid_argument);
        x.success();
      }
      EXPECT_EQ(x.state().outcome, TrialOutcome::Success);
    }
  }
  // disinfection's n_kin -> n_place needs manual kinematics, and the
  // all-autonomous plan passes n_kin.
  EXPECT_GE(disabled_seen, 1);
}

TEST(ExecutiveChoice, DisinfectionKinematicsSkipNeedsManualKinematics) {
  const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/disinfection-average.yaml");
  const int kin = task.node_index("n_kin");
  for (Mode m : {Mode::Autonomous, Mode::Manual}) {
    Plan plan = all_manual_plan(task);
    plan[task.subtask_index("kinematics")] = m;
    plan[task.subtask_index("alignment")] = Mode::Autonomous;  // so S goes through n_target
    Executive x = started(task, plan);
    while (x.state().phase == Phase::Running && x.state().node != kin) x.success();
    ASSERT_EQ(x.state().node, kin);
    if (m == Mode::Autonomous) {
      EXPECT_EQ(x.enabled_groups(), std::vector<int>{0});
      EXPECT_THROW(x.choose_group(1), std::invalid_argument);
    } else {
      EXPECT_EQ(x.enabled_groups(), (std::vector<int>{0, 1}));
      const int other = 1 - x.policy_group();
      x.choose_group(other);
      x.success();
      EXPECT_EQ(x.state().node, task.node_index(other == 1 ? "n_place" : "n_mode"));
    }
  }
}

TEST(ExecutiveOutcomes, SoftErrorsRepeatTheSameModuleWithAttemptPlusOne) {
  for (const Bundled& b : bundled_tasks()) {
    for (const NamedPlan& np : three_plans(b.task)) {
      SCOPED_TRACE(b.name + ", " + np.name);
      const std::vector<int> path = policy_path(b.task, np.plan);
      for (std::size_t i = 0; i < path.size(); ++i) {
        Executive x = started(b.task, np.plan);
        succeed(x, static_cast<int>(i));
        const ExecutiveState first = x.state();
        x.take_events();
        for (int k = 2; k <= 4; ++k) {
          x.soft_error();
          const ExecutiveState& s = x.state();
          ASSERT_EQ(s.phase, Phase::Running);
          EXPECT_EQ(s.node, first.node);
          EXPECT_EQ(s.subtask, first.subtask);
          EXPECT_EQ(s.mode, first.mode);
          EXPECT_EQ(s.attempt, k);
          EXPECT_EQ(s.soft_errors, k - 1);
          EXPECT_EQ(s.module_runs, static_cast<int>(i) + k);
        }
        const auto events = x.take_events();
        ASSERT_EQ(events.size(), 6u);
        for (std::size_t j = 0; j < events.size(); j += 2) {
          EXPECT_EQ(as<ModuleEndEvent>(events[j]).outcome, ModuleOutcome::SoftError);
          EXPECT_EQ(as<ModuleEndEvent>(events[j]).node, b.task.nodes[first.node].id);
          EXPECT_EQ(as<ModuleStartEvent>(events[j + 1]).node, b.task.nodes[first.node].id);
          EXPECT_EQ(as<ModuleStartEvent>(events[j + 1]).mode, first.mode);
        }
        // The retried module then succeeds and the walk goes on as before.
        x.success();
        if (i + 1 < path.size()) {
          EXPECT_EQ(x.state().node, path[i + 1]);
        }
        if (i + 1 < path.size()) {
          EXPECT_EQ(x.state().attempt, 1);
        }
      }
    }
  }
}

TEST(ExecutiveOutcomes, HardFaultsFollowTheFilesOnFailure) {
  for (const Bundled& b : bundled_tasks()) {
    for (const NamedPlan& np : three_plans(b.task)) {
      SCOPED_TRACE(b.name + ", " + np.name);
      const Task& task = b.task;
      const Evaluation e = evaluate_plan(task, np.plan);
      const std::vector<int> path = policy_path(task, np.plan);
      for (std::size_t i = 0; i < path.size(); ++i) {
        Executive x = started(task, np.plan);
        succeed(x, static_cast<int>(i));
        const int node = path[i];
        const Mode mode = x.state().mode;
        const FailureTransition t = task.nodes[node].groups[e.node_groups[node]].on_failure[index_of(mode)];
        x.hard_fault();
        EXPECT_EQ(x.state().hard_faults, 1);
        EXPECT_DOUBLE_EQ(x.state().failure_cost, t.cost);
        ASSERT_NE(t.goto_node, kNoNode) << "every bundled failure continues somewhere";
        const int next = first_module_node(task, e, t.goto_node);
        ASSERT_EQ(x.state().phase, Phase::Running);
        EXPECT_EQ(x.state().node, next);
        EXPECT_EQ(x.state().attempt, t.goto_node == node ? 2 : 1);
        if (is_bin_picking(b.name)) {
          // goto S: the next module is the path's first subtask again, 3 s paid.
          EXPECT_EQ(t.goto_node, task.start);
          EXPECT_EQ(x.state().node, path[0]);
          EXPECT_DOUBLE_EQ(x.state().failure_cost, 3.0);
        }
        // After a restart, an all-success walk still reaches the goal.
        while (x.state().phase == Phase::Running) x.success();
        EXPECT_EQ(x.state().outcome, TrialOutcome::Success);
      }
    }
  }
}

TEST(ExecutiveOutcomes, DisinfectionFailureTargetsDependOnTheModule) {
  const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/disinfection-average.yaml");
  const int kin = task.node_index("n_kin");
  for (Mode m : {Mode::Autonomous, Mode::Manual}) {
    Plan plan = all_autonomous_plan(task);
    plan[task.subtask_index("kinematics")] = m;
    Executive x = started(task, plan);
    while (x.state().phase == Phase::Running && x.state().node != kin) x.success();
    ASSERT_EQ(x.state().node, kin);
    x.hard_fault();
    if (m == Mode::Autonomous) {  // reset: 17 s, back to S -> n_target (alignment autonomous)
      EXPECT_DOUBLE_EQ(x.state().failure_cost, 17.0);
      EXPECT_EQ(x.state().node, task.node_index("n_target"));
    } else {  // manual bounds fall back to alignment, free
      EXPECT_DOUBLE_EQ(x.state().failure_cost, 0.0);
      EXPECT_EQ(x.state().node, task.node_index("n_align"));
    }
  }
  // n_place manual: goto n_place itself, a re-attempt.
  Executive x = started(task, all_manual_plan(task));
  while (x.state().phase == Phase::Running && x.state().node != task.node_index("n_place")) x.success();
  ASSERT_EQ(x.state().phase, Phase::Running);
  x.hard_fault();
  EXPECT_EQ(x.state().node, task.node_index("n_place"));
  EXPECT_EQ(x.state().attempt, 2);
}

TEST(ExecutiveOutcomes, HardFaultWithoutGotoEndsTheTrialWithFailure) {
  const Task task = parse(chain_yaml(kSubtasksAB, {{"a"}, {"b", "{cost: 5}"}}));
  Executive x = started(task, all_manual_plan(task));
  x.success();
  ASSERT_EQ(task.subtasks[x.state().subtask].id, "b");
  x.hard_fault();
  EXPECT_EQ(x.state().phase, Phase::Ended);
  EXPECT_EQ(x.state().outcome, TrialOutcome::Failure);
  EXPECT_EQ(x.state().reason, "");
  EXPECT_DOUBLE_EQ(x.state().failure_cost, 5.0);
  EXPECT_EQ(x.state().hard_faults, 1);
  // A group-level on_failure overrides the node's, per mode.
  const Task t2 =
      parse(task_yaml(kSubtasksAB,
                      "    - {id: S, next: [{to: A}]}\n"
                      "    - {id: A, subtask: a, next: [{to: G, on_failure: {autonomous: {cost: 1, goto: S},"
                      " manual: {cost: 2}}}], on_failure: {cost: 9, goto: A}}\n"
                      "    - {id: G}\n"));
  Executive y = started(t2, all_manual_plan(t2));
  y.hard_fault();
  EXPECT_EQ(y.state().outcome, TrialOutcome::Failure);
  EXPECT_DOUBLE_EQ(y.state().failure_cost, 2.0);
  Executive z = started(t2, all_autonomous_plan(t2));
  z.hard_fault();
  EXPECT_EQ(z.state().phase, Phase::Running);
  EXPECT_EQ(z.state().node, t2.node_index("A"));
  EXPECT_EQ(z.state().attempt, 1) << "came back through S, not a retry at A";
  EXPECT_DOUBLE_EQ(z.state().failure_cost, 1.0);
}

TEST(ExecutiveLevels, ALevelChangeDuringAModuleAppliesAtTheNextBoundary) {
  for (const Bundled& b : bundled_tasks()) {
    SCOPED_TRACE(b.name);
    const Task& task = b.task;
    const Plan manual = all_manual_plan(task);
    const Plan autonomous = all_autonomous_plan(task);
    Executive x(task);
    x.set_plan(manual, info_of(task, manual, "vap"));
    x.start_trial();
    x.take_events();
    ASSERT_EQ(x.state().phase, Phase::Running);
    const int node = x.state().node;
    x.set_plan(autonomous, info_of(task, autonomous, "vap"));
    const auto events = x.take_events();
    ASSERT_EQ(events.size(), 1u);
    EXPECT_EQ(as<LevelChangedEvent>(events[0]).level, static_cast<int>(task.switchable().size()));
    EXPECT_EQ(as<LevelChangedEvent>(events[0]).planner, "vap");
    EXPECT_EQ(x.state().mode, Mode::Manual) << "the running module keeps its mode";
    EXPECT_EQ(x.state().node, node);
    x.soft_error();
    EXPECT_EQ(x.state().mode, Mode::Manual) << "a retry re-runs the same module";
    x.success();
    ASSERT_EQ(x.state().phase, Phase::Running);
    EXPECT_EQ(x.state().mode, Mode::Autonomous) << "the next module runs the new plan";
    x.take_events();
    // Same level and planner again: no event; another planner: an event.
    x.set_plan(autonomous, info_of(task, autonomous, "vap"));
    EXPECT_TRUE(x.take_events().empty());
    x.set_plan(autonomous, info_of(task, autonomous, "vap+"));
    EXPECT_EQ(x.take_events().size(), 1u);
    // A trial started after the change records the new plan.
    x.abort_trial();
    x.start_trial();
    const auto more = x.take_events();
    const auto& ts = as<TrialStartEvent>(more.at(1));  // after trial_end of trial 1
    EXPECT_EQ(ts.trial, 2);
    EXPECT_EQ(ts.planner, "vap+");
    for (const auto& entry : ts.plan) EXPECT_EQ(entry.second, Mode::Autonomous);
  }
}

TEST(ExecutiveLevels, TheRunningSubtasksWhenUsesTheModeThatRuns) {
  // n_kin: group 1 (skip P5) needs manual kinematics. Kinematics runs manual,
  // then the plan switches it to autonomous: the group stays enabled (manual
  // bounds were set), and the operator's choice of it survives.
  const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/disinfection-average.yaml");
  const int kin = task.node_index("n_kin");
  const Plan manual = all_manual_plan(task);
  Executive x = started(task, manual);
  while (x.state().phase == Phase::Running && x.state().node != kin) x.success();
  ASSERT_EQ(x.state().node, kin);
  x.choose_group(1);
  const Plan autonomous = all_autonomous_plan(task);
  x.set_plan(autonomous, info_of(task, autonomous));
  EXPECT_EQ(x.state().mode, Mode::Manual);
  EXPECT_EQ(x.enabled_groups(), (std::vector<int>{0, 1}));
  EXPECT_EQ(x.state().group, 1);
  EXPECT_TRUE(x.state().group_chosen);
  // The policy is the evaluator's under the effective plan.
  Plan effective = autonomous;
  effective[task.subtask_index("kinematics")] = Mode::Manual;
  EXPECT_EQ(x.policy_group(), evaluate_plan(task, effective).node_groups[kin]);
  x.success();
  EXPECT_EQ(x.state().node, task.node_index("n_place"));
  EXPECT_EQ(x.state().mode, Mode::Autonomous);

  // The other way: autonomous kinematics running, plan goes manual: the skip stays disabled.
  Executive y = started(task, autonomous);
  while (y.state().phase == Phase::Running && y.state().node != kin) y.success();
  y.set_plan(manual, info_of(task, manual));
  EXPECT_EQ(y.enabled_groups(), std::vector<int>{0});
  EXPECT_THROW(y.choose_group(1), std::invalid_argument);
}

TEST(ExecutiveLevels, AChoiceThePlanChangeDisablesFallsBackToThePolicy) {
  // Group 1 at A needs b manual (a later subtask): chosen, then b goes autonomous.
  const Task task = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{to: A}]}\n"
                                    "    - {id: A, subtask: a, next: [{to: B}, {to: B2, when: {b: manual}}]}\n"
                                    "    - {id: B, subtask: b, next: [{to: G}]}\n"
                                    "    - {id: B2, subtask: b, next: [{to: G}]}\n"
                                    "    - {id: G}\n"));
  Executive x = started(task, all_manual_plan(task));
  x.choose_group(1);
  const Plan b_auto = plan_of(task, {"b"});
  x.set_plan(b_auto, info_of(task, b_auto));
  EXPECT_EQ(x.state().group, 0);
  EXPECT_FALSE(x.state().group_chosen);
  x.success();
  EXPECT_EQ(x.state().node, task.node_index("B"));
}

TEST(ExecutiveLimits, TheModuleRunLimitEndsEndlessRetries) {
  const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/bin-picking-cluttered-trial2.yaml");
  ExecutiveOptions options;
  options.max_module_runs = 50;
  {
    Executive x = started(task, all_manual_plan(task), options);
    int calls = 0;
    while (x.state().phase == Phase::Running && calls < 1000) {
      x.soft_error();
      ++calls;
    }
    EXPECT_EQ(calls, 50);
    EXPECT_EQ(x.state().outcome, TrialOutcome::Failure);
    EXPECT_NE(x.state().reason.find("module-run limit (50)"), std::string::npos) << x.state().reason;
    EXPECT_EQ(x.state().module_runs, 50);
    EXPECT_THROW(x.soft_error(), std::logic_error);
  }
  {
    // Hard faults that go back to S forever.
    Executive x = started(task, all_manual_plan(task), options);
    int calls = 0;
    while (x.state().phase == Phase::Running && calls < 1000) {
      x.success();
      x.hard_fault();
      ++calls;
    }
    EXPECT_EQ(x.state().outcome, TrialOutcome::Failure);
    EXPECT_EQ(x.state().module_runs, 50);
    EXPECT_EQ(calls, 25);
    EXPECT_DOUBLE_EQ(x.state().failure_cost, 25 * 3.0);
    EXPECT_NE(x.state().reason.find("module-run limit"), std::string::npos);
    const auto events = x.take_events();
    EXPECT_EQ(event_name(events.back()), std::string("trial_end"));
  }
  // The default is 1000.
  EXPECT_EQ(ExecutiveOptions{}.max_module_runs, 1000);
  Executive x = started(task, all_manual_plan(task));
  while (x.state().phase == Phase::Running) x.soft_error();
  EXPECT_EQ(x.state().module_runs, 1000);
  EXPECT_THROW(Executive(task, ExecutiveOptions{0, 10}), std::invalid_argument);
  EXPECT_THROW(Executive(task, ExecutiveOptions{10, 0}), std::invalid_argument);
}

TEST(ExecutiveLimits, TheEventBufferIsBounded) {
  const Task task = load_task_file(std::string(VAP_TASKS_DIR) + "/bin-picking-cluttered-trial2.yaml");
  ExecutiveOptions options;
  options.max_buffered_events = 10;
  Executive x = started(task, all_manual_plan(task), options);  // level_changed, trial_start, module_start
  for (int i = 0; i < 20; ++i) x.soft_error();                  // 40 more
  const auto events = x.take_events();
  EXPECT_EQ(events.size(), 10u);
  EXPECT_EQ(x.dropped_events(), 33u);
  EXPECT_EQ(event_name(events.back()), std::string("module_start"));  // the newest are kept
  EXPECT_TRUE(x.take_events().empty()) << "taken events are gone";
}

TEST(ExecutiveEvents, TheSequenceAndFieldsAreExact) {
  const Task task = parse(chain_yaml(kSubtasksAB, {{"a"}, {"b", "{cost: 2, goto: S}"}}));
  Executive x(task);
  const Plan plan = plan_of(task, {"b"});
  x.set_plan(plan, {1, "vap+"});
  x.start_trial();
  x.success();      // A
  x.soft_error();   // B
  x.hard_fault();   // B -> S
  x.success();      // A
  x.success(0);     // B -> G
  x.start_trial();  // trial 2
  x.abort_trial();

  const auto e = x.take_events();
  std::vector<std::string> names;
  for (const auto& ev : e) names.push_back(event_name(ev));
  EXPECT_EQ(names, (std::vector<std::string>{"level_changed", "trial_start", "module_start", "module_end",
                                             "module_start", "module_end", "module_start", "module_end", "module_start",
                                             "module_end", "module_start", "module_end", "trial_end", "trial_start",
                                             "module_start", "trial_end"}));
  ASSERT_EQ(e.size(), 16u);
  EXPECT_EQ(as<LevelChangedEvent>(e[0]).level, 1);
  EXPECT_EQ(as<LevelChangedEvent>(e[0]).planner, "vap+");
  const auto& ts = as<TrialStartEvent>(e[1]);
  EXPECT_EQ(ts.trial, 1);
  EXPECT_EQ(ts.level, 1);
  EXPECT_EQ(ts.planner, "vap+");
  using Entry = std::pair<std::string, Mode>;
  EXPECT_EQ(ts.plan, (std::vector<Entry>{{"a", Mode::Manual}, {"b", Mode::Autonomous}}));
  struct Module {
    std::string node, subtask;
    Mode mode;
    ModuleOutcome outcome;
  };
  const std::vector<Module> modules{{"A", "a", Mode::Manual, ModuleOutcome::Success},
                                    {"B", "b", Mode::Autonomous, ModuleOutcome::SoftError},
                                    {"B", "b", Mode::Autonomous, ModuleOutcome::HardFault},
                                    {"A", "a", Mode::Manual, ModuleOutcome::Success},
                                    {"B", "b", Mode::Autonomous, ModuleOutcome::Success}};
  for (std::size_t i = 0; i < modules.size(); ++i) {
    SCOPED_TRACE(i);
    const auto& s = as<ModuleStartEvent>(e[2 + 2 * i]);
    const auto& m = as<ModuleEndEvent>(e[3 + 2 * i]);
    EXPECT_EQ(s.trial, 1);
    EXPECT_EQ(s.node, modules[i].node);
    EXPECT_EQ(s.subtask, modules[i].subtask);
    EXPECT_EQ(s.mode, modules[i].mode);
    EXPECT_EQ(m.trial, 1);
    EXPECT_EQ(m.node, modules[i].node);
    EXPECT_EQ(m.subtask, modules[i].subtask);
    EXPECT_EQ(m.mode, modules[i].mode);
    EXPECT_EQ(m.outcome, modules[i].outcome);
  }
  EXPECT_EQ(as<TrialEndEvent>(e[12]).trial, 1);
  EXPECT_EQ(as<TrialEndEvent>(e[12]).outcome, TrialOutcome::Success);
  EXPECT_EQ(as<TrialStartEvent>(e[13]).trial, 2);
  EXPECT_EQ(as<ModuleStartEvent>(e[14]).trial, 2);
  EXPECT_EQ(as<TrialEndEvent>(e[15]).trial, 2);
  EXPECT_EQ(as<TrialEndEvent>(e[15]).outcome, TrialOutcome::Aborted);
  EXPECT_EQ(x.state().trial, 2);
  EXPECT_EQ(x.state().outcome, TrialOutcome::Aborted);

  EXPECT_STREQ(to_string(ModuleOutcome::SoftError), "soft_error");
  EXPECT_STREQ(to_string(ModuleOutcome::HardFault), "hard_fault");
  EXPECT_STREQ(to_string(TrialOutcome::Failure), "failure");
  EXPECT_STREQ(to_string(TrialOutcome::Aborted), "aborted");
}

TEST(ExecutiveEvents, BundledWalkEventsFollowThePath) {
  for (const Bundled& b : bundled_tasks()) {
    SCOPED_TRACE(b.name);
    const Plan plan = vap_plus_optimal_plan(b.task);
    const std::vector<int> path = policy_path(b.task, plan);
    Executive x(b.task);
    x.set_plan(plan, info_of(b.task, plan, "vap+"));
    x.take_events();
    x.start_trial();
    while (x.state().phase == Phase::Running) x.success();
    const auto e = x.take_events();
    ASSERT_EQ(e.size(), 2 * path.size() + 2);
    EXPECT_EQ(as<TrialStartEvent>(e.front()).level, info_of(b.task, plan).level);
    EXPECT_EQ(as<TrialStartEvent>(e.front()).plan.size(), b.task.subtasks.size());
    for (std::size_t i = 0; i < path.size(); ++i) {
      const Node& n = b.task.nodes[path[i]];
      EXPECT_EQ(as<ModuleStartEvent>(e[1 + 2 * i]).node, n.id);
      EXPECT_EQ(as<ModuleStartEvent>(e[1 + 2 * i]).subtask, b.task.subtasks[n.subtask].id);
      EXPECT_EQ(as<ModuleStartEvent>(e[1 + 2 * i]).mode, plan[n.subtask]);
      EXPECT_EQ(as<ModuleEndEvent>(e[2 + 2 * i]).node, n.id);
      EXPECT_EQ(as<ModuleEndEvent>(e[2 + 2 * i]).outcome, ModuleOutcome::Success);
    }
    EXPECT_EQ(as<TrialEndEvent>(e.back()).outcome, TrialOutcome::Success);
    EXPECT_EQ(as<TrialEndEvent>(e.back()).trial, 1);
  }
}

TEST(ExecutiveErrors, CallsInTheWrongStateThrow) {
  const Task task = parse(chain_yaml(kSubtasksAB, {{"a"}, {"b", "{cost: 2}"}}));
  Executive x(task);
  expect_state_error([&] { x.start_trial(); }, "start_trial", "idle");  // no plan yet
  expect_state_error([&] { x.success(); }, "success", "idle");
  expect_state_error([&] { x.soft_error(); }, "soft_error", "idle");
  expect_state_error([&] { x.hard_fault(); }, "hard_fault", "idle");
  expect_state_error([&] { x.abort_trial(); }, "abort_trial", "idle");
  expect_state_error([&] { x.choose_group(0); }, "choose_group", "idle");
  expect_state_error([&] { x.enabled_groups(); }, "enabled_groups", "idle");
  expect_state_error([&] { x.policy_group(); }, "policy_group", "idle");
  EXPECT_EQ(x.state().trial, 0);
  EXPECT_TRUE(x.take_events().empty());

  x.set_plan(all_manual_plan(task), {0, "fixed"});
  x.start_trial();
  expect_state_error([&] { x.start_trial(); }, "start_trial", "running");
  EXPECT_EQ(x.state().trial, 1);
  x.success();
  x.hard_fault();  // no goto: ended
  ASSERT_EQ(x.state().phase, Phase::Ended);
  for (auto call : {+[](Executive& e) { e.success(); }, +[](Executive& e) { e.soft_error(); },
                    +[](Executive& e) { e.hard_fault(); }, +[](Executive& e) { e.abort_trial(); }}) {
    EXPECT_THROW(call(x), std::logic_error);
  }
  expect_state_error([&] { x.success(); }, "success", "ended");
  expect_state_error([&] { x.abort_trial(); }, "abort_trial", "ended");
  // The executive is unchanged by a rejected call and goes on.
  EXPECT_EQ(x.state().outcome, TrialOutcome::Failure);
  EXPECT_EQ(x.start_trial().trial, 2);
}

TEST(ExecutiveErrors, SetPlanRejectsBadPlans) {
  const std::string subtasks = kSubtasksAB + "  - {id: c, manual: {p: 0.5, cost: 1}}\n";
  const Task task = parse(chain_yaml(subtasks, {{"a"}, {"b"}, {"c"}}));
  Executive x(task);
  EXPECT_THROW(x.set_plan(Plan{Mode::Manual, Mode::Manual}, {0, "vap"}), std::invalid_argument);  // size
  EXPECT_THROW(x.set_plan(Plan{Mode::Manual, Mode::Manual, Mode::Autonomous}, {0, "vap"}),
               std::invalid_argument);  // c is fixed manual
  EXPECT_THROW(x.set_plan(Plan{Mode::Autonomous, Mode::Manual, Mode::Manual}, {0, "vap"}),
               std::invalid_argument);  // level is 1
  EXPECT_THROW(x.set_plan(all_manual_plan(task), {0, "greedy"}), std::invalid_argument);
  try {
    x.set_plan(Plan{Mode::Manual, Mode::Manual, Mode::Autonomous}, {0, "vap"});
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'c'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(x.has_plan());
  EXPECT_TRUE(x.take_events().empty());
  x.set_plan(Plan{Mode::Autonomous, Mode::Manual, Mode::Manual}, {1, "vap"});
  EXPECT_TRUE(x.has_plan());
  EXPECT_TRUE(x.plan_feasible());
}

TEST(ExecutiveModelIII, AGroupWithSeveralEdgesNeedsTheEdgeThatHappened) {
  const Task task = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{to: A}]}\n"
                                    "    - id: A\n"
                                    "      subtask: a\n"
                                    "      next: [{edges: [{to: B, share: 0.6}, {to: G, share: 0.4}]}]\n"
                                    "      on_failure: {cost: 1, goto: S}\n"
                                    "    - {id: B, subtask: b, next: [{to: G}]}\n"
                                    "    - {id: G}\n"));
  Executive x = started(task, all_manual_plan(task));
  ASSERT_EQ(x.state().node, task.node_index("A"));
  EXPECT_THROW(x.success(), std::invalid_argument);
  EXPECT_THROW(x.success(2), std::invalid_argument);
  EXPECT_THROW(x.success(-1), std::invalid_argument);
  EXPECT_EQ(x.state().node, task.node_index("A")) << "a rejected outcome changes nothing";
  EXPECT_TRUE(x.take_events().size() == 3u);  // level_changed, trial_start, module_start; no module_end
  Executive y = x;
  x.success(0);
  EXPECT_EQ(x.state().node, task.node_index("B"));
  y.success(1);
  EXPECT_EQ(y.state().outcome, TrialOutcome::Success);
  // With one edge, the index is implied; 0 is accepted, anything else is not.
  EXPECT_THROW(x.success(1), std::invalid_argument);
  x.success(0);
  EXPECT_EQ(x.state().outcome, TrialOutcome::Success);
}

TEST(ExecutiveModelIII, APassThroughBranchWaitsForTheEdge) {
  const Task task = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{edges: [{to: A}, {to: B}]}, {to: B}]}\n"
                                    "    - {id: A, subtask: a, next: [{to: G}]}\n"
                                    "    - {id: B, subtask: b, next: [{to: G}]}\n"
                                    "    - {id: G}\n"));
  const Plan plan = all_manual_plan(task);
  const Evaluation e = evaluate_plan(task, plan);
  ASSERT_EQ(e.node_groups[task.start], 0);  // 0.5 * 2 + 0.5 * 4 < 4
  Executive x = started(task, plan);
  ASSERT_EQ(x.state().phase, Phase::Branch);
  EXPECT_EQ(x.state().node, task.start);
  EXPECT_EQ(x.state().module_runs, 0);
  expect_state_error([&] { x.soft_error(); }, "soft_error", "branch");
  expect_state_error([&] { x.hard_fault(); }, "hard_fault", "branch");
  EXPECT_THROW(x.success(), std::invalid_argument);
  Executive y = x;
  x.success(1);
  EXPECT_EQ(x.state().node, task.node_index("B"));
  y.choose_group(1);
  y.success();
  EXPECT_EQ(y.state().node, task.node_index("B"));
  const auto events = x.take_events();
  EXPECT_EQ(event_name(events.back()), std::string("module_start"));
  EXPECT_EQ(as<ModuleStartEvent>(events.back()).node, "B");
}

// S offers A first or B first (two single-edge groups); a failure of A goes
// back to S. The policy takes A ((2 + 0.2 * 1) / 0.8 = 2.75 against
// (4 + 0.1 * 1) / 0.9 = 4.6 for B, manual modules); the chooser is
// asked at the start and after every return to S, and nowhere else.
TEST(ExecutivePassThrough, AChooserPicksTheGroupAtEveryCrossingOfAPassThroughNode) {
  const Task task = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{to: A}, {to: B}]}\n"
                                    "    - {id: A, subtask: a, next: [{to: G}], on_failure: {cost: 1, goto: S}}\n"
                                    "    - {id: B, subtask: b, next: [{to: G}], on_failure: {cost: 1, goto: S}}\n"
                                    "    - {id: G}\n"));
  const Plan plan = all_manual_plan(task);
  ASSERT_EQ(evaluate_plan(task, plan).node_groups[task.start], 0);
  Executive policy = started(task, plan);
  EXPECT_EQ(policy.state().node, task.node_index("A")) << "no chooser: the policy's group";

  Executive x(task);
  x.set_plan(plan, info_of(task, plan));
  std::vector<std::string> asked;
  std::vector<std::vector<int>> offered;
  int next = 1;
  x.set_pass_through_chooser([&](const Node& node, const std::vector<int>& enabled) {
    asked.push_back(node.id);
    offered.push_back(enabled);
    return next;
  });
  x.start_trial();
  EXPECT_EQ(x.state().node, task.node_index("B"));
  x.hard_fault();  // back to S: asked again
  EXPECT_EQ(x.state().node, task.node_index("B"));
  next = -1;  // the policy's pick
  x.hard_fault();
  EXPECT_EQ(x.state().node, task.node_index("A"));
  x.success();
  EXPECT_EQ(x.state().outcome, TrialOutcome::Success);
  EXPECT_EQ(asked, (std::vector<std::string>{"S", "S", "S"}));
  EXPECT_EQ(offered.front(), (std::vector<int>{0, 1}));

  Executive y(task);
  y.set_plan(plan, info_of(task, plan));
  y.set_pass_through_chooser([](const Node&, const std::vector<int>&) { return 2; });
  EXPECT_THROW(y.start_trial(), std::out_of_range);
}

// The chooser's group holds when it is a branch the world decides (two
// edges): the executive waits in it, not in the policy's (A alone: 2 < 3).
TEST(ExecutivePassThrough, AChosenGroupWithTwoEdgesIsTheBranchWaitedIn) {
  const Task task = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{to: A}, {edges: [{to: A}, {to: B}]}]}\n"
                                    "    - {id: A, subtask: a, next: [{to: G}]}\n"
                                    "    - {id: B, subtask: b, next: [{to: G}]}\n"
                                    "    - {id: G}\n"));
  const Plan plan = all_manual_plan(task);
  ASSERT_EQ(evaluate_plan(task, plan).node_groups[task.start], 0);
  Executive x(task);
  x.set_plan(plan, info_of(task, plan));
  x.set_pass_through_chooser([](const Node&, const std::vector<int>&) { return 1; });
  x.start_trial();
  ASSERT_EQ(x.state().phase, Phase::Branch);
  EXPECT_EQ(x.state().group, 1);
  x.set_plan(plan, info_of(task, plan));  // a re-plan keeps the chosen branch
  EXPECT_EQ(x.state().group, 1);
  x.success(1);
  EXPECT_EQ(x.state().node, task.node_index("B"));
}

// A pass-through node with one enabled group (the other's `when` does not
// hold under the plan) is crossed without asking.
TEST(ExecutivePassThrough, OneEnabledGroupIsNotAChoice) {
  const Task task = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{to: A}, {to: B, when: {a: manual}}]}\n"
                                    "    - {id: A, subtask: a, next: [{to: G}]}\n"
                                    "    - {id: B, subtask: b, next: [{to: G}]}\n"
                                    "    - {id: G}\n"));
  const Plan plan = all_autonomous_plan(task);
  Executive x(task);
  x.set_plan(plan, info_of(task, plan));
  int asked = 0;
  x.set_pass_through_chooser([&](const Node&, const std::vector<int>&) { return ++asked, 1; });
  x.start_trial();
  EXPECT_EQ(asked, 0);
  EXPECT_EQ(x.state().node, task.node_index("A"));
}

TEST(ExecutiveInfeasible, AnInfeasiblePlanIsReportedAndStillWalked) {
  // Manual a never succeeds and retries itself: a failure loop that never exits.
  const std::string subtasks =
      "  - {id: a, autonomous: {p: 0.9, cost: 1}, manual: {p: 0, cost: 2}}\n"
      "  - {id: b, autonomous: {p: 0.7, cost: 3}, manual: {p: 0.9, cost: 4}}\n";
  const Task task = parse(chain_yaml(subtasks, {{"a", "{cost: 0, goto: A}"}, {"b"}}));
  ExecutiveOptions options;
  options.max_module_runs = 20;
  Executive x(task, options);
  x.set_plan(all_manual_plan(task), {0, "fixed"});
  EXPECT_FALSE(x.plan_feasible());
  const TrialStart ts = x.start_trial();
  EXPECT_FALSE(ts.feasible);
  EXPECT_EQ(ts.expected_cost, kInfeasible);
  ASSERT_EQ(x.state().phase, Phase::Running);
  while (x.state().phase == Phase::Running) x.hard_fault();
  EXPECT_EQ(x.state().outcome, TrialOutcome::Failure);
  EXPECT_EQ(x.state().module_runs, 20);
  // The operator may still beat the model.
  x.start_trial();
  x.success();
  x.success();
  EXPECT_EQ(x.state().outcome, TrialOutcome::Success);

  // A dead end: A's only group needs a autonomous.
  const Task dead = parse(task_yaml(kSubtasksAB,
                                    "    - {id: S, next: [{to: A}]}\n"
                                    "    - {id: A, subtask: a, next: [{to: G, when: {a: autonomous}}]}\n"
                                    "    - {id: G}\n"));
  Executive y(dead);
  y.set_plan(all_manual_plan(dead), {0, "fixed"});
  EXPECT_FALSE(y.start_trial().feasible);
  EXPECT_EQ(y.state().outcome, TrialOutcome::Failure);
  EXPECT_NE(y.state().reason.find("dead end at node 'A'"), std::string::npos) << y.state().reason;
  EXPECT_EQ(y.state().module_runs, 0);
  const Plan a_auto = plan_of(dead, {"a"});
  y.set_plan(a_auto, info_of(dead, a_auto));
  EXPECT_TRUE(y.start_trial().feasible);
  // The plan changes to manual while a runs autonomous: the group still holds (a ran autonomous).
  y.set_plan(all_manual_plan(dead), {0, "fixed"});
  EXPECT_EQ(y.state().group, 0);
  y.success();
  EXPECT_EQ(y.state().outcome, TrialOutcome::Success);
}

// Random valid calls over every bundled task: never a throw, and the
// invariants of the state and the event stream hold throughout.
TEST(ExecutiveRandom, RandomOutcomeSequencesKeepTheInvariants) {
  std::mt19937_64 rng(20240611);
  for (const Bundled& b : bundled_tasks()) {
    SCOPED_TRACE(b.name);
    const Task& task = b.task;
    ExecutiveOptions options;
    options.max_module_runs = 60;  // so some trials reach the limit
    Executive x(task, options);
    auto random_plan = [&] {
      const Plan p = vap::planner::testing::random_plan(task, rng);
      x.set_plan(p, info_of(task, p, rng() % 2 ? "vap" : "vap+"));
    };
    random_plan();
    int last_trial = 0;
    bool module_open = false;
    int open_trial = 0;
    std::string open_node;
    int ended_trials = 0;
    for (int step = 0; step < 4000; ++step) {
      const ExecutiveState s = x.state();
      const unsigned r = static_cast<unsigned>(rng() % 100);
      ASSERT_NO_THROW({
        if (r < 3) {
          random_plan();
        } else if (s.phase == Phase::Idle || s.phase == Phase::Ended) {
          x.start_trial();
        } else {
          if (r < 10) {
            const std::vector<int> enabled = x.enabled_groups();
            if (!enabled.empty()) x.choose_group(enabled[rng() % enabled.size()]);
          } else if (r < 12) {
            x.abort_trial();
          } else if (s.phase == Phase::Branch || r < 60) {
            const int g = x.state().group;
            const int edges = g < 0 ? 1 : static_cast<int>(task.nodes[s.node].groups[g].edges.size());
            x.success(static_cast<int>(rng() % static_cast<unsigned>(edges)));
          } else if (r < 80) {
            x.soft_error();
          } else {
            x.hard_fault();
          }
        }
      }) << "step "
         << step;

      const ExecutiveState& now = x.state();
      ASSERT_GE(now.trial, s.trial);
      if (now.phase == Phase::Running) {
        ASSERT_GE(now.subtask, 0);
        ASSERT_EQ(task.nodes[now.node].subtask, now.subtask) << "a running module's node has a subtask";
        ASSERT_GE(now.attempt, 1);
        ASSERT_LE(now.module_runs, options.max_module_runs);
        ASSERT_TRUE(task.subtasks[now.subtask].module(now.mode).has_value());
        if (now.group >= 0) {
          const std::vector<int> enabled = x.enabled_groups();
          ASSERT_NE(std::find(enabled.begin(), enabled.end(), now.group), enabled.end());
        }
      }
      if (now.phase == Phase::Ended) {
        ASSERT_TRUE(now.outcome.has_value());
      }
      if (now.phase != Phase::Ended) {
        ASSERT_FALSE(now.outcome.has_value());
      }

      for (const ExecutiveEvent& e : x.take_events()) {
        if (const auto* ts = std::get_if<TrialStartEvent>(&e)) {
          ASSERT_FALSE(module_open);
          ASSERT_EQ(ts->trial, last_trial + 1) << "trial numbers increase by one";
          last_trial = ts->trial;
        } else if (const auto* ms = std::get_if<ModuleStartEvent>(&e)) {
          ASSERT_FALSE(module_open) << "module_start before the previous module_end";
          ASSERT_EQ(ms->trial, last_trial);
          module_open = true;
          open_trial = ms->trial;
          open_node = ms->node;
        } else if (const auto* me = std::get_if<ModuleEndEvent>(&e)) {
          ASSERT_TRUE(module_open) << "module_end without module_start";
          ASSERT_EQ(me->trial, open_trial);
          ASSERT_EQ(me->node, open_node);
          module_open = false;
        } else if (const auto* te = std::get_if<TrialEndEvent>(&e)) {
          ASSERT_EQ(te->trial, last_trial);
          // Only an abort may close a running module (it has no outcome).
          if (module_open) {
            ASSERT_EQ(te->outcome, TrialOutcome::Aborted);
          }
          module_open = false;
          ++ended_trials;
        }
      }
    }
    EXPECT_EQ(x.dropped_events(), 0u);
    EXPECT_GE(ended_trials, 10);
  }
}

TEST(ExecutiveOutcomes, StopTrialEndsItAsAFailureWithTheReason) {
  const Task task = parse(chain_yaml(kSubtasksAB, {{"a"}, {"b", "{cost: 2}"}}));
  Executive x(task);
  expect_state_error([&] { x.stop_trial("why"); }, "stop_trial", "idle");
  x.set_plan(all_manual_plan(task), {0, "fixed"});
  x.start_trial();
  x.success();  // a done, b running
  x.take_events();
  x.stop_trial("stopped by the experimenter");
  EXPECT_EQ(x.state().phase, Phase::Ended);
  EXPECT_EQ(x.state().outcome, TrialOutcome::Failure);
  EXPECT_EQ(x.state().reason, "stopped by the experimenter");
  const std::vector<ExecutiveEvent> events = x.take_events();
  ASSERT_EQ(events.size(), 1u);  // no module_end for the running module
  const auto* end = std::get_if<TrialEndEvent>(&events[0]);
  ASSERT_NE(end, nullptr);
  EXPECT_EQ(end->outcome, TrialOutcome::Failure);
  expect_state_error([&] { x.stop_trial("again"); }, "stop_trial", "ended");
}
