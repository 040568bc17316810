#include "vision/grasp.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

double angle_diff180(double a, double b) {
  double d = std::fmod(std::abs(a - b), 180.0);
  return std::min(d, 180.0 - d);
}

// Corners of a rectangle whose long axis is at `long_axis_deg` on screen
// (counter-clockwise from +x, y up), in image coordinates (y down).
std::vector<cv::Point2f> rect_corners(cv::Point2f c, double long_axis_deg, double len, double wid) {
  const double a = long_axis_deg * kPi / 180.0;
  const cv::Point2f u(static_cast<float>(std::cos(a)), static_cast<float>(-std::sin(a)));  // long axis, image
  const cv::Point2f v(-u.y, u.x);
  const float hl = static_cast<float>(len / 2);
  const float hw = static_cast<float>(wid / 2);
  return {c + u * hl + v * hw, c - u * hl + v * hw, c - u * hl - v * hw, c + u * hl - v * hw};
}

cv::Mat draw_polygon(const std::vector<cv::Point2f>& corners, cv::Size size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  constexpr int kShift = 4;  // sub-pixel vertices
  std::vector<cv::Point> pts;
  for (const auto& p : corners) pts.emplace_back(cvRound(p.x * (1 << kShift)), cvRound(p.y * (1 << kShift)));
  cv::fillPoly(mask, std::vector<std::vector<cv::Point>>{pts}, cv::Scalar(255), cv::LINE_8, kShift);
  return mask;
}

struct RotatedBars : ::testing::TestWithParam<int> {};

TEST_P(RotatedBars, MaskGivesAngleAcrossTheShortSide) {
  const double long_axis = GetParam();
  const cv::Mat mask = draw_polygon(rect_corners({200.f, 200.f}, long_axis, 150, 40), {400, 400});
  const GraspPose g = grasp_from_mask(mask);
  ASSERT_TRUE(g.valid);
  EXPECT_FALSE(g.ambiguous);
  EXPECT_GE(g.angle_deg, 0.0);
  EXPECT_LT(g.angle_deg, 180.0);
  EXPECT_LE(angle_diff180(g.angle_deg, long_axis + 90.0), 1.0) << "long axis " << long_axis;
  EXPECT_NEAR(g.long_side_px, 150.0, 3.0);
  EXPECT_NEAR(g.short_side_px, 40.0, 3.0);
  EXPECT_NEAR(g.center.x, 200.0, 1.0);
  EXPECT_NEAR(g.center.y, 200.0, 1.0);
  EXPECT_LE(g.min_area_rect_disagreement_deg, 1.0);
  // Eq. 4.9 gives the same rotation folded into [0, 45].
  const double folded = std::min(std::fmod(long_axis, 90.0), 90.0 - std::fmod(long_axis, 90.0));
  EXPECT_NEAR(g.thesis_theta_deg, folded, 1.5);
}

TEST_P(RotatedBars, ExactContourGivesExactAngle) {
  const double long_axis = GetParam();
  const GraspPose g = grasp_from_contour(rect_corners({50.f, 60.f}, long_axis, 80, 20));
  ASSERT_TRUE(g.valid);
  EXPECT_LE(angle_diff180(g.angle_deg, long_axis + 90.0), 0.01);
  EXPECT_NEAR(g.long_side_px, 80.0, 0.01);
  EXPECT_NEAR(g.short_side_px, 20.0, 0.01);
  EXPECT_LE(g.min_area_rect_disagreement_deg, 0.1);
}

std::vector<int> every_seventh_degree() {
  std::vector<int> v;
  for (int a = 0; a < 180; a += 7) v.push_back(a);
  return v;
}
INSTANTIATE_TEST_SUITE_P(Grasp, RotatedBars, ::testing::ValuesIn(every_seventh_degree()));

