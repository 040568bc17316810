#include "vision/evaluation.hpp"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>
#include <utility>

#include "vision/depth.hpp"
#include "vision/pipeline.hpp"

namespace vap::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Camera pose of frame k of a moving sequence: a 60-frame back-and-forth
// cycle (at most about 4 mm per frame in x and y, and up to 0.15 rad roll), so
// the motion per frame does not depend on the number of frames evaluated.
CameraPose moving_pose(const CameraPose& start, int k) {
  const double t = 2.0 * kPi * k / 60.0;
  CameraPose p = start;
  p.x_m += 0.035 * std::sin(t);
  p.y_m += 0.025 * std::sin(2.0 * t);
  p.roll_rad += 0.15 * std::sin(t);
  return p;
}

// Median of every valid pixel of the region (no stride): the ground truth of a
// HUD reading.
std::optional<double> region_truth(const cv::Mat& depth_mm, const cv::Rect& roi, const DepthConfig& config) {
  std::vector<double> values;
  values.reserve(static_cast<std::size_t>(roi.area()));
  for (int y = roi.y; y < roi.y + roi.height; ++y) {
    const unsigned short* row = depth_mm.ptr<unsigned short>(y);
    for (int x = roi.x; x < roi.x + roi.width; ++x) {
      const double m = row[x] / 1000.0;
      if (row[x] != 0 && m >= config.min_range_m && m <= config.max_range_m) values.push_back(m);
    }
  }
  if (values.empty()) return std::nullopt;
  return median(std::move(values));
}

// Ground truth of the HUD distances from a noise-free depth frame, with the
// regions of DepthConfig (as in hud_distances).
HudDistances hud_truth(const cv::Mat& depth_mm, const DepthConfig& config) {
  const int W = depth_mm.cols;
  const int H = depth_mm.rows;
  const int cw = std::max(1, static_cast<int>(std::lround(W * config.hud_center_fraction)));
  const int ch = std::max(1, static_cast<int>(std::lround(H * config.hud_center_fraction)));
  const int sw = static_cast<int>(std::floor(W * config.hud_side_fraction));
  HudDistances out;
  out.center_m = region_truth(depth_mm, cv::Rect((W - cw) / 2, (H - ch) / 2, cw, ch), config);
  out.left_m = region_truth(depth_mm, cv::Rect(0, 0, sw, H), config);
  out.right_m = region_truth(depth_mm, cv::Rect(W - sw, 0, sw, H), config);
  return out;
}

void add_distances(DistanceFigures& figures, const Distances& measured, const TabletopFrame& truth_frame,
                   const HudDistances& truth, const std::string& frame_name) {
  figures.plane.add(measured.plane_m, truth_frame.table_distance_m, frame_name);
  figures.center.add(measured.center_m, truth.center_m, frame_name);
  figures.left.add(measured.left_m, truth.left_m, frame_name);
  figures.right.add(measured.right_m, truth.right_m, frame_name);
}

std::vector<Detection> detections_of(const VisionResult& result) {
  std::vector<Detection> found;
  found.reserve(result.objects.size());
  for (const DetectedObject& o : result.objects) found.push_back({o.id, o.centroid_px, o.grasp_angle_deg});
  return found;
}

// The truth object nearest the image centre with visible pixels; 0 = none.
int central_object(const TabletopFrame& frame) {
  int best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (const ObjectTruth& o : frame.objects) {
    const double d = std::hypot(o.centroid_px.x - frame.intrinsics.cx, o.centroid_px.y - frame.intrinsics.cy);
    if (!o.distractor && o.visible_area_px > 0 && d < best_d) {
      best_d = d;
      best = o.id;
    }
  }
  return best;
}

