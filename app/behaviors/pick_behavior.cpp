#include "behaviors/pick_behavior.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <tuple>
#include <utility>
#include <vector>

namespace vap::behaviors {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kSupportSectors = 72;  // 5° directions around a mask (the support cue)

// The value at fraction q of `v` in ascending order (index floor(q (n - 1)));
// reorders v. v must not be empty.
template <typename T>
T order_statistic(std::vector<T>& v, double q) {
  const auto nth = v.begin() + static_cast<std::ptrdiff_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), nth, v.end());
  return *nth;
}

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

constexpr double kBinM = 0.005;  // heights within this are one flat surface

// The highest 5 mm bin of `heights` that holds at least min_count of them and
// lies above min_h (its middle); nullopt when none does. Reorders heights.
std::optional<double> highest_plateau(std::vector<double>& heights, std::size_t min_count, double min_h) {
  std::sort(heights.begin(), heights.end(), std::greater<>());
  for (std::size_t i = 0; i < heights.size();) {
    std::size_t j = i;
    while (j < heights.size() && heights[i] - heights[j] < kBinM) ++j;
    if (j - i >= min_count && heights[i] > min_h) return (heights[i] + heights[j - 1]) / 2.0;
    i = j;
  }
  return std::nullopt;
}

// Per sector, the highest surface below the object's top (nullopt: none, or
// the sector saw nothing); `seen` counts the sectors that saw anything.
std::vector<std::optional<double>> sector_tops(std::vector<std::vector<double>>& sectors, double h_top, double min_h,
                                               int& seen) {
  std::vector<std::optional<double>> tops(sectors.size());
  seen = 0;
  for (std::size_t k = 0; k < sectors.size(); ++k) {
    std::vector<double>& v = sectors[k];
    if (v.empty()) continue;
    ++seen;
    v.erase(std::remove_if(v.begin(), v.end(), [&](double h) { return h >= h_top - min_h; }), v.end());
    if (v.empty()) continue;  // only the object's own edge or something taller there
    tops[k] = order_statistic(v, 0.8);
  }
  return tops;
}

// The support from the band right outside an object's mask, split into
// directions around it (sector_top: sector_tops of the band). A surface the
// object stands on shows in that band wherever the object sticks out over it,
// however thin the visible sliver (a share of the ring's samples undercounts
// it: seed 2's support held 1.7% of them), while a neighbour's top a few mm
// away, or the table, is what the band sees elsewhere. Per sector, the
// highest surface below the object's top (a high quantile: robust to a
// noisy sample, and the nearest surface wins over what shows beyond it);
// the support is the highest 5 mm bin holding min_share of the sectors that
// saw anything, above min_h (else the table: nullopt).
std::optional<double> boundary_support(const std::vector<std::optional<double>>& sector_top, int seen, double min_h,
                                       double min_share) {
  if (seen == 0) return std::nullopt;
  std::vector<double> tops;
  for (const std::optional<double>& t : sector_top)
    if (t) tops.push_back(*t);
  return highest_plateau(tops, static_cast<std::size_t>(std::ceil(min_share * seen)), min_h);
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
  require(finger_radius_m >= 0.0, "finger_radius_m", "must be >= 0");
  require(palm_radius_m >= 0.0, "palm_radius_m", "must be >= 0");
  require(mount_tolerance_m >= 0.0, "mount_tolerance_m", "must be >= 0");
  require(far_margin_m >= 0.0, "far_margin_m", "must be >= 0");
  require(select_frames >= 1, "select_frames", "must be >= 1");
  require(select_match_px > 0.0, "select_match_px", "must be positive");
  require(select_angle_rad > 0.0, "select_angle_rad", "must be positive");
  require(finger_length_m > 0.0, "finger_length_m", "must be positive");
  require(pile_ring_m > 0.0, "pile_ring_m", "must be positive");
  require(pile_tolerance_m >= 0.0, "pile_tolerance_m", "must be >= 0");
  require(support_gap_px >= 0, "support_gap_px", "must be >= 0");
  require(support_ring_m > 0.0, "support_ring_m", "must be positive");
  require(support_band_m > 0.0, "support_band_m", "must be positive");
  require(support_min_share > 0.0 && support_min_share <= 1.0, "support_min_share", "must be in (0, 1]");
  require(support_under_min_px >= 1, "support_under_min_px", "must be >= 1");
  require(recheck_range_m > 0.0, "recheck_range_m", "must be positive");
  require(max_candidate_retries >= 0, "max_candidate_retries", "must be >= 0");
  require(stall_m > 0.0, "stall_m", "must be positive");
  require(stall_s > 0.0, "stall_s", "must be positive");
  require(association_gate_px > 0.0, "association_gate_px", "must be positive");
  require(reacquire_gate_px >= association_gate_px, "reacquire_gate_px", "must be >= association_gate_px");
  require(association_area_ratio > 1.0, "association_area_ratio", "must be > 1");
  require(association_height_m > 0.0, "association_height_m", "must be positive");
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
  rechecked_ = false;
  retries_ = 0;
  excluded_px_.reset();
  select_views_.clear();
  last_pose_.reset();
  selected_px_.reset();
  failed_picks_px_.clear();
}

