#include "vision/grasp.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "vision/depth.hpp"  // mat_type_name

namespace vap::vision {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;
// How much narrower than the chosen box the hull must be across one of its
// edges for that edge to set the grasp (see grasp_box): the 7-sided outline
// there is 4.5% narrower at its least favourable roll; a one-pixel margin
// alone let a half-hidden ellipse's grasp line flip between frames.
constexpr double kLeastWidthMargin = 0.03;
// An outline this close to its fitted ellipse is one (see elliptic_outline).
constexpr double kEllipseIou = 0.95;

// [0, 180)
double mod180(double deg) {
  double a = std::fmod(deg, 180.0);
  if (a < 0.0) a += 180.0;
  if (a >= 180.0) a -= 180.0;
  return a;
}

// Screen angle (counter-clockwise from +x, y up on screen) of an image vector.
double screen_angle_deg(double dx, double dy_image) { return std::atan2(-dy_image, dx) * kRadToDeg; }

double angle_diff180(double a, double b) {
  const double d = mod180(a - b);
  return std::min(d, 180.0 - d);
}

bool finite(const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

// Long-axis angle of a cv::RotatedRect from its corners, screen convention.
double rotated_rect_long_axis_deg(const cv::RotatedRect& r) {
  cv::Point2f p[4];
  r.points(p);
  const cv::Point2f e0 = p[1] - p[0];
  const cv::Point2f e1 = p[2] - p[1];
  const cv::Point2f e = (e0.dot(e0) >= e1.dot(e1)) ? e0 : e1;
  return mod180(screen_angle_deg(e.x, e.y));
}

// The box around `hull` with its sides along unit vector u and its normal,
// corners in order around it; `area` gets its area.
std::array<cv::Point2f, 4> box_along(const std::vector<cv::Point2f>& hull, const cv::Point2d& u, double& area) {
  const cv::Point2d v(-u.y, u.x);
  double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
  for (const cv::Point2d p : hull) {
    umin = std::min(umin, p.dot(u));
    umax = std::max(umax, p.dot(u));
    vmin = std::min(vmin, p.dot(v));
    vmax = std::max(vmax, p.dot(v));
  }
  area = (umax - umin) * (vmax - vmin);
  return {cv::Point2f(u * umin + v * vmin), cv::Point2f(u * umax + v * vmin), cv::Point2f(u * umax + v * vmax),
          cv::Point2f(u * umin + v * vmax)};
}

// Whether the segment a-b lies along one side of a frame of this size (pixel
// centres 0..size-1): a cut by the frame border, not a side of the object.
bool on_frame_border(const cv::Point2f& a, const cv::Point2f& b, const cv::Size& frame) {
  if (frame.width <= 0 || frame.height <= 0) return false;
  const auto at = [](float v, float edge) { return std::abs(v - edge) < 0.5f; };
  const float right = static_cast<float>(frame.width - 1), bottom = static_cast<float>(frame.height - 1);
  return (at(a.x, 0.0f) && at(b.x, 0.0f)) || (at(a.x, right) && at(b.x, right)) || (at(a.y, 0.0f) && at(b.y, 0.0f)) ||
         (at(a.y, bottom) && at(b.y, bottom));
}

// The box around `hull` with one side on the hull edge across which the hull
// is narrowest (rotating calipers on the width, not the area; edges along the
// border of `frame`, when given, are cuts and are passed over); `width` gets
// that least width.
std::array<cv::Point2f, 4> least_width_box(const std::vector<cv::Point2f>& hull, const cv::Size& frame, double& width) {
  width = 1e300;
  cv::Point2d best_u(1.0, 0.0);
  const std::size_t n = hull.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (on_frame_border(hull[i], hull[(i + 1) % n], frame)) continue;
    const cv::Point2d e = cv::Point2d(hull[(i + 1) % n]) - cv::Point2d(hull[i]);
    const double len = std::hypot(e.x, e.y);
    if (len <= 0.0) continue;
    const cv::Point2d u = e / len, v(-u.y, u.x);
    double vmin = 1e300, vmax = -1e300;
    for (const cv::Point2d p : hull) {
      vmin = std::min(vmin, p.dot(v));
      vmax = std::max(vmax, p.dot(v));
    }
    if (vmax - vmin < width) {
      width = vmax - vmin;
      best_u = u;
    }
  }
  double area = 0.0;
  return box_along(hull, best_u, area);
}

// The box to take the grasp from. The minimal box (§4.1.5) is aligned with a
// straight edge of the outline, and for a straight-edged outline it is sharply
// defined: turning it grows its area in proportion to the turn. A rounded
// outline (an ellipse) has no such edge: its enclosing box grows only with the
// square of the turn (2% at 10 deg for a 1.8:1 ellipse), less than the area
// uncertainty of a pixel outline, so the minimal box's orientation is set by
// the pixel staircase (it snaps towards the image axes) and is off by up to
// ~10 deg. The region's principal axis (second moments of the hull, an
// integral over its area) is not. So the box along the principal axis is used
// for an outline that is an ellipse (elliptic_outline), and otherwise unless
// the minimal box is smaller by more than the outline's uncertainty (each
// side known to about a pixel: an area of one pixel times the box's half
// perimeter), i.e. unless an edge really defines the orientation. The area
// test alone did not catch a segmented ellipse: a 6.5 x 3.9 cm one's mask
// (the study's s25 trial 5) had an axis-aligned box 2-4% smaller than the box
// along its axes, 1.2-1.9 times that uncertainty, and its grasp line was
// 6-20 deg off at every view within 20 deg of the image axes.
//
// Then the width: the fingers close across the region's least width (the
// simulator's grasp tests exactly that, and a parallel gripper needs it).
// For a rectangle, the thesis's objects, the minimal box's short side is the
// least width; for an irregular polygon it need not be: a 7-sided outline
// 66 px across its narrowest edge had a minimal box of 82 x 76 px turned
// 32 deg from that edge (the least width 4.5-12.5% below the box's short
// side as it turns).
// So when the hull is narrower, across one of its edges, than the chosen
// box's short side by more than a pixel and kLeastWidthMargin of that side,
// the box along that edge is used. A rounded outline's least width is within
// that of its principal box, so ellipses keep the principal axis. The margin
// is relative because an outline cut by an occluding object or by the frame
// border is a few percent narrower across its straight cut, which is no side
// of the object: with a one-pixel margin the grasp line of a half-hidden
// ellipse flipped by 30 deg from frame to frame and its descent never
// aligned. Edges along the frame border are passed over for the same reason.
// Whether the outline is an ellipse: its hull overlaps the ellipse fitted to
// its points (cv::fitEllipse) by an intersection over union of at least
// kEllipseIou. On vision-eval's 100 uncluttered scenes (imaging height and
// 15 cm lower) the masks' overlap with their fitted ellipse was 0.96-0.98 for
// most ellipses (below for ones cut by the frame or hidden in part),
// 0.87-0.94 for the irregular polygons (1 of 320 above 0.95) and 0.80-0.85
// for boxes. A count of the polygon's corners did not separate them: the
// segmentation rounds corners, so boxes had up to 11 and polygons up to 14.
bool elliptic_outline(const std::vector<cv::Point2f>& points, const std::vector<cv::Point2f>& hull) {
  if (points.size() < 5 || hull.size() < 3) return false;
  const cv::RotatedRect e = cv::fitEllipse(points);
  if (!(std::isfinite(e.size.width) && std::isfinite(e.size.height) && e.size.width > 0.0f && e.size.height > 0.0f))
    return false;
  std::vector<cv::Point2d> ring;
  cv::ellipse2Poly(cv::Point2d(e.center), cv::Size2d(e.size.width / 2.0, e.size.height / 2.0),
                   static_cast<int>(std::lround(e.angle)), 0, 360, 5, ring);
  if (ring.size() > 1 && ring.front() == ring.back()) ring.pop_back();  // ellipse2Poly closes the ring
  std::vector<cv::Point2f> ellipse(ring.begin(), ring.end());
  // cv::intersectConvexConvex finds nothing between rings turning opposite ways.
  if ((cv::contourArea(ellipse, true) > 0.0) != (cv::contourArea(hull, true) > 0.0))
    std::reverse(ellipse.begin(), ellipse.end());
  std::vector<cv::Point2f> both;
  const double inter = cv::intersectConvexConvex(hull, ellipse, both);
  const double uni = cv::contourArea(hull) + cv::contourArea(ellipse) - inter;
  return uni > 0.0 && inter / uni >= kEllipseIou;
}

std::array<cv::Point2f, 4> grasp_box(const std::vector<cv::Point2f>& points, const std::vector<cv::Point2f>& hull,
                                     const std::array<cv::Point2f, 4>& minimal, const cv::Size& frame) {
  if (hull.size() < 3) return minimal;
  const cv::Moments m = cv::moments(hull);
  if (m.m00 <= 0.0) return minimal;
  const double phi = 0.5 * std::atan2(2.0 * m.mu11, m.mu20 - m.mu02);  // principal axis, image frame
  double principal_area = 0.0;
  const std::array<cv::Point2f, 4> principal = box_along(hull, {std::cos(phi), std::sin(phi)}, principal_area);
  const double side_a = cv::norm(minimal[1] - minimal[0]), side_b = cv::norm(minimal[2] - minimal[1]);
  const double uncertainty_px2 = 1.0 * (side_a + side_b);
  // The cheap area test first: the ellipse fit runs per object per frame.
  const bool principal_axis = principal_area - side_a * side_b <= uncertainty_px2 || elliptic_outline(points, hull);
  const std::array<cv::Point2f, 4>& chosen = principal_axis ? principal : minimal;
  const double chosen_short = std::min(cv::norm(chosen[1] - chosen[0]), cv::norm(chosen[2] - chosen[1]));
  double least_width = 0.0;
  const std::array<cv::Point2f, 4> narrowest = least_width_box(hull, frame, least_width);
  const double margin_px = std::max(1.0, kLeastWidthMargin * chosen_short);
  return least_width < chosen_short - margin_px ? narrowest : chosen;
}

GraspPose grasp_from_points(const std::vector<cv::Point2f>& points, const GraspConfig& config, const cv::Size& frame) {
  config.validate();
  if (points.empty()) return GraspPose{};
  for (const auto& p : points) {
    if (!finite(p)) throw std::invalid_argument("grasp: contour has a non-finite point");
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  const std::array<cv::Point2f, 4> minimal = minimal_area_box(hull);
  GraspPose pose = grasp_from_box(grasp_box(points, hull, minimal, frame), config);
  const GraspPose checked = grasp_from_box(minimal, config);  // the cross-check is of the minimal box
  if (checked.valid && !checked.ambiguous) {
    const double long_axis = mod180(checked.angle_deg + 90.0);
    pose.min_area_rect_disagreement_deg = angle_diff180(long_axis, rotated_rect_long_axis_deg(cv::minAreaRect(hull)));
  }
  return pose;
}

}  // namespace

void GraspConfig::validate() const {
  if (!(std::isfinite(square_tolerance) && square_tolerance >= 0.0 && square_tolerance < 1.0)) {
    throw std::invalid_argument("GraspConfig.square_tolerance: must be in [0, 1)");
  }
}

std::array<cv::Point2f, 4> minimal_area_box(const std::vector<cv::Point2f>& points) {
  std::array<cv::Point2f, 4> box{};
  if (points.empty()) return box;
  std::vector<cv::Point2f> hull;
  cv::convexHull(points, hull);
  if (hull.size() == 1) {
    box.fill(hull[0]);
    return box;
  }
  // Rotating calipers: the minimal box has a side collinear with a hull edge.
  double best_area = -1.0;
  const std::size_t n = hull.size();
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Point2d a = hull[i];
    const cv::Point2d b = hull[(i + 1) % n];
    const cv::Point2d e = b - a;
    const double len = std::hypot(e.x, e.y);
    if (len <= 0.0) continue;
    const cv::Point2d u = e / len;
    const cv::Point2d v(-u.y, u.x);
    double umin = 1e300;
    double umax = -1e300;
    double vmin = 1e300;
    double vmax = -1e300;
    for (const auto& pf : hull) {
      const cv::Point2d p = pf;
      const double pu = p.dot(u);
      const double pv = p.dot(v);
      umin = std::min(umin, pu);
      umax = std::max(umax, pu);
      vmin = std::min(vmin, pv);
      vmax = std::max(vmax, pv);
    }
    const double area = (umax - umin) * (vmax - vmin);
    if (best_area < 0.0 || area < best_area * (1.0 - 1e-12)) {
      best_area = area;
      box[0] = cv::Point2f(u * umin + v * vmin);
      box[1] = cv::Point2f(u * umax + v * vmin);
      box[2] = cv::Point2f(u * umax + v * vmax);
      box[3] = cv::Point2f(u * umin + v * vmax);
    }
  }
  return box;
}

