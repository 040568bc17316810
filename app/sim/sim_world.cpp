#include "sim/sim_world.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace vap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kEps = 1e-9;
constexpr double kOverlapArea = 1e-8;  // m², as the scene generator's stacking test

double wrap_pi(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

void require(bool ok, const std::string& key, const std::string& what) {
  if (!ok) throw std::invalid_argument("SimConfig." + key + ": " + what);
}

bool finite(const teleop::Twist& t) {
  return std::isfinite(t.vx) && std::isfinite(t.vy) && std::isfinite(t.vz) && std::isfinite(t.wx) &&
         std::isfinite(t.wy) && std::isfinite(t.wz);
}

std::vector<cv::Point2f> to_float(const std::vector<cv::Point2d>& pts) {
  std::vector<cv::Point2f> out;
  out.reserve(pts.size());
  for (const cv::Point2d& p : pts) out.emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
  return out;
}

bool polygons_overlap(const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b) {
  if (a.size() < 3 || b.size() < 3) return false;
  std::vector<cv::Point2f> out;
  return cv::intersectConvexConvex(to_float(a), to_float(b), out, true) > kOverlapArea;
}

bool disc_overlaps(const cv::Point2d& centre, double radius, const std::vector<cv::Point2d>& poly) {
  if (poly.size() < 3) return false;
  const double d =
      cv::pointPolygonTest(to_float(poly), cv::Point2f(static_cast<float>(centre.x), static_cast<float>(centre.y)),
                           true);  // > 0 inside
  return d > -radius;
}

cv::Point2d centroid(const std::vector<cv::Point2d>& poly) {
  double a = 0.0, cx = 0.0, cy = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const cv::Point2d& p = poly[i];
    const cv::Point2d& q = poly[(i + 1) % poly.size()];
    const double c = p.x * q.y - q.x * p.y;
    a += c;
    cx += (p.x + q.x) * c;
    cy += (p.y + q.y) * c;
  }
  if (std::abs(a) < 1e-15) return poly.empty() ? cv::Point2d() : poly.front();
  return {cx / (3.0 * a), cy / (3.0 * a)};
}

// Least width of a convex polygon (over its edge normals).
double min_width(const std::vector<cv::Point2d>& poly) {
  double best = 1e300;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const cv::Point2d e = poly[(i + 1) % poly.size()] - poly[i];
    const double len = std::hypot(e.x, e.y);
    if (len < 1e-12) continue;
    const cv::Point2d n(-e.y / len, e.x / len);
    double lo = 1e300, hi = -1e300;
    for (const cv::Point2d& p : poly) {
      lo = std::min(lo, p.dot(n));
      hi = std::max(hi, p.dot(n));
    }
    best = std::min(best, hi - lo);
  }
  return best;
}

std::string cm(double m) {
  std::ostringstream s;
  s.precision(3);
  s << m * 100.0 << " cm";
  return s.str();
}

std::string deg(double rad) {
  std::ostringstream s;
  s.precision(3);
  s << rad * 180.0 / kPi << " deg";
  return s.str();
}

// Seeded draws that are the same on every platform (no std distributions):
// splitmix64 (Steele, Lea, Flood 2014) and Box-Muller.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double gaussian() {
    const double u = 1.0 - uniform();  // (0, 1]
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * kPi * uniform());
  }

 private:
  std::uint64_t state_;
};

// Independent streams per purpose from one scene seed.
constexpr std::uint64_t kMountStream = 0x6d6f756e74ull;  // "mount"
constexpr std::uint64_t kSlipStream = 0x736c6970ull;     // "slip"

std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t index = 0) {
  Rng r(seed ^ (stream * 0xD1B54A32D192ED03ull) ^ (index * 0x8CB92BA72F3D8DD7ull));
  return r.next();
}

// Pulls every object's colour towards the scene's mean colour (object
// similarity: look-alike objects are what makes segmentation in clutter hard).
void pull_colours_together(vision::TabletopScene* scene, double similarity) {
  if (similarity <= 0.0 || scene->objects.empty()) return;
  cv::Vec3d mean(0, 0, 0);
  for (const vision::TabletopObject& o : scene->objects) mean += cv::Vec3d(o.color_bgr);
  mean /= static_cast<double>(scene->objects.size());
  for (vision::TabletopObject& o : scene->objects)
    for (int c = 0; c < 3; ++c)
      o.color_bgr[c] = cv::saturate_cast<std::uint8_t>(o.color_bgr[c] + similarity * (mean[c] - o.color_bgr[c]));
}

