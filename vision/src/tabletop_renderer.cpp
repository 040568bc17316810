#include "vision/tabletop_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <utility>

#include "vision/splitmix.hpp"

namespace vap::vision {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kEllipseVertices = 72;

// SplitMix64 (splitmix.hpp); the distributions are our own so that scenes do
// not depend on the standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    const std::uint64_t z = splitmix64(state_);
    state_ += kSplitMixGamma;
    return z;
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Inclusive range.
  int uniform_int(int lo, int hi) {
    const auto span = static_cast<std::uint64_t>(hi - lo) + 1U;
    return lo + static_cast<int>(next() % span);
  }
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::uint64_t state_;
};

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  Rng r(a ^ (b * 0xD1B54A32D192ED03ULL + 0x8CB92BA72F3D8DD7ULL));
  r.next();
  return r.next();
}

// 2^16 standard normal samples indexed by 16 random bits: per-pixel noise at
// the cost of a table look-up.
const std::vector<float>& gauss_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(65536);
    Rng rng(0x5EEDF00DULL);
    for (float& v : t) v = static_cast<float>(rng.normal());
    return t;
  }();
  return table;
}

double wrap_180(double deg) {
  double a = std::fmod(deg, 180.0);
  if (a < 0.0) a += 180.0;
  if (a >= 180.0) a -= 180.0;
  return a;
}

std::vector<cv::Point2d> local_outline(const TabletopObject& o) {
  std::vector<cv::Point2d> pts;
  switch (o.kind) {
    case ShapeKind::kRectangle: {
      const double a = o.length_m / 2.0;
      const double b = o.width_m / 2.0;
      pts = {{-a, -b}, {a, -b}, {a, b}, {-a, b}};
      break;
    }
    case ShapeKind::kEllipse: {
      pts.reserve(kEllipseVertices);
      for (int i = 0; i < kEllipseVertices; ++i) {
        const double t = 2.0 * kPi * i / kEllipseVertices;
        pts.emplace_back(o.length_m / 2.0 * std::cos(t), o.width_m / 2.0 * std::sin(t));
      }
      break;
    }
    case ShapeKind::kPolygon:
      pts = o.vertices_m;
      break;
  }
  return pts;
}

double signed_area(const std::vector<cv::Point2d>& p) {
  double a = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const cv::Point2d& q = p[i];
    const cv::Point2d& r = p[(i + 1) % p.size()];
    a += q.x * r.y - r.x * q.y;
  }
  return a / 2.0;
}

cv::Point2d area_centroid(const std::vector<cv::Point2d>& p) {
  double a = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const cv::Point2d& q = p[i];
    const cv::Point2d& r = p[(i + 1) % p.size()];
    const double c = q.x * r.y - r.x * q.y;
    a += c;
    cx += (q.x + r.x) * c;
    cy += (q.y + r.y) * c;
  }
  if (std::abs(a) < 1e-15) return p.empty() ? cv::Point2d() : p.front();
  return {cx / (3.0 * a), cy / (3.0 * a)};
}

double bounding_radius(const TabletopObject& o) {
  double r = 0.0;
  for (const cv::Point2d& p : local_outline(o)) r = std::max(r, std::hypot(p.x, p.y));
  return r;
}

// Scan-converts a convex pixel polygon: calls span(v, u0, u1) for every row v
// with the pixels u0..u1 whose centres lie inside, clipped to the frame.
// (cv::fillPoly fills round(x_left)..round(x_right), the polygon grown by
// half a pixel, with slope-dependent rounding: its centroids wander by
// tenths of a pixel.)
template <typename Span>
void for_each_span(const std::vector<cv::Point2d>& p, int width, int height, Span span) {
  if (p.size() < 3) return;
  double ymin = p[0].y;
  double ymax = p[0].y;
  for (const cv::Point2d& q : p) {
    ymin = std::min(ymin, q.y);
    ymax = std::max(ymax, q.y);
  }
  const int v0 = static_cast<int>(std::max(0.0, std::ceil(ymin)));
  const int v1 = static_cast<int>(std::min(height - 1.0, std::floor(ymax)));
  for (int v = v0; v <= v1; ++v) {
    double xl = 1e300;
    double xr = -1e300;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const cv::Point2d& a = p[i];
      const cv::Point2d& b = p[(i + 1) % p.size()];
      if (a.y == b.y || v < std::min(a.y, b.y) || v > std::max(a.y, b.y)) continue;
      const double x = a.x + (v - a.y) * (b.x - a.x) / (b.y - a.y);
      xl = std::min(xl, x);
      xr = std::max(xr, x);
    }
    if (xl > xr) continue;
    const int u0 = static_cast<int>(std::max(0.0, std::ceil(xl)));
    const int u1 = static_cast<int>(std::min(width - 1.0, std::floor(xr)));
    if (u0 <= u1) span(v, u0, u1);
  }
}

