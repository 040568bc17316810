#include "vision/pipeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>

#include "detection_summary.hpp"
#include "vision/evaluation.hpp"
#include "vision/tabletop_renderer.hpp"

using namespace vap::vision;

namespace {

DetectionEval evaluate(const VisionResult& result, const TabletopFrame& frame, DetectionEval& eval) {
  std::vector<Detection> found;
  for (const DetectedObject& o : result.objects) found.push_back({o.id, o.centroid_px, o.grasp_angle_deg});
  eval.add(result.labels, found, frame);
  return eval;
}

}  // namespace

TEST(Pipeline, RenderedUnclutteredScenesMeetTheIssueThresholds) {
  const TabletopRenderer renderer;  // default noise on
  VisionPipeline pipeline;
  VisionPipelineConfig colour_only_config;
  colour_only_config.use_depth = false;
  VisionPipeline colour_only(colour_only_config);
  DetectionEval fused, colour;
  double worst_plane_error = 0.0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const TabletopFrame frame = renderer.render(make_uncluttered_scene(seed), seed);
    const VisionResult result = pipeline.process(frame.color, frame.depth);
    EXPECT_TRUE(result.used_depth);
    evaluate(result, frame, fused);
    evaluate(colour_only.process(frame.color, frame.depth), frame, colour);
    ASSERT_TRUE(result.distances.plane_m.has_value()) << "seed " << seed;
    worst_plane_error = std::max(worst_plane_error, std::abs(*result.distances.plane_m - frame.table_distance_m));
    EXPECT_TRUE(result.distances.center_m && result.distances.left_m && result.distances.right_m);
    EXPECT_GT(result.timings.color_ms, 0.0);
    EXPECT_GT(result.timings.depth_ms, 0.0);
    EXPECT_GE(result.timings.total_ms, std::max(result.timings.color_ms, result.timings.depth_ms));  // may overlap
    EXPECT_EQ(result.processing_scale, 1.0);
  }
  vap::vision::test_support::print_summary("uncluttered fused      ", fused);
  vap::vision::test_support::print_summary("uncluttered colour-only", colour);
  std::printf("uncluttered worst plane error %.4f m\n", worst_plane_error);
  ASSERT_GT(fused.objects, 0);
  EXPECT_GE(fused.recall(), 0.95);
  EXPECT_GE(fused.precision(), 0.9);
  EXPECT_LE(fused.median_centroid_error(), 3.0);
  EXPECT_LE(fused.median_angle_error(), 5.0);
  EXPECT_LE(worst_plane_error, 0.02);
}

// A 1280x720 frame is segmented at about 640x480 (max_processing_pixels) and
// every result comes back in frame pixels: the same accuracy thresholds hold
// against the full-size ground truth, and the label image has the frame size.
TEST(Pipeline, LargeFramesAreProcessedDownscaledWithResultsInFramePixels) {
  RenderOptions options;
  options.intrinsics.width = 1280;
  options.intrinsics.height = 720;
  options.intrinsics.fx = options.intrinsics.fy = 1230.0;
  options.intrinsics.cx = 640.0;
  options.intrinsics.cy = 360.0;
  SceneOptions scene_options;
  scene_options.intrinsics = options.intrinsics;
  const TabletopRenderer renderer(options);
  VisionPipeline pipeline;
  DetectionEval eval;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const TabletopFrame frame = renderer.render(make_uncluttered_scene(seed, scene_options), seed);
    const VisionResult result = pipeline.process(frame.color, frame.depth);
    EXPECT_NEAR(result.processing_scale, std::sqrt(640.0 * 480.0 / (1280.0 * 720.0)), 1e-9);
    ASSERT_EQ(result.labels.size(), frame.color.size());
    for (const DetectedObject& o : result.objects) {
      EXPECT_TRUE(o.bbox.contains(cv::Point(cvRound(o.centroid_px.x), cvRound(o.centroid_px.y))));
      EXPECT_NEAR(o.grasp.center.x, o.min_area_rect.center.x, 0.01 * frame.color.cols);
      // The area is the label image's pixel count, to within the rescaling.
      EXPECT_NEAR(cv::countNonZero(result.labels == o.id), o.area_px, 0.05 * o.area_px + 20);
    }
    evaluate(result, frame, eval);
  }
  vap::vision::test_support::print_summary("uncluttered 1280x720   ", eval);
  ASSERT_GT(eval.objects, 0);
  EXPECT_GE(eval.recall(), 0.95);
  EXPECT_GE(eval.precision(), 0.9);
  EXPECT_LE(eval.median_centroid_error(), 3.0);
  EXPECT_LE(eval.median_angle_error(), 5.0);
}