// Displacement over dt of a velocity that follows `target` with a first-order
// lag of time constant tau (0 = none), integrated exactly; *v is the velocity
// at the start and becomes the one at the end.
double lagged(double target, double tau, double dt, double* v) {
  if (tau <= 0.0) {
    *v = target;
    return target * dt;
  }
  const double a = std::exp(-dt / tau);
  const double d = target * dt + (*v - target) * tau * (1.0 - a);
  *v = target + (*v - target) * a;
  return d;
}

}  // namespace

ArmPose reset_move_pose(const ArmPose& from, const ArmPose& home, double f) {
  f = std::clamp(f, 0.0, 1.0);
  ArmPose p = from;
  const double up = std::min(1.0, 2.0 * f);
  const double across = std::max(0.0, 2.0 * f - 1.0);
  p.z_m = from.z_m + (home.z_m - from.z_m) * up;
  p.x_m = from.x_m + (home.x_m - from.x_m) * across;
  p.y_m = from.y_m + (home.y_m - from.y_m) * across;
  p.roll_rad = from.roll_rad + std::remainder(home.roll_rad - from.roll_rad, 2.0 * kPi) * across;
  return p;
}

const char* to_string(FaultKind kind) {
  switch (kind) {
    case FaultKind::kCollision:
      return "collision";
    case FaultKind::kSpeedLimit:
      return "speed_limit";
    case FaultKind::kWorkspaceLimit:
      return "workspace_limit";
    case FaultKind::kGraspFailed:
      return "grasp_failed";
  }
  return "unknown";
}

bool is_hard_fault(FaultKind kind) { return kind == FaultKind::kCollision || kind == FaultKind::kGraspFailed; }

double slip_probability(const SlipModel& m, double centre_error_m, double angle_error_rad, double height_error_m) {
  double x = 0.0;
  auto add = [&x](double error, double e50) {
    if (e50 > 0.0) x += (error / e50) * (error / e50);
  };
  add(centre_error_m, m.centre_50_m);
  add(angle_error_rad, m.angle_50_rad);
  add(height_error_m, m.height_50_m);
  return 1.0 - (1.0 - m.base_probability) * std::pow(0.5, x);
}

void SimConfig::validate() const {
  require(camera_offset_m >= 0.15 && camera_offset_m <= 1.0, "camera_offset_m",
          "must be in [0.15, 1] (the camera must stay above the stacked objects)");
  require(v_lim_mps > 0.0 && std::isfinite(v_lim_mps), "v_lim_mps", "must be positive");
  require(w_lim_radps > 0.0 && std::isfinite(w_lim_radps), "w_lim_radps", "must be positive");
  require(base_v_lim_mps > 0.0 && std::isfinite(base_v_lim_mps), "base_v_lim_mps", "must be positive");
  require(base_w_lim_radps > 0.0 && std::isfinite(base_w_lim_radps), "base_w_lim_radps", "must be positive");
  require(base_range_m >= 0.0 && std::isfinite(base_range_m), "base_range_m", "must be >= 0");
  const Workspace& w = workspace;
  require(w.x_min_m < w.x_max_m, "workspace.x_min_m/x_max_m", "need min < max");
  require(w.y_min_m < w.y_max_m, "workspace.y_min_m/y_max_m", "need min < max");
  require(w.z_min_m >= 0.0 && w.z_min_m < w.z_max_m && w.z_max_m <= 2.0, "workspace.z_min_m/z_max_m",
          "need 0 <= min < max <= 2");
  require(opening_m > 0.0, "opening_m", "must be positive");
  require(finger_radius_m > 0.0, "finger_radius_m", "must be positive");
  require(finger_length_m > 0.0, "finger_length_m", "must be positive");
  require(palm_radius_m > 0.0, "palm_radius_m", "must be positive");
  require(centre_tolerance_m > 0.0, "centre_tolerance_m", "must be positive");
  require(angle_tolerance_rad > 0.0 && angle_tolerance_rad <= kPi / 2.0, "angle_tolerance_rad", "must be in (0, pi/2]");
  require(height_tolerance_m > 0.0, "height_tolerance_m", "must be positive");
  require(command_latency_s >= 0.0 && command_latency_s <= 2.0, "command_latency_s", "must be in [0, 2]");
  require(velocity_lag_s >= 0.0 && velocity_lag_s <= 5.0, "velocity_lag_s", "must be in [0, 5]");
  require(slip.base_probability >= 0.0 && slip.base_probability <= 1.0, "slip.base_probability", "must be in [0, 1]");
  require(slip.centre_50_m >= 0.0 && std::isfinite(slip.centre_50_m), "slip.centre_50_m", "must be >= 0");
  require(slip.angle_50_rad >= 0.0 && std::isfinite(slip.angle_50_rad), "slip.angle_50_rad", "must be >= 0");
  require(slip.height_50_m >= 0.0 && std::isfinite(slip.height_50_m), "slip.height_50_m", "must be >= 0");
  require(slip.window_m > 0.0 && slip.window_m <= 0.2, "slip.window_m", "must be in (0, 0.2]");
  require(camera_xy_error_sd_m >= 0.0 && camera_xy_error_sd_m <= 0.05, "camera_xy_error_sd_m", "must be in [0, 0.05]");
  require(camera_roll_error_sd_rad >= 0.0 && camera_roll_error_sd_rad <= 0.2, "camera_roll_error_sd_rad",
          "must be in [0, 0.2]");
  require(object_similarity >= 0.0 && object_similarity <= 1.0, "object_similarity", "must be in [0, 1]");
  try {
    scene_options.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("SimConfig.scene_options: ") + e.what());
  }
}