// Eq. 4.3-4.9. Notation of fig. 4.7: the axis-aligned box spans x in
// [P1, P3], y in [q1, q4] (image y down). The minimal box touches it at four
// vertices: the top one (x1, q1), the right one (P3, y2), the bottom one
// (x3, q4) and the left one (P1, y4).
//   w = sqrt((x1-P1)^2 + (q4-y2)^2)      (4.3)  edge left -> top vertex
//   h = sqrt((x3-P1)^2 + (q4-y4)^2)      (4.4)  edge left -> bottom vertex
//   A_bb = (P3-P1)(q4-q1), A_ob = w h    (4.5, 4.6)
//   A_bb - A_ob = (h^2 + w^2) sin(2 theta) / 2                (4.7, 4.8)
//   theta = 1/2 asin(2 (A_bb - A_ob) / (h^2 + w^2))            (4.9)
// Notes on the equations:
// - (4.3) uses (q4 - y2) where the edge's own vertical leg is (y4 - q1); the
//   two are equal for a rectangle (central symmetry), so it is correct as
//   printed, not a misprint.
// - (4.9) gives theta only in [0, 45] deg: asin folds theta and 90 - theta
//   together, and the area difference cannot tell the rotation sense. It is
//   also ill-conditioned near 45 deg. So the angle used here is the same
//   rotation taken from the same contact terms with atan2:
//   theta_w = atan2(q4 - y2, x1 - P1) in [0, 90), the screen angle of the w
//   edge (it rises to the right on screen). fold(theta_w) = eq. 4.9's theta,
//   which is kept in thesis_theta_deg. The long axis is the w edge if w >= h,
//   else the h edge (theta_w - 90); the fingers close perpendicular to it,
//   along the short edge, per the contract in grasp.hpp.
GraspPose grasp_from_box(const std::array<cv::Point2f, 4>& corners, const GraspConfig& config) {
  config.validate();
  GraspPose pose;
  for (const auto& c : corners) {
    if (!finite(c)) return pose;
  }
  pose.valid = true;
  pose.corners = corners;
  cv::Point2d center(0.0, 0.0);
  for (const auto& c : corners) center += cv::Point2d(c) * 0.25;
  pose.center = cv::Point2f(center);

  // Left contact vertex: least x, ties least y (so the w edge is in [0, 90)).
  int l = 0;
  for (int i = 1; i < 4; ++i) {
    const auto& c = corners[static_cast<std::size_t>(i)];
    const auto& b = corners[static_cast<std::size_t>(l)];
    if (c.x < b.x || (c.x == b.x && c.y < b.y)) l = i;
  }
  const cv::Point2d L = corners[static_cast<std::size_t>(l)];
  const cv::Point2d na = corners[static_cast<std::size_t>((l + 1) % 4)];
  const cv::Point2d nb = corners[static_cast<std::size_t>((l + 3) % 4)];
  const cv::Point2d R = corners[static_cast<std::size_t>((l + 2) % 4)];
  // Of the two neighbours of L, the top contact is the one at the larger
  // screen angle, the other the bottom contact.
  const bool a_is_top = screen_angle_deg(na.x - L.x, na.y - L.y) >= screen_angle_deg(nb.x - L.x, nb.y - L.y);
  const cv::Point2d T = a_is_top ? na : nb;
  const cv::Point2d B = a_is_top ? nb : na;

  double P1 = L.x;
  double P3 = L.x;
  double q1 = L.y;
  double q4 = L.y;
  for (const auto& c : corners) {
    P1 = std::min(P1, static_cast<double>(c.x));
    P3 = std::max(P3, static_cast<double>(c.x));
    q1 = std::min(q1, static_cast<double>(c.y));
    q4 = std::max(q4, static_cast<double>(c.y));
  }
  const double x1 = T.x;
  const double y2 = R.y;
  const double x3 = B.x;
  const double y4 = L.y;
  const double w = std::hypot(x1 - P1, q4 - y2);  // (4.3)
  const double h = std::hypot(x3 - P1, q4 - y4);  // (4.4)
  const double a_bb = (P3 - P1) * (q4 - q1);      // (4.5)
  const double a_ob = w * h;                      // (4.6)
  const double ww_hh = w * w + h * h;
  if (ww_hh > 0.0) {
    const double s = std::clamp(2.0 * (a_bb - a_ob) / ww_hh, 0.0, 1.0);
    pose.thesis_theta_deg = 0.5 * std::asin(s) * kRadToDeg;  // (4.9)
  }
  pose.long_side_px = std::max(w, h);
  pose.short_side_px = std::min(w, h);

  if (pose.long_side_px <= 0.0) {  // a single point: no orientation
    pose.ambiguous = true;
    return pose;
  }
  double long_axis = 0.0;
  if (pose.short_side_px <= 1e-9 * pose.long_side_px) {
    // Degenerate box (a segment): one of L's edges has zero length and no
    // direction; the long axis is the other one.
    const cv::Point2d e = (w >= h) ? (T - L) : (B - L);
    long_axis = mod180(screen_angle_deg(e.x, e.y));
  } else {
    const double theta_w = std::atan2(q4 - y2, x1 - P1) * kRadToDeg;  // [0, 90]
    long_axis = mod180(w >= h ? theta_w : theta_w - 90.0);
  }
  if (pose.long_side_px - pose.short_side_px <= config.square_tolerance * pose.long_side_px) {
    pose.ambiguous = true;
    pose.angle_deg = std::fmod(long_axis, 90.0);  // the box edge in [0, 90)
    if (pose.angle_deg < 0.0) pose.angle_deg += 90.0;
    return pose;
  }
  pose.angle_deg = mod180(long_axis + 90.0);
  return pose;
}

