// Sliding-mode controllers for the autonomous modules (thesis
// §4.1.16 eq. 4.10-4.14 and 4.25 for the arm, §4.1.17 eq. 4.15-4.19 and
// 4.24 for the base).
//
// The thesis builds each law from "proportional control regions": per axis, a
// proportional gain chosen by the size of the error (a switching function σ),
// the result scaled by the safety speed V_LIM:  v = V_LIM · σ(e) · e.
//
// Units. Everything here is SI (m, rad, s). The thesis's gains are per
// centimetre of error (σ = 0.05 with e in cm makes 20 cm of error command the
// full V_LIM = 40 cm/s); read with e in metres they would command millimetres
// per second. So every printed translational gain σ is stored here per metre,
// i.e. multiplied by 100 (0.05 /cm -> 5.0 /m), and the law is
//     v = v_lim · gain · e        (gain in 1/m, e in m, v in m/s)
// Angular axes use the same form with the rotation limit w_lim:
//     w = w_lim · gain · e        (gain in 1/rad, e in rad, w in rad/s)
// Each departure from the printed equations is documented in controllers.cpp
// next to the code that replaces it, and summarised at the config fields.
//
// Guarantees (tested in closed loop in tests/teleop/controllers_test.cpp):
//  - sign: every non-zero component has the sign of its error (it reduces it);
//  - limits: ‖(vx, vy, vz)‖ <= v_lim (the translation is scaled as a vector, so
//    its direction is kept) and |wz| <= w_lim;
//  - finite: a non-finite error gives the zero twist;
//  - no chatter: inside the hold band (hold_m on the norm of the translational
//    error, hold_rad on the angle) that part of the command is exactly zero.
//    The band is half the tolerance, so a stopped controller is inside the
//    tolerance with margin; just outside it the law is proportional, so the
//    step from zero is gain·hold (e.g. 5 mm/s for the arm, 0.17 mm per 30 Hz
//    tick), far smaller than the band, and cannot jump across it.
//    Proportional regions reach any band of positive width in bounded time.
//  - region switches change the magnitude of the command, never its sign.
#pragma once

#include "teleop/command.hpp"

namespace vap::teleop {

// One axis's proportional regions: gain = |e| > threshold ? outer : inner.
// Gains are magnitudes (> 0); the sign comes from the error.
struct GainRegions {
  double threshold = 0.0;  // m or rad
  double outer = 0.0;      // 1/m or 1/rad, used when |e| > threshold
  double inner = 0.0;      // 1/m or 1/rad, used when |e| <= threshold
  double gain(double error) const;
};

// ---------------------------------------------------------------- arm (4-DOF)

// target − current, in the arm's camera frame of command.hpp (+x image right,
// +y image down, +z along the optical axis; roll about +z, +x towards +y).
struct ArmError {
  double ex = 0, ey = 0, ez = 0;  // m
  double eroll = 0;               // rad (wrapped to [-pi, pi] by the controller)
};

struct ArmControllerConfig {
  // eq. 4.10: σ_armX = 0.05 (|e_x| > 5 cm). The thesis has no gain inside
  // 5 cm (a 5 cm dead band, ten times the 5 mm tolerance); inner = outer here.
  GainRegions x{0.05, 5.0, 5.0};
  // eq. 4.11: σ_armY = −0.01 (|e_y| > 25 cm) − 0.05 (|e_y| <= 25 cm). Stored as
  // magnitudes: the minus sign maps image y to the Baxter's arm y; our error is
  // already in the camera frame, where +vy reduces a positive ey.
  GainRegions y{0.25, 1.0, 5.0};
  // eq. 4.12: σ_armZ = 0.01 (|e_z| > 25 cm) + 0.05 (|e_z| <= 25 cm).
  GainRegions z{0.25, 1.0, 5.0};
  // eq. 4.13: σ_θz = 10.0° (|e_θz| > 15°) + 5.0° (|e_θz| <= 15°), read as 0.10
  // and 0.05 of w_lim per degree of error (the form of the cm gains, with the
  // degree for the centimetre): 0.10/° = 5.7296/rad, 0.05/° = 2.8648/rad.
  // With the default w_lim this is 2.0 /s inside 15° (the X axis's 2.0 /s) and
  // w_lim outside. See controllers.cpp for the literal readings ruled out.
  GainRegions roll{0.2617993877991494, 5.729577951308232, 2.864788975654116};
  double v_lim = 0.40;                         // m/s, V_LIM ("40 cm/s", §4.1.16)
  double w_lim = 0.6981317007977318;           // rad/s = 40 °/s; not in the thesis (the V_LIM analogue)
  double tolerance_m = 0.005;                  // converged(): ‖(ex, ey, ez)‖ <= tolerance_m
  double tolerance_rad = 0.03490658503988659;  // and |eroll| <= 2°
  double hold_m = 0.0025;                      // command(): zero translation when ‖e‖ <= hold_m
  double hold_rad = 0.017453292519943295;      // zero roll rate when |eroll| <= 1°
  // Throws std::invalid_argument "ArmControllerConfig.<key>: ..." on the first bad key.
  void validate() const;
};

class ArmController {
 public:
  explicit ArmController(ArmControllerConfig config = {});  // validates
  // vx, vy, vz (m/s) and wz (roll rate, rad/s) in the camera frame; wx = wy = 0.
  Twist command(const ArmError& error) const;
  bool converged(const ArmError& error) const;
  const ArmControllerConfig& config() const { return config_; }