void PickBehavior::note_run_failed() {
  if (selected_px_) failed_picks_px_.push_back(*selected_px_);
  selected_px_.reset();
}

void PickBehavior::clear_target() {
  have_target_ = false;
  reacquiring_ = false;
  last_centroid_px_ = {};
  height_m_.reset();
  height_sum_ = 0.0;
  height_samples_ = 0;
  band_support_m_.clear();
  refuted_m_.clear();
  under_support_m_.clear();
  target_area_m2_.reset();
  target_top_h_m_.reset();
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
  rechecked_ = false;
  retries_ = 0;
  excluded_px_.reset();
  select_views_.clear();
  last_pose_.reset();  // the first step's displacement is not counted either way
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
      // A module before it may have been the operator's, who lowers without
      // re-centring and judges the height by eye: with a target known, the
      // fingers are brought to its grasp height, centred and aligned, as the
      // robot's own height leaves them, before they close. Without this the
      // robot's grasp held 19 of 50 times after the operator's height against
      // 105 of 156 after its own (the cluttered study), and the plans that mix
      // the modes cost far more than the modules' rates predict. The descent's
      // close-up clearance check is not made: the fingers are already down.
      phase_ = have_target_ ? PickPhase::kCentre : PickPhase::kClose;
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
  select_views_.clear();  // a selection looks at frames of its own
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

std::optional<double> PickBehavior::depth_at(const cv::Mat& depth, cv::Point2d px) const {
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
  return order_statistic(values, 0.5) / 1000.0;
}

std::optional<PickBehavior::Surroundings> PickBehavior::surroundings(const vision::VisionResult& vision, int label,
                                                                     const cv::Mat& depth, double plane_m,
                                                                     double top_m) const {
  if (label <= 0 || depth.empty() || depth.type() != CV_16UC1 || vision.labels.size() != depth.size() ||
      static_cast<std::size_t>(label) > vision.objects.size())
    return std::nullopt;
  const double px_per_m = config_.intrinsics.fx / top_m;
  const double support_out = config_.support_gap_px + config_.support_ring_m * px_per_m;
  const double pile_out = config_.pile_ring_m * px_per_m;
  const int pad = static_cast<int>(std::ceil(std::max(support_out, pile_out))) + 1;
  const cv::Rect box = vision.objects[static_cast<std::size_t>(label - 1)].bbox;
  const cv::Rect roi = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
                       cv::Rect(0, 0, depth.cols, depth.rows);
  if (roi.empty()) return std::nullopt;
  // Distance of every pixel to the mask (0 on it): one pass instead of dilations.
  cv::Mat outside = vision.labels(roi) != label, dist;
  cv::distanceTransform(outside, dist, cv::DIST_L2, cv::DIST_MASK_5);
  const double h_top = plane_m - top_m;
  Surroundings s;
  s.highest_m = -std::numeric_limits<double>::infinity();
  // The band right outside the mask, per direction from the centroid: where a
  // stacked object sticks out over its support, the support shows there.
  const double band_out = config_.support_gap_px + std::max(2.0, config_.support_band_m * px_per_m);
  const cv::Point2d c = vision.objects[static_cast<std::size_t>(label - 1)].centroid_px - cv::Point2d(roi.tl());
  std::vector<std::vector<double>> sectors(kSupportSectors);
  int usable = 0;
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x) {
      const float d = dist.at<float>(y, x);
      const std::uint16_t mm = depth.at<std::uint16_t>(roi.y + y, roi.x + x);
      if (d <= static_cast<float>(config_.support_gap_px) || mm == 0 || mm / 1000.0 < config_.depth_min_m) continue;
      const double h = plane_m - mm / 1000.0;
      if (d <= pile_out) s.highest_m = std::max(s.highest_m, h);
      if (d > support_out) continue;
      ++usable;
      if (d > band_out) continue;
      const double a = std::atan2(y - c.y, x - c.x);  // (-pi, pi]
      const int k = std::clamp(static_cast<int>((a + kPi) / (2.0 * kPi) * kSupportSectors), 0, kSupportSectors - 1);
      sectors[static_cast<std::size_t>(k)].push_back(h);
    }
  if (usable == 0) return std::nullopt;
  int seen = 0;
  const std::vector<std::optional<double>> band = sector_tops(sectors, h_top, config_.min_object_height_m, seen);
  s.support_m = boundary_support(band, seen, config_.min_object_height_m, config_.support_min_share);
  check_support_under(support_seen_under(vision.labels(roi), label, roi, c, depth, plane_m, top_m), band, s);
  return s;
}

