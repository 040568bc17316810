#include "vision/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

using namespace vap::vision;

namespace {

// A 100x80 frame whose truth holds one 20x20 object at (10, 10), label 1,
// grasp angle 30 degrees, plus whatever the test adds.
struct HandMadeFrame {
  TabletopFrame frame;
  cv::Mat predicted = cv::Mat::zeros(80, 100, CV_32SC1);

  HandMadeFrame() {
    frame.labels = cv::Mat::zeros(80, 100, CV_16UC1);
    add_truth(cv::Rect(10, 10, 20, 20), 30.0);
  }
  ObjectTruth& add_truth(const cv::Rect& box, double angle_deg, bool distractor = false) {
    ObjectTruth t;
    t.id = static_cast<int>(frame.objects.size()) + 1;
    t.distractor = distractor;
    t.bbox = box;
    t.visible_area_px = box.area();
    t.full_area_px = box.area();
    t.centroid_px = cv::Point2d(box.x + (box.width - 1) / 2.0, box.y + (box.height - 1) / 2.0);
    t.grasp_angle_deg = angle_deg;
    frame.labels(box).setTo(t.id);
    frame.objects.push_back(t);
    return frame.objects.back();
  }
  Detection predict(int label, const cv::Rect& box, double angle_deg) {
    predicted(box).setTo(label);
    return {label, cv::Point2d(box.x + (box.width - 1) / 2.0, box.y + (box.height - 1) / 2.0), angle_deg};
  }
};

}  // namespace

TEST(Evaluation, AngleErrorIsModulo180) {
  EXPECT_DOUBLE_EQ(angle_error_deg(179.0, 1.0), 2.0);
  EXPECT_DOUBLE_EQ(angle_error_deg(1.0, 179.0), 2.0);
  EXPECT_DOUBLE_EQ(angle_error_deg(90.0, 0.0), 90.0);
  EXPECT_DOUBLE_EQ(angle_error_deg(370.0, 10.0), 0.0);
  EXPECT_DOUBLE_EQ(angle_error_deg(45.0, 40.0), 5.0);
}

