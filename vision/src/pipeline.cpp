// The pipeline object and the latest-frame mailbox; see pipeline.hpp.
#include "vision/pipeline.hpp"

#include <algorithm>
#include <exception>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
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

// Maps an object found on a frame resized to `from` back to the pixels of the
// frame of size `to` (pixel centres: x_to = (x_from + 0.5) * k - 0.5).
void to_frame_pixels(DetectedObject& o, const cv::Size& from, const cv::Size& to) {
  const double kx = static_cast<double>(to.width) / from.width;
  const double ky = static_cast<double>(to.height) / from.height;
  const auto point = [&](double x, double y) { return cv::Point2d((x + 0.5) * kx - 0.5, (y + 0.5) * ky - 0.5); };
  const auto point_f = [&](const cv::Point2f& p) { return cv::Point2f(point(p.x, p.y)); };
  o.centroid_px = point(o.centroid_px.x, o.centroid_px.y);
  o.area_px = static_cast<int>(std::lround(o.area_px * kx * ky));
  const int x0 = static_cast<int>(std::floor(o.bbox.x * kx));
  const int y0 = static_cast<int>(std::floor(o.bbox.y * ky));
  const int x1 = std::min(to.width, static_cast<int>(std::ceil((o.bbox.x + o.bbox.width) * kx)));
  const int y1 = std::min(to.height, static_cast<int>(std::ceil((o.bbox.y + o.bbox.height) * ky)));
  o.bbox = cv::Rect(x0, y0, x1 - x0, y1 - y0);
  // The processing scale keeps the aspect ratio (to within rounding), so
  // angles are unchanged and lengths scale by one factor.
  const double k = std::sqrt(kx * ky);
  o.min_area_rect = cv::RotatedRect(point_f(o.min_area_rect.center),
                                    cv::Size2f(static_cast<float>(o.min_area_rect.size.width * k),
                                               static_cast<float>(o.min_area_rect.size.height * k)),
                                    o.min_area_rect.angle);
  o.grasp.center = point_f(o.grasp.center);
  for (cv::Point2f& c : o.grasp.corners) c = point_f(c);
  o.grasp.long_side_px *= k;
  o.grasp.short_side_px *= k;
}

}  // namespace

void TargetSelectionConfig::validate() const {
  auto require = [](bool ok, const char* key, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("TargetSelectionConfig.") + key + ": " + what);
  };
  require(object_snap_px >= 0.0 && std::isfinite(object_snap_px), "object_snap_px", "must be finite and >= 0");
  require(fill_tolerance >= 0 && fill_tolerance <= 255, "fill_tolerance", "must be in [0, 255]");
  require(max_region_radius_px >= 2, "max_region_radius_px", "must be >= 2");
  require(min_region_px >= 4, "min_region_px", "must be >= 4");
}

void VisionPipelineConfig::validate() const {
  color.validate();
  depth.validate();
  fusion.validate();
  tracker.validate();
  selection.validate();
  if (max_processing_pixels < 0) {
    throw std::invalid_argument("VisionPipelineConfig.max_processing_pixels: must be >= 0");
  }
  if (!(depth_segmentation_scale > 0.0 && depth_segmentation_scale <= 1.0)) {
    throw std::invalid_argument("VisionPipelineConfig.depth_segmentation_scale: must be in (0, 1]");
  }
}

VisionPipeline::VisionPipeline(VisionPipelineConfig config)
    : config_((config.validate(), std::move(config))), tracker_(config_.tracker) {}

const DetectedObject* VisionResult::tracked_object() const {
  if (!target || target->track.lost) return nullptr;
  for (const DetectedObject& o : objects) {
    if (o.id == target->object_id) return &o;
  }
  return nullptr;
}

