#include "vision/depth.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace vap::vision {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

bool is_nan(float v) { return v != v; }

cv::Mat to_mm(const cv::Mat& metres) {
  cv::Mat mm;
  metres.convertTo(mm, CV_16U, 1000.0);  // NaN -> 0 (a hole)
  return mm;
}

// A table at `table_m` with two boxes and an ellipse on it, 640x480.
cv::Mat tabletop(float table_m) {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(table_m));
  cv::rectangle(d, cv::Rect(100, 100, 120, 80), cv::Scalar(table_m - 0.05f), cv::FILLED);
  cv::rectangle(d, cv::Rect(400, 250, 60, 150), cv::Scalar(table_m - 0.10f), cv::FILLED);
  cv::ellipse(d, cv::Point(300, 350), cv::Size(50, 30), 20, 0, 360, cv::Scalar(table_m - 0.03f), cv::FILLED);
  return d;
}

void add_noise(cv::Mat& d, double sigma, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat n(d.size(), CV_32FC1);
  rng.fill(n, cv::RNG::NORMAL, 0.0, sigma);
  d += n;
}

void punch_holes(cv::Mat& d, double fraction, std::uint64_t seed) {
  cv::RNG rng(seed);
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      if (rng.uniform(0.0, 1.0) < fraction) d.at<float>(y, x) = kNaN;
    }
  }
}

void expect_message_contains(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one naming " << needle;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Depth, MillimetresToMetresWithHoles) {
  cv::Mat mm = (cv::Mat_<std::uint16_t>(1, 7) << 0, 50, 100, 500, 1234, 10000, 65535);
  const cv::Mat m = depth_to_meters(mm);
  ASSERT_EQ(m.type(), CV_32FC1);
  ASSERT_EQ(m.size(), mm.size());
  EXPECT_TRUE(is_nan(m.at<float>(0)));    // zero
  EXPECT_TRUE(is_nan(m.at<float>(1)));    // below min range
  EXPECT_FLOAT_EQ(m.at<float>(2), 0.1f);  // range is inclusive
  EXPECT_FLOAT_EQ(m.at<float>(3), 0.5f);
  EXPECT_FLOAT_EQ(m.at<float>(4), 1.234f);
  EXPECT_FLOAT_EQ(m.at<float>(5), 10.0f);
  EXPECT_TRUE(is_nan(m.at<float>(6)));  // above max range
}

TEST(Depth, FloatMetresWithEveryKindOfHole) {
  cv::Mat f = (cv::Mat_<float>(1, 9) << kNaN, kInf, -kInf, -1.0f, 0.0f, 0.05f, 11.0f, 0.5f, 3.25f);
  const cv::Mat m = depth_to_meters(f);
  for (int i = 0; i < 7; ++i) EXPECT_TRUE(is_nan(m.at<float>(i))) << "index " << i;
  EXPECT_FLOAT_EQ(m.at<float>(7), 0.5f);
  EXPECT_FLOAT_EQ(m.at<float>(8), 3.25f);
  const cv::Mat mask = valid_depth_mask(f);
  EXPECT_EQ(cv::countNonZero(mask), 2);
}

TEST(Depth, ConfigurableRange) {
  DepthConfig c;
  c.min_range_m = 0.3;
  c.max_range_m = 1.0;
  cv::Mat f = (cv::Mat_<float>(1, 4) << 0.2f, 0.3f, 1.0f, 1.01f);
  const cv::Mat m = depth_to_meters(f, c);
  EXPECT_TRUE(is_nan(m.at<float>(0)));
  EXPECT_FLOAT_EQ(m.at<float>(1), 0.3f);
  EXPECT_FLOAT_EQ(m.at<float>(2), 1.0f);
  EXPECT_TRUE(is_nan(m.at<float>(3)));
  cv::Mat mm = (cv::Mat_<std::uint16_t>(1, 4) << 299, 300, 1000, 1001);
  EXPECT_EQ(cv::countNonZero(valid_depth_mask(mm, c)), 2);
}

