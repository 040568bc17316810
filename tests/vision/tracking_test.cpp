#include "vision/tracking.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Camera pose of frame k of a seeded moving sequence: a few mm per frame in x
// and y and a little roll, back and forth so the target stays in view.
CameraPose moving_pose(const CameraPose& start, int k, int frames) {
  const double t = 2.0 * kPi * k / frames;
  CameraPose p = start;
  p.x_m += 0.035 * std::sin(t);
  p.y_m += 0.025 * std::sin(2.0 * t);
  p.roll_rad += 0.15 * std::sin(t);
  return p;
}

// The object nearest the image centre in the first frame.
int central_object(const TabletopFrame& f) {
  int best = 1;
  double best_d = 1e18;
  const cv::Point2d c(f.intrinsics.cx, f.intrinsics.cy);
  for (const ObjectTruth& o : f.objects) {
    const double d = std::hypot(o.centroid_px.x - c.x, o.centroid_px.y - c.y);
    if (o.visible_area_px > 0 && !o.distractor && d < best_d) {
      best_d = d;
      best = o.id;
    }
  }
  return best;
}

struct SequenceStats {
  double kept_fraction = 0.0;
  double median_error_px = 0.0;
};

// Tracks the object nearest the image centre through `frames` moving frames.
// A frame keeps the target when the tracker is not lost and its centre lies in
// the ground-truth box of that object; the error is the distance from the
// tracked centre to the ground-truth centroid of the visible top face.
SequenceStats run_sequence(std::uint64_t seed, int frames = 72, bool cluttered = false) {
  const TabletopRenderer renderer;
  const TabletopScene scene = cluttered ? make_cluttered_scene(seed) : make_uncluttered_scene(seed);
  TabletopFrame f = renderer.render(scene, moving_pose(scene.camera, 0, frames), seed * 1000);
  const int id = central_object(f);
  ObjectTracker tracker;
  tracker.init(f.color, f.objects[id - 1].bbox);
  int kept = 0;
  std::vector<double> errors;
  for (int k = 1; k <= frames; ++k) {
    f = renderer.render(scene, moving_pose(scene.camera, k, frames), seed * 1000 + k);
    const TrackResult r = tracker.update(f.color);
    const ObjectTruth& truth = f.objects[id - 1];
    const double e = std::hypot(r.center.x - truth.centroid_px.x, r.center.y - truth.centroid_px.y);
    errors.push_back(e);
    if (!r.lost && truth.bbox.contains(cv::Point(static_cast<int>(r.center.x), static_cast<int>(r.center.y)))) ++kept;
  }
  std::sort(errors.begin(), errors.end());
  return {static_cast<double>(kept) / frames, errors[errors.size() / 2]};
}

class TrackingSequence : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(TrackingSequence, KeepsTheTargetThroughCameraMotion) {
  const SequenceStats s = run_sequence(GetParam());
  RecordProperty("kept_fraction", std::to_string(s.kept_fraction));
  RecordProperty("median_error_px", std::to_string(s.median_error_px));
  std::printf("seed %llu: kept %.3f, median centre error %.2f px\n", static_cast<unsigned long long>(GetParam()),
              s.kept_fraction, s.median_error_px);
  EXPECT_GE(s.kept_fraction, 0.95);
  EXPECT_LE(s.median_error_px, 5.0);
}

INSTANTIATE_TEST_SUITE_P(Seeds, TrackingSequence, ::testing::Range<std::uint64_t>(1, 21));

// Cluttered scenes (neighbours of similar colour, distractors): figures are
// printed; only a loose floor is asserted, so that the drift check does not
// make the tracker give up in clutter.
TEST(TrackingCluttered, FiguresAreMeasured) {
  double kept = 0.0;
  std::vector<double> medians;
  constexpr int kSeeds = 8;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    const SequenceStats s = run_sequence(seed, 60, true);
    std::printf("cluttered seed %llu: kept %.3f, median centre error %.2f px\n", static_cast<unsigned long long>(seed),
                s.kept_fraction, s.median_error_px);
    kept += s.kept_fraction / kSeeds;
    medians.push_back(s.median_error_px);
  }
  std::sort(medians.begin(), medians.end());
  std::printf("cluttered: mean kept %.3f, median of the median errors %.2f px\n", kept, medians[kSeeds / 2]);
  EXPECT_GE(kept, 0.8);
}

TEST(Tracking, ReportsLossWhenTheObjectLeavesTheFrame) {
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(11);
  TabletopFrame f = renderer.render(scene);
  const int id = central_object(f);
  ObjectTracker tracker;
  tracker.init(f.color, f.objects[id - 1].bbox);
  const int area0 = f.objects[id - 1].visible_area_px;
  // Slide the camera sideways until the target is far out of view.
  bool lost = false;
  for (int k = 1; k <= 100 && !lost; ++k) {
    CameraPose p = scene.camera;
    p.x_m += 0.006 * k;
    f = renderer.render(scene, p, static_cast<std::uint64_t>(k));
    const TrackResult r = tracker.update(f.color);
    lost = r.lost;
    if (lost) {
      // Not lost while most of the target is still in view.
      EXPECT_LT(f.objects[id - 1].visible_area_px, area0 / 5) << "frame " << k;
    }
  }
  EXPECT_TRUE(lost);
}

