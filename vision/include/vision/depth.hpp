// Depth processing of thesis §4.1.1 and §4.1.3: conversion to metres with
// holes, depth segmentation (alg. 4.5), the distance to the imaging plane from
// the depth histogram, and the HUD distances (centre, left, right).
//
// Input depth: CV_16UC1 in millimetres or CV_32FC1 in metres. A pixel is a
// hole, never a value, when it is 0, NaN, +-inf, negative, or outside
// [min_range_m, max_range_m] (after conversion to metres).
//
// Errors: every function taking a depth Mat throws std::invalid_argument when
// the Mat is empty or its type is neither CV_16UC1 nor CV_32FC1 (the message
// names the type, e.g. "depth: unsupported type CV_8UC3"), and when the config
// fails validate() (the message names the key). Inputs with no valid pixel
// (all holes, 1x1 hole) are not errors: they give empty results (nullopt, no
// regions).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>

namespace vap::vision {

struct DepthConfig {
  // Valid range in metres, inclusive; anything outside is a hole.
  double min_range_m = 0.1;
  double max_range_m = 10.0;

  // --- Plane distance (§4.1.1) ---
  double plane_bin_m = 0.005;  // histogram bin width (thesis: 0.5 cm)
  // A histogram peak counts only if the pixels within +-plane_peak_window_bins
  // of it hold at least this fraction of the valid pixels (rejects noise
  // pixels, flying pixels and the tops of small objects).
  double plane_min_peak_fraction = 0.1;
  // A peak is a candidate for the support surface only if its window also
  // holds at least this fraction of the frame-outline samples (the outermost
  // valid pixel at each end of every sampled row and column), or if it is the
  // most massive peak: the table surrounds the objects and runs out of the
  // view, an object top is an island inside it. In [0, 1]; 0 turns the test
  // off (the nearest peak with enough mass, whatever it is).
  double plane_min_border_fraction = 0.2;
  int plane_peak_window_bins = 2;
  // Of two candidates at most this far apart the farther is the support (the
  // nearer is an object top standing on it): more than an object stack
  // (bin-picking objects up to 7 cm, stacks up to 12 cm), less than a table's
  // height above the floor. 0: always the nearest candidate. >= 0.
  double plane_max_object_height_m = 0.15;
  int plane_stride = 2;  // sample every n-th pixel in x and y

  // --- HUD distances ---
  // Centre: a centred window of this fraction of the frame width and height.
  double hud_center_fraction = 0.2;
  // Left / right: the leftmost / rightmost fraction of the width, full height.
  double hud_side_fraction = 1.0 / 3.0;
  int hud_stride = 4;  // sample every n-th pixel in x and y
  // At most about this many samples per region: on large frames the stride
  // grows so the cost stays bounded whatever the resolution.
  int hud_max_samples = 4096;
  // A region gets a value only if at least this fraction of its sampled
  // pixels (and at least one) is valid.
  double hud_min_valid_fraction = 0.1;

  // --- Object heights (the HUD's label on each object box) ---
  // The top of an object is the median depth in a square of this half-width
  // around its centroid (a 7x7 window: robust to the flying pixels at its
  // edges, small against a 640x480 object of 30-70 px).
  int object_height_window_px = 3;

  // --- Depth segmentation (alg. 4.5) ---
  int segmentation_blur_ksize = 5;  // box blur aperture of the unsharp mask, odd >= 3

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

// Human-readable OpenCV type name, e.g. "CV_16UC1".
std::string mat_type_name(int type);

// Depth in metres as CV_32FC1, holes as NaN.
cv::Mat depth_to_meters(const cv::Mat& depth, const DepthConfig& config = {});

// Valid-pixel mask, CV_8UC1 (255 valid, 0 hole).
cv::Mat valid_depth_mask(const cv::Mat& depth, const DepthConfig& config = {});

// Distance from the camera to the imaging plane (the table / bin floor the
// objects rest on), thesis §4.1.1: histogram of valid depths with plane_bin_m
// bins; a peak is a local maximum of the histogram smoothed over
// +-plane_peak_window_bins holding at least plane_min_peak_fraction of the
// valid pixels; a candidate is a peak that also holds at least
// plane_min_border_fraction of the frame-outline samples, or the most massive
// peak; the result is the candidate nearest the camera (smallest depth), so
// the floor seen beyond the table's edge is never chosen over the table, and
// an object top inside the view, however large, is not taken for the table;
// but of candidates at most plane_max_object_height_m apart the farther one
// is taken (close up, a large top cut by the frame stands on the table behind
// it). The value is the mean depth of the pixels within the candidate's window.
// nullopt when no peak qualifies (no valid pixel, or no depth holding enough
// of them). Holes never count.
// Known limits: an object top that fills the view so far that the table
// around it holds no peak is taken as the plane; a table that reaches no border and holds fewer pixels than the floor
// around it is passed over for the floor; a strongly tilted support surface
// spreads over many bins and may form no peak.
std::optional<double> plane_distance_m(const cv::Mat& depth, const DepthConfig& config = {});

struct HudDistances {
  // Median of the valid depths, metres (§4.1.1 says "average"; the median is
  // robust to flying pixels at object edges).
  std::optional<double> center_m;
  std::optional<double> left_m;
  std::optional<double> right_m;
};
HudDistances hud_distances(const cv::Mat& depth, const DepthConfig& config = {});

// How high the surface at `px` stands above a support plane `plane_m` from
// the camera (plane_distance_m): plane_m minus the median valid depth in the
// window of object_height_window_px around it. nullopt when under a third of
// that window holds valid depth. Negative below the plane.
std::optional<double> height_above_plane_m(const cv::Mat& depth, cv::Point2d px, double plane_m,
                                           const DepthConfig& config = {});

struct DepthSegmentation {
  cv::Mat labels;  // CV_32SC1, 0 = boundary or hole, 1..region_count
  int region_count = 0;
  cv::Mat edges;               // CV_8UC1, 255 on the Canny boundaries
  double low_threshold = 0.0;  // Canny thresholds used, in units of D_unsharp (m^2)
  double high_threshold = 0.0;
};
// Thesis alg. 4.5: unsharp mask of the depth, Canny with thresholds at the
// quarter points of the unsharp range, regions = 4-connected non-boundary
// valid pixels. Reuses per-thread scratch buffers (thread-safe; the returned
// Mats are fresh).
DepthSegmentation segment_depth(const cv::Mat& depth, const DepthConfig& config = {});

}  // namespace vap::vision
