#include "vision/color_segmentation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {
namespace {

// Expects std::invalid_argument whose message contains `needle`.
template <typename F>
void expect_invalid(F&& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception, expected one mentioning " << needle;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

cv::Mat uniform(int rows, int cols, const cv::Scalar& value, int type = CV_8UC3) {
  return cv::Mat(rows, cols, type, value);
}

// A wood-like table: horizontal grain, a lighting gradient and noise.
cv::Mat textured_table(int rows, int cols, unsigned seed) {
  cv::Mat table(rows, cols, CV_8UC3);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 3.0);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double grain = 12.0 * std::sin(0.35 * r + 2.0 * std::sin(0.02 * c)) + 5.0 * std::sin(0.9 * r + 0.1 * c);
      const double light = 0.75 + 0.35 * (c / static_cast<double>(cols)) - 0.15 * (r / static_cast<double>(rows));
      const double base[3] = {95.0, 140.0, 180.0};  // BGR, light wood
      cv::Vec3b& px = table.at<cv::Vec3b>(r, c);
      for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uchar>((base[k] + grain) * light + noise(rng));
    }
  }
  return table;
}

struct DrawnScene {
  cv::Mat image;
  std::vector<cv::Mat> masks;  // one per shape, 255 inside
};

// Three separated coloured shapes on the textured, gradient-lit table.
DrawnScene three_shapes_scene() {
  DrawnScene scene;
  scene.image = textured_table(480, 640, 11);
  const cv::Size size = scene.image.size();
  cv::Mat rect = cv::Mat::zeros(size, CV_8UC1);
  cv::rectangle(rect, cv::Rect(80, 90, 120, 70), cv::Scalar(255), cv::FILLED);
  cv::Mat ellipse = cv::Mat::zeros(size, CV_8UC1);
  cv::ellipse(ellipse, cv::Point(420, 150), cv::Size(70, 40), 30.0, 0.0, 360.0, cv::Scalar(255), cv::FILLED);
  cv::Mat polygon = cv::Mat::zeros(size, CV_8UC1);
  const std::vector<std::vector<cv::Point>> poly{{{250, 300}, {360, 290}, {390, 380}, {300, 420}, {230, 380}}};
  cv::fillPoly(polygon, poly, cv::Scalar(255));
  scene.image.setTo(cv::Scalar(40, 40, 200), rect);     // red
  scene.image.setTo(cv::Scalar(200, 90, 30), ellipse);  // blue
  scene.image.setTo(cv::Scalar(60, 170, 40), polygon);  // green
  // The same noise on the objects as on the table.
  cv::Mat noise(size, CV_16SC3);
  cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(3));
  cv::Mat noisy;
  scene.image.convertTo(noisy, CV_16SC3);
  noisy += noise;
  noisy.convertTo(scene.image, CV_8UC3);
  scene.masks = {rect, ellipse, polygon};
  return scene;
}

cv::Point2d mask_centroid(const cv::Mat& mask) {
  const cv::Moments m = cv::moments(mask, true);
  return {m.m10 / m.m00, m.m01 / m.m00};
}

// ---------------------------------------------------------------- input checks

TEST(ColorSegmentationInput, EmptyImageThrowsNamingIt) {
  expect_invalid([] { segment_color(cv::Mat()); }, "empty");
  expect_invalid([] { localized_gamma(cv::Mat()); }, "empty");
  expect_invalid([] { histogram_thresholds(cv::Mat()); }, "empty");
}

TEST(ColorSegmentationInput, WrongTypesThrowNamingTheType) {
  const std::vector<std::pair<int, std::string>> types{{CV_16UC1, "CV_16UC1"}, {CV_32FC3, "CV_32FC3"},
                                                       {CV_8SC1, "CV_8SC1"},   {CV_8UC2, "CV_8UC2"},
                                                       {CV_64FC1, "CV_64FC1"}, {CV_16SC4, "CV_16SC4"}};
  for (const auto& [type, name] : types) {
    const cv::Mat image(8, 8, type, cv::Scalar::all(1));
    expect_invalid([&] { segment_color(image); }, name);
    expect_invalid([&] { localized_gamma(image); }, name);
    expect_invalid([&] { histogram_thresholds(image); }, name);
    expect_invalid([&] { local_complexity_segmentation(image, {10, 20}); }, name);
    expect_invalid([&] { unsharp_segmentation(image, {10, 20}); }, name);
  }
}