TEST(Tracking, ReacquiresWhenTheObjectComesBack) {
  const TabletopRenderer renderer;
  TabletopScene scene;
  TabletopObject o;
  o.color_bgr = {40, 40, 200};
  scene.objects.push_back(o);
  scene.camera.z_m = 0.5;
  TabletopFrame f = renderer.render(scene);
  ObjectTracker tracker;
  tracker.init(f.color, f.objects[0].bbox);
  TabletopScene empty = scene;
  empty.objects.clear();
  const cv::Mat table = renderer.render(empty).color;
  TrackResult r;
  for (int k = 0; k < 5; ++k) r = tracker.update(table);
  ASSERT_TRUE(r.lost);
  CameraPose p = scene.camera;
  p.x_m = 0.05;  // the object comes back elsewhere in the frame
  f = renderer.render(scene, p, 3);
  r = tracker.update(f.color);
  EXPECT_FALSE(r.lost);
  EXPECT_LT(std::hypot(r.center.x - f.objects[0].centroid_px.x, r.center.y - f.objects[0].centroid_px.y), 5.0);
}

// A synthetic frame: grey-brown table with noise, and a target at `at` that is
// red on its left half and blue on its right half (two_colour), or all blue.
cv::Mat scripted_frame(cv::Point at, bool two_colour, int noise_seed) {
  cv::Mat f(240, 320, CV_8UC3, cv::Scalar(110, 140, 160));
  const cv::Rect box(at.x - 20, at.y - 15, 40, 30);
  if (two_colour) {
    f(cv::Rect(box.x, box.y, box.width / 2, box.height)).setTo(cv::Scalar(40, 40, 200));
    f(cv::Rect(box.x + box.width / 2, box.y, box.width / 2, box.height)).setTo(cv::Scalar(200, 60, 30));
  } else {
    f(box).setTo(cv::Scalar(200, 60, 30));
  }
  cv::Mat noise(f.size(), CV_16SC3);
  cv::RNG rng(static_cast<std::uint64_t>(noise_seed));
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  cv::Mat out;
  f.convertTo(out, CV_16SC3);
  out += noise;
  out.convertTo(f, CV_8UC3);
  return f;
}

TEST(Tracking, ReportsLossWhenTheWindowEndsOnADifferentColour) {
  // The red-and-blue target is swapped for an all-blue object of the same
  // size: the window keeps plenty of back-projection mass (blue is half the
  // target), so the mass rule alone never reports loss; the colour
  // distribution in the window is clearly not the target's.
  ObjectTracker tracker;
  const cv::Point start(120, 110);
  tracker.init(scripted_frame(start, true, 0), cv::Rect(start.x - 20, start.y - 15, 40, 30));
  TrackResult r;
  for (int k = 1; k <= 5; ++k) {  // the real target moves: tracked, not lost
    const cv::Point at(start.x + 3 * k, start.y + 2 * k);
    r = tracker.update(scripted_frame(at, true, k));
    ASSERT_FALSE(r.lost) << "frame " << k;
    EXPECT_LT(std::hypot(r.center.x - at.x, r.center.y - at.y), 4.0) << "frame " << k;
    EXPECT_LE(r.appearance_distance, tracker.config().max_appearance_distance);
  }
  const cv::Point last(start.x + 15, start.y + 10);
  int lost_at = 0;
  for (int k = 1; k <= 10 && lost_at == 0; ++k) {
    r = tracker.update(scripted_frame(last, false, 100 + k));
    EXPECT_GT(r.confidence, tracker.config().lost_mass_ratio) << "the mass rule alone would keep it";
    EXPECT_GT(r.appearance_distance, tracker.config().max_appearance_distance);
    if (r.lost) lost_at = k;
  }
  ASSERT_GT(lost_at, 0) << "never reported lost";
  EXPECT_LE(lost_at, tracker.config().lost_frames);
  // And it is not re-acquired on the impostor.
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(tracker.update(scripted_frame(last, false, 200 + k)).lost);
  // The real target back: re-acquired.
  r = tracker.update(scripted_frame(last, true, 300));
  EXPECT_FALSE(r.lost);
  EXPECT_LT(std::hypot(r.center.x - last.x, r.center.y - last.y), 4.0);
}