// The two segmentation tasks give the same result whether they run
// concurrently or one after the other, and errors raised inside a task reach
// the caller.
TEST(Pipeline, ParallelStagesChangeNothingButTheTimings) {
  const TabletopRenderer renderer;
  VisionPipelineConfig sequential_config;
  sequential_config.parallel_stages = false;
  VisionPipeline parallel, sequential(sequential_config);
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const TabletopFrame frame = renderer.render(make_cluttered_scene(seed), seed);
    const VisionResult a = parallel.process(frame.color, frame.depth);
    const VisionResult b = sequential.process(frame.color, frame.depth);
    ASSERT_EQ(a.objects.size(), b.objects.size());
    for (std::size_t i = 0; i < a.objects.size(); ++i) {
      EXPECT_EQ(a.objects[i].bbox, b.objects[i].bbox);
      EXPECT_EQ(a.objects[i].patch_ids, b.objects[i].patch_ids);
    }
    EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0);
    EXPECT_EQ(a.distances.plane_m, b.distances.plane_m);
  }
  const cv::Mat color(48, 64, CV_8UC3, cv::Scalar(90, 120, 150));
  const cv::Mat wrong_depth(48, 64, CV_8UC3, cv::Scalar::all(1));
  try {
    parallel.process(color, wrong_depth);
    ADD_FAILURE() << "a CV_8UC3 depth frame was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_8UC3"), std::string::npos) << e.what();
  }
}

TEST(Pipeline, ProcessingConfigValidationNamesTheKey) {
  const auto rejected = [](const std::function<void(VisionPipelineConfig&)>& edit, const std::string& key) {
    VisionPipelineConfig c;
    edit(c);
    try {
      c.validate();
      ADD_FAILURE() << "accepted a bad " << key;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  rejected([](VisionPipelineConfig& c) { c.max_processing_pixels = -1; }, "max_processing_pixels");
  for (const double bad : {0.0, -0.5, 1.5, std::nan("")}) {
    rejected([bad](VisionPipelineConfig& c) { c.depth_segmentation_scale = bad; }, "depth_segmentation_scale");
  }
}

TEST(Pipeline, ClutteredFiguresAreMeasured) {
  const TabletopRenderer renderer;
  VisionPipeline pipeline;
  VisionPipelineConfig colour_only_config;
  colour_only_config.use_depth = false;
  VisionPipeline colour_only(colour_only_config);
  DetectionEval fused, colour;
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    const TabletopFrame frame = renderer.render(make_cluttered_scene(seed), seed);
    evaluate(pipeline.process(frame.color, frame.depth), frame, fused);
    evaluate(colour_only.process(frame.color), frame, colour);
  }
  vap::vision::test_support::print_summary("cluttered fused      ", fused);
  vap::vision::test_support::print_summary("cluttered colour-only", colour);
  EXPECT_GE(fused.precision(), colour.precision());  // measured, only "not lower" is asserted
}

// Every detected object carries its height above the table (the HUD's
// label), measured against the rendered truth: the top face under its
// centroid, in cluttered scenes with stacked objects and flat sheets.
TEST(Pipeline, ObjectsCarryTheirHeightAboveTheTable) {
  const TabletopRenderer renderer;
  VisionPipeline pipeline;
  int on_a_top = 0, within_5mm = 0, flat_sheets = 0, flat_read_flat = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const TabletopFrame frame = renderer.render(make_cluttered_scene(seed), seed);
    const VisionResult result = pipeline.process(frame.color, frame.depth);
    for (const DetectedObject& o : result.objects) {
      const int label = frame.labels.at<std::uint16_t>(cv::Point(cvRound(o.centroid_px.x), cvRound(o.centroid_px.y)));
      if (label == 0) continue;  // the centroid falls between tops: no truth to compare with
      ASSERT_TRUE(o.height_m.has_value()) << "seed " << seed << " object " << o.id;
      const ObjectTruth& truth = frame.objects[static_cast<std::size_t>(label - 1)];
      ++on_a_top;
      within_5mm += std::abs(*o.height_m - (frame.table_distance_m - truth.distance_m)) <= 0.005 ? 1 : 0;
      if (truth.distractor) {
        ++flat_sheets;
        flat_read_flat += *o.height_m < 0.01 ? 1 : 0;
      }
    }
  }
  std::printf("object heights: %d of %d within 5 mm; %d of %d sheets under 1 cm\n", within_5mm, on_a_top,
              flat_read_flat, flat_sheets);
  ASSERT_GT(on_a_top, 50);
  EXPECT_GE(within_5mm, 0.9 * on_a_top);
  ASSERT_GT(flat_sheets, 0);
  EXPECT_EQ(flat_read_flat, flat_sheets);
  // Without depth there is no height to show.
  const TabletopFrame frame = renderer.render(make_cluttered_scene(1), 1);
  for (const DetectedObject& o : pipeline.process(frame.color, cv::Mat()).objects) EXPECT_FALSE(o.height_m.has_value());
}