TEST(ColorSegmentationInput, ThreeDimensionalMatThrows) {
  const int sizes[3] = {4, 4, 4};
  const cv::Mat cube(3, sizes, CV_8UC1, cv::Scalar(0));
  expect_invalid([&] { segment_color(cube); }, "dimensions");
}

TEST(ColorSegmentationInput, ImageAboveMaxPixelsThrows) {
  ColorSegmentationConfig config;
  config.max_image_pixels = 100;
  expect_invalid([&] { segment_color(uniform(20, 20, cv::Scalar::all(9)), config); }, "max_image_pixels");
  EXPECT_NO_THROW(segment_color(uniform(10, 10, cv::Scalar::all(9)), config));
}

TEST(ColorSegmentationInput, OneByOneAndThinImagesGiveNoRegions) {
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4}) {
    for (const cv::Size size : {cv::Size(1, 1), cv::Size(1, 7), cv::Size(7, 1), cv::Size(2, 2), cv::Size(3, 3)}) {
      const cv::Mat image(size, type, cv::Scalar::all(77));
      const ColorSegmentation result = segment_color(image);
      EXPECT_TRUE(result.regions.empty());
      EXPECT_EQ(result.labels.size(), size);
      EXPECT_EQ(result.mask.size(), size);
    }
  }
}

TEST(ColorSegmentationInput, HugeUniformImageGivesNoRegions) {
  const ColorSegmentation result = segment_color(uniform(3000, 4000, cv::Scalar(120, 130, 140)));
  EXPECT_TRUE(result.regions.empty());
  EXPECT_EQ(cv::countNonZero(result.edges), 0);
}

TEST(ColorSegmentationInput, GreyAndBgraAreConverted) {
  const cv::Mat bgr = uniform(4, 5, cv::Scalar(10, 20, 30));
  cv::Mat bgra;
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  EXPECT_EQ(to_bgr(bgra).type(), CV_8UC3);
  EXPECT_EQ(cv::norm(to_bgr(bgra), bgr, cv::NORM_INF), 0.0);
  const cv::Mat grey = to_bgr(uniform(4, 5, cv::Scalar(50), CV_8UC1));
  EXPECT_EQ(grey.type(), CV_8UC3);
  EXPECT_EQ(grey.at<cv::Vec3b>(2, 2), cv::Vec3b(50, 50, 50));

  const DrawnScene scene = three_shapes_scene();
  cv::cvtColor(scene.image, bgra, cv::COLOR_BGR2BGRA);
  EXPECT_EQ(segment_color(bgra).regions.size(), segment_color(scene.image).regions.size());
}

TEST(ColorSegmentationInput, RoiViewsAreHandled) {
  const DrawnScene scene = three_shapes_scene();
  const cv::Mat roi = scene.image(cv::Rect(40, 50, 300, 200));  // holds the whole rectangle only
  ASSERT_FALSE(roi.isContinuous());
  const ColorSegmentation result = segment_color(roi);
  ASSERT_EQ(result.regions.size(), 1u);
  EXPECT_NEAR(result.regions[0].centroid_px.x, 140.0 - 40.0, 3.0);
  EXPECT_NEAR(result.regions[0].centroid_px.y, 125.0 - 50.0, 3.0);
}

TEST(ColorSegmentationConfigTest, DefaultsValidate) { EXPECT_NO_THROW(ColorSegmentationConfig{}.validate()); }

