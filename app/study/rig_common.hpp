// What the two trial rigs (TrialRig, --fast; RosTrialRig, the ROS mode) share:
// what a trial is and how the operator sees and acts on the station, so that
// the modes differ only in how the robot, the camera and the clock are run.
//  - the runner's options, the session's opening and the thread CPU clock;
//  - the operator's view of the station's screen (StationController's HUD
//    and task strip) from what a rig gathered of it, with the HUD's target;
//  - the operator's clicks (the HUD's selection path) and the E key;
//  - the branch rotation of calibration trials (thesis §5.2);
//  - RigRecording, the runner's TrialRecording: it runs the rig's reset move
//    after a hard fault, charged as the failure's cost (thesis §6.2.1), and
//    tracks the trial's start and end on the rig's clock;
//  - the trial loop (stop, time limit) and the result.
#pragma once

#include <chrono>
#include <functional>
#include <optional>
#include <string>

#include "operator/sim_operator.hpp"
#include "session/recorder.hpp"
#include "station/trial_runner.hpp"
#include "study/rig.hpp"
#include "teleop/control_loop.hpp"
#include "vision/pipeline.hpp"

namespace vap::study {

// CPU seconds of the calling thread: the rig's cost whatever else runs on
// the machine (vap-study runs rigs on worker threads).
double thread_cpu_s();

// The trial runner's options of a rig: the profile's nominal camera mount,
// the station's default teleop controller, no event log on stdout.
app::TrialRunnerOptions rig_runner_options(const sim::SceneProfile& profile);

// Opens config.session_dir for the subject; throws std::runtime_error when
// it already holds a session or cannot be written.
void open_rig_session(session::Recorder& recorder, const RigConfig& config, const std::string& subject_id,
                      const std::string& station_version);

// What a rig gathered of the station's screen at one tick.
struct StationScreen {
  double time_s = 0.0;                           // the operator's clock (simulated seconds)
  cv::Size image_size{640, 480};                 // the camera's
  const vision::VisionResult* result = nullptr;  // of the newest processed frame; nullptr before one
  cv::Mat colour;                                // that frame
  double roll_rad = 0.0;                         // the robot's roll (arm/pose)
  teleop::ControlStatus control;
};

// What the station's screen shows (StationController::update_hud and the
// task strip): the frame with the object boxes, the target, the distance
// read-outs, the roll dial, the yaw proposal, mode, gripper and e-stop, and
// which manual module is asked for, how many ran, which run of the task this
// is and which module's failure restarted it (from `recording`).
class RigRecording;
simop::OperatorView operator_view(const StationScreen& screen, const app::TrialRunner& runner,
                                  const RigRecording& recording);

// The operator's clicks and keys: a click through the HUD's selection path
// (`select`: the pipeline's tracker, then the runner's target, as
// StationController does) and E through the task strip's soft-error report
// (a key press: its edge; `soft_error_held` keeps the key's state).
void apply_clicks_and_keys(const simop::OperatorAction& action, app::TrialRunner& runner,
                           const std::function<void(cv::Point)>& select, bool& soft_error_held);

// At a module node with several enabled groups the k-th choice of the trial
// takes (rotation + k) % count (TrialSpec::branch_rotation), made as the
// module starts; at a pass-through node (the bin-picking start: select first,
// or xy first when xy is manual) the j-th crossing takes
// (rotation / 2 + j) % count, so that over four consecutive rotations a
// two-way start meets both choices of the two-way branch after it (with the
// same digit they would always pair up alike, and one transition would never
// be sampled). A negative rotation leaves every choice to the plan.
class BranchRotation {
 public:
  void attach(app::TrialRunner& runner);  // once: installs the pass-through chooser
  void begin(int rotation);
  void choose(app::TrialRunner& runner);

 private:
  int rotation_ = -1;
  int runs_seen_ = 0;  // executive module runs whose branch choice was made
  int choices_ = 0;
  int crossings_ = 0;  // pass-through choices made this trial
};

// The rig is the runner's recording (a TrialRecording like the station's
// SessionRecording): it sees the executive's events as they are recorded, so
// it runs the reset move between a hard fault's module_end and the next
// event (none when the fault ended the trial), and it counts manual module
// starts for the operator's view.
class RigRecording : public app::TrialRecording {
 public:
  // now_s: the rig's clock (simulated seconds); reset_move(cost_s): the
  // robot's restart, taking cost_s of that clock.
  RigRecording(session::Recorder& recorder, const app::TrialRunner& runner, std::function<double()> now_s,
               std::function<void(double cost_s)> reset_move);

  void begin_trial();  // before start_trial()
  void record(const planner::ExecutiveEvent& event) override;
  void estop(bool engaged, const std::string& source) override { recorder_.estop(engaged, source); }
  void estop_resolved(int trial, const std::string& choice) override { recorder_.estop_resolved(trial, choice); }
  void note(const std::string& text) override { recorder_.note(text); }
  bool failed() const override;
  // A hard fault of the reset move ("collision: ..."): the restart of the
  // failed attempt, not a fault of the module that starts next, so it is
  // noted in the session and charged to no module.
  void note_reset_fault(const std::string& fault) { recorder_.note("during the reset move: " + fault); }

  int manual_starts() const { return manual_starts_; }
  // 1, +1 at every restart after a hard fault (what the task strip shows).
  int task_run() const { return task_run_; }
  // The task behaviour of the module whose hard fault started this run of
  // the task (the task strip shows the failed chip); empty in the first run.
  const std::string& failed_behavior() const { return failed_behavior_; }
  double trial_elapsed_s() const { return now_s_() - trial_start_s_; }
  // The ended trial's result (wall and CPU time from the given starts).
  TrialResult result(std::chrono::steady_clock::time_point wall_start, double cpu_start) const;

 private:
  session::Recorder& recorder_;
  const app::TrialRunner& runner_;
  std::function<double()> now_s_;
  std::function<void(double)> reset_move_;
  bool reset_pending_ = false;  // a hard fault's module_end was recorded
  double failure_cost_paid_ = 0.0;
  int manual_starts_ = 0;
  int task_run_ = 1;
  std::string failed_behavior_;
  double trial_start_s_ = 0.0;
  std::optional<planner::TrialEndEvent> ended_;
  double ended_s_ = 0.0;
};

// Runs the started trial until it ends: aborted when config.stop is set,
// stopped as a failure at config.max_trial_s of the rig's clock, else one
// tick() after another.
void run_until_end(app::TrialRunner& runner, const RigConfig& config, const RigRecording& recording,
                   const std::function<void()>& tick);

}  // namespace vap::study
