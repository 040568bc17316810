// Colour segmentation of thesis §4.1.2: a localized
// gamma transform (eq. 4.2, alg. 4.1), Canny thresholds from the image
// histogram (alg. 4.2), local-complexity segmentation (alg. 4.3) and
// pseudo-unsharp-mask segmentation (alg. 4.4), joined by OR; then regions
// (connected components of the filled, cleaned edge mask) with centroid, area,
// axis-aligned and minimal-area boxes.
//
// Input images: CV_8UC3 BGR; CV_8UC1 grey and CV_8UC4 BGRA are accepted and
// converted to BGR (alpha is ignored). Every function below taking an image
// throws std::invalid_argument when it is empty, not two-dimensional, of any
// other type (the message names the type, e.g. "color segmentation:
// unsupported type CV_16UC1 (expected CV_8UC3, CV_8UC1 or CV_8UC4)"), or has
// more than ColorSegmentationConfig::max_image_pixels pixels; and when the
// config fails validate() (the message names the key). The mask functions
// (fill_regions, extract_regions, split_regions) throw std::invalid_argument
// for a mask that is empty or not CV_8UC1 (named in the message). A 1x1 image,
// a uniform image or an image without closed outlines is not an error: it
// gives no regions.
//
// Where the thesis text is ambiguous or misprinted, the choice made is
// documented at the function (and in detail in color_segmentation.cpp).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace vap::vision {

struct ColorSegmentationConfig {
  // --- Localized gamma transform (eq. 4.2, alg. 4.1) ---
  int gamma_blur_steps = 3;  // n: number of recursive blurs, >= 1
  // Box-blur aperture of step i (1-based) is gamma_blur_ksize * i, made odd:
  // "multiple blur filters of varying aperture size". Odd, >= 3.
  int gamma_blur_ksize = 5;

  // --- Canny (alg. 4.2-4.4) ---
  int canny_aperture = 3;  // Sobel aperture: 3, 5 or 7
  bool canny_l2_gradient = false;
  // The histogram thresholds of alg. 4.2 are grey levels used as gradient
  // thresholds; both Canny stages use them times this factor (1 = the thesis).
  double canny_threshold_scale = 0.4;

  // --- Local complexity (alg. 4.3) ---
  // Side of the uniform density kernel that counts edge pixels around each
  // pixel. Odd, >= 3.
  int complexity_ksize = 9;

  // --- Pseudo-unsharp mask (alg. 4.4) ---
  int unsharp_blur_ksize = 5;  // box-blur aperture, odd, >= 3

  // --- Regions ---
  // Outline gaps up to about 2 * close_radius_px are bridged before the
  // interiors are filled. >= 0.
  int close_radius_px = 3;
  // Opening radius that removes edge fragments (table texture, shadows) that
  // enclose nothing. >= 1.
  int open_radius_px = 2;
  int min_region_area_px = 150;  // smaller components are dropped; >= 1
  // Components covering more than this fraction of the frame are taken for
  // background (an outline around the whole table) and dropped. (0, 1].
  double max_region_area_fraction = 0.5;

  // Split the filled foreground along the edges inside it (touching or
  // overlapping objects, faces of one object) into separate patches, as the
  // thesis wants ("different objects are segmented out, at the expense of
  // segmenting portions of the same item"; depth fusion rejoins them). Off:
  // one region per filled outline.
  bool split_at_edges = true;
  // After splitting, patches grow back by this many pixels over the removed
  // edge pixels (inside the foreground) so their areas stay unbiased. >= 0.
  int split_grow_px = 2;

