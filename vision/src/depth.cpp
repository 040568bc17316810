#include "vision/depth.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

namespace vap::vision {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kMaxPlaneBins = 1e6;
// An object's top needs valid depth in a third of its window (as the pick
// behaviour's depth_at asks).
constexpr double kObjectHeightValidFraction = 1.0 / 3.0;

void require(bool ok, const std::string& key, const std::string& what) {
  if (!ok) throw std::invalid_argument("DepthConfig." + key + ": " + what);
}

void check_depth(const cv::Mat& depth) {
  if (depth.empty()) throw std::invalid_argument("depth: empty image");
  if (depth.type() != CV_16UC1 && depth.type() != CV_32FC1) {
    throw std::invalid_argument("depth: unsupported type " + mat_type_name(depth.type()) +
                                " (expected CV_16UC1 millimetres or CV_32FC1 metres)");
  }
}

// Valid range in both encodings: metres for float, whole millimetres for 16U
// (compared as integers, so 100 mm is exactly the 0.1 m default bound).
struct Range {
  float lo_m;
  float hi_m;
  int lo_mm;
  int hi_mm;
  explicit Range(const DepthConfig& c)
      : lo_m(static_cast<float>(c.min_range_m)),
        hi_m(static_cast<float>(c.max_range_m)),
        lo_mm(static_cast<int>(std::ceil(c.min_range_m * 1000.0 - 1e-9))),
        hi_mm(static_cast<int>(std::min(65535.0, std::floor(c.max_range_m * 1000.0 + 1e-9)))) {}
};

// Metres, or NaN for a hole. NaN and +-inf fail both comparisons / the range.
inline float to_m(std::uint16_t v, const Range& r) {
  const int mm = v;
  return (mm != 0 && mm >= r.lo_mm && mm <= r.hi_mm) ? static_cast<float>(mm) * 0.001f : kNaN;
}
inline float to_m(float v, const Range& r) { return (v >= r.lo_m && v <= r.hi_m) ? v : kNaN; }

// Calls f(T{}) with T the pixel type of a checked depth Mat.
template <class F>
void dispatch(const cv::Mat& depth, F&& f) {
  if (depth.type() == CV_16UC1) {
    f(std::uint16_t{});
  } else {
    f(float{});
  }
}

// Median of valid samples of `depth` in `roi` on a grid of at least
// `stride` (more when the region holds over hud_max_samples of them); nullopt
// when fewer than `min_valid_fraction` of the samples are valid.
template <class T>
std::optional<double> region_median(const cv::Mat& depth, const cv::Rect& roi, const DepthConfig& c, const Range& r,
                                    int stride, double min_valid_fraction, std::vector<float>& buf) {
  if (roi.width <= 0 || roi.height <= 0) return std::nullopt;
  const double area = static_cast<double>(roi.width) * static_cast<double>(roi.height);
  const int s = std::max(stride, static_cast<int>(std::ceil(std::sqrt(area / c.hud_max_samples))));
  const int x0 = roi.x + std::min(s / 2, roi.width - 1);
  const int y0 = roi.y + std::min(s / 2, roi.height - 1);
  buf.clear();
  buf.reserve(static_cast<std::size_t>(area / (static_cast<double>(s) * s)) + roi.width / s + roi.height / s + 2);
  long sampled = 0;
  for (int y = y0; y < roi.y + roi.height; y += s) {
    const T* row = depth.ptr<T>(y);
    for (int x = x0; x < roi.x + roi.width; x += s) {
      ++sampled;
      const float m = to_m(row[x], r);
      if (m == m) buf.push_back(m);
    }
  }
  const double needed = std::max(1.0, std::ceil(min_valid_fraction * static_cast<double>(sampled)));
  if (static_cast<double>(buf.size()) < needed) return std::nullopt;
  const std::size_t mid = buf.size() / 2;
  std::nth_element(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(mid), buf.end());
  double med = buf[mid];
  if (buf.size() % 2 == 0) {
    const float lower = *std::max_element(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(mid));
    med = 0.5 * (med + static_cast<double>(lower));
  }
  return med;
}

}  // namespace

