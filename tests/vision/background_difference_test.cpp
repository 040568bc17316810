#include "vision/background_difference.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {
namespace {

class BackgroundScenes : public ::testing::TestWithParam<std::uint64_t> {};

// A scene and the same camera without its objects: every object is found once,
// its blob centroid within 3 px of the ground truth.
TEST_P(BackgroundScenes, FindsObjectsAddedToAnEmptyTable) {
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(GetParam());
  TabletopScene empty = scene;
  empty.objects.clear();
  BackgroundModel model;
  model.set_background(renderer.render(empty, GetParam() * 7 + 1).color);
  const TabletopFrame f = renderer.render(scene, GetParam() * 7 + 2);
  const std::vector<Blob> blobs = model.detect(f.color);
  EXPECT_EQ(blobs.size(), f.objects.size());
  for (const ObjectTruth& o : f.objects) {
    double best = 1e9;
    for (const Blob& b : blobs)
      best = std::min(best, std::hypot(b.centroid.x - o.centroid_px.x, b.centroid.y - o.centroid_px.y));
    EXPECT_LE(best, 3.0) << "object " << o.id;
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, BackgroundScenes, ::testing::Range<std::uint64_t>(1, 11));

TEST(Background, RunningAverageAndGreyFrames) {
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(3);
  TabletopScene empty = scene;
  empty.objects.clear();
  BackgroundModel model;
  for (std::uint64_t k = 0; k < 10; ++k) model.accumulate(renderer.render(empty, k).color);
  const TabletopFrame f = renderer.render(scene, 99);
  EXPECT_EQ(model.detect(f.color).size(), f.objects.size());
  EXPECT_TRUE(model.detect(renderer.render(empty, 100).color).empty());
  // Grey frames make their own model.
  cv::Mat grey_bg, grey;
  cv::cvtColor(renderer.render(empty, 1).color, grey_bg, cv::COLOR_BGR2GRAY);
  cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  BackgroundModel grey_model;
  grey_model.set_background(grey_bg);
  EXPECT_FALSE(grey_model.detect(grey).empty());
}

TEST(Background, MinimumAreaDropsSmallBlobs) {
  cv::Mat bg(100, 100, CV_8UC3, cv::Scalar(100, 120, 140));
  cv::Mat frame = bg.clone();
  cv::rectangle(frame, cv::Rect(10, 10, 20, 20), cv::Scalar(40, 40, 200), cv::FILLED);  // 400 px
  cv::rectangle(frame, cv::Rect(60, 60, 8, 8), cv::Scalar(40, 40, 200), cv::FILLED);    // 64 px
  BackgroundModel model;
  model.set_background(bg);
  const std::vector<Blob> blobs = model.detect(frame);
  ASSERT_EQ(blobs.size(), 1u);
  EXPECT_EQ(blobs[0].bbox, cv::Rect(10, 10, 20, 20));
  EXPECT_NEAR(blobs[0].centroid.x, 19.5, 0.5);
  EXPECT_NEAR(blobs[0].centroid.y, 19.5, 0.5);
  // A uniform darkening (shadow) is not an object.
  cv::Mat shadowed = bg.clone();
  shadowed(cv::Rect(40, 0, 30, 30)) *= 0.8;
  EXPECT_TRUE(model.detect(shadowed).empty());
}

TEST(Background, RobustToBadInputs) {
  BackgroundModel model;
  EXPECT_FALSE(model.has_background());
  EXPECT_THROW(model.detect(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(0))), std::logic_error);
  EXPECT_THROW(model.set_background(cv::Mat()), std::invalid_argument);
  try {
    model.set_background(cv::Mat(10, 10, CV_16UC1, cv::Scalar(0)));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_16UC1"), std::string::npos) << e.what();
  }
  model.set_background(cv::Mat(10, 10, CV_8UC3, cv::Scalar::all(50)));
  EXPECT_THROW(model.detect(cv::Mat(20, 10, CV_8UC3, cv::Scalar::all(0))), std::invalid_argument);
  EXPECT_THROW(model.detect(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(model.detect(cv::Mat(10, 10, CV_32FC3, cv::Scalar::all(0))), std::invalid_argument);
  model.set_background(cv::Mat(1, 1, CV_8UC3, cv::Scalar::all(50)));
  EXPECT_TRUE(model.detect(cv::Mat(1, 1, CV_8UC3, cv::Scalar::all(250))).empty());  // below min area
  BackgroundConfig c;
  c.morph_kernel_px = 4;
  try {
    BackgroundModel bad(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("morph_kernel_px"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vap::vision
