// Colour segmentation, thesis §4.1.2. Readings of the thesis text:
//
// Alg. 4.1 / eq. 4.2 (localized gamma transform)
//  * Eq. 4.2 writes the exponent as (1/n) K_n(V_in), alg. 4.1 as
//    [1 - C_blur]. The two disagree (no "1 -" in the equation; a 1/n factor
//    not in the algorithm). With the equation's exponent a dark neighbourhood
//    would give exponent ~0 and turn black pixels white, and with the 1/n the
//    exponent would never exceed 1/n, washing out the whole image, against
//    "without washing out others". We follow the algorithm: exponent =
//    1 - K_n, and read the 1/n of eq. 4.2 as a misprint.
//  * "for i from 0 to n" runs n + 1 times, but K_n is "n steps of blurring":
//    we blur exactly n times (gamma_blur_steps).
//  * "blur" and its aperture are not given; the text says "multiple blur
//    filters of varying aperture size". We use box blurs (cv::blur, OpenCV's
//    "blur") with aperture gamma_blur_ksize * i (made odd) at step i.
//  * The blur runs on "a black and white copy" (grey), but C_gamma feeds the
//    per-colour Canny of alg. 4.3-4.4, so the exponent (one per pixel, from
//    the grey copy) is applied to each of B, G, R.
//  * Values are normalised to [0, 1] (a power law on 0..255 with exponents
//    below 1 is not a gamma transform); A = 1, then scaled back to 0..255.
//    0^e is 0 (and 1 for e = 0, like pow). K_n is quantised to 256 levels and
//    the power law tabulated (an exponent error below 1/510).
//
// Alg. 4.2 (histogram thresholds)
//  * The text says "integral average over the two partitions" but the
//    algorithm takes half the count of each partition, i.e. its median, and
//    the following text says this "approximates the locations of the
//    quartiles": we take medians.
//  * Both sums include the bin avg_x; we put bin floor(mean) in the lower
//    part only (otherwise it is counted twice).
//  * U_thresh is written as argsum over the cumulative sum from 0, which would
//    land in the lower part (upper_sum is at most half the pixels). We
//    accumulate from the start of the upper part, as the lower threshold does
//    from 0 (the median of the upper part).
//  * argsum_s sum_0^x is read as the least x whose cumulative count reaches s.
//
// Alg. 4.3 (local complexity)
//  * C_comp = convolve(C_contours) is single-channel, yet Canny is run on
//    "C_comp^color" for red, green and blue, and the text calls it "a
//    complexity scaling metric by which edges are selected". We read C_comp
//    as a per-pixel scale D applied to each colour channel of C_gamma: D is
//    the edge density (fraction of edge pixels in a uniform complexity_ksize
//    window) times the window side, capped at 1 (one curve crossing the
//    window gives D = 1). Smooth areas get D = 0 and no edges, as the text
//    says this stage "performs poorly on highly smooth low-frequency areas".
//  * Scaling the raw channel (C_gamma^c * D) was tried first: the step of D
//    at the window border became a false outline on both sides of every
//    edge. We scale the local contrast instead,
//    C_comp^c = mean^c + D * (C_gamma^c - mean^c), mean = box blur of the same
//    window: where D = 1 the channel is unchanged, where D = 0 only its smooth
//    local mean remains, whose gradients stay below the thresholds.
//
// Thresholds (alg. 4.2-4.4): the histogram thresholds are grey levels used as
// limits on the Sobel gradient magnitude (4x a grey-level step for aperture
// 3). On the rendered tabletop the gamma image is bright (thresholds ~180-200)
// and the thesis values miss most outlines, so both Canny stages use them
// times canny_threshold_scale (default 0.4, chosen on 100 seeded scenes; 1 =
// the thesis). The thresholds stay tied to the image histogram.
//
// Alg. 4.4 (pseudo-unsharp mask)
//  * C_filter * C_gamma is read as the per-pixel product, with values in
//    [0, 1]; negative C_filter (a dark pixel beside a bright one) is clipped
//    to 0 so the result is an 8-bit image for Canny. For U_thresh = 0 (a black
//    image) the scale L/U is taken as 0.
//  * The product is not renormalised by 1 / (1 - L/U): with L/U ~ 0.9 that
//    gain amplified the table texture and sensor noise into edges everywhere.
//
// Joining: §4.1.1 says "logical NOR of the two tracks' output", §4.1.2 says
// OR; NOR of two edge maps would mark the non-edge pixels, which
// is the same partition read the other way round. We OR the edge maps. The
// regions are "defined by the segment boundaries": fill_regions fills every
// closed outline (the table, reachable from the frame border, stays out, and
// open texture or shadow fragments are opened away), then split_regions cuts
// the filled areas along the edges inside them, so touching objects come out
// as separate patches (§4.1.1: "different objects are segmented out, at the
// expense of segmenting portions of the same item"). The marching-squares
// labelling of the thesis is cv::connectedComponentsWithStats plus
// cv::findContours.
#include "vision/color_segmentation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <opencv2/core/check.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