 private:
  ArmControllerConfig config_;
};

// --------------------------------------------------------------- base (3-DOF)

// target − current, in the base frame (REP 103: +x forward, +y left, yaw CCW).
struct BaseError {
  double ex = 0, ey = 0;  // m
  double etheta = 0;      // rad (wrapped to [-pi, pi] by the controller)
};

// The thesis's heading proxy δH (§4.1.17): the base's heading error is not
// measured but inferred from the forward distances measured at the two side
// edges of the tracked box's bounding box. With `left_m` (e_y1) the forward
// distance at the box's left edge, `right_m` (e_y2) at its right edge and
// `separation_m` (> 0) the lateral distance between the two edges, the surface
// is squarely faced when they are equal, and the yaw that turns the base to
// face it is
//     etheta = atan2(right_m − left_m, separation_m)
// (left edge farther => turn right, negative yaw). For small angles this is
// (e_y2 − e_y1)/separation, the signed form of the thesis's |e_y1 − e_y2|.
// Distances or distance errors both work (a common stand-off cancels).
// Throws std::invalid_argument if separation_m <= 0 or an input is not finite.
double heading_error_from_edges(double left_m, double right_m, double separation_m);

struct BaseControllerConfig {
  // Thesis axes are swapped relative to REP 103: its e_y is the distance to the
  // target along the camera axis (our forward ex), its e_x the lateral offset
  // (our ey). Names below are ours; the comments give the thesis's.
  //
  // eq. 4.18: σ_y = 0.25 (|e_y| > 5 cm) V_LIM -> forward: 0.25 /cm = 25 /m.
  // The thesis has no gain inside 5 cm (five times the 1 cm tolerance);
  // inner = outer here.
  GainRegions forward{0.05, 25.0, 25.0};
  // eq. 4.16: 0.015 (|e_x| > 30 cm) + 0.01 (|e_x| <= 30 cm) -> lateral, per m.
  GainRegions lateral{0.30, 1.5, 1.0};
  // eq. 4.15: factor 0.5 (e_y > 60 cm) + 0.15 (e_y <= 60 cm), on |ex| here.
  double lateral_far_distance_m = 0.60;
  double lateral_far_factor = 0.5;
  double lateral_near_factor = 0.15;
  // eq. 4.17: (|e_y| > 25 cm): the thesis stops lateral motion within 25 cm of
  // the target, which leaves a lateral error there uncorrected. We keep the
  // near factor down to zero distance (thesis value: 0).
  double lateral_close_distance_m = 0.25;
  double lateral_close_factor = 0.15;
  // eq. 4.19/4.24: σ_θ = 0.15 V_LIM (e_y1 < 25 cm)(e_y2 < 25 cm), times
  // |e_y1 − e_y2|: read as 0.15 of w_lim per degree of heading error
  // (8.5944 /rad, i.e. 6 /s with the default w_lim), signed, applied only
  // while |ex| < rotate_within_m (both edges within 25 cm).
  double rotation_gain = 8.594366926962348;  // 1/rad
  double rotate_within_m = 0.25;
  double v_lim = 0.40;                         // m/s
  double w_lim = 0.6981317007977318;           // rad/s = 40 °/s (not in the thesis)
  double tolerance_m = 0.01;                   // converged(): ‖(ex, ey)‖ <= tolerance_m
  double tolerance_rad = 0.03490658503988659;  // and |etheta| <= 2°
  double hold_m = 0.005;                       // zero translation when ‖(ex, ey)‖ <= hold_m
  double hold_rad = 0.017453292519943295;      // zero yaw rate when |etheta| <= 1°
  // Throws std::invalid_argument "BaseControllerConfig.<key>: ..." on the first bad key.
  void validate() const;
};

class BaseController {
 public:
  explicit BaseController(BaseControllerConfig config = {});  // validates
  // vx, vy (m/s) and wz (yaw rate, rad/s) in the base frame; vz = wx = wy = 0.
  Twist command(const BaseError& error) const;
  bool converged(const BaseError& error) const;
  const BaseControllerConfig& config() const { return config_; }

 private:
  BaseControllerConfig config_;
};

}  // namespace vap::teleop
