// Grasp pose of a region (thesis §4.1.5, eq. 4.3-4.9): the minimal-area
// bounding box of the region, its contact with the axis-aligned box, and the
// grasp angle, cross-checked against cv::minAreaRect. For a rounded outline
// (an ellipse) the minimal box's orientation is not defined by the outline to
// within its pixel uncertainty; the box along the region's principal axis
// (second moments) is used then. And when the region is narrower across one
// of its hull edges than that box's short side (an irregular polygon), the
// box along that edge: the fingers close across the least width (see
// grasp_box in grasp.cpp).
//
// Angle convention (the contract): angle_deg in [0, 180) is the direction of
// the line along which the gripper fingers close, i.e. ACROSS the object's
// short side (parallel to the minimal box's short edge, perpendicular to its
// long axis), measured from the image +x axis counter-clockwise as seen on
// screen (towards -y; image y points down). Example: a bar drawn from lower
// left to upper right on screen has its long axis at 45 deg; the fingers
// close at 135 deg.
//
// Errors: grasp_from_mask throws std::invalid_argument for an empty Mat or a
// type other than CV_8UC1 (the message names the type); grasp_from_contour
// throws it for a non-finite point (NaN, inf); any config that fails
// validate() throws std::invalid_argument naming the key. A region
// with no pixels / points gives a result with valid == false.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <vector>

namespace vap::vision {

struct GraspConfig {
  // A box whose sides differ by less than this fraction of the long side is a
  // square: the grasp direction is ambiguous (see GraspPose::ambiguous).
  double square_tolerance = 0.05;

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct GraspPose {
  bool valid = false;      // false: no region (no points); every other field is 0
  bool ambiguous = false;  // square within square_tolerance (or a single point):
                           // angle_deg is then the direction of the box edge
                           // that lies in [0, 90)
  double angle_deg = 0.0;  // finger closing direction, [0, 180), see above
  double long_side_px = 0.0;
  double short_side_px = 0.0;
  cv::Point2f center;                  // centre of the minimal box, pixels
  std::array<cv::Point2f, 4> corners;  // minimal box corners, image coordinates
  // Eq. 4.9 as printed: theta in [0, 45] deg, the rotation of the minimal box
  // from the axis-aligned box, folded (see grasp.cpp).
  double thesis_theta_deg = 0.0;
  // |long-axis angle of the minimal-area box - long-axis angle of
  // cv::minAreaRect on the same points|, modulo 180, degrees; 0 when
  // ambiguous. A check of the rotating calipers, whichever box was used.
  double min_area_rect_disagreement_deg = 0.0;
};

// All non-zero pixels of a CV_8UC1 mask form the region (pixel centres).
GraspPose grasp_from_mask(const cv::Mat& mask, const GraspConfig& config = {});
// Points of a contour (any order; the convex hull is used). With a frame
// size, hull edges along that frame's border are cuts by the border, not
// sides of the object (see grasp_box in grasp.cpp); the mask's size is the
// frame of grasp_from_mask.
GraspPose grasp_from_contour(const std::vector<cv::Point>& contour, const GraspConfig& config = {},
                             const cv::Size& frame = {});
GraspPose grasp_from_contour(const std::vector<cv::Point2f>& contour, const GraspConfig& config = {},
                             const cv::Size& frame = {});
// Eq. 4.3-4.9 on the four corners (in order around the box) of a rotated box,
// e.g. from cv::RotatedRect::points. Corners not finite: valid == false.
GraspPose grasp_from_box(const std::array<cv::Point2f, 4>& corners, const GraspConfig& config = {});

// Minimal-area enclosing rectangle by rotating calipers over the convex hull
// (independent of cv::minAreaRect); corners in order around the box. Empty
// input: all corners (0, 0).
std::array<cv::Point2f, 4> minimal_area_box(const std::vector<cv::Point2f>& points);

}  // namespace vap::vision