std::vector<cv::Point2d> project_outline(const std::vector<cv::Point2d>& world, double z, const CameraPose& cam,
                                         const CameraIntrinsics& k) {
  std::vector<cv::Point2d> px;
  px.reserve(world.size());
  for (const cv::Point2d& p : world) px.push_back(project_to_image({p.x, p.y, z}, cam, k));
  return px;
}

// Value noise in [0, 1]: a grid of uniform values, bicubically upsampled.
cv::Mat value_noise(Rng& rng, int n, int grid_rows, int grid_cols) {
  cv::Mat grid(grid_rows, grid_cols, CV_32F);
  for (int r = 0; r < grid_rows; ++r)
    for (int c = 0; c < grid_cols; ++c) grid.at<float>(r, c) = static_cast<float>(rng.uniform());
  cv::Mat out;
  cv::resize(grid, out, cv::Size(n, n), 0, 0, cv::INTER_CUBIC);
  return out;
}

cv::Mat make_wood_texture(std::uint64_t seed, int n, double resolution_m) {
  Rng rng(mix(seed, 0x700D));
  const cv::Mat low = value_noise(rng, n, 6, 6);
  const cv::Mat mid = value_noise(rng, n, 40, 40);
  const cv::Mat streak = value_noise(rng, n, std::max(2, n / 3), 12);  // fibres along world x
  const cv::Vec3f dark(92.f, 134.f, 172.f);
  const cv::Vec3f light(122.f, 166.f, 204.f);
  cv::Mat tex(n, n, CV_8UC3);
  for (int r = 0; r < n; ++r) {
    const double y_m = (r + 0.5) * resolution_m;
    const float* lo = low.ptr<float>(r);
    const float* mi = mid.ptr<float>(r);
    const float* st = streak.ptr<float>(r);
    auto* out = tex.ptr<cv::Vec3b>(r);
    for (int c = 0; c < n; ++c) {
      const double ring = 0.5 + 0.5 * std::sin(2.0 * kPi * (y_m / 0.021 + 2.5 * lo[c] + 0.4 * mi[c]));
      const double v = std::clamp(0.45 * ring * ring + 0.4 * st[c] + 0.15 * mi[c], 0.0, 1.0);
      const cv::Vec3f col = dark + static_cast<float>(v) * (light - dark);
      out[c] = cv::Vec3b(cv::saturate_cast<uchar>(col[0]), cv::saturate_cast<uchar>(col[1]),
                         cv::saturate_cast<uchar>(col[2]));
    }
  }
  return tex;
}

void require(bool ok, const std::string& key, const std::string& what) {
  if (!ok) throw std::invalid_argument(key + ": " + what);
}

void validate_intrinsics(const CameraIntrinsics& k, const std::string& prefix) {
  require(k.width > 0 && k.height > 0, prefix + "width/height", "must be positive");
  require(k.fx > 0.0 && k.fy > 0.0, prefix + "fx/fy", "must be positive");
}

// ---- scene generation ----------------------------------------------------

const cv::Vec3b kPalette[] = {
    {40, 40, 200},    // red
    {60, 165, 60},    // green
    {190, 95, 30},    // blue
    {40, 205, 225},   // yellow
    {30, 120, 240},   // orange
    {150, 60, 135},   // purple
    {235, 235, 235},  // white
    {55, 55, 55},     // dark grey
    {205, 190, 50},   // cyan
    {175, 120, 235},  // pink
};
const cv::Vec3b kPaper[] = {{225, 228, 230}, {200, 205, 210}, {150, 175, 190}, {205, 215, 160}};

cv::Vec3b jitter(Rng& rng, const cv::Vec3b& c, int amount) {
  cv::Vec3b out;
  for (int i = 0; i < 3; ++i) out[i] = cv::saturate_cast<uchar>(c[i] + rng.uniform_int(-amount, amount));
  return out;
}

