// Colour and depth fusion, thesis §4.1.4. See fusion.hpp for the reading of
// the neighbourhood N(P) and the adjacency rule.
#include "vision/fusion.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "vision/depth.hpp"

namespace vap::vision {

namespace {

std::string size_text(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n), rank_(n, 0) { std::iota(parent_.begin(), parent_.end(), 0u); }
  std::size_t find(std::size_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (rank_[a] < rank_[b]) std::swap(a, b);
    parent_[b] = a;
    if (rank_[a] == rank_[b]) ++rank_[a];
  }

 private:
  std::vector<std::size_t> parent_;
  std::vector<int> rank_;
};

struct PatchStats {
  int id = 0;
  int area = 0;
  double sum_x = 0.0, sum_y = 0.0;
  int min_x = 0, min_y = 0, max_x = -1, max_y = -1;
  std::unordered_map<int, int> depth_counts;
  int mode = 0;        // 0 = none
  bool joins = false;  // has a mode, and it is not the support plane
  cv::Rect2d neighbourhood;
  cv::Rect box() const { return {min_x, min_y, max_x - min_x + 1, max_y - min_y + 1}; }
};

bool intersects(const cv::Rect2d& a, const cv::Rect2d& b) {
  return a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;
}

// The outline of surface s in labels: its largest outer contour, the
// minimal-area rectangle and the grasp over all its outer contours.
void describe_outline(FusedSurface& s, const cv::Mat& labels, const FusionConfig& config) {
  const cv::Mat mask = labels(s.bbox) == s.id;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, s.bbox.tl());
  std::vector<cv::Point> all;
  double best_area = -1.0;
  for (const auto& contour : contours) {
    all.insert(all.end(), contour.begin(), contour.end());
    const double a = cv::contourArea(contour);
    if (a > best_area) {
      best_area = a;
      s.contour = contour;
    }
  }
  if (!all.empty()) s.min_area_rect = cv::minAreaRect(all);
  s.grasp = grasp_from_contour(all, config.grasp, labels.size());
}

}  // namespace

void FusionConfig::validate() const {
  if (!(margin_px >= 0.0) || !std::isfinite(margin_px)) {
    throw std::invalid_argument("fusion config: margin_px must be finite and >= 0");
  }
  if (!(min_mode_fraction >= 0.0 && min_mode_fraction <= 1.0)) {
    throw std::invalid_argument("fusion config: min_mode_fraction must be in [0, 1]");
  }
  if (!(max_depth_region_fraction > 0.0 && max_depth_region_fraction <= 1.0)) {
    throw std::invalid_argument("fusion config: max_depth_region_fraction must be in (0, 1]");
  }
  if (!(depth_only_min_height_m >= 0.0) || !std::isfinite(depth_only_min_height_m)) {
    throw std::invalid_argument("fusion config: depth_only_min_height_m must be finite and >= 0");
  }
  if (depth_only_min_area_px < 1) throw std::invalid_argument("fusion config: depth_only_min_area_px must be >= 1");
  grasp.validate();
}