double grasp_misalignment_rad(const vision::TabletopObject& object, double roll_rad) {
  // On-screen grasp direction in [0, 180); the fingers close along image x (0°).
  const double a = vision::grasp_angle_deg(object, roll_rad) * kPi / 180.0;
  return std::min(a, kPi - a);
}

SimWorld::SimWorld(SimConfig config) : config_(std::move(config)) {
  config_.validate();
  resets_ = 0;
  reset(config_.seed);
  resets_ = 0;
}

void SimWorld::reset(std::uint64_t seed) {
  vision::TabletopScene scene = config_.cluttered ? vision::make_cluttered_scene(seed, config_.scene_options)
                                                  : vision::make_uncluttered_scene(seed, config_.scene_options);
  pull_colours_together(&scene, config_.object_similarity);
  load_scene(scene);
}

void SimWorld::load_scene(const vision::TabletopScene& scene) {
  ++resets_;
  seed_ = scene.seed;
  scene_ = scene;
  // Bottoms as the generator stacked them: on the highest earlier footprint.
  placed_.assign(scene_.objects.size(), Placed{});
  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    const auto outline = vision::object_outline_world(scene_.objects[i]);
    double bottom = 0.0;
    for (std::size_t j = 0; j < i; ++j) {
      if (scene_.objects[j].height_m < scene_.objects[i].height_m &&
          polygons_overlap(outline, vision::object_outline_world(scene_.objects[j])))
        bottom = std::max(bottom, scene_.objects[j].height_m);
    }
    placed_[i].bottom_m = bottom;
    placed_[i].thickness_m = scene_.objects[i].height_m - bottom;
  }
  base_ = BasePose{};
  arm_ = ArmPose{scene_.camera.x_m, scene_.camera.y_m, scene_.camera.z_m - config_.camera_offset_m,
                 scene_.camera.roll_rad};
  const Workspace& w = config_.workspace;
  arm_.x_m = std::clamp(arm_.x_m, w.x_min_m, w.x_max_m);
  arm_.y_m = std::clamp(arm_.y_m, w.y_min_m, w.y_max_m);
  arm_.z_m = std::clamp(arm_.z_m, w.z_min_m, w.z_max_m);
  arm_cmd_ = base_cmd_ = arm_vel_ = base_vel_ = teleop::Twist{};
  pending_.clear();
  Rng mount(stream_seed(scene_.seed, kMountStream));
  mount_.dx_m = config_.camera_xy_error_sd_m * mount.gaussian();
  mount_.dy_m = config_.camera_xy_error_sd_m * mount.gaussian();
  mount_.droll_rad = config_.camera_roll_error_sd_rad * mount.gaussian();
  grasps_ = 0;
  slipped_ = -1;
  closed_ = false;
  held_ = -1;
  verified_ = false;
  slip_lift_m_ = -1.0;
  attach_ = Attachment{};
  colliding_ = false;
  clamping_ = false;
  arm_clamped_ = base_clamped_ = false;
  faults_.clear();
}