TabletopObject random_object(Rng& rng, double scale) {
  TabletopObject o;
  const int kind = rng.uniform_int(0, 9);
  o.kind = kind < 4 ? ShapeKind::kRectangle : (kind < 7 ? ShapeKind::kEllipse : ShapeKind::kPolygon);
  o.length_m = rng.uniform(0.045, 0.11) * scale;
  o.width_m = o.length_m / rng.uniform(1.4, 2.2);
  if (o.kind == ShapeKind::kPolygon) {
    const int k = rng.uniform_int(5, 7);
    const double phase = rng.uniform(-0.3, 0.3);
    std::vector<cv::Point2f> pts;
    for (int i = 0; i < k; ++i) {
      const double t = phase + 2.0 * kPi * (i + rng.uniform(-0.25, 0.25)) / k;
      const double rf = rng.uniform(0.88, 1.0);
      pts.emplace_back(static_cast<float>(o.length_m / 2.0 * rf * std::cos(t)),
                       static_cast<float>(o.width_m / 2.0 * rf * std::sin(t)));
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(pts, hull);
    o.vertices_m.clear();
    for (const cv::Point2f& p : hull) o.vertices_m.emplace_back(p.x, p.y);
    if (signed_area(o.vertices_m) < 0.0) std::reverse(o.vertices_m.begin(), o.vertices_m.end());
  }
  o.color_bgr = jitter(rng, kPalette[rng.uniform_int(0, 9)], 15);
  o.yaw_rad = rng.uniform(0.0, 2.0 * kPi);
  o.height_m = rng.uniform(0.015, 0.07);
  return o;
}

TabletopObject random_distractor(Rng& rng) {
  TabletopObject o;
  o.kind = rng.uniform_int(0, 2) == 0 ? ShapeKind::kPolygon : ShapeKind::kRectangle;
  o.length_m = rng.uniform(0.07, 0.14);
  o.width_m = o.length_m / rng.uniform(1.2, 1.6);
  if (o.kind == ShapeKind::kPolygon) {
    // A torn or folded sheet: a quadrilateral with one corner cut.
    const double a = o.length_m / 2.0;
    const double b = o.width_m / 2.0;
    const double cut = rng.uniform(0.2, 0.5);
    o.vertices_m = {{-a, -b}, {a, -b}, {a, b - cut * 2.0 * b}, {a - cut * 2.0 * a, b}, {-a, b}};
  }
  o.color_bgr = jitter(rng, kPaper[rng.uniform_int(0, 3)], 8);
  o.yaw_rad = rng.uniform(0.0, 2.0 * kPi);
  o.height_m = rng.uniform(0.001, 0.003);
  o.distractor = true;
  return o;
}

bool top_in_frame(const TabletopObject& o, const CameraPose& cam, const CameraIntrinsics& k, double margin_px) {
  if (cam.z_m - o.height_m < 0.05) return false;
  for (const cv::Point2d& p : project_outline(object_outline_world(o), o.height_m, cam, k)) {
    if (p.x < margin_px || p.y < margin_px || p.x > k.width - 1 - margin_px || p.y > k.height - 1 - margin_px)
      return false;
  }
  return true;
}

// Half extents (m) of the table area seen at z = 0.
cv::Point2d view_half_extent(const CameraPose& cam, const CameraIntrinsics& k) {
  return {cam.z_m * k.width / 2.0 / k.fx, cam.z_m * k.height / 2.0 / k.fy};
}

// Area of the intersection of two convex counter-clockwise polygons
// (Sutherland-Hodgman; cv::intersectConvexConvex corrupts the heap on some
// inputs in OpenCV 4.6).
double convex_intersection_area(std::vector<cv::Point2d> subject, const std::vector<cv::Point2d>& clip) {
  for (std::size_t i = 0; i < clip.size() && !subject.empty(); ++i) {
    const cv::Point2d a = clip[i];
    const cv::Point2d b = clip[(i + 1) % clip.size()];
    const auto side = [&](const cv::Point2d& p) { return (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x); };
    std::vector<cv::Point2d> out;
    for (std::size_t j = 0; j < subject.size(); ++j) {
      const cv::Point2d p = subject[j];
      const cv::Point2d q = subject[(j + 1) % subject.size()];
      const double sp = side(p);
      const double sq = side(q);
      if (sp >= 0.0) out.push_back(p);
      if ((sp >= 0.0) != (sq >= 0.0)) out.push_back(p + (q - p) * (sp / (sp - sq)));
    }
    subject = std::move(out);
  }
  return subject.size() < 3 ? 0.0 : std::abs(signed_area(subject));
}

bool footprints_overlap(const TabletopObject& a, const TabletopObject& b) {
  if (std::hypot(a.x_m - b.x_m, a.y_m - b.y_m) > bounding_radius(a) + bounding_radius(b)) return false;
  return convex_intersection_area(object_outline_world(a), object_outline_world(b)) > 1e-8;
}

CameraPose default_camera(Rng& rng, const SceneOptions& opt) {
  CameraPose cam;
  cam.z_m = rng.uniform(opt.min_camera_z_m, opt.max_camera_z_m);
  return cam;
}

}  // namespace