void track_sequence(std::uint64_t seed, int frames, const TabletopRenderer& renderer, TrackingFigures& figures) {
  const TabletopScene scene = make_uncluttered_scene(seed);
  VisionPipeline pipeline;
  ++figures.sequences;
  figures.frames += frames;
  const TabletopFrame first = renderer.render(scene, moving_pose(scene.camera, 0), seed);
  pipeline.process(first.color, first.depth);
  const int target = central_object(first);
  if (target == 0) {
    ++figures.failed_selections;
    return;
  }
  const ObjectTruth& first_truth = first.objects[static_cast<std::size_t>(target - 1)];
  const cv::Point2d click = first_truth.centroid_px;
  const std::optional<TargetSelection> selected =
      pipeline.select_target(cv::Point(cvRound(click.x), cvRound(click.y)));
  // A selection of another object or region fails too.
  if (!selected || !cv::Rect2d(first_truth.bbox).contains(selected->center_px)) {
    ++figures.failed_selections;
    return;
  }
  for (int k = 1; k <= frames; ++k) {
    const TabletopFrame frame =
        renderer.render(scene, moving_pose(scene.camera, k), seed * 1000 + static_cast<std::uint64_t>(k));
    const VisionResult r = pipeline.process(frame.color, frame.depth);
    if (!r.target || r.target->track.lost) {
      ++figures.lost_frames;
      continue;
    }
    const ObjectTruth& truth = frame.objects[static_cast<std::size_t>(target - 1)];
    const cv::Point2d c = r.target->track.center;
    figures.center_errors_px.push_back(cv::norm(c - truth.centroid_px));
    const cv::Rect2d box(truth.bbox);
    if (truth.visible_area_px > 0 && c.x >= box.x && c.y >= box.y && c.x < box.x + box.width &&
        c.y < box.y + box.height) {
      ++figures.kept_frames;
    }
  }
}

// --- text and JSON output ---

std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string percent(double share) { return std::isfinite(share) ? fixed(100.0 * share, 1) + "%" : "n/a"; }

const char* mark(bool pass) { return pass ? "PASS" : "FAIL"; }

class JsonWriter {
 public:
  void begin(const std::string& key = {}) {
    separate(key);
    out_ += '{';
    first_ = true;
  }
  void end() {
    out_ += '}';
    first_ = false;
  }
  void value(const std::string& key, double v) {
    separate(key);
    out_ += number(v);
  }
  void value(const std::string& key, int v) {
    separate(key);
    out_ += std::to_string(v);
  }
  void value(const std::string& key, std::uint64_t v) {
    separate(key);
    out_ += std::to_string(v);
  }
  void value(const std::string& key, bool v) {
    separate(key);
    out_ += v ? "true" : "false";
  }
  void value(const std::string& key, const std::string& v) {
    separate(key);
    out_ += '"';
    for (const char ch : v) {
      if (ch == '"' || ch == '\\') out_ += '\\';
      out_ += ch;
    }
    out_ += '"';
  }
  std::string str() const { return out_; }

 private:
  void separate(const std::string& key) {
    if (!first_) out_ += ',';
    first_ = false;
    if (!key.empty()) {
      out_ += '"';
      out_ += key;
      out_ += "\":";
    }
  }
  std::string out_;
  bool first_ = true;
};

void json_detection(JsonWriter& w, const std::string& key, const DetectionEval& e) {
  w.begin(key);
  w.value("objects", e.objects);
  w.value("found_objects", e.found_objects);
  w.value("detections", e.detections);
  w.value("true_positives", e.true_positives);
  w.value("recall", e.recall());
  w.value("precision", e.precision());
  w.value("median_centroid_error_px", e.median_centroid_error());
  w.value("median_angle_error_deg", e.median_angle_error());
  w.value("angle_error_share_above_5_deg", e.angle_error_share_above(5.0));
  w.end();
}

void json_distances(JsonWriter& w, const std::string& key, const DistanceFigures& d) {
  w.begin(key);
  const std::pair<const char*, const ErrorStats*> readings[] = {
      {"plane", &d.plane}, {"center", &d.center}, {"left", &d.left}, {"right", &d.right}};
  for (const auto& [name, s] : readings) {
    w.begin(name);
    w.value("samples", s->samples);
    w.value("missing", s->missing);
    w.value("median_error_m", s->median_m());
    w.value("max_error_m", s->max_m());
    w.value("worst_frame", s->worst_frame);
    w.end();
  }
  w.end();
}

}  // namespace

double angle_error_deg(double a_deg, double b_deg) {
  const double diff = std::fmod(std::abs(a_deg - b_deg), 180.0);
  return std::min(diff, 180.0 - diff);
}

double median(std::vector<double> values) {
  if (values.empty()) return kNaN;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid), values.end());
  double m = values[mid];
  if (values.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}

double DetectionEval::angle_error_share_above(double deg) const {
  if (angle_errors_deg.empty()) return kNaN;
  const auto above = std::count_if(angle_errors_deg.begin(), angle_errors_deg.end(), [deg](double e) { return e > deg; });
  return static_cast<double>(above) / static_cast<double>(angle_errors_deg.size());
}

