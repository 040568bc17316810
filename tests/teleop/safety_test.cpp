#include "teleop/safety.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

using namespace vap::teleop;
using namespace std::chrono_literals;

namespace {

const Clock::time_point kT0 = Clock::time_point{} + 1000s;

JoystickState centred_joystick(Clock::time_point stamp, std::uint64_t connection = 1) {
  JoystickState js;
  js.connected = true;
  js.connection = connection;
  js.stamp = stamp;
  return js;
}

SafetyInputs fresh_inputs(Clock::time_point now) {
  SafetyInputs in;
  in.now = now;
  in.joystick = centred_joystick(now);
  in.link_up = true;
  return in;
}

MotionCommand manual(double vx, double vy, double vz, double wz = 0.0) {
  MotionCommand c;
  c.source = CommandSource::kManual;
  c.arm.vx = vx;
  c.arm.vy = vy;
  c.arm.vz = vz;
  c.arm.wz = wz;
  return c;
}

double speed(const Twist& t) { return std::sqrt(t.vx * t.vx + t.vy * t.vy + t.vz * t.vz); }
double rotation(const Twist& t) { return std::sqrt(t.wx * t.wx + t.wy * t.wy + t.wz * t.wz); }

}  // namespace

TEST(Safety, ClampsTheSpeedNormToVLimKeepingTheDirection) {
  SafetyMonitor s;
  const MotionCommand out = s.apply(manual(0.6, 0.8, 0.0, 3.0), fresh_inputs(kT0));
  EXPECT_EQ(out.zero_reasons, kZeroNone);
  EXPECT_NEAR(speed(out.arm), 0.40, 1e-12);  // |(0.6, 0.8)| = 1 m/s -> 0.4
  EXPECT_NEAR(out.arm.vx / out.arm.vy, 0.75, 1e-12);
  EXPECT_NEAR(rotation(out.arm), 1.0, 1e-12);
  // A diagonal just under the limit per axis is still over it as a vector.
  const MotionCommand diag = s.apply(manual(0.35, 0.35, 0.35), fresh_inputs(kT0));
  EXPECT_NEAR(speed(diag.arm), 0.40, 1e-12);
  // Below the limit nothing changes.
  const MotionCommand slow = s.apply(manual(0.1, -0.2, 0.05), fresh_inputs(kT0));
  EXPECT_DOUBLE_EQ(slow.arm.vy, -0.2);
}

TEST(Safety, EstopLatchesUntilResetAndResetIsRefusedWhileHeld) {
  SafetyMonitor s;
  s.engage_estop();
  SafetyInputs in = fresh_inputs(kT0);
  for (int i = 0; i < 5; ++i) {
    const MotionCommand out = s.apply(manual(0.1, 0.0, 0.0), in);
    EXPECT_TRUE(out.arm.is_zero());
    EXPECT_TRUE(out.zero_reasons & kZeroEstop);
  }
  in.joystick.estop = true;  // button still held: reset refused, and a held button latches by itself
  EXPECT_FALSE(s.reset_estop(in.joystick));
  EXPECT_TRUE(s.estopped());
  in.joystick.estop = false;
  EXPECT_TRUE(s.reset_estop(in.joystick));
  EXPECT_FALSE(s.apply(manual(0.1, 0.0, 0.0), in).arm.is_zero());
  in.joystick.estop = true;
  EXPECT_TRUE(s.apply(manual(0.1, 0.0, 0.0), in).zero_reasons & kZeroEstop);
  EXPECT_TRUE(s.estopped());
}

TEST(Safety, ZeroKeepsTheGripperState) {
  SafetyMonitor s;
  s.engage_estop();
  MotionCommand c = manual(0.1, 0, 0);
  c.gripper = Gripper::kClosed;
  EXPECT_EQ(s.apply(c, fresh_inputs(kT0)).gripper, Gripper::kClosed);
}