VisionResult VisionPipeline::process(const cv::Mat& color, const cv::Mat& depth) {
  const Clock::time_point start = Clock::now();
  if (color.empty()) throw std::invalid_argument("pipeline: empty colour frame");
  if (!depth.empty() && depth.size() != color.size()) {
    throw std::invalid_argument("pipeline: colour frame " + size_text(color) + " but depth frame " + size_text(depth));
  }
  const cv::Mat bgr = to_bgr(color, config_.color);  // validates the type and size
  VisionResult result;
  const bool use_depth = config_.use_depth && !depth.empty();
  result.used_depth = use_depth;

  // Processing resolution: large frames are segmented downscaled, results are
  // mapped back to frame pixels below.
  const double pixels = static_cast<double>(color.total());
  const double scale = config_.max_processing_pixels > 0 && pixels > static_cast<double>(config_.max_processing_pixels)
                           ? std::sqrt(static_cast<double>(config_.max_processing_pixels) / pixels)
                           : 1.0;
  result.processing_scale = scale;
  const cv::Size processing(std::max(1, static_cast<int>(std::lround(color.cols * scale))),
                            std::max(1, static_cast<int>(std::lround(color.rows * scale))));
  const cv::Mat* color_in = &bgr;
  if (processing != bgr.size()) {
    cv::resize(bgr, small_color_, processing, 0.0, 0.0, cv::INTER_AREA);
    color_in = &small_color_;
  }

  // Colour and depth segmentation are independent: two tasks (concurrent
  // unless cv::setNumThreads(1)). Exceptions are carried out of the workers.
  std::exception_ptr failure[2];
  cv::Mat depth_labels;
  const auto run = [&](int task) {
    try {
      const Clock::time_point t = Clock::now();
      if (task == 0) {
        segment_color(*color_in, config_.color, segmentation_);
        result.timings.color_ms = ms_since(t);
        return;
      }
      const cv::Size depth_size(std::max(1, static_cast<int>(std::lround(processing.width * config_.depth_segmentation_scale))),
                                std::max(1, static_cast<int>(std::lround(processing.height * config_.depth_segmentation_scale))));
      const cv::Mat* depth_in = &depth;
      if (depth_size != depth.size()) {
        cv::resize(depth, small_depth_, depth_size, 0.0, 0.0, cv::INTER_NEAREST);  // holes stay holes
        depth_in = &small_depth_;
      }
      depth_labels = segment_depth(*depth_in, config_.depth).labels;  // validates the type
      if (depth_labels.size() != processing) {
        cv::resize(depth_labels, depth_labels, processing, 0.0, 0.0, cv::INTER_NEAREST);
      }
      result.timings.depth_ms = ms_since(t);
      const Clock::time_point td = Clock::now();
      result.distances.plane_m = plane_distance_m(depth, config_.depth);
      const HudDistances hud = hud_distances(depth, config_.depth);
      result.distances.center_m = hud.center_m;
      result.distances.left_m = hud.left_m;
      result.distances.right_m = hud.right_m;
      result.timings.distances_ms = ms_since(td);
    } catch (...) {
      failure[task] = std::current_exception();
    }
  };
  const int tasks = use_depth ? 2 : 1;
  if (config_.parallel_stages && tasks == 2) {
    cv::parallel_for_(cv::Range(0, tasks), [&](const cv::Range& range) {
      for (int task = range.start; task < range.end; ++task) run(task);
    }, tasks);
  } else {
    for (int task = 0; task < tasks; ++task) run(task);
  }
  for (const std::exception_ptr& e : failure) {
    if (e) std::rethrow_exception(e);
  }

  Clock::time_point t = Clock::now();
  Fusion fusion = fuse(segmentation_, depth_labels, config_.fusion);
  if (use_depth && result.distances.plane_m && config_.fusion.depth_only_surfaces) {
    cv::Mat metres = depth_to_meters(depth, config_.depth);
    if (metres.size() != processing) cv::resize(metres, metres, processing, 0.0, 0.0, cv::INTER_NEAREST);
    add_depth_only_surfaces(fusion, metres, *result.distances.plane_m, config_.fusion);
  }
  result.timings.fusion_ms = ms_since(t);
  if (processing != bgr.size()) {
    cv::resize(fusion.labels, result.labels, bgr.size(), 0.0, 0.0, cv::INTER_NEAREST);
  } else {
    result.labels = std::move(fusion.labels);
  }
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
    if (scale != 1.0) to_frame_pixels(o, processing, bgr.size());
    if (use_depth && result.distances.plane_m)
      o.height_m = height_above_plane_m(depth, o.centroid_px, *result.distances.plane_m, config_.depth);
    result.objects.push_back(std::move(o));
  }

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

