#include "behaviors/pick_behavior.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

namespace vap::behaviors {
namespace {

constexpr double kPi = 3.14159265358979323846;

void require(bool ok, const char* key, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("PickBehaviorConfig.") + key + ": " + what);
}

// On-screen grasp angle (degrees, [0, 180)) to the roll error (radians) that
// turns it to the nearer of 0° and 180°: -a wrapped to (-90°, 90°].
double roll_error_rad(double grasp_angle_deg) {
  double a = std::fmod(grasp_angle_deg, 180.0);
  if (a < 0.0) a += 180.0;
  if (a > 90.0) a -= 180.0;
  return -a * kPi / 180.0;
}

// The distance that scales a sighting's pixels to metres: the target's top,
// else the table, else a nominal 0.4 m (no depth at all).
double sighting_range_m(std::optional<double> top_m, std::optional<double> plane_m) {
  if (top_m) return *top_m;
  return plane_m ? *plane_m : 0.4;
}

}  // namespace

const char* to_string(PickPhase phase) {
  switch (phase) {
    case PickPhase::kSelect:
      return "select";
    case PickPhase::kCentre:
      return "centre";
    case PickPhase::kAlign:
      return "align";
    case PickPhase::kDescend:
      return "descend";
    case PickPhase::kClose:
      return "close";
    case PickPhase::kLift:
      return "lift";
    case PickPhase::kDone:
      return "done";
    case PickPhase::kFailed:
      return "failed";
  }
  return "?";
}

const char* to_string(PickGoal goal) {
  switch (goal) {
    case PickGoal::kSelect:
      return "select";
    case PickGoal::kCentre:
      return "centre";
    case PickGoal::kAlign:
      return "align";
    case PickGoal::kDescend:
      return "descend";
    case PickGoal::kGraspLift:
      return "grasp_lift";
    case PickGoal::kFullPick:
      return "full_pick";
  }
  return "?";
}

std::optional<PickGoal> goal_for_behavior(const std::string& name) {
  if (name == "object_selection") return PickGoal::kSelect;
  if (name == "xy_positioning") return PickGoal::kCentre;
  if (name == "yaw_rotation") return PickGoal::kAlign;
  if (name == "height") return PickGoal::kDescend;
  if (name == "grasp_lift") return PickGoal::kGraspLift;
  return std::nullopt;
}

void PickBehaviorConfig::validate() const {
  require(intrinsics.fx > 0.0 && intrinsics.fy > 0.0, "intrinsics", "fx and fy must be positive");
  require(camera_offset_m > 0.0, "camera_offset_m", "must be positive");
  controller.validate();
  require(start_align_m > 0.0, "start_align_m", "must be positive");
  require(start_descent_m > 0.0, "start_descent_m", "must be positive");
  require(start_descent_rad > 0.0, "start_descent_rad", "must be positive");
  require(centred_m > 0.0, "centred_m", "must be positive");
  require(aligned_rad > 0.0, "aligned_rad", "must be positive");
  require(at_height_m > 0.0, "at_height_m", "must be positive");
  require(min_object_height_m >= 0.0, "min_object_height_m", "must be >= 0");
  require(finger_offset_m >= 0.0, "finger_offset_m", "must be >= 0");
  require(stall_m > 0.0, "stall_m", "must be positive");
  require(stall_s > 0.0, "stall_s", "must be positive");
  require(association_gate_px > 0.0, "association_gate_px", "must be positive");
  require(reacquire_gate_px >= association_gate_px, "reacquire_gate_px", "must be >= association_gate_px");
  require(min_height_samples >= 1, "min_height_samples", "must be >= 1");
  require(depth_window_px >= 0, "depth_window_px", "must be >= 0");
  require(depth_min_m >= 0.0 && depth_max_m > depth_min_m, "depth_min_m", "need 0 <= depth_min_m < depth_max_m");
  require(max_lost_frames >= 0, "max_lost_frames", "must be >= 0");
  require(close_wait_s >= 0.0, "close_wait_s", "must be >= 0");
  require(lift_m >= 0.0, "lift_m", "must be >= 0");
  require(phase_timeout_s > 0.0, "phase_timeout_s", "must be positive");
  require(total_timeout_s > 0.0, "total_timeout_s", "must be positive");
}