TEST(Safety, WatchdogsZeroWithTheirReason) {
  SafetyConfig config;
  config.require_deadman = true;
  SafetyMonitor s(config);
  SafetyInputs in = fresh_inputs(kT0);
  EXPECT_TRUE(s.apply(manual(0.1, 0, 0), in).zero_reasons & kZeroDeadman);
  in.joystick.deadman = true;
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroNone);

  SafetyInputs stale = in;
  stale.joystick.stamp = kT0 - 300ms;  // older than 0.25 s
  EXPECT_TRUE(s.apply(manual(0.1, 0, 0), stale).zero_reasons & kZeroJoystickStale);

  SafetyInputs lost = in;
  lost.joystick.connected = false;
  EXPECT_TRUE(s.apply(manual(0.1, 0, 0), lost).zero_reasons & kZeroJoystickLost);

  SafetyInputs down = in;
  down.link_up = false;
  const MotionCommand d = s.apply(manual(0.1, 0, 0), down);
  EXPECT_TRUE(d.zero_reasons & kZeroLinkDown);
  EXPECT_TRUE(d.arm.is_zero());

  EXPECT_TRUE(s.apply(manual(std::nan(""), 0, 0), in).zero_reasons & kZeroInvalid);
  MotionCommand inf_base = manual(0, 0, 0);
  inf_base.base.wz = INFINITY;
  EXPECT_TRUE(s.apply(inf_base, in).zero_reasons & kZeroInvalid);
}

TEST(Safety, AutonomousCommandsNeedFreshVision) {
  SafetyMonitor s;
  MotionCommand c;
  c.source = CommandSource::kAutonomous;
  c.base.vx = 0.2;
  SafetyInputs in = fresh_inputs(kT0);
  EXPECT_TRUE(s.apply(c, in).zero_reasons & kZeroVisionStale);  // no vision stamp at all
  in.vision_stamp = kT0 - 100ms;
  in.vision_max_age_s = 0.2;
  EXPECT_EQ(s.apply(c, in).zero_reasons, kZeroNone);
  in.vision_stamp = kT0 - 250ms;
  EXPECT_TRUE(s.apply(c, in).zero_reasons & kZeroVisionStale);
  // The joystick carries the e-stop: its loss stops autonomy too, unless configured otherwise.
  in.vision_stamp = kT0;
  in.joystick.connected = false;
  EXPECT_TRUE(s.apply(c, in).zero_reasons & kZeroJoystickLost);
  SafetyConfig keyboard;
  keyboard.joystick_required_for_autonomy = false;
  SafetyMonitor k(keyboard);
  EXPECT_EQ(k.apply(c, in).zero_reasons, kZeroNone);
}

TEST(Safety, AfterAReconnectionManualMotionWaitsForTheStickAtCentre) {
  SafetyMonitor s;
  SafetyInputs in = fresh_inputs(kT0);
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroNone);  // connection 1, centred
  in.joystick.connection = 2;                                         // came back with the stick held over
  in.joystick.x = 0.8;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(s.apply(manual(0.1, 0, 0), in).zero_reasons & kZeroAwaitingCentre);
  in.joystick.x = 0.0;
  EXPECT_EQ(s.apply(manual(0.0, 0, 0), in).zero_reasons, kZeroNone);  // seen at centre
  in.joystick.x = 0.8;
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroNone);  // and now it moves
}

