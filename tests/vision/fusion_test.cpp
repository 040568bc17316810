#include "detection_summary.hpp"
#include "vision/fusion.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "vision/depth.hpp"
#include "vision/evaluation.hpp"
#include "vision/tabletop_renderer.hpp"

using namespace vap::vision;

namespace {

// A ColorSegmentation whose regions are the label values 1..max of `labels`.
ColorSegmentation patches_from(const cv::Mat& labels) {
  ColorSegmentation c;
  c.labels = labels;
  double max_value = 0.0;
  cv::minMaxLoc(labels, nullptr, &max_value);
  for (int k = 1; k <= static_cast<int>(max_value); ++k) {
    ColorRegion r;
    r.id = k;
    c.regions.push_back(r);
  }
  return c;
}

cv::Mat labels_mat(int rows = 120, int cols = 160) { return cv::Mat::zeros(rows, cols, CV_32SC1); }

void fill(cv::Mat& m, const cv::Rect& r, int v) { m(r).setTo(cv::Scalar(v)); }

}  // namespace

TEST(Fusion, TwoHalvesSplitByAnInnerEdgeAtOneDepthRegionJoin) {
  cv::Mat color = labels_mat(), depth = labels_mat();
  fill(color, {40, 40, 30, 40}, 1);  // left half
  fill(color, {72, 40, 30, 40}, 2);  // right half, a 2-px edge between
  fill(depth, {38, 38, 66, 44}, 5);  // one depth region under both
  const Fusion f = fuse(patches_from(color), depth);
  ASSERT_EQ(f.surfaces.size(), 1u);
  const FusedSurface& s = f.surfaces[0];
  EXPECT_EQ(s.patch_ids, (std::vector<int>{1, 2}));
  EXPECT_EQ(s.depth_label, 5);
  EXPECT_EQ(s.area_px, 2 * 30 * 40);
  EXPECT_EQ(s.bbox, cv::Rect(40, 40, 62, 40));
  EXPECT_NEAR(s.centroid_px.x, 70.5, 1e-9);
  EXPECT_NEAR(s.centroid_px.y, 59.5, 1e-9);
  EXPECT_TRUE(s.grasp.valid);
  // 62 x 40 box (long axis along x): the fingers close along y, 90 deg.
  EXPECT_NEAR(s.grasp.angle_deg, 90.0, 1.0);
  EXPECT_EQ(cv::countNonZero(f.labels == 1), 2 * 30 * 40);
  EXPECT_FALSE(s.contour.empty());
  EXPECT_GT(s.min_area_rect.size.area(), 0.0f);
}

TEST(Fusion, TouchingObjectsAtDifferentDepthsStayApart) {
  cv::Mat color = labels_mat(), depth = labels_mat();
  fill(color, {40, 40, 30, 40}, 1);
  fill(color, {70, 40, 30, 40}, 2);  // touching
  fill(depth, {40, 40, 29, 40}, 3);  // boundary column at x = 69 (label 0)
  fill(depth, {70, 40, 30, 40}, 4);
  const Fusion f = fuse(patches_from(color), depth);
  ASSERT_EQ(f.surfaces.size(), 2u);
  EXPECT_EQ(f.surfaces[0].patch_ids, std::vector<int>{1});
  EXPECT_EQ(f.surfaces[1].patch_ids, std::vector<int>{2});
  EXPECT_EQ(f.surfaces[0].depth_label, 3);
  EXPECT_EQ(f.surfaces[1].depth_label, 4);
}

TEST(Fusion, DistantPatchesOnOneDepthRegionStayApart) {
  cv::Mat color = labels_mat(), depth = labels_mat();
  FusionConfig config;
  config.max_depth_region_fraction = 1.0;  // let the whole-frame region join
  fill(depth, {0, 0, 160, 120}, 1);
  fill(color, {10, 10, 20, 20}, 1);
  fill(color, {100, 80, 20, 20}, 2);
  EXPECT_EQ(fuse(patches_from(color), depth, config).surfaces.size(), 2u);
}

TEST(Fusion, SupportPlaneRegionJoinsNothing) {
  cv::Mat color = labels_mat(), depth = labels_mat();
  fill(depth, {0, 0, 160, 120}, 1);  // the whole frame: the table
  fill(color, {40, 40, 30, 40}, 1);
  fill(color, {72, 40, 30, 40}, 2);
  EXPECT_EQ(fuse(patches_from(color), depth).surfaces.size(), 2u);
  FusionConfig config;
  config.max_depth_region_fraction = 1.0;  // the thesis as printed
  EXPECT_EQ(fuse(patches_from(color), depth, config).surfaces.size(), 1u);
}