TEST(ColorSegmentationConfigTest, BadValuesThrowNamingTheKey) {
  const auto check = [](auto mutate, const std::string& key) {
    ColorSegmentationConfig config;
    mutate(config);
    expect_invalid([&] { config.validate(); }, key);
    expect_invalid([&] { segment_color(uniform(8, 8, cv::Scalar::all(1)), config); }, key);
  };
  check([](auto& c) { c.gamma_blur_steps = 0; }, "gamma_blur_steps");
  check([](auto& c) { c.gamma_blur_ksize = 4; }, "gamma_blur_ksize");
  check([](auto& c) { c.canny_aperture = 4; }, "canny_aperture");
  check([](auto& c) { c.canny_threshold_scale = 0.0; }, "canny_threshold_scale");
  check([](auto& c) { c.canny_threshold_scale = std::nan(""); }, "canny_threshold_scale");
  check([](auto& c) { c.complexity_ksize = 1; }, "complexity_ksize");
  check([](auto& c) { c.unsharp_blur_ksize = 2; }, "unsharp_blur_ksize");
  check([](auto& c) { c.close_radius_px = -1; }, "close_radius_px");
  check([](auto& c) { c.open_radius_px = 0; }, "open_radius_px");
  check([](auto& c) { c.min_region_area_px = 0; }, "min_region_area_px");
  check([](auto& c) { c.max_region_area_fraction = 1.5; }, "max_region_area_fraction");
  check([](auto& c) { c.split_grow_px = -1; }, "split_grow_px");
  check([](auto& c) { c.max_image_pixels = 0; }, "max_image_pixels");
}

// ------------------------------------------------------ alg. 4.1 localized gamma

double expected_uniform_gamma(double v) { return 255.0 * std::pow(v / 255.0, 1.0 - v / 255.0); }

TEST(LocalizedGamma, UniformImageFollowsThePowerLaw) {
  for (int v : {0, 20, 128, 200, 255}) {
    const cv::Mat out = localized_gamma(uniform(32, 32, cv::Scalar::all(v)));
    ASSERT_EQ(out.type(), CV_8UC3);
    EXPECT_NEAR(out.at<cv::Vec3b>(16, 16)[1], expected_uniform_gamma(v), 1.0) << v;
  }
}

TEST(LocalizedGamma, IdentityLikeWhereTheNeighbourhoodIsDark) {
  // Exponent 1 - K_n ~ 1 in a dark neighbourhood: the transform is ~ identity.
  const cv::Mat out = localized_gamma(uniform(32, 32, cv::Scalar::all(8)));
  EXPECT_NEAR(out.at<cv::Vec3b>(16, 16)[0], 8.0, 1.5);
  // Black and white are fixed points.
  EXPECT_EQ(localized_gamma(uniform(8, 8, cv::Scalar::all(0))).at<cv::Vec3b>(4, 4), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(localized_gamma(uniform(8, 8, cv::Scalar::all(255))).at<cv::Vec3b>(4, 4), cv::Vec3b(255, 255, 255));
}

TEST(LocalizedGamma, NeverDarkensAndBrightensDarkPixelsInBrightSurroundingsMost) {
  cv::Mat image(64, 64, CV_8UC3);
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(256));
  const cv::Mat out = localized_gamma(image);
  cv::Mat darker;
  cv::compare(out, image, darker, cv::CMP_LT);
  EXPECT_EQ(cv::countNonZero(darker.reshape(1)), 0);

  // The same dark patch in a dark and in a bright surrounding.
  cv::Mat dark_bg = uniform(64, 64, cv::Scalar::all(10));
  cv::Mat bright_bg = uniform(64, 64, cv::Scalar::all(230));
  const cv::Rect patch(28, 28, 8, 8);
  dark_bg(patch).setTo(cv::Scalar::all(40));
  bright_bg(patch).setTo(cv::Scalar::all(40));
  const int in_dark = localized_gamma(dark_bg).at<cv::Vec3b>(32, 32)[0];
  const int in_bright = localized_gamma(bright_bg).at<cv::Vec3b>(32, 32)[0];
  EXPECT_GT(in_bright, in_dark + 30);
  EXPECT_GE(in_dark, 40);
}

TEST(LocalizedGamma, ExponentFromGreyAppliedToEachChannel) {
  const cv::Vec3b colour(40, 120, 220);
  const cv::Mat out = localized_gamma(uniform(32, 32, cv::Scalar(colour[0], colour[1], colour[2])));
  cv::Mat grey;
  cv::cvtColor(uniform(1, 1, cv::Scalar(colour[0], colour[1], colour[2])), grey, cv::COLOR_BGR2GRAY);
  const double exponent = 1.0 - grey.at<uchar>(0, 0) / 255.0;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(out.at<cv::Vec3b>(16, 16)[k], 255.0 * std::pow(colour[k] / 255.0, exponent), 1.5) << k;
  }
}

