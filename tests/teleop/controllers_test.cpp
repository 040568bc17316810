// Sliding-mode controllers: region switches, signs,
// limits, config validation, and closed loop with a kinematic plant.
#include "teleop/controllers.hpp"

#include <gtest/gtest.h>

#include <cctype>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace vap::teleop {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kEps = 1e-12;

double wrap(double a) { return std::remainder(a, 2.0 * kPi); }
double tnorm(const Twist& t) { return std::sqrt(t.vx * t.vx + t.vy * t.vy + t.vz * t.vz); }

template <typename Config>
std::string validation_message(const Config& c) {
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// ------------------------------------------------------------------ arm units

TEST(ArmController, DefaultsAreTheThesisConstantsInSi) {
  const ArmControllerConfig c;
  EXPECT_DOUBLE_EQ(c.v_lim, 0.40);
  EXPECT_DOUBLE_EQ(c.x.threshold, 0.05);
  EXPECT_DOUBLE_EQ(c.x.outer, 0.05 * 100);  // 0.05 per cm
  EXPECT_DOUBLE_EQ(c.y.threshold, 0.25);
  EXPECT_DOUBLE_EQ(c.y.outer, 0.01 * 100);
  EXPECT_DOUBLE_EQ(c.y.inner, 0.05 * 100);
  EXPECT_DOUBLE_EQ(c.z.outer, 0.01 * 100);
  EXPECT_DOUBLE_EQ(c.z.inner, 0.05 * 100);
  EXPECT_NEAR(c.roll.threshold, 15 * kDeg, kEps);
  EXPECT_NEAR(c.roll.outer, 0.10 / kDeg, 1e-9);
  EXPECT_NEAR(c.roll.inner, 0.05 / kDeg, 1e-9);
  EXPECT_NO_THROW(c.validate());
}

TEST(ArmController, XRegion) {
  const ArmController ctl;
  // Thesis: 20 cm of error commands the full V_LIM; 10 cm half of it.
  EXPECT_NEAR(ctl.command({0.10, 0, 0, 0}).vx, 0.20, kEps);
  EXPECT_NEAR(ctl.command({0.20, 0, 0, 0}).vx, 0.40, kEps);
  // Inside 5 cm the thesis has no gain; here the same gain continues.
  EXPECT_NEAR(ctl.command({0.02, 0, 0, 0}).vx, 0.4 * 5.0 * 0.02, kEps);
}

TEST(ArmController, YRegionSwitchAt25cm) {
  const ArmController ctl;
  EXPECT_NEAR(ctl.command({0, 0.30, 0, 0}).vy, 0.4 * 1.0 * 0.30, kEps);  // outer: 0.01 /cm
  EXPECT_NEAR(ctl.command({0, 0.26, 0, 0}).vy, 0.4 * 1.0 * 0.26, kEps);
  EXPECT_NEAR(ctl.command({0, 0.25, 0, 0}).vy, 0.40, kEps);  // inner: 0.05 /cm, capped
  EXPECT_NEAR(ctl.command({0, 0.10, 0, 0}).vy, 0.4 * 5.0 * 0.10, kEps);
  EXPECT_NEAR(ctl.command({0, 0.05, 0, 0}).vy, 0.4 * 5.0 * 0.05, kEps);  // inner, unsaturated
}

TEST(ArmController, ZRegionSwitchAt25cm) {
  const ArmController ctl;
  EXPECT_NEAR(ctl.command({0, 0, 0.40, 0}).vz, 0.4 * 1.0 * 0.40, kEps);
  EXPECT_NEAR(ctl.command({0, 0, 0.05, 0}).vz, 0.4 * 5.0 * 0.05, kEps);
}

TEST(ArmController, RollRegionSwitchAt15Degrees) {
  const ArmController ctl;
  const double w = ctl.config().w_lim;
  EXPECT_NEAR(ctl.command({0, 0, 0, 10 * kDeg}).wz, 0.5 * w, 1e-9);  // 0.05 of w_lim per degree
  EXPECT_NEAR(ctl.command({0, 0, 0, 5 * kDeg}).wz, 0.25 * w, 1e-9);
  EXPECT_NEAR(ctl.command({0, 0, 0, 15 * kDeg}).wz, 0.75 * w, 1e-9);  // still inner at 15°
  EXPECT_NEAR(ctl.command({0, 0, 0, 16 * kDeg}).wz, w, 1e-9);         // outer 0.10/°: saturated
  EXPECT_NEAR(ctl.command({0, 0, 0, 80 * kDeg}).wz, w, 1e-9);
}

TEST(ArmController, EverySignReducesTheError) {
  const ArmController ctl;
  // Magnitudes outside the hold bands (2.5 mm, 1 deg) and across every region.
  for (double m : {0.003, 0.03, 0.1, 0.3, 1.0, 3.0}) {
    for (double s : {1.0, -1.0}) {
      EXPECT_GT(s * ctl.command({s * m, 0, 0, 0}).vx, 0.0) << m;
      // +ey (target lower in the image) -> +vy: no thesis minus sign.
      EXPECT_GT(s * ctl.command({0, s * m, 0, 0}).vy, 0.0) << m;
      EXPECT_GT(s * ctl.command({0, 0, s * m, 0}).vz, 0.0) << m;
      EXPECT_GT(s * ctl.command({0, 0, 0, s * std::max(m, 0.02)}).wz, 0.0) << m;
    }
  }
  // Roll error is wrapped: 350° is −10°.
  EXPECT_NEAR(ctl.command({0, 0, 0, 350 * kDeg}).wz, ctl.command({0, 0, 0, -10 * kDeg}).wz, 1e-9);
}

TEST(ArmController, HoldBandIsZeroAndTheStepOutOfItIsSmall) {
  const ArmController ctl;
  const auto& c = ctl.config();
  EXPECT_TRUE(ctl.command({0.001, -0.001, 0.001, 0.5 * kDeg}).is_zero());
  EXPECT_TRUE(ctl.command({0, 0, 0, 0}).is_zero());
  const Twist just_out = ctl.command({c.hold_m * 1.01, 0, 0, 0});
  EXPECT_GT(just_out.vx, 0.0);
  EXPECT_LT(just_out.vx / 30.0, c.hold_m);  // one 30 Hz tick cannot jump across the band
  const Twist roll_out = ctl.command({0, 0, 0, c.hold_rad * 1.01});
  EXPECT_GT(roll_out.wz, 0.0);
  EXPECT_LT(roll_out.wz / 30.0, c.hold_rad);
}

TEST(ArmController, NeverAboveTheLimitsAndAlwaysFinite) {
  const ArmController ctl;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> big(-5.0, 5.0);
  for (int i = 0; i < 10000; ++i) {
    const ArmError e{big(rng), big(rng), big(rng), big(rng)};
    const Twist t = ctl.command(e);
    ASSERT_LE(tnorm(t), ctl.config().v_lim * (1 + kEps));
    ASSERT_LE(std::fabs(t.wz), ctl.config().w_lim * (1 + kEps));
    ASSERT_EQ(t.wx, 0.0);
    ASSERT_EQ(t.wy, 0.0);
    // Norm scaling keeps the direction: every component keeps its error's sign.
    if (t.vx != 0) {
      ASSERT_GT(t.vx * e.ex, 0.0);
    }
    if (t.vy != 0) {
      ASSERT_GT(t.vy * e.ey, 0.0);
    }
    if (t.vz != 0) {
      ASSERT_GT(t.vz * e.ez, 0.0);
    }
  }
  // All three axes saturated at once: the vector, not each axis, is limited.
  const Twist t = ctl.command({1, 1, 1, 0});
  EXPECT_NEAR(tnorm(t), 0.40, 1e-12);
  EXPECT_NEAR(t.vx, 0.40 / std::sqrt(3.0), 1e-12);
  const double nan = std::nan("");
  EXPECT_TRUE(ctl.command({nan, 0, 0, 0}).is_zero());
  EXPECT_TRUE(ctl.command({0, 0, 0, INFINITY}).is_zero());
  EXPECT_FALSE(ctl.converged({nan, 0, 0, 0}));
}

TEST(ArmController, Converged) {
  const ArmController ctl;
  EXPECT_TRUE(ctl.converged({0.003, 0.003, 0.0, 1.9 * kDeg}));
  EXPECT_FALSE(ctl.converged({0.003, 0.003, 0.003, 0.0}));  // norm 5.2 mm
  EXPECT_FALSE(ctl.converged({0.0, 0.0, 0.0, 2.1 * kDeg}));
  EXPECT_TRUE(ctl.converged({0, 0, 0, 359 * kDeg}));  // wrapped: −1°
}

TEST(ArmController, ValidationNamesTheKey) {
  struct Case {
    const char* key;
    void (*mutate)(ArmControllerConfig&);
  };
  const Case cases[] = {
      {"ArmControllerConfig.x.inner", [](ArmControllerConfig& c) { c.x.inner = 0; }},            // thesis dead band
      {"ArmControllerConfig.y.outer", [](ArmControllerConfig& c) { c.y.outer = -0.01 * 100; }},  // thesis sign
      {"ArmControllerConfig.y.inner", [](ArmControllerConfig& c) { c.y.inner = -5; }},
      {"ArmControllerConfig.z.threshold", [](ArmControllerConfig& c) { c.z.threshold = -1; }},
      {"ArmControllerConfig.roll.outer", [](ArmControllerConfig& c) { c.roll.outer = std::nan(""); }},
      {"ArmControllerConfig.v_lim", [](ArmControllerConfig& c) { c.v_lim = 0; }},
      {"ArmControllerConfig.w_lim", [](ArmControllerConfig& c) { c.w_lim = INFINITY; }},
      {"ArmControllerConfig.tolerance_m", [](ArmControllerConfig& c) { c.tolerance_m = 0; }},
      {"ArmControllerConfig.tolerance_rad", [](ArmControllerConfig& c) { c.tolerance_rad = -1; }},
      {"ArmControllerConfig.hold_m", [](ArmControllerConfig& c) { c.hold_m = 0.01; }},  // > tolerance
      {"ArmControllerConfig.hold_rad", [](ArmControllerConfig& c) { c.hold_rad = -0.1; }},
  };
  for (const Case& k : cases) {
    ArmControllerConfig c;
    k.mutate(c);
    const std::string msg = validation_message(c);
    EXPECT_NE(msg.find(std::string(k.key) + ":"), std::string::npos) << k.key << " -> " << msg;
    EXPECT_THROW(ArmController{c}, std::invalid_argument) << k.key;
  }
}

// ----------------------------------------------------------------- base units

TEST(BaseController, DefaultsAreTheThesisConstantsInSi) {
  const BaseControllerConfig c;
  EXPECT_DOUBLE_EQ(c.v_lim, 0.40);
  EXPECT_DOUBLE_EQ(c.forward.threshold, 0.05);
  EXPECT_DOUBLE_EQ(c.forward.outer, 0.25 * 100);
  EXPECT_DOUBLE_EQ(c.lateral.threshold, 0.30);
  EXPECT_DOUBLE_EQ(c.lateral.outer, 0.015 * 100);
  EXPECT_DOUBLE_EQ(c.lateral.inner, 0.01 * 100);
  EXPECT_DOUBLE_EQ(c.lateral_far_distance_m, 0.60);
  EXPECT_DOUBLE_EQ(c.lateral_far_factor, 0.5);
  EXPECT_DOUBLE_EQ(c.lateral_near_factor, 0.15);
  EXPECT_DOUBLE_EQ(c.lateral_close_distance_m, 0.25);
  EXPECT_NEAR(c.rotation_gain, 0.15 / kDeg, 1e-9);
  EXPECT_DOUBLE_EQ(c.rotate_within_m, 0.25);
  EXPECT_NO_THROW(c.validate());
}

TEST(BaseController, ForwardRegion) {
  const BaseController ctl;
  EXPECT_NEAR(ctl.command({0.03, 0, 0}).vx, 0.4 * 25 * 0.03, kEps);  // inside the thesis's 5 cm: same gain
  EXPECT_NEAR(ctl.command({0.10, 0, 0}).vx, 0.40, kEps);             // 0.25 /cm: saturated beyond 4 cm
  EXPECT_NEAR(ctl.command({-1.0, 0, 0}).vx, -0.40, kEps);
}

// The lateral gain is read through vy / vx, which the vector limit does not
// change: vx before the limit is v_lim · sign(ex) · min(1, 25 |ex|), and
// vy before it is v_lim · f · g · ey (f the distance factor, g the offset gain).
TEST(BaseController, LateralRegionsSwitchOnDistanceAndOffset) {
  const BaseController ctl;
  auto lateral_gain = [&](double ex, double ey) {
    const Twist t = ctl.command({ex, ey, 0});
    const double fwd = std::min(1.0, 25.0 * std::fabs(ex));  // |vx| / v_lim before the vector limit
    // Undo the vector limit: vy_raw / vx_raw = vy / vx.
    const double vy_raw = t.vy / t.vx * (ex > 0 ? 1 : -1) * fwd * 0.4;
    return vy_raw / (0.4 * ey);
  };
  EXPECT_NEAR(lateral_gain(1.0, 0.10), 0.5 * 1.0, 1e-9);    // far (> 60 cm), small offset
  EXPECT_NEAR(lateral_gain(1.0, 0.50), 0.5 * 1.5, 1e-9);    // far, large offset (> 30 cm)
  EXPECT_NEAR(lateral_gain(0.40, 0.10), 0.15 * 1.0, 1e-9);  // near (25-60 cm)
  EXPECT_NEAR(lateral_gain(0.40, 0.50), 0.15 * 1.5, 1e-9);
  // Close (< 25 cm): the thesis stops lateral motion; here the near factor goes on.
  EXPECT_NEAR(ctl.command({0, 0.10, 0}).vy, 0.4 * 0.15 * 1.0 * 0.10, kEps);
  EXPECT_NEAR(ctl.command({0.02, 0.10, 0}).vy, 0.4 * 0.15 * 1.0 * 0.10, kEps);
  EXPECT_NEAR(ctl.command({-1.0, 0.10, 0}).vy / -ctl.command({-1.0, 0.10, 0}).vx, 0.5 * 0.10 / 1.0, 1e-9);
}

TEST(BaseController, RotationOnlyWithin25cmAndSigned) {
  const BaseController ctl;
  const double w = ctl.config().w_lim;
  EXPECT_EQ(ctl.command({0.30, 0, 30 * kDeg}).wz, 0.0);  // edges not yet within 25 cm
  EXPECT_NEAR(ctl.command({0.20, 0, 30 * kDeg}).wz, w, 1e-9);
  EXPECT_NEAR(ctl.command({0.0, 0, -30 * kDeg}).wz, -w, 1e-9);     // the thesis's |.| would turn +
  EXPECT_NEAR(ctl.command({0.0, 0, 4 * kDeg}).wz, 0.6 * w, 1e-9);  // 0.15 of w_lim per degree
  EXPECT_NEAR(ctl.command({0.0, 0, -2 * kDeg}).wz, -0.3 * w, 1e-9);
  EXPECT_EQ(ctl.command({0.0, 0, 0.5 * kDeg}).wz, 0.0);  // hold band
}

TEST(BaseController, EverySignReducesTheError) {
  const BaseController ctl;
  // Magnitudes outside the hold bands (5 mm, 1 deg) and across every region.
  for (double m : {0.006, 0.03, 0.1, 0.3, 1.0, 3.0}) {
    for (double s : {1.0, -1.0}) {
      EXPECT_GT(s * ctl.command({s * m, 0, 0}).vx, 0.0) << m;
      EXPECT_GT(s * ctl.command({0, s * m, 0}).vy, 0.0) << m;                  // target to the left -> +vy
      EXPECT_GT(s * ctl.command({0.1, s * m, 0}).vy, 0.0) << m;                // close region
      EXPECT_GT(s * ctl.command({0.4, s * m, 0}).vy, 0.0) << m;                // near region
      EXPECT_GT(s * ctl.command({-1.0, s * m, 0}).vy, 0.0) << m;               // far, target behind
      EXPECT_GT(s * ctl.command({0, 0, s * std::max(m, 0.02)}).wz, 0.0) << m;  // CCW error -> +wz
    }
  }
}

TEST(BaseController, HeadingProxyFromEdges) {
  // A surface seen head on: equal edge distances.
  EXPECT_DOUBLE_EQ(heading_error_from_edges(1.0, 1.0, 0.4), 0.0);
  // Left edge farther: turn right (negative yaw).
  EXPECT_LT(heading_error_from_edges(1.1, 1.0, 0.4), 0.0);
  EXPECT_GT(heading_error_from_edges(1.0, 1.1, 0.4), 0.0);
  // Geometry: a surface through (d, 0) whose normal is at angle phi from the
  // base's −x; edges at lateral ±s/2. Turning by the proxy faces it squarely.
  for (double phi : {-40.0, -10.0, 5.0, 30.0}) {
    const double p = phi * kDeg, d = 1.5, s = 0.4;
    // Points on the surface: (d, 0) + u (−sin p, cos p); at lateral y = ±s/2.
    const double u_left = (s / 2) / std::cos(p), u_right = (-s / 2) / std::cos(p);
    const double left = d - u_left * std::sin(p), right = d - u_right * std::sin(p);
    const double sep = s;  // lateral separation of the two edges in the base frame
    const double eth = heading_error_from_edges(left, right, sep);
    // Rotate the surface direction by −eth (base turns by eth): it must be along +y.
    const double dir = std::atan2(std::cos(p), -std::sin(p)) - eth;
    EXPECT_NEAR(wrap(dir - kPi / 2), 0.0, 1e-9) << phi;
  }
  // Distance errors with a common stand-off give the same angle.
  EXPECT_DOUBLE_EQ(heading_error_from_edges(0.6, 0.5, 0.3), heading_error_from_edges(0.1, 0.0, 0.3));
  EXPECT_THROW(heading_error_from_edges(1, 1, 0), std::invalid_argument);
  EXPECT_THROW(heading_error_from_edges(std::nan(""), 1, 0.3), std::invalid_argument);
  try {
    heading_error_from_edges(1, 1, -0.2);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("separation_m"), std::string::npos);
  }
}