TEST(Pipeline, WithoutDepthTheColourPatchesAreTheObjects) {
  const TabletopRenderer renderer;
  const TabletopFrame frame = renderer.render(make_uncluttered_scene(4), 4);
  VisionPipeline pipeline;
  const VisionResult result = pipeline.process(frame.color);
  EXPECT_FALSE(result.used_depth);
  EXPECT_FALSE(result.distances.plane_m.has_value());
  EXPECT_FALSE(result.distances.center_m.has_value());
  EXPECT_EQ(result.timings.depth_ms, 0.0);
  EXPECT_EQ(result.objects.size(), segment_color(frame.color).regions.size());
  for (const DetectedObject& o : result.objects) {
    EXPECT_EQ(o.patch_ids.size(), 1u);
    EXPECT_GE(o.grasp_angle_deg, 0.0);
    EXPECT_LT(o.grasp_angle_deg, 180.0);
    EXPECT_TRUE(o.bbox.contains(cv::Point(cvRound(o.centroid_px.x), cvRound(o.centroid_px.y))));
  }
}

TEST(Pipeline, SelectTargetTracksTheClickedObjectThroughMotion) {
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(6);
  VisionPipeline pipeline;
  EXPECT_FALSE(pipeline.select_target({10, 10}).has_value());  // nothing processed yet
  TabletopFrame frame = renderer.render(scene, 1);
  const VisionResult first = pipeline.process(frame.color, frame.depth);
  EXPECT_FALSE(first.target.has_value());
  const ObjectTruth& truth = frame.objects[0];
  const std::optional<TargetSelection> selected =
      pipeline.select_target(cv::Point(cvRound(truth.centroid_px.x) + 3, cvRound(truth.centroid_px.y) - 2));
  ASSERT_TRUE(selected.has_value());
  ASSERT_FALSE(selected->is_point());
  const DetectedObject& chosen = first.objects[static_cast<std::size_t>(selected->object_id - 1)];
  EXPECT_LT(cv::norm(chosen.centroid_px - truth.centroid_px), 3.0);
  EXPECT_TRUE(pipeline.has_target());
  CameraPose camera = scene.camera;
  for (int k = 1; k <= 6; ++k) {
    camera.x_m += 0.004;
    camera.y_m -= 0.003;
    frame = renderer.render(scene, camera, static_cast<std::uint64_t>(k + 1));
    const VisionResult r = pipeline.process(frame.color, frame.depth);
    ASSERT_TRUE(r.target.has_value());
    EXPECT_FALSE(r.target->track.lost) << "frame " << k;
    EXPECT_LT(cv::norm(r.target->track.center - frame.objects[0].centroid_px), 5.0) << "frame " << k;
    EXPECT_GT(r.target->object_id, 0);
    EXPECT_GE(r.timings.tracking_ms, 0.0);
  }
  pipeline.clear_target();
  EXPECT_FALSE(pipeline.has_target());
  EXPECT_FALSE(pipeline.process(frame.color, frame.depth).target.has_value());
}