void DepthConfig::validate() const {
  require(std::isfinite(min_range_m) && min_range_m > 0.0, "min_range_m", "must be finite and > 0");
  require(std::isfinite(max_range_m) && max_range_m > min_range_m, "max_range_m", "must be finite and > min_range_m");
  require(std::isfinite(plane_bin_m) && plane_bin_m > 0.0, "plane_bin_m", "must be finite and > 0");
  require((max_range_m - min_range_m) / plane_bin_m <= kMaxPlaneBins, "plane_bin_m",
          "too small for the range (more than 1e6 bins)");
  require(std::isfinite(plane_min_peak_fraction) && plane_min_peak_fraction > 0.0 && plane_min_peak_fraction <= 1.0,
          "plane_min_peak_fraction", "must be in (0, 1]");
  require(
      std::isfinite(plane_min_border_fraction) && plane_min_border_fraction >= 0.0 && plane_min_border_fraction <= 1.0,
      "plane_min_border_fraction", "must be in [0, 1]");
  require(plane_peak_window_bins >= 0 && plane_peak_window_bins <= 1000, "plane_peak_window_bins",
          "must be in [0, 1000]");
  require(plane_stride >= 1, "plane_stride", "must be >= 1");
  require(std::isfinite(plane_max_object_height_m) && plane_max_object_height_m >= 0.0, "plane_max_object_height_m",
          "must be finite and >= 0");
  require(std::isfinite(hud_center_fraction) && hud_center_fraction > 0.0 && hud_center_fraction <= 1.0,
          "hud_center_fraction", "must be in (0, 1]");
  require(std::isfinite(hud_side_fraction) && hud_side_fraction > 0.0 && hud_side_fraction <= 0.5, "hud_side_fraction",
          "must be in (0, 0.5]");
  require(hud_stride >= 1, "hud_stride", "must be >= 1");
  require(object_height_window_px >= 0 && object_height_window_px <= 100, "object_height_window_px",
          "must be in [0, 100]");
  require(hud_max_samples >= 1, "hud_max_samples", "must be >= 1");
  require(std::isfinite(hud_min_valid_fraction) && hud_min_valid_fraction >= 0.0 && hud_min_valid_fraction <= 1.0,
          "hud_min_valid_fraction", "must be in [0, 1]");
  require(segmentation_blur_ksize >= 3 && segmentation_blur_ksize % 2 == 1 && segmentation_blur_ksize <= 101,
          "segmentation_blur_ksize", "must be odd and in [3, 101]");
}

std::string mat_type_name(int type) {
  static const char* const kDepths[] = {"CV_8U", "CV_8S", "CV_16U", "CV_16S", "CV_32S", "CV_32F", "CV_64F", "CV_16F"};
  return std::string(kDepths[CV_MAT_DEPTH(type)]) + "C" + std::to_string(CV_MAT_CN(type));
}

cv::Mat depth_to_meters(const cv::Mat& depth, const DepthConfig& config) {
  config.validate();
  check_depth(depth);
  const Range r(config);
  cv::Mat out(depth.size(), CV_32FC1);
  dispatch(depth, [&](auto tag) {
    using T = decltype(tag);
    for (int y = 0; y < depth.rows; ++y) {
      const T* in = depth.ptr<T>(y);
      float* o = out.ptr<float>(y);
      for (int x = 0; x < depth.cols; ++x) o[x] = to_m(in[x], r);
    }
  });
  return out;
}

cv::Mat valid_depth_mask(const cv::Mat& depth, const DepthConfig& config) {
  const cv::Mat m = depth_to_meters(depth, config);
  cv::Mat mask;
  cv::compare(m, m, mask, cv::CMP_EQ);  // NaN != NaN
  return mask;
}