// Speed: every large temporary below is a thread_local buffer reused from call
// to call, and segment_color can reuse its caller's outputs. On these machines
// a page fault costs ~15 us, and one fresh 1280x720 float image is ~900 of
// them: allocating the temporaries anew made the 720p segmentation 5x slower.
namespace vap::vision {
namespace {

void require(bool ok, const std::string& key, const std::string& what) {
  if (!ok) throw std::invalid_argument("color segmentation config: " + key + " " + what);
}

bool odd_at_least_3(int k) { return k >= 3 && k % 2 == 1; }

int make_odd(int k) { return k % 2 == 0 ? k + 1 : k; }

// Checks an input image: empty, dimensions, size and type.
void check_image(const cv::Mat& image, const ColorSegmentationConfig& config) {
  if (image.empty()) throw std::invalid_argument("color segmentation: empty image");
  if (image.dims != 2) {
    throw std::invalid_argument("color segmentation: image has " + std::to_string(image.dims) +
                                " dimensions (expected 2)");
  }
  const int type = image.type();
  if (type != CV_8UC3 && type != CV_8UC1 && type != CV_8UC4) {
    throw std::invalid_argument("color segmentation: unsupported type " + cv::typeToString(type) +
                                " (expected CV_8UC3, CV_8UC1 or CV_8UC4)");
  }
  const long long pixels = static_cast<long long>(image.rows) * image.cols;
  if (pixels > config.max_image_pixels) {
    throw std::invalid_argument("color segmentation: image of " + std::to_string(image.cols) + "x" +
                                std::to_string(image.rows) + " exceeds max_image_pixels (" +
                                std::to_string(config.max_image_pixels) + ")");
  }
}

void check_mask(const cv::Mat& mask, const char* what) {
  if (mask.empty() || mask.dims != 2 || mask.type() != CV_8UC1) {
    throw std::invalid_argument(std::string("color segmentation: ") + what + " must be a non-empty CV_8UC1, got " +
                                (mask.empty() ? std::string("empty") : cv::typeToString(mask.type())));
  }
}

void check_thresholds(const CannyThresholds& t) {
  if (!std::isfinite(t.lower) || !std::isfinite(t.upper) || t.lower < 0.0 || t.upper < t.lower) {
    throw std::invalid_argument("color segmentation: thresholds must be finite with 0 <= lower <= upper");
  }
}

CannyThresholds scaled(const CannyThresholds& t, const ColorSegmentationConfig& config) {
  return {t.lower * config.canny_threshold_scale, t.upper * config.canny_threshold_scale};
}

cv::Mat ellipse_kernel(int radius) {
  return cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
}

// The stages below take checked inputs and a validated config; they write
// their result into `out`, reusing its buffer when the size and type match.

// Canny on each channel of an 8-bit 3-channel image, OR-ed.
void canny_per_channel(const cv::Mat& image8u3, const CannyThresholds& t, const ColorSegmentationConfig& config,
                       cv::Mat& out) {
  thread_local std::array<cv::Mat, 3> channels;
  thread_local cv::Mat edges;
  cv::split(image8u3, channels.data());
  cv::Canny(channels[0], out, t.lower, t.upper, config.canny_aperture, config.canny_l2_gradient);
  for (int c = 1; c < 3; ++c) {
    cv::Canny(channels[static_cast<std::size_t>(c)], edges, t.lower, t.upper, config.canny_aperture,
              config.canny_l2_gradient);
    cv::bitwise_or(out, edges, out);
  }
}

void gamma_into(const cv::Mat& bgr, const ColorSegmentationConfig& config, cv::Mat& out) {
  thread_local cv::Mat gray;
  thread_local std::array<cv::Mat, 2> blurred;
  thread_local cv::Mat neighbourhood;  // K_n quantised to 0..255
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);