namespace {

// Intersection over union of two boxes.
double iou(const cv::Rect& a, const cv::Rect& b) {
  const double inter = (a & b).area();
  return inter / (a.area() + b.area() - inter);
}

cv::Point pixel(const cv::Point2d& p) { return {cvRound(p.x), cvRound(p.y)}; }

}  // namespace

TEST(Pipeline, ClickOnAnUndetectedObjectSelectsTheRegionAroundThePoint) {
  // Colour segmentation that finds nothing: every object is undetected.
  VisionPipelineConfig config;
  config.color.min_region_area_px = 100000000;
  VisionPipeline pipeline(config);
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(6);
  TabletopFrame frame = renderer.render(scene, 1);
  ASSERT_TRUE(pipeline.process(frame.color).objects.empty());
  ASSERT_FALSE(frame.objects.empty());
  const ObjectTruth truth = frame.objects[0];
  const std::optional<TargetSelection> selection = pipeline.select_target(pixel(truth.centroid_px));
  ASSERT_TRUE(selection.has_value());
  EXPECT_TRUE(selection->is_point());
  EXPECT_EQ(selection->object_id, 0);
  // The grown region is the clicked object's top face, not a speck or the table.
  EXPECT_TRUE(cv::Rect2d(truth.bbox).contains(selection->center_px));
  EXPECT_GT(iou(selection->box, truth.bbox), 0.6) << selection->box << " vs " << truth.bbox;
  EXPECT_GT(selection->area_px, truth.visible_area_px / 2);
  EXPECT_LT(selection->area_px, 2 * truth.visible_area_px);
  ASSERT_TRUE(pipeline.has_target());
  // The tracker follows the object from the point selection.
  CameraPose camera = scene.camera;
  for (int k = 1; k <= 6; ++k) {
    camera.x_m += 0.004;
    camera.y_m -= 0.003;
    frame = renderer.render(scene, camera, static_cast<std::uint64_t>(k + 1));
    const VisionResult r = pipeline.process(frame.color);
    ASSERT_TRUE(r.target.has_value());
    EXPECT_FALSE(r.target->track.lost) << "frame " << k;
    EXPECT_LT(cv::norm(r.target->track.center - frame.objects[0].centroid_px), 5.0) << "frame " << k;
  }
}

TEST(Pipeline, ClickFarFromEveryDetectedBoxIsAPointSelection) {
  // A large object that is detected and a small one that segmentation drops
  // (below min_region_area_px): a click on the small one is far from every
  // detected box. Before point selections it picked the large object.
  TabletopScene scene;
  TabletopObject big;
  big.color_bgr = {40, 40, 200};
  big.x_m = -0.08;
  TabletopObject small;
  small.color_bgr = {200, 90, 30};
  small.length_m = 0.03;
  small.width_m = 0.025;
  small.x_m = 0.1;
  small.y_m = 0.04;
  scene.objects = {big, small};
  const TabletopRenderer renderer;
  const TabletopFrame frame = renderer.render(scene, 3);
  const ObjectTruth& big_truth = frame.objects[0];
  const ObjectTruth& small_truth = frame.objects[1];
  VisionPipelineConfig config;
  config.color.min_region_area_px = (big_truth.visible_area_px + small_truth.visible_area_px) / 2;
  VisionPipeline pipeline(config);
  const VisionResult r = pipeline.process(frame.color);
  ASSERT_EQ(r.objects.size(), 1u);
  ASSERT_TRUE(cv::Rect2d(big_truth.bbox).contains(r.objects[0].centroid_px));

  const std::optional<TargetSelection> on_small = pipeline.select_target(pixel(small_truth.centroid_px));
  ASSERT_TRUE(on_small.has_value());
  EXPECT_TRUE(on_small->is_point());
  EXPECT_TRUE(cv::Rect2d(small_truth.bbox).contains(on_small->center_px));
  EXPECT_GT(iou(on_small->box, small_truth.bbox), 0.6) << on_small->box << " vs " << small_truth.bbox;
  const VisionResult next = pipeline.process(frame.color);
  ASSERT_TRUE(next.target.has_value());
  EXPECT_FALSE(next.target->track.lost);
  EXPECT_TRUE(cv::Rect2d(small_truth.bbox).contains(next.target->track.center));
  EXPECT_EQ(next.target->object_id, 0);  // no detected object there

  // On, or within object_snap_px of, the large object's box: that object.
  const cv::Rect box = r.objects[0].bbox;
  for (const cv::Point click : {pixel(big_truth.centroid_px), cv::Point(box.x - 3, box.y + box.height / 2)}) {
    const std::optional<TargetSelection> on_big = pipeline.select_target(click);
    ASSERT_TRUE(on_big.has_value()) << click;
    EXPECT_EQ(on_big->object_id, r.objects[0].id);
    EXPECT_EQ(on_big->box, box);
  }
}