TEST(Safety, ConfigValidationNamesTheKey) {
  const auto rejected = [](SafetyConfig c, const char* key) {
    try {
      SafetyMonitor m(c);
      ADD_FAILURE() << "accepted bad " << key;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  SafetyConfig c;
  c.v_lim_mps = -0.1;
  rejected(c, "v_lim_mps");
  c = {};
  c.w_lim_radps = std::nan("");
  rejected(c, "w_lim_radps");
  c = {};
  c.joystick_max_age_s = 0.0;
  rejected(c, "joystick_max_age_s");
  c = {};
  c.centre_tolerance = 1.0;
  rejected(c, "centre_tolerance");
}

// Over 10,000 seeded random event sequences, never above the limits; after an
// e-stop nothing but zero until reset, and no autonomous motion after the
// reset until resume(); stale inputs always give zero.
TEST(SafetyProperties, RandomSequencesNeverBreakTheRules) {
  std::mt19937_64 rng(20261214);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 99);
  const auto wild = [&] {  // mostly ordinary speeds, sometimes huge or non-finite
    const int k = pick(rng);
    if (k < 3) return std::nan("");
    if (k < 5) return (k % 2 ? 1.0 : -1.0) * INFINITY;
    if (k < 15) return 1e6 * unit(rng);
    return 2.0 * unit(rng);
  };
  long commands = 0, zeros_after_estop = 0;
  for (int sequence = 0; sequence < 10000; ++sequence) {
    SafetyConfig config;
    config.v_lim_mps = 0.05 + 0.5 * (unit(rng) + 1.0) / 2.0;
    config.w_lim_radps = 0.1 + 2.0 * (unit(rng) + 1.0) / 2.0;
    config.require_deadman = pick(rng) < 30;
    SafetyMonitor s(config);
    bool latched = false;
    bool reset_not_resumed = false;
    Clock::time_point now = kT0;
    std::uint64_t connection = 1;
    for (int step = 0; step < 40; ++step) {
      now += 20ms;
      SafetyInputs in;
      in.now = now;
      in.link_up = pick(rng) < 90;
      in.joystick.connected = pick(rng) < 92;
      if (pick(rng) < 3) ++connection;
      in.joystick.connection = connection;
      in.joystick.stamp = now - std::chrono::milliseconds(pick(rng) < 90 ? pick(rng) : 200 + 5 * pick(rng));
      in.joystick.x = unit(rng);
      in.joystick.deadman = pick(rng) < 70;
      in.joystick.estop = pick(rng) < 2;
      MotionCommand c;
      const int source = pick(rng) % 3;
      c.source = source == 0 ? CommandSource::kHold : source == 1 ? CommandSource::kManual : CommandSource::kAutonomous;
      if (c.source != CommandSource::kHold) {
        c.arm = {wild(), wild(), wild(), wild(), wild(), wild()};
        c.base = {wild(), wild(), wild(), wild(), wild(), wild()};
      }
      if (pick(rng) < 80) in.vision_stamp = now - std::chrono::milliseconds(5 * pick(rng));
      in.vision_max_age_s = 0.2;

      const int action = pick(rng);
      if (action < 3) {
        s.engage_estop();
        latched = true;
      } else if (action < 6) {
        const bool was = s.estopped();
        if (s.reset_estop(in.joystick)) {
          latched = false;
          reset_not_resumed = reset_not_resumed || was;
        }
      } else if (action < 9 && s.resume()) {
        reset_not_resumed = false;
      }
      if (in.joystick.connected && in.joystick.estop) latched = true;

      const MotionCommand out = s.apply(c, in);
      ++commands;
      ASSERT_LE(speed(out.arm), config.v_lim_mps * (1 + 1e-12));
      ASSERT_LE(speed(out.base), config.v_lim_mps * (1 + 1e-12));
      ASSERT_LE(rotation(out.arm), config.w_lim_radps * (1 + 1e-12));
      ASSERT_LE(rotation(out.base), config.w_lim_radps * (1 + 1e-12));
      ASSERT_TRUE(std::isfinite(speed(out.arm)) && std::isfinite(rotation(out.base)));
      ASSERT_EQ(s.estopped(), latched);
      if (latched) {
        ++zeros_after_estop;
        ASSERT_TRUE(out.arm.is_zero() && out.base.is_zero());
      }
      if (reset_not_resumed && c.source == CommandSource::kAutonomous) {
        ASSERT_TRUE(out.arm.is_zero() && out.base.is_zero()) << "sequence " << sequence << " step " << step;
        ASSERT_TRUE(out.zero_reasons & kZeroAwaitingResume);
      }
      const bool joystick_stale = !in.joystick.connected || seconds_between(in.joystick.stamp, now) > 0.25;
      const bool vision_stale = !in.vision_stamp || seconds_between(*in.vision_stamp, now) > 0.2;
      if ((c.source != CommandSource::kHold && joystick_stale) ||
          (c.source == CommandSource::kAutonomous && vision_stale) || !in.link_up) {
        ASSERT_TRUE(out.arm.is_zero() && out.base.is_zero()) << "sequence " << sequence << " step " << step;
      }
    }
  }
  EXPECT_EQ(commands, 400000);
  EXPECT_GT(zeros_after_estop, 1000);  // the e-stop path was exercised
}

TEST(Safety, ZeroReasonNamesListEveryFlagInBitOrder) {
  EXPECT_EQ(zero_reason_names(kZeroNone), "");
  EXPECT_EQ(zero_reason_names(kZeroJoystickLost), "joystick_lost");
  EXPECT_EQ(zero_reason_names(kZeroInvalid | kZeroEstop | kZeroLinkDown), "estop,link_down,invalid");
  EXPECT_EQ(zero_reason_names(kZeroDeadman | kZeroJoystickStale | kZeroVisionStale | kZeroAwaitingCentre),
            "deadman,joystick_stale,vision_stale,awaiting_centre");
  EXPECT_EQ(zero_reason_names(kZeroAwaitingResume | kZeroShutdown | kZeroNoFocus), "awaiting_resume,shutdown,no_focus");
  EXPECT_EQ(zero_reason_names(1u << 31), "0x80000000");
}

TEST(Safety, ZeroReasonTextPutsTheMostImportantFirst) {
  EXPECT_EQ(zero_reason_text(kZeroNone), "");
  EXPECT_EQ(zero_reason_text(kZeroEstop), "E-STOP engaged: Ctrl+R resets");
  EXPECT_EQ(zero_reason_text(kZeroAwaitingResume | kZeroLinkDown | kZeroEstop),
            "E-STOP engaged: Ctrl+R resets; Robot link down; Press R to resume the robot");
  EXPECT_EQ(zero_reason_text(kZeroAwaitingResume | kZeroAwaitingCentre),
            "Release the stick to centre; Press R to resume the robot");
  EXPECT_EQ(zero_reason_text(kZeroNoFocus), "Station window not focused");
  EXPECT_EQ(zero_reason_text(1u << 31), "");  // no words for an unknown bit
  // Every known reason has words of its own.
  for (std::uint32_t bit = 0; bit <= 10; ++bit) EXPECT_FALSE(zero_reason_text(1u << bit).empty()) << bit;
}

namespace {

MotionCommand autonomous_base(double vx) {
  MotionCommand c;
  c.source = CommandSource::kAutonomous;
  c.base.vx = vx;
  return c;
}

SafetyInputs with_vision(SafetyInputs in) {
  in.vision_stamp = in.now;
  return in;
}

}  // namespace

// After the reset, a stick held over moves nothing (manual or autonomous)
// until it is seen centred, and autonomous motion also waits for resume(),
// which is refused while the e-stop is latched.
TEST(SafetyRearm, ResetWaitsForTheCentreAndAutonomyForResume) {
  SafetyMonitor s;
  SafetyInputs in = with_vision(fresh_inputs(kT0));
  s.apply(manual(0.1, 0, 0), in);
  s.engage_estop();
  EXPECT_FALSE(s.resume());
  in.joystick.x = 0.9;
  ASSERT_TRUE(s.reset_estop(in.joystick));
  EXPECT_TRUE(s.awaiting_resume());
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroAwaitingCentre);
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroAwaitingCentre | kZeroAwaitingResume);
  EXPECT_TRUE(s.resume());
  EXPECT_FALSE(s.awaiting_resume());
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroAwaitingCentre);
  in.joystick.x = 0.0;
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroNone);
  in.joystick.x = 0.9;
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroNone);
}