TEST(LocalizedGamma, MoreBlurStepsSpreadTheNeighbourhoodFurther) {
  // A dark pixel 9 px from a bright block: one 5x5 blur does not reach it,
  // three growing blurs (5, 11, 15; reach 2 + 5 + 7 px) do and lower its exponent.
  cv::Mat image = uniform(64, 64, cv::Scalar::all(30));
  image(cv::Rect(0, 0, 20, 64)).setTo(cv::Scalar::all(250));
  ColorSegmentationConfig one;
  one.gamma_blur_steps = 1;
  const int far_one = localized_gamma(image, one).at<cv::Vec3b>(32, 28)[0];
  const int far_three = localized_gamma(image).at<cv::Vec3b>(32, 28)[0];
  EXPECT_NEAR(far_one, expected_uniform_gamma(30), 1.0);
  EXPECT_GT(far_three, far_one);
}

// ------------------------------------------------- alg. 4.2 histogram thresholds

TEST(HistogramThresholds, RampGivesTheQuartiles) {
  cv::Mat ramp(4, 256, CV_8UC1);
  for (int r = 0; r < ramp.rows; ++r)
    for (int c = 0; c < 256; ++c) ramp.at<uchar>(r, c) = static_cast<uchar>(c);
  // Mean 127.5: lower part 0..127 (median 63), upper part 128..255 (median 191).
  const CannyThresholds t = histogram_thresholds(ramp);
  EXPECT_DOUBLE_EQ(t.lower, 63.0);
  EXPECT_DOUBLE_EQ(t.upper, 191.0);
}

TEST(HistogramThresholds, KnownHistogram) {
  // 3 pixels at 10, 1 at 30, 2 at 150, 2 at 250: mean = 108.75, so the lower
  // part is {10, 10, 10, 30} (median 10), the upper {150, 150, 250, 250} (median 150).
  cv::Mat image = (cv::Mat_<uchar>(1, 8) << 10, 30, 10, 150, 250, 10, 150, 250);
  const CannyThresholds t = histogram_thresholds(image);
  EXPECT_DOUBLE_EQ(t.lower, 10.0);
  EXPECT_DOUBLE_EQ(t.upper, 150.0);
}

TEST(HistogramThresholds, TwoLevelsAndUniform) {
  cv::Mat two = uniform(10, 10, cv::Scalar(50), CV_8UC1);
  two(cv::Rect(0, 0, 5, 10)).setTo(cv::Scalar(200));
  const CannyThresholds t = histogram_thresholds(two);
  EXPECT_DOUBLE_EQ(t.lower, 50.0);
  EXPECT_DOUBLE_EQ(t.upper, 200.0);

  for (int v : {0, 99, 255}) {
    const CannyThresholds u = histogram_thresholds(uniform(5, 5, cv::Scalar(v), CV_8UC1));
    EXPECT_DOUBLE_EQ(u.lower, v);
    EXPECT_DOUBLE_EQ(u.upper, v);  // empty upper part takes the lower value
  }
}

TEST(HistogramThresholds, ColourUsesTheGreyCopy) {
  cv::Mat colour(16, 16, CV_8UC3);
  cv::randu(colour, cv::Scalar::all(0), cv::Scalar::all(256));
  cv::Mat grey;
  cv::cvtColor(colour, grey, cv::COLOR_BGR2GRAY);
  const CannyThresholds a = histogram_thresholds(colour);
  const CannyThresholds b = histogram_thresholds(grey);
  EXPECT_DOUBLE_EQ(a.lower, b.lower);
  EXPECT_DOUBLE_EQ(a.upper, b.upper);
  EXPECT_LE(a.lower, a.upper);
}

// ---------------------------------------------- alg. 4.3 and 4.4 segmentations

struct EdgeStageFixture : ::testing::Test {
  cv::Mat image = uniform(100, 120, cv::Scalar(60, 60, 60));
  cv::Rect box{30, 25, 50, 40};
  CannyThresholds thresholds{40.0, 100.0};
  void SetUp() override { image(box).setTo(cv::Scalar(60, 60, 220)); }  // red block: only R differs