PickBehavior::PickBehavior(PickBehaviorConfig config)
    : config_((config.validate(), config)), controller_(config_.controller) {}

void PickBehavior::reset() {
  goal_ = PickGoal::kFullPick;
  phase_ = PickPhase::kSelect;
  gripper_ = teleop::Gripper::kOpen;
  failure_.clear();
  note_.clear();
  start_s_ = -1.0;
  phase_start_s_ = 0.0;
  last_objects_.clear();
  clear_target();
  lost_frames_ = 0;
  lift_remaining_m_ = 0.0;
}

void PickBehavior::clear_target() {
  have_target_ = false;
  reacquiring_ = false;
  last_centroid_px_ = {};
  height_m_.reset();
  height_sum_ = 0.0;
  height_samples_ = 0;
  bottom_sum_ = 0.0;
  bottom_samples_ = 0;
  estimate_ = {};
  have_xy_estimate_ = false;
  ez_estimate_.reset();
}

void PickBehavior::new_target(cv::Point2d centroid_px) {
  clear_target();
  have_target_ = true;
  last_centroid_px_ = centroid_px;
}

std::optional<cv::Point2d> PickBehavior::target_px() const {
  if (!have_target_) return std::nullopt;
  return last_centroid_px_;
}

void PickBehavior::begin(PickGoal goal) {
  goal_ = goal;
  failure_.clear();
  note_.clear();
  start_s_ = -1.0;  // the timeouts count from the next step
  lost_frames_ = 0;
  // The operator may have moved the arm since the last estimate: re-measure.
  estimate_ = {};
  have_xy_estimate_ = false;
  ez_estimate_.reset();
  reacquiring_ = have_target_;
  lift_remaining_m_ = 0.0;
  switch (goal) {
    case PickGoal::kSelect:
      phase_ = PickPhase::kSelect;  // always selects anew
      break;
    case PickGoal::kCentre:
    case PickGoal::kDescend:
    case PickGoal::kFullPick:
      phase_ = have_target_ ? PickPhase::kCentre : PickPhase::kSelect;
      break;
    case PickGoal::kAlign:
      phase_ = have_target_ ? PickPhase::kAlign : PickPhase::kSelect;
      break;
    case PickGoal::kGraspLift:
      phase_ = PickPhase::kClose;
      break;
  }
  if (phase_ == PickPhase::kSelect && goal != PickGoal::kSelect && goal != PickGoal::kFullPick)
    note_ = "no target: selecting the nearest object (autonomous object selection)";
}

cv::Point2d PickBehavior::set_target(cv::Point2d image_px) {
  cv::Point2d chosen = image_px;
  double best = config_.association_gate_px;
  for (const vision::DetectedObject& o : last_objects_) {
    const double d = cv::norm(o.centroid_px - image_px);
    if (d <= best) {
      best = d;
      chosen = o.centroid_px;
    }
  }
  new_target(chosen);
  return chosen;
}

void PickBehavior::enter(PickPhase phase, double now_s) {
  phase_ = phase;
  phase_start_s_ = now_s;
  lost_frames_ = 0;
}

void PickBehavior::finish(double now_s) { enter(PickPhase::kDone, now_s); }

AutonomousStep PickBehavior::fail(const std::string& why, double now_s, std::string note) {
  enter(PickPhase::kFailed, now_s);
  failure_ = why;
  AutonomousStep s;
  s.phase = phase_;
  s.failure = failure_;
  s.gripper = gripper_;
  s.note = std::move(note);
  return s;
}