// ---- free functions --------------------------------------------------------

std::vector<cv::Point2d> object_outline_world(const TabletopObject& object) {
  const double c = std::cos(object.yaw_rad);
  const double s = std::sin(object.yaw_rad);
  std::vector<cv::Point2d> out;
  for (const cv::Point2d& p : local_outline(object))
    out.emplace_back(object.x_m + c * p.x - s * p.y, object.y_m + s * p.x + c * p.y);
  return out;
}

double grasp_angle_deg(const TabletopObject& object, double camera_roll_rad) {
  double local_dir = 0.0;  // closing direction in the object frame, radians
  if (object.kind == ShapeKind::kPolygon) {
    const std::vector<cv::Point2d>& v = object.vertices_m;
    double best = 1e300;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const cv::Point2d e = v[(i + 1) % v.size()] - v[i];
      const double len = std::hypot(e.x, e.y);
      if (len < 1e-12) continue;
      const cv::Point2d n(-e.y / len, e.x / len);
      double lo = 1e300;
      double hi = -1e300;
      for (const cv::Point2d& p : v) {
        const double d = p.dot(n);
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      if (hi - lo < best - 1e-12) {
        best = hi - lo;
        local_dir = std::atan2(n.y, n.x);
      }
    }
  } else {
    local_dir = object.length_m >= object.width_m ? kPi / 2.0 : 0.0;
  }
  return wrap_180((object.yaw_rad + local_dir - camera_roll_rad) * 180.0 / kPi);
}

cv::Point2d project_to_image(const cv::Point3d& world, const CameraPose& camera, const CameraIntrinsics& k) {
  const double c = std::cos(camera.roll_rad);
  const double s = std::sin(camera.roll_rad);
  const double dx = world.x - camera.x_m;
  const double dy = world.y - camera.y_m;
  const double depth = camera.z_m - world.z;
  const double xc = c * dx + s * dy;
  const double yc = s * dx - c * dy;
  return {k.cx + k.fx * xc / depth, k.cy + k.fy * yc / depth};
}

void RenderOptions::validate() const {
  validate_intrinsics(intrinsics, "intrinsics.");
  require(noise.color_sigma >= 0.0, "noise.color_sigma", "must be >= 0");
  require(noise.depth_sigma_mm_at_1m >= 0.0, "noise.depth_sigma_mm_at_1m", "must be >= 0");
  require(noise.depth_hole_count >= 0, "noise.depth_hole_count", "must be >= 0");
  require(noise.depth_hole_count == 0 || noise.depth_hole_max_radius_px >= 1, "noise.depth_hole_max_radius_px",
          "must be >= 1 when holes are on");
  require(light_falloff >= 0.0 && light_falloff < 2.0, "light_falloff", "must be in [0, 2)");
  require(texture_resolution_m > 0.0, "texture_resolution_m", "must be positive");
  require(texture_extent_m > 0.0 && texture_extent_m / texture_resolution_m <= 8192.0, "texture_extent_m",
          "must be positive and at most 8192 texels");
}

void SceneOptions::validate() const {
  validate_intrinsics(intrinsics, "intrinsics.");
  require(min_objects >= 0 && max_objects >= min_objects, "min_objects/max_objects", "need 0 <= min <= max");
  require(clutter_min_objects >= 1 && clutter_max_objects >= clutter_min_objects,
          "clutter_min_objects/clutter_max_objects", "need 1 <= min <= max");
  require(clutter_min_distractors >= 0 && clutter_max_distractors >= clutter_min_distractors,
          "clutter_min_distractors/clutter_max_distractors", "need 0 <= min <= max");
  require(clutter_max_levels >= 1, "clutter_max_levels", "must be >= 1");
  require(clutter_new_heap_probability >= 0.0 && clutter_new_heap_probability <= 1.0, "clutter_new_heap_probability",
          "must be in [0, 1]");
  require(min_camera_z_m > 0.2 && max_camera_z_m >= min_camera_z_m && max_camera_z_m < 6.0,
          "min_camera_z_m/max_camera_z_m", "need 0.2 < min <= max < 6");
  require(margin_m >= 0.0, "margin_m", "must be >= 0");
  require(margin_px >= 0.0, "margin_px", "must be >= 0");
}