// The band cannot tell a support from a touching neighbour lower than the
// object's top (the file comment); the view under the object can, where it
// looks past the same edge: a band surface higher than what is under the
// object there is beside it, not under it. Elsewhere (the band's surface on
// the far sides only) the band's reading stands, unverified.
void PickBehavior::check_support_under(const UnderView& under, const std::vector<std::optional<double>>& band,
                                       Surroundings& s) const {
  if (!under.highest_m) return;
  const double u = *under.highest_m, b = s.support_m.value_or(0.0);
  const auto as_support = [&](double h) { return h >= config_.min_object_height_m ? std::optional(h) : std::nullopt; };
  if (b <= u + kBinM) {  // the band's surface is the one under the object, or lower: the support is what is under it
    s.seen_under = true;
    s.support_m = as_support(std::max(u, b));
    return;
  }
  int confirmed = 0, refuted = 0;
  for (std::size_t k = 0; k < band.size(); ++k) {
    if (!band[k] || std::abs(*band[k] - b) >= kBinM || !std::isfinite(under.sector_max_m[k])) continue;
    if (under.sector_max_m[k] >= b - kBinM)
      ++confirmed;  // the band's surface reaches under the object there
    else
      ++refuted;  // under the object's edge there is something lower: the band saw a neighbour
  }
  if (confirmed > refuted || refuted == 0) {
    s.seen_under = confirmed > refuted;
    if (!s.seen_under) s.unverified_under_m = u;  // the support may be this low
    return;
  }
  s.seen_under = true;
  s.refuted_m = b;
  s.support_m = as_support(u);
}

