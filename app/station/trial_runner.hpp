// The station's trial flow without widgets or middleware: the executive under
// the live plan (thesis §2.2 step 3), the pick runner of the trial, the
// subtask bindings, fault handling, the e-stop policy and the session events.
// StationController presents it (widgets, timers, files); unit tests drive it
// with a real teleop::ControlLoop over a scripted joystick and a recording
// sink, a scripted clock and scripted link snapshots, in milliseconds.
//
// Per tick (tick(), the GUI's UI tick): the control loop's operator events
// (trigger = the manual module is done; the yaw gesture; e-stop engaged and
// reset) and the pick runner's outcome are applied to the executive; a robot
// fault (collision) during a module is a detected hard fault; when the
// executive starts a module it is set up from its subtask binding.
//
// E-stop policy (docs/safety.md): an e-stop from any source pauses the
// running module (the pick runner stops stepping and its clock stops; the
// paused time is not part of the trial's clock) and records `estop` with its
// source. After the reset the module stays paused until the operator chooses
// (resolve()): resume it, mark it failed (a hard fault) or abort the trial;
// `estop_resolved` records the choice. The runner never resumes by itself,
// and the control loop keeps autonomous motion at zero until then
// (ControlLoop::resume). Autonomy held after a link loss
// (ControlStatus::awaiting_resume without an e-stop) pauses an autonomous
// module the same way; resume() (R) continues it.
//
// Task and plan changes: set_plan() at any time (the executive applies it at
// the next subtask boundary); replace_task() never replaces the executive
// under a running trial: it is deferred to the trial's end.
//
// Recording: through the narrow TrialRecording interface. When the recorder
// has stopped (full disk, write error), start_trial() refuses until it works
// again or the experimenter chose continue_without_recording().
//
// Threads: on_frame() on the vision worker; everything else on one thread
// (the GUI's).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "behaviors/pick_runner.hpp"
#include "planner/executive.hpp"
#include "planner/task.hpp"
#include "station/subtask_bindings.hpp"
#include "teleop/control_loop.hpp"
#include "teleop/controllers.hpp"

namespace vap::app {

// What the runner reads of the robot link, once per tick.
struct LinkSnapshot {
  bool link_up = false;
  std::optional<vision::CameraIntrinsics> camera;  // nullopt until the camera info arrived
  std::uint64_t robot_faults = 0;                  // counted since the link started
  std::string last_fault;
  std::optional<double> robot_roll;  // arm/pose roll (rad); nullopt before the first pose
  // The whole arm/pose (TCP, world frame); nullopt before the first pose. The
  // pick runner's goals measure the arm's displacement with it.
  std::optional<behaviors::ArmPoseSample> arm_pose;
};

// Where the session events go (the station: session::AsyncRecorder; tests: a
// capture). Calls must not block.
class TrialRecording {
 public:
  virtual ~TrialRecording() = default;
  virtual void record(const planner::ExecutiveEvent& event) = 0;
  virtual void estop(bool engaged, const std::string& source) = 0;
  virtual void estop_resolved(int trial, const std::string& choice) = 0;
  virtual void note(const std::string& text) = 0;
  // The recorder stopped (full disk, write error): what it writes is lost.
  virtual bool failed() const = 0;
};

// The operator's choice for a module paused by an e-stop (docs/sessions.md
// estop_resolved `choice`).
enum class EstopChoice { kResume, kFail, kAbort };
const char* to_string(EstopChoice choice);  // "resume", "fail", "abort"

struct TrialRunnerOptions {
  behaviors::PickBehaviorConfig pick;  // intrinsics come from the link snapshot
  BehaviorOverrides behavior_overrides;
  // Each executive event as a line "event ..." on stdout (the station's log);
  // off where many runners share a process (vap-study's worker threads).
  bool log_events = true;
};

// One module of the current trial, for the task strip.
struct TrialChip {
  int subtask = 0;
  bool autonomous = false;
  planner::ModuleOutcome outcome = planner::ModuleOutcome::Success;
  bool ended = false;
};

// What the widgets show of the trial (plain strings: no Qt here).
struct TrialView {
  std::vector<TrialChip> chips;
  std::string strip_prompt;  // what to do now, with the last failure in brackets
  std::string hud_prompt;    // the running module's prompt; never claims motion while motion is zeroed
  bool running = false;      // a trial runs (module or branch)
  bool can_report = false;   // a module runs and is not paused
  bool paused = false;       // a module is paused (e-stop, or autonomy held)
  std::string pause_reason;
  bool awaiting_choice = false;       // e-stop reset: resume / mark failed / abort
  std::vector<std::string> branches;  // the current node's enabled groups ("then n_a (plan)")
  int branch = -1;                    // index of the chosen one
  bool unrecorded = false;            // the recorder failed and trials go on without it
  double elapsed_s = 0.0;             // the current or last trial's time, paused time excluded
};

class TrialRunner {
 public:
  using Now = std::function<teleop::Clock::time_point()>;
  struct Listener {
    std::function<void(bool success)> trial_ended;
    std::function<void()> task_replaced;  // a deferred or immediate replace_task() took effect
  };