TEST(Pipeline, ClickOnTheBareTableSelectsNothingAndKeepsTheTarget) {
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(6);
  const TabletopFrame frame = renderer.render(scene, 1);
  VisionPipeline pipeline;
  const VisionResult r = pipeline.process(frame.color, frame.depth);
  ASSERT_FALSE(r.objects.empty());
  // The table pixel farthest from every object box.
  cv::Point table;
  double best = -1.0;
  for (int y = 10; y < frame.color.rows - 10; y += 5) {
    for (int x = 10; x < frame.color.cols - 10; x += 5) {
      double d = 1e9;
      for (const ObjectTruth& o : frame.objects) {
        const cv::Rect b = o.bbox;
        const double dx = std::max({b.x - x, 0, x - (b.x + b.width)});
        const double dy = std::max({b.y - y, 0, y - (b.y + b.height)});
        d = std::min(d, std::hypot(dx, dy));
      }
      if (d > best) {
        best = d;
        table = {x, y};
      }
    }
  }
  ASSERT_GT(best, 30.0) << "no bare table in this scene";
  EXPECT_FALSE(pipeline.select_target(table).has_value());  // not "the nearest object, however far"
  EXPECT_FALSE(pipeline.has_target());
  // With a running target, a click on the table leaves it running.
  const ObjectTruth& truth = frame.objects[0];
  ASSERT_TRUE(pipeline.select_target(pixel(truth.centroid_px)).has_value());
  EXPECT_FALSE(pipeline.select_target(table).has_value());
  ASSERT_TRUE(pipeline.has_target());
  const VisionResult next = pipeline.process(frame.color, frame.depth);
  ASSERT_TRUE(next.target.has_value());
  EXPECT_LT(cv::norm(next.target->track.center - truth.centroid_px), 5.0);
  // Outside the frame: nothing.
  EXPECT_FALSE(pipeline.select_target({-5, 10}).has_value());
  EXPECT_FALSE(pipeline.select_target({frame.color.cols, 10}).has_value());
}

TEST(Pipeline, SelectionConfigValidationNamesTheKey) {
  VisionPipelineConfig config;
  config.selection.fill_tolerance = -1;
  try {
    VisionPipeline p(config);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fill_tolerance"), std::string::npos) << e.what();
  }
  config = {};
  config.selection.object_snap_px = -1.0;
  EXPECT_THROW(VisionPipeline{config}, std::invalid_argument);
  config = {};
  config.selection.max_region_radius_px = 1;
  EXPECT_THROW(VisionPipeline{config}, std::invalid_argument);
}

TEST(Pipeline, MismatchedSizesNameBoth) {
  VisionPipeline pipeline;
  try {
    pipeline.process(cv::Mat::zeros(480, 640, CV_8UC3), cv::Mat::zeros(240, 320, CV_16UC1));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("640x480"), std::string::npos) << what;
    EXPECT_NE(what.find("320x240"), std::string::npos) << what;
  }
}

