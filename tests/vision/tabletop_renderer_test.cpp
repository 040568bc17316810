// Synthetic tabletop: determinism, outputs, exact
// noise-free depth, ground truth against the label mask, scene modes, the grasp
// angle convention and camera roll, noise and holes.
#include "vision/tabletop_renderer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace vap::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool same_mat(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

double angle_diff_180(double a, double b) {
  double d = std::fmod(std::abs(a - b), 180.0);
  return std::min(d, 180.0 - d);
}

cv::Mat mask_of(const TabletopFrame& f, int id) { return f.labels == id; }

// Long-axis direction of a mask on screen, degrees counter-clockwise as seen
// on screen (image y points down, hence the minus sign).
double long_axis_screen_deg(const cv::Mat& mask) {
  const cv::Moments m = cv::moments(mask, true);
  const double image_angle = 0.5 * std::atan2(2.0 * m.mu11, m.mu20 - m.mu02);
  double deg = -image_angle * 180.0 / kPi;
  while (deg < 0.0) deg += 180.0;
  return std::fmod(deg, 180.0);
}

TabletopScene single_rectangle(double yaw_deg, double x = 0.0, double y = 0.0) {
  TabletopScene scene;
  scene.seed = 11;
  TabletopObject o;
  o.kind = ShapeKind::kRectangle;
  o.length_m = 0.10;
  o.width_m = 0.04;
  o.x_m = x;
  o.y_m = y;
  o.yaw_rad = yaw_deg * kPi / 180.0;
  o.height_m = 0.05;
  scene.objects.push_back(o);
  scene.camera.z_m = 0.5;
  return scene;
}

RenderOptions noise_free() {
  RenderOptions o;
  o.noise = NoiseOptions::none();
  return o;
}

struct TabletopRendererTest : ::testing::Test {
  TabletopRenderer noisy_{};
  TabletopRenderer clean_{noise_free()};
};

TEST_F(TabletopRendererTest, SameSeedGivesIdenticalScenesAndFrames) {
  for (bool cluttered : {false, true}) {
    const TabletopScene a = cluttered ? make_cluttered_scene(42) : make_uncluttered_scene(42);
    const TabletopScene b = cluttered ? make_cluttered_scene(42) : make_uncluttered_scene(42);
    ASSERT_EQ(a.objects.size(), b.objects.size());
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
      EXPECT_EQ(a.objects[i].x_m, b.objects[i].x_m);
      EXPECT_EQ(a.objects[i].yaw_rad, b.objects[i].yaw_rad);
      EXPECT_EQ(a.objects[i].height_m, b.objects[i].height_m);
      EXPECT_EQ(a.objects[i].vertices_m.size(), b.objects[i].vertices_m.size());
    }
    const TabletopFrame fa = noisy_.render(a, 3);
    const TabletopFrame fb = TabletopRenderer().render(b, 3);
    EXPECT_TRUE(same_mat(fa.color, fb.color));
    EXPECT_TRUE(same_mat(fa.depth, fb.depth));
    EXPECT_TRUE(same_mat(fa.labels, fb.labels));
  }
}

TEST_F(TabletopRendererTest, DifferentSeedsGiveDifferentScenes) {
  for (bool cluttered : {false, true}) {
    const TabletopScene a = cluttered ? make_cluttered_scene(1) : make_uncluttered_scene(1);
    const TabletopScene b = cluttered ? make_cluttered_scene(2) : make_uncluttered_scene(2);
    ASSERT_FALSE(a.objects.empty());
    ASSERT_FALSE(b.objects.empty());
    EXPECT_NE(a.objects[0].x_m, b.objects[0].x_m);
    EXPECT_FALSE(same_mat(clean_.render(a).labels, clean_.render(b).labels));
  }
}