  // Every edge pixel lies within `slack` of the box outline.
  static void expect_on_outline(const cv::Mat& edges, const cv::Rect& box, int slack) {
    ASSERT_EQ(edges.type(), CV_8UC1);
    int count = 0;
    for (int r = 0; r < edges.rows; ++r) {
      for (int c = 0; c < edges.cols; ++c) {
        if (edges.at<uchar>(r, c) == 0) continue;
        ++count;
        EXPECT_EQ(edges.at<uchar>(r, c), 255);
        const int dx = std::min(std::abs(c - box.x), std::abs(c - (box.x + box.width - 1)));
        const int dy = std::min(std::abs(r - box.y), std::abs(r - (box.y + box.height - 1)));
        const bool inside_x = c >= box.x - slack && c <= box.x + box.width - 1 + slack;
        const bool inside_y = r >= box.y - slack && r <= box.y + box.height - 1 + slack;
        EXPECT_TRUE((dx <= slack && inside_y) || (dy <= slack && inside_x)) << r << "," << c;
      }
    }
    EXPECT_GE(count, 2 * (box.width + box.height) - 4);  // the whole outline
  }
};

TEST_F(EdgeStageFixture, LocalComplexityFindsTheColourOutlineOnly) {
  expect_on_outline(local_complexity_segmentation(image, thresholds), box, 1);
}

TEST_F(EdgeStageFixture, UnsharpFindsTheColourOutlineOnly) {
  expect_on_outline(unsharp_segmentation(image, thresholds), box, 1);
}

TEST_F(EdgeStageFixture, UniformImagesHaveNoEdges) {
  const cv::Mat flat = uniform(50, 50, cv::Scalar(90, 150, 30));
  EXPECT_EQ(cv::countNonZero(local_complexity_segmentation(flat, thresholds)), 0);
  EXPECT_EQ(cv::countNonZero(unsharp_segmentation(flat, thresholds)), 0);
}

TEST_F(EdgeStageFixture, LocalComplexityIgnoresSmoothRamps) {
  // A smooth horizontal ramp: no contour in the grey copy, so D = 0 and no edges.
  cv::Mat ramp(60, 200, CV_8UC3);
  for (int c = 0; c < ramp.cols; ++c) ramp.col(c).setTo(cv::Scalar::all(20 + c));
  EXPECT_EQ(cv::countNonZero(local_complexity_segmentation(ramp, thresholds)), 0);
}

TEST_F(EdgeStageFixture, BadThresholdsThrow) {
  expect_invalid([&] { local_complexity_segmentation(image, {-1.0, 10.0}); }, "thresholds");
  expect_invalid([&] { unsharp_segmentation(image, {20.0, 10.0}); }, "thresholds");
  expect_invalid([&] { unsharp_segmentation(image, {std::nan(""), 10.0}); }, "thresholds");
}

// -------------------------------------------------------------- fill and regions

TEST(FillRegions, ClosedOutlineIsFilledOpenLineIsDropped) {
  cv::Mat edges = cv::Mat::zeros(120, 160, CV_8UC1);
  cv::rectangle(edges, cv::Rect(20, 20, 50, 40), cv::Scalar(255), 1);            // closed
  cv::line(edges, cv::Point(100, 10), cv::Point(150, 100), cv::Scalar(255), 1);  // open
  const cv::Mat filled = fill_regions(edges);
  EXPECT_EQ(filled.at<uchar>(40, 45), 255);
  EXPECT_EQ(filled.at<uchar>(55, 125), 0);  // on the line
  EXPECT_NEAR(cv::countNonZero(filled), 50 * 40, 50 * 40 * 0.03);
  EXPECT_EQ(cv::countNonZero(filled(cv::Rect(90, 0, 70, 120))), 0);
}

