// Object identification by normalised colour-histogram comparison (the
// VAP system of thesis §2.5.2, which "compares objects to
// single-frame filtered images of the objects").
//
// Each reference image (optionally with a mask of the object's pixels) becomes
// an HSV histogram, normalised to unit sum; a query region's histogram is
// compared with every reference by cv::compareHist using `method`. The best
// reference is the one with the highest score for the similarity methods
// (HISTCMP_CORREL, HISTCMP_INTERSECT) and the lowest for the distance methods
// (HISTCMP_CHISQR, HISTCMP_BHATTACHARYYA, HISTCMP_CHISQR_ALT, HISTCMP_KL_DIV).
// It is accepted when its score is at least `threshold` (similarity) or at most
// `threshold` (distance); otherwise the result is unknown.
//
// Each pixel is shared linearly between the two nearest bin centres in each
// dimension (hue circularly), so small colour changes move little mass.
// Pixels darker than min_value are left out. Unsaturated pixels (below
// min_saturation) fall into one "grey" hue row, binned by value instead, so
// white, grey and black objects can be told apart too.
//
// Errors (std::invalid_argument): an empty image or one that is not CV_8UC3
// (the message names the type, e.g. "identification: unsupported image type
// CV_8UC1"), a mask that is not CV_8UC1 of the image's size, an empty id, a
// config failing validate() (the message names the key). A region that does
// not overlap the image, or holds no usable pixel, is not an error: it gives
// unknown with known = false. With no references every query is unknown.
#pragma once

#include <cstddef>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

namespace vap::vision {

struct IdentificationConfig {
  int hue_bins = 18;        // over OpenCV's hue range [0, 180)
  int saturation_bins = 4;  // saturated pixels, over [min_saturation, 256)
  int grey_value_bins = 4;  // unsaturated pixels, over [min_value, 256)
  int min_saturation = 40;
  int min_value = 30;
  int method = cv::HISTCMP_BHATTACHARYYA;  // a cv::HistCompMethods value
  // See the header comment for its direction. For the default Bhattacharyya
  // distance: on rendered tabletops, box queries (up to ~40% table pixels) of
  // known objects score 0.35-0.65, unseen colours 0.88-1.0.
  double threshold = 0.75;
  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

inline const char* const kUnknownObjectId = "unknown";

struct IdentificationResult {
  std::string id = kUnknownObjectId;  // the accepted reference, or "unknown"
  bool known = false;
  double score = 0.0;   // compareHist value of the best reference (0 when there is none)
  std::string best_id;  // the best reference even when rejected; empty when there is none
};

class ObjectIdentifier {
 public:
  explicit ObjectIdentifier(IdentificationConfig config = {});

  // Adds (or, for an existing id, adds another view of) a reference object.
  void add_reference(const std::string& id, const cv::Mat& image, const cv::Mat& mask = {});
  std::size_t reference_count() const { return references_.size(); }
  void clear() { references_.clear(); }

  // Identifies the object in `region` of `image` (the whole image when region
  // is empty), restricted to `mask` when given (CV_8UC1, image size).
  IdentificationResult identify(const cv::Mat& image, const cv::Rect& region = {}, const cv::Mat& mask = {}) const;

  // The normalised histogram used for comparison (CV_32F, unit sum; all zero
  // when no pixel is usable).
  cv::Mat histogram(const cv::Mat& image, const cv::Rect& region = {}, const cv::Mat& mask = {}) const;

  const IdentificationConfig& config() const { return config_; }

 private:
  struct Reference {
    std::string id;
    cv::Mat hist;
  };
  bool higher_is_better() const;

  IdentificationConfig config_;
  std::vector<Reference> references_;
};

}  // namespace vap::vision