TEST_F(TabletopRendererTest, OutputSizesAndTypes) {
  const TabletopScene scene = make_uncluttered_scene(5);
  const TabletopFrame f = noisy_.render(scene);
  EXPECT_EQ(f.color.size(), cv::Size(640, 480));
  EXPECT_EQ(f.color.type(), CV_8UC3);
  EXPECT_EQ(f.depth.size(), cv::Size(640, 480));
  EXPECT_EQ(f.depth.type(), CV_16UC1);
  EXPECT_EQ(f.labels.size(), cv::Size(640, 480));
  EXPECT_EQ(f.labels.type(), CV_16UC1);
  ASSERT_EQ(f.objects.size(), scene.objects.size());
  for (std::size_t i = 0; i < f.objects.size(); ++i) EXPECT_EQ(f.objects[i].id, static_cast<int>(i + 1));
  EXPECT_DOUBLE_EQ(f.table_distance_m, scene.camera.z_m);

  RenderOptions small = noise_free();
  small.intrinsics = {320, 240, 307.5, 307.5, 160.0, 120.0};
  const TabletopFrame g = TabletopRenderer(small).render(scene);
  EXPECT_EQ(g.color.size(), cv::Size(320, 240));
  EXPECT_EQ(g.depth.size(), cv::Size(320, 240));
}

TEST_F(TabletopRendererTest, NoiseFreeDepthIsCameraHeightMinusObjectHeight) {
  for (bool cluttered : {false, true}) {
    const TabletopScene scene = cluttered ? make_cluttered_scene(9) : make_uncluttered_scene(9);
    const TabletopFrame f = clean_.render(scene);
    const auto table_mm = static_cast<std::uint16_t>(std::lround(scene.camera.z_m * 1000.0));
    for (int v = 0; v < f.depth.rows; ++v) {
      for (int u = 0; u < f.depth.cols; ++u) {
        const std::uint16_t l = f.labels.at<std::uint16_t>(v, u);
        const std::uint16_t expected =
            l == 0
                ? table_mm
                : static_cast<std::uint16_t>(std::lround((scene.camera.z_m - scene.objects[l - 1].height_m) * 1000.0));
        ASSERT_EQ(f.depth.at<std::uint16_t>(v, u), expected) << "pixel " << u << "," << v << " label " << l;
      }
    }
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      EXPECT_DOUBLE_EQ(f.objects[i].height_m, scene.objects[i].height_m);
      EXPECT_NEAR(f.objects[i].distance_m, scene.camera.z_m - scene.objects[i].height_m, 1e-12);
    }
  }
}

TEST_F(TabletopRendererTest, GroundTruthMatchesTheLabelMask) {
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    for (bool cluttered : {false, true}) {
      const TabletopScene scene = cluttered ? make_cluttered_scene(seed) : make_uncluttered_scene(seed);
      const TabletopFrame f = noisy_.render(scene, seed);
      for (const ObjectTruth& t : f.objects) {
        const cv::Mat m = mask_of(f, t.id);
        const int area = cv::countNonZero(m);
        EXPECT_EQ(t.visible_area_px, area);
        EXPECT_LE(t.visible_area_px, t.full_area_px);
        if (area == 0) continue;
        const cv::Moments mo = cv::moments(m, true);
        EXPECT_NEAR(t.centroid_px.x, mo.m10 / mo.m00, 0.5) << "seed " << seed << " id " << t.id;
        EXPECT_NEAR(t.centroid_px.y, mo.m01 / mo.m00, 0.5) << "seed " << seed << " id " << t.id;
        EXPECT_EQ(t.bbox, cv::boundingRect(m));
        if (!cluttered) {
          // Unoccluded: the visible face is the whole face, and the rasterised
          // centroid is the exact projected area centroid.
          EXPECT_EQ(t.visible_area_px, t.full_area_px);
          EXPECT_NEAR(t.centroid_px.x, t.projected_centroid_px.x, 0.5) << "seed " << seed << " id " << t.id;
          EXPECT_NEAR(t.centroid_px.y, t.projected_centroid_px.y, 0.5) << "seed " << seed << " id " << t.id;
        }
      }
    }
  }
}

TEST_F(TabletopRendererTest, AreaMatchesThePinholeProjection) {
  const TabletopScene scene = single_rectangle(17.0, 0.03, -0.02);
  const TabletopFrame f = clean_.render(scene);
  const double scale = 615.0 / (0.5 - 0.05);
  const double expected = 0.10 * 0.04 * scale * scale;
  // Pixels whose centres lie inside the projected face: no half-pixel growth.
  EXPECT_NEAR(f.objects[0].visible_area_px, expected, 0.01 * expected);
  EXPECT_EQ(f.objects[0].visible_area_px, f.objects[0].full_area_px);
  // (0.03, -0.02) m at 0.45 m: right of and below the principal point.
  EXPECT_NEAR(f.objects[0].centroid_px.x, 320.0 + 0.03 * scale, 0.5);
  EXPECT_NEAR(f.objects[0].centroid_px.y, 240.0 + 0.02 * scale, 0.5);
}