TEST(FillRegions, SmallGapsAreBridged) {
  cv::Mat edges = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::rectangle(edges, cv::Rect(20, 20, 50, 50), cv::Scalar(255), 1);
  edges(cv::Rect(40, 20, 4, 1)).setTo(cv::Scalar(0));  // a 4 px gap
  EXPECT_EQ(fill_regions(edges).at<uchar>(45, 45), 255);
  ColorSegmentationConfig no_close;
  no_close.close_radius_px = 0;
  EXPECT_EQ(fill_regions(edges, no_close).at<uchar>(45, 45), 0);
}

TEST(FillRegions, RejectsWrongMaskTypes) {
  expect_invalid([] { fill_regions(cv::Mat()); }, "empty");
  expect_invalid([] { fill_regions(cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(0))); }, "CV_8UC3");
  expect_invalid([] { extract_regions(cv::Mat(4, 4, CV_16UC1, cv::Scalar::all(0))); }, "CV_16UC1");
}

TEST(ExtractRegions, PropertiesOfKnownBlobs) {
  cv::Mat mask = cv::Mat::zeros(200, 300, CV_8UC1);
  cv::rectangle(mask, cv::Rect(10, 20, 40, 30), cv::Scalar(255), cv::FILLED);
  const cv::RotatedRect tilted({200.0f, 120.0f}, {80.0f, 30.0f}, 30.0f);
  cv::Point2f corners[4];
  tilted.points(corners);
  std::vector<cv::Point> poly;
  for (const auto& p : corners) poly.emplace_back(cvRound(p.x), cvRound(p.y));
  cv::fillConvexPoly(mask, poly, cv::Scalar(255));
  cv::rectangle(mask, cv::Rect(150, 10, 5, 5), cv::Scalar(255), cv::FILLED);  // 25 px: below min area

  cv::Mat labels;
  const std::vector<ColorRegion> regions = extract_regions(mask, {}, &labels);
  ASSERT_EQ(regions.size(), 2u);
  EXPECT_EQ(regions[0].id, 1);
  EXPECT_EQ(regions[1].id, 2);
  const ColorRegion& rect = regions[0];  // scan order: the rectangle's top row comes first
  EXPECT_EQ(rect.area_px, 40 * 30);
  EXPECT_EQ(rect.bbox, cv::Rect(10, 20, 40, 30));
  EXPECT_NEAR(rect.centroid_px.x, 29.5, 1e-9);
  EXPECT_NEAR(rect.centroid_px.y, 34.5, 1e-9);
  EXPECT_FALSE(rect.contour.empty());

  const ColorRegion& rot = regions[1];
  EXPECT_NEAR(rot.centroid_px.x, 200.0, 1.0);
  EXPECT_NEAR(rot.centroid_px.y, 120.0, 1.0);
  EXPECT_NEAR(rot.area_px, 80 * 30, 80 * 30 * 0.05);
  const float long_side = std::max(rot.min_area_rect.size.width, rot.min_area_rect.size.height);
  const float short_side = std::min(rot.min_area_rect.size.width, rot.min_area_rect.size.height);
  EXPECT_NEAR(long_side, 80.0, 3.0);
  EXPECT_NEAR(short_side, 30.0, 3.0);

  ASSERT_EQ(labels.type(), CV_32SC1);
  EXPECT_EQ(labels.at<int>(30, 20), 1);
  EXPECT_EQ(labels.at<int>(120, 200), 2);
  EXPECT_EQ(labels.at<int>(12, 152), 0);  // the dropped blob
  EXPECT_EQ(cv::countNonZero(labels == 1), rect.area_px);
}

TEST(ExtractRegions, FrameFillingComponentIsBackground) {
  const cv::Mat mask(50, 50, CV_8UC1, cv::Scalar(255));
  EXPECT_TRUE(extract_regions(mask).empty());
  ColorSegmentationConfig all;
  all.max_region_area_fraction = 1.0;
  EXPECT_EQ(extract_regions(mask, all).size(), 1u);
}