// What both scene makers begin with: validated options and the camera.
static TabletopScene start_scene(std::uint64_t seed, bool cluttered, Rng& rng, const SceneOptions& opt) {
  opt.validate();
  TabletopScene scene;
  scene.seed = seed;
  scene.cluttered = cluttered;
  scene.camera = default_camera(rng, opt);
  return scene;
}

TabletopScene make_uncluttered_scene(std::uint64_t seed, const SceneOptions& opt) {
  Rng rng(mix(seed, 0x0C1EA2));
  TabletopScene scene = start_scene(seed, false, rng, opt);
  const CameraIntrinsics& k = opt.intrinsics;
  const cv::Point2d half = view_half_extent(scene.camera, k);
  const int n = rng.uniform_int(opt.min_objects, opt.max_objects);
  for (int i = 0; i < n; ++i) {
    bool placed = false;
    for (int attempt = 0; attempt < 1000 && !placed; ++attempt) {
      TabletopObject o = random_object(rng, std::pow(0.85, attempt / 200));
      o.x_m = rng.uniform(-half.x, half.x);
      o.y_m = rng.uniform(-half.y, half.y);
      if (!top_in_frame(o, scene.camera, k, opt.margin_px)) continue;
      const double r = bounding_radius(o);
      const cv::Point2d c = project_to_image({o.x_m, o.y_m, o.height_m}, scene.camera, k);
      const double rp = k.fx * r / (scene.camera.z_m - o.height_m);
      placed = true;
      for (const TabletopObject& q : scene.objects) {
        const double rq = bounding_radius(q);
        const cv::Point2d cq = project_to_image({q.x_m, q.y_m, q.height_m}, scene.camera, k);
        const double rqp = k.fx * rq / (scene.camera.z_m - q.height_m);
        if (std::hypot(o.x_m - q.x_m, o.y_m - q.y_m) < r + rq + opt.margin_m ||
            std::hypot(c.x - cq.x, c.y - cq.y) < rp + rqp + opt.margin_px) {
          placed = false;
          break;
        }
      }
      if (placed) scene.objects.push_back(o);
    }
  }
  return scene;
}

TabletopScene make_cluttered_scene(std::uint64_t seed, const SceneOptions& opt) {
  Rng rng(mix(seed, 0xC1077E2));
  TabletopScene scene = start_scene(seed, true, rng, opt);
  const CameraIntrinsics& k = opt.intrinsics;
  const cv::Point2d half = view_half_extent(scene.camera, k);
  constexpr double kEdgePx = 4.0;
  constexpr double kMaxStack = 0.12;

  const int nd = rng.uniform_int(opt.clutter_min_distractors, opt.clutter_max_distractors);
  for (int i = 0; i < nd; ++i) {
    for (int attempt = 0; attempt < 200; ++attempt) {
      TabletopObject d = random_distractor(rng);
      d.x_m = rng.uniform(-0.6, 0.6) * half.x;
      d.y_m = rng.uniform(-0.6, 0.6) * half.y;
      if (top_in_frame(d, scene.camera, k, kEdgePx)) {
        scene.objects.push_back(d);
        break;
      }
    }
  }

  const int n = rng.uniform_int(opt.clutter_min_objects, opt.clutter_max_objects);
  std::vector<std::size_t> pickable;                 // indices of non-distractors
  std::vector<int> levels(scene.objects.size(), 0);  // per object: 1 on the table, 2 on one of those, ...
  for (int i = 0; i < n; ++i) {
    for (int attempt = 0; attempt < 300; ++attempt) {
      TabletopObject o = random_object(rng, 1.0);
      const double thickness = rng.uniform(0.015, 0.045);
      // Loose clusters: each object from the third on starts a heap of its own
      // with probability clutter_new_heap_probability, else leans on an earlier one.
      if (pickable.empty() || (pickable.size() >= 2 && rng.uniform() < opt.clutter_new_heap_probability)) {
        o.x_m = rng.uniform(-0.55, 0.55) * half.x;
        o.y_m = rng.uniform(-0.55, 0.55) * half.y;
      } else {
        // Touch or overlap an earlier object: centres closer than the sum of
        // the inscribed half-widths.
        const TabletopObject& a =
            scene
                .objects[pickable[static_cast<std::size_t>(rng.uniform_int(0, static_cast<int>(pickable.size()) - 1))]];
        const double reach = 0.44 * (std::min(a.length_m, a.width_m) + std::min(o.length_m, o.width_m));
        const double dir = rng.uniform(0.0, 2.0 * kPi);
        const double f = rng.uniform(0.6, 1.0);
        o.x_m = a.x_m + f * reach * std::cos(dir);
        o.y_m = a.y_m + f * reach * std::sin(dir);
      }
      // Stack on the highest footprint it overlaps, one level above the
      // highest pickable object it overlaps (a distractor sheet is no level).
      double base = 0.0;
      int level = 1;
      for (std::size_t q = 0; q < scene.objects.size(); ++q) {
        if (!footprints_overlap(o, scene.objects[q])) continue;
        base = std::max(base, scene.objects[q].height_m);
        level = std::max(level, levels[q] + 1);
      }
      o.height_m = base + thickness;
      if (level > opt.clutter_max_levels || o.height_m > kMaxStack || !top_in_frame(o, scene.camera, k, kEdgePx))
        continue;
      pickable.push_back(scene.objects.size());
      scene.objects.push_back(o);
      levels.push_back(level);
      break;
    }
  }
  return scene;
}

