// The simulated operator (app/operator): its time model against its
// parameters, the sign and size of its stick for a target off-centre, mode
// cycling through teleop's real ModeCycler, practice, the population, and
// whole manual modules on a synthetic station (SyntheticStation below: the
// real mode cycler, yaw gesture, axis shaping and manual motion of teleop
// over a simple kinematic scene) with the module times beside thesis table
// 6.2.
#include "operator/sim_operator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "operator/human_model.hpp"
#include "operator/population.hpp"
#include "sim/scene_profile.hpp"
#include "sim/sim_world.hpp"
#include "teleop/axis.hpp"
#include "teleop/mapping.hpp"
#include "teleop/modes.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::simop {
namespace {

using teleop::ControlMode;

constexpr double kPi = 3.14159265358979323846;
constexpr double kTickS = 1.0 / 30.0;  // the station's UI tick
constexpr double kFocalPx = 615.0;     // vision::CameraIntrinsics{} fx

// An operator whose trial-1 factor is 1: the times are the parameters' own.
OperatorParams unpractised_free() {
  OperatorParams p;
  p.first_trial_factor = 1.0;
  return p;
}

// A view of one manual module with one object on screen.
OperatorView module_view(const std::string& behavior, ControlMode mode, cv::Point2d target_px) {
  OperatorView v;
  v.manual_behavior = behavior;
  v.module_attempt = 1;
  v.mode = mode;
  vision::DetectedObject o;
  o.id = 1;
  o.centroid_px = target_px;
  o.bbox = cv::Rect(static_cast<int>(target_px.x) - 20, static_cast<int>(target_px.y) - 12, 40, 24);
  v.objects.push_back(o);
  v.target_px = target_px;
  v.target_grasp_deg = 0.0;
  return v;
}

// An object selection's view: 40x24 boxes at `centres`, no target box yet.
OperatorView selection_view(std::initializer_list<cv::Point2d> centres) {
  OperatorView v = module_view("object_selection", ControlMode::kHold, *centres.begin());
  v.target_px.reset();
  v.target_grasp_deg.reset();
  for (auto c = centres.begin() + 1; c != centres.end(); ++c) {
    vision::DetectedObject o = v.objects[0];
    o.id = static_cast<int>(v.objects.size()) + 1;
    o.centroid_px = *c;
    o.bbox = cv::Rect(static_cast<int>(c->x) - 20, static_cast<int>(c->y) - 12, 40, 24);
    v.objects.push_back(o);
  }
  return v;
}

std::size_t clicked_object(const OperatorView& v, cv::Point2d click);
cv::Point2d click_in(SimOperator& op, OperatorView v, int attempt, double& t);

// The first action of `op` on `view` held still, stepping by dt.
OperatorAction first_move(SimOperator& op, OperatorView view, double dt = 0.001, double limit_s = 5.0) {
  for (double t = 0.0; t < limit_s; t += dt) {
    view.time_s = t;
    const OperatorAction a = op.act(view);
    if (a.x != 0.0 || a.y != 0.0 || a.twist != 0.0) return a;
  }
  return {};
}

// Median, mean and standard deviation of samples given by their logs.
struct LogStats {
  double median = 0.0, mean_log = 0.0, sigma = 0.0;
};
LogStats log_stats(std::vector<double> logs) {
  std::sort(logs.begin(), logs.end());
  const auto n = static_cast<double>(logs.size());
  LogStats st;
  st.median = std::exp(logs[logs.size() / 2]);
  st.mean_log = std::accumulate(logs.begin(), logs.end(), 0.0) / n;
  double ss = 0.0;
  for (double l : logs) ss += (l - st.mean_log) * (l - st.mean_log);
  st.sigma = std::sqrt(ss / (n - 1.0));
  return st;
}

// ------------------------------------------------------------ human model

TEST(HumanModel, PracticeFactorIsThePowerLawOfPractice) {
  OperatorParams p;
  p.first_trial_factor = 1.6;
  p.learning_rate = 1.0;
  // 1 + 0.6 n^-1, by hand.
  EXPECT_DOUBLE_EQ(practice_factor(p, 1), 1.6);
  EXPECT_DOUBLE_EQ(practice_factor(p, 2), 1.3);
  EXPECT_DOUBLE_EQ(practice_factor(p, 4), 1.15);
  EXPECT_DOUBLE_EQ(practice_factor(p, 0), 1.6);  // below 1 counts as the first trial
  p.learning_rate = 0.5;
  EXPECT_NEAR(practice_factor(p, 4), 1.3, 1e-12);  // 1 + 0.6 / 2
}

TEST(HumanModel, ReactionTimeIsLogNormalWithItsParameters) {
  OperatorParams p;
  p.reaction_median_s = 0.4;
  p.reaction_sigma = 0.3;
  std::mt19937_64 rng(7);
  std::vector<double> logs;
  for (int i = 0; i < 20000; ++i) logs.push_back(std::log(reaction_time_s(p, 1.0, rng)));
  const LogStats st = log_stats(logs);
  EXPECT_NEAR(st.median, 0.4, 0.4 * 0.02);
  EXPECT_NEAR(st.sigma, 0.3, 0.3 * 0.03);
  EXPECT_NEAR(st.mean_log, std::log(0.4), 0.01);
  // The practice factor scales every draw.
  std::mt19937_64 a(3), b(3);
  EXPECT_DOUBLE_EQ(reaction_time_s(p, 2.0, a), 2.0 * reaction_time_s(p, 1.0, b));
}

TEST(HumanModel, FittsDurationGrowsByTheSlopePerBit) {
  OperatorParams p;
  p.fitts_a_s = 0.2;
  p.fitts_b_s = 0.15;
  // 2D/W + 1 = 2^k: k bits.
  EXPECT_DOUBLE_EQ(fitts_duration_s(p, 0.0, 10.0, 1.0), 0.2);
  EXPECT_DOUBLE_EQ(fitts_duration_s(p, 15.0, 10.0, 1.0), 0.2 + 0.15 * 2.0);
  EXPECT_DOUBLE_EQ(fitts_duration_s(p, 35.0, 10.0, 1.0), 0.2 + 0.15 * 3.0);
  EXPECT_DOUBLE_EQ(fitts_duration_s(p, -35.0, 10.0, 1.0), 0.2 + 0.15 * 3.0);
  EXPECT_DOUBLE_EQ(fitts_duration_s(p, 35.0, 10.0, 1.5), 1.5 * (0.2 + 0.15 * 3.0));
}

TEST(HumanModel, DeflectionForInvertsTheStationsAxisShaping) {
  const teleop::AxisShaping shaping = teleop::JoystickMapping{}.x.shaping;
  for (double e = -1.0; e <= 1.0; e += 0.05) {
    const double d = deflection_for(e, shaping.deadzone);
    const auto raw = static_cast<std::int16_t>(std::lround(d * 32767.0));
    EXPECT_NEAR(teleop::shape_axis(raw, shaping), std::clamp(e, -1.0, 1.0), 1e-3) << e;
  }
  EXPECT_EQ(deflection_for(0.0, 0.1), 0.0);
  EXPECT_EQ(deflection_for(3.0, 0.1), 1.0);
}

TEST(HumanModel, WrapHalfTurn) {
  EXPECT_DOUBLE_EQ(wrap_half_turn_deg(170.0), -10.0);
  EXPECT_DOUBLE_EQ(wrap_half_turn_deg(90.0), 90.0);
  EXPECT_DOUBLE_EQ(wrap_half_turn_deg(-90.0), 90.0);
  EXPECT_DOUBLE_EQ(wrap_half_turn_deg(-100.0), 80.0);
  EXPECT_DOUBLE_EQ(wrap_half_turn_deg(365.0), 5.0);
}

// ------------------------------------------------------------ the stick

TEST(SimOperator, StickPointsAtAnOffCentreTargetAndGrowsWithItsDistance) {
  const cv::Point2d centre(320, 240);
  const auto move_for = [&](cv::Point2d offset) {
    SimOperator op({"t", unpractised_free()}, 11);
    return first_move(op, module_view("xy_positioning", ControlMode::kArmXY, centre + offset));
  };
  // Right of and above the centre: push right and forward (image up).
  const OperatorAction up_right = move_for({60, -40});
  EXPECT_GT(up_right.x, 0.1);  // past the deadzone
  EXPECT_GT(up_right.y, 0.1);
  EXPECT_GT(up_right.x, up_right.y);  // more to the right than up
  const OperatorAction down_left = move_for({-60, 40});
  EXPECT_LT(down_left.x, -0.1);
  EXPECT_LT(down_left.y, -0.1);
  EXPECT_EQ(down_left.twist, 0.0);
  // Farther pushes harder (until full deflection).
  EXPECT_GT(std::abs(move_for({30, 0}).x), std::abs(move_for({8 * 2.0, 0}).x));
  EXPECT_LE(std::abs(move_for({300, 0}).x), 1.0);
  // On the centre already: it does not move the stick.
  SimOperator still({"t", unpractised_free()}, 11);
  EXPECT_EQ(first_move(still, module_view("xy_positioning", ControlMode::kArmXY, centre), 0.01, 2.0).x, 0.0);
}

TEST(SimOperator, HeightRollAndYawGestureSigns) {
  OperatorView height = module_view("height", ControlMode::kArmZ, {320, 240});
  height.centre_m = 0.45;  // far above the object
  height.left_m = height.right_m = 0.48;
  SimOperator op1({"t", unpractised_free()}, 3);
  const OperatorAction down = first_move(op1, height);
  EXPECT_LT(down.y, -0.1);  // pulled back: down
  EXPECT_EQ(down.x, 0.0);

  OperatorView roll = module_view("yaw_rotation", ControlMode::kArmRoll, {320, 240});
  roll.target_grasp_deg = 30.0;
  SimOperator op2({"t", unpractised_free()}, 3);
  EXPECT_LT(first_move(op2, roll).twist, -0.15);  // counter-clockwise twist lowers the angle
  roll.target_grasp_deg = 160.0;                  // = -20°
  SimOperator op3({"t", unpractised_free()}, 3);
  EXPECT_GT(first_move(op3, roll).twist, 0.15);

  OperatorParams gesture = unpractised_free();
  gesture.prefers_yaw_select = true;
  OperatorView yaw = module_view("yaw_rotation", ControlMode::kYawSelect, {320, 240});
  yaw.target_grasp_deg = 30.0;
  yaw.yaw_proposal_rad = 0.0;  // the line starts level: must turn counter-clockwise (up)
  SimOperator op4({"t", gesture}, 3);
  EXPECT_LT(first_move(op4, yaw).twist, -0.15);
}

// The first press of the mode button comes one reaction time after the module
// appears: over many operators its median and log-spread are the parameters'.
TEST(SimOperator, ReactsAfterALogNormalReactionTime) {
  OperatorParams p = unpractised_free();
  p.reaction_median_s = 0.5;
  p.reaction_sigma = 0.3;
  std::vector<double> logs;
  for (std::uint64_t seed = 1; seed <= 600; ++seed) {
    SimOperator op({"t", p}, seed);
    OperatorView v = module_view("xy_positioning", ControlMode::kHold, {400, 300});
    for (double t = 0.0; t < 5.0; t += 0.002) {
      v.time_s = t;
      if (op.act(v).mode_cycle) {
        logs.push_back(std::log(t));
        break;
      }
    }
  }
  ASSERT_EQ(logs.size(), 600u);
  const LogStats st = log_stats(logs);
  EXPECT_NEAR(st.median, 0.5, 0.5 * 0.06);
  EXPECT_NEAR(st.sigma, 0.3, 0.3 * 0.12);
}

// ------------------------------------------------------------ synthetic station

// A stand-in for the station and the world, just enough for one module: the
// real teleop mode cycler, yaw gesture, axis shaping (the default mapping)
// and manual motion, over one object seen by a pinhole camera looking down.
// Button edges as the rig makes them; a trigger ends the module, E restarts
// it; a confirmed yaw gesture turns the gripper at the roll speed and ends
// the module there, as TrialRunner does.
struct SyntheticStation {
  std::string behavior;
  teleop::ModeCycler modes;
  teleop::YawSelection yaw;
  teleop::ManualSpeeds speeds;
  teleop::JoystickMapping mapping;
  double time_s = 0.0;
  // The scene, in the camera's axes: the object's centre offset (m) from the
  // optical axis, its grasp angle on screen (deg), its thickness, and the
  // camera's height above the table.
  double dx = 0.0, dy = 0.0, angle_deg = 0.0, thickness_m = 0.03, camera_z_m = 0.50;
  bool gripper_closed = false;
  bool target_shown = true;             // object selection: the HUD's box appears on the click
  bool object_shown = true;             // false: the vision lost the object (no box, no target)
  double roll_rad = 0.0;                // the roll dial (the grasp line turns against it)
  std::optional<double> roll_goal_deg;  // after a confirmed gesture: turn by this much
  int attempt = 1;
  int soft_errors = 0;
  bool confirmed = false;
  OperatorAction held;  // the operator's previous action (for edges)

