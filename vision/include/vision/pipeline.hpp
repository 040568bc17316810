// One pipeline object: a colour frame and, optionally,
// an aligned depth frame in; everything the HUD and the controllers need out
// (objects with ids, centroids, boxes, grasp angles, the tracked target, the
// distances), with per-stage timings. Plus FrameMailbox, the latest-frame
// mailbox that lets the pipeline work on the newest frame only without ever
// blocking the camera thread.
//
// Stages of process(): colour segmentation (§4.1.2); with depth (and
// use_depth): depth segmentation (§4.1.3), fusion (§4.1.4), plane and HUD
// distances (§4.1.1), then the object tops only depth sees
// (add_depth_only_surfaces: colour lost them, e.g. close up); grasp poses
// (§4.1.5, inside fusion); tracking of the selected target (§4.1.7). Without
// depth the colour patches are the objects.
//
// Errors (std::invalid_argument): an empty colour frame; colour or depth of an
// unsupported type (from segment_color / the depth functions, the message names
// the type); colour and depth of different sizes (the message names both, e.g.
// "pipeline: colour frame 640x480 but depth frame 320x240"); a config failing
// validate() (the message names the key). A 1x1 or featureless frame, or an
// all-hole depth frame, is not an error: no objects, nullopt distances.
// process() is not thread-safe: call it from one worker thread.
#pragma once

#include <chrono>
#include <cstdint>
#include <mutex>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "vision/color_segmentation.hpp"
#include "vision/depth.hpp"
#include "vision/fusion.hpp"
#include "vision/grasp.hpp"
#include "vision/tracking.hpp"

