// Runs the autonomous pick as the control loop's autonomous module (closed
// loop through ROS), whole or one subtask at a time (the executive runs each
// bin-picking subtask autonomously or hands it to the operator,
// pick_behavior.hpp "Goals"). Feed it every
// processed vision frame, also while no goal runs: each frame of a running
// goal is one behaviour step, sent to ControlLoop::set_autonomous stamped with
// the frame's time, so that the loop zeroes the motion when vision stalls
// (vision_max_age_s); between goals the frames only keep the target
// associated (PickBehavior::observe) while the operator drives. When a goal
// ends (done or failed) the loop is handed back to the operator
// (set_autonomous(nullopt)); the gripper stays as the goal left it. start()
// runs the next goal on the same target.
//
// Dead reckoning from what was sent: each step is given the difference of the
// loop's ControlStatus::arm_travel since the goal's previous step (the arm
// twists that left the loop after safety), never the goal's own commands, so
// motion zeroed by the e-stop or a watchdog moves none of its estimates (a
// lift under an e-stop is not "done"). With the arm's measured pose
// (set_arm_pose(), from the link), the measured displacement is used instead.
//
// Pause (an e-stop, or the operator's choice after one still pending): the
// goal keeps its phase, target and estimates and does not step; frames only
// follow the target (PickBehavior::observe), so nothing advances, times out or
// counts as lost, and the behaviour's clock stops: it is given the frame
// stamps minus the time paused, so its phase and total timeouts exclude the
// pause (from the goal's last step before pause() to its first after
// resume()). Meanwhile the loop stays AUTONOMOUS with zero twists and the
// goal's gripper, rather than being handed back: the operator's stick must
// not drive the arm under a paused module either (the control loop zeroes
// motion during the e-stop anyway, but not after its reset), and nothing
// moves until the trial runner decides: resume() (the goal goes on where it
// was; what moved meanwhile is dead reckoned), or cancel() (mark failed,
// abort).
//
// Threads: on_frame() on the vision worker; the others from any thread.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "behaviors/pick_behavior.hpp"
#include "teleop/control_loop.hpp"

namespace vap::behaviors {

struct PickRunnerStatus {
  std::optional<PickGoal> goal;  // the running or last goal; nullopt: none started yet
  bool running = false;          // a goal runs (the loop is autonomous)
  PickPhase phase = PickPhase::kSelect;
  std::string failure;                   // kFailed: why ("cancelled" by cancel())
  std::string note;                      // the goal's last note (e.g. it selected the target itself)
  std::uint64_t steps = 0;               // of the current goal (paused frames are not steps)
  bool paused = false;                   // the running goal is paused (running stays true)
  std::optional<cv::Point2d> target_px;  // the target's centroid where last seen
  // The goal ended (done or failed). False while idle before any goal.
  bool finished() const { return phase == PickPhase::kDone || phase == PickPhase::kFailed; }
};

// The object the HUD marks as the target: the one the pipeline tracks; while
// it tracks none (the robot selected the object itself), the detection within
// 40 px of the pick's own target, which the operator watched it choose.
// nullptr: neither.
const vision::DetectedObject* shown_target(const vision::VisionResult& result,
                                           const std::optional<PickRunnerStatus>& pick);

// Where the open fingers come down on screen for an object: finger_offset_m
// (PickBehaviorConfig: half the opening) either side of its centroid along
// its grasp line, at the distance of its top (the table's minus its height),
// where the robot's clearance check looks for room. The HUD draws the target's
// finger marks there, so that an operator sees a taller neighbour in their way
// before confirming a selection. nullopt without the object's height or the
// table's distance.
std::optional<std::array<cv::Point2d, 2>> finger_marks_px(const vision::DetectedObject& object,
                                                          const vision::VisionResult& result,
                                                          const vision::CameraIntrinsics& camera,
                                                          double finger_offset_m);

class PickRunner {
 public:
  // The loop must outlive the runner. Validates the config. `goal` starts at
  // once (the first frame is its first step); nullopt: idle until start().
  PickRunner(PickBehaviorConfig config, teleop::ControlLoop& loop, std::optional<PickGoal> goal = PickGoal::kFullPick);
  // Hands the loop back to the operator if a goal is still running.
  ~PickRunner();
  PickRunner(const PickRunner&) = delete;
  PickRunner& operator=(const PickRunner&) = delete;

  // Starts `goal` on the next frame, keeping the target (a running goal is
  // replaced without handing the loop back in between).
  void start(PickGoal goal);
  // Manual object selection: the operator clicked image_px (in the last
  // frame); later goals use that object. Returns the target's centroid.
  cv::Point2d set_target(cv::Point2d image_px);
  void clear_target();
  // The run of the task after the behaviour's last selection failed
  // (PickBehavior::note_run_failed).
  void note_run_failed();

  // One frame: depth is the frame's aligned depth, 16UC1 mm or 32FC1 m (any
  // other type, or empty, counts as no depth); stamp_s its time (the
  // behaviour's clock); taken when it was taken for processing.
  void on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                teleop::Clock::time_point taken);
  // The arm's measured pose (the robot's arm/pose; nullopt: none), given to
  // the goal's next steps (PickBehavior::step: measured displacement instead
  // of the sent travel alone).
  void set_arm_pose(const std::optional<ArmPoseSample>& pose);
  // Ends a running goal as failed ("cancelled"), paused or not, and hands the
  // loop back.
  void cancel();

  // Pauses the running goal (see the file comment): zero twists from now on,
  // no steps, its clock stopped. No-op while no goal runs or when paused.
  // start() and cancel() end a pause too.
  void pause();
  // The paused goal steps again from the next frame. No-op unless paused.
  void resume();
  bool paused() const;

  PickRunnerStatus status() const;

 private:
  // A frame of a running, unpaused goal: one behaviour step.
  void step_goal(const vision::VisionResult& result, const cv::Mat& depth_mm, double stamp_s,
                 teleop::Clock::time_point taken);
  // What the loop gets while paused: no motion, the goal's gripper.
  teleop::AutonomousCommand hold_command(teleop::Clock::time_point taken) const;
  const cv::Mat& depth_mm(const cv::Mat& depth);  // 16UC1 mm, or empty

  mutable std::mutex mutex_;
  PickBehavior behavior_;
  teleop::ControlLoop& loop_;
  PickRunnerStatus status_;
  cv::Mat depth_mm_;              // reused for 32FC1 input
  teleop::Twist travel_at_step_;  // the loop's arm_travel at the goal's last step (or start)
  teleop::Clock::time_point last_taken_{};
  std::optional<double> last_step_stamp_s_;  // the goal's last step, frame time
  bool resumed_ = false;                     // the next step is the first after a pause
  double paused_s_ = 0.0;                    // frame time left out of the behaviour's clock
  std::optional<ArmPoseSample> arm_pose_;    // the newest measured pose
};

}  // namespace vap::behaviors