Fusion fuse(const ColorSegmentation& color, const cv::Mat& depth_labels, const FusionConfig& config) {
  config.validate();
  Fusion out;
  if (color.labels.empty()) {
    if (!color.regions.empty()) throw std::invalid_argument("fusion: colour labels are empty but regions are listed");
    return out;
  }
  if (color.labels.type() != CV_32SC1 || color.labels.dims != 2) {
    throw std::invalid_argument("fusion: colour labels of type " + mat_type_name(color.labels.type()) +
                                " (expected CV_32SC1)");
  }
  const bool have_depth = !depth_labels.empty();
  if (have_depth) {
    if (depth_labels.type() != CV_32SC1 || depth_labels.dims != 2) {
      throw std::invalid_argument("fusion: depth labels of type " + mat_type_name(depth_labels.type()) +
                                  " (expected CV_32SC1)");
    }
    if (depth_labels.size() != color.labels.size()) {
      throw std::invalid_argument("fusion: colour labels are " + size_text(color.labels) + " but depth labels are " +
                                  size_text(depth_labels));
    }
  }
  out.labels = cv::Mat::zeros(color.labels.size(), CV_32SC1);
  if (color.regions.empty()) return out;

  // Patch index by label value.
  int max_id = 0;
  for (const ColorRegion& r : color.regions) max_id = std::max(max_id, r.id);
  std::vector<int> index_of(static_cast<std::size_t>(max_id) + 1, -1);
  std::vector<PatchStats> patches;
  for (const ColorRegion& r : color.regions) {
    if (r.id <= 0 || index_of[static_cast<std::size_t>(r.id)] >= 0) continue;
    index_of[static_cast<std::size_t>(r.id)] = static_cast<int>(patches.size());
    PatchStats p;
    p.id = r.id;
    p.min_x = color.labels.cols;
    p.min_y = color.labels.rows;
    patches.push_back(std::move(p));
  }

  // Depth region areas (to recognise the support plane).
  std::vector<int> depth_area;
  if (have_depth) {
    double max_depth_label = 0.0;
    cv::minMaxLoc(depth_labels, nullptr, &max_depth_label);
    depth_area.assign(static_cast<std::size_t>(std::max(0.0, max_depth_label)) + 1, 0);
    for (int y = 0; y < depth_labels.rows; ++y) {
      const int* d = depth_labels.ptr<int>(y);
      for (int x = 0; x < depth_labels.cols; ++x) {
        if (d[x] > 0) ++depth_area[static_cast<std::size_t>(d[x])];
      }
    }
  }
  const double max_join_area = config.max_depth_region_fraction * static_cast<double>(color.labels.total());
  // Patch x depth-label counts: a flat table when it is small, hashing otherwise.
  const std::size_t depth_labels_n = depth_area.size();
  const bool use_table = have_depth && patches.size() * depth_labels_n <= (std::size_t{1} << 22);
  std::vector<int> joint(use_table ? patches.size() * depth_labels_n : 0, 0);

  // One pass: area, centroid, box, depth-label histogram.
  for (int y = 0; y < color.labels.rows; ++y) {
    const int* c = color.labels.ptr<int>(y);
    const int* d = have_depth ? depth_labels.ptr<int>(y) : nullptr;
    for (int x = 0; x < color.labels.cols; ++x) {
      const int v = c[x];
      if (v <= 0 || v > max_id) continue;
      const int k = index_of[static_cast<std::size_t>(v)];
      if (k < 0) continue;
      PatchStats& p = patches[static_cast<std::size_t>(k)];
      ++p.area;
      p.sum_x += x;
      p.sum_y += y;
      p.min_x = std::min(p.min_x, x);
      p.max_x = std::max(p.max_x, x);
      p.min_y = std::min(p.min_y, y);
      p.max_y = std::max(p.max_y, y);
      if (d != nullptr && d[x] > 0) {
        if (use_table) {
          ++joint[static_cast<std::size_t>(k) * depth_labels_n + static_cast<std::size_t>(d[x])];
        } else {
          ++p.depth_counts[d[x]];
        }
      }
    }
  }
  if (use_table) {
    for (std::size_t k = 0; k < patches.size(); ++k) {
      for (std::size_t label = 1; label < depth_labels_n; ++label) {
        const int count = joint[k * depth_labels_n + label];
        if (count > 0) patches[k].depth_counts.emplace(static_cast<int>(label), count);
      }
    }
  }
  patches.erase(std::remove_if(patches.begin(), patches.end(), [](const PatchStats& p) { return p.area == 0; }),
                patches.end());

  const double image_area = static_cast<double>(color.labels.total());
  for (PatchStats& p : patches) {
    int best = 0, best_count = 0;
    for (const auto& [label, count] : p.depth_counts) {
      if (count > best_count || (count == best_count && label < best)) {
        best = label;
        best_count = count;
      }
    }
    p.mode = (best_count > 0 && best_count >= config.min_mode_fraction * p.area) ? best : 0;
    p.joins = p.mode > 0 && depth_area[static_cast<std::size_t>(p.mode)] <= max_join_area;
    // N(P): B_P scaled by s = 1 + |B_P| / |C_image| about its centre, grown by margin_px.
    const cv::Rect b = p.box();
    const double s = 1.0 + static_cast<double>(b.area()) / image_area;
    const double w = b.width * s + 2.0 * config.margin_px, h = b.height * s + 2.0 * config.margin_px;
    const double cx = b.x + b.width / 2.0, cy = b.y + b.height / 2.0;
    p.neighbourhood = cv::Rect2d(cx - w / 2.0, cy - h / 2.0, w, h);
  }

  UnionFind sets(patches.size());
  for (std::size_t i = 0; i < patches.size(); ++i) {
    if (!patches[i].joins) continue;
    const cv::Rect2d bi(patches[i].box());
    for (std::size_t j = i + 1; j < patches.size(); ++j) {
      if (!patches[j].joins || patches[j].mode != patches[i].mode) continue;
      const cv::Rect2d bj(patches[j].box());
      if (intersects(bj, patches[i].neighbourhood) || intersects(bi, patches[j].neighbourhood)) sets.unite(i, j);
    }
  }

  // Surfaces numbered by their smallest patch id.
  std::vector<std::size_t> order(patches.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return patches[a].id < patches[b].id; });
  std::unordered_map<std::size_t, int> surface_of_root;
  std::vector<int> surface_of_label(static_cast<std::size_t>(max_id) + 1, 0);
  for (std::size_t k : order) {
    const std::size_t root = sets.find(k);
    auto it = surface_of_root.find(root);
    if (it == surface_of_root.end()) {
      FusedSurface s;
      s.id = static_cast<int>(out.surfaces.size()) + 1;
      s.depth_label = patches[k].mode;
      out.surfaces.push_back(s);
      it = surface_of_root.emplace(root, s.id).first;
    }
    FusedSurface& s = out.surfaces[static_cast<std::size_t>(it->second - 1)];
    const PatchStats& p = patches[k];
    s.patch_ids.push_back(p.id);
    s.bbox = s.area_px == 0 ? p.box() : (s.bbox | p.box());
    s.centroid_px += cv::Point2d(p.sum_x, p.sum_y);  // sums for now
    s.area_px += p.area;
    surface_of_label[static_cast<std::size_t>(p.id)] = s.id;
  }

  for (int y = 0; y < color.labels.rows; ++y) {
    const int* c = color.labels.ptr<int>(y);
    int* o = out.labels.ptr<int>(y);
    for (int x = 0; x < color.labels.cols; ++x) {
      const int v = c[x];
      if (v > 0 && v <= max_id) o[x] = surface_of_label[static_cast<std::size_t>(v)];
    }
  }

  for (FusedSurface& s : out.surfaces) {
    s.centroid_px *= 1.0 / s.area_px;
    describe_outline(s, out.labels, config);
  }
  return out;
}