TEST(Depth, WrongTypesAndEmptyAreDocumentedErrors) {
  const cv::Mat bad[] = {cv::Mat::zeros(4, 4, CV_8UC1), cv::Mat::zeros(4, 4, CV_16UC3), cv::Mat::zeros(4, 4, CV_64FC1),
                         cv::Mat::zeros(4, 4, CV_32FC3), cv::Mat::zeros(4, 4, CV_16SC1)};
  for (const auto& m : bad) {
    const std::string name = mat_type_name(m.type());
    expect_message_contains([&] { depth_to_meters(m); }, name);
    expect_message_contains([&] { plane_distance_m(m); }, name);
    expect_message_contains([&] { hud_distances(m); }, name);
    expect_message_contains([&] { segment_depth(m); }, name);
    expect_message_contains([&] { valid_depth_mask(m); }, name);
  }
  EXPECT_EQ(mat_type_name(CV_16UC3), "CV_16UC3");
  expect_message_contains([] { depth_to_meters(cv::Mat()); }, "empty");
  expect_message_contains([] { hud_distances(cv::Mat()); }, "empty");
  expect_message_contains([] { plane_distance_m(cv::Mat()); }, "empty");
  expect_message_contains([] { segment_depth(cv::Mat()); }, "empty");
}

TEST(Depth, ConfigValidationNamesTheKey) {
  const cv::Mat d(2, 2, CV_32FC1, cv::Scalar(1.0));
  auto with = [&](auto edit, const std::string& key) {
    DepthConfig c;
    edit(c);
    expect_message_contains([&] { c.validate(); }, key);
    expect_message_contains([&] { hud_distances(d, c); }, key);
  };
  with([](DepthConfig& c) { c.min_range_m = 0.0; }, "min_range_m");
  with([](DepthConfig& c) { c.max_range_m = 0.05; }, "max_range_m");
  with([](DepthConfig& c) { c.max_range_m = std::nan(""); }, "max_range_m");
  with([](DepthConfig& c) { c.plane_bin_m = 0.0; }, "plane_bin_m");
  with([](DepthConfig& c) { c.plane_bin_m = 1e-9; }, "plane_bin_m");
  with([](DepthConfig& c) { c.plane_min_peak_fraction = 0.0; }, "plane_min_peak_fraction");
  with([](DepthConfig& c) { c.plane_min_border_fraction = -0.1; }, "plane_min_border_fraction");
  with([](DepthConfig& c) { c.plane_min_border_fraction = 1.5; }, "plane_min_border_fraction");
  with([](DepthConfig& c) { c.plane_min_border_fraction = std::nan(""); }, "plane_min_border_fraction");
  with([](DepthConfig& c) { c.plane_peak_window_bins = -1; }, "plane_peak_window_bins");
  with([](DepthConfig& c) { c.plane_stride = 0; }, "plane_stride");
  with([](DepthConfig& c) { c.plane_max_object_height_m = -0.01; }, "plane_max_object_height_m");
  with([](DepthConfig& c) { c.hud_center_fraction = 1.5; }, "hud_center_fraction");
  with([](DepthConfig& c) { c.hud_side_fraction = 0.6; }, "hud_side_fraction");
  with([](DepthConfig& c) { c.hud_stride = 0; }, "hud_stride");
  with([](DepthConfig& c) { c.hud_min_valid_fraction = -0.1; }, "hud_min_valid_fraction");
  with([](DepthConfig& c) { c.segmentation_blur_ksize = 4; }, "segmentation_blur_ksize");
  EXPECT_NO_THROW(DepthConfig{}.validate());
}

TEST(Depth, PlaneDistanceOfAFlatTableWithObjects) {
  const cv::Mat d = tabletop(0.5f);
  const auto p = plane_distance_m(d);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(*p, 0.5, 0.005);
  const auto pmm = plane_distance_m(to_mm(d));
  ASSERT_TRUE(pmm.has_value());
  EXPECT_NEAR(*pmm, 0.5, 0.005);
}