TEST(Pipeline, RobustnessGivesDocumentedErrorsOrEmptyResults) {
  VisionPipeline pipeline;
  EXPECT_THROW(pipeline.process(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(pipeline.process(cv::Mat::zeros(48, 64, CV_16UC1)), std::invalid_argument);
  EXPECT_THROW(pipeline.process(cv::Mat::zeros(48, 64, CV_8UC3), cv::Mat::zeros(48, 64, CV_8UC3)),
               std::invalid_argument);
  const VisionResult tiny = pipeline.process(cv::Mat::zeros(1, 1, CV_8UC3), cv::Mat::zeros(1, 1, CV_16UC1));
  EXPECT_TRUE(tiny.objects.empty());
  EXPECT_FALSE(tiny.distances.plane_m.has_value());
  const TabletopRenderer renderer;
  const TabletopFrame frame = renderer.render(make_uncluttered_scene(2), 2);
  const VisionResult holes = pipeline.process(frame.color, cv::Mat::zeros(frame.color.size(), CV_16UC1));
  EXPECT_FALSE(holes.distances.plane_m.has_value());
  EXPECT_FALSE(holes.distances.center_m.has_value());
  EXPECT_FALSE(holes.objects.empty());  // colour patches pass through unjoined
  for (const DetectedObject& o : holes.objects) EXPECT_EQ(o.patch_ids.size(), 1u);
  VisionPipelineConfig bad;
  bad.fusion.margin_px = -1.0;
  EXPECT_THROW(VisionPipeline{bad}, std::invalid_argument);
}

TEST(PipelineRobustness, RandomMatsOnlyThrowDocumentedErrors) {
  std::mt19937 rng(314159);
  const std::vector<int> depths{CV_8U, CV_16U, CV_16S, CV_32F, CV_64F};
  VisionPipeline pipeline;
  int accepted = 0;
  for (int i = 0; i < 60; ++i) {
    const int color_type =
        (i % 2 == 0) ? CV_8UC3 : CV_MAKETYPE(depths[rng() % depths.size()], 1 + static_cast<int>(rng() % 4));
    const int depth_type =
        (i % 3 == 0) ? CV_16UC1 : (i % 3 == 1 ? CV_32FC1 : CV_MAKETYPE(depths[rng() % depths.size()], 1));
    const int rows = static_cast<int>(rng() % 60), cols = static_cast<int>(rng() % 60);
    cv::Mat color(rows, cols, color_type), depth(rows, cols, depth_type);
    if (!color.empty()) cv::randu(color, cv::Scalar::all(0), cv::Scalar::all(255));
    if (!depth.empty()) cv::randu(depth, cv::Scalar::all(0), cv::Scalar::all(3000));
    try {
      pipeline.process(color, depth);
      pipeline.select_target({cols / 2, rows / 2});
      ++accepted;
    } catch (const std::invalid_argument&) {
    }
  }
  EXPECT_GT(accepted, 0);
}

TEST(Mailbox, TakeReturnsTheNewestFrameOnceAndCountsDrops) {
  FrameMailbox mailbox;
  EXPECT_FALSE(mailbox.take().has_value());
  for (int k = 1; k <= 3; ++k) mailbox.post(cv::Mat(2, 2, CV_8UC3, cv::Scalar::all(k)), cv::Mat(), 0.1 * k);
  std::optional<FrameMailbox::Frame> frame = mailbox.take();
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->sequence, 3u);
  EXPECT_DOUBLE_EQ(frame->stamp, 0.3);
  EXPECT_EQ(frame->color.at<cv::Vec3b>(0, 0)[0], 3);
  EXPECT_TRUE(frame->depth.empty());
  EXPECT_EQ(mailbox.dropped(), 2u);
  EXPECT_EQ(mailbox.posted(), 3u);
  EXPECT_FALSE(mailbox.take().has_value());  // once only
  mailbox.post(cv::Mat(1, 1, CV_8UC3), cv::Mat(1, 1, CV_16UC1), 1.0);
  ASSERT_TRUE(mailbox.take().has_value());
  EXPECT_EQ(mailbox.dropped(), 2u);  // taken, not dropped
}

TEST(Mailbox, ConcurrentPostAndTakeLoseNoCount) {
  FrameMailbox mailbox;
  constexpr int kPosts = 2000;
  std::uint64_t taken = 0, last_sequence = 0;
  bool ordered = true;
  std::thread poster([&] {
    for (int k = 0; k < kPosts; ++k) mailbox.post(cv::Mat(1, 1, CV_8UC1), cv::Mat(), k);
  });
  while (mailbox.posted() < kPosts || taken + mailbox.dropped() < kPosts) {
    if (std::optional<FrameMailbox::Frame> f = mailbox.take()) {
      ++taken;
      ordered = ordered && f->sequence > last_sequence;
      last_sequence = f->sequence;
    }
  }
  poster.join();
  EXPECT_TRUE(ordered);
  EXPECT_EQ(taken + mailbox.dropped(), static_cast<std::uint64_t>(kPosts));
}

// The HUD's target box: the object the tracker follows, by its id, and none
// while the tracker has lost it or follows a point selection (object_id 0).
TEST(VisionResult, TrackedObjectIsTheTargetsObjectWhileTracked) {
  VisionResult r;
  r.objects.resize(3);
  for (int i = 0; i < 3; ++i) r.objects[static_cast<std::size_t>(i)].id = i + 1;
  EXPECT_EQ(r.tracked_object(), nullptr);  // nothing selected
  r.target = TrackedTarget{};
  r.target->object_id = 2;
  ASSERT_NE(r.tracked_object(), nullptr);
  EXPECT_EQ(r.tracked_object(), &r.objects[1]);
  r.target->track.lost = true;
  EXPECT_EQ(r.tracked_object(), nullptr);
  r.target->track.lost = false;
  r.target->object_id = 0;  // a point selection
  EXPECT_EQ(r.tracked_object(), nullptr);
  r.target->object_id = 7;  // no such object in this frame
  EXPECT_EQ(r.tracked_object(), nullptr);
}

namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// The detected object at the image centre (0: none) and the intersection over
// union of its pixels with the truth object's `label` pixels.
double centre_object_iou(const VisionResult& result, const TabletopFrame& frame, int label) {
  const int id = result.labels.at<int>(frame.color.rows / 2, frame.color.cols / 2);
  if (id == 0) return 0.0;
  const cv::Mat found = result.labels == id;
  const cv::Mat truth = frame.labels == label;
  const double both = cv::countNonZero(found & truth);
  return both / cv::countNonZero(found | truth);
}

}  // namespace

