#include "behaviors/pick_runner.hpp"

#include <cmath>
#include <utility>

#include "vision/nearest_object.hpp"

namespace vap::behaviors {

const vision::DetectedObject* shown_target(const vision::VisionResult& result,
                                           const std::optional<PickRunnerStatus>& pick) {
  constexpr double kTargetGatePx = 40.0;
  const vision::DetectedObject* target = result.tracked_object();
  if (target != nullptr || (result.target && !result.target->track.lost) || !pick || !pick->target_px) return target;
  return vision::nearest_object(result.objects, *pick->target_px, kTargetGatePx);
}

std::optional<std::array<cv::Point2d, 2>> finger_marks_px(const vision::DetectedObject& object,
                                                          const vision::VisionResult& result,
                                                          const vision::CameraIntrinsics& camera,
                                                          double finger_offset_m) {
  constexpr double kMinRangeM = 0.02;  // nearer than this the read-outs are no range
  if (!object.height_m || !result.distances.plane_m) return std::nullopt;
  const double range_m = *result.distances.plane_m - *object.height_m;
  if (!(range_m > kMinRangeM)) return std::nullopt;
  const double a = object.grasp_angle_deg * CV_PI / 180.0;  // on screen, counter-clockwise (towards image -y)
  const cv::Point2d half(std::cos(a) * camera.fx * finger_offset_m / range_m,
                         -std::sin(a) * camera.fy * finger_offset_m / range_m);
  return std::array<cv::Point2d, 2>{object.centroid_px - half, object.centroid_px + half};
}

namespace {

// The displacement between two readings of ControlStatus::arm_travel.
teleop::Twist travel_between(const teleop::Twist& before, const teleop::Twist& after) {
  teleop::Twist d;
  d.vx = after.vx - before.vx;
  d.vy = after.vy - before.vy;
  d.vz = after.vz - before.vz;
  d.wx = after.wx - before.wx;
  d.wy = after.wy - before.wy;
  d.wz = after.wz - before.wz;
  return d;
}

}  // namespace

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
  status_.paused = false;
  status_.phase = behavior_.phase();
  status_.failure.clear();
  status_.note.clear();
  status_.steps = 0;
  travel_at_step_ = loop_.status().arm_travel;
  last_step_stamp_s_.reset();
  resumed_ = false;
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

void PickRunner::note_run_failed() {
  std::lock_guard<std::mutex> lock(mutex_);
  behavior_.note_run_failed();
}

const cv::Mat& PickRunner::depth_mm(const cv::Mat& depth) {
  if (depth.type() == CV_16UC1) return depth;
  if (depth.type() == CV_32FC1) {
    depth.convertTo(depth_mm_, CV_16UC1, 1000.0);  // metres -> mm; NaN and negatives saturate to 0 (no data)
  } else {
    depth_mm_.release();
  }
  return depth_mm_;
}

void PickRunner::on_frame(const vision::VisionResult& result, const cv::Mat& depth, double stamp_s,
                          teleop::Clock::time_point taken) {
  std::lock_guard<std::mutex> lock(mutex_);
  last_taken_ = taken;
  const cv::Mat& mm = depth_mm(depth);
  if (status_.running && !status_.paused) {
    step_goal(result, mm, stamp_s, taken);
    return;
  }
  // The operator drives, or the goal is paused: only follow the target.
  behavior_.observe(result, mm);
  status_.target_px = behavior_.target_px();
  // A fresh stamp: the zero is the pause's, not a stale-vision watchdog's.
  if (status_.paused) loop_.set_autonomous(hold_command(taken));
}

void PickRunner::step_goal(const vision::VisionResult& result, const cv::Mat& depth_mm, double stamp_s,
                           teleop::Clock::time_point taken) {
  if (resumed_ && last_step_stamp_s_) paused_s_ += stamp_s - *last_step_stamp_s_;  // the clock stood still
  resumed_ = false;
  last_step_stamp_s_ = stamp_s;
  const teleop::Twist travel = loop_.status().arm_travel;
  const AutonomousStep step =
      behavior_.step(result, depth_mm, stamp_s - paused_s_, travel_between(travel_at_step_, travel), arm_pose_);
  travel_at_step_ = travel;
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

teleop::AutonomousCommand PickRunner::hold_command(teleop::Clock::time_point taken) const {
  teleop::AutonomousCommand command;  // zero arm and base twists
  command.gripper = behavior_.gripper();
  command.vision_stamp = taken;
  return command;
}

void PickRunner::set_arm_pose(const std::optional<ArmPoseSample>& pose) {
  std::lock_guard<std::mutex> lock(mutex_);
  arm_pose_ = pose;
}

void PickRunner::cancel() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!status_.running) return;
  status_.running = false;
  status_.paused = false;
  status_.phase = PickPhase::kFailed;
  status_.failure = "cancelled";
  loop_.set_autonomous(std::nullopt);
}

void PickRunner::pause() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!status_.running || status_.paused) return;
  status_.paused = true;
  loop_.set_autonomous(hold_command(last_taken_));  // from the loop's next tick, before any frame
}

void PickRunner::resume() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!status_.paused) return;
  status_.paused = false;
  resumed_ = true;
}

bool PickRunner::paused() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_.paused;
}

PickRunnerStatus PickRunner::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

}  // namespace vap::behaviors