TEST(Depth, PlaneDistanceWithNoiseAndHoles) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    cv::Mat d = tabletop(0.5f);
    add_noise(d, 0.003, seed);
    punch_holes(d, 0.1, seed + 100);
    const auto p = plane_distance_m(d);
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(*p, 0.5, 0.02) << "seed " << seed;
    EXPECT_NEAR(*p, 0.5, 0.005) << "seed " << seed;  // in practice much better than the 2 cm required
    const auto pmm = plane_distance_m(to_mm(d));
    ASSERT_TRUE(pmm.has_value());
    EXPECT_NEAR(*pmm, 0.5, 0.02);
  }
}

TEST(Depth, PlaneIsTheNearestPeakNotTheLargest) {
  // The table holds 40 % of the frame, the floor seen past its edge 60 %.
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(0.9f));
  d(cv::Rect(0, 0, 256, 480)).setTo(0.5f);
  for (const cv::Mat& in : {d, to_mm(d)}) {
    const auto p = plane_distance_m(in);
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(*p, 0.5, 0.005);
  }
}

// A table at 0.6 m with a box top at 0.5 m covering `fraction` of the frame,
// centred and touching no border, plus the small objects of tabletop().
cv::Mat table_with_large_top(double fraction) {
  cv::Mat d = tabletop(0.6f);
  const int w = static_cast<int>(std::lround(640 * std::sqrt(fraction)));
  const int h = static_cast<int>(std::lround(480 * std::sqrt(fraction)));
  d(cv::Rect((640 - w) / 2, (480 - h) / 2, w, h)).setTo(0.5f);
  return d;
}

TEST(Depth, PlaneIgnoresALargeObjectTopInsideTheView) {
  // The top holds more than plane_min_peak_fraction of the frame and is
  // nearer than the table: the old rule (nearest peak with enough mass) took
  // it for the plane. It is an island inside the view; the table reaches the
  // frame border.
  for (double fraction : {0.15, 0.2, 0.25}) {
    const cv::Mat d = table_with_large_top(fraction);
    for (const cv::Mat& in : {d, to_mm(d)}) {
      const auto p = plane_distance_m(in);
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(*p, 0.6, 0.005) << "fraction " << fraction << " type " << mat_type_name(in.type());
    }
  }
}

TEST(Depth, PlaneIgnoresALargeObjectTopWithNoiseHolesAndAnInvalidBorder) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    cv::Mat d = table_with_large_top(0.2);
    add_noise(d, 0.003, seed);
    punch_holes(d, 0.1, seed + 100);
    // An invalid band along the border, as left by depth registration: the
    // outline is sampled at the outermost valid pixels, inside the band.
    cv::Mat band = d.clone();
    band.setTo(kNaN);
    d(cv::Rect(8, 6, 624, 468)).copyTo(band(cv::Rect(8, 6, 624, 468)));
    for (const cv::Mat& frame : {d, band}) {
      for (const cv::Mat& in : {frame, to_mm(frame)}) {
        const auto p = plane_distance_m(in);
        ASSERT_TRUE(p.has_value());
        EXPECT_NEAR(*p, 0.6, 0.01) << "seed " << seed << " type " << mat_type_name(in.type());
      }
    }
  }
}

TEST(Depth, PlaneWithALargeObjectTopAndTheFloorBeyondTheTable) {
  // Table on the left 45 % (0.6 m), floor on the right 55 % (0.9 m), and a
  // box top at 0.5 m holding 20 % of the frame inside the table part.
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(0.9f));
  d(cv::Rect(0, 0, 288, 480)).setTo(0.6f);
  d(cv::Rect(20, 20, 240, 256)).setTo(0.5f);
  for (const cv::Mat& in : {d, to_mm(d)}) {
    const auto p = plane_distance_m(in);
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(*p, 0.6, 0.005) << mat_type_name(in.type());
  }
}