TEST(SafetyRearm, LinkBackNeedsResumeButTheFirstLinkUpDoesNot) {
  SafetyMonitor s;
  SafetyInputs in = with_vision(fresh_inputs(kT0));
  in.link_up = false;
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroLinkDown);
  in.link_up = true;
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroNone);  // first link-up
  in.link_up = false;
  s.apply(autonomous_base(0.1), in);
  EXPECT_TRUE(s.resume());  // nothing waits while the link is still down
  in.link_up = true;
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroAwaitingResume);
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroNone);  // manual needs the centre only
  EXPECT_TRUE(s.resume());
  EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, kZeroNone);
}

TEST(SafetyRearm, LostJoystickBackNeedsResumeOnlyWhenAutonomyNeedsIt) {
  for (const bool required : {true, false}) {
    SafetyConfig config;
    config.joystick_required_for_autonomy = required;
    SafetyMonitor s(config);
    SafetyInputs in = with_vision(fresh_inputs(kT0));
    s.apply(autonomous_base(0.1), in);
    in.joystick.connected = false;
    s.apply(autonomous_base(0.1), in);
    in.joystick.connected = true;
    in.joystick.connection = 2;
    EXPECT_EQ(s.apply(autonomous_base(0.1), in).zero_reasons, required ? kZeroAwaitingResume : kZeroNone)
        << "required " << required;
  }
}