TEST(BaseController, NeverAboveTheLimitsAndAlwaysFinite) {
  const BaseController ctl;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> big(-10.0, 10.0);
  for (int i = 0; i < 10000; ++i) {
    const BaseError e{big(rng), big(rng), big(rng)};
    const Twist t = ctl.command(e);
    ASSERT_LE(tnorm(t), ctl.config().v_lim * (1 + kEps));
    ASSERT_LE(std::fabs(t.wz), ctl.config().w_lim * (1 + kEps));
    ASSERT_EQ(t.vz, 0.0);
    if (t.vx != 0) {
      ASSERT_GT(t.vx * e.ex, 0.0);
    }
    if (t.vy != 0) {
      ASSERT_GT(t.vy * e.ey, 0.0);
    }
    if (t.wz != 0) {
      ASSERT_GT(t.wz * wrap(e.etheta), 0.0);
    }
  }
  EXPECT_TRUE(ctl.command({std::nan(""), 0, 0}).is_zero());
  EXPECT_TRUE(ctl.command({0, 0, -INFINITY}).is_zero());
  EXPECT_TRUE(ctl.converged({0.007, -0.007, 1.9 * kDeg}));
  EXPECT_FALSE(ctl.converged({0.008, -0.008, 0}));
  EXPECT_FALSE(ctl.converged({0, 0, 2.1 * kDeg}));
}