std::optional<double> PickBehavior::depth_at(const cv::Mat& depth, cv::Point2d px, bool nearest) const {
  if (depth.empty() || depth.type() != CV_16UC1) return std::nullopt;
  const int r = config_.depth_window_px;
  const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
  std::vector<std::uint16_t> values;
  int total = 0;
  for (int y = std::max(0, v - r); y <= std::min(depth.rows - 1, v + r); ++y)
    for (int x = std::max(0, u - r); x <= std::min(depth.cols - 1, u + r); ++x) {
      ++total;
      const std::uint16_t mm = depth.at<std::uint16_t>(y, x);
      const double m = mm / 1000.0;
      if (mm != 0 && m >= config_.depth_min_m && m <= config_.depth_max_m) values.push_back(mm);
    }
  if (total == 0 || values.size() * 3 < static_cast<std::size_t>(total)) return std::nullopt;  // < 1/3 usable
  if (nearest) return *std::min_element(values.begin(), values.end()) / 1000.0;
  auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid / 1000.0;
}

std::optional<PickBehavior::FingerSurfaces> PickBehavior::finger_surfaces(const vision::DetectedObject& o,
                                                                          const cv::Mat& depth, double plane_m,
                                                                          double top_m) const {
  const double a = o.grasp_angle_deg * kPi / 180.0;  // on screen, counter-clockwise (towards image -y)
  const double r_px = config_.finger_offset_m * config_.intrinsics.fx / top_m;
  FingerSurfaces f{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const double side : {-1.0, 1.0}) {
    const cv::Point2d p = o.centroid_px + side * r_px * cv::Point2d(std::cos(a), -std::sin(a));
    const std::optional<double> d = depth_at(depth, p, true);  // the highest surface a finger could meet
    if (!d) return std::nullopt;
    f.lowest_m = std::min(f.lowest_m, plane_m - *d);
    f.highest_m = std::max(f.highest_m, plane_m - *d);
  }
  return f;
}

bool PickBehavior::fingers_clear(const vision::DetectedObject& o, const cv::Mat& depth, double plane_m,
                                 double top_m) const {
  const std::optional<FingerSurfaces> f = finger_surfaces(o, depth, plane_m, top_m);
  if (!f) return true;  // unknown (out of view, holes): not held against it
  const double h = plane_m - top_m;
  const double bottom = std::clamp(f->lowest_m, 0.0, h);
  const double grasp_height = bottom + (h - bottom) / 2.0;
  return f->highest_m < grasp_height - config_.finger_clearance_m;
}

PickBehavior::Measurement PickBehavior::measure(const vision::VisionResult& vision, const cv::Mat& depth) {
  Measurement m;
  if (!have_target_) return m;
  double best = reacquiring_ ? config_.reacquire_gate_px : config_.association_gate_px;
  for (const vision::DetectedObject& o : vision.objects) {
    const double d = cv::norm(o.centroid_px - last_centroid_px_);
    if (d <= best) {
      best = d;
      m.found = true;
      m.centroid_px = o.centroid_px;
      m.grasp_angle_deg = o.grasp_angle_deg;
    }
  }
  if (m.found) {
    reacquiring_ = false;
    last_centroid_px_ = m.centroid_px;
    m.top_m = depth_at(depth, m.centroid_px);
  }
  return m;
}

const vision::DetectedObject* PickBehavior::choose(const vision::VisionResult& vision, const cv::Mat& depth) const {
  const cv::Point2d centre(config_.intrinsics.cx, config_.intrinsics.cy);
  const std::optional<double> plane = vision.distances.plane_m;
  double best = std::numeric_limits<double>::infinity();
  const vision::DetectedObject* chosen = nullptr;
  for (const vision::DetectedObject& o : vision.objects) {
    const std::optional<double> top = depth_at(depth, o.centroid_px);
    if (plane && top && *plane - *top < config_.min_object_height_m) continue;  // flat clutter
    double d = cv::norm(o.centroid_px - centre);
    if (plane && top && !fingers_clear(o, depth, *plane, *top)) d += 1e6;  // only when nothing else
    if (d < best) {
      best = d;
      chosen = &o;
    }
  }
  return chosen;
}