  SyntheticStation(const std::string& b, std::vector<ControlMode> allowed) : behavior(b) {
    modes.set_allowed(std::move(allowed));
  }

  double object_z() const { return camera_z_m - thickness_m; }
  cv::Point2d target_px() const { return {320.0 + kFocalPx * dx / object_z(), 240.0 + kFocalPx * dy / object_z()}; }

  OperatorView view() const {
    OperatorView v = module_view(behavior, modes.active(), target_px());
    v.time_s = time_s;
    v.module_attempt = attempt;
    v.target_grasp_deg = std::fmod(std::fmod(angle_deg, 180.0) + 180.0, 180.0);
    v.objects[0].grasp_angle_deg = *v.target_grasp_deg;
    const bool under = std::hypot(dx, dy) < 0.01;
    v.centre_m = under ? object_z() : camera_z_m;
    v.left_m = v.right_m = camera_z_m;
    if (yaw.active()) v.yaw_proposal_rad = yaw.proposal_rad();
    v.gripper_closed = gripper_closed;
    if (!target_shown) v.target_px.reset();
    v.roll_rad = roll_rad;
    if (!object_shown) {
      v.objects.clear();
      v.target_px.reset();
      v.target_grasp_deg.reset();
    }
    return v;
  }

  double shaped(double deflection, const teleop::AxisShaping& s) const {
    const double raw = std::clamp(deflection, -1.0, 1.0) * 32767.0 * (s.invert ? -1.0 : 1.0);
    return teleop::shape_axis(static_cast<std::int16_t>(std::lround(raw)), s);
  }