TEST(BaseController, ValidationNamesTheKey) {
  struct Case {
    const char* key;
    void (*mutate)(BaseControllerConfig&);
  };
  const Case cases[] = {
      {"BaseControllerConfig.forward.inner", [](BaseControllerConfig& c) { c.forward.inner = 0; }},
      {"BaseControllerConfig.forward.threshold", [](BaseControllerConfig& c) { c.forward.threshold = -0.05; }},
      {"BaseControllerConfig.lateral.outer", [](BaseControllerConfig& c) { c.lateral.outer = -1.5; }},
      {"BaseControllerConfig.lateral_far_distance_m", [](BaseControllerConfig& c) { c.lateral_far_distance_m = -1; }},
      {"BaseControllerConfig.lateral_far_factor", [](BaseControllerConfig& c) { c.lateral_far_factor = 0; }},
      {"BaseControllerConfig.lateral_near_factor", [](BaseControllerConfig& c) { c.lateral_near_factor = -1; }},
      {"BaseControllerConfig.lateral_close_factor", [](BaseControllerConfig& c) { c.lateral_close_factor = 0; }},
      {"BaseControllerConfig.rotation_gain", [](BaseControllerConfig& c) { c.rotation_gain = 0; }},
      {"BaseControllerConfig.rotate_within_m", [](BaseControllerConfig& c) { c.rotate_within_m = 0.001; }},
      {"BaseControllerConfig.v_lim", [](BaseControllerConfig& c) { c.v_lim = -0.4; }},
      {"BaseControllerConfig.w_lim", [](BaseControllerConfig& c) { c.w_lim = 0; }},
      {"BaseControllerConfig.tolerance_m", [](BaseControllerConfig& c) { c.tolerance_m = std::nan(""); }},
      {"BaseControllerConfig.hold_m", [](BaseControllerConfig& c) { c.hold_m = 0.02; }},
      {"BaseControllerConfig.hold_rad", [](BaseControllerConfig& c) { c.hold_rad = 1.0; }},
  };
  for (const Case& k : cases) {
    BaseControllerConfig c;
    k.mutate(c);
    const std::string msg = validation_message(c);
    EXPECT_NE(msg.find(std::string(k.key) + ":"), std::string::npos) << k.key << " -> " << msg;
    EXPECT_THROW(BaseController{c}, std::invalid_argument) << k.key;
  }
}