TEST(Grasp, HandDrawnBarLowerLeftToUpperRightClosesAt135) {
  cv::Mat mask = cv::Mat::zeros(400, 400, CV_8UC1);
  // On screen: from lower left (100, 300) to upper right (300, 100).
  cv::line(mask, {100, 300}, {300, 100}, cv::Scalar(255), 20);
  const GraspPose g = grasp_from_mask(mask);
  ASSERT_TRUE(g.valid);
  EXPECT_NEAR(g.angle_deg, 135.0, 1.0);
  // And the mirror: upper left to lower right has its long axis at 135, closes at 45.
  mask.setTo(0);
  cv::line(mask, {100, 100}, {300, 300}, cv::Scalar(255), 20);
  EXPECT_NEAR(grasp_from_mask(mask).angle_deg, 45.0, 1.0);
}

TEST(Grasp, HorizontalAndVerticalBars) {
  cv::Mat mask = cv::Mat::zeros(100, 200, CV_8UC1);
  cv::rectangle(mask, cv::Rect(20, 40, 150, 20), cv::Scalar(255), cv::FILLED);  // wide: close vertically
  EXPECT_NEAR(angle_diff180(grasp_from_mask(mask).angle_deg, 90.0), 0.0, 0.5);
  mask.setTo(0);
  cv::rectangle(mask, cv::Rect(90, 5, 20, 90), cv::Scalar(255), cv::FILLED);  // tall: close horizontally
  EXPECT_NEAR(angle_diff180(grasp_from_mask(mask).angle_deg, 0.0), 0.0, 0.5);
}

// The minimal-area box of a pixelated curved outline snaps to a hull edge of
// a pixel-grid slope (at 30 deg: 1:2, i.e. 26.57 deg; cv::minAreaRect does the
// same), so it is off by up to about 3.5 deg here; an ellipse's grasp is taken
// along its principal axis instead, within 1 deg.
TEST(Grasp, Ellipses) {
  for (int img_angle = 0; img_angle < 180; img_angle += 15) {
    cv::Mat mask = cv::Mat::zeros(300, 300, CV_8UC1);
    // cv::ellipse rotates in image coordinates (clockwise on screen).
    cv::ellipse(mask, cv::Point(150, 150), cv::Size(90, 30), img_angle, 0, 360, cv::Scalar(255), cv::FILLED);
    const GraspPose g = grasp_from_mask(mask);
    ASSERT_TRUE(g.valid);
    EXPECT_FALSE(g.ambiguous);
    const double long_axis_screen = -img_angle;
    EXPECT_LE(angle_diff180(g.angle_deg, long_axis_screen + 90.0), 1.0) << "ellipse angle " << img_angle;
    EXPECT_LE(g.min_area_rect_disagreement_deg, 1.0);
  }
}

// A small, stubby ellipse (a 4.96 x 2.82 cm object as the wrist camera sees
// it at the start of a descent) turned a few degrees off the image axes: its
// enclosing box grows by only ~2% over a 10 deg turn, so the minimal box
// snapped onto the axes and left the gripper's closing axis up to 10 deg off
// the short side (over the grasp's tolerance). The principal axis is not
// drawn to the image axes.
TEST(Grasp, StubbyEllipseNearTheImageAxesIsNotSnappedToThem) {
  for (int img_angle : {80, 84, 88, 92, 96, 100, 170, 176, 4, 10}) {
    cv::Mat mask = cv::Mat::zeros(120, 120, CV_8UC1);
    cv::ellipse(mask, cv::Point(60, 60), cv::Size(33, 19), img_angle, 0, 360, cv::Scalar(255), cv::FILLED);
    const GraspPose g = grasp_from_mask(mask);
    ASSERT_TRUE(g.valid);
    EXPECT_FALSE(g.ambiguous);
    EXPECT_LE(angle_diff180(g.angle_deg, -img_angle + 90.0), 2.0) << "ellipse angle " << img_angle;
  }
}