TEST(Depth, PlaneOfATableSeenWholeInsideTheFloor) {
  // The table reaches no border but is the most massive surface: still the plane.
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(1.2f));
  d(cv::Rect(40, 30, 560, 420)).setTo(0.7f);
  d(cv::Rect(250, 200, 80, 60)).setTo(0.65f);
  for (const cv::Mat& in : {d, to_mm(d)}) {
    const auto p = plane_distance_m(in);
    ASSERT_TRUE(p.has_value());
    EXPECT_NEAR(*p, 0.7, 0.005) << mat_type_name(in.type());
  }
}

// Close up (the fingertips at a large box's grasp height), its top runs out
// of the view at two sides and holds 55% of the frame: nearer than the table,
// a large part of the outline and the most pixels. It was taken as the plane
// (the box then measured 0 cm tall); it stands on the table 7 cm behind it.
TEST(Depth, PlaneIsTheTableUnderALargeTopCutByTheFrame) {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(0.235f));
  const std::vector<cv::Point> top = {{60, -80}, {560, -20}, {600, 560}, {80, 520}};
  cv::fillConvexPoly(d, top, cv::Scalar(0.165f));
  ASSERT_GT(cv::countNonZero(d < 0.2f), 0.5 * 640 * 480);
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    cv::Mat noisy = d.clone();
    add_noise(noisy, 0.001, seed);
    punch_holes(noisy, 0.05, seed + 100);
    for (const cv::Mat& in : {noisy, to_mm(noisy)}) {
      const auto p = plane_distance_m(in);
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(*p, 0.235, 0.005) << "seed " << seed << " type " << mat_type_name(in.type());
    }
  }
  DepthConfig nearest;  // the chain off: the nearest candidate, the top
  nearest.plane_max_object_height_m = 0.0;
  EXPECT_NEAR(*plane_distance_m(d, nearest), 0.165, 0.005);
}

TEST(Depth, PlaneBorderFractionZeroIsThePlainNearestPeak) {
  DepthConfig c;
  c.plane_min_border_fraction = 0.0;
  c.plane_max_object_height_m = 0.0;  // and no object-height chain
  const auto p = plane_distance_m(table_with_large_top(0.2), c);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(*p, 0.5, 0.005);
}

TEST(Depth, NoisePixelsAndSmallObjectsDoNotFormAPeak) {
  cv::Mat d = tabletop(0.6f);
  // Flying pixels and a small object much nearer than the table.
  cv::RNG rng(7);
  for (int i = 0; i < 200; ++i) d.at<float>(rng.uniform(0, 480), rng.uniform(0, 640)) = rng.uniform(0.15f, 0.3f);
  cv::rectangle(d, cv::Rect(10, 10, 30, 30), cv::Scalar(0.2f), cv::FILLED);
  EXPECT_NEAR(*plane_distance_m(d), 0.6, 0.005);
  // With no mass or outline threshold to speak of, the nearest blob wins:
  // the knobs work.
  DepthConfig c;
  c.plane_min_peak_fraction = 1e-6;
  c.plane_min_border_fraction = 0.0;
  EXPECT_LT(*plane_distance_m(d, c), 0.35);
}

TEST(Depth, PlaneDistanceEmptyResults) {
  EXPECT_FALSE(plane_distance_m(cv::Mat(10, 10, CV_32FC1, cv::Scalar(kNaN))).has_value());
  EXPECT_FALSE(plane_distance_m(cv::Mat::zeros(10, 10, CV_16UC1)).has_value());
  EXPECT_FALSE(plane_distance_m(cv::Mat(1, 1, CV_32FC1, cv::Scalar(0.0))).has_value());
  const auto one = plane_distance_m(cv::Mat(1, 1, CV_32FC1, cv::Scalar(0.75)));
  ASSERT_TRUE(one.has_value());
  EXPECT_NEAR(*one, 0.75, 1e-6);
  // Exactly at the range limits.
  EXPECT_NEAR(*plane_distance_m(cv::Mat(3, 3, CV_32FC1, cv::Scalar(10.0))), 10.0, 1e-6);
  EXPECT_NEAR(*plane_distance_m(cv::Mat(3, 3, CV_16UC1, cv::Scalar(100))), 0.1, 1e-6);
}