void DetectionEval::add(const cv::Mat& labels, const std::vector<Detection>& found, const TabletopFrame& frame) {
  if (labels.type() != CV_32SC1 || labels.size() != frame.labels.size() || frame.labels.type() != CV_16UC1) {
    throw std::invalid_argument("evaluation: predicted labels must be CV_32SC1 of the truth mask's size (" +
                                mat_type_name(labels.type()) + " " + std::to_string(labels.cols) + "x" +
                                std::to_string(labels.rows) + " given)");
  }
  std::map<int, int> predicted_area, truth_area;
  std::map<std::pair<int, int>, int> overlap;
  for (int y = 0; y < labels.rows; ++y) {
    const int* p = labels.ptr<int>(y);
    const unsigned short* t = frame.labels.ptr<unsigned short>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (p[x] > 0) ++predicted_area[p[x]];
      if (t[x] > 0) ++truth_area[t[x]];
      if (p[x] > 0 && t[x] > 0) ++overlap[{p[x], t[x]}];
    }
  }
  std::vector<bool> object_found(frame.objects.size(), false);
  for (const Detection& d : found) {
    ++detections;
    const ObjectTruth* best = nullptr;
    double best_iou = 0.5;
    for (const ObjectTruth& truth : frame.objects) {
      const auto it = overlap.find({d.label, truth.id});
      if (it == overlap.end()) continue;
      const double iou = it->second / static_cast<double>(predicted_area[d.label] + truth_area[truth.id] - it->second);
      if (iou >= best_iou && !object_found[static_cast<std::size_t>(truth.id - 1)]) {
        best_iou = iou;
        best = &truth;
      }
    }
    if (best == nullptr) continue;  // no match, or a duplicate of a matched object: a false positive
    ++true_positives;
    object_found[static_cast<std::size_t>(best->id - 1)] = true;
    centroid_errors_px.push_back(cv::norm(d.centroid_px - best->centroid_px));
    angle_errors_deg.push_back(angle_error_deg(d.grasp_angle_deg, best->grasp_angle_deg));
  }
  for (const ObjectTruth& truth : frame.objects) {
    if (truth.distractor || truth.visible_area_px == 0) continue;
    ++objects;
    if (object_found[static_cast<std::size_t>(truth.id - 1)]) ++found_objects;
  }
}

double ErrorStats::max_m() const {
  return errors_m.empty() ? kNaN : *std::max_element(errors_m.begin(), errors_m.end());
}

void ErrorStats::add(const std::optional<double>& value, const std::optional<double>& truth,
                     const std::string& frame_name) {
  ++samples;
  if (!value || !truth) {
    ++missing;
    return;
  }
  const double error = std::abs(*value - *truth);
  if (errors_m.empty() || error > max_m()) worst_frame = frame_name;
  errors_m.push_back(error);
}

double DistanceFigures::worst_max_m() const {
  double worst = kNaN;
  for (const ErrorStats* s : {&plane, &center, &left, &right}) {
    const double m = s->max_m();
    if (std::isfinite(m) && !(worst >= m)) worst = m;
  }
  return worst;
}

bool DistanceFigures::complete() const {
  for (const ErrorStats* s : {&plane, &center, &left, &right}) {
    if (s->missing > 0 || s->errors_m.empty()) return false;
  }
  return true;
}

void EvaluationOptions::validate() const {
  if (scenes < 1) throw std::invalid_argument("evaluation: scenes must be at least 1");
  if (tracking_sequences < 0) throw std::invalid_argument("evaluation: tracking_sequences must be at least 0");
  if (tracking_frames < 1) throw std::invalid_argument("evaluation: tracking_frames must be at least 1");
}

std::vector<EvaluationCheck> EvaluationReport::checks() const {
  const EvaluationThresholds& t = thresholds;
  auto check = [](std::string name, double value, double threshold, bool at_least) {
    const bool pass = at_least ? value >= threshold : value <= threshold;  // NaN fails
    return EvaluationCheck{std::move(name), value, threshold, at_least, pass};
  };
  // A missing distance reading fails its check: the worst error counts as infinite.
  auto distance_max = [](const DistanceFigures& d) {
    return d.complete() ? d.worst_max_m() : std::numeric_limits<double>::infinity();
  };
  std::vector<EvaluationCheck> out = {
      check("uncluttered.recall", uncluttered.recall(), t.min_recall, true),
      check("uncluttered.precision", uncluttered.precision(), t.min_precision, true),
      check("uncluttered.median_centroid_error_px", uncluttered.median_centroid_error(), t.max_centroid_error_px,
            false),
      check("uncluttered.median_angle_error_deg", uncluttered.median_angle_error(), t.max_angle_error_deg, false),
      check("distances.noise_free.max_error_m", distance_max(noise_free), t.max_noise_free_distance_error_m, false),
      check("distances.noisy.max_error_m", distance_max(noisy), t.max_noisy_distance_error_m, false),
  };
  if (options.tracking_sequences > 0) {
    out.push_back(check("tracking.kept_fraction", tracking.kept_fraction(), t.min_kept_fraction, true));
    out.push_back(
        check("tracking.median_center_error_px", tracking.median_center_error(), t.max_track_center_error_px, false));
  }
  return out;
}

