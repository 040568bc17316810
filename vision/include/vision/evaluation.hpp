// Accuracy evaluation against the synthetic tabletop's ground truth: matching
// of detections to truth objects, and the seeded evaluation run printed by
// `vision-eval`.
//
// Matching (DetectionEval::add): IoU of each detection's pixels in the
// predicted label image with each truth object's pixels in the frame's label
// mask; a detection matches a truth object at IoU >= 0.5. Recall counts the
// non-distractor truth objects with visible pixels that some detection matches;
// precision counts the detections that match a truth object (distractors
// included: finding a distractor is not a false detection). Each truth object
// is matched at most once: a second detection matching an already matched
// object (a duplicate) is a false positive and adds no error samples. Centroid
// errors are pixel distances to the truth's visible centroid; grasp-angle
// errors are taken modulo 180 degrees (179 vs 1 is 2 degrees).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {

// Difference of two line directions in degrees, modulo 180: in [0, 90].
double angle_error_deg(double a_deg, double b_deg);

// Median (mean of the two middle values for an even count); NaN when empty.
double median(std::vector<double> values);

struct Detection {
  int label = 0;  // value of the detection's pixels in the predicted label image
  cv::Point2d centroid_px;
  double grasp_angle_deg = 0.0;
};

struct DetectionEval {
  int objects = 0;        // non-distractor truth objects with visible pixels
  int found_objects = 0;  // of those, matched by some detection
  int detections = 0;
  int true_positives = 0;  // detections matching a truth object (distractors included)
  std::vector<double> centroid_errors_px;
  std::vector<double> angle_errors_deg;

  double recall() const { return objects == 0 ? 0.0 : found_objects / static_cast<double>(objects); }
  double precision() const { return detections == 0 ? 0.0 : true_positives / static_cast<double>(detections); }
  double median_centroid_error() const { return median(centroid_errors_px); }  // NaN without matches
  double median_angle_error() const { return median(angle_errors_deg); }
  // Share of matched detections whose grasp angle is more than `deg` off
  // (the tail the median hides: the simulated grasp fails beyond 10 deg).
  double angle_error_share_above(double deg) const;

  // Accumulates one frame. labels: CV_32SC1 of the frame's size, 0 =
  // background. Throws std::invalid_argument for another type or size.
  void add(const cv::Mat& labels, const std::vector<Detection>& found, const TabletopFrame& frame);
};

// Errors of one distance reading over many frames, metres.
struct ErrorStats {
  int samples = 0;
  int missing = 0;  // frames where the reading (or its truth) was nullopt
  std::vector<double> errors_m;
  std::string worst_frame;  // name of the frame with the largest error, e.g. "cluttered seed 25"
  double median_m() const { return median(errors_m); }
  double max_m() const;  // NaN when empty
  void add(const std::optional<double>& value, const std::optional<double>& truth, const std::string& frame_name = {});
};

struct DistanceFigures {
  ErrorStats plane, center, left, right;
  // Largest median / max over the four readings, NaN when nothing was measured.
  double worst_max_m() const;
  bool complete() const;  // no missing readings and at least one sample each
};

struct TrackingFigures {
  int sequences = 0;
  int frames = 0;       // tracked frames (frame 0, the selection, not counted)
  int kept_frames = 0;  // not lost and the tracked centre inside the target's visible box
  int lost_frames = 0;  // reported lost (or no target) by the pipeline
  // Sequences where select_target found nothing or picked another object or
  // region (its centre outside the target's visible box); their frames count
  // as not kept.
  int failed_selections = 0;
  std::vector<double> center_errors_px;  // frames not reported lost
  double kept_fraction() const { return frames == 0 ? 0.0 : kept_frames / static_cast<double>(frames); }
  double median_center_error() const { return median(center_errors_px); }
};

// The vision accuracy thresholds: `vision-eval` exits 1 when any is missed;
// its --help says which scenes each one applies to.
struct EvaluationThresholds {
  double min_recall = 0.95;
  double min_precision = 0.9;
  double max_centroid_error_px = 3.0;
  double max_angle_error_deg = 5.0;
  double max_noise_free_distance_error_m = 0.01;
  double max_noisy_distance_error_m = 0.02;
  double min_kept_fraction = 0.95;
  double max_track_center_error_px = 5.0;
};

struct EvaluationOptions {
  int scenes = 100;             // per mode
  std::uint64_t seed = 1;       // scenes use seed, seed + 1, ...; sequences seed + 100000 + i
  int tracking_sequences = 20;  // uncluttered
  int tracking_frames = 60;     // per sequence, after the selection frame
  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct EvaluationCheck {
  std::string name;  // e.g. "uncluttered.recall"
  double value = 0.0;
  double threshold = 0.0;
  bool at_least = true;  // value >= threshold (else value <= threshold)
  bool pass = false;
};

struct EvaluationReport {
  EvaluationOptions options;
  EvaluationThresholds thresholds;
  DetectionEval uncluttered, cluttered;  // default noise, fused pipeline
  DistanceFigures noise_free, noisy;     // both modes' scenes
  TrackingFigures tracking;
  double run_time_s = 0.0;

  std::vector<EvaluationCheck> checks() const;  // the thresholded figures
  bool passed() const;                          // every check passes
};

// Renders options.scenes seeded scenes of each mode (each noise-free and with
// the default noise) and the tracking sequences, runs VisionPipeline on them
// and collects the figures. Deterministic for the options (except the time).
//  - Detection: the pipeline on the default-noise frames.
//  - Distances: plane truth = the frame's table_distance_m; HUD truth = median
//    of every valid pixel of the noise-free depth in the DepthConfig region.
//    Noise-free figures call plane_distance_m / hud_distances on the noise-free
//    depth; noisy figures are the pipeline's readings on the noisy frame.
//  - Tracking: per sequence a fresh pipeline; frame 0 is processed and the
//    truth object nearest the image centre is clicked at its centroid
//    (select_target); frames 1..tracking_frames follow a 60-frame back-and-forth
//    camera motion (up to ~4 mm per frame in x and y, roll within +-0.15 rad).
EvaluationReport run_evaluation(const EvaluationOptions& options = {});

// The accuracy table as text (thresholds and PASS/FAIL next to the figures).
std::string format_report_text(const EvaluationReport& report);
// The same as one JSON object (non-finite numbers as null).
std::string format_report_json(const EvaluationReport& report);

}  // namespace vap::vision