// Left third at 0.6 m, right third at 0.8 m, a centre patch at 0.4 m.
cv::Mat three_regions() {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(0.7f));
  d(cv::Rect(0, 0, 213, 480)).setTo(0.6f);
  d(cv::Rect(427, 0, 213, 480)).setTo(0.8f);
  d(cv::Rect(260, 190, 120, 100)).setTo(0.4f);
  return d;
}

TEST(Depth, HudDistancesBothTypes) {
  const cv::Mat d = three_regions();
  for (const cv::Mat& in : {d, to_mm(d)}) {
    const HudDistances h = hud_distances(in);
    ASSERT_TRUE(h.center_m && h.left_m && h.right_m);
    EXPECT_NEAR(*h.center_m, 0.4, 1e-3);
    EXPECT_NEAR(*h.left_m, 0.6, 1e-3);
    EXPECT_NEAR(*h.right_m, 0.8, 1e-3);
  }
}

TEST(Depth, HudDistancesIgnoreHolesAndNoise) {
  cv::Mat d = three_regions();
  add_noise(d, 0.003, 11);
  punch_holes(d, 0.5, 12);
  cv::Mat with_bad = d.clone();
  with_bad(cv::Rect(0, 0, 640, 40)).setTo(-1.0f);
  with_bad(cv::Rect(0, 40, 640, 40)).setTo(kInf);
  with_bad(cv::Rect(0, 80, 640, 20)).setTo(0.0f);
  with_bad(cv::Rect(0, 100, 640, 20)).setTo(50.0f);
  for (const cv::Mat& in : {with_bad, to_mm(with_bad)}) {
    const HudDistances h = hud_distances(in);
    ASSERT_TRUE(h.center_m && h.left_m && h.right_m);
    EXPECT_NEAR(*h.center_m, 0.4, 0.01);
    EXPECT_NEAR(*h.left_m, 0.6, 0.01);
    EXPECT_NEAR(*h.right_m, 0.8, 0.01);
  }
}

TEST(Depth, HudDistancesNoValueWhenTooFewValid) {
  cv::Mat d = three_regions();
  d(cv::Rect(427, 0, 213, 480)).setTo(kNaN);
  // About 5 % of the right third valid: below the default 10 %.
  d(cv::Rect(427, 0, 10, 480)).setTo(0.8f);
  HudDistances h = hud_distances(d);
  EXPECT_TRUE(h.center_m.has_value());
  EXPECT_TRUE(h.left_m.has_value());
  EXPECT_FALSE(h.right_m.has_value());
  // About 20 %: a value.
  d(cv::Rect(427, 0, 43, 480)).setTo(0.8f);
  h = hud_distances(d);
  ASSERT_TRUE(h.right_m.has_value());
  EXPECT_NEAR(*h.right_m, 0.8, 1e-6);

  for (const cv::Mat& all_holes :
       {cv::Mat(480, 640, CV_32FC1, cv::Scalar(kNaN)), cv::Mat(480, 640, CV_16UC1, cv::Scalar(0))}) {
    h = hud_distances(all_holes);
    EXPECT_FALSE(h.center_m || h.left_m || h.right_m);
  }
}

