// The executive: thesis §2.2 step 3, "the primary planner P".
//
// A pure state machine that walks a task graph under a live plan. It says
// which module runs next, takes the outcome the caller observed (success, soft
// error, hard fault), applies the task file's failure transitions and records
// the session events of docs/sessions.md. It has no clock, no threads and no
// I/O: the caller runs the modules, measures durations and stamps event times.
//
// Walk:
//   start_trial() -> pass-through nodes are crossed automatically -> a node
//   with a subtask: its module is Running -> success / soft_error / hard_fault
//   -> ... -> the goal (trial ends `success`), a failure without `goto` or a
//   dead end (`failure`), the module-run limit (`failure`), or abort_trial()
//   (`aborted`).
//
// Routing (docs/task-files.md §4-5): at a node with several groups the executive takes
// the plan's minimising group (Evaluator::node_groups, the policy), among the
// groups whose `when` holds. At a module node the operator may choose another
// enabled group (choose_group) until the outcome is reported.
//
// Level changes (thesis alg. 2.1 step 4: "prior to beginning any task"):
// set_plan() may be called at any time, but a module that is already running
// keeps its mode, and so does its soft-error retry at the same node; the new
// plan decides every module started from the next node on. While the module
// runs, the current node's enabled groups and policy are judged under the
// *effective* plan: the new plan with the running subtask at the mode that
// actually runs (a `when` on the running subtask describes what ran; one on a
// later subtask describes what will run).
//
// Errors: a call in the wrong state throws std::logic_error whose message
// names the call and the state ("success() while idle"); a bad argument (a
// plan of the wrong size, an unknown or disabled group, a missing or invalid
// edge index) throws std::invalid_argument, which derives from logic_error.
// Either way the executive is unchanged, so the caller may go on.
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "planner/evaluator.hpp"
#include "planner/task.hpp"

namespace vap::planner {

// What the caller observed when a module finished (docs/sessions.md module_end).
enum class ModuleOutcome : std::uint8_t { Success, SoftError, HardFault };
// How a trial ended (docs/sessions.md trial_end).
enum class TrialOutcome : std::uint8_t { Success, Failure, Aborted };

// The strings of docs/sessions.md: "success", "soft_error", "hard_fault";
// "success", "failure", "aborted".
const char* to_string(ModuleOutcome outcome);
const char* to_string(TrialOutcome outcome);

// Who made the plan and at which autonomy level (docs/task-files.md §4-5: the number of
// switchable subtasks run autonomously). Recorded in trial_start and
// level_changed so the statistics can group trials by level (docs/sessions.md).
struct PlanInfo {
  int level = 0;
  std::string planner;  // "vap", "vap+" or "fixed"
};

// Session events (docs/sessions.md), without `t` and `duration`: the caller stamps
// times when it takes them. Ids are the task file's, so a JSON writer needs
// nothing else.
struct TrialStartEvent {
  int trial = 0;  // 1, 2, ...
  int level = 0;
  std::string planner;
  std::vector<std::pair<std::string, Mode>> plan;  // every subtask, file order
};
struct ModuleStartEvent {
  int trial = 0;
  std::string node;
  std::string subtask;
  Mode mode = Mode::Manual;
};
struct ModuleEndEvent {
  int trial = 0;
  std::string node;
  std::string subtask;
  Mode mode = Mode::Manual;
  ModuleOutcome outcome = ModuleOutcome::Success;
};
struct TrialEndEvent {
  int trial = 0;
  TrialOutcome outcome = TrialOutcome::Success;
  // Why a trial failed when no module's failure transition said so ("dead
  // end ...", "module-run limit ..."); empty otherwise. Not in docs/sessions.md's
  // table: a writer may add it as an extra key or drop it.
  std::string reason;
};
struct LevelChangedEvent {
  int level = 0;
  std::string planner;
};
using ExecutiveEvent =
    std::variant<TrialStartEvent, ModuleStartEvent, ModuleEndEvent, TrialEndEvent, LevelChangedEvent>;
// The docs/sessions.md event name: "trial_start", "module_start", ...
const char* event_name(const ExecutiveEvent& event);

struct ExecutiveOptions {
  // Module executions allowed per trial. A plan whose failure loop never
  // exits (or an operator who never stops retrying) would otherwise walk
  // forever: when a module would start beyond this many, the trial ends
  // `failure` instead. Must be >= 1.
  int max_module_runs = 1000;
  // Events kept until take_events(). When full, the oldest are dropped (and
  // counted by dropped_events()), so memory stays bounded even if nobody
  // takes them. Must be >= 1.
  std::size_t max_buffered_events = 10000;
};

enum class Phase : std::uint8_t {
  Idle,     // no trial started yet
  Running,  // a module runs at `node`; waiting for its outcome
  // At a pass-through node whose group has several edges (model III): no
  // module runs, but the caller must say which edge the world took, with
  // success(edge). Tasks whose pass-through groups have one edge never stop here.
  Branch,
  Ended,  // the last trial is over (`outcome`)
};
const char* to_string(Phase phase);  // "idle", "running", "branch", "ended"

struct ExecutiveState {
  Phase phase = Phase::Idle;
  int trial = 0;  // the current or last trial, 0 before the first