TEST_F(TabletopRendererTest, UnclutteredObjectsAreSeparatedAndInsideTheFrame) {
  const SceneOptions defaults;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    const TabletopScene scene = make_uncluttered_scene(seed);
    EXPECT_GE(static_cast<int>(scene.objects.size()), defaults.min_objects) << "seed " << seed;
    EXPECT_LE(static_cast<int>(scene.objects.size()), defaults.max_objects) << "seed " << seed;
    EXPECT_GE(scene.camera.z_m, 0.45);
    EXPECT_LE(scene.camera.z_m, 0.6);
    const TabletopFrame f = clean_.render(scene);
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9));  // 4 px margin
    for (const ObjectTruth& t : f.objects) {
      EXPECT_FALSE(t.distractor);
      ASSERT_GT(t.visible_area_px, 0) << "seed " << seed;
      EXPECT_EQ(t.visible_area_px, t.full_area_px) << "seed " << seed << " id " << t.id;
      EXPECT_GT(t.bbox.x, 0);
      EXPECT_GT(t.bbox.y, 0);
      EXPECT_LT(t.bbox.x + t.bbox.width, f.labels.cols);
      EXPECT_LT(t.bbox.y + t.bbox.height, f.labels.rows);
      cv::Mat grown;
      cv::dilate(mask_of(f, t.id), grown, kernel);
      const cv::Mat others = (f.labels != 0) & (f.labels != t.id) & grown;
      EXPECT_EQ(cv::countNonZero(others), 0) << "seed " << seed << " id " << t.id;
    }
    for (std::size_t i = 0; i < scene.objects.size(); ++i)
      for (std::size_t j = i + 1; j < scene.objects.size(); ++j)
        EXPECT_GT(std::hypot(scene.objects[i].x_m - scene.objects[j].x_m, scene.objects[i].y_m - scene.objects[j].y_m),
                  0.03);
  }
}

TEST_F(TabletopRendererTest, ClutteredScenesHaveTouchingObjectsAndDistractors) {
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const TabletopScene scene = make_cluttered_scene(seed);
    ASSERT_TRUE(scene.cluttered);
    const TabletopFrame f = clean_.render(scene);
    int distractors = 0;
    for (const TabletopObject& o : scene.objects) {
      if (!o.distractor) continue;
      ++distractors;
      EXPECT_LT(o.height_m, 0.005);
    }
    EXPECT_GE(distractors, 1) << "seed " << seed;
    EXPECT_GE(static_cast<int>(scene.objects.size()) - distractors, 6) << "seed " << seed;
    // Some two objects share an edge (or one hides part of another) in the image.
    bool touching = false;
    for (int v = 0; v + 1 < f.labels.rows && !touching; ++v) {
      for (int u = 0; u + 1 < f.labels.cols && !touching; ++u) {
        const std::uint16_t l = f.labels.at<std::uint16_t>(v, u);
        const std::uint16_t r = f.labels.at<std::uint16_t>(v, u + 1);
        const std::uint16_t d = f.labels.at<std::uint16_t>(v + 1, u);
        touching = l != 0 && ((r != 0 && r != l) || (d != 0 && d != l));
      }
    }
    EXPECT_TRUE(touching) << "seed " << seed;
    bool occluded = false;
    for (const ObjectTruth& t : f.objects) occluded = occluded || t.visible_area_px < t.full_area_px;
    EXPECT_TRUE(occluded) << "seed " << seed;
  }
}

// Every object's outline on the table, in millimetres.
std::vector<std::vector<cv::Point2f>> outlines_mm(const TabletopScene& scene) {
  std::vector<std::vector<cv::Point2f>> outlines;
  for (const TabletopObject& o : scene.objects) {
    outlines.emplace_back();
    for (const cv::Point2d& p : object_outline_world(o))
      outlines.back().emplace_back(static_cast<float>(p.x * 1000.0), static_cast<float>(p.y * 1000.0));
  }
  return outlines;
}

