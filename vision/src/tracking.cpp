#include "vision/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "vision/depth.hpp"  // mat_type_name

namespace vap::vision {
namespace {

void require(bool ok, const char* key, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("TrackerConfig.") + key + ": " + what);
}

void check_frame(const cv::Mat& frame, bool allow_gray) {
  if (frame.empty()) throw std::invalid_argument("tracking: empty frame");
  const int t = frame.type();
  if (t == CV_8UC3 || (allow_gray && t == CV_8UC1)) return;
  throw std::invalid_argument("tracking: unsupported frame type " + mat_type_name(t) +
                              (allow_gray ? " (expected CV_8UC3 or CV_8UC1)" : " (expected CV_8UC3)"));
}

cv::Rect clip(const cv::Rect& r, const cv::Size& size) { return r & cv::Rect(0, 0, size.width, size.height); }

cv::Point2d rect_center(const cv::Rect& r) { return {r.x + 0.5 * r.width, r.y + 0.5 * r.height}; }

cv::Rect scaled_about_center(const cv::Rect& r, double scale) {
  const cv::Point2d c = rect_center(r);
  const double w = r.width * scale;
  const double h = r.height * scale;
  return {static_cast<int>(std::lround(c.x - 0.5 * w)), static_cast<int>(std::lround(c.y - 0.5 * h)),
          std::max(1, static_cast<int>(std::lround(w))), std::max(1, static_cast<int>(std::lround(h)))};
}

// Saturated targets: hue x saturation. Unsaturated ones (grey, white), whose
// hue is noise: saturation x value.
const int kHueSatChannels[] = {0, 1};
const int kSatValChannels[] = {1, 2};
const float kHueRange[] = {0.f, 180.f};
const float kByteRange[] = {0.f, 256.f};
const float* kHueSatRanges[] = {kHueRange, kByteRange};
const float* kSatValRanges[] = {kByteRange, kByteRange};

const int* channels_for(bool saturated) { return saturated ? kHueSatChannels : kSatValChannels; }
const float** ranges_for(bool saturated) { return saturated ? kHueSatRanges : kSatValRanges; }

cv::Mat color_hist(const cv::Mat& hsv, const cv::Mat& mask, bool saturated, int bins0, int bins1) {
  const int sizes[] = {bins0, bins1};
  cv::Mat hist;
  cv::calcHist(&hsv, 1, channels_for(saturated), mask, hist, 2, sizes, ranges_for(saturated));
  return hist;
}

}  // namespace

void TrackerConfig::validate() const {
  require(hue_bins >= 1 && hue_bins <= 180, "hue_bins", "must be in [1, 180]");
  require(saturation_bins >= 1 && saturation_bins <= 256, "saturation_bins", "must be in [1, 256]");
  require(value_bins >= 1 && value_bins <= 256, "value_bins", "must be in [1, 256]");
  require(min_saturation >= 0 && min_saturation <= 255, "min_saturation", "must be in [0, 255]");
  require(min_value >= 0 && min_value <= 255, "min_value", "must be in [0, 255]");
  require(surround_scale >= 1.0, "surround_scale", "must be >= 1");
  require(camshift_max_iterations >= 1, "camshift_max_iterations", "must be >= 1");
  require(camshift_epsilon_px > 0.0, "camshift_epsilon_px", "must be > 0");
  require(max_area_growth >= 1.0, "max_area_growth", "must be >= 1");
  require(lost_mass_ratio >= 0.0 && lost_mass_ratio <= 1.0, "lost_mass_ratio", "must be in [0, 1]");
  require(lost_frames >= 1, "lost_frames", "must be >= 1");
  require(reacquire_mass_ratio > 0.0, "reacquire_mass_ratio", "must be > 0");
  require(max_appearance_distance >= 0.0 && max_appearance_distance <= 1.0, "max_appearance_distance",
          "must be in [0, 1]");
  require(reacquire_threshold >= 0 && reacquire_threshold <= 254, "reacquire_threshold", "must be in [0, 254]");
  require(cascade_scale_factor > 1.0, "cascade_scale_factor", "must be > 1");
  require(cascade_min_neighbors >= 0, "cascade_min_neighbors", "must be >= 0");
  require(cascade_min_size_px >= 1, "cascade_min_size_px", "must be >= 1");
  require(cascade_search_scale >= 0.0, "cascade_search_scale", "must be >= 0");
  require(cascade_max_jump_px >= 0.0, "cascade_max_jump_px", "must be >= 0");
}