GraspPose grasp_from_contour(const std::vector<cv::Point2f>& contour, const GraspConfig& config,
                             const cv::Size& frame) {
  return grasp_from_points(contour, config, frame);
}

GraspPose grasp_from_contour(const std::vector<cv::Point>& contour, const GraspConfig& config, const cv::Size& frame) {
  std::vector<cv::Point2f> pts(contour.begin(), contour.end());
  return grasp_from_points(pts, config, frame);
}

GraspPose grasp_from_mask(const cv::Mat& mask, const GraspConfig& config) {
  config.validate();
  if (mask.empty()) throw std::invalid_argument("grasp: empty mask");
  if (mask.type() != CV_8UC1) {
    throw std::invalid_argument("grasp: unsupported mask type " + mat_type_name(mask.type()) + " (expected CV_8UC1)");
  }
  // The hull of the region is the hull of each row's extreme pixels.
  std::vector<cv::Point2f> pts;
  for (int y = 0; y < mask.rows; ++y) {
    const uchar* row = mask.ptr<uchar>(y);
    int first = -1;
    int last = -1;
    for (int x = 0; x < mask.cols; ++x) {
      if (row[x] != 0) {
        if (first < 0) first = x;
        last = x;
      }
    }
    if (first < 0) continue;
    pts.emplace_back(static_cast<float>(first), static_cast<float>(y));
    if (last != first) pts.emplace_back(static_cast<float>(last), static_cast<float>(y));
  }
  return grasp_from_points(pts, config, mask.size());
}

}  // namespace vap::vision