TEST(Fusion, NeighbourhoodGrowsWithTheBoxAreaRatio) {
  // A box of a quarter of the image grows by 1.25 about its centre: a patch
  // 6 px away (beyond margin_px) joins; with the scaling alone it would not
  // for a small box.
  FusionConfig config;
  config.margin_px = 0.0;
  config.max_depth_region_fraction = 1.0;
  cv::Mat color = labels_mat(100, 100), depth = labels_mat(100, 100);
  fill(depth, {0, 0, 100, 100}, 1);
  fill(color, {0, 0, 50, 50}, 1);    // |B| / |C| = 0.25: N spans x in [-6.25, 56.25)
  fill(color, {55, 10, 10, 10}, 2);  // 5 px gap
  EXPECT_EQ(fuse(patches_from(color), depth, config).surfaces.size(), 1u);
  cv::Mat far_color = labels_mat(100, 100);
  fill(far_color, {0, 0, 50, 50}, 1);
  fill(far_color, {58, 10, 10, 10}, 2);  // 8 px gap: outside N(P) and N(P')
  EXPECT_EQ(fuse(patches_from(far_color), depth, config).surfaces.size(), 2u);
}

TEST(Fusion, NoDepthPassesPatchesThroughUnjoined) {
  cv::Mat color = labels_mat();
  fill(color, {40, 40, 30, 40}, 1);
  fill(color, {72, 40, 30, 40}, 2);
  const ColorSegmentation c = patches_from(color);
  for (const cv::Mat& depth : {cv::Mat(), labels_mat()}) {  // empty, and all boundary/hole
    const Fusion f = fuse(c, depth);
    ASSERT_EQ(f.surfaces.size(), 2u);
    EXPECT_EQ(f.surfaces[0].depth_label, 0);
    EXPECT_EQ(f.surfaces[1].patch_ids, std::vector<int>{2});
  }
}

TEST(Fusion, PatchWithoutADepthModeNeverJoins) {
  cv::Mat color = labels_mat(), depth = labels_mat();
  fill(color, {40, 40, 30, 40}, 1);
  fill(color, {72, 40, 30, 40}, 2);
  fill(depth, {40, 40, 30, 40}, 1);  // patch 2 lies on holes
  const Fusion f = fuse(patches_from(color), depth);
  EXPECT_EQ(f.surfaces.size(), 2u);
}

