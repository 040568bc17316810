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

}  // namespace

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
  load_scene(config_.cluttered ? vision::make_cluttered_scene(seed) : vision::make_uncluttered_scene(seed));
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
  arm_cmd_ = base_cmd_ = teleop::Twist{};
  closed_ = false;
  held_ = -1;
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
    arm_cmd_ = t;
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
  arm_cmd_ = t;
  return t;
}

teleop::Twist SimWorld::set_base_command(const teleop::Twist& in) {
  teleop::Twist t;
  if (!finite(in)) {
    record(FaultKind::kSpeedLimit, "base command not finite: ignored (zero)");
    ++counts_.speed_clamps;
    base_cmd_ = t;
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
  base_cmd_ = t;
  return t;
}

void SimWorld::zero_commands() { arm_cmd_ = base_cmd_ = teleop::Twist{}; }

ArmPose SimWorld::to_world(const BasePose& b, const ArmPose& a) const {
  const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
  return {b.x_m + c * a.x_m - s * a.y_m, b.y_m + s * a.x_m + c * a.y_m, a.z_m, wrap_pi(b.yaw_rad + a.roll_rad)};
}

ArmPose SimWorld::arm_pose() const { return to_world(base_, arm_); }

vision::CameraPose SimWorld::camera_pose() const {
  const ArmPose w = arm_pose();
  return {w.x_m, w.y_m, w.z_m + config_.camera_offset_m, w.roll_rad};
}

double SimWorld::object_bottom_m(int id) const {
  if (id < 1 || id > static_cast<int>(placed_.size()))
    throw std::out_of_range("SimWorld: no object " + std::to_string(id));
  return placed_[static_cast<std::size_t>(id - 1)].bottom_m;
}

double SimWorld::grasp_height_m(int id) const {
  const double bottom = object_bottom_m(id);
  return bottom + placed_[static_cast<std::size_t>(id - 1)].thickness_m / 2.0;
}

double SimWorld::floor_z(const ArmPose& w, int* hit) const {
  const cv::Point2d tcp(w.x_m, w.y_m);
  const cv::Point2d u(std::cos(w.roll_rad), std::sin(w.roll_rad));  // closing axis = image +x
  std::vector<std::vector<cv::Point2d>> outlines(scene_.objects.size());
  for (std::size_t j = 0; j < scene_.objects.size(); ++j)
    if (static_cast<int>(j) + 1 != held_) outlines[j] = vision::object_outline_world(scene_.objects[j]);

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
    consider(s, attach_.dz, sid);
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
}

void SimWorld::step(double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) throw std::invalid_argument("SimWorld::step: dt must be positive");
  time_s_ += dt;

  // Base (REP 103, its own frame).
  BasePose b = base_;
  {
    const double c = std::cos(b.yaw_rad), s = std::sin(b.yaw_rad);
    b.x_m += (c * base_cmd_.vx - s * base_cmd_.vy) * dt;
    b.y_m += (s * base_cmd_.vx + c * base_cmd_.vy) * dt;
    b.yaw_rad = wrap_pi(b.yaw_rad + base_cmd_.wz * dt);
  }
  // Arm: camera-frame twist at the current roll, in the base frame.
  ArmPose a = arm_;
  {
    const double c = std::cos(a.roll_rad), s = std::sin(a.roll_rad);
    a.x_m += (c * arm_cmd_.vx + s * arm_cmd_.vy) * dt;
    a.y_m += (s * arm_cmd_.vx - c * arm_cmd_.vy) * dt;
    a.z_m -= arm_cmd_.vz * dt;
    a.roll_rad = wrap_pi(a.roll_rad - arm_cmd_.wz * dt);
  }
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
  const double floor_new = floor_z(new_world, &hit);
  bool collided = false;
  if (new_world.z_m < floor_new - kEps) {
    collided = true;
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

  if (collided) {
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

GraspResult SimWorld::set_gripper(bool close) {
  GraspResult r;
  if (close == closed_) {
    r.success = close && held_ > 0;
    r.object_id = held_;
    r.reason = close ? "already closed" : "already open";
    return r;
  }
  if (!close) {
    // Release: the object drops onto the surface below it.
    closed_ = false;
    if (held_ > 0) {
      const std::size_t k = static_cast<std::size_t>(held_ - 1);
      const auto outline = vision::object_outline_world(scene_.objects[k]);
      double surface = 0.0;
      for (std::size_t j = 0; j < scene_.objects.size(); ++j)
        if (j != k && scene_.objects[j].height_m > surface &&
            scene_.objects[j].height_m <= placed_[k].bottom_m + kEps &&
            polygons_overlap(outline, vision::object_outline_world(scene_.objects[j])))
          surface = scene_.objects[j].height_m;
      placed_[k].bottom_m = surface;
      scene_.objects[k].height_m = surface + placed_[k].thickness_m;
      r.object_id = held_;
      held_ = -1;
    }
    r.success = true;
    return r;
  }

  closed_ = true;
  const ArmPose w = arm_pose();
  const cv::Point2d tcp(w.x_m, w.y_m);
  // Nearest pickable-looking object by centre distance.
  int best = -1;
  double best_d = 1e300;
  for (std::size_t j = 0; j < scene_.objects.size(); ++j) {
    const double d = cv::norm(centroid(vision::object_outline_world(scene_.objects[j])) - tcp);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(j) + 1;
    }
  }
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

  held_ = best;
  const double c = std::cos(w.roll_rad), s = std::sin(w.roll_rad);
  const double dx = o.x_m - w.x_m, dy = o.y_m - w.y_m;
  attach_.dx = c * dx + s * dy;
  attach_.dy = -s * dx + c * dy;
  attach_.dyaw = o.yaw_rad - w.roll_rad;
  attach_.dz = placed_[k].bottom_m - w.z_m;
  r.success = true;
  return r;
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