  // Running and Branch (kNoNode / -1 otherwise).
  int node = kNoNode;
  int subtask = -1;          // Running only: the running module's subtask
  Mode mode = Mode::Manual;  // Running only: the mode that runs
  // 1 + the number of consecutive re-runs at this node (soft errors, and
  // failure transitions that go back to the node itself).
  int attempt = 0;
  int group = -1;             // the group the outcome will follow; -1: none enabled
  bool group_chosen = false;  // by the operator (choose_group), not the policy

  // Counts of the current or last trial.
  int module_runs = 0;  // module executions started
  int soft_errors = 0;
  int hard_faults = 0;
  // Sum of the failure-transition costs (`on_failure: {cost}`) paid this
  // trial: the model's charges that no module duration measures (e.g. the
  // reset move R of the bin-picking files). Module costs are the caller's
  // measurements, so they are not counted here.
  double failure_cost = 0.0;

  // Ended only.
  std::optional<TrialOutcome> outcome;
  std::string reason;  // as TrialEndEvent::reason
};

// What start_trial() found about the live plan. An infeasible plan (E(S) =
// +inf: some outcome sequence can never reach the goal) is still walked: the
// operator may beat the model, and the trial ends at a dead end or at the
// module-run limit at worst. The caller should warn when !feasible.
struct TrialStart {
  int trial = 0;
  bool feasible = true;
  double expected_cost = kInfeasible;  // E(S) of the live plan
};

class Executive {
 public:
  // Keeps its own copy of `task` (a loaded, validated task).
  explicit Executive(Task task, ExecutiveOptions options = {});

  // Replaces the live plan. `plan` must hold one mode per subtask, the only
  // mode for fixed subtasks, and info.level must be the number of switchable
  // subtasks it runs autonomously (docs/task-files.md §4-5); info.planner one of "vap",
  // "vap+", "fixed" (std::invalid_argument otherwise). Emits level_changed
  // when level or planner differ from the previous plan's (and on the first
  // call). Allowed in every phase; see the header comment for what a change
  // while a module runs does. An operator's group choice at the current node
  // survives unless the new plan disables that group.
  void set_plan(Plan plan, PlanInfo info);
  bool has_plan() const { return has_plan_; }
  const Plan& plan() const { return plan_; }
  const PlanInfo& plan_info() const { return info_; }
  // E(S) of the live plan (kInfeasible when infeasible or without a plan).
  double expected_cost() const { return evaluation_.expected_cost; }
  bool plan_feasible() const { return has_plan_ && evaluation_.feasible(); }
  // The policy under the live plan: the minimising group per node (file
  // order; -1 at the goal and where no enabled group has a finite cost).
  const std::vector<int>& policy() const { return evaluation_.node_groups; }