TEST(Fusion, ChainsJoinTransitively) {
  cv::Mat color = labels_mat(), depth = labels_mat();
  fill(depth, {0, 8, 160, 22}, 2);
  fill(color, {10, 10, 20, 20}, 1);
  fill(color, {32, 10, 20, 20}, 2);
  fill(color, {54, 10, 20, 20}, 3);
  fill(color, {120, 10, 20, 20}, 4);
  const Fusion f = fuse(patches_from(color), depth);
  ASSERT_EQ(f.surfaces.size(), 2u);
  EXPECT_EQ(f.surfaces[0].patch_ids, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(f.surfaces[1].patch_ids, std::vector<int>{4});
}

TEST(Fusion, EmptySegmentationGivesNoSurfaces) {
  EXPECT_TRUE(fuse(ColorSegmentation{}, cv::Mat()).surfaces.empty());
  EXPECT_TRUE(fuse(patches_from(labels_mat(1, 1)), labels_mat(1, 1)).surfaces.empty());
}

TEST(Fusion, RejectsMismatchedSizesTypesAndConfigs) {
  const ColorSegmentation c = patches_from(labels_mat(120, 160));
  try {
    fuse(c, labels_mat(100, 160));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("160x120"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("160x100"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fuse(c, cv::Mat::zeros(120, 160, CV_16UC1)), std::invalid_argument);
  ColorSegmentation bad = c;
  bad.labels = cv::Mat::zeros(120, 160, CV_8UC1);
  EXPECT_THROW(fuse(bad, cv::Mat()), std::invalid_argument);
  FusionConfig config;
  config.margin_px = -1.0;
  EXPECT_THROW(fuse(c, cv::Mat(), config), std::invalid_argument);
  config = {};
  config.min_mode_fraction = 1.5;
  EXPECT_THROW(fuse(c, cv::Mat(), config), std::invalid_argument);
  config = {};
  config.max_depth_region_fraction = 0.0;
  EXPECT_THROW(fuse(c, cv::Mat(), config), std::invalid_argument);
}

// Depth-only surfaces: a raised block colour missed becomes an object; one
// colour found (in part) is left to colour, and so are a flat sheet (under
// the least height) and the table.
TEST(Fusion, RaisedBlockThatColourMissedIsAnObjectOfItsOwn) {
  cv::Mat color = labels_mat(), depth_labels = labels_mat();
  cv::Mat depth(120, 160, CV_32FC1, cv::Scalar(0.5f));
  depth(cv::Rect(10, 10, 40, 20)).setTo(0.45f);  // missed by colour
  depth(cv::Rect(80, 10, 40, 30)).setTo(0.44f);  // found by colour, in part
  fill(color, {82, 12, 20, 26}, 1);
  depth(cv::Rect(10, 70, 50, 30)).setTo(0.498f);  // a sheet of paper, 2 mm
  depth.at<float>(100, 100) = std::numeric_limits<float>::quiet_NaN();
  Fusion f = fuse(patches_from(color), depth_labels);
  ASSERT_EQ(f.surfaces.size(), 1u);
  add_depth_only_surfaces(f, depth, 0.5);
  ASSERT_EQ(f.surfaces.size(), 2u);
  const FusedSurface& s = f.surfaces[1];
  EXPECT_EQ(s.id, 2);
  EXPECT_TRUE(s.patch_ids.empty());
  EXPECT_EQ(s.area_px, 40 * 20);
  EXPECT_EQ(s.bbox, cv::Rect(10, 10, 40, 20));
  EXPECT_NEAR(s.centroid_px.x, 29.5, 1e-9);
  EXPECT_TRUE(s.grasp.valid);
  EXPECT_NEAR(s.grasp.angle_deg, 90.0, 1.0);  // 40 x 20: the fingers close along y
  EXPECT_EQ(cv::countNonZero(f.labels == 2), 40 * 20);
  EXPECT_EQ(cv::countNonZero(f.labels == 1), 20 * 26);  // colour's object is not grown

  FusionConfig off;
  off.depth_only_surfaces = false;
  Fusion g = fuse(patches_from(color), depth_labels);
  add_depth_only_surfaces(g, depth, 0.5, off);
  EXPECT_EQ(g.surfaces.size(), 1u);
  EXPECT_THROW(add_depth_only_surfaces(g, cv::Mat::zeros(120, 160, CV_16UC1), 0.5), std::invalid_argument);
  EXPECT_THROW(add_depth_only_surfaces(g, cv::Mat::zeros(60, 80, CV_32FC1), 0.5), std::invalid_argument);
  FusionConfig bad;
  bad.depth_only_min_area_px = 0;
  EXPECT_THROW(add_depth_only_surfaces(g, depth, 0.5, bad), std::invalid_argument);
}

TEST(Fusion, RenderedSceneHalvesOfOneObjectJoin) {
  // An object whose top face carries an inner colour edge (two colours drawn
  // over one prism is not in the renderer, so paint it in): one surface.
  const TabletopRenderer renderer(RenderOptions{});
  TabletopScene scene;
  TabletopObject o;
  o.length_m = 0.12;
  o.width_m = 0.05;
  o.height_m = 0.1;
  scene.objects.push_back(o);
  TabletopFrame frame = renderer.render(scene, 3);
  const cv::Rect box = frame.objects[0].bbox;
  cv::Mat right = frame.color(cv::Rect(box.x + box.width / 2, box.y, box.width - box.width / 2, box.height));
  const cv::Mat object = frame.labels == 1;
  right.setTo(cv::Scalar(200, 120, 30), object(cv::Rect(box.x + box.width / 2, box.y, right.cols, right.rows)));
  const ColorSegmentation color = segment_color(frame.color);
  ASSERT_GE(color.regions.size(), 2u);
  const DepthSegmentation depth = segment_depth(frame.depth);
  const Fusion f = fuse(color, depth.labels);
  ASSERT_EQ(f.surfaces.size(), 1u);
  EXPECT_GE(f.surfaces[0].patch_ids.size(), 2u);
  EXPECT_LT(cv::norm(f.surfaces[0].centroid_px - frame.objects[0].centroid_px), 3.0);
}

namespace {

struct ClutterFigures {
  DetectionEval colour_only, fused;
};

ClutterFigures measure_clutter(int seeds) {
  const TabletopRenderer renderer;
  ClutterFigures figures;
  for (int seed = 1; seed <= seeds; ++seed) {
    const TabletopFrame frame =
        renderer.render(make_cluttered_scene(static_cast<std::uint64_t>(seed)), static_cast<std::uint64_t>(seed));
    const ColorSegmentation color = segment_color(frame.color);
    std::vector<Detection> colour_detections;
    for (const ColorRegion& r : color.regions) {
      colour_detections.push_back({r.id, r.centroid_px, grasp_from_contour(r.contour).angle_deg});
    }
    figures.colour_only.add(color.labels, colour_detections, frame);
    const Fusion f = fuse(color, segment_depth(frame.depth).labels);
    std::vector<Detection> fused_detections;
    for (const FusedSurface& s : f.surfaces) fused_detections.push_back({s.id, s.centroid_px, s.grasp.angle_deg});
    figures.fused.add(f.labels, fused_detections, frame);
  }
  return figures;
}

}  // namespace

TEST(Fusion, ClutteredPrecisionIsNotLowerThanColourOnly) {
  const ClutterFigures figures = measure_clutter(30);
  vap::vision::test_support::print_summary("cluttered colour-only", figures.colour_only);
  vap::vision::test_support::print_summary("cluttered fused      ", figures.fused);
  EXPECT_GE(figures.fused.precision(), figures.colour_only.precision());
}
