#include "behaviors/pick_runner.hpp"

#include <utility>

namespace vap::behaviors {

PickRunner::PickRunner(PickBehaviorConfig config, teleop::ControlLoop& loop, std::optional<PickGoal> goal)
    : behavior_(std::move(config)), loop_(loop) {
  if (goal) start(*goal);
}

PickRunner::~PickRunner() { cancel(); }

void PickRunner::start(PickGoal goal) {
  std::lock_guard<std::mutex> lock(mutex_);
  behavior_.begin(goal);
  status_.goal = goal;
  status_.running = true;
  status_.phase = behavior_.phase();
  status_.failure.clear();
  status_.note.clear();
  status_.steps = 0;
}

cv::Point2d PickRunner::set_target(cv::Point2d image_px) {
  std::lock_guard<std::mutex> lock(mutex_);
  const cv::Point2d c = behavior_.set_target(image_px);
  status_.target_px = behavior_.target_px();
  return c;
}

void PickRunner::clear_target() {
  std::lock_guard<std::mutex> lock(mutex_);
  behavior_.clear_target();
  status_.target_px.reset();
}

void PickRunner::on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                          teleop::Clock::time_point taken) {
  std::lock_guard<std::mutex> lock(mutex_);
  const cv::Mat* depth_mm = &depth;
  if (depth.type() == CV_32FC1) {
    depth.convertTo(depth_mm_, CV_16UC1, 1000.0);  // metres -> mm; NaN and negatives saturate to 0 (no data)
    depth_mm = &depth_mm_;
  } else if (depth.type() != CV_16UC1) {
    depth_mm_.release();
    depth_mm = &depth_mm_;
  }
  if (!status_.running) {  // the operator drives: only follow the target
    behavior_.observe(result, *depth_mm, stamp_s);
    status_.target_px = behavior_.target_px();
    return;
  }
  const AutonomousStep step = behavior_.step(result, *depth_mm, stamp_s);
  ++status_.steps;
  status_.phase = step.phase;
  status_.failure = step.failure;
  if (!step.note.empty()) status_.note = step.note;
  status_.target_px = behavior_.target_px();
  if (status_.finished()) {
    // The closing/lifting step already went out; the gripper keeps its state.
    status_.running = false;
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
  if (!status_.running) return;
  status_.running = false;
  status_.phase = PickPhase::kFailed;
  status_.failure = "cancelled";
  loop_.set_autonomous(std::nullopt);
}

PickRunnerStatus PickRunner::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

}  // namespace vap::behaviors