// Going outward from the mask's edge on a side that faces the camera's axis,
// a real camera sees the object's side wall down to where it stands (thesis
// §6.1: the grasp height is the middle of that side); the simulator's
// renderer draws no walls and shows there what is under the object's edge.
// Either way a sample p (depth z) whose surface point lies under the top
// footprint, i.e. whose point scaled to the top's depth, c + (p - c) z / top,
// falls inside the mask, is a view under the object. Anything under it is at
// most as high as its support, and where the support reaches the edge, it is
// the support; a neighbour beside the object, however close, is outside the
// footprint. On the far sides, and straight from above, nothing under the
// object is in view: nullopt.
PickBehavior::UnderView PickBehavior::support_seen_under(const cv::Mat& labels_roi, int label, cv::Rect roi,
                                                         cv::Point2d centroid, const cv::Mat& depth, double plane_m,
                                                         double top_m) const {
  cv::Mat inside;  // distance of every mask pixel to its edge
  cv::distanceTransform(labels_roi == label, inside, cv::DIST_L2, cv::DIST_MASK_5);
  const cv::Point2d c(config_.intrinsics.cx - roi.x, config_.intrinsics.cy - roi.y);
  const double h_top = plane_m - top_m;
  UnderView view;
  view.sector_max_m.assign(kSupportSectors, -std::numeric_limits<double>::infinity());
  std::vector<double> under;
  for (int y = 0; y < roi.height; ++y)
    for (int x = 0; x < roi.width; ++x) {
      if (inside.at<float>(y, x) > 0.f) continue;  // the object's own top
      const std::uint16_t mm = depth.at<std::uint16_t>(roi.y + y, roi.x + x);
      const double z = mm / 1000.0;
      if (mm == 0 || z < config_.depth_min_m || plane_m - z >= h_top - config_.min_object_height_m) continue;
      const double k = z / top_m;
      const int qx = static_cast<int>(std::lround(c.x + (x - c.x) * k));
      const int qy = static_cast<int>(std::lround(c.y + (y - c.y) * k));
      if (qx < 0 || qy < 0 || qx >= roi.width || qy >= roi.height) continue;
      if (inside.at<float>(qy, qx) <= static_cast<float>(config_.support_gap_px)) continue;
      under.push_back(plane_m - z);
      const double a = std::atan2(y - centroid.y, x - centroid.x);  // the band's sectors
      const int s = std::clamp(static_cast<int>((a + kPi) / (2.0 * kPi) * kSupportSectors), 0, kSupportSectors - 1);
      double& top = view.sector_max_m[static_cast<std::size_t>(s)];
      top = std::max(top, plane_m - z);
    }
  view.highest_m = highest_plateau(under, static_cast<std::size_t>(config_.support_under_min_px),
                                   -std::numeric_limits<double>::infinity());
  return view;
}

std::optional<double> PickBehavior::column_top(const cv::Mat& depth, cv::Point2d centre_m, double radius_m,
                                               double far_m) const {
  if (depth.empty() || depth.type() != CV_16UC1) return std::nullopt;
  const vision::CameraIntrinsics& k = config_.intrinsics;
  // The column's pixels: its disc seen anywhere between the nearest usable
  // depth and far_m (the projection scales with 1/depth, so these two bound it).
  const double near_m = config_.depth_min_m;
  const auto span = [&](double c_m, double f, double c_px, int size, int& lo, int& hi) {
    const double a = c_px + (c_m - radius_m) * f / near_m, b = c_px + (c_m - radius_m) * f / far_m;
    const double c = c_px + (c_m + radius_m) * f / near_m, d = c_px + (c_m + radius_m) * f / far_m;
    lo = std::max(0, static_cast<int>(std::floor(std::min(a, b))));
    hi = std::min(size - 1, static_cast<int>(std::ceil(std::max(c, d))));
  };
  int u0 = 0, u1 = 0, v0 = 0, v1 = 0;
  span(centre_m.x, k.fx, k.cx, depth.cols, u0, u1);
  span(centre_m.y, k.fy, k.cy, depth.rows, v0, v1);
  std::vector<std::uint16_t> values;  // of the samples whose surface point lies in the column
  for (int v = v0; v <= v1; ++v)
    for (int u = u0; u <= u1; ++u) {
      const std::uint16_t mm = depth.at<std::uint16_t>(v, u);
      const double z = mm / 1000.0;
      if (mm == 0 || z < config_.depth_min_m || z > config_.depth_max_m) continue;
      const cv::Point2d p((u - k.cx) * z / k.fx - centre_m.x, (v - k.cy) * z / k.fy - centre_m.y);
      if (p.dot(p) <= radius_m * radius_m) values.push_back(mm);
    }
  // Fewer samples than a third of the disc seen at far_m: unknown (holes, out of view, hidden).
  const double expected = kPi * radius_m * radius_m * k.fx * k.fy / (far_m * far_m);
  if (values.empty() || 3.0 * static_cast<double>(values.size()) < expected) return std::nullopt;
  return order_statistic(values, 0.05) / 1000.0;  // the highest surface there, robust to a few noisy samples
}