  void buttons(const OperatorAction& a) {
    if (a.click_px) target_shown = true;
    if (a.mode_cycle && !held.mode_cycle) modes.cycle();
    if (a.gripper_toggle && !held.gripper_toggle) gripper_closed = !gripper_closed;
    if (a.soft_error && !held.soft_error) {
      ++soft_errors;
      ++attempt;
    }
    if (a.trigger && !held.trigger && !roll_goal_deg) {
      if (const std::optional<double> line = yaw.confirm()) {
        roll_goal_deg = -std::remainder(*line, kPi) * 180.0 / kPi;  // the grasp line turns by -line
      } else {
        confirmed = true;
      }
    }
    held = a;
  }

  void step(const OperatorAction& a) {
    buttons(a);
    const teleop::StickAxes axes{shaped(a.x, mapping.x.shaping), shaped(a.y, mapping.y.shaping),
                                 shaped(a.twist, mapping.twist.shaping)};
    const teleop::Twist v = teleop::manual_motion(modes.active(), axes, speeds).arm;
    if (modes.active() == ControlMode::kYawSelect) {
      if (!yaw.active() && !roll_goal_deg) yaw.begin(0.0);
      yaw.update(axes.twist, speeds.yaw_select_radps, kTickS);
    }
    dx -= v.vx * kTickS;
    dy -= v.vy * kTickS;
    camera_z_m = std::max(thickness_m + 0.12, camera_z_m - v.vz * kTickS);
    angle_deg += v.wz * kTickS * 180.0 / kPi;
    roll_rad -= v.wz * kTickS;
    if (roll_goal_deg) {
      const double turn = std::clamp(*roll_goal_deg, -speeds.arm_roll_radps * kTickS * 180.0 / kPi,
                                     speeds.arm_roll_radps * kTickS * 180.0 / kPi);
      angle_deg += turn;
      *roll_goal_deg -= turn;
      if (std::abs(*roll_goal_deg) < 1e-6) confirmed = true;
    }
    time_s += kTickS;
  }

  // Runs the module to its end (or limit_s); true when it ended.
  // VAP_OPERATOR_TRACE=1 prints every tick.
  bool run(SimOperator& op, double limit_s = 60.0) {
    const bool trace = std::getenv("VAP_OPERATOR_TRACE") != nullptr;
    while (!confirmed && time_s < limit_s) {
      const OperatorAction a = op.act(view());
      if (trace) {
        const cv::Point2d t = target_px();
        std::printf("t=%.3f mode=%s stick=(%.2f %.2f %.2f) keys=%d%d%d%d target=(%.1f %.1f) z=%.3f angle=%.1f\n",
                    time_s, teleop::mode_name(modes.active()), a.x, a.y, a.twist, a.trigger, a.mode_cycle,
                    a.gripper_toggle, a.soft_error, t.x, t.y, camera_z_m, angle_deg);
      }
      step(a);
    }
    return confirmed;
  }
};

TEST(SimOperator, ModeCyclingReachesTheNeededModeByDistinctPresses) {
  for (const bool gesture : {false, true}) {
    OperatorParams p = unpractised_free();
    p.prefers_yaw_select = gesture;
    SimOperator op({"t", p}, 5);
    SyntheticStation s("yaw_rotation", {ControlMode::kArmRoll, ControlMode::kYawSelect});
    s.angle_deg = 25.0;
    int presses = 0;
    int held_ticks = 0;
    bool was = false;
    const ControlMode wanted = gesture ? ControlMode::kYawSelect : ControlMode::kArmRoll;
    double reached_s = 1e9;
    while (s.time_s < reached_s + 1.0) {
      const OperatorAction a = op.act(s.view());
      if (a.mode_cycle) ++held_ticks;
      if (a.mode_cycle && !was) ++presses;
      was = a.mode_cycle;
      s.step(a);
      if (s.modes.active() == wanted) reached_s = std::min(reached_s, s.time_s);
    }
    // From hold (kept: allowed), ARM ROLL is one press on, YAW SELECT two.
    EXPECT_EQ(s.modes.active(), gesture ? ControlMode::kYawSelect : ControlMode::kArmRoll);
    EXPECT_EQ(presses, gesture ? 2 : 1);
    EXPECT_GE(held_ticks, 3 * presses);  // each press held for several ticks
  }
}

TEST(SimOperator, CentresTheTargetThenConfirms) {
  int soft_errors = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SimOperator op({"t", OperatorParams{}}, seed);
    SyntheticStation s("xy_positioning", {ControlMode::kArmXY});
    s.dx = 0.09;
    s.dy = -0.06;
    ASSERT_TRUE(s.run(op)) << seed;
    EXPECT_LT(cv::norm(s.target_px() - cv::Point2d(320, 240)), 15.0) << seed;
    soft_errors += s.soft_errors;
  }
  EXPECT_LE(soft_errors, 2);  // a second look rarely disagrees by three tolerances
}

TEST(SimOperator, TurnsTheFingersAcrossTheObjectEitherWay) {
  for (const bool gesture : {false, true}) {
    int level = 0;
    for (std::uint64_t seed = 1; seed <= 12; ++seed) {
      OperatorParams p;
      p.prefers_yaw_select = gesture;
      SimOperator op({"t", p}, seed);
      SyntheticStation s("yaw_rotation", {ControlMode::kArmRoll, ControlMode::kYawSelect});
      s.angle_deg = 50.0;
      ASSERT_TRUE(s.run(op)) << seed;
      if (std::abs(wrap_half_turn_deg(s.angle_deg)) < 10.0) ++level;  // the sim's angle tolerance
    }
    EXPECT_GE(level, 10) << "gesture " << gesture;  // the others misjudged the angle
  }
}

// Close up, the turning view can lose the object (the study's s15, trial 1:
// no box from 37 deg of roll on, and the operator waited for it until it gave
// up, again and again). The operator turns on by the roll dial from the line
// it saw last and confirms a level line (failed before: no percept, no turn,
// E after give_up_s).
TEST(SimOperator, TurnsOnByTheRollDialWhenTheObjectIsLost) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SimOperator op({"t", OperatorParams{}}, seed);
    SyntheticStation s("yaw_rotation", {ControlMode::kArmRoll});
    s.angle_deg = 50.0;
    while (std::abs(wrap_half_turn_deg(s.angle_deg)) > 30.0 && s.time_s < 10.0) s.step(op.act(s.view()));
    s.object_shown = false;
    ASSERT_TRUE(s.run(op, 30.0)) << seed;
    EXPECT_LE(s.soft_errors, 1) << seed;  // a second look that disagrees: E, and a fresh attempt
    EXPECT_LT(std::abs(wrap_half_turn_deg(s.angle_deg)), 10.0) << seed;
  }
}