// ---- renderer --------------------------------------------------------------

TabletopRenderer::TabletopRenderer(RenderOptions options) : options_(std::move(options)) {
  options_.validate();
  const int n = static_cast<int>(std::lround(options_.texture_extent_m / options_.texture_resolution_m));
  texture_ = make_wood_texture(options_.texture_seed, std::max(n, 2), options_.texture_resolution_m);
}

TabletopFrame TabletopRenderer::render(const TabletopScene& scene, std::uint64_t noise_seed) const {
  return render(scene, scene.camera, noise_seed);
}

TabletopFrame TabletopRenderer::render(const TabletopScene& scene, const CameraPose& cam,
                                       std::uint64_t noise_seed) const {
  const CameraIntrinsics& k = options_.intrinsics;
  const NoiseOptions& noise = options_.noise;
  const std::size_t n = scene.objects.size();
  require(n < 65535, "scene.objects", "at most 65534 objects");
  require(cam.z_m > 0.0, "camera.z_m", "must be above the table");
  for (std::size_t i = 0; i < n; ++i)
    require(cam.z_m - scene.objects[i].height_m > 1e-3, "scene.objects[" + std::to_string(i) + "].height_m",
            "top face must be below the camera");

  TabletopFrame f;
  f.camera = cam;
  f.intrinsics = k;
  f.table_distance_m = cam.z_m;
  f.labels = cv::Mat::zeros(k.height, k.width, CV_16UC1);
  f.objects.resize(n);

  // Table texture: the table plane maps affinely to the image.
  const double c = std::cos(cam.roll_rad);
  const double s = std::sin(cam.roll_rad);
  const double dxdu = c * cam.z_m / k.fx;
  const double dxdv = s * cam.z_m / k.fy;
  const double dydu = s * cam.z_m / k.fx;
  const double dydv = -c * cam.z_m / k.fy;
  const double x0 = cam.x_m - dxdu * k.cx - dxdv * k.cy;
  const double y0 = cam.y_m - dydu * k.cx - dydv * k.cy;
  const double half = options_.texture_extent_m / 2.0;
  const double res = options_.texture_resolution_m;
  const cv::Matx23d to_texture(dxdu / res, dxdv / res, (x0 + half) / res - 0.5,  //
                               -dydu / res, -dydv / res, (half - y0) / res - 0.5);
  cv::Mat table;
  cv::warpAffine(texture_, table, to_texture, cv::Size(k.width, k.height), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REFLECT_101);

  // Top faces in height order, higher last; shadows likewise.
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return scene.objects[a].height_m < scene.objects[b].height_m; });
  cv::Mat shadow;
  if (options_.shadows) shadow = cv::Mat::zeros(k.height, k.width, CV_32F);
  for (std::size_t idx : order) {
    const TabletopObject& o = scene.objects[idx];
    const auto id = static_cast<int>(idx + 1);
    const std::vector<cv::Point2d> world = object_outline_world(o);
    const std::vector<cv::Point2d> px = project_outline(world, o.height_m, cam, k);
    const auto label = static_cast<std::uint16_t>(id);
    int full_area = 0;
    for_each_span(px, k.width, k.height, [&](int v, int u0, int u1) {
      auto* row = f.labels.ptr<std::uint16_t>(v);
      std::fill(row + u0, row + u1 + 1, label);
      full_area += u1 - u0 + 1;
    });
    ObjectTruth& t = f.objects[idx];
    t.id = id;
    t.kind = o.kind;
    t.distractor = o.distractor;
    t.height_m = o.height_m;
    t.distance_m = cam.z_m - o.height_m;
    t.grasp_angle_deg = grasp_angle_deg(o, cam.roll_rad);
    const cv::Point2d wc = area_centroid(world);
    t.projected_centroid_px = project_to_image({wc.x, wc.y, o.height_m}, cam, k);

    t.full_area_px = full_area;

    if (options_.shadows) {
      // A lamp up and to the side: the shadow is the footprint swept away from it.
      cv::Point2d away(o.x_m - options_.light_xy_m.x, o.y_m - options_.light_xy_m.y);
      const double len = std::hypot(away.x, away.y);
      away = len > 1e-9 ? away * (0.5 * o.height_m / len) : cv::Point2d(0.0, 0.0);
      std::vector<cv::Point2f> swept;
      for (const cv::Point2d& p : world) {
        swept.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
        swept.emplace_back(static_cast<float>(p.x + away.x), static_cast<float>(p.y + away.y));
      }
      std::vector<cv::Point2f> hull;
      cv::convexHull(swept, hull);
      std::vector<cv::Point2d> hull_d;
      for (const cv::Point2f& p : hull) hull_d.emplace_back(p.x, p.y);
      const auto h = static_cast<float>(o.height_m);
      for_each_span(project_outline(hull_d, 0.0, cam, k), k.width, k.height, [&](int v, int u0, int u1) {
        float* row = shadow.ptr<float>(v);
        for (int u = u0; u <= u1; ++u) row[u] = std::max(row[u], h);
      });
    }
  }

  // Per-label surface properties; label 0 is the table.
  std::vector<float> height(n + 1, 0.f);
  std::vector<cv::Vec3f> color(n + 1);
  std::vector<float> depth_mm(n + 1, static_cast<float>(cam.z_m * 1000.0));
  std::vector<float> depth_sigma(n + 1, 0.f);
  for (std::size_t i = 0; i < n; ++i) {
    height[i + 1] = static_cast<float>(scene.objects[i].height_m);
    const cv::Vec3b& col = scene.objects[i].color_bgr;
    color[i + 1] = cv::Vec3f(col[0], col[1], col[2]);
    depth_mm[i + 1] = static_cast<float>((cam.z_m - scene.objects[i].height_m) * 1000.0);
  }
  for (std::size_t i = 0; i <= n; ++i) {
    const double z = depth_mm[i] / 1000.0;
    depth_sigma[i] = static_cast<float>(noise.depth_sigma_mm_at_1m * z * z);
  }
  std::vector<std::uint16_t> depth_clean(n + 1);
  for (std::size_t i = 0; i <= n; ++i)
    depth_clean[i] = static_cast<std::uint16_t>(std::clamp(std::lround(depth_mm[i]), 1L, 65535L));

  std::vector<std::int64_t> count(n + 1, 0);
  std::vector<double> sum_u(n + 1, 0.0);
  std::vector<double> sum_v(n + 1, 0.0);
  std::vector<int> min_u(n + 1, k.width), min_v(n + 1, k.height), max_u(n + 1, -1), max_v(n + 1, -1);

  f.color.create(k.height, k.width, CV_8UC3);
  f.depth.create(k.height, k.width, CV_16UC1);
  const std::vector<float>& gauss = gauss_table();
  const bool color_noise = noise.color_sigma > 0.0;
  const bool depth_noise = noise.depth_sigma_mm_at_1m > 0.0;
  const auto color_sigma = static_cast<float>(noise.color_sigma);
  std::uint64_t state = mix(scene.seed, noise_seed) | 1ULL;  // xorshift64*: never 0
  const float g0 = 1.08f;
  const auto falloff = static_cast<float>(options_.light_falloff);
  const auto dxdu_f = static_cast<float>(dxdu);
  const auto dydu_f = static_cast<float>(dydu);
  const double lx = options_.light_xy_m.x;
  const double ly = options_.light_xy_m.y;
  constexpr float kShadowGain = 0.8f;

  // Row by row, in runs of one label: per-run constants and statistics.
  for (int v = 0; v < k.height; ++v) {
    const auto* lab = f.labels.ptr<std::uint16_t>(v);
    const auto* tab = table.ptr<cv::Vec3b>(v);
    const float* sh = options_.shadows ? shadow.ptr<float>(v) : nullptr;
    auto* out = f.color.ptr<cv::Vec3b>(v);
    auto* dep = f.depth.ptr<std::uint16_t>(v);
    const auto xr = static_cast<float>(x0 + dxdv * v - lx);
    const auto yr = static_cast<float>(y0 + dydv * v - ly);
    int u = 0;
    while (u < k.width) {
      const std::size_t l = lab[u];
      int end = u + 1;
      while (end < k.width && lab[end] == l) ++end;
      const int len = end - u;
      count[l] += len;
      sum_u[l] += 0.5 * (u + end - 1) * len;
      sum_v[l] += static_cast<double>(v) * len;
      min_u[l] = std::min(min_u[l], u);
      max_u[l] = std::max(max_u[l], end - 1);
      min_v[l] = std::min(min_v[l], v);
      max_v[l] = std::max(max_v[l], v);
      const float shadow_above = height[l] + 1e-6f;
      const cv::Vec3f base = color[l];
      const float d_mm = depth_mm[l];
      const float d_sigma = depth_sigma[l];
      const std::uint16_t d_clean = depth_clean[l];
      for (int x = u; x < end; ++x) {
        const float wx = xr + dxdu_f * static_cast<float>(x);
        const float wy = yr + dydu_f * static_cast<float>(x);
        float gain = std::clamp(g0 - falloff * std::sqrt(wx * wx + wy * wy), 0.5f, 1.25f);
        if (sh != nullptr && sh[x] > shadow_above) gain *= kShadowGain;
        cv::Vec3f col = l == 0 ? cv::Vec3f(tab[x][0], tab[x][1], tab[x][2]) : base;
        col *= gain;
        std::uint64_t r = 0;
        if (color_noise || depth_noise) {
          state ^= state >> 12;
          state ^= state << 25;
          state ^= state >> 27;
          r = state * 0x2545F4914F6CDD1DULL;
        }
        if (color_noise) {
          col[0] += color_sigma * gauss[r & 0xFFFF];
          col[1] += color_sigma * gauss[(r >> 16) & 0xFFFF];
          col[2] += color_sigma * gauss[(r >> 32) & 0xFFFF];
        }
        out[x] = cv::Vec3b(cv::saturate_cast<uchar>(col[0]), cv::saturate_cast<uchar>(col[1]),
                           cv::saturate_cast<uchar>(col[2]));
        if (depth_noise) {
          const float d = std::clamp(d_mm + d_sigma * gauss[(r >> 48) & 0xFFFF], 1.f, 65535.f);
          dep[x] = static_cast<std::uint16_t>(d + 0.5f);
        } else {
          dep[x] = d_clean;
        }
      }
      u = end;
    }
  }

  for (std::size_t i = 0; i < n; ++i) {
    ObjectTruth& t = f.objects[i];
    const std::size_t l = i + 1;
    t.visible_area_px = static_cast<int>(count[l]);
    if (count[l] > 0) {
      t.centroid_px = {sum_u[l] / static_cast<double>(count[l]), sum_v[l] / static_cast<double>(count[l])};
      t.bbox = cv::Rect(min_u[l], min_v[l], max_u[l] - min_u[l] + 1, max_v[l] - min_v[l] + 1);
    } else {
      t.centroid_px = t.projected_centroid_px;
    }
  }

  if (noise.depth_hole_count > 0) {
    Rng holes(mix(mix(scene.seed, noise_seed), 0x401E5));
    for (int i = 0; i < noise.depth_hole_count; ++i) {
      const cv::Point centre(holes.uniform_int(0, k.width - 1), holes.uniform_int(0, k.height - 1));
      const cv::Size axes(holes.uniform_int(1, noise.depth_hole_max_radius_px),
                          holes.uniform_int(1, noise.depth_hole_max_radius_px));
      cv::ellipse(f.depth, centre, axes, holes.uniform(0.0, 180.0), 0.0, 360.0, cv::Scalar(0), cv::FILLED);
    }
  }
  return f;
}

}  // namespace vap::vision