PickBehavior::Clearance PickBehavior::clearance(cv::Point2d o_px, double angle_deg, const cv::Mat& depth, double top_m,
                                                double thickness_m, double far_m, double margin_m) const {
  const vision::CameraIntrinsics& k = config_.intrinsics;
  const double grasp_m = top_m + thickness_m / 2.0;  // camera to the fingertips at the grasp height
  const auto mm = [](double m) { return std::to_string(static_cast<int>(std::lround(m * 1000.0))); };
  // In metres across the camera's axis, where the fingers and the palm will
  // be: the same from any viewpoint (the arm only translates and rolls above
  // the table), so the check from high up and the one close up agree.
  const cv::Point2d o_m((o_px.x - k.cx) * top_m / k.fx, (o_px.y - k.cy) * top_m / k.fy);
  const double a = angle_deg * kPi / 180.0;  // on screen, counter-clockwise (towards image -y)
  const cv::Point2d along(std::cos(a), -std::sin(a));
  // Each disc widened by the mount tolerance (the fingers land off the
  // camera's axis by up to that) and by margin_m.
  const double widen_m = config_.mount_tolerance_m + margin_m;
  Clearance worst;
  const auto take = [&](std::optional<double> surface_m, double part_m, const char* part, const char* height) {
    if (!surface_m) return;
    const double shortfall = part_m + config_.finger_clearance_m - *surface_m;  // > 0: too little room
    if (shortfall <= worst.shortfall_m) return;
    worst.shortfall_m = shortfall;
    worst.problem = std::string(part) + " over a surface " + mm(part_m - *surface_m) + " mm above the " + height;
  };
  for (const double side : {-1.0, 1.0})
    take(column_top(depth, o_m + side * config_.finger_offset_m * along, config_.finger_radius_m + widen_m, far_m),
         grasp_m, "finger", "grasp height");
  const double palm_m = grasp_m - config_.finger_length_m;  // camera to the palm at the grasp height
  take(column_top(depth, o_m, config_.palm_radius_m + widen_m, far_m), palm_m, "palm", "palm at the grasp height");
  return worst;
}

cv::Point2d PickBehavior::expected_centroid_px(bool stepping) const {
  if (!stepping || !have_xy_estimate_) return last_centroid_px_;
  const vision::CameraIntrinsics& k = config_.intrinsics;
  return {k.cx + estimate_.ex * k.fx / sight_range_m_, k.cy + estimate_.ey * k.fy / sight_range_m_};
}

std::optional<double> PickBehavior::top_area_m2(const vision::DetectedObject& o, std::optional<double> top_m) const {
  if (!top_m || o.area_px <= 0) return std::nullopt;  // no area to compare (a detection without a mask)
  return o.area_px * *top_m * *top_m / (config_.intrinsics.fx * config_.intrinsics.fy);
}

bool PickBehavior::target_high(std::optional<double> top_m, std::optional<double> plane_m) const {
  // From the descent on, the camera is close over the target and the table
  // may be out of view (the plane then is no height reference).
  if (!top_m || !plane_m || !target_top_h_m_ || phase_ == PickPhase::kDescend) return true;
  return std::abs(*plane_m - *top_m - *target_top_h_m_) <= config_.association_height_m;
}

bool PickBehavior::target_sized(const vision::DetectedObject& o, std::optional<double> top_m) const {
  const std::optional<double> area = top_area_m2(o, top_m);
  if (!area || !target_area_m2_) return true;  // nothing to compare
  const double ratio = *area / *target_area_m2_;
  return ratio <= config_.association_area_ratio && ratio * config_.association_area_ratio >= 1.0;
}