// An irregular 7-sided object (a 7.6 x 5.3 cm polygon of the uncluttered
// study's scenes), rendered from above without noise and turned through 60
// deg: the fingers must close across its least width, which is what the
// renderer's truth and the simulator's grasp test take. Its minimal-area box
// (82 x 76 px) was turned 32 deg from that: the autonomous grasp failed "not
// aligned" on it on every attempt.
TEST(Grasp, IrregularPolygonClosesAcrossItsLeastWidth) {
  TabletopScene scene;
  TabletopObject o;
  o.kind = ShapeKind::kPolygon;
  o.vertices_m = {{0.0370, -0.0047},  {0.0308, 0.0118},   {-0.0041, 0.0252}, {-0.0263, 0.0171},
                  {-0.0349, -0.0005}, {-0.0129, -0.0240}, {0.0135, -0.0220}};
  o.color_bgr = {51, 52, 48};
  o.height_m = 0.054;
  o.yaw_rad = 272.0 * 3.14159265358979 / 180.0;
  scene.objects.push_back(o);
  RenderOptions options;
  options.noise = NoiseOptions::none();
  const TabletopRenderer renderer(options);
  for (int roll_deg = 0; roll_deg >= -60; roll_deg -= 6) {
    const TabletopFrame f = renderer.render(scene, CameraPose{0.0, 0.0, 0.5, roll_deg * 3.14159265358979 / 180.0});
    const GraspPose g = grasp_from_mask(f.labels == 1);
    ASSERT_TRUE(g.valid);
    EXPECT_LE(angle_diff180(g.angle_deg, f.objects[0].grasp_angle_deg), 2.0) << "roll " << roll_deg << " deg";
  }
}

TEST(Grasp, MinimalBoxAgreesWithMinAreaRect) {
  cv::RNG rng(12345);
  int disagreements = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<cv::Point2f> pts;
    const int n = rng.uniform(3, 40);
    for (int i = 0; i < n; ++i) pts.emplace_back(rng.uniform(0.f, 100.f), rng.uniform(0.f, 30.f));
    const auto box = minimal_area_box(pts);
    const double ours = cv::norm(box[1] - box[0]) * cv::norm(box[2] - box[1]);
    const cv::RotatedRect r = cv::minAreaRect(pts);
    const double theirs = static_cast<double>(r.size.area());
    EXPECT_NEAR(ours, theirs, 1e-3 * theirs + 1e-3) << "trial " << trial;
    // Every point is inside our box (up to rounding).
    std::vector<cv::Point2f> contour(box.begin(), box.end());
    for (const auto& p : pts) EXPECT_GE(cv::pointPolygonTest(contour, p, true), -1e-2);
    // Random point sets can have two boxes of (almost) equal least area at
    // different angles; the two implementations may then pick either.
    const GraspPose g = grasp_from_contour(pts);
    if (g.min_area_rect_disagreement_deg > 0.5) ++disagreements;
  }
  EXPECT_LE(disagreements, 10);
}

TEST(Grasp, SquareIsAmbiguousAndReturnsTheEdgeBelow90) {
  const GraspPose g = grasp_from_contour(rect_corners({50.f, 50.f}, 30.0, 40, 40));
  ASSERT_TRUE(g.valid);
  EXPECT_TRUE(g.ambiguous);
  EXPECT_NEAR(g.angle_deg, 30.0, 0.01);
  const GraspPose g2 = grasp_from_contour(rect_corners({50.f, 50.f}, 120.0, 40, 39));  // within 5 %
  EXPECT_TRUE(g2.ambiguous);
  EXPECT_NEAR(g2.angle_deg, 30.0, 0.01);
  GraspConfig strict;
  strict.square_tolerance = 0.0;
  const GraspPose g3 = grasp_from_contour(rect_corners({50.f, 50.f}, 120.0, 40, 39), strict);
  EXPECT_FALSE(g3.ambiguous);
  EXPECT_NEAR(g3.angle_deg, 30.0, 0.01);  // long axis 120 -> fingers at 30
}