TEST(SplitRegions, EdgesInsideTheForegroundSplitIt) {
  // Two touching squares: one foreground blob, with the Canny-like line between them.
  cv::Mat mask = cv::Mat::zeros(100, 160, CV_8UC1);
  mask(cv::Rect(20, 20, 100, 50)).setTo(cv::Scalar(255));
  cv::Mat edges = cv::Mat::zeros(mask.size(), CV_8UC1);
  cv::rectangle(edges, cv::Rect(20, 20, 100, 50), cv::Scalar(255), 1);
  cv::line(edges, cv::Point(70, 20), cv::Point(70, 69), cv::Scalar(255), 1);

  EXPECT_EQ(extract_regions(mask).size(), 1u);
  cv::Mat labels;
  const std::vector<ColorRegion> regions = split_regions(mask, edges, {}, &labels);
  ASSERT_EQ(regions.size(), 2u);
  // Grown back over the removed edge pixels: the two halves cover the blob.
  EXPECT_NEAR(regions[0].area_px + regions[1].area_px, 100 * 50, 100 * 50 * 0.03);
  EXPECT_NEAR(regions[0].centroid_px.x, 45.0, 1.5);
  EXPECT_NEAR(regions[1].centroid_px.x, 95.0, 1.5);
  EXPECT_NEAR(regions[0].centroid_px.y, 45.0, 1.5);
  EXPECT_EQ(cv::countNonZero((labels != 0) & (mask == 0)), 0);  // never outside the foreground

  ColorSegmentationConfig no_grow;
  no_grow.split_grow_px = 0;
  const std::vector<ColorRegion> thin = split_regions(mask, edges, no_grow);
  ASSERT_EQ(thin.size(), 2u);
  EXPECT_LT(thin[0].area_px, regions[0].area_px);

  expect_invalid([&] { split_regions(mask, cv::Mat::zeros(10, 10, CV_8UC1)); }, "size");
  expect_invalid([&] { split_regions(mask, cv::Mat()); }, "empty");
}

// ------------------------------------------------------------------- pipeline

TEST(SegmentColor, ThreeShapesOnATexturedTable) {
  const DrawnScene scene = three_shapes_scene();
  const ColorSegmentation result = segment_color(scene.image);
  ASSERT_EQ(result.regions.size(), 3u);
  for (const cv::Mat& shape : scene.masks) {
    const cv::Point2d centre = mask_centroid(shape);
    const int area = cv::countNonZero(shape);
    const auto nearest =
        std::min_element(result.regions.begin(), result.regions.end(), [&](const auto& a, const auto& b) {
          return cv::norm(a.centroid_px - centre) < cv::norm(b.centroid_px - centre);
        });
    EXPECT_LE(cv::norm(nearest->centroid_px - centre), 3.0);
    EXPECT_NEAR(nearest->area_px, area, 0.15 * area);
    EXPECT_TRUE(nearest->bbox.contains(cv::Point(cvRound(centre.x), cvRound(centre.y))));
  }
  // Intermediate images are all there and sized like the input.
  for (const cv::Mat* m :
       {&result.gamma, &result.complexity_edges, &result.unsharp_edges, &result.edges, &result.mask, &result.labels}) {
    EXPECT_EQ(m->size(), scene.image.size());
  }
  EXPECT_LE(result.thresholds.lower, result.thresholds.upper);
}

TEST(SegmentColor, WithoutSplittingEachOutlineIsOneRegion) {
  ColorSegmentationConfig config;
  config.split_at_edges = false;
  const DrawnScene scene = three_shapes_scene();
  EXPECT_EQ(segment_color(scene.image, config).regions.size(), 3u);
  // Two overlapping shapes of different colours: split by default, one region without.
  cv::Mat image = textured_table(240, 320, 5);
  cv::rectangle(image, cv::Rect(60, 60, 90, 60), cv::Scalar(40, 40, 200), cv::FILLED);
  cv::rectangle(image, cv::Rect(150, 70, 80, 70), cv::Scalar(200, 90, 30), cv::FILLED);
  EXPECT_EQ(segment_color(image, config).regions.size(), 1u);
  EXPECT_EQ(segment_color(image).regions.size(), 2u);
}

TEST(SegmentColor, BareTexturedTableGivesNoRegions) {
  EXPECT_TRUE(segment_color(textured_table(480, 640, 3)).regions.empty());
  const TabletopRenderer renderer;
  TabletopScene empty_scene;  // no objects
  EXPECT_TRUE(segment_color(renderer.render(empty_scene, 5).color).regions.empty());
}