// The yaw after the height starts close up, where the view may show no box
// at all (the study's s08, trial 3: seven identical give-ups until the
// trial's limit). The operator saw the object's line during the height and
// turns by it (failed before: no percept from the first tick, E after
// give_up_s, again and again).
TEST(SimOperator, TurnsByTheLineSeenDuringTheHeightWhenTheYawViewShowsNoObject) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SimOperator op({"t", OperatorParams{}}, seed);
    SyntheticStation s("height", {ControlMode::kArmZ});
    s.modes.cycle();
    s.angle_deg = 40.0;
    ASSERT_TRUE(s.run(op)) << seed;
    s.behavior = "yaw_rotation";
    s.modes.set_allowed({ControlMode::kArmRoll});
    s.confirmed = false;
    ++s.attempt;
    s.object_shown = false;
    ASSERT_TRUE(s.run(op, s.time_s + 30.0)) << seed;
    EXPECT_LE(s.soft_errors, 1) << seed;
    EXPECT_LT(std::abs(wrap_half_turn_deg(s.angle_deg)), 10.0) << seed;
  }
}

// In clutter the HUD's target box can flick between the object and a
// neighbour from frame to frame (the cluttered study's s01, trial 1: the box
// jumped 77 px to a neighbour whose line was at 38 deg while the object's
// was at 163 deg, and the operator, steering by whichever the box showed,
// turned back and forth until it gave up, six times in a row). A person
// keeps turning the object it watched in the module before.
TEST(SimOperator, KeepsTurningItsObjectWhenTheTargetBoxFlicksToANeighbour) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SimOperator op({"t", OperatorParams{}}, seed);
    SyntheticStation s("xy_positioning", {ControlMode::kArmXY});  // it has seen its object centred
    s.modes.cycle();
    s.angle_deg = 50.0;
    ASSERT_TRUE(s.run(op)) << seed;
    s.behavior = "yaw_rotation";
    s.modes.set_allowed({ControlMode::kArmRoll});
    s.confirmed = false;
    ++s.attempt;
    int tick = 0;
    for (const double end = s.time_s + 30.0; !s.confirmed && s.time_s < end;) {
      OperatorView v = s.view();
      vision::DetectedObject neighbour = v.objects[0];
      neighbour.id = 2;
      neighbour.centroid_px += cv::Point2d(77.0, -10.0);
      neighbour.bbox += cv::Point(77, -10);
      neighbour.grasp_angle_deg = std::fmod(*v.target_grasp_deg + 55.0, 180.0);
      v.objects.push_back(neighbour);
      if ((++tick / 10) % 2 == 1) {  // every third of a second the box is on the neighbour
        v.target_px = neighbour.centroid_px;
        v.target_grasp_deg = neighbour.grasp_angle_deg;
      }
      s.step(op.act(v));
    }
    ASSERT_TRUE(s.confirmed) << seed;
    EXPECT_LE(s.soft_errors, 1) << seed;
    EXPECT_LT(std::abs(wrap_half_turn_deg(s.angle_deg)), 10.0) << seed;
  }
}

// In clutter the vision sometimes draws the watched object's box around a
// neighbour or a merged pair, and its grasp line jumps to another axis for a
// few frames (the cluttered study's calibration s03 trial 3: the line flicked
// 60 degrees back and forth, the operator twisted towards each reading in
// turn and gave up, six times until the trial's limit). A person keeps the
// line it made out and turns it level.
TEST(SimOperator, KeepsTheGraspLineItMadeOutWhenTheBoxsLineJumps) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    SimOperator op({"t", OperatorParams{}}, seed);
    SyntheticStation s("yaw_rotation", {ControlMode::kArmRoll});
    s.angle_deg = 40.0;
    int tick = 0;
    while (!s.confirmed && s.time_s < 30.0) {
      OperatorView v = s.view();
      if (++tick % 5 >= 3) {  // two frames in five show the other reading
        v.target_grasp_deg = std::fmod(*v.target_grasp_deg + 60.0, 180.0);
        v.objects[0].grasp_angle_deg = *v.target_grasp_deg;
      }
      s.step(op.act(v));
    }
    ASSERT_TRUE(s.confirmed) << seed;
    EXPECT_LE(s.soft_errors, 1) << seed;
    EXPECT_LT(std::abs(wrap_half_turn_deg(s.angle_deg)), 10.0) << seed;
  }
}

TEST(SimOperator, LowersToHalfTheObjectsHeight) {
  int near = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SimOperator op({"t", OperatorParams{}}, seed);
    SyntheticStation s("height", {ControlMode::kArmZ});
    s.modes.cycle();  // ARM Z already, as after the xy module
    ASSERT_TRUE(s.run(op)) << seed;
    // The fingertips are 0.20 m below the camera; the grasp height is 1.5 cm.
    const double fingertips = s.camera_z_m - 0.20;
    if (std::abs(fingertips - s.thickness_m / 2.0) < 0.01) ++near;
  }
  EXPECT_GE(near, 16);  // the rest misjudged the depth (the reason manual grasps fail)
}

// A pile is taken from the top: X, nearest the centre with the most room,
// has a taller neighbour Y 46 px away; without labels X is chosen, with them
// not (Y, the top, or Z, alone far out).
TEST(SimOperator, DoesNotChooseAnObjectBesideATallerOne) {
  const OperatorView v = selection_view({{320, 240}, {320, 310}, {120, 240}});  // X, Y, Z
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    double t = 0.0;
    SimOperator unlabelled({"t", OperatorParams{}}, seed);
    EXPECT_EQ(clicked_object(v, click_in(unlabelled, v, 1, t)), 0u) << seed;
    OperatorView labelled = v;
    const double heights[] = {0.03, 0.08, 0.05};  // X, Y, Z
    for (std::size_t i = 0; i < labelled.objects.size(); ++i) labelled.objects[i].height_m = heights[i];
    t = 0.0;
    SimOperator reader({"t", OperatorParams{}}, seed);
    EXPECT_NE(clicked_object(labelled, click_in(reader, labelled, 1, t)), 0u) << seed;
  }
}

// An object lying on another (its box over a lower one's, the labels 7 and
// 4 cm): a person grasps it at half its own 3 cm above the one beneath, at
// 5.5 cm, not at half the pile's height (3.5 cm, where the fingers came
// down on the object beneath in the cluttered study). Without the labels it
// takes the pile for one object.
TEST(SimOperator, LowersToHalfAStackedObjectsOwnThicknessAboveItsSupport) {
  OperatorView pile = selection_view({{320, 240}});
  vision::DetectedObject beneath = pile.objects[0];
  beneath.id = 2;
  beneath.centroid_px = {375.0, 258.0};        // of what shows of it
  beneath.bbox = cv::Rect(280, 215, 120, 60);  // the object's 40x24 box lies inside it
  pile.objects.push_back(beneath);
  for (const bool labelled : {true, false}) {
    int near = 0;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      pile.objects[0].height_m = labelled ? std::optional<double>(0.07) : std::nullopt;
      pile.objects[1].height_m = labelled ? std::optional<double>(0.04) : std::nullopt;
      SimOperator op({"t", OperatorParams{}}, seed);
      double t = 0.0;
      const std::size_t clicked = clicked_object(pile, click_in(op, pile, 1, t));
      if (labelled) {
        ASSERT_EQ(clicked, 0u) << seed;  // the top of the pile
      }
      SyntheticStation s("height", {ControlMode::kArmZ});
      s.modes.cycle();
      s.thickness_m = 0.07;  // the side read-outs show the table: the top is 7 cm above it
      s.attempt = 2;
      s.time_s = t;
      ASSERT_TRUE(s.run(op, t + 60.0)) << seed;
      const double goal = labelled ? 0.055 : 0.035;
      if (std::abs(s.camera_z_m - 0.20 - goal) < 0.01) ++near;
    }
    EXPECT_GE(near, 16) << (labelled ? "labelled" : "unlabelled");
  }
}