  // Larger images are rejected with std::invalid_argument (memory bound).
  long long max_image_pixels = 40LL * 1000 * 1000;

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

// Canny hysteresis thresholds (on the Sobel gradient magnitude, in grey levels
// of the 8-bit image, as the thesis takes them from the intensity histogram).
struct CannyThresholds {
  double lower = 0.0;
  double upper = 0.0;
};

struct ColorRegion {
  int id = 0;                      // label in ColorSegmentation::labels, 1-based
  cv::Point2d centroid_px;         // centre of mass of the region's pixels
  int area_px = 0;                 // pixel count
  cv::Rect bbox;                   // axis-aligned box of the pixels
  cv::RotatedRect min_area_rect;   // cv::minAreaRect of the outer contour
  std::vector<cv::Point> contour;  // outer contour (cv::findContours, CHAIN_APPROX_SIMPLE)
};

struct ColorSegmentation {
  cv::Mat gamma;  // CV_8UC3, the localized gamma transform
  CannyThresholds thresholds;
  cv::Mat complexity_edges;  // CV_8UC1 0/255, alg. 4.3
  cv::Mat unsharp_edges;     // CV_8UC1 0/255, alg. 4.4
  cv::Mat edges;             // CV_8UC1 0/255, complexity_edges OR unsharp_edges
  cv::Mat mask;              // CV_8UC1 0/255, filled and cleaned foreground (before splitting)
  cv::Mat labels;            // CV_32SC1, 0 = background, k = regions[k - 1]
  std::vector<ColorRegion> regions;
};

// The input as CV_8UC3 BGR (grey and BGRA converted; CV_8UC3 shared, not
// copied). Throws as described at the top of this file.
cv::Mat to_bgr(const cv::Mat& image, const ColorSegmentationConfig& config = {});

// Alg. 4.1 / eq. 4.2: V_out = V_in ^ (1 - K_n(V_grey)) per colour channel,
// values in [0, 1], K_n = n recursive box blurs of the grey copy with growing
// apertures. Never darkens a pixel (0 and 255 are fixed); identity where the
// blurred neighbourhood is black (exponent 1). Returns CV_8UC3.
cv::Mat localized_gamma(const cv::Mat& image, const ColorSegmentationConfig& config = {});

// Alg. 4.2: split the grey-level histogram at the mean; lower = median of the
// lower part (bins 0..floor(mean)), upper = median of the upper part
// (bins floor(mean)+1..255), i.e. roughly the quartiles. A part that is empty
// takes the other part's value. Always lower <= upper. Colour input is
// converted to grey first.
CannyThresholds histogram_thresholds(const cv::Mat& image, const ColorSegmentationConfig& config = {});

// Alg. 4.3: Canny on the grey copy; the edge density D in a uniform
// complexity_ksize window (fraction of edge pixels times the window side,
// capped at 1); each colour channel's local contrast scaled by it,
// C_comp = mean + D * (C - mean); Canny per channel, OR. Smooth areas (D = 0)
// give no edges. Thresholds are multiplied by canny_threshold_scale. Returns
// CV_8UC1 0/255.
cv::Mat local_complexity_segmentation(const cv::Mat& gamma, const CannyThresholds& thresholds,
                                      const ColorSegmentationConfig& config = {});

// Alg. 4.4: C_filter = C - (L/U) * blur(C); C_unsharp = C_filter * C (values
// in [0, 1], negatives clipped to 0); Canny per colour channel (thresholds
// times canny_threshold_scale), OR. Returns CV_8UC1 0/255.
cv::Mat unsharp_segmentation(const cv::Mat& gamma, const CannyThresholds& thresholds,
                             const ColorSegmentationConfig& config = {});

// Edge mask (CV_8UC1, non-zero = edge) to foreground: close gaps, fill every
// area not reachable from the frame border without crossing an edge, undo the
// closing, then open to drop fragments that enclose nothing. Returns CV_8UC1
// 0/255. An object cut by the frame border is open there and is not filled.
cv::Mat fill_regions(const cv::Mat& edges, const ColorSegmentationConfig& config = {});

// Connected components (8-connected) of a foreground mask (CV_8UC1, non-zero =
// foreground) with at least min_region_area_px pixels and at most
// max_region_area_fraction of the frame, renumbered 1..N in scan order. If
// labels is given it receives the CV_32SC1 label image of the kept regions.
std::vector<ColorRegion> extract_regions(const cv::Mat& mask, const ColorSegmentationConfig& config = {},
                                         cv::Mat* labels = nullptr);

// Like extract_regions, but the components are taken of the foreground minus
// the edges (thickened by 1 px, then opened), so edges inside an outline split
// it into patches; the kept patches then grow back by split_grow_px inside the
// foreground (larger label wins where two meet). Edge and mask: CV_8UC1 of one
// size.
std::vector<ColorRegion> split_regions(const cv::Mat& mask, const cv::Mat& edges,
                                       const ColorSegmentationConfig& config = {}, cv::Mat* labels = nullptr);

// The whole of §4.1.2: to_bgr, localized_gamma, histogram_thresholds, both
// segmentations, OR, fill_regions, then split_regions (split_at_edges) or
// extract_regions.
ColorSegmentation segment_color(const cv::Mat& image, const ColorSegmentationConfig& config = {});

// The same into `out`, reusing its image buffers when the frame size does not
// change (the pipeline's per-frame path: no large allocation per frame). Mats
// taken from `out` before the call share those buffers and are overwritten.
void segment_color(const cv::Mat& image, const ColorSegmentationConfig& config, ColorSegmentation& out);

}  // namespace vap::vision
