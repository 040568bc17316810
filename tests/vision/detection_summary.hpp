// Prints a DetectionEval as one line, for tests that report figures they do
// not assert.
#pragma once

#include <cstdio>

#include "vision/evaluation.hpp"

namespace vap::vision::test_support {

inline void print_summary(const char* name, const DetectionEval& e) {
  std::printf(
      "%s: recall %.3f precision %.3f (%d/%d objects, %d/%d detections) median centroid %.2f px, angle %.2f deg\n",
      name, e.recall(), e.precision(), e.found_objects, e.objects, e.true_positives, e.detections,
      e.median_centroid_error(), e.median_angle_error());
}

}  // namespace vap::vision::test_support
