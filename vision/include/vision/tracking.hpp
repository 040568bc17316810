// Single-target tracking (thesis §4.1.7): keeps one
// chosen object through camera motion.
//
// Two modes, picked by the config:
//  - Colour (default, nothing learned): a hue-saturation histogram of the
//    target (saturation-value for grey and white targets), weighted against its surroundings (bins common in a ring
//    around the box are damped), is back-projected onto each frame and followed with cv::CamShift. The tracked centre
//    is the centroid of the back-projection mass in the final window. Drift
//    check (max_appearance_distance): the colours of an init-sized box at the
//    tracked centre must match the target's (Bhattacharyya distance of the
//    histograms); when they do not, the window slid off (onto a shadow or a
//    neighbour) and the tracker tries to correct itself: a fixed-size mean
//    shift from the last centre, then the strongest nearby back-projection
//    blob, each only if it passes the check. Loss rule: for lost_frames frames
//    in a row, the back-projection mass in the window falls below
//    lost_mass_ratio of the mass at init, or the drift check fails and cannot
//    be corrected. While lost, every update searches the whole frame for the
//    blob of (5x5-smoothed) back-projection with the most mass, and
//    re-acquires it when that mass reaches reacquire_mass_ratio of the mass at
//    init and it passes the drift check.
//  - Haar cascade (thesis §4.1.7), when cascade_path is set: each frame is run
//    through cv::CascadeClassifier and the detection nearest the last position
//    (within cascade_max_jump_px, 0 = any distance) is associated. No
//    detection for lost_frames frames in a row means lost; while lost the
//    detection nearest the last position is taken at any distance. While
//    tracking only a window around the last box is searched.
//
// Frames: colour mode takes CV_8UC3 (BGR); cascade mode CV_8UC3 or CV_8UC1.
// Errors (std::invalid_argument unless noted):
//  - an empty frame, or a frame of another type: the message names the type,
//    e.g. "tracking: unsupported frame type CV_16UC1";
//  - init with a box that does not cover at least 2x2 pixels of the frame;
//  - a config failing validate() (the message names the key);
//  - a cascade file that is missing or unreadable (the message names the path);
//  - update() before init(): std::logic_error.
// A frame of a different size than the previous one is not an error: the
// window is clipped to it.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/objdetect.hpp>
#include <string>

namespace vap::vision {

struct TrackerConfig {
  // --- Colour mode ---
  int hue_bins = 30;         // over OpenCV's hue range [0, 180)
  int saturation_bins = 32;  // over [0, 256)
  int value_bins = 32;       // over [0, 256), unsaturated targets only
  // Pixels less saturated or darker than this carry no hue and are ignored.
  // When less than half of the central half of the box passes, the target is
  // unsaturated (grey, white): the saturation limit is dropped and a
  // saturation x value histogram replaces hue x saturation.
  int min_saturation = 40;
  int min_value = 30;
  // Ring around the init box (box scaled by this, minus the box) whose colours
  // are damped in the target histogram: weight = n_box / (n_box + n_ring).
  double surround_scale = 2.0;
  int camshift_max_iterations = 10;
  double camshift_epsilon_px = 0.5;
  // The window may not grow beyond this times the init box area (CamShift
  // otherwise spreads onto neighbours of similar colour).
  double max_area_growth = 3.0;
  double lost_mass_ratio = 0.3;
  int lost_frames = 3;
  double reacquire_mass_ratio = 0.5;
  int reacquire_threshold = 64;  // back-projection level (0-255) of re-acquisition blobs
  // Drift check: the Bhattacharyya distance (0 = same, 1 = disjoint) between
  // the target's colour histogram at init and that of an init-sized box
  // centred on the tracked centre. Above this, the window slid off the target:
  // the tracker jumps to the strongest back-projection blob that passes the
  // check and touches the window scaled by surround_scale, or else counts the
  // frame as a miss (see lost_frames). Re-acquired blobs must pass it too.
  // On-target distances on the rendered sequences stay below about 0.12
  // (uncluttered) and 0.23 (cluttered); a window half off its target reaches
  // 0.35-0.6. Lower values catch drift earlier but give up more often in
  // clutter. 1 disables the check.
  double max_appearance_distance = 0.35;

  // --- Cascade mode (empty path = colour mode) ---
  std::string cascade_path;
  double cascade_scale_factor = 1.1;
  int cascade_min_neighbors = 3;
  int cascade_min_size_px = 24;
  double cascade_max_jump_px = 80.0;  // 0 = associate at any distance
  // While tracking, detect only in the last box scaled by this (0 = always the
  // whole frame); while lost, the whole frame is searched.
  double cascade_search_scale = 3.0;

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

enum class TrackerMode { kColor, kCascade };

struct TrackResult {
  cv::Rect box;             // tracked box; the last known box while lost
  cv::Point2d center;       // tracked centre, pixels
  double confidence = 0.0;  // colour: window mass / init mass, clamped to [0, 1]; cascade: 1 on a detection
  bool lost = false;
  int frames_since_seen = 0;  // consecutive frames that failed the loss rule
  // Colour mode: the drift check's distance (see max_appearance_distance) of
  // the last box checked this update; 0 when nothing was checked.
  double appearance_distance = 0.0;
};

class ObjectTracker {
 public:
  // Loads the cascade in cascade mode. Throws as documented above.
  explicit ObjectTracker(TrackerConfig config = {});

  // Starts tracking the object in `box` of `frame` (clipped to the frame).
  void init(const cv::Mat& frame, const cv::Rect& box);
  TrackResult update(const cv::Mat& frame);

  bool initialized() const { return initialized_; }
  TrackerMode mode() const { return mode_; }
  const TrackerConfig& config() const { return config_; }
  // Forgets the target; update() is an error again until the next init().
  void reset();

 private:
  TrackResult update_color(const cv::Mat& frame);
  TrackResult update_cascade(const cv::Mat& frame);
  cv::Mat back_project(const cv::Mat& frame, cv::Mat* hsv = nullptr, cv::Mat* mask = nullptr) const;
  double appearance_distance(const cv::Mat& hsv, const cv::Mat& mask, const cv::Point2d& center) const;
  TrackResult make_result(double confidence) const;

  TrackerConfig config_;
  TrackerMode mode_ = TrackerMode::kColor;
  cv::CascadeClassifier cascade_;
  bool initialized_ = false;
  bool lost_ = false;
  bool use_saturation_mask_ = true;
  int misses_ = 0;
  cv::Mat hist_;            // CV_32F hue x saturation (or saturation x value), scaled to [0, 255]
  cv::Mat model_hist_;      // the init box's own histogram (unweighted), for the drift check
  double init_mass_ = 0.0;  // back-projection sum in the init box
  double init_area_ = 0.0;
  cv::Size init_size_;
  double last_distance_ = 0.0;
  cv::Rect window_;
  cv::Point2d center_;
};

}  // namespace vap::vision