teleop::Twist SimWorld::set_arm_command(const teleop::Twist& in) {
  teleop::Twist t;
  if (!finite(in)) {
    record(FaultKind::kSpeedLimit, "arm command not finite: ignored (zero)");
    ++counts_.speed_clamps;
    give(true, t);
    return t;
  }
  t.vx = in.vx;
  t.vy = in.vy;
  t.vz = in.vz;
  t.wz = in.wz;  // wx, wy: this arm has no pitch or yaw joint at the wrist; ignored
  bool clamped = false;
  const double v = std::sqrt(t.vx * t.vx + t.vy * t.vy + t.vz * t.vz);
  if (v > config_.v_lim_mps) {
    const double k = config_.v_lim_mps / v;
    t.vx *= k;
    t.vy *= k;
    t.vz *= k;
    clamped = true;
  }
  if (std::abs(t.wz) > config_.w_lim_radps) {
    t.wz = std::copysign(config_.w_lim_radps, t.wz);
    clamped = true;
  }
  if (clamped) {
    ++counts_.speed_clamps;
    if (!arm_clamped_) {
      std::ostringstream m;
      m << "arm command clamped to the speed limits (|v| " << v << " m/s, |wz| " << std::abs(in.wz) << " rad/s; limits "
        << config_.v_lim_mps << " m/s, " << config_.w_lim_radps << " rad/s)";
      record(FaultKind::kSpeedLimit, m.str());
    }
  }
  arm_clamped_ = clamped;
  give(true, t);
  return t;
}

teleop::Twist SimWorld::set_base_command(const teleop::Twist& in) {
  teleop::Twist t;
  if (!finite(in)) {
    record(FaultKind::kSpeedLimit, "base command not finite: ignored (zero)");
    ++counts_.speed_clamps;
    give(false, t);
    return t;
  }
  t.vx = in.vx;
  t.vy = in.vy;
  t.wz = in.wz;  // a planar base: vz, wx, wy ignored
  bool clamped = false;
  const double v = std::hypot(t.vx, t.vy);
  if (v > config_.base_v_lim_mps) {
    t.vx *= config_.base_v_lim_mps / v;
    t.vy *= config_.base_v_lim_mps / v;
    clamped = true;
  }
  if (std::abs(t.wz) > config_.base_w_lim_radps) {
    t.wz = std::copysign(config_.base_w_lim_radps, t.wz);
    clamped = true;
  }
  if (clamped) {
    ++counts_.speed_clamps;
    if (!base_clamped_) {
      std::ostringstream m;
      m << "base command clamped to the speed limits (|v| " << v << " m/s, |wz| " << std::abs(in.wz) << " rad/s)";
      record(FaultKind::kSpeedLimit, m.str());
    }
  }
  base_clamped_ = clamped;
  give(false, t);
  return t;
}

// A command acts command_latency_s after it is given (at once without latency).
void SimWorld::give(bool arm, const teleop::Twist& t) {
  if (config_.command_latency_s <= 0.0) {
    (arm ? arm_cmd_ : base_cmd_) = t;
    return;
  }
  pending_.push_back(Pending{time_s_ + config_.command_latency_s, arm, t});
}

void SimWorld::apply_due_commands() {
  std::size_t n = 0;
  for (; n < pending_.size() && pending_[n].due_s <= time_s_ + kEps; ++n)
    (pending_[n].arm ? arm_cmd_ : base_cmd_) = pending_[n].twist;
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
}

// The driver's stop: what is in flight is dropped too. The velocity still
// decays with the lag (a real arm does not stop dead).
void SimWorld::zero_commands() {
  arm_cmd_ = base_cmd_ = teleop::Twist{};
  pending_.clear();
}

ArmPose SimWorld::to_world(const BasePose& b, const ArmPose& a) const {
  const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
  return {b.x_m + c * a.x_m - s * a.y_m, b.y_m + s * a.x_m + c * a.y_m, a.z_m, wrap_pi(b.yaw_rad + a.roll_rad)};
}

ArmPose SimWorld::arm_pose() const { return to_world(base_, arm_); }