// §4.1.1: "we calculate the distribution of measured distances with a 0.5cm
// bin width ... From this distribution, we select the peak count at the least
// distance from the image sensor as the distance to the image plane."
// Reading: the "imaging plane" is the surface being imaged (table / bin floor
// the objects rest on), not the camera's image plane; "the peak at the least
// distance" is, of the histogram's peaks, the nearest one to the camera, which
// separates the table from anything seen beyond it (floor past the table edge,
// which can hold more pixels than the table). "Peak" is not defined; we make
// it robust in two ways:
// - Mass: the histogram is box-smoothed over +-plane_peak_window_bins (this
//   window mass is the peak's mass); a peak is a local maximum of the smoothed
//   histogram whose mass is at least plane_min_peak_fraction of the valid
//   pixels, so a few noise or flying pixels, and small object tops, never form
//   a peak.
// - Support: the support surface surrounds the objects it carries and runs
//   out of the view, while an object top is an island inside the view. The
//   frame outline is sampled: on every sampled row and column, the outermost
//   valid pixel from each end (so an invalid band along the border, common
//   after depth registration, and holes are looked through). A peak is a
//   candidate only if its window holds at least plane_min_border_fraction of
//   these outline samples, or if it is the most massive peak (a table seen
//   whole, surrounded by floor, still counts when it dominates the view).
//   On the synthetic scenes (seeds 1..1600, both modes, with and without
//   noise) the table holds nearly all the outline and object tops almost
//   none: any threshold in [0.02, 1] finds the table. The default 0.2 leaves
//   room for a real table seen only in a corner quarter of the view (about a
//   quarter of the outline) while rejecting objects cut by the frame.
// The plane is the nearest candidate. Without the support test (fraction 0)
// an object top holding more than plane_min_peak_fraction of the frame, e.g.
// a large box in a heap, is nearer than the table and would be taken as the
// plane (as happens in cluttered scenes).
// Of candidates at most plane_max_object_height_m apart, the farther is taken
// (the nearer one is an object top standing on it): close up, a large object
// top cut by the frame holds a large part of the outline and may hold more
// pixels than the table around it (a 13 x 9.3 x 7 cm box at the grasp height
// fills 55% of the view), and was taken as the plane, so the object measured
// 0 cm tall.
// Known limits: an object top that fills the view so far that the table
// around it holds no peak is taken as the plane; a table that does not reach
// the border and is smaller than the floor around it is passed over for the
// floor; a support surface that is strongly tilted spreads over many bins and
// may form no peak (nullopt, or a nearer flat surface).
std::optional<double> plane_distance_m(const cv::Mat& depth, const DepthConfig& config) {
  config.validate();
  check_depth(depth);
  const Range r(config);
  const double lo = config.min_range_m;
  const double bin = config.plane_bin_m;
  const double inv_bin = 1.0 / bin;
  const int nbins = static_cast<int>(std::floor((config.max_range_m - lo) / bin)) + 1;
  std::vector<long> count(static_cast<std::size_t>(nbins), 0);
  std::vector<double> sum(static_cast<std::size_t>(nbins), 0.0);
  std::vector<long> outline(static_cast<std::size_t>(nbins), 0);
  long valid = 0;
  long outline_total = 0;
  const int s = config.plane_stride;
  auto bin_of = [&](float m) {
    return static_cast<std::size_t>(
        std::min(nbins - 1, std::max(0, static_cast<int>((static_cast<double>(m) - lo) * inv_bin))));
  };
  dispatch(depth, [&](auto tag) {
    using T = decltype(tag);
    for (int y = 0; y < depth.rows; y += s) {
      const T* row = depth.ptr<T>(y);
      for (int x = 0; x < depth.cols; x += s) {
        const float m = to_m(row[x], r);
        if (!(m == m)) continue;
        const std::size_t b = bin_of(m);
        ++count[b];
        sum[b] += static_cast<double>(m);
        ++valid;
      }
    }
    if (valid == 0) return;
    // Outline: the outermost valid sample from each end of every sampled row
    // and column (each scan stops at the first valid sample; a row or column
    // with none adds nothing).
    const int last_x = (depth.cols - 1) / s * s;
    const int last_y = (depth.rows - 1) / s * s;
    auto add = [&](float m) {
      ++outline[bin_of(m)];
      ++outline_total;
    };
    for (int y = 0; y < depth.rows; y += s) {
      const T* row = depth.ptr<T>(y);
      int a = 0;
      for (; a <= last_x; a += s) {
        const float m = to_m(row[a], r);
        if (m == m) {
          add(m);
          break;
        }
      }
      for (int b = last_x; b > a; b -= s) {
        const float m = to_m(row[b], r);
        if (m == m) {
          add(m);
          break;
        }
      }
    }
    for (int x = 0; x < depth.cols; x += s) {
      int a = 0;
      for (; a <= last_y; a += s) {
        const float m = to_m(depth.ptr<T>(a)[x], r);
        if (m == m) {
          add(m);
          break;
        }
      }
      for (int b = last_y; b > a; b -= s) {
        const float m = to_m(depth.ptr<T>(b)[x], r);
        if (m == m) {
          add(m);
          break;
        }
      }
    }
  });
  if (valid == 0) return std::nullopt;

  // Prefix sums give the window mass (and outline mass) of every bin in O(1).
  std::vector<long> prefix(static_cast<std::size_t>(nbins) + 1, 0);
  std::vector<double> prefix_sum(static_cast<std::size_t>(nbins) + 1, 0.0);
  std::vector<long> prefix_outline(static_cast<std::size_t>(nbins) + 1, 0);
  for (int i = 0; i < nbins; ++i) {
    const auto k = static_cast<std::size_t>(i);
    prefix[k + 1] = prefix[k] + count[k];
    prefix_sum[k + 1] = prefix_sum[k] + sum[k];
    prefix_outline[k + 1] = prefix_outline[k] + outline[k];
  }
  const int w = config.plane_peak_window_bins;
  auto lo_i = [&](int i) { return static_cast<std::size_t>(std::max(0, i - w)); };
  auto hi_i = [&](int i) { return static_cast<std::size_t>(std::min(nbins, i + w + 1)); };
  auto mass = [&](int i) -> long { return (i < 0 || i >= nbins) ? 0 : prefix[hi_i(i)] - prefix[lo_i(i)]; };
  const double needed = config.plane_min_peak_fraction * static_cast<double>(valid);
  const double outline_needed = config.plane_min_border_fraction * static_cast<double>(outline_total);

  // Peaks with enough mass, nearest first; remember the most massive one.
  struct Peak {
    int bin;
    long mass;
    long outline;
  };
  std::vector<Peak> peaks;
  for (int i = 0; i < nbins; ++i) {
    const long m = mass(i);
    if (m == 0 || static_cast<double>(m) < needed || m <= mass(i - 1)) continue;
    int j = i + 1;  // rose into i; walk the plateau, a peak if it then descends
    while (j < nbins && mass(j) == m) ++j;
    if (j < nbins && mass(j) > m) {
      i = j - 1;
      continue;
    }
    const int peak = (i + j - 1) / 2;
    peaks.push_back({peak, m, prefix_outline[hi_i(peak)] - prefix_outline[lo_i(peak)]});
    i = j - 1;
  }
  if (peaks.empty()) return std::nullopt;
  long max_mass = 0;
  for (const Peak& p : peaks) max_mass = std::max(max_mass, p.mass);
  const auto depth_of = [&](const Peak& p) {
    return (prefix_sum[hi_i(p.bin)] - prefix_sum[lo_i(p.bin)]) / static_cast<double>(p.mass);
  };
  // The nearest candidate; but a candidate with another one at most an
  // object's height behind it is an object top standing on that one (close
  // up, a large top cut by the frame holds much of the outline, or more
  // pixels than the table around it), so the farther one is taken, and so on
  // along the chain. A floor beyond the table's edge is far more than an
  // object's height behind the table and ends the chain.
  std::optional<double> plane;
  for (const Peak& p : peaks) {
    if (static_cast<double>(p.outline) < outline_needed && p.mass != max_mass) continue;
    const double d = depth_of(p);
    if (plane && d - *plane > config.plane_max_object_height_m) break;
    plane = d;
  }
  return plane;  // set: the most massive peak is a candidate
}