// However badly a subject misjudges the goal depth (here a spread of 1.2 cm
// at its third trial: about one judgement in ten puts the goal below the
// table, 1.5 cm under the grasp height), it watches the side read-outs and
// keeps the fingertips out of the lowest quarter of the object's side: no
// descent of 40 reaches the table.
TEST(SimOperator, AMisjudgedHeightStopsShortOfTheTable) {
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    OperatorParams p;
    p.depth_noise_m = 0.01;
    p.notice_probability = 0.0;  // confirms whatever it judged
    SimOperator op({"t", p}, seed);
    op.begin_trial(3);
    SyntheticStation s("height", {ControlMode::kArmZ});
    s.modes.cycle();
    double lowest = s.camera_z_m;
    while (!s.confirmed && s.time_s < 60.0) {
      s.step(op.act(s.view()));
      lowest = std::min(lowest, s.camera_z_m);
    }
    ASSERT_TRUE(s.confirmed) << seed;
    EXPECT_GT(lowest - 0.20, 0.0) << seed;  // the fingertips never reached the table
  }
}

TEST(SimOperator, ClosesTheGripperAndLifts) {
  SimOperator op({"t", OperatorParams{}}, 2);
  SyntheticStation s("grasp_lift", {ControlMode::kArmZ});
  s.camera_z_m = 0.215;
  ASSERT_TRUE(s.run(op));
  EXPECT_TRUE(s.gripper_closed);
  EXPECT_NEAR(s.camera_z_m - 0.215, 0.05, 0.015);
}

TEST(SimOperator, ClicksTheObjectAndConfirmsOnceTheTargetBoxShows) {
  SimOperator op({"t", OperatorParams{}}, 4);
  OperatorView v = module_view("object_selection", ControlMode::kHold, {420, 300});
  v.target_px.reset();
  std::optional<cv::Point2d> click;
  bool confirmed = false;
  for (double t = 0.0; t < 10.0 && !confirmed; t += kTickS) {
    v.time_s = t;
    const OperatorAction a = op.act(v);
    if (a.click_px) {
      click = a.click_px;
      v.target_px = v.objects[0].centroid_px;  // the HUD's box appears on it
    }
    EXPECT_FALSE(a.soft_error);
    confirmed = a.trigger;
  }
  ASSERT_TRUE(click);
  EXPECT_TRUE(v.objects[0].bbox.contains(cv::Point(static_cast<int>(click->x), static_cast<int>(click->y))));
  EXPECT_TRUE(confirmed);
}

// Two objects on screen; the operator picks the one with more room (A, on
// the left, alone) over B (right, next to a third box).
OperatorView two_choices_view() { return selection_view({{250, 240}, {420, 240}, {462, 240}}); }

// The selection module of `v` (attempt `attempt`) up to its click; the HUD's
// box then shows on the clicked object and the operator confirms.
cv::Point2d click_in(SimOperator& op, OperatorView v, int attempt, double& t) {
  v.module_attempt = attempt;
  for (const double end = t + 10.0; t < end; t += kTickS) {
    v.time_s = t;
    const OperatorAction a = op.act(v);
    if (a.click_px) return *a.click_px;
  }
  ADD_FAILURE() << "no click";
  return {};
}

// A person whose pick of an object failed while it lowered the fingers
// beside it (the task restarted after the height: the cluttered study's s01,
// trial 1, came down on a neighbour) does not choose that object again in
// the trial while another is there; in a new trial (a new scene) it judges
// afresh.
TEST(SimOperator, DoesNotChooseAgainAnObjectWhosePickFailedInTheTrial) {
  SimOperator op({"t", OperatorParams{}}, 3);
  const OperatorView v = two_choices_view();
  const auto on = [&](cv::Point2d click, std::size_t object) {  // the clicked object: the nearest one
    for (const vision::DetectedObject& o : v.objects)
      if (cv::norm(o.centroid_px - click) < cv::norm(v.objects[object].centroid_px - click)) return false;
    return true;
  };
  double t = 0.0;
  ASSERT_TRUE(on(click_in(op, v, 1, t), 0));
  OperatorView height = module_view("height", ControlMode::kArmZ, {320, 240});
  height.module_attempt = 2;
  for (const double end = t + 1.0; t < end; t += kTickS) {
    height.time_s = t;
    op.act(height);
  }
  // The task restarted (the task strip's next run): the selection is asked
  // again, the arm back at the imaging pose.
  OperatorView restarted = v;
  restarted.task_run = 2;
  EXPECT_FALSE(on(click_in(op, restarted, 3, t), 0));
  op.begin_trial(2);
  t = 0.0;
  EXPECT_TRUE(on(click_in(op, v, 1, t), 0));
}

// The object it clicks in `v` (the nearest box to the click).
std::size_t clicked_object(const OperatorView& v, cv::Point2d click) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < v.objects.size(); ++i)
    if (cv::norm(v.objects[i].centroid_px - click) < cv::norm(v.objects[best].centroid_px - click)) best = i;
  return best;
}

// The HUD labels each box with its height. A person does not pick a flat
// card (a sheet of paper: "is flat clutter, not graspable" in the cluttered
// study, again and again) while an object is there: in two_choices_view the
// lone object A is its choice until its label says 0.2 cm.
TEST(SimOperator, LeavesAnObjectLabelledFlatAlone) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    OperatorView v = two_choices_view();
    for (vision::DetectedObject& o : v.objects) o.height_m = 0.04;
    double t = 0.0;
    SimOperator labelled_tall({"t", OperatorParams{}}, seed);
    EXPECT_EQ(clicked_object(v, click_in(labelled_tall, v, 1, t)), 0u) << seed;
    v.objects[0].height_m = 0.002;
    t = 0.0;
    SimOperator labelled_flat({"t", OperatorParams{}}, seed);
    EXPECT_NE(clicked_object(v, click_in(labelled_flat, v, 1, t)), 0u) << seed;
  }
}