// The close-up view while the gripper turns (the manual yaw after the manual
// height, the camera 20 cm above the fingertips): a pink 6.8 x 3.4 cm box,
// 6.1 cm tall, of the uncluttered study turned through the roll at which its
// edges run along the image axes. There its colour contrast against the wood
// gives the smallest Sobel response (L1 62-90 against the upper Canny
// threshold 76 on the outline, 94-116 at 45 deg), the outline opened in gaps
// of up to 22 px, longer than the closing bridges, and colour lost the box
// from -40 to -48 deg of roll: the operator saw nothing to steer by. Its depth
// step (6 cm) is sharp at every roll.
TEST(Pipeline, CloseUpBoxIsDetectedAtEveryRollOfTheTurn) {
  TabletopScene scene;
  TabletopObject o;
  o.length_m = 0.06818;
  o.width_m = 0.03425;
  o.height_m = 0.06119;
  o.x_m = -0.08422;
  o.y_m = -0.14503;
  o.yaw_rad = 226.297 * kDegToRad;
  o.color_bgr = {173, 124, 235};
  scene.objects.push_back(o);
  const TabletopRenderer renderer;  // the uncluttered profile's lighting and noise
  VisionPipeline pipeline;
  for (int roll_deg = -32; roll_deg >= -56; roll_deg -= 4) {
    const CameraPose camera{o.x_m, o.y_m, o.height_m / 2.0 + 0.20, roll_deg * kDegToRad};
    const TabletopFrame frame = renderer.render(scene, camera, static_cast<std::uint64_t>(1000 + roll_deg));
    const VisionResult result = pipeline.process(frame.color, frame.depth);
    EXPECT_GE(centre_object_iou(result, frame, 1), 0.9) << "roll " << roll_deg << " deg";
    for (const DetectedObject& d : result.objects) {
      if (d.id != result.labels.at<int>(240, 320)) continue;
      EXPECT_LE(std::abs(std::remainder(d.grasp_angle_deg - frame.objects[0].grasp_angle_deg, 180.0)), 2.0)
          << "roll " << roll_deg << " deg";
    }
  }
}

