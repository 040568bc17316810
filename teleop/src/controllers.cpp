#include "teleop/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "teleop/safety.hpp"

namespace vap::teleop {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_angle(double rad) {
  double a = std::remainder(rad, 2.0 * kPi);  // [-pi, pi]
  return a;
}

bool finite_all(std::initializer_list<double> values) {
  for (double v : values) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

// Validation helpers: the message names the struct and the key.
class Checker {
 public:
  explicit Checker(std::string owner) : owner_(std::move(owner)) {}
  void positive(const std::string& key, double v, const std::string& why = "") const {
    if (!(std::isfinite(v) && v > 0.0)) fail(key, v, "must be finite and > 0" + why);
  }
  void non_negative(const std::string& key, double v) const {
    if (!(std::isfinite(v) && v >= 0.0)) fail(key, v, "must be finite and >= 0");
  }
  void regions(const std::string& key, const GainRegions& r, const std::string& why = "") const {
    non_negative(key + ".threshold", r.threshold);
    positive(key + ".outer", r.outer, why);
    // A zero inner gain is the thesis's dead band (eq. 4.10, 4.18): the axis
    // would stop anywhere inside the threshold, so it can never reach a
    // tolerance smaller than the threshold. Rejected.
    positive(key + ".inner", r.inner, why);
  }
  void hold_within(const std::string& hold_key, double hold, const std::string& tol_key, double tol) const {
    non_negative(hold_key, hold);
    if (hold > tol) fail(hold_key, hold, "must be <= " + tol_key);
  }

 private:
  [[noreturn]] void fail(const std::string& key, double v, const std::string& what) const {
    std::ostringstream os;
    os << owner_ << '.' << key << ": " << what << " (got " << v << ')';
    throw std::invalid_argument(os.str());
  }
  std::string owner_;
};

// The common proportional form v = limit · gain · e, with |gain · e| capped at
// 1 so one axis alone never asks for more than its limit.
double scaled(double limit, double gain, double error) { return limit * std::clamp(gain * error, -1.0, 1.0); }

}  // namespace

double GainRegions::gain(double error) const { return std::fabs(error) > threshold ? outer : inner; }

// ---------------------------------------------------------------- arm

void ArmControllerConfig::validate() const {
  const Checker c("ArmControllerConfig");
  c.regions("x", x);
  c.regions("y", y, " (a magnitude: the thesis's negative Y gain is a frame sign, already in the camera-frame error)");
  c.regions("z", z);
  c.regions("roll", roll);
  c.positive("v_lim", v_lim);
  c.positive("w_lim", w_lim);
  c.positive("tolerance_m", tolerance_m);
  c.positive("tolerance_rad", tolerance_rad);
  c.hold_within("hold_m", hold_m, "tolerance_m", tolerance_m);
  c.hold_within("hold_rad", hold_rad, "tolerance_rad", tolerance_rad);
}

ArmController::ArmController(ArmControllerConfig config) : config_(config) { config_.validate(); }

// The arm law. Printed (eq. 4.14):
//     <ẋ_arm, ẏ_arm, ż_arm, θ_z> = V_LIM [σ_armX e_x, σ_armY e_y, σ_armZ, σ_θz e_z, e_θz]
// Departure: the bracket is a misprint (five entries for four outputs, σ_armZ
// without its error, σ_θz on e_z, a rate written as the angle θ_z); we
// implement the clean form of eq. 4.25, which repeats the same law:
//     [ẋ_arm, ẏ_arm, ż_arm, θ̇_z] = [σ_armX e_x, σ_armY e_y, σ_armZ e_z, σ_θz e_θz]
// scaled by V_LIM as in 4.14 (4.25 drops V_LIM; the σ values are the same and
// only make sense as fractions of V_LIM, see the header).
//
// Units (eq. 4.10-4.12): the σ are per cm of error. Printed v = V_LIM σ e with
// e in cm; here v = v_lim · (100 σ) · e with e in m, i.e. x: 0.05 /cm -> 5 /m,
// so 0.2 m of X error commands the full 0.40 m/s (as 20 cm did in the thesis)
// and the time constant is 1/(0.40 · 5) = 0.5 s. Literally in metres the
// gains would command 0.05 · 0.2 · 0.40 = 4 mm/s at 20 cm.
//
// eq. 4.10 departure: σ_armX = 0.05 (|e_x| > 5 cm) is zero inside 5 cm, a dead
// band ten times the 5 mm tolerance. We keep the outer gain inside (config
// x.inner, 5 /m); the zero band is the hold band of the whole translation.
//
// eq. 4.11 departure: the Y gains are printed negative (image y against the
// Baxter arm's y). Our error is target − current in the camera frame, where a
// positive ey is reduced by a positive vy, so the gains are stored positive.
// The Y magnitudes (0.01 far, 0.05 near) are kept: lower gain far away, which
// gives 0.4 · 1 · 0.25 = 0.10 m/s just outside 25 cm and the full V_LIM just
// inside (5 /m · 0.25 m = 1.25 → capped). The jump is in magnitude only.
//
// eq. 4.13 departure (the angular gains). Printed: σ_θz = 10.0° (|e_θz| > 15°)
// + 5.0° (|e_θz| <= 15°), times e_θz and V_LIM. Literal readings: (a) 10° as
// the number 10 per degree of error with V_LIM as a rate gives 4 /s, 90° of
// error asks 360 °/s; (b) 10° = 0.1745 as a gain on radians gives a time
// constant of 11.5 s near the target (23 s from 15° to 2°), far slower than
// every translational axis. We read the printed numbers in the form of the
// translational gains, a fraction of the limit per unit of error with the
// degree for the centimetre: 0.10 and 0.05 of w_lim per degree, i.e.
//     ω = w_lim · clamp(g · e_θz, ±1),  g = 0.10/° (outer), 0.05/° (inner)
// With w_lim = 40 °/s (the analogue of 40 cm/s) that is w_lim beyond 10° (so
// the whole outer region runs at w_lim) and 2.0 /s inside 15°: 10° of roll
// error commands 20 °/s. The thesis gives no rotation limit; w_lim is ours.
Twist ArmController::command(const ArmError& e) const {
  Twist t;
  if (!finite_all({e.ex, e.ey, e.ez, e.eroll})) return t;  // never a non-finite command
  const ArmControllerConfig& c = config_;
  const double eroll = wrap_angle(e.eroll);

  const double norm = std::sqrt(e.ex * e.ex + e.ey * e.ey + e.ez * e.ez);
  if (norm > c.hold_m) {
    t.vx = scaled(c.v_lim, c.x.gain(e.ex), e.ex);
    t.vy = scaled(c.v_lim, c.y.gain(e.ey), e.ey);
    t.vz = scaled(c.v_lim, c.z.gain(e.ez), e.ez);
    // As a vector (safety.hpp): the direction, hence every sign, is kept.
    t = clamp_twist(t, c.v_lim, c.w_lim);
  }
  if (std::fabs(eroll) > c.hold_rad) t.wz = scaled(c.w_lim, c.roll.gain(eroll), eroll);
  return t;
}

bool ArmController::converged(const ArmError& e) const {
  if (!finite_all({e.ex, e.ey, e.ez, e.eroll})) return false;
  const double norm = std::sqrt(e.ex * e.ex + e.ey * e.ey + e.ez * e.ez);
  return norm <= config_.tolerance_m && std::fabs(wrap_angle(e.eroll)) <= config_.tolerance_rad;
}

// ---------------------------------------------------------------- base

// The heading proxy. Printed (§4.1.17, eq. 4.19/4.24): Θ is approximated by
// δH, "the difference in distance between y measurements made at the edges of
// the calculated bounding box", and the rate is σ_θ |e_y1 − e_y2|. Departure:
// the absolute value has no sign, so that law turns the same way whichever
// edge is nearer and cannot reduce the error for one of the two signs. We keep
// the sign and turn the difference into an angle with the edges' separation,
// so the gain is per radian and does not depend on the box's width:
//     etheta = atan2(e_y2 − e_y1, separation)    (e_y1 left edge, e_y2 right)
// Geometry: edges at (left, +s/2) and (right, −s/2) in the base frame; the
// surface faces the base squarely when left == right. If the left edge is
// farther (left > right), the base must turn right (clockwise, negative yaw)
// by atan2(left − right, s).
double heading_error_from_edges(double left_m, double right_m, double separation_m) {
  if (!std::isfinite(left_m)) throw std::invalid_argument("heading_error_from_edges: left_m must be finite");
  if (!std::isfinite(right_m)) throw std::invalid_argument("heading_error_from_edges: right_m must be finite");
  if (!(std::isfinite(separation_m) && separation_m > 0.0))
    throw std::invalid_argument("heading_error_from_edges: separation_m must be finite and > 0");
  return std::atan2(right_m - left_m, separation_m);
}

void BaseControllerConfig::validate() const {
  const Checker c("BaseControllerConfig");
  c.regions("forward", forward);
  c.regions("lateral", lateral);
  c.non_negative("lateral_far_distance_m", lateral_far_distance_m);
  c.positive("lateral_far_factor", lateral_far_factor);
  c.positive("lateral_near_factor", lateral_near_factor);
  c.non_negative("lateral_close_distance_m", lateral_close_distance_m);
  // Zero is the thesis's value (eq. 4.17) and is rejected: it leaves a lateral
  // error uncorrected once the base is within lateral_close_distance_m.
  c.positive("lateral_close_factor", lateral_close_factor);
  c.positive("rotation_gain", rotation_gain);
  // rotate_within_m = 0 would never let the base turn.
  c.positive("rotate_within_m", rotate_within_m);
  c.positive("v_lim", v_lim);
  c.positive("w_lim", w_lim);
  c.positive("tolerance_m", tolerance_m);
  c.positive("tolerance_rad", tolerance_rad);
  c.hold_within("hold_m", hold_m, "tolerance_m", tolerance_m);
  c.hold_within("hold_rad", hold_rad, "tolerance_rad", tolerance_rad);
  // The base must be allowed to turn once its translation stops, or a heading
  // error with a held translation is never corrected.
  if (rotate_within_m <= hold_m) throw std::invalid_argument("BaseControllerConfig.rotate_within_m: must be > hold_m");
}

BaseController::BaseController(BaseControllerConfig config) : config_(config) { config_.validate(); }

// The base law. Printed (eq. 4.24):
//     [ẋ, ẏ, θ̇] = [σ_x(e_x, e_y) e_x, σ_y(e_x, e_y) e_y, σ_θ(e_y1, e_y2) |e_y1 − e_y2|]
// in the thesis's axes: e_y is the distance to the target along the camera
// axis (our forward ex, REP 103), e_x the lateral offset (our ey). So:
//
// Forward (thesis y, eq. 4.18): σ_y = 0.25 (|e_y| > 5 cm) V_LIM.
//   Units: 0.25 per cm -> 25 /m: vx = v_lim · 25 · ex, i.e. the full V_LIM
//   beyond 4 cm and a time constant of 0.1 s inside (3.3 ticks at 30 Hz; one
//   tick moves 1/3 of the error, stable with a one-tick delay). Literally per
//   metre it is 0.1 /s: 53 s from 2 m to 1 cm.
//   Departure: zero inside 5 cm (five times the 1 cm tolerance) -> forward.inner
//   = forward.outer; the zero band is the hold band.
//
// Lateral (thesis x, eq. 4.15-4.17):
//   σ_x = [0.5 (e_y > 60 cm) + 0.15 (e_y <= 60 cm)]
//       · [0.015 (|e_x| > 30 cm) + 0.01 (|e_x| <= 30 cm)] · (|e_y| > 25 cm) V_LIM
//   Units: the second bracket per cm -> 1.5 /m and 1.0 /m; the first is a
//   dimensionless factor on the distance to the target. vy = v_lim · f · g · ey:
//   from 0.3 /s (far, large offset) down to 0.06 /s (near, small offset).
//   Departures: (i) e_y > 60 cm is one-sided (the thesis's target is always in
//   front); we test |ex|, so a target behind gets the same factor. (ii) the
//   indicator (|e_y| > 25 cm) of 4.17 stops lateral motion within 25 cm, which
//   leaves any lateral error there for ever; we keep the near factor 0.15 down
//   to zero distance (lateral_close_factor; thesis 0). The thesis's lateral
//   gains are small: near the target the lateral error decays with a time
//   constant of 1/0.06 = 17 s, which sets the base's convergence time.
//
// Rotation (eq. 4.19): σ_θ = 0.15 V_LIM (e_y1 < 25 cm)(e_y2 < 25 cm), times
//   |e_y1 − e_y2|. Departures: (i) signed (see heading_error_from_edges); (ii)
//   units: V_LIM is a speed, the output a rate, and |e_y1 − e_y2| in cm divided
//   by the box's width is the heading in radians, so no reading is literal. As
//   for the arm roll we read 0.15 of the rotation limit per degree of heading
//   error: ω = w_lim · clamp(0.15/° · etheta, ±1) = 6 /s · etheta with the
//   default w_lim (saturated beyond 6.7°). (iii) the gate "both edges within
//   25 cm" is applied as |ex| < rotate_within_m (0.25 m): the edges' distances
//   are the centre's within the box's half-width times the heading.
Twist BaseController::command(const BaseError& e) const {
  Twist t;
  if (!finite_all({e.ex, e.ey, e.etheta})) return t;
  const BaseControllerConfig& c = config_;
  const double etheta = wrap_angle(e.etheta);
  const double distance = std::fabs(e.ex);

  if (std::hypot(e.ex, e.ey) > c.hold_m) {
    t.vx = scaled(c.v_lim, c.forward.gain(e.ex), e.ex);
    const double factor = distance > c.lateral_far_distance_m     ? c.lateral_far_factor
                          : distance > c.lateral_close_distance_m ? c.lateral_near_factor
                                                                  : c.lateral_close_factor;
    t.vy = scaled(c.v_lim, factor * c.lateral.gain(e.ey), e.ey);
    // As a vector (safety.hpp): the direction, hence every sign, is kept.
    t = clamp_twist(t, c.v_lim, c.w_lim);
  }
  if (distance < c.rotate_within_m && std::fabs(etheta) > c.hold_rad) t.wz = scaled(c.w_lim, c.rotation_gain, etheta);
  return t;
}

bool BaseController::converged(const BaseError& e) const {
  if (!finite_all({e.ex, e.ey, e.etheta})) return false;
  return std::hypot(e.ex, e.ey) <= config_.tolerance_m && std::fabs(wrap_angle(e.etheta)) <= config_.tolerance_rad;
}

}  // namespace vap::teleop