// ------------------------------------------------------------ closed loop

constexpr double kRate = 30.0;  // Hz, the camera's frame rate
constexpr double kDt = 1.0 / kRate;
constexpr int kTrials = 100;
constexpr int kSettleTicks = 60;  // "stays there": the last 2 s

struct LoopOptions {
  double noise_m = 0.0;  // Gaussian, per axis
  double noise_rad = 0.0;
  bool delay = false;  // the controller sees the previous tick's measurement
};

struct LoopResult {
  std::vector<int> settle_ticks;  // first tick after which the true error stays within tolerance
  int failures = 0;
  double max_speed = 0.0, max_rate = 0.0;
};

void print_summary(const char* name, const LoopResult& r, int bound_ticks) {
  std::vector<int> s = r.settle_ticks;
  std::sort(s.begin(), s.end());
  const int median = s.empty() ? -1 : s[s.size() / 2];
  const int max = s.empty() ? -1 : s.back();
  std::printf(
      "[ %-32s ] converged %zu/%d  ticks to converge: median %d (%.2f s), max %d (%.2f s); bound %d "
      "(%.0f s); peak |v| %.4f m/s, peak |w| %.4f rad/s\n",
      name, s.size(), kTrials, median, median * kDt, max, max * kDt, bound_ticks, bound_ticks * kDt, r.max_speed,
      r.max_rate);
}

