#include "planner/executive.hpp"

#include <iterator>
#include <stdexcept>
#include <string>

namespace vap::planner {

const char* to_string(ModuleOutcome outcome) {
  switch (outcome) {
    case ModuleOutcome::Success:
      return "success";
    case ModuleOutcome::SoftError:
      return "soft_error";
    case ModuleOutcome::HardFault:
      return "hard_fault";
  }
  return "?";
}

const char* to_string(TrialOutcome outcome) {
  switch (outcome) {
    case TrialOutcome::Success:
      return "success";
    case TrialOutcome::Failure:
      return "failure";
    case TrialOutcome::Aborted:
      return "aborted";
  }
  return "?";
}

const char* to_string(Phase phase) {
  switch (phase) {
    case Phase::Idle:
      return "idle";
    case Phase::Running:
      return "running";
    case Phase::Branch:
      return "branch";
    case Phase::Ended:
      return "ended";
  }
  return "?";
}

namespace {

struct EventName {
  const char* operator()(const TrialStartEvent&) const { return "trial_start"; }
  const char* operator()(const ModuleStartEvent&) const { return "module_start"; }
  const char* operator()(const ModuleEndEvent&) const { return "module_end"; }
  const char* operator()(const TrialEndEvent&) const { return "trial_end"; }
  const char* operator()(const LevelChangedEvent&) const { return "level_changed"; }
};

}  // namespace

const char* event_name(const ExecutiveEvent& event) { return std::visit(EventName{}, event); }

Executive::Executive(Task task, ExecutiveOptions options) : task_(std::move(task)), options_(options) {
  if (options_.max_module_runs < 1) throw std::invalid_argument("Executive: max_module_runs must be at least 1");
  if (options_.max_buffered_events < 1)
    throw std::invalid_argument("Executive: max_buffered_events must be at least 1");
  const int n = static_cast<int>(task_.nodes.size());
  if (task_.start < 0 || task_.start >= n || task_.goal < 0 || task_.goal >= n) {
    throw std::invalid_argument("Executive: the task has no valid start and goal (load it with the task loader)");
  }
}

void Executive::set_plan(Plan plan, PlanInfo info) {
  if (plan.size() != task_.subtasks.size()) {
    throw std::invalid_argument("set_plan(): the plan has " + std::to_string(plan.size()) + " modes, the task has " +
                                std::to_string(task_.subtasks.size()) + " subtasks");
  }
  int autonomous = 0;
  for (std::size_t s = 0; s < plan.size(); ++s) {
    const Subtask& subtask = task_.subtasks[s];
    const int m = static_cast<int>(plan[s]);
    if (m != 0 && m != 1) throw std::invalid_argument("set_plan(): subtask '" + subtask.id + "' has no valid mode");
    if (!subtask.module(plan[s])) {
      throw std::invalid_argument("set_plan(): subtask '" + subtask.id + "' has no " + to_string(plan[s]) +
                                  " module (it is fixed " + to_string(subtask.only_mode()) + ")");
    }
    if (subtask.switchable() && plan[s] == Mode::Autonomous) ++autonomous;
  }
  if (info.level != autonomous) {
    throw std::invalid_argument("set_plan(): level " + std::to_string(info.level) + " but the plan runs " +
                                std::to_string(autonomous) +
                                " switchable subtasks autonomously (the level counts them, docs/task-files.md §4-5)");
  }
  if (info.planner != "vap" && info.planner != "vap+" && info.planner != "fixed") {
    throw std::invalid_argument("set_plan(): planner '" + info.planner + "' is not one of vap, vap+, fixed");
  }

  Evaluation evaluation = evaluate_plan(task_, plan);
  const bool changed = !has_plan_ || info.level != info_.level || info.planner != info_.planner;
  plan_ = std::move(plan);
  info_ = std::move(info);
  evaluation_ = std::move(evaluation);
  has_plan_ = true;
  if (changed) push_event(LevelChangedEvent{info_.level, info_.planner});
  if (state_.phase == Phase::Running || state_.phase == Phase::Branch) refresh_current();
}

TrialStart Executive::start_trial() {
  if (!has_plan_) throw std::logic_error("start_trial() called in state 'idle' without a plan (call set_plan() first)");
  require("start_trial", {Phase::Idle, Phase::Ended});
  const int trial = state_.trial + 1;
  state_ = ExecutiveState{};
  state_.trial = trial;
  TrialStartEvent event;
  event.trial = trial;
  event.level = info_.level;
  event.planner = info_.planner;
  for (std::size_t s = 0; s < task_.subtasks.size(); ++s) event.plan.emplace_back(task_.subtasks[s].id, plan_[s]);
  push_event(std::move(event));
  TrialStart out{trial, evaluation_.feasible(), evaluation_.expected_cost};
  advance(task_.start, 1);
  return out;
}

void Executive::success(std::optional<int> edge) {
  require("success", {Phase::Running, Phase::Branch});
  const int g = state_.group;
  if (g >= 0) {
    const int count = static_cast<int>(task_.nodes[state_.node].groups[g].edges.size());
    if (edge && (*edge < 0 || *edge >= count)) {
      throw std::invalid_argument("success(): edge " + std::to_string(*edge) + " is not in group " + std::to_string(g) +
                                  " of node '" + task_.nodes[state_.node].id + "' (" + std::to_string(count) +
                                  " edges)");
    }
    if (!edge && count > 1) {
      throw std::invalid_argument("success(): group " + std::to_string(g) + " of node '" + task_.nodes[state_.node].id +
                                  "' has " + std::to_string(count) + " edges: say which one the world took");
    }
  }
  const int node = state_.node;
  if (state_.phase == Phase::Running) end_module(ModuleOutcome::Success);
  if (g < 0) {
    // Only after a plan change while the module ran disabled every group.
    end_trial(TrialOutcome::Failure, "dead end at node '" + task_.nodes[node].id + "': no group is enabled");
    return;
  }
  advance(task_.nodes[node].groups[g].edges[edge.value_or(0)].to, 1);
}

void Executive::soft_error() {
  require("soft_error", {Phase::Running});
  end_module(ModuleOutcome::SoftError);
  ++state_.soft_errors;
  if (state_.module_runs >= options_.max_module_runs) {
    end_trial(TrialOutcome::Failure, "module-run limit (" + std::to_string(options_.max_module_runs) +
                                         ") reached at node '" + task_.nodes[state_.node].id + "'");
    return;
  }
  start_module(state_.node, state_.mode, state_.attempt + 1, true);
}

void Executive::hard_fault() {
  require("hard_fault", {Phase::Running});
  end_module(ModuleOutcome::HardFault);
  ++state_.hard_faults;
  const int node = state_.node;
  const int g = state_.group;
  if (g < 0) {
    end_trial(TrialOutcome::Failure,
              "dead end at node '" + task_.nodes[node].id + "': no group is enabled, so no failure transition");
    return;
  }
  const FailureTransition& t = task_.nodes[node].groups[g].on_failure[index_of(state_.mode)];
  state_.failure_cost += t.cost;
  if (t.goto_node == kNoNode) {
    end_trial(TrialOutcome::Failure, "");
    return;
  }
  advance(t.goto_node, t.goto_node == node ? state_.attempt + 1 : 1);
}

void Executive::abort_trial() {
  require("abort_trial", {Phase::Running, Phase::Branch});
  end_trial(TrialOutcome::Aborted, "");
}

void Executive::stop_trial(const std::string& reason) {
  require("stop_trial", {Phase::Running, Phase::Branch});
  end_trial(TrialOutcome::Failure, reason);
}

void Executive::choose_group(int group) {
  require("choose_group", {Phase::Running, Phase::Branch});
  const Node& node = task_.nodes[state_.node];
  if (group < 0 || group >= static_cast<int>(node.groups.size())) {
    throw std::invalid_argument("choose_group(): node '" + node.id + "' has no group " + std::to_string(group) +
                                " (it has " + std::to_string(node.groups.size()) + ")");
  }
  if (!enabled(node.groups[group], current_plan_)) {
    throw std::invalid_argument("choose_group(): group " + std::to_string(group) + " of node '" + node.id +
                                "' is disabled by its 'when' under the plan");
  }
  state_.group = group;
  state_.group_chosen = true;
}

std::vector<int> Executive::enabled_groups() const {
  require("enabled_groups", {Phase::Running, Phase::Branch});
  std::vector<int> out;
  const Node& node = task_.nodes[state_.node];
  for (int g = 0; g < static_cast<int>(node.groups.size()); ++g) {
    if (enabled(node.groups[g], current_plan_)) out.push_back(g);
  }
  return out;
}

int Executive::policy_group() const {
  require("policy_group", {Phase::Running, Phase::Branch});
  return pick_group(state_.node, current_plan_, current_groups_);
}

std::vector<ExecutiveEvent> Executive::take_events() {
  std::vector<ExecutiveEvent> out(std::make_move_iterator(events_.begin()), std::make_move_iterator(events_.end()));
  events_.clear();
  return out;
}

void Executive::wrong_state(const char* call) const {
  std::string hint;
  switch (state_.phase) {
    case Phase::Idle:
      hint = " (no trial started)";
      break;
    case Phase::Running:
      hint = " (a module is running: report its outcome or abort the trial)";
      break;
    case Phase::Branch:
      hint = " (waiting for success(edge) at a pass-through node)";
      break;
    case Phase::Ended:
      hint = " (the trial has ended: start a new one)";
      break;
  }
  throw std::logic_error(std::string(call) + "() called in state '" + to_string(state_.phase) + "'" + hint);
}

void Executive::require(const char* call, std::initializer_list<Phase> phases) const {
  for (Phase p : phases) {
    if (state_.phase == p) return;
  }
  wrong_state(call);
}

void Executive::push_event(ExecutiveEvent event) {
  while (events_.size() >= options_.max_buffered_events) {
    events_.pop_front();
    ++dropped_events_;
  }
  events_.push_back(std::move(event));
}

bool Executive::enabled(const Group& group, const Plan& plan) const {
  for (const Condition& c : group.when) {
    if (plan[c.subtask] != c.mode) return false;
  }
  return true;
}

// The evaluator's minimising group; where it has none (every enabled group
// is infeasible) or it is not enabled, the first enabled group, so an
// infeasible plan can still be walked.
int Executive::pick_group(int node, const Plan& plan, const std::vector<int>& groups) const {
  const std::vector<Group>& list = task_.nodes[node].groups;
  const int g = node < static_cast<int>(groups.size()) ? groups[node] : -1;
  if (g >= 0 && g < static_cast<int>(list.size()) && enabled(list[g], plan)) return g;
  for (int i = 0; i < static_cast<int>(list.size()); ++i) {
    if (enabled(list[i], plan)) return i;
  }
  return -1;
}

int Executive::pass_through_group(int node) const {
  const int policy = pick_group(node, plan_, evaluation_.node_groups);
  if (!pass_through_chooser_) return policy;
  const Node& n = task_.nodes[node];
  std::vector<int> groups;
  for (int g = 0; g < static_cast<int>(n.groups.size()); ++g)
    if (enabled(n.groups[g], plan_)) groups.push_back(g);
  if (groups.size() < 2) return policy;
  const int i = pass_through_chooser_(n, groups);
  if (i < 0) return policy;
  if (i >= static_cast<int>(groups.size()))
    throw std::out_of_range("pass-through chooser: index " + std::to_string(i) + " at node '" + n.id + "', which has " +
                            std::to_string(groups.size()) + " enabled groups");
  return groups[static_cast<std::size_t>(i)];
}

void Executive::refresh_current() {
  current_plan_ = plan_;
  if (state_.phase == Phase::Running) current_plan_[state_.subtask] = state_.mode;
  if (current_plan_ == plan_) {
    current_groups_ = evaluation_.node_groups;
  } else {
    current_groups_ = evaluate_plan(task_, current_plan_).node_groups;
  }
  const Node& node = task_.nodes[state_.node];
  if (state_.group_chosen && state_.group >= 0 && enabled(node.groups[state_.group], current_plan_)) return;
  state_.group_chosen = false;
  state_.group = pick_group(state_.node, current_plan_, current_groups_);
}

void Executive::advance(int node, int attempt) {
  // Success edges form no cycle (validated), so this crosses each
  // pass-through node at most once.
  for (;;) {
    if (node == task_.goal) {
      end_trial(TrialOutcome::Success, "");
      return;
    }
    const Node& n = task_.nodes[node];
    const int g = n.subtask >= 0 ? pick_group(node, plan_, evaluation_.node_groups) : pass_through_group(node);
    if (g < 0) {
      end_trial(TrialOutcome::Failure, "dead end at node '" + n.id + "': no group is enabled under the plan");
      return;
    }
    if (n.subtask >= 0) {
      if (state_.module_runs >= options_.max_module_runs) {
        end_trial(TrialOutcome::Failure, "module-run limit (" + std::to_string(options_.max_module_runs) +
                                             ") reached before node '" + n.id + "'");
        return;
      }
      start_module(node, plan_[n.subtask], attempt, false);
      return;
    }
    if (n.groups[g].edges.size() > 1) {
      state_.phase = Phase::Branch;
      state_.node = node;
      state_.subtask = -1;
      state_.attempt = 0;
      // A chooser's pick holds (as an operator's choose_group would); the
      // policy's is re-derived, so a live re-plan may still change it.
      state_.group = g;
      state_.group_chosen = pass_through_chooser_ && g != pick_group(node, plan_, evaluation_.node_groups);
      refresh_current();
      return;
    }
    node = n.groups[g].edges[0].to;
    attempt = 1;
  }
}

void Executive::start_module(int node, Mode mode, int attempt, bool keep_choice) {
  state_.phase = Phase::Running;
  state_.node = node;
  state_.subtask = task_.nodes[node].subtask;
  state_.mode = mode;
  state_.attempt = attempt;
  if (!keep_choice) state_.group_chosen = false;
  ++state_.module_runs;
  refresh_current();
  const Node& n = task_.nodes[node];
  push_event(ModuleStartEvent{state_.trial, n.id, task_.subtasks[n.subtask].id, mode});
}

void Executive::end_module(ModuleOutcome outcome) {
  const Node& n = task_.nodes[state_.node];
  push_event(ModuleEndEvent{state_.trial, n.id, task_.subtasks[n.subtask].id, state_.mode, outcome});
}

void Executive::end_trial(TrialOutcome outcome, std::string reason) {
  state_.phase = Phase::Ended;
  state_.node = kNoNode;
  state_.subtask = -1;
  state_.attempt = 0;
  state_.group = -1;
  state_.group_chosen = false;
  state_.outcome = outcome;
  state_.reason = reason;
  push_event(TrialEndEvent{state_.trial, outcome, std::move(reason)});
}

}  // namespace vap::planner