TEST(Evaluation, MedianOfOddEvenAndEmpty) {
  EXPECT_DOUBLE_EQ(median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(median({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_TRUE(std::isnan(median({})));
}

TEST(Evaluation, PerfectDetectionMatches) {
  HandMadeFrame h;
  const Detection d = h.predict(7, cv::Rect(10, 10, 20, 20), 30.0);
  DetectionEval e;
  e.add(h.predicted, {d}, h.frame);
  EXPECT_EQ(e.objects, 1);
  EXPECT_EQ(e.found_objects, 1);
  EXPECT_EQ(e.detections, 1);
  EXPECT_EQ(e.true_positives, 1);
  EXPECT_DOUBLE_EQ(e.recall(), 1.0);
  EXPECT_DOUBLE_EQ(e.precision(), 1.0);
  EXPECT_DOUBLE_EQ(e.median_centroid_error(), 0.0);
  EXPECT_DOUBLE_EQ(e.median_angle_error(), 0.0);
}

TEST(Evaluation, ShiftAboveHalfIoUMatchesWithItsCentroidError) {
  HandMadeFrame h;
  // 4 px shift: overlap 16x20 = 320, union 480, IoU 2/3.
  const Detection d = h.predict(1, cv::Rect(14, 10, 20, 20), 35.0);
  DetectionEval e;
  e.add(h.predicted, {d}, h.frame);
  EXPECT_DOUBLE_EQ(e.recall(), 1.0);
  EXPECT_DOUBLE_EQ(e.precision(), 1.0);
  EXPECT_DOUBLE_EQ(e.median_centroid_error(), 4.0);
  EXPECT_DOUBLE_EQ(e.median_angle_error(), 5.0);
}

TEST(Evaluation, ShiftBelowHalfIoUIsAMissAndAFalsePositive) {
  HandMadeFrame h;
  // 10 px shift: overlap 10x20 = 200, union 600, IoU 1/3.
  const Detection d = h.predict(1, cv::Rect(20, 10, 20, 20), 30.0);
  DetectionEval e;
  e.add(h.predicted, {d}, h.frame);
  EXPECT_EQ(e.objects, 1);
  EXPECT_EQ(e.found_objects, 0);
  EXPECT_EQ(e.detections, 1);
  EXPECT_EQ(e.true_positives, 0);
  EXPECT_DOUBLE_EQ(e.recall(), 0.0);
  EXPECT_DOUBLE_EQ(e.precision(), 0.0);
  EXPECT_TRUE(e.centroid_errors_px.empty());
  EXPECT_TRUE(std::isnan(e.median_centroid_error()));
}

TEST(Evaluation, DuplicateDetectionIsAFalsePositive) {
  HandMadeFrame h;
  const Detection d = h.predict(1, cv::Rect(10, 10, 20, 20), 30.0);
  DetectionEval e;
  e.add(h.predicted, {d, d}, h.frame);
  EXPECT_EQ(e.detections, 2);
  EXPECT_EQ(e.true_positives, 1);
  EXPECT_DOUBLE_EQ(e.recall(), 1.0);
  EXPECT_DOUBLE_EQ(e.precision(), 0.5);
  EXPECT_EQ(e.centroid_errors_px.size(), 1u);
}

TEST(Evaluation, DistractorsCountForPrecisionOnlyAndHiddenObjectsNotAtAll) {
  HandMadeFrame h;
  h.add_truth(cv::Rect(50, 40, 30, 10), 90.0, /*distractor=*/true);
  ObjectTruth hidden;
  hidden.id = 3;
  hidden.visible_area_px = 0;  // wholly hidden: not in the mask, not counted
  h.frame.objects.push_back(hidden);
  const Detection a = h.predict(1, cv::Rect(10, 10, 20, 20), 30.0);
  const Detection b = h.predict(2, cv::Rect(50, 40, 30, 10), 91.0);
  DetectionEval e;
  e.add(h.predicted, {a, b}, h.frame);
  EXPECT_EQ(e.objects, 1);
  EXPECT_EQ(e.found_objects, 1);
  EXPECT_EQ(e.true_positives, 2);
  EXPECT_DOUBLE_EQ(e.precision(), 1.0);
  EXPECT_EQ(e.angle_errors_deg.size(), 2u);
}

// The tail share counts matched detections strictly beyond the bound (5 deg
// off counts as within), and the angle error folds across 180 deg.
TEST(Evaluation, AngleErrorShareAboveCountsOnlyErrorsBeyondTheBound) {
  DetectionEval e;
  EXPECT_TRUE(std::isnan(e.angle_error_share_above(5.0)));
  e.angle_errors_deg = {0.5, 5.0, 5.5, 12.0};
  EXPECT_DOUBLE_EQ(e.angle_error_share_above(5.0), 0.5);
  EXPECT_DOUBLE_EQ(e.angle_error_share_above(10.0), 0.25);
  HandMadeFrame h;
  const Detection d = h.predict(1, cv::Rect(10, 10, 20, 20), 30.0 + 174.0);  // 6 deg off through 180
  DetectionEval one;
  one.add(h.predicted, {d}, h.frame);
  EXPECT_DOUBLE_EQ(one.angle_error_share_above(5.0), 1.0);
  EXPECT_DOUBLE_EQ(one.angle_error_share_above(6.5), 0.0);
}

TEST(Evaluation, WrongLabelTypeOrSizeThrows) {
  HandMadeFrame h;
  DetectionEval e;
  EXPECT_THROW(e.add(cv::Mat::zeros(80, 100, CV_16UC1), {}, h.frame), std::invalid_argument);
  EXPECT_THROW(e.add(cv::Mat::zeros(40, 100, CV_32SC1), {}, h.frame), std::invalid_argument);
}

TEST(Evaluation, OptionsAreValidated) {
  EvaluationOptions o;
  o.scenes = 0;
  EXPECT_THROW(run_evaluation(o), std::invalid_argument);
  o = {};
  o.tracking_frames = 0;
  EXPECT_THROW(o.validate(), std::invalid_argument);
}

TEST(Evaluation, SmallRunIsInRangeAndPassesTheUnclutteredThresholds) {
  EvaluationOptions options;
  options.scenes = 5;
  options.tracking_sequences = 3;
  options.tracking_frames = 8;
  const EvaluationReport r = run_evaluation(options);
  const EvaluationThresholds& t = r.thresholds;

  ASSERT_GT(r.uncluttered.objects, 0);
  EXPECT_GE(r.uncluttered.recall(), t.min_recall);
  EXPECT_GE(r.uncluttered.precision(), t.min_precision);
  EXPECT_LE(r.uncluttered.median_centroid_error(), t.max_centroid_error_px);
  EXPECT_LE(r.uncluttered.median_angle_error(), t.max_angle_error_deg);

  ASSERT_GT(r.cluttered.objects, 0);
  for (const double v : {r.cluttered.recall(), r.cluttered.precision()}) {
    EXPECT_GE(v, 0.0);
    EXPECT_LE(v, 1.0);
  }
  EXPECT_GE(r.cluttered.median_centroid_error(), 0.0);
  EXPECT_LE(r.cluttered.median_angle_error(), 90.0);

  for (const DistanceFigures* d : {&r.noise_free, &r.noisy}) {
    EXPECT_TRUE(d->complete());
    EXPECT_EQ(d->plane.samples, 2 * options.scenes);
    EXPECT_GE(d->worst_max_m(), 0.0);
  }
  EXPECT_LE(r.noise_free.worst_max_m(), t.max_noise_free_distance_error_m);
  EXPECT_LE(r.noisy.worst_max_m(), t.max_noisy_distance_error_m);

  EXPECT_EQ(r.tracking.sequences, 3);
  EXPECT_EQ(r.tracking.frames, 3 * 8);
  EXPECT_GE(r.tracking.kept_fraction(), 0.0);
  EXPECT_LE(r.tracking.kept_fraction(), 1.0);
  EXPECT_GT(r.run_time_s, 0.0);

  EXPECT_EQ(r.checks().size(), 8u);
  const std::string json = format_report_json(r);
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.substr(json.size() - 2), "}\n");
  EXPECT_NE(json.find("\"uncluttered\":{"), std::string::npos);
  EXPECT_NE(json.find("\"passed\":"), std::string::npos);
  const std::string text = format_report_text(r);
  EXPECT_NE(text.find("recall"), std::string::npos);
  EXPECT_NE(text.find("PASS"), std::string::npos);
}