// Arm plant: the camera's position p and roll r in a fixed frame; the target
// fixed. The error is target − pose expressed in the camera frame (roll turns
// the camera's x/y axes), and the commanded camera-frame twist is integrated.
struct ArmPlant {
  double px = 0, py = 0, pz = 0, roll = 0;
  double tx = 0, ty = 0, tz = 0, troll = 0;
  ArmError error() const {
    const double dx = tx - px, dy = ty - py, c = std::cos(roll), s = std::sin(roll);
    return {c * dx + s * dy, -s * dx + c * dy, tz - pz, wrap(troll - roll)};
  }
  void step(const Twist& t) {
    const double c = std::cos(roll), s = std::sin(roll);
    px += (c * t.vx - s * t.vy) * kDt;
    py += (s * t.vx + c * t.vy) * kDt;
    pz += t.vz * kDt;
    roll += t.wz * kDt;
  }
};

LoopResult run_arm(const LoopOptions& opt, int bound_ticks, unsigned seed) {
  const ArmController ctl;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-0.3, 0.3), z(0.05, 0.5), r(-90 * kDeg, 90 * kDeg);
  std::normal_distribution<double> nm(0.0, 1.0);
  LoopResult out;
  for (int trial = 0; trial < kTrials; ++trial) {
    ArmPlant plant;
    plant.tx = xy(rng);
    plant.ty = xy(rng);
    plant.tz = z(rng);
    plant.troll = r(rng);
    ArmError previous{};
    int last_outside = -1;
    for (int k = 0; k < bound_ticks; ++k) {
      const ArmError truth = plant.error();
      if (!ctl.converged(truth)) last_outside = k;
      ArmError seen = truth;
      seen.ex += opt.noise_m * nm(rng);
      seen.ey += opt.noise_m * nm(rng);
      seen.ez += opt.noise_m * nm(rng);
      seen.eroll += opt.noise_rad * nm(rng);
      const ArmError used = (opt.delay && k > 0) ? previous : seen;
      previous = seen;
      const Twist t = ctl.command(used);
      out.max_speed = std::max(out.max_speed, tnorm(t));
      out.max_rate = std::max(out.max_rate, std::fabs(t.wz));
      EXPECT_LE(tnorm(t), ctl.config().v_lim * (1 + kEps));
      EXPECT_LE(std::fabs(t.wz), ctl.config().w_lim * (1 + kEps));
      EXPECT_TRUE(std::isfinite(t.vx) && std::isfinite(t.vy) && std::isfinite(t.vz) && std::isfinite(t.wz));
      plant.step(t);
    }
    if (!ctl.converged(plant.error())) last_outside = bound_ticks;
    if (last_outside < bound_ticks - kSettleTicks) {
      out.settle_ticks.push_back(last_outside + 1);
    } else {
      ++out.failures;
      const ArmError e = plant.error();
      ADD_FAILURE() << "arm trial " << trial << " not settled: e = (" << e.ex << ", " << e.ey << ", " << e.ez << " m, "
                    << e.eroll / kDeg << " deg)";
    }
  }
  return out;
}