// Room for the fingers is room above the grasp height: a neighbour lower
// than the fingertips at half the object's height is passed over. A (near
// the centre) touches a taller neighbour, B (farther out) touches one 1 cm
// high: without labels the two look equally hemmed in and A, nearer, is
// chosen; with them B has the room.
TEST(SimOperator, ANeighbourBelowTheFingertipsLeavesRoomForThem) {
  // A, A's neighbour touching it, B, B's neighbour touching it.
  const OperatorView v = selection_view({{300, 240}, {342, 240}, {420, 240}, {462, 240}});
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    double t = 0.0;
    SimOperator unlabelled({"t", OperatorParams{}}, seed);
    EXPECT_NE(clicked_object(v, click_in(unlabelled, v, 1, t)), 2u) << seed;
    OperatorView labelled = v;
    const double heights[] = {0.04, 0.06, 0.06, 0.01};  // A, A's neighbour, B, B's neighbour
    for (std::size_t i = 0; i < labelled.objects.size(); ++i) labelled.objects[i].height_m = heights[i];
    t = 0.0;
    SimOperator reader({"t", OperatorParams{}}, seed);
    EXPECT_EQ(clicked_object(labelled, click_in(reader, labelled, 1, t)), 2u) << seed;
  }
}

// The operator selected, the robot's height failed (it refused to descend
// beside the object, or came down on a neighbour): the task strip's failed
// chip says so, and the operator does not choose that object again while
// another is there. A failure it cannot blame on the object (the robot's
// yaw) brings the same choice.
TEST(SimOperator, AfterTheRobotsHeightFailedItChoosesAnotherObject) {
  const OperatorView v = two_choices_view();
  for (const bool height_failed : {true, false}) {
    SimOperator op({"t", OperatorParams{}}, 3);
    double t = 0.0;
    ASSERT_EQ(clicked_object(v, click_in(op, v, 1, t)), 0u);
    OperatorView robot_works = v;
    robot_works.manual_behavior.clear();  // the robot does the height (or the yaw)
    for (const double end = t + 1.0; t < end; t += kTickS) {
      robot_works.time_s = t;
      op.act(robot_works);
    }
    OperatorView restarted = v;
    restarted.task_run = 2;
    restarted.failed_behavior = height_failed ? "height" : "yaw_rotation";
    const std::size_t again = clicked_object(v, click_in(op, restarted, 2, t));
    if (height_failed) {
      EXPECT_NE(again, 0u);
    } else {
      EXPECT_EQ(again, 0u);
    }
  }
}

// The same failure, but the bin was laid out again before the restart (a
// study's restart_scene `new`: the rig calls new_scene() after the reset
// move): the failed object belonged to the old scene, so nothing in the new
// one is avoided, and an object where the failed one was is judged afresh
// (here the new scene's layout happens to put the best object there).
TEST(SimOperator, ANewSceneForgetsTheObjectsThatFailedInTheOldOne) {
  const OperatorView v = two_choices_view();
  SimOperator op({"t", OperatorParams{}}, 3);
  double t = 0.0;
  ASSERT_EQ(clicked_object(v, click_in(op, v, 1, t)), 0u);
  OperatorView robot_works = v;
  robot_works.manual_behavior.clear();
  for (const double end = t + 1.0; t < end; t += kTickS) {
    robot_works.time_s = t;
    op.act(robot_works);
  }
  op.new_scene();
  OperatorView restarted = v;
  restarted.task_run = 2;
  restarted.failed_behavior = "height";
  EXPECT_EQ(clicked_object(v, click_in(op, restarted, 2, t)), 0u);
}

// A plan whose only manual module is the XY (the uncluttered study's
// level 4, validation s25 trial 2): the operator centred its object, the
// robot's grasp slipped, the task restarted with the arm back at the
// imaging pose, where the object is off to the side. The operator steers
// towards it again; it used to keep following the centre of the old view,
// where nothing is, give up and retry the same until the trial's limit.
TEST(SimOperator, AfterARestartTheOnlyManualXYSteersToTheObjectFromTheNewView) {
  const auto first_push = [](int task_run) {
    SimOperator op({"t", OperatorParams{}}, 5);
    OperatorView centred = module_view("xy_positioning", ControlMode::kArmXY, {320, 240});
    centred.target_px.reset();  // the robot's selection is not on the HUD: the operator chose it
    double t = 0.0;
    for (; t < 3.0; t += kTickS) {  // centred already: it confirms
      centred.time_s = t;
      op.act(centred);
    }
    OperatorView again = module_view("xy_positioning", ControlMode::kArmXY, {430, 140});
    again.target_px.reset();
    again.module_attempt = 2;
    again.task_run = task_run;
    for (const double end = t + 5.0; t < end; t += kTickS) {
      again.time_s = t;
      const OperatorAction a = op.act(again);
      if (a.x != 0.0 || a.y != 0.0) return cv::Point2d(a.x, a.y);
    }
    return cv::Point2d(0.0, 0.0);
  };
  const cv::Point2d push = first_push(2);
  EXPECT_GT(push.x, 0.0);  // towards the object: right of the centre and up the image
  EXPECT_NE(push.y, 0.0);
  // The same view as a retry of the same run (E, the arm where it was): the
  // object it followed is not there, so it does not steer to another one.
  EXPECT_EQ(first_push(1), cv::Point2d(0.0, 0.0));
}

// A bad depth judgement is noticed at the second look (E) only as often as
// the subject notices; an operator who never notices confirms it.
TEST(SimOperator, NoticesAMisjudgedHeightAndPressesE) {
  const auto soft_errors = [](double notice) {
    int total = 0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed) {
      OperatorParams p;
      p.depth_noise_m = 0.01;
      p.notice_probability = notice;
      SimOperator op({"t", p}, seed);
      SyntheticStation s("height", {ControlMode::kArmZ});
      s.modes.cycle();
      s.run(op, 200.0);
      total += s.soft_errors;
    }
    return total;
  };
  EXPECT_EQ(soft_errors(0.0), 0);
  EXPECT_GE(soft_errors(1.0), 5);  // about one attempt in four disagrees enough
}

// Module times of a subject on the synthetic station, one trial per seed.
double mean_module_s(const OperatorParams& p, int practice, const std::string& behavior) {
  double sum = 0.0;
  const int n = 20;
  for (int seed = 1; seed <= n; ++seed) {
    SimOperator op({"t", p}, static_cast<std::uint64_t>(seed));
    op.begin_trial(practice);
    std::vector<ControlMode> allowed{ControlMode::kArmXY};
    if (behavior == "height" || behavior == "grasp_lift") allowed = {ControlMode::kArmZ};
    if (behavior == "object_selection") allowed = {ControlMode::kHold};
    if (behavior == "yaw_rotation") allowed = {ControlMode::kArmRoll, ControlMode::kYawSelect};
    SyntheticStation s(behavior, allowed);
    if (behavior == "height" || behavior == "grasp_lift") s.modes.cycle();
    if (behavior == "grasp_lift") s.camera_z_m = 0.215;
    if (behavior == "object_selection") s.target_shown = false;
    s.dx = 0.06 * std::cos(seed);
    s.dy = 0.06 * std::sin(seed);
    s.angle_deg = 40.0 * std::sin(seed * 1.3);
    s.run(op);
    sum += s.time_s;
  }
  return sum / n;
}