vision::CameraPose SimWorld::camera_pose() const {
  const ArmPose w = arm_pose();
  const double c = std::cos(w.roll_rad), s = std::sin(w.roll_rad);
  return {w.x_m + c * mount_.dx_m - s * mount_.dy_m, w.y_m + s * mount_.dx_m + c * mount_.dy_m,
          w.z_m + config_.camera_offset_m, wrap_pi(w.roll_rad + mount_.droll_rad)};
}

double SimWorld::lift_m() const { return held_ > 0 ? arm_pose().z_m - close_z_ : 0.0; }

double SimWorld::object_bottom_m(int id) const {
  if (id < 1 || id > static_cast<int>(placed_.size()))
    throw std::out_of_range("SimWorld: no object " + std::to_string(id));
  return placed_[static_cast<std::size_t>(id - 1)].bottom_m;
}

double SimWorld::grasp_height_m(int id) const {
  const double bottom = object_bottom_m(id);
  return bottom + placed_[static_cast<std::size_t>(id - 1)].thickness_m / 2.0;
}

double SimWorld::floor_z(const ArmPose& w, int* hit, bool* by_held) const {
  const cv::Point2d tcp(w.x_m, w.y_m);
  const cv::Point2d u(std::cos(w.roll_rad), std::sin(w.roll_rad));  // closing axis = image +x
  std::vector<std::vector<cv::Point2d>> outlines(scene_.objects.size());
  for (std::size_t j = 0; j < scene_.objects.size(); ++j)
    if (static_cast<int>(j) + 1 != held_ && static_cast<int>(j) + 1 != slipped_)
      outlines[j] = vision::object_outline_world(scene_.objects[j]);

  double best = 0.0;  // the table under the fingertips
  int best_id = -1;
  auto consider = [&](double surface, double offset, int id) {
    if (surface - offset > best + kEps) {
      best = surface - offset;
      best_id = id;
    }
  };
  auto surface_under_disc = [&](const cv::Point2d& c, double r, int* id) {
    double s = 0.0;
    *id = -1;
    for (std::size_t j = 0; j < outlines.size(); ++j)
      if (!outlines[j].empty() && scene_.objects[j].height_m > s && disc_overlaps(c, r, outlines[j])) {
        s = scene_.objects[j].height_m;
        *id = static_cast<int>(j) + 1;
      }
    return s;
  };
  int id = -1;
  // Fingers (tips at the TCP): apart when open, together at the TCP when
  // closed on nothing; closed on an object they are at its sides (covered by it).
  if (!closed_) {
    const double h = config_.opening_m / 2.0;
    for (double side : {-1.0, 1.0}) {
      const double s = surface_under_disc(tcp + side * h * u, config_.finger_radius_m, &id);
      consider(s, 0.0, id);
    }
  } else if (held_ < 0) {
    const double s = surface_under_disc(tcp, config_.finger_radius_m, &id);
    consider(s, 0.0, id);
  }
  // Palm, finger_length above the tips.
  const double palm_surface = surface_under_disc(tcp, config_.palm_radius_m, &id);
  consider(palm_surface, config_.finger_length_m, id);
  // The held object hangs attach_.dz (< 0) below the TCP.
  if (held_ > 0) {
    const auto held_outline = vision::object_outline_world(scene_.objects[static_cast<std::size_t>(held_ - 1)]);
    double s = 0.0;
    int sid = -1;
    for (std::size_t j = 0; j < outlines.size(); ++j)
      if (!outlines[j].empty() && scene_.objects[j].height_m > s && polygons_overlap(held_outline, outlines[j])) {
        s = scene_.objects[j].height_m;
        sid = static_cast<int>(j) + 1;
      }
    const double before = best;
    consider(s, attach_.dz, sid);
    if (by_held != nullptr) *by_held = best != before;
  }
  if (hit != nullptr) *hit = best_id;
  return best;
}

void SimWorld::move_held(const ArmPose& w) {
  if (held_ < 1) return;
  vision::TabletopObject& o = scene_.objects[static_cast<std::size_t>(held_ - 1)];
  Placed& p = placed_[static_cast<std::size_t>(held_ - 1)];
  const double c = std::cos(w.roll_rad), s = std::sin(w.roll_rad);
  o.x_m = w.x_m + c * attach_.dx - s * attach_.dy;
  o.y_m = w.y_m + s * attach_.dx + c * attach_.dy;
  o.yaw_rad = wrap_pi(w.roll_rad + attach_.dyaw);
  p.bottom_m = w.z_m + attach_.dz;
  o.height_m = p.bottom_m + p.thickness_m;
}