PickBehavior::Measurement PickBehavior::measure(const vision::VisionResult& vision, const cv::Mat& depth,
                                                bool stepping) {
  Measurement m;
  if (!have_target_) return m;
  const cv::Point2d expected = expected_centroid_px(stepping);
  double best = reacquiring_ ? config_.reacquire_gate_px : config_.association_gate_px;
  const vision::DetectedObject* match = nullptr;
  for (std::size_t i = 0; i < vision.objects.size(); ++i) {
    const vision::DetectedObject& o = vision.objects[i];
    const double d = cv::norm(o.centroid_px - expected);
    if (d > best) continue;
    const std::optional<double> top = depth_at(depth, o.centroid_px);
    if (stepping && !target_sized(o, top)) continue;  // the target merged with neighbours, or a piece of it
    if (stepping && !target_high(top, vision.distances.plane_m)) continue;  // another object's top
    best = d;
    match = &o;
    m.found = true;
    m.label = static_cast<int>(i) + 1;
    m.centroid_px = o.centroid_px;
    m.grasp_angle_deg = o.grasp_angle_deg;
    m.top_m = top;
  }
  if (m.found) {
    reacquiring_ = false;
    last_centroid_px_ = m.centroid_px;
    if (const std::optional<double> area = top_area_m2(*match, m.top_m); area && stepping) target_area_m2_ = area;
    if (stepping && m.top_m && vision.distances.plane_m) target_top_h_m_ = *vision.distances.plane_m - *m.top_m;
  }
  return m;
}

const vision::DetectedObject* PickBehavior::choose(const vision::VisionResult& vision, const cv::Mat& depth) const {
  const cv::Point2d centre(config_.intrinsics.cx, config_.intrinsics.cy);
  const std::optional<double> plane = vision.distances.plane_m;
  // Rank, in this order: not where a pick of this trial failed; room for the
  // gripper (then, without room, the least in its way, in whole millimetres,
  // then those whose reading is not steady); on top of the pile; the nearest
  // to the image centre.
  using Rank = std::tuple<bool, int, long, bool, double>;
  std::optional<Rank> best;
  const vision::DetectedObject* chosen = nullptr;
  for (std::size_t i = 0; i < vision.objects.size(); ++i) {
    const vision::DetectedObject& o = vision.objects[i];
    if (excluded_px_ && cv::norm(o.centroid_px - *excluded_px_) <= config_.association_gate_px) continue;
    const bool failed_before = std::any_of(failed_picks_px_.begin(), failed_picks_px_.end(), [&](cv::Point2d f) {
      return cv::norm(o.centroid_px - f) <= config_.association_gate_px;
    });
    const std::optional<double> top = depth_at(depth, o.centroid_px);
    if (plane && top && *plane - *top < config_.min_object_height_m) continue;  // flat clutter
    int room = 0;                                                               // 0: room, 1: none, 2: not steady
    long in_way_mm = 0;                                                         // without room: how much is in the way
    bool under = false;                                                         // something higher within the pile ring
    if (plane && top) {
      const std::optional<Surroundings> around = surroundings(vision, static_cast<int>(i) + 1, depth, *plane, *top);
      const double h = *plane - *top;
      const double support = around && around->support_m ? *around->support_m : 0.0;
      // With the band's reading unverified, the gripper needs room at the
      // grasp height of either reading (the lower one seen under the object).
      const double low = around && around->unverified_under_m ? *around->unverified_under_m : support;
      double shortfall = 0.0;
      for (const double b : {support, low}) {
        shortfall = std::max(
            shortfall,
            clearance(o.centroid_px, o.grasp_angle_deg, depth, *top, h - b, *plane, config_.far_margin_m).shortfall_m);
        if (low == support) break;  // one grasp height: its discs once, not twice
      }
      room = !steady(o) ? 2 : shortfall > 0.0 ? 1 : 0;
      if (room == 1) in_way_mm = std::lround(std::ceil(shortfall * 1000.0));
      under = around && around->highest_m > h + config_.pile_tolerance_m;
    }
    const Rank rank{failed_before, room, in_way_mm, under, cv::norm(o.centroid_px - centre)};
    if (!best || rank < *best) {
      best = rank;
      chosen = &o;
    }
  }
  return chosen;
}

