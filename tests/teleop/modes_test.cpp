#include "teleop/modes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

using namespace vap::teleop;

namespace {
constexpr double kPi = 3.14159265358979323846;
const ManualSpeeds kSpeeds;
}  // namespace

TEST(ManualMotion, EachModeMovesOnlyItsAxesWithTheDocumentedSigns) {
  const StickAxes right_forward_cw{1.0, 1.0, 1.0};
  ManualMotion m = manual_motion(ControlMode::kArmXY, right_forward_cw, kSpeeds);
  EXPECT_DOUBLE_EQ(m.arm.vx, kSpeeds.arm_xy_mps);    // image right
  EXPECT_DOUBLE_EQ(m.arm.vy, -kSpeeds.arm_xy_mps);   // image up
  EXPECT_EQ(m.arm.vz, 0.0);
  EXPECT_TRUE(m.base.is_zero());

  m = manual_motion(ControlMode::kArmZ, right_forward_cw, kSpeeds);
  EXPECT_DOUBLE_EQ(m.arm.vz, -kSpeeds.arm_z_mps);  // forward lifts (away from the table)
  EXPECT_EQ(m.arm.vx, 0.0);
  EXPECT_EQ(m.arm.vy, 0.0);

  m = manual_motion(ControlMode::kArmRoll, right_forward_cw, kSpeeds);
  EXPECT_DOUBLE_EQ(m.arm.wz, kSpeeds.arm_roll_radps);
  EXPECT_EQ(m.arm.vx, 0.0);

  m = manual_motion(ControlMode::kArmPitch, right_forward_cw, kSpeeds);
  EXPECT_DOUBLE_EQ(m.arm.wy, kSpeeds.arm_pitch_radps);

  m = manual_motion(ControlMode::kBaseXY, right_forward_cw, kSpeeds);
  EXPECT_DOUBLE_EQ(m.base.vx, kSpeeds.base_xy_mps);   // forward
  EXPECT_DOUBLE_EQ(m.base.vy, -kSpeeds.base_xy_mps);  // right is -y in REP 103
  EXPECT_TRUE(m.arm.is_zero());

  m = manual_motion(ControlMode::kBaseRotation, right_forward_cw, kSpeeds);
  EXPECT_DOUBLE_EQ(m.base.wz, -kSpeeds.base_rotation_radps);  // clockwise twist turns clockwise
  EXPECT_EQ(m.base.vx, 0.0);

  for (const ControlMode still : {ControlMode::kHold, ControlMode::kYawSelect}) {
    m = manual_motion(still, right_forward_cw, kSpeeds);
    EXPECT_TRUE(m.arm.is_zero() && m.base.is_zero()) << mode_name(still);
  }
}

TEST(ManualMotion, SpeedScalesLinearlyWithDeflection) {
  const ManualMotion half = manual_motion(ControlMode::kArmXY, {0.5, -0.25, 0.0}, kSpeeds);
  EXPECT_DOUBLE_EQ(half.arm.vx, 0.5 * kSpeeds.arm_xy_mps);
  EXPECT_DOUBLE_EQ(half.arm.vy, 0.25 * kSpeeds.arm_xy_mps);
}

TEST(ModeCycler, CyclesTheAllowedModesAndAlwaysOffersHold) {
  ModeCycler c;
  EXPECT_EQ(c.active(), ControlMode::kHold);
  EXPECT_EQ(c.cycle(), ControlMode::kHold);  // only hold allowed
  c.set_allowed({ControlMode::kArmXY, ControlMode::kArmZ, ControlMode::kArmXY});
  ASSERT_EQ(c.allowed().size(), 3u);  // duplicate dropped, hold appended
  EXPECT_EQ(c.allowed().back(), ControlMode::kHold);
  EXPECT_EQ(c.active(), ControlMode::kHold);  // the active mode is kept when still allowed
  EXPECT_EQ(c.cycle(), ControlMode::kArmXY);
  EXPECT_EQ(c.cycle(), ControlMode::kArmZ);
  EXPECT_EQ(c.cycle(), ControlMode::kHold);
  EXPECT_EQ(c.cycle(), ControlMode::kArmXY);
  c.set_allowed({ControlMode::kBaseXY, ControlMode::kBaseRotation});
  EXPECT_EQ(c.active(), ControlMode::kBaseXY);  // arm XY no longer allowed: first listed
}

TEST(ModeNames, RoundTripAndUnknownNamesAreRejected) {
  for (const ControlMode m : {ControlMode::kHold, ControlMode::kArmXY, ControlMode::kArmZ, ControlMode::kArmRoll,
                              ControlMode::kArmPitch, ControlMode::kBaseXY, ControlMode::kBaseRotation,
                              ControlMode::kYawSelect}) {
    EXPECT_EQ(mode_from_name(mode_name(m)), m);
    EXPECT_FALSE(std::string(mode_label(m)).empty());
  }
  try {
    mode_from_name("arm_yaw");
    FAIL() << "accepted an unknown mode";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("arm_yaw"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("arm_roll"), std::string::npos);  // lists the known ones
  }
}

TEST(ManualSpeeds, ValidationNamesTheKey) {
  ManualSpeeds s;
  s.base_rotation_radps = std::nan("");
  try {
    s.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("base_rotation_radps"), std::string::npos);
  }
  s = {};
  s.arm_z_mps = 0.0;
  EXPECT_THROW(s.validate(), std::invalid_argument);
}

TEST(YawSelection, TwistTurnsTheProposalAndTriggerConfirms) {
  YawSelection y;
  EXPECT_FALSE(y.confirm().has_value());  // nothing to confirm
  y.begin(kPi / 2);
  y.update(1.0, 0.5, 0.2);  // clockwise twist: the line turns clockwise on screen (angle decreases)
  EXPECT_NEAR(y.proposal_rad(), kPi / 2 - 0.1, 1e-12);
  y.update(-1.0, 0.5, 0.4);
  EXPECT_NEAR(y.proposal_rad(), kPi / 2 + 0.1, 1e-12);
  y.update(1.0, 1.0, kPi / 2 + 0.2);  // through 0: wraps into [0, pi)
  EXPECT_NEAR(y.proposal_rad(), kPi - 0.1, 1e-9);
  const std::optional<double> confirmed = y.confirm();
  ASSERT_TRUE(confirmed.has_value());
  EXPECT_NEAR(*confirmed, kPi - 0.1, 1e-9);
  EXPECT_FALSE(y.active());
  y.update(1.0, 1.0, 1.0);  // ignored once confirmed
  EXPECT_NEAR(y.proposal_rad(), kPi - 0.1, 1e-9);
  y.begin(-0.25);
  EXPECT_NEAR(y.proposal_rad(), kPi - 0.25, 1e-12);
  y.update(std::nan(""), 1.0, 1.0);  // a bad input leaves it unchanged
  EXPECT_NEAR(y.proposal_rad(), kPi - 0.25, 1e-12);
}