TEST(SegmentColor, RenderedUnclutteredScenesMeetTheIssueThresholds) {
  const TabletopRenderer renderer;
  int true_positives = 0, false_positives = 0, objects = 0;
  std::vector<double> centroid_errors;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const TabletopFrame frame = renderer.render(make_uncluttered_scene(seed), seed);
    const ColorSegmentation result = segment_color(frame.color);
    for (const ObjectTruth& truth : frame.objects) objects += truth.distractor ? 0 : 1;
    for (const ColorRegion& region : result.regions) {
      const cv::Mat own = result.labels == region.id;
      bool matched = false;
      for (const ObjectTruth& truth : frame.objects) {
        const cv::Mat object = frame.labels == truth.id;
        const double iou = cv::countNonZero(own & object) / static_cast<double>(cv::countNonZero(own | object));
        if (iou >= 0.5) {
          matched = true;
          centroid_errors.push_back(cv::norm(region.centroid_px - truth.centroid_px));
        }
      }
      (matched ? true_positives : false_positives) += 1;
    }
  }
  ASSERT_GT(objects, 0);
  EXPECT_GE(true_positives / static_cast<double>(objects), 0.95);
  EXPECT_GE(true_positives / static_cast<double>(true_positives + false_positives), 0.9);
  ASSERT_FALSE(centroid_errors.empty());
  std::nth_element(centroid_errors.begin(), centroid_errors.begin() + centroid_errors.size() / 2,
                   centroid_errors.end());
  EXPECT_LE(centroid_errors[centroid_errors.size() / 2], 3.0);
}

// ----------------------------------------------------------------- randomized

TEST(SegmentColorRobustness, RandomMatsOnlyThrowDocumentedErrors) {
  std::mt19937 rng(20261214);
  const std::vector<int> depths{CV_8U, CV_8S, CV_16U, CV_16S, CV_32S, CV_32F, CV_64F};
  std::uniform_int_distribution<int> depth_pick(0, static_cast<int>(depths.size()) - 1);
  std::uniform_int_distribution<int> channels_pick(1, 4);
  std::uniform_int_distribution<int> size_pick(0, 90);
  std::uniform_int_distribution<int> pattern_pick(0, 2);
  int accepted = 0;
  for (int i = 0; i < 300; ++i) {
    // Bias towards the accepted depth so that the pipeline itself is exercised.
    const int depth = (i % 2 == 0) ? CV_8U : depths[static_cast<std::size_t>(depth_pick(rng))];
    const int type = CV_MAKETYPE(depth, channels_pick(rng));
    const int rows = size_pick(rng), cols = size_pick(rng);
    cv::Mat image(rows, cols, type);
    if (!image.empty()) {
      const int pattern = pattern_pick(rng);
      if (pattern == 0) {
        cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));
      } else if (pattern == 1) {
        image.setTo(cv::Scalar::all(static_cast<double>(rng() % 256)));
      } else {
        image.setTo(cv::Scalar::all(0));
        cv::circle(image, {cols / 2, rows / 2}, std::max(1, std::min(rows, cols) / 3), cv::Scalar::all(250), -1);
      }
    }
    const bool supported = !image.empty() && (type == CV_8UC1 || type == CV_8UC3 || type == CV_8UC4);
    try {
      const ColorSegmentation result = segment_color(image);
      ASSERT_TRUE(supported) << cv::typeToString(type) << " " << rows << "x" << cols;
      ++accepted;
      ASSERT_EQ(result.labels.size(), image.size());
      for (std::size_t k = 0; k < result.regions.size(); ++k) {
        EXPECT_EQ(result.regions[k].id, static_cast<int>(k) + 1);
        EXPECT_GE(result.regions[k].area_px, ColorSegmentationConfig{}.min_region_area_px);
      }
    } catch (const std::invalid_argument& e) {
      ASSERT_FALSE(supported) << e.what();
      const std::string what = e.what();
      EXPECT_TRUE(what.find("empty") != std::string::npos || what.find(cv::typeToString(type)) != std::string::npos)
          << what;
    }
  }
  EXPECT_GT(accepted, 100);
}

}  // namespace
}  // namespace vap::vision