HudDistances hud_distances(const cv::Mat& depth, const DepthConfig& config) {
  config.validate();
  check_depth(depth);
  const Range r(config);
  const int W = depth.cols;
  const int H = depth.rows;
  const int cw = std::max(1, static_cast<int>(std::lround(W * config.hud_center_fraction)));
  const int ch = std::max(1, static_cast<int>(std::lround(H * config.hud_center_fraction)));
  const cv::Rect center((W - cw) / 2, (H - ch) / 2, cw, ch);
  const int sw = static_cast<int>(std::floor(W * config.hud_side_fraction));
  const cv::Rect left(0, 0, sw, H);
  const cv::Rect right(W - sw, 0, sw, H);
  HudDistances out;
  std::vector<float> buf;
  dispatch(depth, [&](auto tag) {
    using T = decltype(tag);
    const auto median = [&](const cv::Rect& roi) {
      return region_median<T>(depth, roi, config, r, config.hud_stride, config.hud_min_valid_fraction, buf);
    };
    out.center_m = median(center);
    out.left_m = median(left);
    out.right_m = median(right);
  });
  return out;
}

std::optional<double> height_above_plane_m(const cv::Mat& depth, cv::Point2d px, double plane_m,
                                           const DepthConfig& config) {
  check_depth(depth);
  const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
  const int k = config.object_height_window_px;
  const cv::Rect roi = cv::Rect(u - k, v - k, 2 * k + 1, 2 * k + 1) & cv::Rect(0, 0, depth.cols, depth.rows);
  std::optional<double> top;
  std::vector<float> buf;
  dispatch(depth, [&](auto tag) {
    using T = decltype(tag);
    top = region_median<T>(depth, roi, config, Range(config), 1, kObjectHeightValidFraction, buf);
  });
  if (!top) return std::nullopt;
  return plane_m - *top;
}