void PickBehavior::collect_height(const Measurement& m, const cv::Mat& depth, double plane_m) {
  if (height_m_ || !m.top_m) return;  // kept once the descent fixed it
  height_sum_ += plane_m - *m.top_m;
  ++height_samples_;
  vision::DetectedObject o;
  o.centroid_px = m.centroid_px;
  o.grasp_angle_deg = m.grasp_angle_deg;
  if (const auto f = finger_surfaces(o, depth, plane_m, *m.top_m)) {
    // What it stands on: the lower finger surface; but a higher one that
    // the fingers would meet above half the height is taken as the
    // support (a stacked object overhanging it), not as a neighbour.
    const double h = plane_m - *m.top_m;
    const double b =
        f->highest_m > h / 2.0 && f->highest_m < h - config_.min_object_height_m ? f->highest_m : f->lowest_m;
    bottom_sum_ += std::max(0.0, b);
    ++bottom_samples_;
  }
}

void PickBehavior::fix_object_height() {
  if (height_m_) return;
  const double h = height_sum_ / height_samples_;
  const double b = bottom_samples_ > 0 ? bottom_sum_ / bottom_samples_ : 0.0;
  height_m_ = b < config_.min_object_height_m ? h : std::max(config_.min_object_height_m, h - b);
}

void PickBehavior::observe(const vision::VisionResult& vision, const cv::Mat& depth) {
  last_objects_ = vision.objects;
  measure(vision, depth);  // follows the target (keeps the last centroid when unseen)
}

void PickBehavior::dead_reckon(const teleop::Twist& sent) {
  // What reached the robot reduces the error it was sent against.
  estimate_.ex -= sent.vx;
  estimate_.ey -= sent.vy;
  estimate_.eroll -= sent.wz;
  if (ez_estimate_) *ez_estimate_ -= sent.vz;
  if (phase_ == PickPhase::kLift) lift_remaining_m_ -= -sent.vz;  // -vz = up
}

std::string PickBehavior::timeout_failure(double now_s) const {
  if (now_s - start_s_ > config_.total_timeout_s) return "total timeout in " + std::string(to_string(phase_));
  if (now_s - phase_start_s_ <= config_.phase_timeout_s) return "";
  if (phase_ == PickPhase::kSelect && goal_ != PickGoal::kFullPick && goal_ != PickGoal::kSelect)
    return "no target: run object selection first (no object to select)";
  if (phase_ == PickPhase::kAlign && !height_m_ && height_samples_ < config_.min_height_samples &&
      (goal_ == PickGoal::kDescend || goal_ == PickGoal::kFullPick))
    return "timeout in align: no depth on the target, object height unknown";
  return std::string("timeout in ") + to_string(phase_);
}

void PickBehavior::sight(const Measurement& m, double range_m) {
  const cv::Point2d centre(config_.intrinsics.cx, config_.intrinsics.cy);
  estimate_.ex = (m.centroid_px.x - centre.x) * range_m / config_.intrinsics.fx;
  estimate_.ey = (m.centroid_px.y - centre.y) * range_m / config_.intrinsics.fy;
  estimate_.eroll = roll_error_rad(m.grasp_angle_deg);
  have_xy_estimate_ = true;
}