namespace vap::vision {

// How select_target() turns a click into a target (see there).
struct TargetSelectionConfig {
  // A click at most this far (pixels) from a detected object's box selects
  // that object; farther from every box it is a point selection.
  double object_snap_px = 4.0;
  // Point selection: the region grown from the clicked pixel takes the
  // 4-connected pixels whose colour (BGR, 5x5 Gaussian-smoothed) is within
  // this many grey levels of the smoothed clicked pixel in every channel.
  int fill_tolerance = 18;
  // The region is grown inside the square of this half-side centred on the
  // click; a region reaching the side of that square (where the side is inside
  // the frame) leaked into the table or a large surface and is rejected.
  int max_region_radius_px = 120;
  int min_region_px = 30;  // smaller regions (an edge, a speck) are rejected

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct VisionPipelineConfig {
  ColorSegmentationConfig color;
  DepthConfig depth;
  FusionConfig fusion;  // fusion.grasp is used for the grasp poses
  TrackerConfig tracker;
  TargetSelectionConfig selection;
  bool use_depth = true;  // false: a depth frame is ignored (only its size is checked)

  // Frames with more pixels than this are segmented downscaled to about this
  // many pixels (colour INTER_AREA, depth nearest neighbour) and every result
  // is mapped back to frame pixels: the segmentation's pixel parameters
  // (apertures, minimum areas) are tuned at 640x480, and a 1280x720 frame then
  // costs little more than a 640x480 one. Distances and tracking always use
  // the full frame. 0: always full resolution. >= 0.
  long long max_processing_pixels = 640LL * 480;
  // Depth segmentation runs at this fraction of the processing resolution
  // (depth nearest-neighbour downscaled, labels scaled back the same way):
  // fusion only reads its labels per colour patch. vision-eval, 100 scenes per
  // mode: uncluttered figures identical at 0.5, 0.75 and 1; cluttered recall /
  // precision 0.714 / 0.809 at 0.5, 0.755 / 0.809 at 0.75, 0.726 / 0.805 at 1.
  // 0.75 costs about half of full resolution. (0, 1].
  double depth_segmentation_scale = 0.75;
  // Colour and depth segmentation run as two concurrent tasks
  // (cv::parallel_for_, so cv::setNumThreads(1) runs them one after the other).
  bool parallel_stages = true;

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct DetectedObject {
  int id = 0;  // 1-based, this frame's numbering (not stable between frames)
  cv::Point2d centroid_px;
  int area_px = 0;
  cv::Rect bbox;
  cv::RotatedRect min_area_rect;
  double grasp_angle_deg = 0.0;  // [0, 180), see grasp.hpp
  GraspPose grasp;
  std::vector<int> patch_ids;  // colour patches joined into it
  // How high its top stands above the table at its centroid, metres
  // (height_above_plane_m): the HUD labels each box with it; nullopt without
  // depth, without a table plane, or without valid depth there.
  std::optional<double> height_m;
};

// What select_target() chose.
struct TargetSelection {
  // The selected object's id in the last processed frame (VisionResult::objects
  // numbering); 0 for a point selection (the click was on no detected object).
  int object_id = 0;
  cv::Rect box;           // the box the tracker was started on
  cv::Point2d center_px;  // the object's centroid, or the centroid of the grown region
  int area_px = 0;        // the object's area, or the grown region's pixel count
  bool is_point() const { return object_id == 0; }
};

struct TrackedTarget {
  TrackResult track;
  int object_id = 0;  // this frame's object whose box contains the tracked centre; 0 = none
};

struct Distances {
  std::optional<double> plane_m;  // camera to the imaging plane (table)
  std::optional<double> center_m;
  std::optional<double> left_m;
  std::optional<double> right_m;
};

struct StageTimings {  // milliseconds, std::chrono::steady_clock; 0 for a stage that did not run
  double color_ms = 0.0;
  double depth_ms = 0.0;  // depth segmentation
  double fusion_ms = 0.0;
  double distances_ms = 0.0;
  double tracking_ms = 0.0;
  double total_ms = 0.0;
};

struct VisionResult {
  std::vector<DetectedObject> objects;
  std::optional<TrackedTarget> target;  // set once select_target succeeded
  double processing_scale = 1.0;  // segmentation ran at this fraction of the frame size
  Distances distances;
  StageTimings timings;
  bool used_depth = false;
  cv::Mat labels;  // CV_32SC1, 0 = background, k = objects[k - 1]

  // The detected object the tracker follows, or nullptr (no target, a lost
  // one, or a point selection: object_id 0 matches no object).
  const DetectedObject* tracked_object() const;
};

class VisionPipeline {
 public:
  // Throws std::invalid_argument when the config fails validate().
  explicit VisionPipeline(VisionPipelineConfig config = {});

  VisionResult process(const cv::Mat& color, const cv::Mat& depth = {});

  // Starts the tracker on what the operator clicked in the last processed
  // frame; the next process() calls report it in VisionResult::target.
  //  - Object selection: when the click is within selection.object_snap_px of
  //    a detected object's box, the object nearest the click (distance to its
  //    box, 0 inside; ties by centroid distance) is selected and the tracker
  //    starts on its box; object_id is its id.
  //  - Point selection: otherwise (no object detected there, e.g. one that
  //    segmentation missed), a region is grown from the clicked pixel by
  //    colour (see TargetSelectionConfig) and the tracker starts on its
  //    bounding box; object_id is 0.
  // Returns nullopt, and nothing changes (a running target is kept), when
  // nothing was processed yet, the click is outside the frame, or a point
  // selection finds no usable region: the bare table or another large surface
  // (the region reaches the search square's side), or fewer than
  // min_region_px pixels, or no trackable colour.
  std::optional<TargetSelection> select_target(cv::Point click);
  void clear_target();
  bool has_target() const { return tracker_.initialized(); }

  const VisionPipelineConfig& config() const { return config_; }

 private:
  VisionPipelineConfig config_;
  ObjectTracker tracker_;
  ColorSegmentation segmentation_;  // reused from frame to frame (no large allocation per frame)
  cv::Mat small_color_;
  cv::Mat small_depth_;
  cv::Mat last_bgr_;  // copy of the last colour frame (for select_target)
  std::vector<DetectedObject> last_objects_;

  std::optional<TargetSelection> choose_target(cv::Point click) const;
  std::optional<TargetSelection> grow_point_region(cv::Point click) const;
  bool start_tracker(const cv::Rect& box);
};

// Latest-frame mailbox between a camera thread (post) and the pipeline worker
// (take). post() overwrites the waiting frame (counted as dropped if it was
// never taken); take() returns the newest frame once, then nullopt until the
// next post. The mutex is held only to swap Mat headers (no pixel copies, no
// allocation of pixel data), so post() never waits on processing. The Mats are
// shared, not copied: a poster that reuses its buffers must post clones.
class FrameMailbox {
 public:
  struct Frame {
    cv::Mat color;
    cv::Mat depth;
    double stamp = 0.0;          // the poster's time stamp, passed through
    std::uint64_t sequence = 0;  // 1-based count of posts
  };

  void post(cv::Mat color, cv::Mat depth, double stamp);
  std::optional<Frame> take();
  std::uint64_t dropped() const;  // frames overwritten before being taken
  std::uint64_t posted() const;

 private:
  mutable std::mutex mutex_;
  std::optional<Frame> pending_;
  std::uint64_t posted_ = 0;
  std::uint64_t dropped_ = 0;
};

}  // namespace vap::vision
