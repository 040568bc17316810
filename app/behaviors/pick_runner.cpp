#include "behaviors/pick_runner.hpp"

#include <utility>

namespace vap::behaviors {

PickRunner::PickRunner(PickBehaviorConfig config, teleop::ControlLoop& loop)
    : behavior_(std::move(config)), loop_(loop) {}

PickRunner::~PickRunner() { cancel(); }

void PickRunner::on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                          teleop::Clock::time_point taken) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (status_.finished()) return;
  const cv::Mat* depth_mm = &depth;
  if (depth.type() == CV_32FC1) {
    depth.convertTo(depth_mm_, CV_16UC1, 1000.0);  // metres -> mm; NaN and negatives saturate to 0 (no data)
    depth_mm = &depth_mm_;
  } else if (depth.type() != CV_16UC1) {
    depth_mm_.release();
    depth_mm = &depth_mm_;
  }
  const AutonomousStep step = behavior_.step(result, *depth_mm, stamp_s);
  ++status_.steps;
  status_.phase = step.phase;
  status_.failure = step.failure;
  if (status_.finished()) {
    // The closing/lifting step already went out; the gripper keeps its state.
    loop_.set_autonomous(std::nullopt);
    return;
  }
  teleop::AutonomousCommand command;
  command.arm = step.arm;
  command.gripper = step.gripper;
  command.vision_stamp = taken;
  loop_.set_autonomous(command);
}

void PickRunner::cancel() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (status_.finished()) return;
  status_.phase = PickPhase::kFailed;
  status_.failure = "cancelled";
  loop_.set_autonomous(std::nullopt);
}

PickRunnerStatus PickRunner::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

}  // namespace vap::behaviors