// Base plant: SE(2) pose (x, y, yaw) in a fixed frame; target fixed. The error
// is target − pose in the base frame; the commanded base-frame twist is
// integrated (so turning the base turns its view of the remaining offset).
struct BasePlant {
  double x = 0, y = 0, yaw = 0;
  double tx = 0, ty = 0, tyaw = 0;
  BaseError error() const {
    const double dx = tx - x, dy = ty - y, c = std::cos(yaw), s = std::sin(yaw);
    return {c * dx + s * dy, -s * dx + c * dy, wrap(tyaw - yaw)};
  }
  void step(const Twist& t) {
    const double c = std::cos(yaw), s = std::sin(yaw);
    x += (c * t.vx - s * t.vy) * kDt;
    y += (s * t.vx + c * t.vy) * kDt;
    yaw += t.wz * kDt;
  }
};

LoopResult run_base(const LoopOptions& opt, int bound_ticks, unsigned seed) {
  const BaseController ctl;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-2.0, 2.0), r(-90 * kDeg, 90 * kDeg);
  std::normal_distribution<double> nm(0.0, 1.0);
  LoopResult out;
  for (int trial = 0; trial < kTrials; ++trial) {
    BasePlant plant;
    plant.tx = xy(rng);
    plant.ty = xy(rng);
    plant.tyaw = r(rng);
    BaseError previous{};
    int last_outside = -1;
    for (int k = 0; k < bound_ticks; ++k) {
      const BaseError truth = plant.error();
      if (!ctl.converged(truth)) last_outside = k;
      BaseError seen = truth;
      seen.ex += opt.noise_m * nm(rng);
      seen.ey += opt.noise_m * nm(rng);
      seen.etheta += opt.noise_rad * nm(rng);
      const BaseError used = (opt.delay && k > 0) ? previous : seen;
      previous = seen;
      const Twist t = ctl.command(used);
      out.max_speed = std::max(out.max_speed, tnorm(t));
      out.max_rate = std::max(out.max_rate, std::fabs(t.wz));
      EXPECT_LE(tnorm(t), ctl.config().v_lim * (1 + kEps));
      EXPECT_LE(std::fabs(t.wz), ctl.config().w_lim * (1 + kEps));
      EXPECT_TRUE(std::isfinite(t.vx) && std::isfinite(t.vy) && std::isfinite(t.wz));
      plant.step(t);
    }
    if (!ctl.converged(plant.error())) last_outside = bound_ticks;
    if (last_outside < bound_ticks - kSettleTicks) {
      out.settle_ticks.push_back(last_outside + 1);
    } else {
      ++out.failures;
      const BaseError e = plant.error();
      ADD_FAILURE() << "base trial " << trial << " not settled: e = (" << e.ex << ", " << e.ey << " m, "
                    << e.etheta / kDeg << " deg)";
    }
  }
  return out;
}

