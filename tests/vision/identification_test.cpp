#include "vision/identification.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {
namespace {

struct Named {
  std::string id;
  cv::Vec3b bgr;
};

const std::vector<Named> kKnown = {
    {"red", {40, 40, 200}},     {"green", {60, 165, 60}},   {"blue", {190, 95, 30}},
    {"yellow", {40, 205, 225}}, {"purple", {150, 60, 135}}, {"white", {235, 235, 235}},
};

// One object per colour in a row across the table, seen from straight above.
TabletopScene row_scene(const std::vector<cv::Vec3b>& colours, double yaw_rad, double shift_m) {
  TabletopScene scene;
  const double step = 0.055;
  const double x0 = -0.5 * step * static_cast<double>(colours.size() - 1);
  for (std::size_t i = 0; i < colours.size(); ++i) {
    TabletopObject o;
    o.length_m = 0.045;
    o.width_m = 0.03;
    o.color_bgr = colours[i];
    o.x_m = x0 + step * static_cast<double>(i) + shift_m;
    o.y_m = (i % 2 == 0 ? 0.05 : -0.05) + shift_m;
    o.yaw_rad = yaw_rad + 0.4 * static_cast<double>(i);
    scene.objects.push_back(o);
  }
  scene.camera.z_m = 0.5;
  return scene;
}

cv::Vec3b jittered(const cv::Vec3b& c, int d) {
  return {cv::saturate_cast<uchar>(c[0] + d), cv::saturate_cast<uchar>(c[1] - d), cv::saturate_cast<uchar>(c[2] + d)};
}

struct IdentificationFixture : ::testing::Test {
  TabletopRenderer renderer;
  ObjectIdentifier identifier;

  void SetUp() override {
    std::vector<cv::Vec3b> colours;
    for (const Named& n : kKnown) colours.push_back(n.bgr);
    const TabletopFrame f = renderer.render(row_scene(colours, 0.0, 0.0), 1);
    for (std::size_t i = 0; i < kKnown.size(); ++i) {
      const cv::Mat mask = f.labels == static_cast<int>(i + 1);
      identifier.add_reference(kKnown[i].id, f.color, mask);
    }
  }
};

TEST_F(IdentificationFixture, PicksTheRightReferenceFromABox) {
  // Another view: other poses, colours jittered, noise; the query is the
  // object's box (table pixels included), as from a detector.
  std::vector<cv::Vec3b> colours;
  for (std::size_t i = 0; i < kKnown.size(); ++i) colours.push_back(jittered(kKnown[i].bgr, i % 2 == 0 ? 10 : -10));
  const TabletopScene scene = row_scene(colours, 1.0, 0.01);
  const TabletopFrame f = renderer.render(scene, 2);
  for (std::size_t i = 0; i < kKnown.size(); ++i) {
    const IdentificationResult r = identifier.identify(f.color, f.objects[i].bbox);
    EXPECT_TRUE(r.known) << kKnown[i].id << " score " << r.score;
    EXPECT_EQ(r.id, kKnown[i].id) << "score " << r.score << " best " << r.best_id;
  }
}

TEST_F(IdentificationFixture, PicksTheRightReferenceFromAMask) {
  std::vector<cv::Vec3b> colours;
  for (const Named& n : kKnown) colours.push_back(n.bgr);
  const TabletopFrame g = renderer.render(row_scene(colours, 2.0, -0.02), 4);
  for (std::size_t i = 0; i < kKnown.size(); ++i) {
    const IdentificationResult r = identifier.identify(g.color, {}, g.labels == static_cast<int>(i + 1));
    EXPECT_EQ(r.id, kKnown[i].id) << "score " << r.score;
  }
}

TEST_F(IdentificationFixture, SaysUnknownForAnUnseenColour) {
  const std::vector<cv::Vec3b> unseen = {{205, 190, 50} /* cyan */, {30, 120, 240} /* orange */};
  const TabletopFrame f = renderer.render(row_scene(unseen, 0.3, 0.0), 5);
  for (std::size_t i = 0; i < unseen.size(); ++i) {
    const IdentificationResult r = identifier.identify(f.color, f.objects[i].bbox);
    EXPECT_FALSE(r.known) << "matched " << r.best_id << " score " << r.score;
    EXPECT_EQ(r.id, kUnknownObjectId);
    EXPECT_FALSE(r.best_id.empty());
  }
}

TEST_F(IdentificationFixture, OtherComparisonMethods) {
  std::vector<cv::Vec3b> colours;
  for (const Named& n : kKnown) colours.push_back(n.bgr);
  const TabletopFrame f = renderer.render(row_scene(colours, 0.7, 0.0), 6);
  for (int method : {cv::HISTCMP_CORREL, cv::HISTCMP_INTERSECT, cv::HISTCMP_CHISQR_ALT}) {
    IdentificationConfig c;
    c.method = method;
    c.threshold = method == cv::HISTCMP_CHISQR_ALT ? 1.0 : 0.3;
    ObjectIdentifier id(c);
    for (std::size_t i = 0; i < kKnown.size(); ++i) {
      id.add_reference(kKnown[i].id, f.color, f.labels == static_cast<int>(i + 1));
    }
    for (std::size_t i = 0; i < kKnown.size(); ++i) {
      const IdentificationResult r = id.identify(f.color, f.objects[i].bbox);
      EXPECT_EQ(r.best_id, kKnown[i].id) << "method " << method << " score " << r.score << " best " << r.best_id;
    }
  }
}

TEST(Identification, RobustToBadInputs) {
  ObjectIdentifier id;
  const cv::Mat img(40, 40, CV_8UC3, cv::Scalar(40, 40, 200));
  EXPECT_EQ(id.identify(img).id, kUnknownObjectId);  // no references
  id.add_reference("red", img);
  EXPECT_EQ(id.identify(img).id, "red");
  EXPECT_THROW(id.identify(cv::Mat()), std::invalid_argument);
  try {
    id.identify(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_8UC1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(id.identify(img, {}, cv::Mat(10, 10, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(id.add_reference("", img), std::invalid_argument);
  EXPECT_THROW(id.add_reference("black", cv::Mat(5, 5, CV_8UC3, cv::Scalar::all(0))), std::invalid_argument);
  EXPECT_FALSE(id.identify(img, cv::Rect(100, 100, 5, 5)).known);                 // outside
  EXPECT_FALSE(id.identify(cv::Mat(1, 1, CV_8UC3, cv::Scalar::all(0))).known);    // 1x1, nothing usable
  EXPECT_NO_THROW(id.identify(cv::Mat(1, 1, CV_8UC3, cv::Scalar(40, 40, 200))));  // 1x1
  IdentificationConfig c;
  c.method = 9;
  try {
    ObjectIdentifier bad(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("method"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vap::vision