AutonomousStep PickBehavior::step(const vision::VisionResult& vision, const cv::Mat& depth, double now_s,
                                  const teleop::Twist& sent) {
  last_objects_ = vision.objects;
  if (start_s_ < 0.0) {  // the goal's first step: its errors are measured anew
    start_s_ = now_s;
    phase_start_s_ = now_s;
  } else {
    dead_reckon(sent);
  }
  AutonomousStep out;
  out.note = std::exchange(note_, {});
  if (finished()) {
    out.phase = phase_;
    out.failure = failure_;
    out.gripper = gripper_;
    return out;
  }
  if (std::string why = timeout_failure(now_s); !why.empty()) return fail(why, now_s, std::move(out.note));

  PhaseStep p;
  switch (phase_) {
    case PickPhase::kSelect:
      p = step_select(vision, depth, now_s, out);
      break;
    case PickPhase::kCentre:
    case PickPhase::kAlign:
      p = step_centre_align(vision, depth, now_s);
      break;
    case PickPhase::kDescend:
      p = step_descend(vision, depth, now_s, out);
      break;
    case PickPhase::kClose:
      p = step_close(now_s);
      break;
    case PickPhase::kLift:
      p = step_lift(now_s);
      break;
    case PickPhase::kDone:
    case PickPhase::kFailed:
      break;
  }
  if (!p.failure.empty()) return fail(p.failure, now_s, std::move(out.note));

  out.phase = phase_;
  out.error = p.error;
  out.arm = p.still ? teleop::Twist{} : controller_.command(p.error);
  if (phase_ == PickPhase::kClose || phase_ == PickPhase::kLift)
    gripper_ = teleop::Gripper::kClosed;
  else if (phase_ != PickPhase::kDone)
    gripper_ = teleop::Gripper::kOpen;  // the fingers go down open
  out.gripper = gripper_;
  return out;
}

PickBehavior::PhaseStep PickBehavior::step_select(const vision::VisionResult& vision, const cv::Mat& depth,
                                                  double now_s, AutonomousStep& out) {
  PhaseStep p;
  const vision::DetectedObject* chosen = choose(vision, depth);
  if (chosen == nullptr) return p;
  new_target(chosen->centroid_px);
  Measurement m;
  m.centroid_px = chosen->centroid_px;
  m.grasp_angle_deg = chosen->grasp_angle_deg;
  sight(m, sighting_range_m(depth_at(depth, chosen->centroid_px), vision.distances.plane_m));
  out.start_tracking_at = cv::Point(static_cast<int>(std::lround(chosen->centroid_px.x)),
                                    static_cast<int>(std::lround(chosen->centroid_px.y)));
  if (goal_ == PickGoal::kSelect)
    finish(now_s);
  else
    enter(goal_ == PickGoal::kAlign ? PickPhase::kAlign : PickPhase::kCentre, now_s);
  p.still = true;
  return p;
}

PickBehavior::PhaseStep PickBehavior::step_centre_align(const vision::VisionResult& vision, const cv::Mat& depth,
                                                        double now_s) {
  PhaseStep p;
  const std::optional<double> plane = vision.distances.plane_m;
  const Measurement m = measure(vision, depth);
  if (m.found) {
    lost_frames_ = 0;
    if (plane) collect_height(m, depth, *plane);
    sight(m, sighting_range_m(m.top_m, plane));
  } else if (++lost_frames_ > config_.max_lost_frames) {
    p.failure = "target lost while " + std::string(to_string(phase_));
    return p;
  } else if (!have_xy_estimate_) {
    p.still = true;  // nothing measured since begin(): wait for a sighting, do not move
    return p;
  }
  p.error.ex = estimate_.ex;
  p.error.ey = estimate_.ey;
  if (phase_ == PickPhase::kAlign) p.error.eroll = estimate_.eroll;
  p.still = centre_align_progress(p.error, now_s);
  return p;
}