// How many pickable objects stand one on another at most: an object whose
// footprint overlaps a lower one's lies one level above it (overlap measured
// by OpenCV on the outlines in millimetres, at least 1 mm^2).
int deepest_pile(const TabletopScene& scene) {
  const std::vector<std::vector<cv::Point2f>> outlines = outlines_mm(scene);
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < scene.objects.size(); ++i)
    if (!scene.objects[i].distractor) order.push_back(i);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return scene.objects[a].height_m < scene.objects[b].height_m; });
  std::vector<int> level(scene.objects.size(), 0);
  int deepest = 0;
  for (std::size_t n = 0; n < order.size(); ++n) {
    const std::size_t i = order[n];
    level[i] = 1;
    for (std::size_t m = 0; m < n; ++m) {
      std::vector<cv::Point2f> both;
      if (scene.objects[order[m]].height_m < scene.objects[i].height_m &&
          cv::intersectConvexConvex(outlines[i], outlines[order[m]], both) > 1.0f)
        level[i] = std::max(level[i], level[order[m]] + 1);
    }
    deepest = std::max(deepest, level[i]);
  }
  return deepest;
}

// Thesis §6.1: objects in contact and overlapping, no towers. The bound is
// what keeps them out: without it (8 levels) most scenes have piles of three.
TEST_F(TabletopRendererTest, ClutteredPilesStandAtMostTheConfiguredLevelsHigh) {
  int stacked = 0;
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const int deepest = deepest_pile(make_cluttered_scene(seed));
    EXPECT_LE(deepest, 2) << "seed " << seed;
    stacked += deepest == 2 ? 1 : 0;
  }
  EXPECT_GE(stacked, 25);  // an object lies on another in most scenes
  SceneOptions flat;
  flat.clutter_max_levels = 1;
  SceneOptions towers;
  towers.clutter_max_levels = 8;
  int tall = 0;
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    EXPECT_EQ(deepest_pile(make_cluttered_scene(seed, flat)), 1) << "seed " << seed;
    tall += deepest_pile(make_cluttered_scene(seed, towers)) >= 3 ? 1 : 0;
  }
  EXPECT_GE(tall, 15);
}

// Objects that neither overlap nor touch another pickable object (outlines in
// millimetres, intersections under 1 mm^2 do not count).
int lone_objects(const TabletopScene& scene) {
  const std::vector<std::vector<cv::Point2f>> outlines = outlines_mm(scene);
  int lone = 0;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    if (scene.objects[i].distractor) continue;
    bool alone = true;
    for (std::size_t j = 0; j < scene.objects.size() && alone; ++j) {
      std::vector<cv::Point2f> both;
      alone =
          j == i || scene.objects[j].distractor || cv::intersectConvexConvex(outlines[i], outlines[j], both) <= 1.0f;
    }
    lone += alone ? 1 : 0;
  }
  return lone;
}

// The density knob: with no new heaps every object leans on another (all but
// a rare polygon, whose inscribed circle is smaller than the generator's
// min(length, width) reach assumes); the more new heaps, the more objects
// stand apart.
TEST_F(TabletopRendererTest, NewHeapProbabilitySetsHowManyClutteredObjectsStandApart) {
  auto lone_over_seeds = [](double p) {
    SceneOptions o;
    o.clutter_new_heap_probability = p;
    int lone = 0;
    for (std::uint64_t seed = 0; seed < 30; ++seed) lone += lone_objects(make_cluttered_scene(seed, o));
    return lone;
  };
  const int none = lone_over_seeds(0.0);
  const int some = lone_over_seeds(0.2);
  const int many = lone_over_seeds(0.6);
  std::printf("lone objects in 30 cluttered scenes: %d / %d / %d at 0 / 0.2 / 0.6 new heaps\n", none, some, many);
  EXPECT_LE(none, 3);
  EXPECT_GT(some, none);
  EXPECT_GT(many, some);
}