ObjectTracker::ObjectTracker(TrackerConfig config) : config_(std::move(config)) {
  config_.validate();
  if (!config_.cascade_path.empty()) {
    mode_ = TrackerMode::kCascade;
    bool ok = false;
    try {
      ok = cascade_.load(config_.cascade_path);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok || cascade_.empty()) {
      throw std::invalid_argument("TrackerConfig.cascade_path: cannot load a cascade from '" + config_.cascade_path +
                                  "'");
    }
  }
}

void ObjectTracker::reset() {
  initialized_ = false;
  lost_ = false;
  misses_ = 0;
  hist_.release();
  model_hist_.release();
  init_mass_ = 0.0;
  init_area_ = 0.0;
  init_size_ = {};
  last_distance_ = 0.0;
  window_ = {};
  center_ = {};
}

cv::Mat ObjectTracker::back_project(const cv::Mat& frame, cv::Mat* hsv_out, cv::Mat* mask_out) const {
  cv::Mat hsv;
  cv::cvtColor(frame, hsv, cv::COLOR_BGR2HSV);
  cv::Mat bp;
  cv::calcBackProject(&hsv, 1, channels_for(use_saturation_mask_), hist_, bp, ranges_for(use_saturation_mask_));
  const int smin = use_saturation_mask_ ? config_.min_saturation : 0;
  cv::Mat mask;
  cv::inRange(hsv, cv::Scalar(0, smin, config_.min_value), cv::Scalar(180, 256, 256), mask);
  bp.setTo(0, ~mask);
  if (hsv_out != nullptr) *hsv_out = hsv;
  if (mask_out != nullptr) *mask_out = mask;
  return bp;
}

double ObjectTracker::appearance_distance(const cv::Mat& hsv, const cv::Mat& mask, const cv::Point2d& center) const {
  // The init box's size, centred on the tracked centre: the object's own
  // pixels when on target, table or a neighbour's when the window slid off.
  const cv::Rect core = clip(
      cv::Rect(static_cast<int>(std::lround(center.x - 0.5 * init_size_.width)),
               static_cast<int>(std::lround(center.y - 0.5 * init_size_.height)), init_size_.width, init_size_.height),
      hsv.size());
  if (core.area() <= 0) return 1.0;
  const cv::Mat roi = hsv(core);
  const cv::Mat roi_mask = mask(core);
  if (cv::countNonZero(roi_mask) == 0) return 1.0;
  const cv::Mat h = color_hist(roi, roi_mask, use_saturation_mask_, model_hist_.rows, model_hist_.cols);
  return cv::compareHist(model_hist_, h, cv::HISTCMP_BHATTACHARYYA);
}

void ObjectTracker::init(const cv::Mat& frame, const cv::Rect& box) {
  check_frame(frame, mode_ == TrackerMode::kCascade);
  const cv::Rect b = clip(box, frame.size());
  if (b.width < 2 || b.height < 2) {
    throw std::invalid_argument("tracking: init box must cover at least 2x2 pixels of the frame");
  }
  reset();
  if (mode_ == TrackerMode::kColor) {
    cv::Mat hsv;
    cv::cvtColor(frame, hsv, cv::COLOR_BGR2HSV);
    cv::Mat mask;
    cv::inRange(hsv, cv::Scalar(0, config_.min_saturation, config_.min_value), cv::Scalar(180, 256, 256), mask);
    // Decided on the central half of the box, which is the object's own even
    // when the box holds table around a rotated or round object.
    const cv::Rect core = clip(scaled_about_center(b, 0.5), frame.size());
    use_saturation_mask_ = cv::countNonZero(mask(core)) * 2 >= core.area();
    if (!use_saturation_mask_) {
      cv::inRange(hsv, cv::Scalar(0, 0, config_.min_value), cv::Scalar(180, 256, 256), mask);
    }
    cv::Mat box_mask = cv::Mat::zeros(frame.size(), CV_8UC1);
    mask(b).copyTo(box_mask(b));
    cv::Mat ring_mask = mask.clone();
    ring_mask(b).setTo(0);
    const cv::Rect outer = clip(scaled_about_center(b, config_.surround_scale), frame.size());
    cv::Mat outside = cv::Mat::ones(frame.size(), CV_8UC1) * 255;
    outside(outer).setTo(0);
    ring_mask.setTo(0, outside);

    const int bins0 = use_saturation_mask_ ? config_.hue_bins : config_.saturation_bins;
    const int bins1 = use_saturation_mask_ ? config_.saturation_bins : config_.value_bins;
    const cv::Mat h_box = color_hist(hsv, box_mask, use_saturation_mask_, bins0, bins1);
    const cv::Mat h_ring = color_hist(hsv, ring_mask, use_saturation_mask_, bins0, bins1);
    // Background-weighted histogram: the box's own distribution, damped where
    // the surroundings share the colour.
    cv::Mat weight;
    cv::divide(h_box, h_box + h_ring + 1e-6f, weight);
    model_hist_ = h_box.clone();
    hist_ = h_box.mul(weight);
    cv::normalize(hist_, hist_, 0, 255, cv::NORM_MINMAX);

    const cv::Mat bp = back_project(frame);
    init_mass_ = cv::sum(bp(b))[0];
    if (!(init_mass_ > 0.0)) {
      hist_.release();
      throw std::invalid_argument("tracking: the init box holds no trackable colour");
    }
  }
  init_area_ = b.area();
  init_size_ = b.size();
  window_ = b;
  center_ = rect_center(b);
  initialized_ = true;
}