// Bounds: the arm's slowest axis near the target has a 0.5 s time constant,
// so 20 s (600 ticks) is ample. The base's lateral gain near the target is the
// thesis's 0.4 · 0.15 · 1.0 = 0.06 /s (17 s time constant): from 2 m that is
// about 20 s above 30 cm plus 57 s from 30 cm to 1 cm, hence 120 s (3600 ticks).
constexpr int kArmBound = 20 * 30;
constexpr int kBaseBound = 120 * 30;
const LoopOptions kClean{};
const LoopOptions kNoisy{0.002, 0.5 * kDeg, false};
const LoopOptions kDelayed{0.0, 0.0, true};
const LoopOptions kNoisyDelayed{0.002, 0.5 * kDeg, true};

struct ClosedLoopCase {
  const char* name;
  bool arm;  // else the base
  LoopOptions options;
  unsigned seed;
};

class ControllerClosedLoop : public ::testing::TestWithParam<ClosedLoopCase> {};

TEST_P(ControllerClosedLoop, ConvergesFrom100SeededErrors) {
  const ClosedLoopCase& c = GetParam();
  const int bound = c.arm ? kArmBound : kBaseBound;
  const LoopResult r = c.arm ? run_arm(c.options, bound, c.seed) : run_base(c.options, bound, c.seed);
  print_summary(c.name, r, bound);
  EXPECT_EQ(r.failures, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ControllerClosedLoop,
    ::testing::Values(ClosedLoopCase{"arm clean", true, kClean, 1},
                      ClosedLoopCase{"arm noise 2 mm, 0.5 deg", true, kNoisy, 2},
                      ClosedLoopCase{"arm one-frame delay", true, kDelayed, 3},
                      ClosedLoopCase{"arm noise + delay", true, kNoisyDelayed, 4},
                      ClosedLoopCase{"base clean", false, kClean, 5},
                      ClosedLoopCase{"base noise 2 mm, 0.5 deg", false, kNoisy, 6},
                      ClosedLoopCase{"base one-frame delay", false, kDelayed, 7},
                      ClosedLoopCase{"base noise + delay", false, kNoisyDelayed, 8}),
    [](const ::testing::TestParamInfo<ClosedLoopCase>& param) {
      std::string name;
      for (const char ch : std::string(param.param.name)) {
        if (std::isalnum(static_cast<unsigned char>(ch))) name += ch;
      }
      return name;
    });

}  // namespace
}  // namespace vap::teleop