TEST(Grasp, EmptyAndDegenerateRegions) {
  EXPECT_FALSE(grasp_from_mask(cv::Mat::zeros(10, 10, CV_8UC1)).valid);
  EXPECT_FALSE(grasp_from_contour(std::vector<cv::Point>{}).valid);

  cv::Mat one(1, 1, CV_8UC1, cv::Scalar(255));
  const GraspPose p = grasp_from_mask(one);
  EXPECT_TRUE(p.valid);
  EXPECT_TRUE(p.ambiguous);
  EXPECT_EQ(p.long_side_px, 0.0);
  EXPECT_FALSE(grasp_from_mask(cv::Mat::zeros(1, 1, CV_8UC1)).valid);

  // A segment from lower left to upper right on screen: long axis 45, close at 135.
  const GraspPose s = grasp_from_contour(std::vector<cv::Point>{{0, 10}, {10, 0}});
  ASSERT_TRUE(s.valid);
  EXPECT_FALSE(s.ambiguous);
  EXPECT_NEAR(s.angle_deg, 135.0, 1e-6);
  EXPECT_NEAR(s.long_side_px, std::sqrt(200.0), 1e-4);
  EXPECT_NEAR(s.short_side_px, 0.0, 1e-6);
  const GraspPose s2 = grasp_from_contour(std::vector<cv::Point>{{0, 0}, {10, 10}});
  EXPECT_NEAR(s2.angle_deg, 45.0, 1e-6);
  // A one-pixel-wide horizontal line in a mask.
  cv::Mat line = cv::Mat::zeros(5, 50, CV_8UC1);
  line.row(2).colRange(5, 45).setTo(255);
  EXPECT_NEAR(grasp_from_mask(line).angle_deg, 90.0, 1e-6);
}

TEST(Grasp, DocumentedErrors) {
  EXPECT_THROW(grasp_from_mask(cv::Mat()), std::invalid_argument);
  try {
    grasp_from_mask(cv::Mat::zeros(4, 4, CV_8UC3));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_8UC3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(grasp_from_mask(cv::Mat::zeros(4, 4, CV_32FC1)), std::invalid_argument);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(grasp_from_contour(std::vector<cv::Point2f>{{0, 0}, {nan, 1}}), std::invalid_argument);
  GraspConfig bad;
  bad.square_tolerance = -1;
  try {
    grasp_from_contour(std::vector<cv::Point>{{0, 0}}, bad);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("square_tolerance"), std::string::npos);
  }
  std::array<cv::Point2f, 4> box{};
  box[2].x = nan;
  EXPECT_FALSE(grasp_from_box(box).valid);
}

TEST(Grasp, RandomMatsOnlyDocumentedErrors) {
  cv::RNG rng(2024);
  const int depths[] = {CV_8U, CV_8S, CV_16U, CV_16S, CV_32S, CV_32F, CV_64F};
  for (int trial = 0; trial < 300; ++trial) {
    const int type = CV_MAKETYPE(depths[rng.uniform(0, 7)], rng.uniform(1, 5));
    const int rows = rng.uniform(0, 50);
    const int cols = rng.uniform(0, 50);
    cv::Mat m(rows, cols, type);
    if (!m.empty()) rng.fill(m, cv::RNG::UNIFORM, 0, rng.uniform(0, 2) ? 2 : 256);
    if (type == CV_8UC1 && !m.empty()) {
      GraspPose g;
      ASSERT_NO_THROW(g = grasp_from_mask(m)) << "trial " << trial;
      if (g.valid) {
        EXPECT_GE(g.angle_deg, 0.0);
        EXPECT_LT(g.angle_deg, 180.0);
        EXPECT_GE(g.long_side_px, g.short_side_px);
      }
    } else {
      EXPECT_THROW(grasp_from_mask(m), std::invalid_argument) << "trial " << trial;
    }
    std::vector<cv::Point> contour;
    const int n = rng.uniform(0, 8);
    for (int i = 0; i < n; ++i) contour.emplace_back(rng.uniform(-5, 5), rng.uniform(-5, 5));
    ASSERT_NO_THROW(grasp_from_contour(contour));
  }
}

}  // namespace
}  // namespace vap::vision