TrackResult ObjectTracker::make_result(double confidence) const {
  TrackResult r;
  r.box = window_;
  r.center = center_;
  r.confidence = std::clamp(confidence, 0.0, 1.0);
  r.lost = lost_;
  r.frames_since_seen = misses_;
  r.appearance_distance = last_distance_;
  return r;
}

TrackResult ObjectTracker::update(const cv::Mat& frame) {
  if (!initialized_) throw std::logic_error("ObjectTracker::update called before init");
  check_frame(frame, mode_ == TrackerMode::kCascade);
  return mode_ == TrackerMode::kColor ? update_color(frame) : update_cascade(frame);
}

TrackResult ObjectTracker::update_color(const cv::Mat& frame) {
  cv::Mat hsv, mask;
  const cv::Mat bp = back_project(frame, &hsv, &mask);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, config_.camshift_max_iterations,
                                  config_.camshift_epsilon_px);
  const double max_area = config_.max_area_growth * init_area_;
  const bool check_appearance = config_.max_appearance_distance < 1.0;

  // One CamShift run from `start`; returns the window mass (0 when it collapsed).
  auto shift_from = [&](cv::Rect start, cv::Rect& out_window, cv::Point2d& out_center) {
    start = clip(start, frame.size());
    if (start.area() <= 0) return 0.0;
    cv::Rect w = start;
    const cv::RotatedRect rr = cv::CamShift(bp, w, criteria);
    w = clip(w, frame.size());
    if (w.area() <= 0 || rr.size.area() <= 0.f) return 0.0;
    if (w.area() > max_area) w = clip(scaled_about_center(w, std::sqrt(max_area / w.area())), frame.size());
    out_window = w;
    out_center = cv::Point2d(rr.center.x, rr.center.y);
    return cv::sum(bp(w))[0];
  };
  auto looks_right = [&](const cv::Point2d& c) {
    if (!check_appearance) return true;
    last_distance_ = appearance_distance(hsv, mask, c);
    return last_distance_ <= config_.max_appearance_distance;
  };
  // The back-projection blob with the most mass among those meeting `near`
  // (anywhere when empty) as window and centre; 0 when none reaches `min_mass` or it
  // does not look like the target.
  auto best_blob = [&](double min_mass, const cv::Rect& near, cv::Rect& out_window, cv::Point2d& out_center) {
    // Smoothed first: noise scatters a target's pixels over bins of
    // different weight, which would break its blob into fragments.
    cv::Mat smooth;
    cv::blur(bp, smooth, cv::Size(5, 5));
    cv::Mat binary = smooth > config_.reacquire_threshold;
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);
    double best_mass = 0.0;
    cv::Rect best;
    for (int i = 1; i < n; ++i) {
      const cv::Rect r(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                       stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
      if (!near.empty() && (r & near).empty()) continue;
      const double m = cv::sum(bp(r))[0];
      if (m > best_mass) {
        best_mass = m;
        best = r;
      }
    }
    if (best_mass <= 0.0 || best_mass < min_mass) return 0.0;
    // The blob itself (its back-projection centroid), not a CamShift from it:
    // CamShift would slide back onto whatever attracted the window.
    const cv::Moments mo = cv::moments(bp(best), false);
    if (!(mo.m00 > 0.0)) return 0.0;
    const cv::Point2d c(best.x + mo.m10 / mo.m00, best.y + mo.m01 / mo.m00);
    if (!looks_right(c)) return 0.0;
    out_window = best;
    out_center = c;
    return best_mass;
  };

  double mass = 0.0;
  last_distance_ = 0.0;
  if (!lost_) {
    cv::Rect w;
    cv::Point2d c;
    mass = shift_from(window_, w, c);
    bool ok = mass >= config_.lost_mass_ratio * init_mass_;
    if (ok && !looks_right(c)) {
      // The window slid off the target (onto a shadow, the table, a
      // neighbour), typically by growing onto it. First a mean shift with an
      // init-sized window from the last centre, which cannot grow; then the
      // strongest nearby blob (touching the window scaled by surround_scale).
      // Either must look like the target.
      cv::Rect ms = clip(cv::Rect(static_cast<int>(std::lround(center_.x - 0.5 * init_size_.width)),
                                  static_cast<int>(std::lround(center_.y - 0.5 * init_size_.height)), init_size_.width,
                                  init_size_.height),
                         frame.size());
      ok = false;
      if (ms.area() > 0) {
        cv::meanShift(bp, ms, criteria);
        ms = clip(ms, frame.size());
        const cv::Moments mo = cv::moments(bp(ms), false);
        if (mo.m00 > 0.0) {
          const cv::Point2d mc(ms.x + mo.m10 / mo.m00, ms.y + mo.m01 / mo.m00);
          const double m = mo.m00;
          if (m >= config_.lost_mass_ratio * init_mass_ && looks_right(mc)) {
            w = ms;
            c = mc;
            mass = m;
            ok = true;
          }
        }
      }
      if (!ok) {
        cv::Rect bw;
        cv::Point2d bc;
        const double m = best_blob(config_.lost_mass_ratio * init_mass_,
                                   clip(scaled_about_center(window_, config_.surround_scale), frame.size()), bw, bc);
        if (m > 0.0) {
          w = bw;
          c = bc;
          mass = m;
          ok = true;
        }
      }
      // Otherwise a miss: the window follows the CamShift result meanwhile.
    }
    if (mass > 0.0) {
      window_ = w;
      center_ = c;
    }
    if (!ok) {
      if (++misses_ >= config_.lost_frames) lost_ = true;
    } else {
      misses_ = 0;
    }
  }
  if (lost_) {
    // Re-acquisition: the back-projection blob with the most mass anywhere.
    cv::Rect w;
    cv::Point2d c;
    const double m = best_blob(config_.reacquire_mass_ratio * init_mass_, cv::Rect(), w, c);
    if (m > 0.0) {
      window_ = w;
      center_ = c;
      mass = m;
      lost_ = false;
      misses_ = 0;
    }
  }
  return make_result(mass / init_mass_);
}

