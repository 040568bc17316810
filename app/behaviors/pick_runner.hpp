// Runs one autonomous pick as the control loop's autonomous module (issue 5,
// closed loop through ROS; the GUI's executive of issue 6 uses it for the
// grasp-and-lift subtask). Feed it every processed vision frame; each frame's
// step goes to ControlLoop::set_autonomous, stamped with the frame's time, so
// that the loop zeroes the motion when vision stalls (vision_max_age_s). When
// the behaviour ends (done or failed) the loop is handed back to the operator
// (set_autonomous(nullopt)); the gripper stays as the behaviour left it.
//
// Threads: on_frame() on the vision worker; the queries from any thread.
#pragma once

#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "behaviors/pick_behavior.hpp"
#include "teleop/control_loop.hpp"

namespace vap::behaviors {

struct PickRunnerStatus {
  PickPhase phase = PickPhase::kSelect;
  std::string failure;  // kFailed: why
  std::uint64_t steps = 0;
  bool finished() const { return phase == PickPhase::kDone || phase == PickPhase::kFailed; }
};

class PickRunner {
 public:
  // The loop must outlive the runner. Validates the config.
  PickRunner(PickBehaviorConfig config, teleop::ControlLoop& loop);
  // Hands the loop back to the operator if the pick is still running.
  ~PickRunner();
  PickRunner(const PickRunner&) = delete;
  PickRunner& operator=(const PickRunner&) = delete;

  // One frame: depth is the frame's aligned depth, 16UC1 mm or 32FC1 m (any
  // other type, or empty, counts as no depth); stamp_s its time (the
  // behaviour's clock); taken when it was taken for processing.
  void on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                teleop::Clock::time_point taken);
  // Ends a running pick as failed ("cancelled") and hands the loop back.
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