  // The loop must outlive the runner. Throws std::invalid_argument for
  // behaviour overrides that do not fit the task.
  TrialRunner(planner::Task task, teleop::ControlLoop& loop, TrialRunnerOptions options, Now now);
  ~TrialRunner();
  TrialRunner(const TrialRunner&) = delete;
  TrialRunner& operator=(const TrialRunner&) = delete;

  void set_listener(Listener listener) { listener_ = std::move(listener); }
  void set_plan(planner::Plan plan, planner::PlanInfo info);
  // A new task (new statistics, a reloaded file): a new executive, at once
  // when no trial runs (true), else at the end of the running trial (false).
  bool replace_task(planner::Task task);
  bool task_change_pending() const { return pending_task_.has_value(); }

  // nullptr: no session. Not owned; must outlive its use.
  void set_recording(TrialRecording* recording);
  void continue_without_recording() { unrecorded_allowed_ = true; }
  // Why no new trial may start now ("" when one may).
  std::string start_refusal() const;

  // "" when the trial started, else why not (one already runs; the recorder
  // failed and the experimenter has not said to go on without it).
  std::string start_trial();
  // The operator's report of the running module (ignored while paused: the
  // choices of resolve() apply then).
  void report(planner::ModuleOutcome outcome, const std::string& why = {});
  void abort_trial();
  void stop_trial(const std::string& reason);
  void choose_branch(int index);  // among view().branches
  // The executive's chooser at pass-through nodes (planner::Executive::
  // set_pass_through_chooser); a study's calibration rotates them.
  void set_pass_through_chooser(planner::Executive::PassThroughChooser chooser) {
    executive_.set_pass_through_chooser(std::move(chooser));
  }
  void next_branch();
  // The operator's R: after a reset, resolve(kResume); after autonomy held
  // by a link loss, continues the module. False when nothing was resumed (the
  // e-stop is still engaged, or nothing waits).
  bool resume();
  // The choice for a module paused by an e-stop, once reset; false while the
  // e-stop is engaged or no module waits for a choice.
  bool resolve(EstopChoice choice);

  void set_target(cv::Point2d image_px);  // a click on the HUD (object selection)
  // The scene was laid out again between two runs of the task (a study's
  // re-laid bin after a hard fault): the robot's memory of the old one (its
  // target, the objects it failed on) goes, and its next goal starts afresh.
  void forget_scene();
  // Every processed frame (vision thread): the pick runner steps on it.
  void on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                teleop::Clock::time_point taken);
  void tick(const LinkSnapshot& link);

  const planner::Executive& executive() const { return executive_; }
  const planner::Task& task() const { return task_; }
  bool trial_running() const;
  TrialView view() const;
  std::optional<behaviors::PickRunnerStatus> pick_status() const;
  // Half the gripper's opening (the HUD's finger marks, behaviors::finger_marks_px).
  double finger_offset_m() const { return options_.pick.finger_offset_m; }
  const std::string& last_failure() const { return last_failure_; }

 private:
  struct Pause {
    bool estop = false;  // else autonomy held after a link loss
    bool reset = false;  // the e-stop was reset: the operator's choice is awaited
    std::string reason;
    teleop::Clock::time_point since{};
  };

  void drain_executive_events();
  void on_module_started();
  void on_trial_ended();
  bool ensure_pick_runner(const LinkSnapshot& link);
  void start_goal(const LinkSnapshot& link);
  void handle_control_events(const LinkSnapshot& link);
  void on_estop_engaged(teleop::EstopSource source);
  void on_estop_reset();
  void hold_after_link_loss();
  void end_pause(const char* choice);
  void on_yaw_confirmed(double angle_rad, const LinkSnapshot& link);
  void step_roll_goal(const LinkSnapshot& link);
  void check_module_outcome(const LinkSnapshot& link);
  void set_pick_runner(std::unique_ptr<behaviors::PickRunner> runner);
  void end_module_actions();
  std::string behavior_of(int subtask) const;
  std::string module_prompt() const;

  planner::Task task_;
  teleop::ControlLoop& loop_;
  TrialRunnerOptions options_;
  teleop::ArmController roll_controller_;
  Now now_;
  planner::Executive executive_;
  Listener listener_;
  std::optional<planner::Task> pending_task_;
  TrialRecording* recording_ = nullptr;
  bool unrecorded_allowed_ = false;

  std::mutex pick_mutex_;                        // guards frame_pick_ against the vision thread
  std::unique_ptr<behaviors::PickRunner> pick_;  // one per trial: the target persists across goals
  behaviors::PickRunner* frame_pick_ = nullptr;  // = pick_.get(), read by on_frame
  std::optional<cv::Point2d> pending_target_;    // clicked before the pick runner existed
  std::optional<SubtaskBinding> binding_;        // of the running module
  bool module_autonomous_ = false;
  bool goal_started_ = false;
  std::optional<double> roll_goal_;  // the robot roll (rad) the confirmed yaw gesture asks for
  std::optional<Pause> pause_;
  std::uint64_t faults_at_module_start_ = 0;
  LinkSnapshot link_;  // of the last tick
  std::string last_failure_;
  std::vector<TrialChip> chips_;
  std::optional<teleop::Clock::time_point> trial_started_;
  double paused_s_ = 0.0;   // of the current trial, pauses that ended
  double elapsed_s_ = 0.0;  // of the last trial, when it ended
};

}  // namespace vap::app