TEST(Tracking, DriftCheckCanBeDisabled) {
  TrackerConfig c;
  c.max_appearance_distance = 1.0;  // off: the mass rule only (the behaviour before the check)
  ObjectTracker tracker(c);
  const cv::Point at(120, 110);
  tracker.init(scripted_frame(at, true, 0), cv::Rect(at.x - 20, at.y - 15, 40, 30));
  TrackResult r;
  for (int k = 1; k <= 6; ++k) r = tracker.update(scripted_frame(at, false, k));
  EXPECT_FALSE(r.lost);
  EXPECT_EQ(r.appearance_distance, 0.0);
  c.max_appearance_distance = 1.5;
  try {
    ObjectTracker bad(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_appearance_distance"), std::string::npos) << e.what();
  }
  c.max_appearance_distance = -0.1;
  EXPECT_THROW(ObjectTracker{c}, std::invalid_argument);
}

TEST(Tracking, UpdateBeforeInitIsAnError) {
  ObjectTracker tracker;
  EXPECT_FALSE(tracker.initialized());
  EXPECT_THROW(tracker.update(cv::Mat(480, 640, CV_8UC3, cv::Scalar::all(100))), std::logic_error);
}

TEST(Tracking, RejectsBadFramesAndBoxes) {
  ObjectTracker tracker;
  const cv::Mat frame(480, 640, CV_8UC3, cv::Scalar(40, 40, 200));
  EXPECT_THROW(tracker.init(cv::Mat(), cv::Rect(0, 0, 10, 10)), std::invalid_argument);
  try {
    tracker.init(cv::Mat(480, 640, CV_16UC1, cv::Scalar(0)), cv::Rect(0, 0, 10, 10));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("CV_16UC1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(tracker.init(frame, cv::Rect(700, 500, 10, 10)), std::invalid_argument);  // outside
  EXPECT_THROW(tracker.init(frame, cv::Rect(5, 5, 1, 1)), std::invalid_argument);        // too small
  // Grey box on a grey frame: nothing saturated and uniform surroundings.
  EXPECT_NO_THROW(tracker.init(frame, cv::Rect(100, 100, 50, 50)));
  EXPECT_THROW(tracker.update(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(tracker.update(cv::Mat(480, 640, CV_32FC3, cv::Scalar::all(0))), std::invalid_argument);
  EXPECT_THROW(tracker.update(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0))), std::invalid_argument);
  // 1x1 and differently sized frames are not errors.
  EXPECT_NO_THROW(tracker.update(cv::Mat(1, 1, CV_8UC3, cv::Scalar::all(0))));
  EXPECT_NO_THROW(tracker.update(cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(0))));
  EXPECT_NO_THROW(tracker.update(frame));
}

TEST(Tracking, SurvivesRandomFrames) {
  cv::RNG rng(5);
  ObjectTracker tracker;
  const cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(40, 40, 200));
  tracker.init(frame, cv::Rect(10, 10, 40, 40));
  const int types[] = {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_32FC1, CV_32FC3};
  for (int i = 0; i < 50; ++i) {
    const int type = types[rng.uniform(0, 6)];
    cv::Mat m(rng.uniform(1, 200), rng.uniform(1, 200), type);
    rng.fill(m, cv::RNG::UNIFORM, 0, 255);
    try {
      tracker.update(m);
    } catch (const std::invalid_argument&) {
      EXPECT_NE(type, CV_8UC3);
    }
  }
}

TEST(Tracking, ConfigValidationNamesTheKey) {
  TrackerConfig c;
  c.lost_frames = 0;
  try {
    ObjectTracker t(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("lost_frames"), std::string::npos) << e.what();
  }
}

TEST(TrackingCascade, MissingCascadeFileIsAClearError) {
  TrackerConfig c;
  c.cascade_path = "/nonexistent/cascade.xml";
  try {
    ObjectTracker t(c);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cascade.xml"), std::string::npos) << e.what();
  }
  const std::string junk = ::testing::TempDir() + "vap_not_a_cascade.xml";
  std::ofstream(junk) << "not a cascade";
  c.cascade_path = junk;
  EXPECT_THROW(ObjectTracker{c}, std::invalid_argument);
}

TEST(TrackingCascade, RealCascadeRunsAndReportsLossWithoutDetections) {
  TrackerConfig c;
  c.cascade_path = "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml";
  if (!std::ifstream(c.cascade_path).good()) GTEST_SKIP() << "no cascade at " << c.cascade_path;
  ObjectTracker tracker(c);
  EXPECT_EQ(tracker.mode(), TrackerMode::kCascade);
  const TabletopRenderer renderer;
  const TabletopScene scene = make_uncluttered_scene(3);
  const TabletopFrame f = renderer.render(scene);
  tracker.init(f.color, f.objects[0].bbox);
  TrackResult r;
  for (int k = 0; k < c.lost_frames; ++k) r = tracker.update(f.color);  // no faces on a table
  EXPECT_TRUE(r.lost);
  EXPECT_EQ(r.box, f.objects[0].bbox);  // the last known box
  cv::Mat gray;
  cv::cvtColor(f.color, gray, cv::COLOR_BGR2GRAY);
  EXPECT_NO_THROW(tracker.update(gray));
  EXPECT_NO_THROW(tracker.update(cv::Mat(1, 1, CV_8UC1, cv::Scalar(0))));
  EXPECT_THROW(tracker.update(cv::Mat(10, 10, CV_16UC1, cv::Scalar(0))), std::invalid_argument);
}

}  // namespace
}  // namespace vap::vision
