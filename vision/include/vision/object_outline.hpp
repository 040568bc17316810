// An object's outline as the HUD draws it: its grasp box (the minimal box of
// its region, thesis eq. 4.3-4.9), else its minimum-area rectangle.
#pragma once

#include <array>
#include <opencv2/core.hpp>

#include "vision/pipeline.hpp"

namespace vap::vision {

inline std::array<cv::Point2f, 4> object_outline(const DetectedObject& o) {
  if (o.grasp.valid) return o.grasp.corners;
  std::array<cv::Point2f, 4> corners;
  o.min_area_rect.points(corners.data());
  return corners;
}

}  // namespace vap::vision