TEST_F(TabletopRendererTest, GraspAngleClosesAcrossTheShortSideCounterClockwiseOnScreen) {
  // Long side along world x (= image +x at roll 0): the fingers close
  // vertically on screen.
  EXPECT_NEAR(grasp_angle_deg(single_rectangle(0.0).objects[0], 0.0), 90.0, 1e-9);
  // Yaw 30 degrees towards world +y, i.e. up on screen: long axis at 30
  // degrees counter-clockwise on screen, the closing line at 120.
  const TabletopScene scene = single_rectangle(30.0);
  const TabletopFrame f = clean_.render(scene);
  EXPECT_NEAR(f.objects[0].grasp_angle_deg, 120.0, 1e-9);
  const double long_axis = long_axis_screen_deg(mask_of(f, 1));
  EXPECT_NEAR(angle_diff_180(long_axis, 30.0), 0.0, 0.5);
  // The right end of the rectangle is higher on screen (smaller v).
  const cv::Mat m = mask_of(f, 1);
  cv::Point right(-1, 0);
  for (int v = 0; v < m.rows; ++v)
    for (int u = 0; u < m.cols; ++u)
      if (m.at<uchar>(v, u) != 0 && u > right.x) right = {u, v};
  EXPECT_LT(right.y, f.objects[0].centroid_px.y);
  // Width along the short side: length 0.10 vs width 0.04, swapped sides.
  TabletopObject narrow = scene.objects[0];
  narrow.length_m = 0.04;
  narrow.width_m = 0.10;
  EXPECT_NEAR(grasp_angle_deg(narrow, 0.0), 30.0, 1e-9);
  // A polygon: the same rectangle as four vertices.
  TabletopObject poly = scene.objects[0];
  poly.kind = ShapeKind::kPolygon;
  poly.vertices_m = {{-0.05, -0.02}, {0.05, -0.02}, {0.05, 0.02}, {-0.05, 0.02}};
  EXPECT_NEAR(grasp_angle_deg(poly, 0.0), 120.0, 1e-9);
  // The angle is in [0, 180).
  EXPECT_NEAR(grasp_angle_deg(single_rectangle(100.0).objects[0], 0.0), 10.0, 1e-9);
}

TEST_F(TabletopRendererTest, GraspAngleAgreesWithTheMaskForGeneratedObjects) {
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    const TabletopScene scene = make_uncluttered_scene(seed);
    const TabletopFrame f = clean_.render(scene);
    for (const ObjectTruth& t : f.objects) {
      if (t.kind == ShapeKind::kPolygon) continue;  // principal axes need not be the least-width direction
      EXPECT_LT(angle_diff_180(long_axis_screen_deg(mask_of(f, t.id)) + 90.0, t.grasp_angle_deg), 3.0)
          << "seed " << seed << " id " << t.id;
    }
  }
}

TEST_F(TabletopRendererTest, CameraRollRotatesTheImage) {
  const TabletopScene scene = make_uncluttered_scene(21);
  const TabletopFrame f0 = clean_.render(scene);
  CameraPose rolled = scene.camera;
  rolled.roll_rad = 25.0 * kPi / 180.0;
  const TabletopFrame f1 = clean_.render(scene, rolled);
  ASSERT_EQ(f0.objects.size(), f1.objects.size());
  for (std::size_t i = 0; i < f0.objects.size(); ++i) {
    EXPECT_LT(angle_diff_180(f1.objects[i].grasp_angle_deg, f0.objects[i].grasp_angle_deg - 25.0), 1e-9);
    // Centroids turn by -roll on screen about the principal point.
    const cv::Point2d p0 = f0.objects[i].projected_centroid_px - cv::Point2d(320.0, 240.0);
    const cv::Point2d p1 = f1.objects[i].projected_centroid_px - cv::Point2d(320.0, 240.0);
    const double a0 = std::atan2(-p0.y, p0.x);
    const double a1 = std::atan2(-p1.y, p1.x);
    EXPECT_NEAR(std::remainder(a1 - a0 + rolled.roll_rad, 2.0 * kPi), 0.0, 1e-9);
    EXPECT_NEAR(std::hypot(p0.x, p0.y), std::hypot(p1.x, p1.y), 1e-9);
  }
  // Roll 90 degrees: world +x appears pointing down on screen.
  CameraPose quarter;
  quarter.z_m = 0.5;
  quarter.roll_rad = kPi / 2.0;
  const TabletopFrame f2 = clean_.render(single_rectangle(0.0, 0.08, 0.0), quarter);
  EXPECT_NEAR(f2.objects[0].centroid_px.x, 320.0, 0.5);
  EXPECT_GT(f2.objects[0].centroid_px.y, 300.0);
  EXPECT_NEAR(f2.objects[0].grasp_angle_deg, 0.0, 1e-9);
  EXPECT_NEAR(angle_diff_180(long_axis_screen_deg(mask_of(f2, 1)), 90.0), 0.0, 0.5);
}

