#include "vision/identification.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "vision/depth.hpp"  // mat_type_name

namespace vap::vision {
namespace {

void require(bool ok, const char* key, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("IdentificationConfig.") + key + ": " + what);
}

void check_inputs(const cv::Mat& image, const cv::Mat& mask) {
  if (image.empty()) throw std::invalid_argument("identification: empty image");
  if (image.type() != CV_8UC3) {
    throw std::invalid_argument("identification: unsupported image type " + mat_type_name(image.type()) +
                                " (expected CV_8UC3)");
  }
  if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != image.size())) {
    throw std::invalid_argument("identification: mask must be CV_8UC1 of the image size, got " +
                                mat_type_name(mask.type()) + " " + std::to_string(mask.cols) + "x" +
                                std::to_string(mask.rows));
  }
}

}  // namespace

void IdentificationConfig::validate() const {
  require(hue_bins >= 1 && hue_bins <= 180, "hue_bins", "must be in [1, 180]");
  require(saturation_bins >= 1 && saturation_bins <= 256, "saturation_bins", "must be in [1, 256]");
  require(grey_value_bins >= 1 && grey_value_bins <= 256, "grey_value_bins", "must be in [1, 256]");
  require(min_saturation >= 0 && min_saturation <= 255, "min_saturation", "must be in [0, 255]");
  require(min_value >= 0 && min_value <= 255, "min_value", "must be in [0, 255]");
  require(method >= cv::HISTCMP_CORREL && method <= cv::HISTCMP_KL_DIV, "method",
          "must be a cv::HistCompMethods value (0-5)");
}

ObjectIdentifier::ObjectIdentifier(IdentificationConfig config) : config_(config) { config_.validate(); }

bool ObjectIdentifier::higher_is_better() const {
  return config_.method == cv::HISTCMP_CORREL || config_.method == cv::HISTCMP_INTERSECT;
}

cv::Mat ObjectIdentifier::histogram(const cv::Mat& image, const cv::Rect& region, const cv::Mat& mask) const {
  check_inputs(image, mask);
  const int colour_bins = config_.hue_bins * config_.saturation_bins;
  cv::Mat hist = cv::Mat::zeros(1, colour_bins + config_.grey_value_bins, CV_32F);
  const cv::Rect full(0, 0, image.cols, image.rows);
  const cv::Rect r = region.area() > 0 ? (region & full) : full;
  if (r.area() <= 0) return hist;
  cv::Mat hsv;
  cv::cvtColor(image(r), hsv, cv::COLOR_BGR2HSV);
  auto* h = hist.ptr<float>(0);
  const int smin = config_.min_saturation;
  const int vmin = config_.min_value;
  double total = 0.0;
  for (int y = 0; y < hsv.rows; ++y) {
    const auto* p = hsv.ptr<cv::Vec3b>(y);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y + r.y) + r.x;
    for (int x = 0; x < hsv.cols; ++x) {
      if (m != nullptr && m[x] == 0) continue;
      const int hue = p[x][0];
      const int sat = p[x][1];
      const int val = p[x][2];
      if (val < vmin) continue;
      if (sat >= smin) {
        // Soft binning: each pixel is shared linearly between the two nearest
        // bin centres (hue circularly), so a colour on a bin edge does not
        // jump bins with a few grey levels of change.
        const double hf = hue * config_.hue_bins / 180.0 - 0.5;
        const double sf = (sat - smin) * config_.saturation_bins / double(256 - smin) - 0.5;
        const int h0 = static_cast<int>(std::floor(hf));
        const int s0 = static_cast<int>(std::floor(sf));
        const auto wh = static_cast<float>(hf - h0);
        const auto ws = static_cast<float>(sf - s0);
        const int nh = config_.hue_bins;
        const int ns = config_.saturation_bins;
        const int ha = (h0 % nh + nh) % nh;
        const int hb = (ha + 1) % nh;
        const int sa = std::clamp(s0, 0, ns - 1);
        const int sb = std::clamp(s0 + 1, 0, ns - 1);
        h[ha * ns + sa] += (1.f - wh) * (1.f - ws);
        h[ha * ns + sb] += (1.f - wh) * ws;
        h[hb * ns + sa] += wh * (1.f - ws);
        h[hb * ns + sb] += wh * ws;
      } else {
        const int nv = config_.grey_value_bins;
        const double vf = (val - vmin) * nv / double(256 - vmin) - 0.5;
        const int v0 = static_cast<int>(std::floor(vf));
        const auto wv = static_cast<float>(vf - v0);
        h[colour_bins + std::clamp(v0, 0, nv - 1)] += 1.f - wv;
        h[colour_bins + std::clamp(v0 + 1, 0, nv - 1)] += wv;
      }
      total += 1.0;
    }
  }
  if (total > 0.0) hist /= total;
  return hist;
}

void ObjectIdentifier::add_reference(const std::string& id, const cv::Mat& image, const cv::Mat& mask) {
  if (id.empty()) throw std::invalid_argument("identification: reference id must not be empty");
  if (id == kUnknownObjectId) throw std::invalid_argument("identification: reference id 'unknown' is reserved");
  cv::Mat hist = histogram(image, {}, mask);
  if (cv::sum(hist)[0] <= 0.0) {
    throw std::invalid_argument("identification: reference '" + id + "' holds no usable pixel");
  }
  references_.push_back({id, hist});
}

IdentificationResult ObjectIdentifier::identify(const cv::Mat& image, const cv::Rect& region,
                                                const cv::Mat& mask) const {
  const cv::Mat hist = histogram(image, region, mask);
  IdentificationResult result;
  if (references_.empty() || cv::sum(hist)[0] <= 0.0) return result;
  const bool higher = higher_is_better();
  double best = higher ? -std::numeric_limits<double>::infinity() : std::numeric_limits<double>::infinity();
  for (const Reference& ref : references_) {
    const double s = cv::compareHist(hist, ref.hist, config_.method);
    if (higher ? s > best : s < best) {
      best = s;
      result.best_id = ref.id;
    }
  }
  result.score = best;
  result.known = higher ? best >= config_.threshold : best <= config_.threshold;
  if (result.known) result.id = result.best_id;
  return result;
}

}  // namespace vap::vision