bool PickBehavior::steady(const vision::DetectedObject& o) const {
  const auto alike = [&](const vision::DetectedObject& seen) {
    // Grasp angles are lines: 0° and 180° are the same grasp.
    const double diff = std::abs(std::remainder(seen.grasp_angle_deg - o.grasp_angle_deg, 180.0));
    return cv::norm(seen.centroid_px - o.centroid_px) <= config_.select_match_px &&
           diff * kPi / 180.0 <= config_.select_angle_rad;
  };
  return std::all_of(select_views_.begin(), select_views_.end(), [&](const std::vector<vision::DetectedObject>& view) {
    return std::any_of(view.begin(), view.end(), alike);
  });
}

void PickBehavior::collect_height(const Measurement& m, const vision::VisionResult& vision, const cv::Mat& depth,
                                  double plane_m) {
  if (height_m_ || !m.top_m) return;  // kept once the descent fixed it
  height_sum_ += plane_m - *m.top_m;
  ++height_samples_;
  if (const std::optional<Surroundings> around = surroundings(vision, m.label, depth, plane_m, *m.top_m)) {
    const double support = around->support_m.value_or(0.0);
    if (around->refuted_m) refuted_m_.push_back(*around->refuted_m);
    (around->seen_under ? under_support_m_ : band_support_m_).push_back(support);
  }
}

void PickBehavior::fix_object_height() {
  if (height_m_) return;
  const double h = height_sum_ / height_samples_;
  const auto frames_at = [](const std::vector<double>& readings, double r) {
    return std::count_if(readings.begin(), readings.end(), [&](double x) { return std::abs(x - r) < kBinM; });
  };
  // What was seen under the target (while the camera was off to its side)
  // is at most as high as its support, so the highest such reading is the
  // nearest to it; but not one that more frames refuted as a neighbour's
  // top (on one frame of a pile the view under the target's edge caught the
  // neighbour that fourteen frames showed beside it). The band's readings
  // that no frame refuted count too (a sliver of the support that came into
  // view later).
  double under = 0.0;
  for (const double r : under_support_m_)
    if (frames_at(under_support_m_, r) > frames_at(refuted_m_, r)) under = std::max(under, r);
  double band_sum = 0.0;
  int band_n = 0;
  for (const double r : band_support_m_) {
    if (frames_at(refuted_m_, r) > 0) continue;
    band_sum += r;
    ++band_n;
  }
  const double b = std::max(under, band_n > 0 ? band_sum / band_n : 0.0);
  height_m_ = b < config_.min_object_height_m ? h : std::max(config_.min_object_height_m, h - b);
}

void PickBehavior::observe(const vision::VisionResult& vision, const cv::Mat& depth) {
  last_objects_ = vision.objects;
  measure(vision, depth, false);  // follows the target (keeps the last centroid when unseen)
}

teleop::Twist PickBehavior::displacement(const teleop::Twist& sent, const std::optional<ArmPoseSample>& pose) {
  const std::optional<ArmPoseSample> before = std::exchange(last_pose_, pose);
  if (!pose || !before) return sent;
  // World to camera frame (sim_world.hpp): +vx = world (cos roll, sin roll),
  // +vy = world (sin roll, -cos roll), +vz = world -z, d(roll)/dt = -wz.
  const double dx = pose->x_m - before->x_m, dy = pose->y_m - before->y_m;
  const double c = std::cos(before->roll_rad), s = std::sin(before->roll_rad);
  teleop::Twist moved;
  moved.vx = dx * c + dy * s;
  moved.vy = dx * s - dy * c;
  moved.vz = -(pose->z_m - before->z_m);
  moved.wz = -std::remainder(pose->roll_rad - before->roll_rad, 2.0 * kPi);
  return moved;
}