// The HUD's height label of an object: the table's distance minus the
// median depth around the point, in both encodings; robust to holes and
// flying pixels, and no value where the window is mostly holes.
TEST(Depth, HeightAbovePlaneOfAnObjectTop) {
  cv::Mat d(480, 640, CV_32FC1, cv::Scalar(0.6f));
  d(cv::Rect(300, 200, 40, 30)).setTo(0.55f);  // a 5 cm object
  d.at<float>(215, 320) = 0.3f;                // a flying pixel at its centre
  for (const cv::Mat& in : {d, to_mm(d)}) {
    const std::optional<double> h = height_above_plane_m(in, {320.0, 215.0}, 0.6);
    ASSERT_TRUE(h.has_value());
    EXPECT_NEAR(*h, 0.05, 1e-3);
    const std::optional<double> table = height_above_plane_m(in, {100.0, 100.0}, 0.6);
    ASSERT_TRUE(table.has_value());
    EXPECT_NEAR(*table, 0.0, 1e-3);
  }
  cv::Mat holes = d.clone();
  holes(cv::Rect(317, 212, 7, 7)).setTo(kNaN);
  holes(cv::Rect(317, 212, 7, 2)).setTo(0.55f);  // 14 of 49 valid: under a third
  EXPECT_FALSE(height_above_plane_m(holes, {320.0, 215.0}, 0.6).has_value());
  holes(cv::Rect(317, 214, 7, 1)).setTo(0.55f);  // 21 of 49: enough
  ASSERT_TRUE(height_above_plane_m(holes, {320.0, 215.0}, 0.6).has_value());
  // At the frame's corner the window is cut by the border, not read outside it.
  EXPECT_NEAR(*height_above_plane_m(d, {0.0, 0.0}, 0.6), 0.0, 1e-6);
  EXPECT_THROW(height_above_plane_m(cv::Mat(4, 4, CV_8UC1), {1.0, 1.0}, 0.6), std::invalid_argument);
}

TEST(Depth, HudDistancesTinyFrames) {
  HudDistances h = hud_distances(cv::Mat(1, 1, CV_32FC1, cv::Scalar(0.5)));
  ASSERT_TRUE(h.center_m.has_value());
  EXPECT_NEAR(*h.center_m, 0.5, 1e-6);
  EXPECT_FALSE(h.left_m.has_value());  // a third of one column is no column
  EXPECT_FALSE(h.right_m.has_value());
  h = hud_distances(cv::Mat(3, 3, CV_16UC1, cv::Scalar(700)));
  EXPECT_TRUE(h.center_m && h.left_m && h.right_m);
  EXPECT_NEAR(*h.left_m, 0.7, 1e-6);
}

TEST(Depth, SegmentationSeparatesObjectsFromTheTable) {
  for (bool noisy : {false, true}) {
    cv::Mat d = tabletop(0.5f);
    if (noisy) add_noise(d, 0.001, 3);
    for (const cv::Mat& in : {d, to_mm(d)}) {
      const DepthSegmentation s = segment_depth(in);
      ASSERT_EQ(s.labels.type(), CV_32SC1);
      ASSERT_EQ(s.labels.size(), d.size());
      EXPECT_GT(s.high_threshold, s.low_threshold);
      const int table = s.labels.at<int>(20, 320);
      const int box1 = s.labels.at<int>(140, 160);
      const int box2 = s.labels.at<int>(325, 430);
      const int ellipse = s.labels.at<int>(350, 300);
      EXPECT_GT(table, 0);
      EXPECT_GT(box1, 0);
      EXPECT_GT(box2, 0);
      EXPECT_GT(ellipse, 0);
      EXPECT_EQ(std::set<int>({table, box1, box2, ellipse}).size(), 4u) << "noisy " << noisy;
      EXPECT_GE(s.region_count, 4);
      // Boundaries lie on the box outline.
      EXPECT_GT(cv::countNonZero(s.edges(cv::Rect(95, 95, 130, 10))), 0);
    }
  }
}

