// Test helper: detection figures (recall, precision at IoU >= 0.5, centroid
// and grasp-angle errors) of a label image against a rendered frame's truth.
#pragma once

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/core.hpp>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision::test {

struct Detection {
  int label = 0;  // value in the predicted label image
  cv::Point2d centroid_px;
  double grasp_angle_deg = 0.0;
};

struct DetectionEval {
  int objects = 0;        // non-distractor truth objects with visible pixels
  int found_objects = 0;  // of those, matched by some detection
  int detections = 0;
  int true_positives = 0;  // detections matching any truth object (distractors included)
  std::vector<double> centroid_errors_px;
  std::vector<double> angle_errors_deg;

  double recall() const { return objects == 0 ? 0.0 : found_objects / static_cast<double>(objects); }
  double precision() const { return detections == 0 ? 0.0 : true_positives / static_cast<double>(detections); }
  static double median(std::vector<double> v) {
    if (v.empty()) return 1e9;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  }
  double median_centroid_error() const { return median(centroid_errors_px); }
  double median_angle_error() const { return median(angle_errors_deg); }

  // labels: CV_32SC1 of the frame's size, 0 = background.
  void add(const cv::Mat& labels, const std::vector<Detection>& found, const TabletopFrame& frame) {
    std::map<int, int> predicted_area, truth_area;
    std::map<std::pair<int, int>, int> overlap;
    for (int y = 0; y < labels.rows; ++y) {
      const int* p = labels.ptr<int>(y);
      const unsigned short* t = frame.labels.ptr<unsigned short>(y);
      for (int x = 0; x < labels.cols; ++x) {
        if (p[x] > 0) ++predicted_area[p[x]];
        if (t[x] > 0) ++truth_area[t[x]];
        if (p[x] > 0 && t[x] > 0) ++overlap[{p[x], t[x]}];
      }
    }
    std::vector<bool> object_found(frame.objects.size(), false);
    for (const Detection& d : found) {
      ++detections;
      bool matched = false;
      for (const ObjectTruth& truth : frame.objects) {
        const auto it = overlap.find({d.label, truth.id});
        if (it == overlap.end()) continue;
        const double iou =
            it->second / static_cast<double>(predicted_area[d.label] + truth_area[truth.id] - it->second);
        if (iou < 0.5) continue;
        matched = true;
        object_found[static_cast<std::size_t>(truth.id - 1)] = true;
        centroid_errors_px.push_back(cv::norm(d.centroid_px - truth.centroid_px));
        double diff = std::fmod(std::abs(d.grasp_angle_deg - truth.grasp_angle_deg), 180.0);
        angle_errors_deg.push_back(std::min(diff, 180.0 - diff));
      }
      if (matched) ++true_positives;
    }
    for (const ObjectTruth& truth : frame.objects) {
      if (truth.distractor || truth.visible_area_px == 0) continue;
      ++objects;
      if (object_found[static_cast<std::size_t>(truth.id - 1)]) ++found_objects;
    }
  }
};

}  // namespace vap::vision::test