void PickBehavior::dead_reckon(const teleop::Twist& moved) {
  // How far the arm moved reduces the error it moved against.
  estimate_.ex -= moved.vx;
  estimate_.ey -= moved.vy;
  estimate_.eroll -= moved.wz;
  if (ez_estimate_) *ez_estimate_ -= moved.vz;
  if (phase_ == PickPhase::kLift) lift_remaining_m_ -= -moved.vz;  // -vz = up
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
  sight_range_m_ = range_m;
  have_xy_estimate_ = true;
}

AutonomousStep PickBehavior::step(const vision::VisionResult& vision, const cv::Mat& depth, double now_s,
                                  const teleop::Twist& sent, const std::optional<ArmPoseSample>& pose) {
  last_objects_ = vision.objects;
  const teleop::Twist moved = displacement(sent, pose);
  if (start_s_ < 0.0) {  // the goal's first step: its errors are measured anew
    start_s_ = now_s;
    phase_start_s_ = now_s;
  } else {
    dead_reckon(moved);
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
  select_views_.push_back(vision.objects);
  if (select_views_.size() < static_cast<std::size_t>(config_.select_frames)) {
    p.still = true;  // looking
    return p;
  }
  const vision::DetectedObject* chosen = choose(vision, depth);
  if (chosen == nullptr) {
    select_views_.erase(select_views_.begin());  // go on looking over the newest frames
    return p;
  }
  new_target(chosen->centroid_px);
  selected_px_ = chosen->centroid_px;
  const std::optional<double> chosen_top = depth_at(depth, chosen->centroid_px);
  target_area_m2_ = top_area_m2(*chosen, chosen_top);
  if (chosen_top && vision.distances.plane_m) target_top_h_m_ = *vision.distances.plane_m - *chosen_top;
  excluded_px_.reset();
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
  const Measurement m = measure(vision, depth, true);
  if (m.found) {
    lost_frames_ = 0;
    if (plane) collect_height(m, vision, depth, *plane);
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
    rechecked_ = goal_ == PickGoal::kGraspLift;  // the grasp's fingers are down already
    stall_ref_s_ = now_s;
    stall_ref_m_ = std::numeric_limits<double>::infinity();
  }
  return false;
}

PickBehavior::PhaseStep PickBehavior::step_descend(const vision::VisionResult& vision, const cv::Mat& depth,
                                                   double now_s, AutonomousStep& out) {
  PhaseStep p;
  const Measurement m = measure(vision, depth, true);
  p.failure = recheck_clearance(m, depth, vision.distances.plane_m, now_s);
  if (!p.failure.empty() || phase_ != PickPhase::kDescend) {
    p.still = true;
    return p;
  }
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
  if (m.found) {
    const double roll_before = estimate_.eroll;
    sight(m, top ? *top : target_top_m + std::max(0.0, *ez_estimate_));
    if (std::abs(std::remainder(estimate_.eroll - roll_before, kPi)) > config_.descent_roll_jump_rad)
      estimate_.eroll = roll_before;
  } else {
    out.dead_reckoning = true;
  }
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

std::string PickBehavior::recheck_clearance(const Measurement& m, const cv::Mat& depth, std::optional<double> plane_m,
                                            double now_s) {
  if (rechecked_ || !m.found || !m.top_m || *m.top_m > config_.recheck_range_m) return "";
  rechecked_ = true;
  const std::string problem = clearance(m.centroid_px, m.grasp_angle_deg, depth, *m.top_m, *height_m_,
                                        plane_m.value_or(config_.depth_max_m), 0.0)
                                  .problem;
  if (problem.empty()) return "";
  if (goal_ != PickGoal::kFullPick || retries_ >= config_.max_candidate_retries)
    return "descent would collide: " + problem;
  // Another candidate (an option, off by default): select again without this one.
  ++retries_;
  excluded_px_ = m.centroid_px;
  note_ = "candidate rejected (" + problem + "): selecting another";
  enter(PickPhase::kSelect, now_s);
  return "";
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
