// The detection nearest a point in the image, within a gate.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "vision/pipeline.hpp"

namespace vap::vision {

// The object whose centroid is nearest `px` and closer than `gate_px`;
// nullptr when none is.
inline const DetectedObject* nearest_object(const std::vector<DetectedObject>& objects, cv::Point2d px,
                                            double gate_px) {
  const DetectedObject* nearest = nullptr;
  double best = gate_px;
  for (const DetectedObject& o : objects) {
    const double d = cv::norm(o.centroid_px - px);
    if (d < best) {
      best = d;
      nearest = &o;
    }
  }
  return nearest;
}

}  // namespace vap::vision