TEST(Depth, SegmentationOfFlatHolesAndTinyFrames) {
  DepthSegmentation s = segment_depth(cv::Mat(40, 40, CV_32FC1, cv::Scalar(0.5)));
  EXPECT_EQ(s.region_count, 1);
  EXPECT_EQ(cv::countNonZero(s.edges), 0);
  s = segment_depth(cv::Mat(40, 40, CV_32FC1, cv::Scalar(kNaN)));
  EXPECT_EQ(s.region_count, 0);
  EXPECT_EQ(cv::countNonZero(s.labels), 0);
  s = segment_depth(cv::Mat(1, 1, CV_16UC1, cv::Scalar(500)));
  EXPECT_EQ(s.region_count, 1);
  s = segment_depth(cv::Mat(1, 1, CV_16UC1, cv::Scalar(0)));
  EXPECT_EQ(s.region_count, 0);
  // Holes never belong to a region.
  cv::Mat d = tabletop(0.5f);
  punch_holes(d, 0.2, 5);
  s = segment_depth(d);
  const cv::Mat valid = valid_depth_mask(d);
  EXPECT_EQ(cv::countNonZero((s.labels != 0) & ~valid), 0);
}

TEST(Depth, RandomMatsOnlyDocumentedErrors) {
  cv::RNG rng(4242);
  const int depths[] = {CV_8U, CV_8S, CV_16U, CV_16S, CV_32S, CV_32F, CV_64F};
  const float specials[] = {kNaN, kInf, -kInf, 0.0f, -1.0f, 1e30f, 0.1f, 10.0f};
  for (int trial = 0; trial < 400; ++trial) {
    const bool supported_bias = rng.uniform(0, 2) == 0;
    const int type = supported_bias ? (rng.uniform(0, 2) ? CV_16UC1 : CV_32FC1)
                                    : CV_MAKETYPE(depths[rng.uniform(0, 7)], rng.uniform(1, 5));
    const int rows = rng.uniform(0, 3) == 0 ? rng.uniform(0, 3) : rng.uniform(0, 120);
    const int cols = rng.uniform(0, 3) == 0 ? rng.uniform(0, 3) : rng.uniform(0, 120);
    cv::Mat m(rows, cols, type);
    if (!m.empty()) {
      if (CV_MAT_DEPTH(type) == CV_32F || CV_MAT_DEPTH(type) == CV_64F) {
        rng.fill(m, cv::RNG::UNIFORM, -1.0, 12.0);
        if (type == CV_32FC1) {
          for (int i = 0; i < rng.uniform(0, 50); ++i) {
            m.at<float>(rng.uniform(0, rows), rng.uniform(0, cols)) = specials[rng.uniform(0, 8)];
          }
        }
      } else {
        rng.fill(m, cv::RNG::UNIFORM, 0, rng.uniform(0, 2) ? 2000 : 65536);
      }
    }
    const bool ok = !m.empty() && (type == CV_16UC1 || type == CV_32FC1);
    SCOPED_TRACE("trial " + std::to_string(trial) + " type " + mat_type_name(type) + " " + std::to_string(rows) + "x" +
                 std::to_string(cols));
    if (ok) {
      std::optional<double> p;
      ASSERT_NO_THROW(p = plane_distance_m(m));
      if (p) {
        EXPECT_GE(*p, 0.1);
        EXPECT_LE(*p, 10.0);
      }
      HudDistances h;
      ASSERT_NO_THROW(h = hud_distances(m));
      for (const auto& v : {h.center_m, h.left_m, h.right_m}) {
        if (v) {
          EXPECT_TRUE(*v >= 0.1 && *v <= 10.0) << *v;
        }
      }
      ASSERT_NO_THROW(depth_to_meters(m));
      DepthSegmentation s;
      ASSERT_NO_THROW(s = segment_depth(m));
      EXPECT_GE(s.region_count, 0);
    } else {
      EXPECT_THROW(depth_to_meters(m), std::invalid_argument);
      EXPECT_THROW(plane_distance_m(m), std::invalid_argument);
      EXPECT_THROW(hud_distances(m), std::invalid_argument);
      EXPECT_THROW(segment_depth(m), std::invalid_argument);
      EXPECT_THROW(valid_depth_mask(m), std::invalid_argument);
    }
  }
}

}  // namespace
}  // namespace vap::vision