// A green 6.5 x 3.9 cm ellipse, 5.4 cm tall (object 1 of the uncluttered
// study's calibration subject s25, trial 5), under the camera from the
// imaging height down to the fingertips at its grasp height, turned through
// half a turn of roll. Its segmented mask's axis-aligned box was 2-4% smaller
// than the box along its axes, so the minimal box snapped to the image axes
// and the grasp line was 6-20 deg off its short side wherever the ellipse lay
// within 20 deg of them: ten manual grasps in a row failed on it.
TEST(Pipeline, RenderedEllipseGraspLineIsNotDrawnToTheImageAxes) {
  TabletopScene scene;
  TabletopObject o;
  o.kind = ShapeKind::kEllipse;
  o.length_m = 0.06465;
  o.width_m = 0.03901;
  o.height_m = 0.05372;
  o.yaw_rad = 200.563 * kDegToRad;
  o.color_bgr = {56, 156, 48};
  scene.objects.push_back(o);
  const TabletopRenderer renderer;
  VisionPipeline pipeline;
  double worst = 0.0;
  for (const double camera_z : {0.45, 0.35, o.height_m / 2.0 + 0.20}) {
    for (int roll_deg = -90; roll_deg <= 90; roll_deg += 15) {
      const CameraPose camera{0.0, 0.0, camera_z, roll_deg * kDegToRad};
      const TabletopFrame frame = renderer.render(scene, camera, static_cast<std::uint64_t>(500 + roll_deg));
      const VisionResult result = pipeline.process(frame.color, frame.depth);
      const int id = result.labels.at<int>(240, 320);
      ASSERT_NE(id, 0) << "camera at " << camera_z << " m, roll " << roll_deg << " deg";
      for (const DetectedObject& d : result.objects) {
        if (d.id != id) continue;
        const double error = std::abs(std::remainder(d.grasp_angle_deg - frame.objects[0].grasp_angle_deg, 180.0));
        EXPECT_LE(error, 3.0) << "camera at " << camera_z << " m, roll " << roll_deg << " deg";
        worst = std::max(worst, error);
      }
    }
  }
  std::printf("[ellipse grasp line] worst error %.2f deg over 39 views\n", worst);
}

// A large box centred under the camera through the heights of the pick's
// descent, down to the fingertips at its grasp height: close up it fills up to
// 72% of the view and the frame border cuts it. Colour fills only outlines the
// border does not cut, and the plane was the nearest surface holding a large
// part of the frame's outline or the most pixels: the box's top. It must stay
// detected, and the plane must be the table's (the thickness the height
// module measures is plane minus top).
TEST(Pipeline, LargeBoxFillingTheCloseUpViewIsDetectedOnTheTable) {
  const TabletopRenderer renderer;
  const cv::Vec3b purple{150, 60, 135};
  int frames = 0;
  for (const double length_m : {0.11, 0.15}) {
    for (const double height_m : {0.03, 0.07}) {
      TabletopScene scene;
      TabletopObject o;
      o.length_m = length_m;
      o.width_m = length_m / 1.4;
      o.height_m = height_m;
      o.yaw_rad = 1.2;
      o.color_bgr = purple;
      scene.objects.push_back(o);
      for (const double above_grasp_m : {0.08, 0.0}) {
        const CameraPose camera{0.0, 0.0, height_m / 2.0 + 0.20 + above_grasp_m, 0.3};
        const TabletopFrame frame = renderer.render(scene, camera, static_cast<std::uint64_t>(++frames));
        VisionPipeline pipeline;
        const VisionResult result = pipeline.process(frame.color, frame.depth);
        const std::string where = "box " + std::to_string(length_m) + " m, " + std::to_string(height_m) +
                                  " m tall, camera at " + std::to_string(camera.z_m) + " m";
        EXPECT_GE(centre_object_iou(result, frame, 1), 0.9) << where;
        ASSERT_TRUE(result.distances.plane_m.has_value()) << where;
        EXPECT_NEAR(*result.distances.plane_m, frame.table_distance_m, 0.01) << where;
      }
    }
  }
}
