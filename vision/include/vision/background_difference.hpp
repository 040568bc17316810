// Background-difference blob detection (the VAP system
// of thesis §2.5.2: "a background filtering method ... with segmentation based
// on ... blob-detection"; the centre of mass is the tracking estimate).
//
// The background is a reference frame (set_background) or a running average
// (accumulate, cv::accumulateWeighted with learning_rate). A pixel is
// foreground when its largest per-channel absolute difference to the
// background exceeds `threshold`, unless it is a shadow: all channels darker
// than the background by one common factor in [shadow_min_ratio,
// shadow_max_ratio] (spread at most shadow_max_spread). The mask is opened and
// closed with a morph_kernel_px ellipse, and its connected components of at
// least min_area_px pixels are the blobs, largest first.
//
// Frames: CV_8UC3 (BGR) or CV_8UC1; later frames must match the background's
// type and size. Errors (std::invalid_argument): an empty frame, another type
// (the message names the type, e.g. "background: unsupported frame type
// CV_16UC1"), a frame not matching the background (the message names both
// sizes or types), detect() before any background (std::logic_error), a config
// failing validate() (the message names the key).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace vap::vision {

struct BackgroundConfig {
  int threshold = 30;       // grey levels
  int morph_kernel_px = 5;  // 0 or 1 = no morphology; otherwise odd
  int min_area_px = 100;
  double learning_rate = 0.05;  // accumulate(): weight of the new frame, (0, 1]
  bool suppress_shadows = true;
  double shadow_min_ratio = 0.5;
  double shadow_max_ratio = 0.95;
  double shadow_max_spread = 0.08;  // largest minus smallest channel ratio
  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct Blob {
  cv::Rect bbox;
  cv::Point2d centroid;  // centre of mass of the blob's pixels
  int area_px = 0;
};

class BackgroundModel {
 public:
  explicit BackgroundModel(BackgroundConfig config = {});

  // Replaces the model with this frame.
  void set_background(const cv::Mat& frame);
  // Running average; the first frame (or one of another size/type) starts it.
  void accumulate(const cv::Mat& frame);
  bool has_background() const { return !background_.empty(); }
  // The model, CV_32FC3 or CV_32FC1.
  const cv::Mat& background() const { return background_; }

  // CV_8UC1 foreground mask (255 = foreground) after shadow removal and morphology.
  cv::Mat foreground_mask(const cv::Mat& frame) const;
  std::vector<Blob> detect(const cv::Mat& frame) const;

  const BackgroundConfig& config() const { return config_; }

 private:
  void check_matches(const cv::Mat& frame) const;

  BackgroundConfig config_;
  cv::Mat background_;
  int frame_type_ = -1;
};

}  // namespace vap::vision