// Freshness checks are transient: the first good input moves again, with no
// resume and no centring.
TEST(SafetyRearm, TransientChecksDoNotLatch) {
  SafetyConfig config;
  config.require_deadman = true;
  SafetyMonitor s(config);
  SafetyInputs good = with_vision(fresh_inputs(kT0));
  good.joystick.deadman = true;
  good.joystick.x = 0.9;  // held: a re-arm would show as awaiting_centre
  ASSERT_EQ(s.apply(autonomous_base(0.1), good).zero_reasons, kZeroNone);
  std::vector<SafetyInputs> bad(5, good);
  bad[0].vision_stamp = kT0 - 1s;
  bad[1].joystick.stamp = kT0 - 1s;
  bad[2].joystick.deadman = false;
  bad[3].joystick.focused = false;
  for (std::size_t i = 0; i + 1 < bad.size(); ++i) {
    EXPECT_NE(s.apply(autonomous_base(0.1), bad[i]).zero_reasons, kZeroNone) << i;
    EXPECT_EQ(s.apply(autonomous_base(0.1), good).zero_reasons, kZeroNone) << i;
  }
  EXPECT_EQ(s.apply(autonomous_base(std::nan("")), bad[4]).zero_reasons, kZeroInvalid);
  EXPECT_EQ(s.apply(autonomous_base(0.1), good).zero_reasons, kZeroNone);
  EXPECT_FALSE(s.awaiting_resume());
}

// The keyboard device without focus zeroes manual commands, and autonomous
// ones while the operator's device is required for autonomy.
TEST(Safety, NoFocusZeroesLikeADeadman) {
  SafetyInputs in = with_vision(fresh_inputs(kT0));
  in.joystick.focused = false;
  SafetyMonitor s;
  EXPECT_EQ(s.apply(manual(0.1, 0, 0), in).zero_reasons, kZeroNoFocus);
  const MotionCommand a = s.apply(autonomous_base(0.1), in);
  EXPECT_EQ(a.zero_reasons, kZeroNoFocus);
  EXPECT_TRUE(a.base.is_zero());
  SafetyConfig keyboard_only;
  keyboard_only.joystick_required_for_autonomy = false;
  SafetyMonitor k(keyboard_only);
  EXPECT_EQ(k.apply(autonomous_base(0.1), in).zero_reasons, kZeroNone);
}