TrackResult ObjectTracker::update_cascade(const cv::Mat& frame) {
  cv::Mat gray;
  if (frame.channels() == 3) {
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = frame;
  }
  cv::equalizeHist(gray, gray);
  // While tracking, search near the last box only (and for detections at most
  // twice its size); while lost, the whole frame.
  const cv::Rect frame_rect(0, 0, gray.cols, gray.rows);
  cv::Rect search = frame_rect;
  cv::Size max_size;
  if (!lost_ && config_.cascade_search_scale > 0.0) {
    search = clip(scaled_about_center(window_, config_.cascade_search_scale), gray.size());
    max_size = cv::Size(2 * window_.width, 2 * window_.height);
  }
  std::vector<cv::Rect> detections;
  const cv::Size min_size(config_.cascade_min_size_px, config_.cascade_min_size_px);
  if (search.width >= min_size.width && search.height >= min_size.height) {
    cascade_.detectMultiScale(gray(search), detections, config_.cascade_scale_factor, config_.cascade_min_neighbors, 0,
                              min_size, max_size);
    for (cv::Rect& d : detections) d += search.tl();
  }
  double best_d = std::numeric_limits<double>::infinity();
  const cv::Rect* best = nullptr;
  for (const cv::Rect& d : detections) {
    const cv::Point2d c = rect_center(d);
    const double dist = std::hypot(c.x - center_.x, c.y - center_.y);
    if (dist < best_d) {
      best_d = dist;
      best = &d;
    }
  }
  const bool associated =
      best != nullptr && (lost_ || config_.cascade_max_jump_px <= 0.0 || best_d <= config_.cascade_max_jump_px);
  if (associated) {
    window_ = *best;
    center_ = rect_center(*best);
    lost_ = false;
    misses_ = 0;
    return make_result(1.0);
  }
  if (++misses_ >= config_.lost_frames) lost_ = true;
  return make_result(0.0);
}

}  // namespace vap::vision