  // K_n: n recursive box blurs of the grey copy, in [0, 1].
  gray.convertTo(blurred[0], CV_32F, 1.0 / 255.0);
  for (int i = 1; i <= config.gamma_blur_steps; ++i) {
    const int k = make_odd(config.gamma_blur_ksize * i);
    cv::blur(blurred[static_cast<std::size_t>((i - 1) % 2)], blurred[static_cast<std::size_t>(i % 2)],
             cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT);
  }
  blurred[static_cast<std::size_t>(config.gamma_blur_steps % 2)].convertTo(neighbourhood, CV_8U, 255.0);

  // V_out = 255 * (V_in / 255) ^ (1 - K_n / 255), tabulated over (K_n, V_in).
  static const std::vector<std::uint8_t> table = [] {
    std::vector<std::uint8_t> t(256 * 256);
    for (int k = 0; k < 256; ++k) {
      for (int v = 0; v < 256; ++v) {
        t[static_cast<std::size_t>(k * 256 + v)] =
            cv::saturate_cast<std::uint8_t>(255.0 * std::pow(v / 255.0, 1.0 - k / 255.0));
      }
    }
    return t;
  }();
  out.create(bgr.size(), CV_8UC3);
  for (int r = 0; r < bgr.rows; ++r) {
    const std::uint8_t* in = bgr.ptr<std::uint8_t>(r);
    const std::uint8_t* k = neighbourhood.ptr<std::uint8_t>(r);
    std::uint8_t* o = out.ptr<std::uint8_t>(r);
    for (int c = 0; c < bgr.cols; ++c) {
      const std::uint8_t* row = table.data() + static_cast<std::size_t>(k[c]) * 256;
      o[3 * c] = row[in[3 * c]];
      o[3 * c + 1] = row[in[3 * c + 1]];
      o[3 * c + 2] = row[in[3 * c + 2]];
    }
  }
}

// gray: the grey copy of bgr (segment_color has it from the thresholds).
void complexity_into(const cv::Mat& bgr, const cv::Mat& gray, const CannyThresholds& thresholds,
                     const ColorSegmentationConfig& config, cv::Mat& out) {
  thread_local cv::Mat contours;
  thread_local cv::Mat density;
  thread_local cv::Mat mean;
  thread_local cv::Mat rest;
  thread_local cv::Mat comp;
  cv::Canny(gray, contours, thresholds.lower, thresholds.upper, config.canny_aperture, config.canny_l2_gradient);

  // Edge density from a uniform kernel: fraction of edge pixels (contours are
  // 0/255) in the window times the window side, capped at 1.
  const int k = config.complexity_ksize;
  cv::boxFilter(contours, density, CV_32F, cv::Size(k, k), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::blur(bgr, mean, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT);

  density.convertTo(density, CV_32F, static_cast<double>(k) / 255.0);
  cv::min(density, 1.0, density);

  // C_comp^c = mean^c + D * (C^c - mean^c): the local contrast of each colour
  // channel scaled by the complexity (see the top of the file).
  cv::subtract(cv::Scalar::all(1.0), density, rest);
  cv::blendLinear(bgr, mean, density, rest, comp);  // D * C + (1 - D) * mean
  canny_per_channel(comp, scaled(thresholds, config), config, out);
}

void unsharp_into(const cv::Mat& bgr, const CannyThresholds& thresholds, const ColorSegmentationConfig& config,
                  cv::Mat& out) {
  thread_local cv::Mat blurred;  // 8-bit box blur (rounding: +-0.5 grey level)
  thread_local cv::Mat unsharp;
  // C_unsharp = max(C - s * blur(C), 0) * C with s = L/U, values in [0, 1]
  // (back to 0..255), tabulated over (C, blur(C)) for the last s.
  thread_local std::vector<std::uint8_t> table(256 * 256);
  thread_local float table_s = -1.0f;
  const float s = static_cast<float>(thresholds.upper > 0.0 ? thresholds.lower / thresholds.upper : 0.0);
  if (s != table_s) {
    for (int v = 0; v < 256; ++v) {
      for (int b = 0; b < 256; ++b) {
        const float fv = static_cast<float>(v);
        const float filter = std::max(fv - s * static_cast<float>(b), 0.0f);
        table[static_cast<std::size_t>(v * 256 + b)] = cv::saturate_cast<std::uint8_t>(filter * fv / 255.0f);
      }
    }
    table_s = s;
  }
  const int k = config.unsharp_blur_ksize;
  cv::blur(bgr, blurred, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT);
  unsharp.create(bgr.size(), CV_8UC3);
  const int width = bgr.cols * 3;
  for (int r = 0; r < bgr.rows; ++r) {
    const std::uint8_t* in = bgr.ptr<std::uint8_t>(r);
    const std::uint8_t* b = blurred.ptr<std::uint8_t>(r);
    std::uint8_t* o = unsharp.ptr<std::uint8_t>(r);
    for (int c = 0; c < width; ++c) o[c] = table[static_cast<std::size_t>(in[c]) * 256 + b[c]];
  }
  canny_per_channel(unsharp, scaled(thresholds, config), config, out);
}

void fill_into(const cv::Mat& edges, const ColorSegmentationConfig& config, cv::Mat& out) {
  thread_local cv::Mat closed;
  thread_local cv::Mat padded;
  thread_local cv::Mat scratch;
  cv::compare(edges, 0, closed, cv::CMP_NE);
  const cv::Mat close_kernel = ellipse_kernel(config.close_radius_px);
  if (config.close_radius_px > 0) cv::dilate(closed, scratch, close_kernel);
  const cv::Mat& outlines = config.close_radius_px > 0 ? scratch : closed;

  // Everything the frame border reaches without crossing an edge is outside.
  cv::copyMakeBorder(outlines, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
  cv::compare(padded(cv::Rect(1, 1, edges.cols, edges.rows)), 128, closed, cv::CMP_NE);

  if (config.close_radius_px > 0) {
    cv::erode(closed, scratch, close_kernel);
    cv::swap(closed, scratch);
  }
  cv::morphologyEx(closed, out, cv::MORPH_OPEN, ellipse_kernel(config.open_radius_px));
}

// Connected components of mask with an area in [min_region_area_px,
// max_region_area_fraction * frame], renumbered 1..N in scan order into
// labels (CV_32SC1); returns N.
int kept_components(const cv::Mat& mask, const ColorSegmentationConfig& config, cv::Mat& labels) {
  // Plain labelling and an own area count: connectedComponentsWithStats costs
  // ten times as much here (2.2 vs 0.2 ms at 640x480).
  const int count = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<int> area(static_cast<std::size_t>(count), 0);
  for (int r = 0; r < labels.rows; ++r) {
    const int* row = labels.ptr<int>(r);
    for (int c = 0; c < labels.cols; ++c) ++area[static_cast<std::size_t>(row[c])];
  }
  const double max_area = config.max_region_area_fraction * static_cast<double>(mask.total());
  std::vector<int> remap(static_cast<std::size_t>(count), 0);
  int kept = 0;
  for (int label = 1; label < count; ++label) {
    const int a = area[static_cast<std::size_t>(label)];
    if (a >= config.min_region_area_px && static_cast<double>(a) <= max_area) {
      remap[static_cast<std::size_t>(label)] = ++kept;
    }
  }
  for (int r = 0; r < labels.rows; ++r) {
    int* row = labels.ptr<int>(r);
    for (int c = 0; c < labels.cols; ++c) row[c] = remap[static_cast<std::size_t>(row[c])];
  }
  return kept;
}

// Properties of labels 1..count of a CV_32SC1 label image, in one pass.
std::vector<ColorRegion> describe(const cv::Mat& labels, int count) {
  struct Sums {
    long long area = 0;
    double sx = 0.0, sy = 0.0;
    int x0 = 0, y0 = 0, x1 = -1, y1 = -1;
  };
  std::vector<Sums> sums(static_cast<std::size_t>(count) + 1);
  for (int r = 0; r < labels.rows; ++r) {
    const int* row = labels.ptr<int>(r);
    for (int c = 0; c < labels.cols; ++c) {
      if (row[c] == 0) continue;
      Sums& s = sums[static_cast<std::size_t>(row[c])];
      if (s.area == 0) {
        s.x0 = s.x1 = c;
        s.y0 = s.y1 = r;
      }
      ++s.area;
      s.sx += c;
      s.sy += r;
      s.x0 = std::min(s.x0, c);
      s.x1 = std::max(s.x1, c);
      s.y1 = r;
    }
  }
  std::vector<ColorRegion> regions;
  for (int id = 1; id <= count; ++id) {
    const Sums& s = sums[static_cast<std::size_t>(id)];
    if (s.area == 0) continue;
    ColorRegion region;
    region.id = id;
    region.area_px = static_cast<int>(s.area);
    region.centroid_px = {s.sx / static_cast<double>(s.area), s.sy / static_cast<double>(s.area)};
    region.bbox = {s.x0, s.y0, s.x1 - s.x0 + 1, s.y1 - s.y0 + 1};
    const cv::Mat own = labels(region.bbox) == id;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(own, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, region.bbox.tl());
    if (!contours.empty()) {
      const auto largest = std::max_element(contours.begin(), contours.end(), [](const auto& a, const auto& b) {
        return cv::contourArea(a) < cv::contourArea(b);
      });
      region.contour = std::move(*largest);
      region.min_area_rect = cv::minAreaRect(region.contour);
    }
    regions.push_back(std::move(region));
  }
  return regions;
}

std::vector<ColorRegion> split_into(const cv::Mat& mask, const cv::Mat& edges, const ColorSegmentationConfig& config,
                                    cv::Mat& labels) {
  thread_local cv::Mat thick;
  thread_local cv::Mat foreground;
  thread_local cv::Mat cores;
  thread_local cv::Mat small;
  thread_local cv::Mat grown;
  // Cores: the foreground minus the (thickened) edges, opened to cut thin bridges.
  cv::compare(edges, 0, foreground, cv::CMP_NE);
  cv::dilate(foreground, thick, ellipse_kernel(1));
  cv::compare(mask, 0, foreground, cv::CMP_NE);
  cv::bitwise_not(thick, thick);
  cv::bitwise_and(foreground, thick, foreground);
  cv::morphologyEx(foreground, cores, cv::MORPH_OPEN, ellipse_kernel(config.open_radius_px));
  const int count = kept_components(cores, config, labels);
  // Grow the cores back over the removed edge pixels, inside the foreground
  // (a core pixel keeps its own label).
  if (config.split_grow_px > 0 && count > 0 && count <= 65535) {
    labels.convertTo(small, CV_16U);
    cv::dilate(small, grown, ellipse_kernel(config.split_grow_px));
    for (int r = 0; r < labels.rows; ++r) {
      const std::uint8_t* m = mask.ptr<std::uint8_t>(r);
      const std::uint16_t* g = grown.ptr<std::uint16_t>(r);
      int* l = labels.ptr<int>(r);
      for (int c = 0; c < labels.cols; ++c) {
        if (m[c] == 0) {
          l[c] = 0;
        } else if (l[c] == 0) {
          l[c] = g[c];
        }
      }
    }
  }
  return describe(labels, count);
}

}  // namespace

void ColorSegmentationConfig::validate() const {
  require(gamma_blur_steps >= 1, "gamma_blur_steps", "must be >= 1");
  require(odd_at_least_3(gamma_blur_ksize), "gamma_blur_ksize", "must be odd and >= 3");
  require(canny_aperture == 3 || canny_aperture == 5 || canny_aperture == 7, "canny_aperture", "must be 3, 5 or 7");
  require(std::isfinite(canny_threshold_scale) && canny_threshold_scale > 0.0, "canny_threshold_scale",
          "must be finite and > 0");
  require(odd_at_least_3(complexity_ksize), "complexity_ksize", "must be odd and >= 3");
  require(odd_at_least_3(unsharp_blur_ksize), "unsharp_blur_ksize", "must be odd and >= 3");
  require(close_radius_px >= 0 && close_radius_px <= 50, "close_radius_px", "must be in [0, 50]");
  require(open_radius_px >= 1 && open_radius_px <= 50, "open_radius_px", "must be in [1, 50]");
  require(min_region_area_px >= 1, "min_region_area_px", "must be >= 1");
  require(max_region_area_fraction > 0.0 && max_region_area_fraction <= 1.0, "max_region_area_fraction",
          "must be in (0, 1]");
  require(split_grow_px >= 0 && split_grow_px <= 50, "split_grow_px", "must be in [0, 50]");
  require(max_image_pixels >= 1, "max_image_pixels", "must be >= 1");
}

cv::Mat to_bgr(const cv::Mat& image, const ColorSegmentationConfig& config) {
  config.validate();
  check_image(image, config);
  if (image.type() == CV_8UC3) return image;
  cv::Mat bgr;
  cv::cvtColor(image, bgr, image.type() == CV_8UC1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
  return bgr;
}

cv::Mat localized_gamma(const cv::Mat& image, const ColorSegmentationConfig& config) {
  cv::Mat out;
  gamma_into(to_bgr(image, config), config, out);
  return out;
}

namespace {

// Alg. 4.2 on a checked CV_8UC1 image.
CannyThresholds gray_thresholds(const cv::Mat& gray) {
  std::array<long long, 256> hist{};
  for (int r = 0; r < gray.rows; ++r) {
    const std::uint8_t* row = gray.ptr<std::uint8_t>(r);
    for (int c = 0; c < gray.cols; ++c) ++hist[row[c]];
  }
  long long total = 0;
  double weighted = 0.0;
  for (int v = 0; v < 256; ++v) {
    total += hist[v];
    weighted += static_cast<double>(v) * static_cast<double>(hist[v]);
  }
  const int split = std::clamp(static_cast<int>(std::floor(weighted / static_cast<double>(total))), 0, 255);

  // Least x in [first, last] whose count from first reaches half the part.
  const auto part_median = [&hist](int first, int last) {
    long long part = 0;
    for (int v = first; v <= last; ++v) part += hist[v];
    long long cumulative = 0;
    for (int v = first; v <= last; ++v) {
      cumulative += hist[v];
      if (2 * cumulative >= part && cumulative > 0) return v;
    }
    return -1;  // empty part
  };
  CannyThresholds t;
  const int lower = part_median(0, split);  // never empty: it holds the minimum
  const int upper = split < 255 ? part_median(split + 1, 255) : -1;
  t.lower = static_cast<double>(std::max(lower, 0));
  t.upper = upper < 0 ? t.lower : static_cast<double>(upper);
  return t;
}

}  // namespace

CannyThresholds histogram_thresholds(const cv::Mat& image, const ColorSegmentationConfig& config) {
  config.validate();
  check_image(image, config);
  if (image.type() == CV_8UC1) return gray_thresholds(image);
  thread_local cv::Mat gray;
  cv::cvtColor(image, gray, image.type() == CV_8UC4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray_thresholds(gray);
}

namespace {

using EdgeStage = void (*)(const cv::Mat&, const CannyThresholds&, const ColorSegmentationConfig&, cv::Mat&);

cv::Mat checked_edge_stage(EdgeStage stage, const cv::Mat& gamma, const CannyThresholds& thresholds,
                           const ColorSegmentationConfig& config) {
  const cv::Mat bgr = to_bgr(gamma, config);
  check_thresholds(thresholds);
  cv::Mat out;
  stage(bgr, thresholds, config, out);
  return out;
}

}  // namespace

cv::Mat local_complexity_segmentation(const cv::Mat& gamma, const CannyThresholds& thresholds,
                                      const ColorSegmentationConfig& config) {
  const EdgeStage stage = [](const cv::Mat& bgr, const CannyThresholds& t, const ColorSegmentationConfig& c,
                             cv::Mat& out) {
    thread_local cv::Mat gray;
    cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
    complexity_into(bgr, gray, t, c, out);
  };
  return checked_edge_stage(stage, gamma, thresholds, config);
}

cv::Mat unsharp_segmentation(const cv::Mat& gamma, const CannyThresholds& thresholds,
                             const ColorSegmentationConfig& config) {
  return checked_edge_stage(unsharp_into, gamma, thresholds, config);
}

cv::Mat fill_regions(const cv::Mat& edges, const ColorSegmentationConfig& config) {
  config.validate();
  check_mask(edges, "edge mask");
  cv::Mat out;
  fill_into(edges, config, out);
  return out;
}

std::vector<ColorRegion> extract_regions(const cv::Mat& mask, const ColorSegmentationConfig& config, cv::Mat* labels) {
  config.validate();
  check_mask(mask, "region mask");
  cv::Mat kept;
  const int count = kept_components(mask, config, kept);
  std::vector<ColorRegion> regions = describe(kept, count);
  if (labels != nullptr) *labels = kept;
  return regions;
}

std::vector<ColorRegion> split_regions(const cv::Mat& mask, const cv::Mat& edges, const ColorSegmentationConfig& config,
                                       cv::Mat* labels) {
  config.validate();
  check_mask(mask, "region mask");
  check_mask(edges, "edge mask");
  if (edges.size() != mask.size())
    throw std::invalid_argument("color segmentation: edge and region masks differ in size");
  cv::Mat kept;
  std::vector<ColorRegion> regions = split_into(mask, edges, config, kept);
  if (labels != nullptr) *labels = kept;
  return regions;
}

void segment_color(const cv::Mat& image, const ColorSegmentationConfig& config, ColorSegmentation& out) {
  const cv::Mat bgr = to_bgr(image, config);  // validates config and image
  gamma_into(bgr, config, out.gamma);
  // One grey copy of the gamma image for the thresholds and the complexity stage.
  thread_local cv::Mat gray;
  cv::cvtColor(out.gamma, gray, cv::COLOR_BGR2GRAY);
  out.thresholds = gray_thresholds(gray);
  complexity_into(out.gamma, gray, out.thresholds, config, out.complexity_edges);
  unsharp_into(out.gamma, out.thresholds, config, out.unsharp_edges);
  cv::bitwise_or(out.complexity_edges, out.unsharp_edges, out.edges);
  fill_into(out.edges, config, out.mask);
  if (config.split_at_edges) {
    out.regions = split_into(out.mask, out.edges, config, out.labels);
  } else {
    const int count = kept_components(out.mask, config, out.labels);
    out.regions = describe(out.labels, count);
  }
}

ColorSegmentation segment_color(const cv::Mat& image, const ColorSegmentationConfig& config) {
  ColorSegmentation result;
  segment_color(image, config, result);
  return result;
}

}  // namespace vap::vision