void SimWorld::set_arm_pose(const ArmPose& p) {
  const Workspace& w = config_.workspace;
  arm_.x_m = std::clamp(p.x_m, w.x_min_m, w.x_max_m);
  arm_.y_m = std::clamp(p.y_m, w.y_min_m, w.y_max_m);
  arm_.z_m = std::clamp(p.z_m, w.z_min_m, w.z_max_m);
  arm_.roll_rad = wrap_pi(p.roll_rad);
  move_held(arm_pose());
  check_slip();
}

BasePose SimWorld::integrate_base(double dt) {
  BasePose b = base_;
  const double tau = config_.velocity_lag_s;
  const double dx = lagged(base_cmd_.vx, tau, dt, &base_vel_.vx);
  const double dy = lagged(base_cmd_.vy, tau, dt, &base_vel_.vy);
  const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
  b.x_m += c * dx - s * dy;
  b.y_m += s * dx + c * dy;
  b.yaw_rad = wrap_pi(b.yaw_rad + lagged(base_cmd_.wz, tau, dt, &base_vel_.wz));
  return b;
}

// The camera-frame twist at the current roll, in the base frame.
ArmPose SimWorld::integrate_arm(double dt) {
  ArmPose a = arm_;
  const double tau = config_.velocity_lag_s;
  const double dx = lagged(arm_cmd_.vx, tau, dt, &arm_vel_.vx);
  const double dy = lagged(arm_cmd_.vy, tau, dt, &arm_vel_.vy);
  const double c = std::cos(a.roll_rad), s = std::sin(a.roll_rad);
  a.x_m += c * dx + s * dy;
  a.y_m += s * dx - c * dy;
  a.z_m -= lagged(arm_cmd_.vz, tau, dt, &arm_vel_.vz);
  a.roll_rad = wrap_pi(a.roll_rad - lagged(arm_cmd_.wz, tau, dt, &arm_vel_.wz));
  return a;
}

void SimWorld::step(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("SimWorld::step: dt must be positive");
  apply_due_commands();
  time_s_ += dt;
  BasePose b = integrate_base(dt);  // REP 103, its own frame
  ArmPose a = integrate_arm(dt);
  // Workspace and base range.
  const Workspace& ws = config_.workspace;
  bool clamped = false;
  auto clamp = [&clamped](double v, double lo, double hi) {
    const double r = std::clamp(v, lo, hi);
    if (r != v) clamped = true;
    return r;
  };
  a.x_m = clamp(a.x_m, ws.x_min_m, ws.x_max_m);
  a.y_m = clamp(a.y_m, ws.y_min_m, ws.y_max_m);
  a.z_m = clamp(a.z_m, -1e300, ws.z_max_m);
  b.x_m = clamp(b.x_m, -config_.base_range_m, config_.base_range_m);
  b.y_m = clamp(b.y_m, -config_.base_range_m, config_.base_range_m);
  // The lower z limit after the collision check: reaching the table is a collision.

  // Collisions: no part may go below the surface under it.
  const ArmPose old_world = arm_pose();
  ArmPose new_world = to_world(b, a);
  int hit = -1;
  bool by_held = false;
  const double floor_new = floor_z(new_world, &hit, &by_held);
  bool collided = false;
  bool pressed = false;
  if (new_world.z_m < floor_new - kEps) {
    // Pressing a grasped object further onto what it stands on stops the
    // arm but is no crash: the lag and latency carry the arm on a little
    // after the fingers close.
    pressed = by_held && new_world.z_m <= close_z_ + kEps;
    collided = !pressed;
    if (old_world.z_m >= floor_new - kEps) {
      a.z_m = floor_new;  // the descent stops at the surface
    } else {
      // Sideways into something: that part of the motion is not made.
      int old_hit = -1;
      const double floor_old = floor_z(old_world, &old_hit);
      b = base_;
      const double z = std::max(a.z_m, floor_old);
      a = arm_;
      a.z_m = z;
    }
  }
  if (pressed) arm_vel_ = teleop::Twist{};
  if (a.z_m < ws.z_min_m) {  // rounding at the table is not a clamp
    if (a.z_m < ws.z_min_m - kEps) clamped = true;
    a.z_m = ws.z_min_m;
  }
  if (clamped && !clamping_) {
    ++counts_.workspace_clamps;
    record(FaultKind::kWorkspaceLimit, "end effector held at the workspace limit");
  }
  clamping_ = clamped;
  base_ = b;
  arm_ = a;
  move_held(arm_pose());
  check_slip();
  if (slipped_ > 0 && arm_pose().z_m > scene_.objects[static_cast<std::size_t>(slipped_ - 1)].height_m)
    slipped_ = -1;  // the fingers are clear of it

  if (collided) {
    arm_vel_ = base_vel_ = teleop::Twist{};  // stopped by the contact
    ++counts_.collision_ticks;
    if (!colliding_) {
      ++counts_.collisions;
      std::ostringstream m;
      const ArmPose w = arm_pose();
      if (hit > 0)
        m << "collision with object " << hit << " (top at "
          << cm(scene_.objects[static_cast<std::size_t>(hit - 1)].height_m)
          << "): motion stopped at its surface, TCP z " << cm(w.z_m);
      else
        m << "collision with the table: motion stopped at the surface, TCP z " << cm(w.z_m);
      record(FaultKind::kCollision, m.str(), hit);
    }
  }
  colliding_ = collided;
}

