// Runs the autonomous pick as the control loop's autonomous module (issue 5,
// closed loop through ROS), whole or one subtask at a time (issue 6,
// deliverable 5: the executive runs each bin-picking subtask autonomously or
// hands it to the operator, pick_behavior.hpp "Goals"). Feed it every
// processed vision frame, also while no goal runs: each frame of a running
// goal is one behaviour step, sent to ControlLoop::set_autonomous stamped with
// the frame's time, so that the loop zeroes the motion when vision stalls
// (vision_max_age_s); between goals the frames only keep the target
// associated (PickBehavior::observe) while the operator drives. When a goal
// ends (done or failed) the loop is handed back to the operator
// (set_autonomous(nullopt)); the gripper stays as the goal left it. start()
// runs the next goal on the same target.
//
// Threads: on_frame() on the vision worker; the others from any thread.
#pragma once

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
  std::string failure;           // kFailed: why ("cancelled" by cancel())
  std::string note;              // the goal's last note (e.g. it selected the target itself)
  std::uint64_t steps = 0;       // of the current goal
  std::optional<cv::Point2d> target_px;  // the target's centroid where last seen
  // The goal ended (done or failed). False while idle before any goal.
  bool finished() const { return phase == PickPhase::kDone || phase == PickPhase::kFailed; }
};

class PickRunner {
 public:
  // The loop must outlive the runner. Validates the config. `goal` starts at
  // once (the first frame is its first step); nullopt: idle until start().
  PickRunner(PickBehaviorConfig config, teleop::ControlLoop& loop,
             std::optional<PickGoal> goal = PickGoal::kFullPick);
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

  // One frame: depth is the frame's aligned depth, 16UC1 mm or 32FC1 m (any
  // other type, or empty, counts as no depth); stamp_s its time (the
  // behaviour's clock); taken when it was taken for processing.
  void on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                teleop::Clock::time_point taken);
  // Ends a running goal as failed ("cancelled") and hands the loop back.
  void cancel();

  PickRunnerStatus status() const;

 private:
  mutable std::mutex mutex_;
  PickBehavior behavior_;
  teleop::ControlLoop& loop_;
  PickRunnerStatus status_;
  cv::Mat depth_mm_;  // reused for 32FC1 input
};

}  // namespace vap::behaviors
