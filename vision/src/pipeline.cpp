// The pipeline object and the latest-frame mailbox; see pipeline.hpp.
#include "vision/pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace vap::vision {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string size_text(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

double box_distance(const cv::Rect& box, cv::Point p) {
  const double dx = std::max({box.x - p.x, 0, p.x - (box.x + box.width - 1)});
  const double dy = std::max({box.y - p.y, 0, p.y - (box.y + box.height - 1)});
  return std::hypot(dx, dy);
}

}  // namespace

void VisionPipelineConfig::validate() const {
  color.validate();
  depth.validate();
  fusion.validate();
  tracker.validate();
}

VisionPipeline::VisionPipeline(VisionPipelineConfig config)
    : config_((config.validate(), std::move(config))), tracker_(config_.tracker) {}

VisionResult VisionPipeline::process(const cv::Mat& color, const cv::Mat& depth) {
  const Clock::time_point start = Clock::now();
  if (color.empty()) throw std::invalid_argument("pipeline: empty colour frame");
  if (!depth.empty() && depth.size() != color.size()) {
    throw std::invalid_argument("pipeline: colour frame " + size_text(color) + " but depth frame " + size_text(depth));
  }
  VisionResult result;
  const bool use_depth = config_.use_depth && !depth.empty();
  result.used_depth = use_depth;

  Clock::time_point t = Clock::now();
  const ColorSegmentation segmentation = segment_color(color, config_.color);  // validates the type
  result.timings.color_ms = ms_since(t);

  cv::Mat depth_labels;
  if (use_depth) {
    t = Clock::now();
    depth_labels = segment_depth(depth, config_.depth).labels;  // validates the type
    result.timings.depth_ms = ms_since(t);
    t = Clock::now();
    result.distances.plane_m = plane_distance_m(depth, config_.depth);
    const HudDistances hud = hud_distances(depth, config_.depth);
    result.distances.center_m = hud.center_m;
    result.distances.left_m = hud.left_m;
    result.distances.right_m = hud.right_m;
    result.timings.distances_ms = ms_since(t);
  }

  t = Clock::now();
  Fusion fusion = fuse(segmentation, depth_labels, config_.fusion);
  result.timings.fusion_ms = ms_since(t);
  result.labels = std::move(fusion.labels);
  result.objects.reserve(fusion.surfaces.size());
  for (FusedSurface& s : fusion.surfaces) {
    DetectedObject o;
    o.id = s.id;
    o.centroid_px = s.centroid_px;
    o.area_px = s.area_px;
    o.bbox = s.bbox;
    o.min_area_rect = s.min_area_rect;
    o.grasp_angle_deg = s.grasp.angle_deg;
    o.grasp = s.grasp;
    o.patch_ids = std::move(s.patch_ids);
    result.objects.push_back(std::move(o));
  }

  const cv::Mat bgr = to_bgr(color, config_.color);
  if (tracker_.initialized()) {
    t = Clock::now();
    TrackedTarget target;
    target.track = tracker_.update(bgr);
    double best = std::numeric_limits<double>::infinity();
    const cv::Point c(cvRound(target.track.center.x), cvRound(target.track.center.y));
    for (const DetectedObject& o : result.objects) {
      const double d = box_distance(o.bbox, c);
      if (d < best && d <= 0.0) {
        best = d;
        target.object_id = o.id;
      }
    }
    result.target = target;
    result.timings.tracking_ms = ms_since(t);
  }
  bgr.copyTo(last_bgr_);
  last_objects_ = result.objects;
  result.timings.total_ms = ms_since(start);
  return result;
}

std::optional<int> VisionPipeline::select_target(cv::Point click) {
  if (last_objects_.empty() || last_bgr_.empty()) return std::nullopt;
  const DetectedObject* best = nullptr;
  double best_box = 0.0, best_centroid = 0.0;
  for (const DetectedObject& o : last_objects_) {
    const double d_box = box_distance(o.bbox, click);
    const double d_centroid = cv::norm(o.centroid_px - cv::Point2d(click));
    if (best == nullptr || d_box < best_box || (d_box == best_box && d_centroid < best_centroid)) {
      best = &o;
      best_box = d_box;
      best_centroid = d_centroid;
    }
  }
  const cv::Rect box = best->bbox & cv::Rect(0, 0, last_bgr_.cols, last_bgr_.rows);
  if (box.width < 2 || box.height < 2) return std::nullopt;
  tracker_.init(last_bgr_, box);
  return best->id;
}

void VisionPipeline::clear_target() { tracker_.reset(); }

void FrameMailbox::post(cv::Mat color, cv::Mat depth, double stamp) {
  Frame frame{std::move(color), std::move(depth), stamp, 0};
  std::optional<Frame> old;  // released outside the lock
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    frame.sequence = ++posted_;
    if (pending_) ++dropped_;
    old = std::exchange(pending_, std::move(frame));
  }
}

std::optional<FrameMailbox::Frame> FrameMailbox::take() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return std::exchange(pending_, std::nullopt);
}

std::uint64_t FrameMailbox::dropped() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return dropped_;
}

std::uint64_t FrameMailbox::posted() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return posted_;
}

}  // namespace vap::vision
