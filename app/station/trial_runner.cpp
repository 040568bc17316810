#include "station/trial_runner.hpp"

#include <cmath>
#include <iostream>
#include <stdexcept>
#include <utility>

#include "teleop/safety.hpp"

namespace vap::app {
namespace {

using planner::Mode;
using planner::ModuleOutcome;
using planner::Phase;

constexpr double kPi = 3.14159265358979323846;

std::string describe(const planner::ExecutiveEvent& event) {
  std::string out = planner::event_name(event);
  if (const auto* e = std::get_if<planner::TrialStartEvent>(&event)) {
    out += " trial=" + std::to_string(e->trial) + " level=" + std::to_string(e->level) + " planner=" + e->planner;
  } else if (const auto* m = std::get_if<planner::ModuleStartEvent>(&event)) {
    out += " trial=" + std::to_string(m->trial) + " node=" + m->node + " subtask=" + m->subtask +
           " mode=" + planner::to_string(m->mode);
  } else if (const auto* me = std::get_if<planner::ModuleEndEvent>(&event)) {
    out += " trial=" + std::to_string(me->trial) + " node=" + me->node + " subtask=" + me->subtask +
           " mode=" + planner::to_string(me->mode) + " outcome=" + planner::to_string(me->outcome);
  } else if (const auto* t = std::get_if<planner::TrialEndEvent>(&event)) {
    out += " trial=" + std::to_string(t->trial) + " outcome=" + planner::to_string(t->outcome);
    if (!t->reason.empty()) out += " reason=\"" + t->reason + "\"";
  } else if (const auto* l = std::get_if<planner::LevelChangedEvent>(&event)) {
    out += " level=" + std::to_string(l->level) + " planner=" + l->planner;
  }
  return out;
}

double seconds(teleop::Clock::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace

const char* to_string(EstopChoice choice) {
  switch (choice) {
    case EstopChoice::kResume:
      return "resume";
    case EstopChoice::kFail:
      return "fail";
    case EstopChoice::kAbort:
      return "abort";
  }
  return "?";
}

TrialRunner::TrialRunner(planner::Task task, teleop::ControlLoop& loop, TrialRunnerOptions options, Now now)
    : task_(std::move(task)),
      loop_(loop),
      options_(std::move(options)),
      roll_controller_(options_.pick.controller),
      now_(std::move(now)),
      executive_(task_) {
  validate_behavior_overrides(task_, options_.behavior_overrides);
}

TrialRunner::~TrialRunner() {
  set_pick_runner(nullptr);
  if (roll_goal_) loop_.set_autonomous(std::nullopt);
}

void TrialRunner::set_plan(planner::Plan plan, planner::PlanInfo info) {
  executive_.set_plan(std::move(plan), std::move(info));
  drain_executive_events();
}

bool TrialRunner::replace_task(planner::Task task) {
  validate_behavior_overrides(task, options_.behavior_overrides);
  if (trial_running()) {
    pending_task_ = std::move(task);  // the running trial's executive stays: applied at its end
    return false;
  }
  pending_task_.reset();
  task_ = std::move(task);
  executive_ = planner::Executive(task_);
  chips_.clear();
  if (listener_.task_replaced) listener_.task_replaced();
  return true;
}

void TrialRunner::set_recording(TrialRecording* recording) {
  recording_ = recording;
  unrecorded_allowed_ = false;  // a new session asks again if it fails
}

bool TrialRunner::trial_running() const {
  const Phase phase = executive_.state().phase;
  return phase == Phase::Running || phase == Phase::Branch;
}

std::string TrialRunner::start_refusal() const {
  if (trial_running()) return "a trial is running";
  if (loop_.status().estop) return "E-STOP engaged: reset it (Ctrl+R) before starting a trial";
  if (recording_ != nullptr && recording_->failed() && !unrecorded_allowed_) {
    return "recording has stopped: no trial starts until it works again or the experimenter chooses "
           "\"Continue without recording\"";
  }
  return {};
}

std::string TrialRunner::start_trial() {
  const std::string refusal = start_refusal();
  if (!refusal.empty()) {
    last_failure_ = refusal;
    return refusal;
  }
  set_pick_runner(nullptr);
  pending_target_.reset();
  chips_.clear();
  last_failure_.clear();
  pause_.reset();
  paused_s_ = 0.0;
  // Starting a trial is the operator's go-ahead for the autonomy a stop held.
  loop_.resume();
  // A trial starts from the imaging pose with nothing held (thesis §6.1): a
  // gripper the last trial left closed would otherwise close the reset
  // robot's open gripper on nothing, a failed grasp.
  loop_.open_gripper();
  ensure_pick_runner(link_);
  const planner::TrialStart t = executive_.start_trial();
  trial_started_ = now_();
  if (!t.feasible) last_failure_ = "warning: this plan cannot reach the goal with certainty (infeasible)";
  on_module_started();
  return {};
}

void TrialRunner::drain_executive_events() {
  for (const planner::ExecutiveEvent& e : executive_.take_events()) {
    if (options_.log_events) std::cout << "event " << describe(e) << std::endl;
    if (recording_ != nullptr) recording_->record(e);
  }
}

std::string TrialRunner::behavior_of(int subtask) const {
  const std::string& id = task_.subtasks[static_cast<std::size_t>(subtask)].id;
  const auto over = options_.behavior_overrides.find(id);
  if (over != options_.behavior_overrides.end()) return over->second;
  return task_.subtasks[static_cast<std::size_t>(subtask)].behavior;
}

void TrialRunner::on_module_started() {
  drain_executive_events();
  const planner::ExecutiveState& s = executive_.state();
  if (s.phase != Phase::Running) {
    binding_.reset();
    roll_goal_.reset();
    loop_.set_autonomous(std::nullopt);
    if (s.phase == Phase::Ended) on_trial_ended();
    return;
  }
  binding_ = binding_for(behavior_of(s.subtask));
  module_autonomous_ = s.mode == Mode::Autonomous;
  goal_started_ = false;
  roll_goal_.reset();
  faults_at_module_start_ = link_.robot_faults;
  chips_.push_back(TrialChip{s.subtask, module_autonomous_, ModuleOutcome::Success, false});
  if (module_autonomous_) {
    loop_.set_allowed_modes({teleop::ControlMode::kHold});
  } else {
    loop_.set_autonomous(std::nullopt);
    loop_.set_allowed_modes(binding_->manual_modes);
  }
  start_goal(link_);
}

void TrialRunner::on_trial_ended() {
  if (!trial_started_) return;  // reported once per trial
  elapsed_s_ = seconds(now_() - *trial_started_) - paused_s_;
  trial_started_.reset();
  pause_.reset();
  const planner::ExecutiveState& s = executive_.state();
  if (!s.reason.empty()) last_failure_ = s.reason;
  if (listener_.trial_ended) listener_.trial_ended(s.outcome == planner::TrialOutcome::Success);
  if (pending_task_) {
    planner::Task next = std::move(*pending_task_);
    pending_task_.reset();
    replace_task(std::move(next));
  }
}

// The pick runner lives for a trial (the target persists across its goals)
// and needs the camera's intrinsics: it is made once the camera info has
// arrived. Until then an autonomous goal waits (the HUD says so) and a click
// on the HUD is kept for it.
bool TrialRunner::ensure_pick_runner(const LinkSnapshot& link) {
  if (pick_) return true;
  if (!link.camera) return false;
  behaviors::PickBehaviorConfig pc = options_.pick;
  pc.intrinsics = *link.camera;
  auto runner = std::make_unique<behaviors::PickRunner>(pc, loop_, std::nullopt);
  runner->set_arm_pose(link.arm_pose);
  if (pending_target_) runner->set_target(*pending_target_);
  pending_target_.reset();
  set_pick_runner(std::move(runner));
  return true;
}

void TrialRunner::start_goal(const LinkSnapshot& link) {
  if (!binding_ || !module_autonomous_ || goal_started_ || !binding_->goal || pause_) return;
  if (!ensure_pick_runner(link)) return;
  pick_->start(*binding_->goal);
  goal_started_ = true;
}

void TrialRunner::set_pick_runner(std::unique_ptr<behaviors::PickRunner> runner) {
  std::lock_guard<std::mutex> lock(pick_mutex_);
  pick_ = std::move(runner);
  frame_pick_ = pick_.get();
}

void TrialRunner::forget_scene() {
  set_pick_runner(nullptr);  // made again, with the camera info, when the next goal starts
  pending_target_.reset();
}

void TrialRunner::on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                           teleop::Clock::time_point taken) {
  std::lock_guard<std::mutex> lock(pick_mutex_);
  if (frame_pick_ != nullptr) frame_pick_->on_frame(result, depth, stamp_s, taken);
}

void TrialRunner::set_target(cv::Point2d image_px) {
  if (pick_) {
    pick_->set_target(image_px);
  } else {
    pending_target_ = image_px;
  }
}

std::optional<behaviors::PickRunnerStatus> TrialRunner::pick_status() const {
  if (!pick_) return std::nullopt;
  return pick_->status();
}

// What every end of a module does to the robot side: the goal and the roll
// command stop, the loop goes back to the operator.
void TrialRunner::end_module_actions() {
  if (pick_) pick_->cancel();
  if (roll_goal_) loop_.set_autonomous(std::nullopt);
  roll_goal_.reset();
}

void TrialRunner::report(ModuleOutcome outcome, const std::string& why) {
  if (executive_.state().phase != Phase::Running || pause_) return;
  end_module_actions();
  if (!chips_.empty()) {
    chips_.back().outcome = outcome;
    chips_.back().ended = true;
  }
  try {
    switch (outcome) {
      case ModuleOutcome::Success:
        executive_.success();
        break;
      case ModuleOutcome::SoftError:
        executive_.soft_error();
        break;
      case ModuleOutcome::HardFault:
        executive_.hard_fault();
        // The restart must not walk into the same failure: the robot's
        // next selection passes over the object it failed on.
        if (pick_) pick_->note_run_failed();
        break;
    }
  } catch (const std::invalid_argument& e) {
    // A group with several success targets: the station cannot tell which
    // one happened (no such group in the bundled tasks).
    last_failure_ = e.what();
    if (!chips_.empty()) chips_.back().ended = false;
    return;
  }
  if (!why.empty()) last_failure_ = why;
  on_module_started();
}

void TrialRunner::abort_trial() {
  if (!trial_running()) return;
  if (pause_) end_pause(to_string(EstopChoice::kAbort));
  executive_.abort_trial();
  end_module_actions();
  if (!chips_.empty() && !chips_.back().ended) {
    chips_.back().ended = true;
    chips_.back().outcome = ModuleOutcome::HardFault;
  }
  on_module_started();
}

void TrialRunner::stop_trial(const std::string& reason) {
  if (!trial_running()) return;
  if (pause_) end_pause(to_string(EstopChoice::kFail));
  executive_.stop_trial(reason);
  end_module_actions();
  on_module_started();
}

void TrialRunner::choose_branch(int index) {
  if (!trial_running()) return;
  const std::vector<int> groups = executive_.enabled_groups();
  if (index >= 0 && index < static_cast<int>(groups.size())) {
    executive_.choose_group(groups[static_cast<std::size_t>(index)]);
  }
}

void TrialRunner::next_branch() {
  if (!trial_running()) return;
  const std::vector<int> groups = executive_.enabled_groups();
  if (groups.size() < 2) return;
  std::size_t i = 0;
  while (i < groups.size() && groups[i] != executive_.state().group) ++i;
  executive_.choose_group(groups[(i + 1) % groups.size()]);
}

// ------------------------------------------------------------ e-stop policy

void TrialRunner::on_estop_engaged(teleop::EstopSource source) {
  const std::string name = teleop::estop_source_name(source);
  if (recording_ != nullptr) recording_->estop(true, name);
  if (executive_.state().phase != Phase::Running) return;
  const std::string reason = "E-STOP (" + name + "): reset with Ctrl+R, then choose";
  if (pause_) {  // autonomy was held after a link loss: now an e-stop pause
    pause_->estop = true;
    pause_->reset = false;
    pause_->reason = reason;
    return;
  }
  pause_ = Pause{true, false, reason, now_()};
  if (pick_) pick_->pause();
}

void TrialRunner::on_estop_reset() {
  if (recording_ != nullptr) recording_->estop(false, teleop::estop_source_name(teleop::EstopSource::kKey));
  if (!pause_ || !pause_->estop) return;
  pause_->reset = true;
  pause_->reason = "E-stop reset: Resume (R), Mark failed (F) or Abort (Esc)";
}

// The loop holds autonomous motion after a stop cause ended (link back,
// joystick reconnected): an autonomous module pauses with it, so that its
// timeouts do not run out while nothing moves.
void TrialRunner::hold_after_link_loss() {
  if (executive_.state().phase != Phase::Running || !module_autonomous_ || pause_) return;
  const teleop::ControlStatus c = loop_.status();
  if (!c.awaiting_resume || c.estop) return;
  pause_ = Pause{false, false, "Autonomy held after a stop: press R to resume the robot", now_()};
  if (pick_) pick_->pause();
}

void TrialRunner::end_pause(const char* choice) {
  if (!pause_) return;
  paused_s_ += seconds(now_() - pause_->since);
  if (pause_->estop && recording_ != nullptr) recording_->estop_resolved(executive_.state().trial, choice);
  pause_.reset();
  loop_.resume();  // the operator chose: the next autonomous command may move
}

bool TrialRunner::resolve(EstopChoice choice) {
  if (!pause_ || !pause_->estop || loop_.status().estop) return false;
  switch (choice) {
    case EstopChoice::kResume:
      end_pause(to_string(choice));
      if (pick_) pick_->resume();
      return true;
    case EstopChoice::kFail:
      end_pause(to_string(choice));
      report(ModuleOutcome::HardFault, "marked failed by the operator after the e-stop");
      return true;
    case EstopChoice::kAbort:
      abort_trial();
      return true;
  }
  return false;
}

bool TrialRunner::resume() {
  const teleop::ControlStatus c = loop_.status();
  if (c.estop) return false;
  if (pause_ && pause_->estop) return resolve(EstopChoice::kResume);
  if (pause_) {
    end_pause(to_string(EstopChoice::kResume));
    if (pick_) pick_->resume();
    return true;
  }
  return c.awaiting_resume && loop_.resume();
}

// ------------------------------------------------------------------ the tick

void TrialRunner::handle_control_events(const LinkSnapshot& link) {
  using Kind = teleop::ControlEvent::Kind;
  for (const teleop::ControlEvent& e : loop_.take_events()) {
    const bool manual_module = executive_.state().phase == Phase::Running && !module_autonomous_ && !pause_;
    switch (e.kind) {
      case Kind::kEstopEngaged:
        on_estop_engaged(e.source);
        break;
      case Kind::kEstopReset:
        on_estop_reset();
        break;
      case Kind::kConfirm:
        if (manual_module && !roll_goal_) report(ModuleOutcome::Success);
        break;
      case Kind::kYawConfirmed:
        if (manual_module) on_yaw_confirmed(e.yaw_rad, link);
        break;
      case Kind::kModeChanged:
      case Kind::kGripperToggled:
        break;
    }
  }
}

// Thesis fig. 2.7 (right): in the manual yaw module's YAW SELECT mode the
// twist turns a proposed closing line on the HUD and the trigger confirms it.
// The camera turns with the gripper (pick_behavior.hpp, geometry), so the
// fingers' current line is image x (angle 0): the proposal starts there, and
// a line confirmed at image angle a is reached by turning the robot's roll by
// a (wrapped to a quarter turn either way: the two fingers are alike).
void TrialRunner::on_yaw_confirmed(double angle_rad, const LinkSnapshot& link) {
  if (!link.robot_roll) {
    last_failure_ = "no arm pose received yet: turn the gripper in ARM ROLL instead";
    return;
  }
  roll_goal_ = *link.robot_roll + std::remainder(angle_rad, kPi);
}

// The roll goal runs through the arm controller (thesis §4.1.16 eq. 4.13) as
// an autonomous command, stamped now: if the GUI stalls past the command's
// vision_max_age_s, safety zeroes it. The simulator's roll turns at -wz
// (sim_world.cpp), hence eroll = roll - target. Within the controller's
// tolerance the module ends as a success.
void TrialRunner::step_roll_goal(const LinkSnapshot& link) {
  if (!roll_goal_ || pause_ || !link.robot_roll) return;
  teleop::ArmError error;
  error.eroll = std::remainder(*link.robot_roll - *roll_goal_, 2.0 * kPi);
  if (roll_controller_.converged(error)) {
    report(ModuleOutcome::Success);
    return;
  }
  teleop::AutonomousCommand command;
  command.arm = roll_controller_.command(error);
  command.vision_stamp = now_();
  loop_.set_autonomous(command);
}

void TrialRunner::check_module_outcome(const LinkSnapshot& link) {
  if (executive_.state().phase != Phase::Running || pause_) return;
  if (module_autonomous_ && goal_started_ && pick_) {
    const behaviors::PickRunnerStatus rs = pick_->status();
    if (rs.phase == behaviors::PickPhase::kDone) {
      report(ModuleOutcome::Success);
    } else if (rs.phase == behaviors::PickPhase::kFailed) {
      report(ModuleOutcome::HardFault, "robot: " + rs.failure);
    }
  }
  if (executive_.state().phase == Phase::Running && link.robot_faults > faults_at_module_start_) {
    report(ModuleOutcome::HardFault, "robot fault: " + link.last_fault);
  }
}

void TrialRunner::tick(const LinkSnapshot& link) {
  link_ = link;
  if (pick_) pick_->set_arm_pose(link.arm_pose);
  handle_control_events(link);
  if (executive_.state().phase != Phase::Running) return;
  start_goal(link);
  hold_after_link_loss();
  if (!module_autonomous_ && binding_ && !roll_goal_) {
    const teleop::ControlStatus c = loop_.status();
    if (c.mode == teleop::ControlMode::kYawSelect && !c.yaw_proposal_rad) loop_.begin_yaw_selection(0.0);
  }
  step_roll_goal(link);
  check_module_outcome(link);
}

// ------------------------------------------------------------------ the view

std::string TrialRunner::module_prompt() const {
  if (!binding_) return {};
  if (pause_) return pause_->reason;
  const bool robot_moves = module_autonomous_ || roll_goal_.has_value();
  if (robot_moves) {
    const std::uint32_t zeroed = loop_.status().last.zero_reasons;
    if (zeroed != teleop::kZeroNone) return "Robot held: " + teleop::zero_reason_text(zeroed);
  }
  if (roll_goal_) return "Robot: turning the gripper to the chosen angle";
  if (module_autonomous_ && binding_->goal && !goal_started_) return "Robot: waiting for the camera info";
  return module_autonomous_ ? binding_->autonomous_prompt : binding_->manual_prompt;
}

TrialView TrialRunner::view() const {
  TrialView v;
  const planner::ExecutiveState& s = executive_.state();
  v.chips = chips_;
  v.running = trial_running();
  v.paused = pause_.has_value();
  if (pause_) v.pause_reason = pause_->reason;
  v.awaiting_choice = pause_ && pause_->estop && pause_->reset;
  v.can_report = s.phase == Phase::Running && binding_ && !pause_;
  v.unrecorded = recording_ != nullptr && recording_->failed() && unrecorded_allowed_;
  v.hud_prompt = module_prompt();
  v.elapsed_s = trial_started_
                    ? seconds(now_() - *trial_started_) - paused_s_ - (pause_ ? seconds(now_() - pause_->since) : 0.0)
                    : elapsed_s_;
  if (s.phase == Phase::Running && binding_) {
    const std::string& name = task_.subtasks[static_cast<std::size_t>(s.subtask)].name;
    v.strip_prompt = name + (module_autonomous_ ? " [robot]: " : " [operator]: ") + v.hud_prompt;
  } else if (s.phase == Phase::Ended) {
    v.strip_prompt =
        "Trial " + std::to_string(s.trial) + " ended: " + planner::to_string(*s.outcome) + ". Enter starts the next.";
  } else if (s.phase != Phase::Branch) {
    v.strip_prompt = "Press Enter to start a trial";
  }
  if (!last_failure_.empty()) v.strip_prompt += "  (" + last_failure_ + ")";
  if (v.unrecorded) v.strip_prompt += "  [NOT RECORDED: recording has stopped]";
  if (v.running) {
    const std::vector<int> groups = executive_.enabled_groups();
    const planner::Node& node = task_.nodes[static_cast<std::size_t>(s.node)];
    for (std::size_t i = 0; i < groups.size(); ++i) {
      const planner::Group& g = node.groups[static_cast<std::size_t>(groups[i])];
      std::string label = "then";
      for (const planner::Edge& e : g.edges) label += " " + task_.nodes[static_cast<std::size_t>(e.to)].id;
      if (groups[i] == executive_.policy_group()) label += " (plan)";
      v.branches.push_back(label);
      if (groups[i] == s.group) v.branch = static_cast<int>(i);
    }
  }
  return v;
}

}  // namespace vap::app