  // Starts the next trial (numbered 1, 2, ...) from the start node. Needs a
  // plan and no trial in progress (Idle or Ended; std::logic_error
  // otherwise). May end the trial at once (the goal is reached through
  // pass-through nodes, or a dead end).
  TrialStart start_trial();

  // Outcomes of the running module (Phase::Running).
  // success: `edge` is the index within the group that will be followed
  // (state().group) of the edge the world took. Required when that group has
  // several edges; optional with one (then it must be 0). Also the only
  // outcome in Phase::Branch.
  void success(std::optional<int> edge = std::nullopt);
  // The operator retries: the same module (same mode) runs again at the same
  // node, attempt + 1.
  void soft_error();
  // Applies the group's failure transition for the mode that ran: pays its
  // cost, then continues at its `goto`, or ends the trial `failure` without one.
  void hard_fault();
  // Ends the trial `failure` (Running or Branch): the experimenter stopped a
  // trial that will not reach the goal. Unlike an abort it counts in the
  // statistics; like an abort the running module gets no module_end.
  void stop_trial(const std::string& reason);
  // Ends the trial `aborted` (Running or Branch). A running module gets no
  // module_end: its outcome is unknown, and docs/sessions.md has no outcome for it;
  // the trial_end closes it.
  void abort_trial();

  // The operator's group at the current node (Running or Branch), until the
  // outcome is reported. Throws std::invalid_argument for a group that does
  // not exist or whose `when` does not hold under the effective plan.
  void choose_group(int group);
  // The groups of the current node enabled under the effective plan, and the
  // policy's pick among them (-1 when none is enabled). Running or Branch
  // only (std::logic_error otherwise).
  std::vector<int> enabled_groups() const;
  int policy_group() const;

  // Who chooses at a pass-through node (no subtask) with two or more enabled
  // groups, which the executive otherwise crosses at once by the policy:
  // given the node and its enabled groups (under the plan), the index among
  // them to take, or a negative one for the policy's pick. Unset (the
  // default): always the policy's. An index out of range throws
  // std::out_of_range from the call that crossed the node.
  using PassThroughChooser = std::function<int(const Node& node, const std::vector<int>& enabled)>;
  void set_pass_through_chooser(PassThroughChooser chooser) { pass_through_chooser_ = std::move(chooser); }

  const ExecutiveState& state() const { return state_; }
  const Task& task() const { return task_; }
  const ExecutiveOptions& options() const { return options_; }

  // Events since the last call, oldest first.
  std::vector<ExecutiveEvent> take_events();
  // Events dropped because the buffer was full, since construction.
  std::uint64_t dropped_events() const { return dropped_events_; }

 private:
  [[noreturn]] void wrong_state(const char* call) const;
  void require(const char* call, std::initializer_list<Phase> phases) const;
  void push_event(ExecutiveEvent event);
  bool enabled(const Group& group, const Plan& plan) const;
  // Effective plan of the current node and its policy (see header comment).
  void refresh_current();
  int pick_group(int node, const Plan& plan, const std::vector<int>& groups) const;
  // pick_group at a pass-through node, or the chooser's pick (see above).
  int pass_through_group(int node) const;
  // From `node`, cross pass-through nodes and start the next module, or stop
  // at a branch, or end the trial.
  void advance(int node, int attempt);
  void start_module(int node, Mode mode, int attempt, bool keep_choice);
  void end_module(ModuleOutcome outcome);
  void end_trial(TrialOutcome outcome, std::string reason);

  Task task_;
  ExecutiveOptions options_;
  PassThroughChooser pass_through_chooser_;
  bool has_plan_ = false;
  Plan plan_;
  PlanInfo info_;
  Evaluation evaluation_;  // of plan_
  // The current node's effective plan and its node groups (== plan_ and
  // evaluation_.node_groups unless the plan changed while a module runs).
  Plan current_plan_;
  std::vector<int> current_groups_;
  ExecutiveState state_;
  std::deque<ExecutiveEvent> events_;
  std::uint64_t dropped_events_ = 0;
};

}  // namespace vap::planner