TEST_F(TabletopRendererTest, HolesAppearOnlyWhenEnabled) {
  const TabletopScene scene = make_cluttered_scene(4);
  EXPECT_EQ(cv::countNonZero(clean_.render(scene).depth == 0), 0);

  RenderOptions no_holes;
  no_holes.noise.depth_hole_count = 0;
  EXPECT_EQ(cv::countNonZero(TabletopRenderer(no_holes).render(scene).depth == 0), 0);

  const TabletopFrame holes = noisy_.render(scene);
  EXPECT_GT(cv::countNonZero(holes.depth == 0), 0);
  // Holes are in the depth only.
  EXPECT_TRUE(same_mat(holes.labels, clean_.render(scene).labels));
}

TEST_F(TabletopRendererTest, NoiseIsSeededAndOffInTheNoiseFreeSetting) {
  const TabletopScene scene = make_uncluttered_scene(8);
  const TabletopFrame a = noisy_.render(scene, 1);
  const TabletopFrame b = noisy_.render(scene, 2);
  EXPECT_FALSE(same_mat(a.color, b.color));
  EXPECT_FALSE(same_mat(a.depth, b.depth));
  EXPECT_TRUE(same_mat(a.labels, b.labels));
  EXPECT_TRUE(same_mat(clean_.render(scene, 1).color, clean_.render(scene, 2).color));
  EXPECT_TRUE(same_mat(clean_.render(scene, 1).depth, clean_.render(scene, 2).depth));

  // Default noise is moderate: depth within a few mm of the clean value away from holes.
  const TabletopFrame c = clean_.render(scene, 1);
  cv::Mat diff;
  cv::absdiff(a.depth, c.depth, diff);
  diff.setTo(0, a.depth == 0);
  double max_diff = 0.0;
  cv::minMaxLoc(diff, nullptr, &max_diff);
  EXPECT_GT(max_diff, 0.0);
  EXPECT_LT(max_diff, 10.0);
  cv::Mat cdiff;
  cv::absdiff(a.color, c.color, cdiff);
  const cv::Scalar mean = cv::mean(cdiff);
  EXPECT_GT(mean[1], 0.5);
  EXPECT_LT(mean[1], 8.0);
}

TEST(TabletopOptionsTest, InvalidOptionsNameTheKey) {
  RenderOptions r;
  r.noise.color_sigma = -1.0;
  try {
    TabletopRenderer bad(r);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("noise.color_sigma"), std::string::npos);
  }
  SceneOptions s;
  s.min_objects = 7;
  s.max_objects = 3;
  EXPECT_THROW(make_uncluttered_scene(1, s), std::invalid_argument);
  auto expect_cluttered_refused = [](const SceneOptions& o, const std::string& key) {
    try {
      make_cluttered_scene(1, o);
      ADD_FAILURE() << "expected std::invalid_argument for " << key;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  SceneOptions no_levels;
  no_levels.clutter_max_levels = 0;
  expect_cluttered_refused(no_levels, "clutter_max_levels");
  SceneOptions heaps;
  heaps.clutter_new_heap_probability = 1.5;
  expect_cluttered_refused(heaps, "clutter_new_heap_probability");
  TabletopScene scene = single_rectangle(0.0);
  scene.objects[0].height_m = 0.6;
  EXPECT_THROW(TabletopRenderer().render(scene), std::invalid_argument);
}

TEST(TabletopProjectionTest, PinholeAndAxes) {
  const CameraIntrinsics k;
  CameraPose cam;
  cam.z_m = 0.5;
  const cv::Point2d c = project_to_image({0.0, 0.0, 0.0}, cam, k);
  EXPECT_DOUBLE_EQ(c.x, 320.0);
  EXPECT_DOUBLE_EQ(c.y, 240.0);
  const cv::Point2d px = project_to_image({0.1, 0.0, 0.0}, cam, k);
  EXPECT_NEAR(px.x, 320.0 + 615.0 * 0.2, 1e-9);  // world +x -> image +x
  const cv::Point2d py = project_to_image({0.0, 0.1, 0.0}, cam, k);
  EXPECT_NEAR(py.y, 240.0 - 615.0 * 0.2, 1e-9);  // world +y -> up on screen
  const cv::Point2d top = project_to_image({0.1, 0.0, 0.25}, cam, k);
  EXPECT_NEAR(top.x, 320.0 + 615.0 * 0.4, 1e-9);  // closer is larger
}

}  // namespace
}  // namespace vap::vision
