#include "vision/background_difference.hpp"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "vision/depth.hpp"  // mat_type_name

namespace vap::vision {
namespace {

void require(bool ok, const char* key, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("BackgroundConfig.") + key + ": " + what);
}

void check_frame(const cv::Mat& frame) {
  if (frame.empty()) throw std::invalid_argument("background: empty frame");
  if (frame.type() != CV_8UC3 && frame.type() != CV_8UC1) {
    throw std::invalid_argument("background: unsupported frame type " + mat_type_name(frame.type()) +
                                " (expected CV_8UC3 or CV_8UC1)");
  }
}

std::string size_text(const cv::Size& s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

}  // namespace

void BackgroundConfig::validate() const {
  require(threshold >= 0 && threshold <= 254, "threshold", "must be in [0, 254]");
  require(morph_kernel_px >= 0 && (morph_kernel_px <= 1 || morph_kernel_px % 2 == 1), "morph_kernel_px",
          "must be 0, 1 or odd");
  require(min_area_px >= 1, "min_area_px", "must be >= 1");
  require(learning_rate > 0.0 && learning_rate <= 1.0, "learning_rate", "must be in (0, 1]");
  require(shadow_min_ratio > 0.0 && shadow_min_ratio <= shadow_max_ratio, "shadow_min_ratio",
          "must be in (0, shadow_max_ratio]");
  require(shadow_max_ratio < 1.0, "shadow_max_ratio", "must be < 1");
  require(shadow_max_spread >= 0.0, "shadow_max_spread", "must be >= 0");
}

BackgroundModel::BackgroundModel(BackgroundConfig config) : config_(config) { config_.validate(); }

void BackgroundModel::set_background(const cv::Mat& frame) {
  check_frame(frame);
  frame.convertTo(background_, CV_32F);
  frame_type_ = frame.type();
}

void BackgroundModel::accumulate(const cv::Mat& frame) {
  check_frame(frame);
  if (background_.empty() || frame.type() != frame_type_ || frame.size() != background_.size()) {
    set_background(frame);
    return;
  }
  cv::accumulateWeighted(frame, background_, config_.learning_rate);
}

void BackgroundModel::check_matches(const cv::Mat& frame) const {
  if (background_.empty()) throw std::logic_error("BackgroundModel: no background set");
  check_frame(frame);
  if (frame.type() != frame_type_) {
    throw std::invalid_argument("background: frame type " + mat_type_name(frame.type()) +
                                " does not match the background type " + mat_type_name(frame_type_));
  }
  if (frame.size() != background_.size()) {
    throw std::invalid_argument("background: frame size " + size_text(frame.size()) +
                                " does not match the background size " + size_text(background_.size()));
  }
}

cv::Mat BackgroundModel::foreground_mask(const cv::Mat& frame) const {
  check_matches(frame);
  cv::Mat f;
  frame.convertTo(f, CV_32F);
  const int channels = frame.channels();
  cv::Mat mask(frame.size(), CV_8UC1);
  const auto thr = static_cast<float>(config_.threshold);
  const auto rmin = static_cast<float>(config_.shadow_min_ratio);
  const auto rmax = static_cast<float>(config_.shadow_max_ratio);
  const auto spread = static_cast<float>(config_.shadow_max_spread);
  for (int y = 0; y < f.rows; ++y) {
    const float* p = f.ptr<float>(y);
    const float* b = background_.ptr<float>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < f.cols; ++x) {
      float diff = 0.f;
      float lo = 1e9f;
      float hi = -1e9f;
      for (int c = 0; c < channels; ++c) {
        const float pv = p[x * channels + c];
        const float bv = b[x * channels + c];
        diff = std::max(diff, std::abs(pv - bv));
        const float ratio = pv / std::max(bv, 1.f);
        lo = std::min(lo, ratio);
        hi = std::max(hi, ratio);
      }
      bool fg = diff > thr;
      if (fg && config_.suppress_shadows && lo >= rmin && hi <= rmax && hi - lo <= spread) fg = false;
      m[x] = fg ? 255 : 0;
    }
  }
  if (config_.morph_kernel_px > 1) {
    const cv::Mat k =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(config_.morph_kernel_px, config_.morph_kernel_px));
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN, k);
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, k);
  }
  return mask;
}

std::vector<Blob> BackgroundModel::detect(const cv::Mat& frame) const {
  const cv::Mat mask = foreground_mask(frame);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
  std::vector<Blob> blobs;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    if (area < config_.min_area_px) continue;
    Blob b;
    b.bbox = cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                      stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
    b.centroid = cv::Point2d(centroids.at<double>(i, 0), centroids.at<double>(i, 1));
    b.area_px = area;
    blobs.push_back(b);
  }
  std::sort(blobs.begin(), blobs.end(), [](const Blob& a, const Blob& b) { return a.area_px > b.area_px; });
  return blobs;
}

}  // namespace vap::vision