TEST(SimOperator, PracticeSpeedsUpTheManualModules) {
  const OperatorParams p;
  SimOperator op({"t", p}, 1);
  EXPECT_DOUBLE_EQ(op.practice_factor(), p.first_trial_factor);  // a new operator is at its first trial
  op.begin_trial(3);
  EXPECT_DOUBLE_EQ(op.practice_factor(), practice_factor(p, 3));
  for (const char* behavior : {"xy_positioning", "yaw_rotation", "height"}) {
    const double first = mean_module_s(p, 1, behavior);
    const double third = mean_module_s(p, 3, behavior);
    // The height is bound by the arm's speed (5.6 s of its time at full
    // deflection, which practice does not shorten): only faster.
    EXPECT_LT(third, first * (std::string(behavior) == "height" ? 0.995 : 0.97)) << behavior;
  }
}

// ------------------------------------------------------------ closed loop

// The five manual modules in a row on the simulated world (sim::SimWorld),
// its rendered noisy camera frames and the vision pipeline, at 30 Hz with one
// frame of delay and physics substeps, the operator's stick through the
// default mapping's shaping and teleop's manual motion, its click through the
// pipeline's target selection, the yaw gesture's turn by a proportional roll
// command (as TrialRunner's roll goal). A collision or failed grasp is the
// module's hard fault. The study's rig (app/study) does the same through the
// real control loop and trial runner.
class ManualPick {
 public:
  ManualPick(std::uint64_t seed, const sim::SceneProfile& profile, const vision::TabletopRenderer& renderer)
      : renderer_(renderer) {
    sim::SimConfig c = profile.world;
    c.seed = seed;
    world_ = sim::SimWorld(c);
  }

  struct Module {
    bool ended = false;
    std::string fault;  // a hard fault ended it
    int soft_errors = 0;
    double seconds = 0.0;
  };

  Module run(SimOperator& op, const std::string& behavior, std::vector<ControlMode> allowed, double limit_s = 40.0) {
    modes_.set_allowed(std::move(allowed));
    behavior_ = behavior;
    ++attempt_;
    Module m;
    const double start = time_s_;
    confirmed_ = false;
    const bool trace = std::getenv("VAP_OPERATOR_TRACE") != nullptr;
    while (!confirmed_ && m.fault.empty() && time_s_ - start < limit_s) {
      const OperatorView v = view();
      const OperatorAction a = op.act(v);
      if (trace) {
        std::printf(
            "t=%.3f %s mode=%s stick=(%.2f %.2f %.2f) keys=%d%d%d%d objects=%zu target=%s angle=%.1f "
            "centre=%.3f side=%.3f tcp_z=%.3f\n",
            time_s_, behavior.c_str(), teleop::mode_name(v.mode), a.x, a.y, a.twist, a.trigger, a.mode_cycle,
            a.gripper_toggle, a.soft_error, v.objects.size(), v.target_px ? "yes" : "no",
            v.target_grasp_deg.value_or(-1.0), v.centre_m.value_or(-1.0), v.left_m.value_or(-1.0),
            world_.arm_pose().z_m);
      }
      m.soft_errors += buttons(a);
      m.fault = tick(a);
    }
    m.ended = confirmed_ || !m.fault.empty();
    m.seconds = time_s_ - start;
    behavior_.clear();
    return m;
  }
  const sim::SimWorld& world() const { return world_; }

 private:
  OperatorView view() const {
    OperatorView v;
    v.time_s = time_s_;
    v.manual_behavior = behavior_;
    v.module_attempt = attempt_;
    v.mode = modes_.active();
    v.gripper_closed = world_.gripper_closed();
    v.roll_rad = world_.arm_pose().roll_rad;
    if (yaw_.active()) v.yaw_proposal_rad = yaw_.proposal_rad();
    if (!previous_) return v;
    v.objects = previous_->objects;
    v.centre_m = previous_->distances.center_m;
    v.left_m = previous_->distances.left_m;
    v.right_m = previous_->distances.right_m;
    if (previous_->target && !previous_->target->track.lost) {
      for (const vision::DetectedObject& o : previous_->objects) {
        if (o.id != previous_->target->object_id) continue;
        v.target_px = o.centroid_px;
        v.target_grasp_deg = o.grasp_angle_deg;
      }
    }
    return v;
  }

  // Button edges; returns 1 on an E (the module starts again).
  int buttons(const OperatorAction& a) {
    int soft = 0;
    if (a.click_px)
      pipeline_.select_target(cv::Point(static_cast<int>(a.click_px->x), static_cast<int>(a.click_px->y)));
    if (a.mode_cycle && !held_.mode_cycle) modes_.cycle();
    if (a.gripper_toggle && !held_.gripper_toggle) world_.set_gripper(!world_.gripper_closed());
    if (a.soft_error && !held_.soft_error) {
      ++attempt_;
      soft = 1;
    }
    if (a.trigger && !held_.trigger && !roll_goal_) {
      if (const std::optional<double> line = yaw_.confirm()) {
        roll_goal_ = world_.arm_pose().roll_rad + std::remainder(*line, kPi);
      } else {
        confirmed_ = true;
      }
    }
    held_ = a;
    return soft;
  }

  double shaped(double deflection, const teleop::AxisShaping& s) const {
    const double raw = std::clamp(deflection, -1.0, 1.0) * 32767.0 * (s.invert ? -1.0 : 1.0);
    return teleop::shape_axis(static_cast<std::int16_t>(std::lround(raw)), s);
  }

  // One 30 Hz tick: the command from this tick's action, the frame for the
  // next one; "" or the hard fault.
  std::string tick(const OperatorAction& a) {
    const teleop::StickAxes axes{shaped(a.x, mapping_.x.shaping), shaped(a.y, mapping_.y.shaping),
                                 shaped(a.twist, mapping_.twist.shaping)};
    if (modes_.active() == ControlMode::kYawSelect) {
      if (!yaw_.active() && !roll_goal_) yaw_.begin(0.0);
      yaw_.update(axes.twist, speeds_.yaw_select_radps, kTickS);
    }
    teleop::Twist arm = teleop::manual_motion(modes_.active(), axes, speeds_).arm;
    if (roll_goal_) {
      const double e = std::remainder(world_.arm_pose().roll_rad - *roll_goal_, 2.0 * kPi);
      arm.wz = std::clamp(3.0 * e, -speeds_.arm_roll_radps, speeds_.arm_roll_radps);  // d(roll)/dt = -wz
      if (std::abs(e) < 0.02) {
        roll_goal_.reset();
        confirmed_ = true;
      }
    }
    world_.set_arm_command(arm);
    const sim::CameraView cv = world_.camera_view();
    const vision::TabletopFrame frame = renderer_.render(cv.scene, cv.camera, ++frames_);
    previous_ = pipeline_.process(frame.color, frame.depth);
    for (int i = 0; i < 3; ++i) world_.step(kTickS / 3.0);
    time_s_ += kTickS;
    for (const sim::Fault& f : world_.take_faults()) {
      if (f.kind == sim::FaultKind::kCollision || f.kind == sim::FaultKind::kGraspFailed) return f.message;
    }
    return {};
  }

  const vision::TabletopRenderer& renderer_;
  sim::SimWorld world_;
  vision::VisionPipeline pipeline_;
  std::optional<vision::VisionResult> previous_;
  teleop::ModeCycler modes_;
  teleop::YawSelection yaw_;
  teleop::ManualSpeeds speeds_;
  teleop::JoystickMapping mapping_;
  std::optional<double> roll_goal_;
  std::string behavior_;
  int attempt_ = 0;
  bool confirmed_ = false;
  OperatorAction held_;
  double time_s_ = 0.0;
  std::uint64_t frames_ = 0;
};