// The object the fingers close on: of those within the centring tolerance
// whose sides span the fingertips' height, the one whose centre is nearest;
// else the nearest of all (set_gripper's checks then say why the grasp
// fails). A centre distance alone judged a stacked target's grasp against the
// object it stands on, 1.4 cm away beneath it; a level object farther off than
// the tolerance would turn a grasp too high over the target into "not
// centred" on that other object.
std::pair<int, double> SimWorld::object_at_fingers(const ArmPose& w) const {
  const cv::Point2d tcp(w.x_m, w.y_m);
  std::pair<int, double> nearest{-1, 1e300}, level{-1, 1e300};
  for (std::size_t j = 0; j < scene_.objects.size(); ++j) {
    const double d = cv::norm(centroid(vision::object_outline_world(scene_.objects[j])) - tcp);
    const int id = static_cast<int>(j) + 1;
    if (d < nearest.second) nearest = {id, d};
    const bool spans = w.z_m >= placed_[j].bottom_m - config_.height_tolerance_m &&
                       w.z_m <= scene_.objects[j].height_m + config_.height_tolerance_m;
    if (spans && d <= config_.centre_tolerance_m && d < level.second) level = {id, d};
  }
  return level.first > 0 ? level : nearest;
}

GraspResult SimWorld::set_gripper(bool close) {
  GraspResult r;
  if (close == closed_) {
    r.success = close && held_ > 0;
    r.object_id = held_;
    r.reason = close ? "already closed" : "already open";
    return r;
  }
  if (!close) {
    closed_ = false;
    slipped_ = -1;
    r.object_id = held_;
    drop_held();
    r.success = true;
    return r;
  }

  closed_ = true;
  ++grasps_;
  const ArmPose w = arm_pose();
  const auto [best, best_d] = object_at_fingers(w);
  r.object_id = best;
  auto fail = [&](const std::string& why) {
    r.success = false;
    r.reason = why;
    ++counts_.grasp_failures;
    record(FaultKind::kGraspFailed, "grasp failed: " + why, best);
    return r;
  };
  if (best < 0) return fail("no object in the scene");
  const std::size_t k = static_cast<std::size_t>(best - 1);
  const vision::TabletopObject& o = scene_.objects[k];
  if (best_d > config_.centre_tolerance_m)
    return fail("not centred: nearest object " + std::to_string(best) + " is " + cm(best_d) +
                " from the TCP (tolerance " + cm(config_.centre_tolerance_m) + ")");
  if (o.distractor) return fail("object " + std::to_string(best) + " is flat clutter, not graspable");
  const auto outline = vision::object_outline_world(o);
  const double width = min_width(outline);
  if (width > config_.opening_m)
    return fail("object " + std::to_string(best) + " is " + cm(width) + " across, wider than the opening " +
                cm(config_.opening_m));
  const double mis = grasp_misalignment_rad(o, w.roll_rad);
  if (mis > config_.angle_tolerance_rad)
    return fail("not aligned: closing axis " + deg(mis) + " off the short side of object " + std::to_string(best) +
                " (tolerance " + deg(config_.angle_tolerance_rad) + ")");
  const double gh = grasp_height_m(best);
  if (std::abs(w.z_m - gh) > config_.height_tolerance_m)
    return fail("wrong height: fingertips at " + cm(w.z_m) + ", object " + std::to_string(best) + " grasp height " +
                cm(gh) + " (tolerance " + cm(config_.height_tolerance_m) + ")");
  for (std::size_t j = 0; j < scene_.objects.size(); ++j)
    if (j != k && std::abs(placed_[j].bottom_m - o.height_m) < 1e-6 &&
        polygons_overlap(outline, vision::object_outline_world(scene_.objects[j])))
      return fail("object " + std::to_string(best) + " is covered by object " + std::to_string(j + 1));

  decide_slip(best, best_d, mis, std::abs(w.z_m - gh));
  r.slip_probability = slip_p_;
  held_ = best;
  close_z_ = w.z_m;
  const double c = std::cos(w.roll_rad), s = std::sin(w.roll_rad);
  const double dx = o.x_m - w.x_m, dy = o.y_m - w.y_m;
  attach_.dx = c * dx + s * dy;
  attach_.dy = -s * dx + c * dy;
  attach_.dyaw = o.yaw_rad - w.roll_rad;
  attach_.dz = placed_[k].bottom_m - w.z_m;
  r.success = true;
  return r;
}