std::optional<TargetSelection> VisionPipeline::choose_target(cv::Point click) const {
  if (last_bgr_.empty()) return std::nullopt;
  const cv::Rect frame_rect(0, 0, last_bgr_.cols, last_bgr_.rows);
  if (!frame_rect.contains(click)) return std::nullopt;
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
  if (best != nullptr && best_box <= config_.selection.object_snap_px) {
    TargetSelection s;
    s.object_id = best->id;
    s.box = best->bbox & frame_rect;
    s.center_px = best->centroid_px;
    s.area_px = best->area_px;
    if (s.box.width < 2 || s.box.height < 2) return std::nullopt;
    return s;
  }
  return grow_point_region(click);
}

// Point selection: a colour region grown from the clicked pixel inside a
// bounded square; rejected when it leaks to the square's side or is a speck.
std::optional<TargetSelection> VisionPipeline::grow_point_region(cv::Point click) const {
  const TargetSelectionConfig& c = config_.selection;
  const cv::Rect frame_rect(0, 0, last_bgr_.cols, last_bgr_.rows);
  const int r = c.max_region_radius_px;
  const cv::Rect search = cv::Rect(click.x - r, click.y - r, 2 * r + 1, 2 * r + 1) & frame_rect;
  // Smooth with a margin so that the pixels at the search side are smoothed
  // like the others (sensor noise would otherwise stop or leak the fill).
  constexpr int kMargin = 2;
  const cv::Rect padded =
      cv::Rect(search.x - kMargin, search.y - kMargin, search.width + 2 * kMargin, search.height + 2 * kMargin) &
      frame_rect;
  cv::Mat smooth;
  cv::GaussianBlur(last_bgr_(padded), smooth, cv::Size(5, 5), 0.0, 0.0, cv::BORDER_REPLICATE);
  smooth = smooth(cv::Rect(search.tl() - padded.tl(), search.size())).clone();
  cv::Mat mask = cv::Mat::zeros(search.height + 2, search.width + 2, CV_8UC1);
  cv::Rect filled;
  const cv::Scalar tol = cv::Scalar::all(c.fill_tolerance);
  const int area = cv::floodFill(smooth, mask, click - search.tl(), cv::Scalar(), &filled, tol, tol,
                                 4 | cv::FLOODFILL_FIXED_RANGE | cv::FLOODFILL_MASK_ONLY | (255 << 8));
  if (area < c.min_region_px) return std::nullopt;
  // Leaked: the region reaches a side of the search square that is not the
  // frame's edge (an object cut by the frame edge is fine).
  const bool leaked = (filled.x == 0 && search.x > 0) || (filled.y == 0 && search.y > 0) ||
                      (filled.x + filled.width == search.width && search.x + search.width < frame_rect.width) ||
                      (filled.y + filled.height == search.height && search.y + search.height < frame_rect.height);
  if (leaked) return std::nullopt;
  const cv::Mat region = mask(cv::Rect(1, 1, search.width, search.height));
  const cv::Moments m = cv::moments(region, true);
  TargetSelection s;
  s.object_id = 0;
  s.box = filled + search.tl();
  s.area_px = area;
  s.center_px = m.m00 > 0.0 ? cv::Point2d(m.m10 / m.m00 + search.x, m.m01 / m.m00 + search.y) : cv::Point2d(click);
  if (s.box.width < 2 || s.box.height < 2) return std::nullopt;
  return s;
}

// Starts the tracker on `box`; on failure (no trackable colour) the running
// target, if any, is kept.
bool VisionPipeline::start_tracker(const cv::Rect& box) {
  ObjectTracker candidate = tracker_;
  try {
    candidate.init(last_bgr_, box);
  } catch (const std::invalid_argument&) {
    return false;
  }
  tracker_ = std::move(candidate);
  return true;
}

std::optional<TargetSelection> VisionPipeline::select_target(cv::Point click) {
  std::optional<TargetSelection> s = choose_target(click);
  if (!s || !start_tracker(s->box)) return std::nullopt;
  return s;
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