// Thesis alg. 4.5:
//   D_filter  = D - blur(D);  D_unsharp = D_filter . D
//   L = min + (max-min)/4;  U = max - (max-min)/4   (min, max of D_unsharp)
//   D_contour = Canny(D_unsharp, L, U);  D_seg = MarchingSquares(1 - D_contour)
// Ambiguities and the choices made here:
// - The prose says "the lower and upper quartile of the unsharp mask filter",
//   the pseudo-code takes the quarter points of its range. We follow the
//   pseudo-code (on a mostly flat scene the statistical quartiles of D_unsharp
//   sit inside the sensor noise, so every noise ripple would be an edge).
// - L and U are values of D_unsharp, while Canny compares gradient magnitudes,
//   which do not depend on an offset. We use them relative to min:
//   low = (max-min)/4, high = 3(max-min)/4, compared with the 3x3 Sobel
//   gradient (L1 norm, OpenCV's default) of D_unsharp. This is exactly
//   Canny(D_unsharp normalised to 0..255, 63.75, 191.25), i.e. what the
//   pseudo-code does on an 8-bit image. Result is independent of the depth unit.
// - blur: a box blur of segmentation_blur_ksize (the thesis names no kernel).
// - Holes (not addressed by the thesis): the blur is normalised over valid
//   pixels only, D_unsharp is 0 in holes, min/max are over valid pixels, and
//   holes belong to no region (label 0).
// - MarchingSquares labelling: connected components of the valid
//   non-boundary pixels, 4-connected (Canny lines are 8-connected, so
//   8-connected regions would leak through their diagonal steps).
DepthSegmentation segment_depth(const cv::Mat& depth, const DepthConfig& config) {
  config.validate();
  check_depth(depth);
  const Range r(config);
  // Per-thread scratch: large temporaries are reused from call to call (a
  // fresh allocation of each costs page faults that dominate the run time).
  thread_local cv::Mat d0;       // depth in metres, 0 in holes
  thread_local cv::Mat valid_f;  // 1 valid, 0 hole
  thread_local cv::Mat blur_d;   // becomes D_unsharp
  thread_local cv::Mat blur_v;
  thread_local cv::Mat dx;
  thread_local cv::Mat dy;
  thread_local cv::Mat regions;
  const cv::Size size = depth.size();
  d0.create(size, CV_32FC1);
  valid_f.create(size, CV_32FC1);
  regions.create(size, CV_8UC1);
  long valid_count = 0;
  dispatch(depth, [&](auto tag) {
    using T = decltype(tag);
    for (int y = 0; y < size.height; ++y) {
      const T* in = depth.ptr<T>(y);
      float* o = d0.ptr<float>(y);
      float* v = valid_f.ptr<float>(y);
      uchar* g = regions.ptr<uchar>(y);
      for (int x = 0; x < size.width; ++x) {
        const float m = to_m(in[x], r);
        const bool ok = (m == m);
        o[x] = ok ? m : 0.0f;
        v[x] = ok ? 1.0f : 0.0f;
        g[x] = ok ? 255 : 0;
        valid_count += ok ? 1 : 0;
      }
    }
  });

  const cv::Size k(config.segmentation_blur_ksize, config.segmentation_blur_ksize);
  cv::blur(d0, blur_d, k, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  cv::blur(valid_f, blur_v, k, cv::Point(-1, -1), cv::BORDER_REPLICATE);
  // D_unsharp = (D - blur(D)) . D over valid pixels, 0 in holes; its range.
  float mn = std::numeric_limits<float>::infinity();
  float mx = -std::numeric_limits<float>::infinity();
  for (int y = 0; y < size.height; ++y) {
    const float* o = d0.ptr<float>(y);
    const float* v = valid_f.ptr<float>(y);
    const float* bv = blur_v.ptr<float>(y);
    float* u = blur_d.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      if (v[x] > 0.0f) {
        const float un = (o[x] - u[x] / bv[x]) * o[x];  // a valid pixel has bv >= 1/k^2
        u[x] = un;
        mn = std::min(mn, un);
        mx = std::max(mx, un);
      } else {
        u[x] = 0.0f;
      }
    }
  }

  DepthSegmentation out;
  out.edges = cv::Mat::zeros(size, CV_8UC1);
  const double range = static_cast<double>(mx) - static_cast<double>(mn);
  if (valid_count > 0 && range > 0.0 && std::isfinite(range)) {
    out.low_threshold = range / 4.0;
    out.high_threshold = 3.0 * range / 4.0;
    // Canny with given derivatives needs CV_16S. The image holds values in
    // [min(mn, 0), max(mx, 0)] (holes are 0), so a 3x3 Sobel derivative is at
    // most 4 * that span; gradients and thresholds are scaled alike so the
    // bound maps to 8000 (no saturation, the L1 sum fits in 16 bits).
    const double span = std::max(0.0, static_cast<double>(mx)) - std::min(0.0, static_cast<double>(mn));
    const double scale = 8000.0 / (4.0 * span);
    cv::Sobel(blur_d, dx, CV_16S, 1, 0, 3, scale, 0.0, cv::BORDER_REPLICATE);
    cv::Sobel(blur_d, dy, CV_16S, 0, 1, 3, scale, 0.0, cv::BORDER_REPLICATE);
    cv::Canny(dx, dy, out.edges, out.low_threshold * scale, out.high_threshold * scale, false);
    regions.setTo(0, out.edges);
  }
  out.region_count = cv::connectedComponents(regions, out.labels, 4, CV_32S) - 1;
  return out;
}

}  // namespace vap::vision