void add_depth_only_surfaces(Fusion& fusion, const cv::Mat& depth_m, double plane_m, const FusionConfig& config) {
  config.validate();
  if (!config.depth_only_surfaces || depth_m.empty() || fusion.labels.empty()) return;
  if (depth_m.type() != CV_32FC1 || depth_m.size() != fusion.labels.size()) {
    throw std::invalid_argument("fusion: depth of type " + mat_type_name(depth_m.type()) + " and size " +
                                size_text(depth_m) + " (expected CV_32FC1 of the labels' size " +
                                size_text(fusion.labels) + ")");
  }
  // Raised: nearer than the plane by the least height (NaN holes compare false).
  cv::Mat raised;
  cv::compare(depth_m, plane_m - config.depth_only_min_height_m, raised, cv::CMP_LT);
  cv::Mat components;
  const int count = cv::connectedComponents(raised, components, 8, CV_32S);
  std::vector<int> area(static_cast<std::size_t>(count), 0), covered(area.size(), 0);
  for (int y = 0; y < components.rows; ++y) {
    const int* c = components.ptr<int>(y);
    const int* f = fusion.labels.ptr<int>(y);
    for (int x = 0; x < components.cols; ++x) {
      ++area[static_cast<std::size_t>(c[x])];
      covered[static_cast<std::size_t>(c[x])] += f[x] > 0;
    }
  }
  // A raised component that colour found (in part) is colour's; one it missed
  // is an object of its own.
  std::vector<int> surface_of(area.size(), 0);
  const std::size_t first_new = fusion.surfaces.size();
  for (std::size_t k = 1; k < area.size(); ++k) {
    const bool missed = covered[k] < config.min_mode_fraction * area[k];
    if (!missed || area[k] - covered[k] < config.depth_only_min_area_px) continue;
    FusedSurface s;
    s.id = static_cast<int>(fusion.surfaces.size()) + 1;
    fusion.surfaces.push_back(s);
    surface_of[k] = s.id;
  }
  if (first_new == fusion.surfaces.size()) return;
  for (int y = 0; y < components.rows; ++y) {
    const int* c = components.ptr<int>(y);
    int* f = fusion.labels.ptr<int>(y);
    for (int x = 0; x < components.cols; ++x) {
      const int id = surface_of[static_cast<std::size_t>(c[x])];
      if (id == 0 || f[x] != 0) continue;
      FusedSurface& s = fusion.surfaces[static_cast<std::size_t>(id - 1)];
      f[x] = id;
      s.bbox = s.area_px == 0 ? cv::Rect(x, y, 1, 1) : (s.bbox | cv::Rect(x, y, 1, 1));
      s.centroid_px += cv::Point2d(x, y);
      ++s.area_px;
    }
  }
  for (std::size_t k = first_new; k < fusion.surfaces.size(); ++k) {
    FusedSurface& s = fusion.surfaces[k];
    s.centroid_px *= 1.0 / s.area_px;
    describe_outline(s, fusion.labels, config);
  }
}

}  // namespace vap::vision