// The slip draw of this grasp (seeded by the scene and the attempt): whether,
// and how far into the lift, the object will slip out (SlipModel).
void SimWorld::decide_slip(int id, double centre_error_m, double angle_error_rad, double height_error_m) {
  slip_p_ = slip_probability(config_.slip, centre_error_m, angle_error_rad, height_error_m);
  Rng rng(stream_seed(seed_, kSlipStream, grasps_));
  const bool slips = rng.uniform() < slip_p_;
  slip_lift_m_ = slips ? (1.0 - rng.uniform()) * config_.slip.window_m : -1.0;  // (0, window]
  verified_ = false;
  std::ostringstream why;
  why.precision(3);
  why << "at closing: centring offset " << cm(centre_error_m) << ", angle error " << deg(angle_error_rad)
      << ", height error " << cm(height_error_m) << "; slip probability " << slip_p_;
  slip_why_ = "object " + std::to_string(id) + " slipped out of the fingers during the lift (" + why.str() + ")";
}

void SimWorld::check_slip() {
  if (held_ < 1 || verified_) return;
  const double lift = lift_m();
  if (slip_lift_m_ > 0.0 && lift >= slip_lift_m_) {
    const int id = held_;
    drop_held();
    slipped_ = id;  // it slid out between the fingers: they are still around it
    ++counts_.grasp_failures;
    record(FaultKind::kGraspFailed, "grasp failed: " + slip_why_ + ", " + cm(lift) + " into the lift", id);
    return;
  }
  if (lift >= config_.slip.window_m) verified_ = true;
}

void SimWorld::drop_held() {
  if (held_ > 0) {
    const std::size_t k = static_cast<std::size_t>(held_ - 1);
    const auto outline = vision::object_outline_world(scene_.objects[k]);
    double surface = 0.0;
    for (std::size_t j = 0; j < scene_.objects.size(); ++j)
      if (j != k && scene_.objects[j].height_m > surface && scene_.objects[j].height_m <= placed_[k].bottom_m + kEps &&
          polygons_overlap(outline, vision::object_outline_world(scene_.objects[j])))
        surface = scene_.objects[j].height_m;
    placed_[k].bottom_m = surface;
    scene_.objects[k].height_m = surface + placed_[k].thickness_m;
  }
  held_ = -1;
  verified_ = false;
  slip_lift_m_ = -1.0;
}

void SimWorld::record(FaultKind kind, std::string message, int object_id) {
  faults_.push_back(Fault{kind, std::move(message), object_id, time_s_});
  if (faults_.size() > 1000) faults_.erase(faults_.begin());  // nobody is reading: keep the newest
}

std::vector<Fault> SimWorld::take_faults() {
  std::vector<Fault> out;
  out.swap(faults_);
  return out;
}

}  // namespace vap::sim