bool EvaluationReport::passed() const {
  for (const EvaluationCheck& c : checks()) {
    if (!c.pass) return false;
  }
  return true;
}

EvaluationReport run_evaluation(const EvaluationOptions& options) {
  options.validate();
  const auto start = std::chrono::steady_clock::now();
  EvaluationReport report;
  report.options = options;
  RenderOptions noise_free_options;
  noise_free_options.noise = NoiseOptions::none();
  const TabletopRenderer noisy_renderer;
  const TabletopRenderer clean_renderer(noise_free_options);
  VisionPipeline pipeline;
  const DepthConfig& depth_config = pipeline.config().depth;

  for (int mode = 0; mode < 2; ++mode) {
    const bool cluttered = mode == 1;
    DetectionEval& detection = cluttered ? report.cluttered : report.uncluttered;
    for (int i = 0; i < options.scenes; ++i) {
      const std::uint64_t seed = options.seed + static_cast<std::uint64_t>(i);
      const TabletopScene scene = cluttered ? make_cluttered_scene(seed) : make_uncluttered_scene(seed);
      const TabletopFrame noisy = noisy_renderer.render(scene, seed);
      const TabletopFrame clean = clean_renderer.render(scene, seed);
      const HudDistances truth = hud_truth(clean.depth, depth_config);

      const VisionResult result = pipeline.process(noisy.color, noisy.depth);
      detection.add(result.labels, detections_of(result), noisy);
      const std::string name = std::string(cluttered ? "cluttered" : "uncluttered") + " seed " + std::to_string(seed);
      add_distances(report.noisy, result.distances, noisy, truth, name);

      const HudDistances hud = hud_distances(clean.depth, depth_config);
      Distances clean_distances;
      clean_distances.plane_m = plane_distance_m(clean.depth, depth_config);
      clean_distances.center_m = hud.center_m;
      clean_distances.left_m = hud.left_m;
      clean_distances.right_m = hud.right_m;
      add_distances(report.noise_free, clean_distances, clean, truth, name);
    }
  }

  for (int i = 0; i < options.tracking_sequences; ++i) {
    track_sequence(options.seed + 100000 + static_cast<std::uint64_t>(i), options.tracking_frames, noisy_renderer,
                   report.tracking);
  }
  report.run_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

std::string format_report_text(const EvaluationReport& r) {
  const EvaluationThresholds& t = r.thresholds;
  std::string s;
  auto line = [&s](const std::string& text) { s += text + "\n"; };
  auto pct = [](double v) { return fixed(100.0 * v, 1) + "%"; };
  line("vision-eval: " + std::to_string(r.options.scenes) + " scenes per mode, seed " + std::to_string(r.options.seed) +
       ", default noise for detection");
  line("");
  line("Detection (IoU >= 0.5)      uncluttered   threshold       cluttered (reported)");
  const DetectionEval& u = r.uncluttered;
  const DetectionEval& c = r.cluttered;
  char buf[256];
  std::snprintf(buf, sizeof buf, "  recall                    %-13s >= %-5s %s  %s", fixed(u.recall(), 3).c_str(),
                fixed(t.min_recall, 2).c_str(), mark(u.recall() >= t.min_recall), fixed(c.recall(), 3).c_str());
  line(buf);
  std::snprintf(buf, sizeof buf, "  precision                 %-13s >= %-5s %s  %s", fixed(u.precision(), 3).c_str(),
                fixed(t.min_precision, 2).c_str(), mark(u.precision() >= t.min_precision),
                fixed(c.precision(), 3).c_str());
  line(buf);
  std::snprintf(buf, sizeof buf, "  median centroid error px  %-13s <= %-5s %s  %s",
                fixed(u.median_centroid_error(), 2).c_str(), fixed(t.max_centroid_error_px, 1).c_str(),
                mark(u.median_centroid_error() <= t.max_centroid_error_px),
                fixed(c.median_centroid_error(), 2).c_str());
  line(buf);
  std::snprintf(buf, sizeof buf, "  median angle error deg    %-13s <= %-5s %s  %s",
                fixed(u.median_angle_error(), 2).c_str(), fixed(t.max_angle_error_deg, 1).c_str(),
                mark(u.median_angle_error() <= t.max_angle_error_deg), fixed(c.median_angle_error(), 2).c_str());
  line(buf);
  std::snprintf(buf, sizeof buf, "  angle error > 5 deg       %-13s (reported)  %s",
                percent(u.angle_error_share_above(5.0)).c_str(), percent(c.angle_error_share_above(5.0)).c_str());
  line(buf);
  std::snprintf(buf, sizeof buf, "  (objects found %d/%d, true detections %d/%d | cluttered %d/%d, %d/%d)",
                u.found_objects, u.objects, u.true_positives, u.detections, c.found_objects, c.objects,
                c.true_positives, c.detections);
  line(buf);
  line("");
  line("Distances (error vs truth, both modes, " + std::to_string(2 * r.options.scenes) + " frames)");
  const std::pair<const char*, const DistanceFigures*> sets[] = {{"noise-free", &r.noise_free},
                                                                 {"default noise", &r.noisy}};
  const double limits[] = {t.max_noise_free_distance_error_m, t.max_noisy_distance_error_m};
  for (int k = 0; k < 2; ++k) {
    const DistanceFigures& d = *sets[k].second;
    const bool pass = d.complete() && d.worst_max_m() <= limits[k];
    line(std::string("  ") + sets[k].first + " (max <= " + fixed(100.0 * limits[k], 0) + " cm): " + mark(pass));
    const std::pair<const char*, const ErrorStats*> readings[] = {
        {"plane", &d.plane}, {"center", &d.center}, {"left", &d.left}, {"right", &d.right}};
    for (const auto& [name, e] : readings) {
      std::snprintf(buf, sizeof buf, "    %-7s median %s cm  max %s cm (%s)  missing %d/%d", name,
                    fixed(100.0 * e->median_m(), 2).c_str(), fixed(100.0 * e->max_m(), 2).c_str(),
                    e->worst_frame.c_str(), e->missing, e->samples);
      line(buf);
    }
  }
  line("");
  const TrackingFigures& tr = r.tracking;
  line("Tracking (" + std::to_string(tr.sequences) + " uncluttered sequences x " +
       std::to_string(r.options.tracking_frames) + " frames, target nearest the centre)");
  if (tr.sequences == 0) {
    line("  not run");
  } else {
    std::snprintf(buf, sizeof buf,
                  "  frames kept               %-13s >= %-5s %s  (%d/%d; lost %d, failed selections %d)",
                  pct(tr.kept_fraction()).c_str(), pct(t.min_kept_fraction).c_str(),
                  mark(tr.kept_fraction() >= t.min_kept_fraction), tr.kept_frames, tr.frames, tr.lost_frames,
                  tr.failed_selections);
    line(buf);
    std::snprintf(buf, sizeof buf, "  median centre error px    %-13s <= %-5s %s",
                  fixed(tr.median_center_error(), 2).c_str(), fixed(t.max_track_center_error_px, 1).c_str(),
                  mark(tr.median_center_error() <= t.max_track_center_error_px));
    line(buf);
  }
  line("");
  line("Run time " + fixed(r.run_time_s, 1) + " s");
  line(std::string("Result: ") + (r.passed() ? "all thresholds PASS" : "some thresholds FAIL"));
  return s;
}

std::string format_report_json(const EvaluationReport& r) {
  JsonWriter w;
  w.begin();
  w.value("scenes", r.options.scenes);
  w.value("seed", r.options.seed);
  json_detection(w, "uncluttered", r.uncluttered);
  json_detection(w, "cluttered", r.cluttered);
  w.begin("distances");
  json_distances(w, "noise_free", r.noise_free);
  json_distances(w, "noisy", r.noisy);
  w.end();
  w.begin("tracking");
  w.value("sequences", r.tracking.sequences);
  w.value("frames", r.tracking.frames);
  w.value("kept_frames", r.tracking.kept_frames);
  w.value("lost_frames", r.tracking.lost_frames);
  w.value("failed_selections", r.tracking.failed_selections);
  w.value("kept_fraction", r.tracking.kept_fraction());
  w.value("median_center_error_px", r.tracking.median_center_error());
  w.end();
  w.begin("checks");
  for (const EvaluationCheck& c : r.checks()) {
    w.begin(c.name);
    w.value("value", c.value);
    w.value("threshold", c.threshold);
    w.value("at_least", c.at_least);
    w.value("pass", c.pass);
    w.end();
  }
  w.end();
  w.value("run_time_s", r.run_time_s);
  w.value("passed", r.passed());
  w.end();
  return w.str() + "\n";
}

}  // namespace vap::vision