// The goal's criterion, or the start of the next phase: centring goes on
// while aligning, aligning while descending (no pause at these hand-overs).
bool PickBehavior::centre_align_progress(const teleop::ArmError& error, double now_s) {
  const double off = std::hypot(error.ex, error.ey);
  if (phase_ == PickPhase::kCentre && goal_ == PickGoal::kCentre) {
    const bool centred = off < config_.centred_m;
    if (centred) finish(now_s);
    return centred;
  }
  if (phase_ == PickPhase::kCentre) {
    if (off < config_.start_align_m) enter(PickPhase::kAlign, now_s);
    return false;
  }
  if (goal_ == PickGoal::kAlign) {
    const bool aligned = std::abs(error.eroll) < config_.aligned_rad;
    if (aligned) finish(now_s);
    return aligned;
  }
  if (off < config_.start_descent_m && std::abs(error.eroll) < config_.start_descent_rad &&
      (height_m_ || height_samples_ >= config_.min_height_samples)) {
    fix_object_height();
    enter(PickPhase::kDescend, now_s);
    stall_ref_s_ = now_s;
    stall_ref_m_ = std::numeric_limits<double>::infinity();
  }
  return false;
}

PickBehavior::PhaseStep PickBehavior::step_descend(const vision::VisionResult& vision, const cv::Mat& depth,
                                                   double now_s, AutonomousStep& out) {
  PhaseStep p;
  const Measurement m = measure(vision, depth);
  const double h = *height_m_;
  const double target_top_m = config_.camera_offset_m - h / 2.0;  // camera to top at the grasp height
  // The top: the target's, or (not detected) what is under the camera.
  std::optional<double> top = m.found ? m.top_m : depth_at(depth, {config_.intrinsics.cx, config_.intrinsics.cy});
  if (top && ez_estimate_ && std::abs((*top - target_top_m) - *ez_estimate_) > 0.03) top.reset();  // implausible
  if (top) {
    ez_estimate_ = *top - target_top_m;
  } else if (!ez_estimate_) {
    const std::optional<double> plane = vision.distances.plane_m;
    if (!plane) {
      p.failure = "no depth for the descent";
      return p;
    }
    ez_estimate_ = *plane - (config_.camera_offset_m + h / 2.0);
  } else {
    out.dead_reckoning = true;
  }
  if (m.found)
    sight(m, top ? *top : target_top_m + std::max(0.0, *ez_estimate_));
  else
    out.dead_reckoning = true;
  p.error = estimate_;
  p.error.ez = *ez_estimate_;
  if (!out.dead_reckoning) p.failure = descent_stall(p.error.ez, now_s);  // progress is judged on measured depth only
  if (!p.failure.empty()) return p;
  const bool at_height =
      std::abs(p.error.ez) < config_.at_height_m && std::hypot(p.error.ex, p.error.ey) < config_.centred_m;
  if (goal_ == PickGoal::kDescend && at_height) {
    finish(now_s);
    p.still = true;
  } else if (at_height && std::abs(p.error.eroll) < config_.aligned_rad) {
    enter(PickPhase::kClose, now_s);
    p.still = true;
  }
  return p;
}

std::string PickBehavior::descent_stall(double ez, double now_s) {
  if (stall_ref_m_ - ez >= config_.stall_m || !std::isfinite(stall_ref_m_)) {
    stall_ref_m_ = ez;
    stall_ref_s_ = now_s;
  } else if (ez > config_.at_height_m && now_s - stall_ref_s_ > config_.stall_s) {
    return "descent blocked " + std::to_string(static_cast<int>(std::lround(ez * 1000.0))) +
           " mm above the grasp height (collision?)";
  }
  return "";
}

PickBehavior::PhaseStep PickBehavior::step_close(double now_s) {
  if (now_s - phase_start_s_ >= config_.close_wait_s) {
    lift_remaining_m_ = config_.lift_m;
    enter(PickPhase::kLift, now_s);
  }
  PhaseStep p;
  p.still = true;  // no motion while closing
  return p;
}

PickBehavior::PhaseStep PickBehavior::step_lift(double now_s) {
  PhaseStep p;
  p.error.ez = -lift_remaining_m_;  // up
  if (lift_remaining_m_ < config_.at_height_m) {
    finish(now_s);
    p.still = true;
  }
  return p;
}

}  // namespace vap::behaviors
