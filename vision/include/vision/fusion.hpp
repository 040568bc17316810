// Colour and depth fusion of thesis §4.1.4: the
// colour patches (over-segmented on purpose, see ColorSegmentationConfig::
// split_at_edges) are joined through the depth regions into graspable
// surfaces, with a union-find over the adjacency rule of §4.1.4.
//
// Adjacency (our reading of the thesis). For a patch P with axis-aligned
// bounding box B_P, the neighbourhood N(P) is B_P scaled about its centre, in
// width and in height, by s = 1 + |B_P| / |C_image|, where |B_P| is the area
// of the box in pixels and |C_image| the area of the image (an area ratio, so
// s lies in (1, 2]); the thesis prints only the factor, so the box it scales
// and the centre of the scaling are our choice. The box is then grown by
// FusionConfig::margin_px on every side, because the colour edge that split
// the patches leaves a gap of a pixel or two between them. P and P' are
// adjacent when
//   1) B_P' intersects N(P), or B_P intersects N(P') (so the relation is
//      symmetric, as the thesis' undirected graph needs), and
//   2) mode(D_seg[P]) == mode(D_seg[P']), the mode being taken over the
//      non-zero depth labels under the patch's pixels.
// A depth region covering more than FusionConfig::max_depth_region_fraction of
// the frame is the support plane (the table, or object tops whose depth
// boundary did not close and that leaked into it): it joins nothing, so the
// patches on it pass through unjoined. A patch with no non-zero depth label under it (no depth, holes, depth
// boundaries only) has no mode and never joins. Connected components of the
// adjacency graph (Kruskal with unit edge weights = union-find) are the
// surfaces.
//
// Errors (std::invalid_argument): color.labels not CV_32SC1 (unless it is empty
// and there are no regions); depth_labels neither empty nor CV_32SC1 (the
// message names the type); depth_labels of another size than color.labels (the
// message names both sizes); a config failing validate() (the message names
// the key). An empty depth_labels Mat means "no depth": every patch passes
// through as a surface of its own.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "vision/color_segmentation.hpp"
#include "vision/grasp.hpp"

namespace vap::vision {

struct FusionConfig {
  // Extra growth of N(P) on every side, pixels, after the scaling. >= 0.
  double margin_px = 3.0;
  // The mode must be carried by at least this fraction of the patch's pixels
  // (a patch lying mostly on holes or boundaries has no reliable mode and
  // does not join). [0, 1].
  double min_mode_fraction = 0.2;
  // Depth regions larger than this fraction of the frame join nothing (see
  // above). (0, 1]; 1 = the thesis as printed.
  double max_depth_region_fraction = 0.2;
  // Depth-only surfaces (add_depth_only_surfaces): raised parts of the depth
  // that colour missed. The least height keeps flat clutter (paper, cards:
  // 1-3 mm) and depth noise out.
  bool depth_only_surfaces = true;
  double depth_only_min_height_m = 0.01;
  int depth_only_min_area_px = 150;
  GraspConfig grasp;

  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct FusedSurface {
  int id = 0;                      // label in Fusion::labels, 1-based
  std::vector<int> patch_ids;      // ColorRegion ids joined into this surface, ascending
  int depth_label = 0;             // the shared depth mode (0: none, patch passed through)
  cv::Point2d centroid_px;         // centre of mass of all the patches' pixels
  int area_px = 0;                 // pixel count
  cv::Rect bbox;                   // axis-aligned box of the pixels
  cv::RotatedRect min_area_rect;   // cv::minAreaRect of the union's outer contours
  std::vector<cv::Point> contour;  // the largest outer contour of the union
  GraspPose grasp;                 // grasp_from_contour over all outer contour points
};

struct Fusion {
  cv::Mat labels;  // CV_32SC1, 0 = background, k = surfaces[k - 1]
  std::vector<FusedSurface> surfaces;
};

// Surfaces are numbered in the order of their smallest patch id. Only label
// values listed in color.regions are patches; other values are ignored.
Fusion fuse(const ColorSegmentation& color, const cv::Mat& depth_labels, const FusionConfig& config = {});

// Adds to `fusion` the object tops that only depth sees. Colour needs a
// closed outline, and loses an object whose outline has gaps longer than its
// closing bridges (a weak colour contrast along an edge parallel to an image
// axis, where the Sobel response is smallest) or that the frame border cuts
// (close up, a large object); the depth step of its side stays sharp there.
// The raised pixels of depth_m (CV_32FC1, metres, NaN = hole, of
// fusion.labels' size), nearer than the support plane at plane_m by at least
// depth_only_min_height_m, form 8-connected components; a component of which
// the colour surfaces hold less than min_mode_fraction becomes a surface of
// its own on its free pixels (at least depth_only_min_area_px of them),
// numbered after the others, without patches (depth_label 0). One that
// colour found, even in part, is left to colour. Nothing is added when
// depth_only_surfaces is off. Throws std::invalid_argument for depth of
// another type or size (the message names both).
void add_depth_only_surfaces(Fusion& fusion, const cv::Mat& depth_m, double plane_m, const FusionConfig& config = {});

}  // namespace vap::vision