// Select, xy, height, yaw, grasp (thesis §6.2: "position, lower, then
// rotate"), all manual, on the bundled `uncluttered` profile (latency, lag,
// slip, camera offset error): every module ends, picks hold the object after
// the lift, and a failure is a collision or a failed grasp the world reports,
// not a dice roll. Prints each module's mean time and soft errors. For a measurement:
// VAP_OPERATOR_SCENES=N (default 3), VAP_OPERATOR_POPULATION=1 (subject i of
// draw_population(1, N) on scene i instead of the average subject),
// VAP_OPERATOR_PROFILE=NAME; to look at one scene: VAP_OPERATOR_FIRST=K
// VAP_OPERATOR_SCENES=1 VAP_OPERATOR_TRACE=1.
TEST(OperatorClosedLoop, PractisedSubjectPicksInTheSimulatedWorld) {
  const char* profile_name = std::getenv("VAP_OPERATOR_PROFILE");
  const sim::SceneProfile profile = sim::find_scene_profile(sim::bundled_profiles_path(VAP_RESOURCES_DIR),
                                                            profile_name != nullptr ? profile_name : "uncluttered");
  const vision::TabletopRenderer renderer(profile.render);
  const struct {
    const char* behavior;
    std::vector<ControlMode> modes;
  } sequence[] = {{"object_selection", {ControlMode::kHold}},
                  {"xy_positioning", {ControlMode::kArmXY}},
                  {"height", {ControlMode::kArmZ}},
                  {"yaw_rotation", {ControlMode::kArmRoll, ControlMode::kYawSelect}},
                  {"grasp_lift", {ControlMode::kArmZ}}};
  const char* scenes_env = std::getenv("VAP_OPERATOR_SCENES");
  const int scenes = scenes_env != nullptr ? std::atoi(scenes_env) : 3;  // about 10 s of CPU each (rendering, vision)
  const char* first_env = std::getenv("VAP_OPERATOR_FIRST");
  const int first = first_env != nullptr ? std::atoi(first_env) : 1;
  const std::vector<Subject> population =
      std::getenv("VAP_OPERATOR_POPULATION") != nullptr ? draw_population(1, first + scenes) : std::vector<Subject>{};
  int held = 0;
  std::vector<double> seconds(5, 0.0);
  std::vector<int> runs(5, 0), soft(5, 0);
  for (int seed = first; seed < first + scenes; ++seed) {
    ManualPick pick(static_cast<std::uint64_t>(seed), profile, renderer);
    const Subject subject = population.empty() ? Subject{"t", OperatorParams{}} : population[seed - 1];
    SimOperator op(subject, static_cast<std::uint64_t>(seed));
    op.begin_trial(3);
    std::string fault;
    for (std::size_t i = 0; i < 5 && fault.empty(); ++i) {
      const ManualPick::Module m = pick.run(op, sequence[i].behavior, sequence[i].modes);
      ASSERT_TRUE(m.ended) << "seed " << seed << ": " << sequence[i].behavior << " did not end";
      fault = m.fault;
      seconds[i] += m.seconds;
      ++runs[i];
      soft[i] += m.soft_errors;
      std::printf("seed %d %s: %.2f s, %d E%s%s\n", seed, sequence[i].behavior, m.seconds, m.soft_errors,
                  fault.empty() ? "" : ", fault: ", fault.c_str());
    }
    if (fault.empty() && pick.world().held_object() > 0) ++held;
  }
  for (std::size_t i = 0; i < 5; ++i) {
    if (runs[i] > 0) {
      std::printf("%s: mean %.2f s over %d, %d soft errors\n", sequence[i].behavior, seconds[i] / runs[i], runs[i],
                  soft[i]);
    }
  }
  std::printf("held after the lift: %d of %d\n", held, scenes);
  // Thesis table 6.2: manual modules succeed with p 0.7-0.9 each, so an
  // all-manual trial with about their product (0.4-0.5); every module above
  // ended, by the operator's trigger or by a fault the world reported.
  EXPECT_GE(held, 1);
}

// ------------------------------------------------------------ population

TEST(Population, ReproducibleVariedAndEverySubjectImproves) {
  const std::vector<Subject> a = draw_population(42, 25);
  const std::vector<Subject> b = draw_population(42, 25);
  const std::vector<Subject> c = draw_population(43, 25);
  ASSERT_EQ(a.size(), 25u);
  EXPECT_EQ(a.front().id, "s01");
  EXPECT_EQ(a.back().id, "s25");
  std::vector<double> reaction, depth;
  int gesture = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].params.reaction_median_s, b[i].params.reaction_median_s);
    EXPECT_EQ(a[i].params.depth_noise_m, b[i].params.depth_noise_m);
    EXPECT_NE(a[i].params.reaction_median_s, c[i].params.reaction_median_s);
    reaction.push_back(a[i].params.reaction_median_s);
    depth.push_back(a[i].params.depth_noise_m);
    gesture += a[i].params.prefers_yaw_select ? 1 : 0;
    // Thesis §6.2.1: every subject improves from trial 1 to trial 3.
    EXPECT_LT(practice_factor(a[i].params, 3), practice_factor(a[i].params, 1)) << a[i].id;
    EXPECT_GT(a[i].params.notice_probability, 0.0);
    EXPECT_LT(a[i].params.notice_probability, 1.0);
  }
  const auto [rmin, rmax] = std::minmax_element(reaction.begin(), reaction.end());
  EXPECT_GT(*rmax / *rmin, 1.3);  // between-subject spread
  const auto [dmin, dmax] = std::minmax_element(depth.begin(), depth.end());
  EXPECT_GT(*dmax / *dmin, 1.5);
  EXPECT_GT(gesture, 0);
  EXPECT_LT(gesture, 25);
  EXPECT_EQ(draw_population(42, 3)[2].params.fitts_b_s, a[2].params.fitts_b_s);  // a prefix of the same draw
}

// Table 6.2 (uncluttered, manual, third trial): select 1.9 s, xy 2.4 s, yaw
// 3.0 s, height 6.3 s, grasp 4.2 s. The synthetic station's scene is not the
// study's, so this only checks the calibration is in the thesis's range
// (within a factor 1.6).
TEST(SimOperator, PractisedAverageSubjectIsNearThesisTable62) {
  const OperatorParams p;
  const struct {
    const char* behavior;
    double thesis_s;
  } rows[] = {
      {"object_selection", 1.9}, {"xy_positioning", 2.4}, {"yaw_rotation", 3.0}, {"height", 6.3}, {"grasp_lift", 4.2}};
  for (const auto& row : rows) {
    const double t = mean_module_s(p, 3, row.behavior);
    std::printf("%s: %.2f s (thesis table 6.2: %.1f s)\n", row.behavior, t, row.thesis_s);
    EXPECT_GT(t, row.thesis_s / 1.6) << row.behavior;
    EXPECT_LT(t, row.thesis_s * 1.6) << row.behavior;
  }
}

}  // namespace
}  // namespace vap::simop
