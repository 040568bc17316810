// The simulated world without ROS (app/sim/sim_world.hpp): kinematics in the
// camera frame, limits, grasp rules with each tolerance, the held object,
// collisions and deterministic resets; and the non-ideal physics of the scene
// profiles: the slip during the lift, command latency, velocity lag, the
// camera's mounting error and object similarity.
#include "sim/sim_world.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace vap::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

SimConfig quiet_config(std::uint64_t seed = 1, bool cluttered = false) {
  SimConfig c;
  c.seed = seed;
  c.cluttered = cluttered;
  c.noise = false;
  return c;
}

void run(SimWorld& w, double seconds, double dt = 0.01) {
  const int n = static_cast<int>(std::lround(seconds / dt));
  for (int i = 0; i < n; ++i) w.step(dt);
}

teleop::Twist arm_twist(double vx, double vy, double vz, double wz = 0.0) {
  teleop::Twist t;
  t.vx = vx;
  t.vy = vy;
  t.vz = vz;
  t.wz = wz;
  return t;
}

// The first pickable object (1-based id) of the scene.
int first_pickable(const SimWorld& w) {
  for (std::size_t i = 0; i < w.scene().objects.size(); ++i)
    if (!w.scene().objects[i].distractor) return static_cast<int>(i) + 1;
  return -1;
}

// The roll that puts the closing axis (image x) across the object's short side.
double aligned_roll(const vision::TabletopObject& o) { return vision::grasp_angle_deg(o, 0.0) * kPi / 180.0; }

// A TCP pose centred over object id, aligned, at its grasp height (base = world at reset).
ArmPose grasp_pose(const SimWorld& w, int id) {
  const vision::TabletopObject& o = w.scene().objects[static_cast<std::size_t>(id - 1)];
  const auto outline = vision::object_outline_world(o);
  cv::Point2d c(0, 0);
  double a = 0;
  for (std::size_t i = 0; i < outline.size(); ++i) {  // area centroid
    const cv::Point2d& p = outline[i];
    const cv::Point2d& q = outline[(i + 1) % outline.size()];
    const double k = p.x * q.y - q.x * p.y;
    a += k;
    c += (p + q) * k;
  }
  c *= 1.0 / (3.0 * a);
  return {c.x, c.y, w.grasp_height_m(id), aligned_roll(o)};
}

// One 12 x 4 x 4 cm box at the origin, long side along world x; camera above it.
vision::TabletopScene one_box() {
  vision::TabletopScene scene;
  scene.seed = 99;
  vision::TabletopObject box;
  box.length_m = 0.12;
  box.width_m = 0.04;
  box.height_m = 0.04;
  scene.objects.push_back(box);
  scene.camera = {0.0, 0.0, 0.5, 0.0};
  return scene;
}

bool has_fault(const std::vector<Fault>& faults, FaultKind kind) {
  for (const Fault& f : faults)
    if (f.kind == kind) return true;
  return false;
}

TEST(SimWorld, StartsUnderTheScenesImagingPose) {
  SimWorld w(quiet_config(3));
  const ArmPose p = w.arm_pose();
  EXPECT_NEAR(p.z_m + w.config().camera_offset_m, w.scene().camera.z_m, 1e-12);
  EXPECT_GE(w.scene().objects.size(), 4u);
  EXPECT_FALSE(w.gripper_closed());
  EXPECT_EQ(w.held_object(), -1);
  const vision::CameraPose cam = w.camera_pose();
  EXPECT_NEAR(cam.z_m, w.scene().camera.z_m, 1e-12);
}

TEST(SimWorld, TwistIsInTheCameraFrame) {
  SimWorld w(quiet_config());
  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  w.set_arm_command(arm_twist(0.1, 0.0, 0.0));
  run(w, 1.0);
  EXPECT_NEAR(w.arm_pose().x_m, 0.1, 1e-9);  // roll 0: image right = world +x
  EXPECT_NEAR(w.arm_pose().y_m, 0.0, 1e-9);

  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  w.set_arm_command(arm_twist(0.0, 0.1, 0.0));
  run(w, 1.0);
  EXPECT_NEAR(w.arm_pose().y_m, -0.1, 1e-9);  // image down = world -y at roll 0

  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  w.set_arm_command(arm_twist(0.0, 0.0, -0.1));  // -z: away from the table
  run(w, 1.0);
  EXPECT_NEAR(w.arm_pose().z_m, 0.4, 1e-9);
}

TEST(SimWorld, PlusXAtRoll90MovesAlongWorldY) {
  SimWorld w(quiet_config());
  w.set_arm_pose({0.0, 0.0, 0.3, kPi / 2.0});
  w.set_arm_command(arm_twist(0.1, 0.0, 0.0));
  run(w, 1.0);
  EXPECT_NEAR(w.arm_pose().x_m, 0.0, 1e-9);
  EXPECT_NEAR(w.arm_pose().y_m, 0.1, 1e-9);
  // image down at roll 90° = world +x
  w.set_arm_pose({0.0, 0.0, 0.3, kPi / 2.0});
  w.set_arm_command(arm_twist(0.0, 0.1, 0.0));
  run(w, 1.0);
  EXPECT_NEAR(w.arm_pose().x_m, 0.1, 1e-9);
  EXPECT_NEAR(w.arm_pose().y_m, 0.0, 1e-9);
}

TEST(SimWorld, PositiveWzTurnsImageXTowardsImageY) {
  SimWorld w(quiet_config());
  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  w.set_arm_command(arm_twist(0.0, 0.0, 0.0, 0.5));
  run(w, 1.0);
  // image +x turns towards image +y (world -y at roll 0): the world roll decreases.
  EXPECT_NEAR(w.arm_pose().roll_rad, -0.5, 1e-9);
}

TEST(SimWorld, SpeedIsClampedAndCounted) {
  SimWorld w(quiet_config());
  w.take_faults();
  const teleop::Twist used = w.set_arm_command(arm_twist(0.6, 0.8, 0.0, 3.0));  // |v| = 1 m/s
  EXPECT_NEAR(std::hypot(used.vx, used.vy), 0.4, 1e-12);
  EXPECT_NEAR(used.vx / used.vy, 0.75, 1e-12);  // direction kept
  EXPECT_DOUBLE_EQ(used.wz, 1.0);
  EXPECT_EQ(w.fault_counts().speed_clamps, 1u);
  w.set_arm_command(arm_twist(0.0, 0.0, -2.0));
  EXPECT_EQ(w.fault_counts().speed_clamps, 2u);
  const auto faults = w.take_faults();
  EXPECT_EQ(faults.size(), 1u);  // one fault at the onset, every clamp counted
  EXPECT_TRUE(has_fault(faults, FaultKind::kSpeedLimit));
  const teleop::Twist ok = w.set_arm_command(arm_twist(0.1, 0.0, 0.0));
  EXPECT_DOUBLE_EQ(ok.vx, 0.1);
  EXPECT_EQ(w.fault_counts().speed_clamps, 2u);
  // Integrated at the clamped speed.
  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  w.set_arm_command(arm_twist(0.0, 0.0, -1.0));
  run(w, 0.5);
  EXPECT_NEAR(w.arm_pose().z_m, 0.3 + 0.4 * 0.5, 1e-9);
  // Non-finite commands are dropped.
  const teleop::Twist nan = w.set_arm_command(arm_twist(std::nan(""), 0.0, 0.0));
  EXPECT_TRUE(nan.is_zero());
}

TEST(SimWorld, WorkspaceClampsTheEndEffector) {
  SimWorld w(quiet_config());
  w.take_faults();
  w.set_arm_pose({0.3, 0.0, 0.3, 0.0});
  w.set_arm_command(arm_twist(0.4, 0.0, 0.0));
  run(w, 2.0);
  EXPECT_DOUBLE_EQ(w.arm_pose().x_m, w.config().workspace.x_max_m);
  w.set_arm_command(arm_twist(0.0, 0.0, -0.4));
  run(w, 2.0);
  EXPECT_DOUBLE_EQ(w.arm_pose().z_m, w.config().workspace.z_max_m);
  EXPECT_GE(w.fault_counts().workspace_clamps, 1u);
  EXPECT_TRUE(has_fault(w.take_faults(), FaultKind::kWorkspaceLimit));
}

TEST(SimWorld, BaseTwistShiftsTheView) {
  SimWorld w(quiet_config());
  w.set_arm_pose({0.1, 0.0, 0.3, 0.0});
  teleop::Twist b;
  b.vx = 0.2;  // forward
  w.set_base_command(b);
  run(w, 1.0);
  EXPECT_NEAR(w.base_pose().x_m, 0.2, 1e-9);
  EXPECT_NEAR(w.arm_pose().x_m, 0.3, 1e-9);
  b = teleop::Twist{};
  b.wz = 0.5;  // counter-clockwise: the arm swings about the base, the camera turns
  w.set_base_command(b);
  run(w, 1.0);
  EXPECT_NEAR(w.base_pose().yaw_rad, 0.5, 1e-9);
  EXPECT_NEAR(w.arm_pose().roll_rad, 0.5, 1e-9);
  EXPECT_NEAR(w.arm_pose().x_m, 0.2 + 0.1 * std::cos(0.5), 1e-9);
  EXPECT_NEAR(w.arm_pose().y_m, 0.1 * std::sin(0.5), 1e-9);
  // The arm's x (image right) now points along the turned base.
  w.zero_commands();
  w.set_arm_command(arm_twist(0.1, 0.0, 0.0));
  run(w, 1.0);
  EXPECT_NEAR(w.arm_pose().x_m, 0.2 + 0.2 * std::cos(0.5), 1e-9);
  EXPECT_NEAR(w.arm_pose().y_m, 0.2 * std::sin(0.5), 1e-9);
}

TEST(SimWorld, GraspSucceedsWhenCentredAlignedAndAtHeight) {
  SimWorld w(quiet_config());
  const int id = first_pickable(w);
  ASSERT_GT(id, 0);
  w.set_arm_pose(grasp_pose(w, id));
  const GraspResult r = w.set_gripper(true);
  EXPECT_TRUE(r.success) << r.reason;
  EXPECT_EQ(r.object_id, id);
  EXPECT_EQ(w.held_object(), id);
  EXPECT_TRUE(w.gripper_closed());
}

TEST(SimWorld, GraspSucceedsJustInsideEachTolerance) {
  SimWorld w(quiet_config());
  const int id = first_pickable(w);
  ArmPose p = grasp_pose(w, id);
  p.x_m += 0.012;
  p.roll_rad += 8.0 * kPi / 180.0;
  p.z_m += 0.008;
  w.set_arm_pose(p);
  const GraspResult r = w.set_gripper(true);
  EXPECT_TRUE(r.success) << r.reason;
}

TEST(SimWorld, GraspFailsForEachToleranceViolated) {
  struct Case {
    const char* name;
    double dx, droll_deg, dz;
    const char* reason;
  };
  for (const Case& c :
       {Case{"off centre", 0.02, 0.0, 0.0, "not centred"}, Case{"misaligned", 0.0, 15.0, 0.0, "not aligned"},
        Case{"misaligned the other way", 0.0, -15.0, 0.0, "not aligned"},
        Case{"along the long side", 0.0, 90.0, 0.0, "not aligned"},
        Case{"too high", 0.0, 0.0, 0.015, "wrong height"}}) {
    SimWorld w(quiet_config());
    const int id = first_pickable(w);
    ArmPose p = grasp_pose(w, id);
    p.x_m += c.dx;
    p.roll_rad += c.droll_deg * kPi / 180.0;
    p.z_m += c.dz;
    w.set_arm_pose(p);
    w.take_faults();
    const GraspResult r = w.set_gripper(true);
    EXPECT_FALSE(r.success) << c.name;
    EXPECT_NE(r.reason.find(c.reason), std::string::npos) << c.name << ": " << r.reason;
    EXPECT_EQ(w.held_object(), -1) << c.name;
    EXPECT_TRUE(w.gripper_closed()) << c.name;  // closed on nothing
    EXPECT_EQ(w.fault_counts().grasp_failures, 1u) << c.name;
    EXPECT_TRUE(has_fault(w.take_faults(), FaultKind::kGraspFailed)) << c.name;
  }
}

TEST(SimWorld, GraspTooLowIsRefusedOrBlockedByTheTable) {
  SimWorld w(quiet_config());
  const int id = first_pickable(w);
  ArmPose p = grasp_pose(w, id);
  p.z_m -= 0.015;
  if (p.z_m < 0.0) GTEST_SKIP() << "object too thin for this case";
  w.set_arm_pose(p);
  const GraspResult r = w.set_gripper(true);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("wrong height"), std::string::npos) << r.reason;
}

TEST(SimWorld, DescendingAlignedOpenGripperReachesGraspHeightWithoutCollision) {
  SimWorld w(quiet_config());
  const int id = first_pickable(w);
  ArmPose p = grasp_pose(w, id);
  const double target = p.z_m;
  p.z_m = 0.25;
  w.set_arm_pose(p);
  w.take_faults();
  w.set_arm_command(arm_twist(0.0, 0.0, 0.05));  // down
  const int steps = static_cast<int>(std::floor((0.25 - target) / 0.0005));
  for (int i = 0; i < steps; ++i) w.step(0.01);
  EXPECT_FALSE(w.in_collision());
  EXPECT_EQ(w.fault_counts().collisions, 0u);
  EXPECT_NEAR(w.arm_pose().z_m, target, 0.001);
  w.zero_commands();
  EXPECT_TRUE(w.set_gripper(true).success);
}

TEST(SimWorld, HeldObjectMovesWithTheGripperAndIsRendered) {
  SimWorld w(quiet_config());
  const int id = first_pickable(w);
  w.set_arm_pose(grasp_pose(w, id));
  ASSERT_TRUE(w.set_gripper(true).success);
  const vision::TabletopObject before = w.scene().objects[static_cast<std::size_t>(id - 1)];
  const double thickness = before.height_m - w.object_bottom_m(id);
  w.set_arm_command(arm_twist(0.0, 0.0, -0.1));  // up 10 cm
  run(w, 1.0);
  w.set_arm_command(arm_twist(0.1, 0.0, 0.0));  // and 5 cm along image x
  run(w, 0.5);
  w.zero_commands();
  const vision::TabletopObject& after = w.scene().objects[static_cast<std::size_t>(id - 1)];
  const double roll = w.arm_pose().roll_rad;
  EXPECT_NEAR(after.height_m - before.height_m, 0.1, 1e-9);
  EXPECT_NEAR(after.x_m - before.x_m, 0.05 * std::cos(roll), 1e-9);
  EXPECT_NEAR(after.y_m - before.y_m, 0.05 * std::sin(roll), 1e-9);
  // Turning the wrist turns the object.
  w.set_arm_command(arm_twist(0.0, 0.0, 0.0, -0.5));
  run(w, 1.0);
  w.zero_commands();
  EXPECT_NEAR(std::remainder(w.scene().objects[static_cast<std::size_t>(id - 1)].yaw_rad - before.yaw_rad, 2 * kPi),
              0.5, 1e-9);

  // Rendered: the object fills the image centre, at its lifted depth.
  const vision::TabletopRenderer renderer(vision::RenderOptions{{}, vision::NoiseOptions::none()});
  const CameraView view = w.camera_view();
  const vision::TabletopFrame f = renderer.render(view.scene, view.camera, 1);
  EXPECT_EQ(f.labels.at<std::uint16_t>(240, 320), id);
  const double expected_mm = (w.config().camera_offset_m - thickness / 2.0) * 1000.0;
  EXPECT_NEAR(f.depth.at<std::uint16_t>(240, 320), expected_mm, 2.0);

  // Opening drops it onto the table where it is.
  const GraspResult released = w.set_gripper(false);
  EXPECT_EQ(released.object_id, id);
  EXPECT_EQ(w.held_object(), -1);
  EXPECT_NEAR(w.object_bottom_m(id), 0.0, 1e-12);
  EXPECT_NEAR(w.scene().objects[static_cast<std::size_t>(id - 1)].height_m, thickness, 1e-9);
}

TEST(SimWorld, PushingIntoTheTableStopsAtTheSurfaceAndIsAFault) {
  SimWorld w(quiet_config());
  w.load_scene(one_box());
  w.set_arm_pose({0.2, 0.2, 0.1, 0.0});  // away from the box
  w.set_arm_command(arm_twist(0.0, 0.0, 0.1));
  run(w, 2.0);  // would go 20 cm down
  EXPECT_DOUBLE_EQ(w.arm_pose().z_m, 0.0);
  EXPECT_TRUE(w.in_collision());
  EXPECT_EQ(w.fault_counts().collisions, 1u);  // one onset
  EXPECT_GT(w.fault_counts().collision_ticks, 50u);
  const auto faults = w.take_faults();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].kind, FaultKind::kCollision);
  EXPECT_EQ(faults[0].object_id, -1);
  EXPECT_NE(faults[0].message.find("table"), std::string::npos);
  // Backing off ends the collision.
  w.set_arm_command(arm_twist(0.0, 0.0, -0.1));
  w.step(0.01);
  EXPECT_FALSE(w.in_collision());
  EXPECT_GT(w.arm_pose().z_m, 0.0);
}

TEST(SimWorld, LoweringOpenFingersOntoTheLongSideIsACollision) {
  SimWorld w(quiet_config());
  w.load_scene(one_box());
  // Roll 90°: the fingers (5 cm either side along image x = world y) would
  // straddle the 4 cm side; roll 0: they land on the box (12 cm along x).
  w.set_arm_pose({0.0, 0.0, 0.2, 0.0});
  w.set_arm_command(arm_twist(0.0, 0.0, 0.2));
  run(w, 1.5);
  EXPECT_NEAR(w.arm_pose().z_m, 0.04, 1e-9);
  EXPECT_EQ(w.fault_counts().collisions, 1u);
  w.set_arm_pose({0.0, 0.0, 0.2, kPi / 2.0});
  w.set_arm_command(arm_twist(0.0, 0.0, 0.1));
  run(w, 1.8);  // to z = 0.02: the grasp height of the box
  EXPECT_NEAR(w.arm_pose().z_m, 0.02, 1e-9);
  EXPECT_EQ(w.fault_counts().collisions, 1u);
  w.zero_commands();
  const GraspResult r = w.set_gripper(true);
  EXPECT_TRUE(r.success) << r.reason;
  EXPECT_EQ(w.held_object(), 1);
}

TEST(SimWorld, PushingIntoAnObjectStopsOnItsTop) {
  SimWorld w(quiet_config());
  const int id = first_pickable(w);
  ArmPose p = grasp_pose(w, id);
  p.z_m = 0.2;
  w.set_arm_pose(p);
  w.set_gripper(true);  // closed on nothing: the fingertips land on the object's top
  w.take_faults();
  w.set_arm_command(arm_twist(0.0, 0.0, 0.2));
  run(w, 2.0);
  const double top = w.scene().objects[static_cast<std::size_t>(id - 1)].height_m;
  EXPECT_NEAR(w.arm_pose().z_m, top, 1e-9);
  const auto faults = w.take_faults();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].kind, FaultKind::kCollision);
  EXPECT_EQ(faults[0].object_id, id);
}

TEST(SimWorld, SidewaysIntoAnObjectIsNotMade) {
  SimWorld w(quiet_config());
  w.load_scene(one_box());
  w.set_gripper(true);
  w.set_arm_pose({-0.15, 0.0, 0.005, 0.0});  // beside the box, fingertips near the table
  w.take_faults();
  w.set_arm_command(arm_twist(0.05, 0.0, 0.0));  // towards the box
  run(w, 3.0);
  // The palm is above the box; the finger (8 mm radius) touches its end at x = -6 cm.
  EXPECT_LT(w.arm_pose().x_m, -0.06 - 0.008 + 1e-9);
  EXPECT_GT(w.arm_pose().x_m, -0.06 - 0.008 - 0.001);
  EXPECT_EQ(w.fault_counts().collisions, 1u);
  const auto faults = w.take_faults();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].object_id, 1);
  EXPECT_NEAR(w.arm_pose().z_m, 0.005, 1e-12);
}

TEST(SimWorld, ResetWithASeedIsDeterministic) {
  SimWorld a(quiet_config(11));
  SimWorld b(quiet_config(5));
  a.set_arm_command(arm_twist(0.1, 0.1, 0.0));
  run(a, 0.5);
  a.reset(42);
  b.reset(42);
  ASSERT_EQ(a.scene().objects.size(), b.scene().objects.size());
  for (std::size_t i = 0; i < a.scene().objects.size(); ++i) {
    EXPECT_EQ(a.scene().objects[i].x_m, b.scene().objects[i].x_m);
    EXPECT_EQ(a.scene().objects[i].y_m, b.scene().objects[i].y_m);
    EXPECT_EQ(a.scene().objects[i].yaw_rad, b.scene().objects[i].yaw_rad);
    EXPECT_EQ(a.scene().objects[i].height_m, b.scene().objects[i].height_m);
  }
  EXPECT_EQ(a.arm_pose().x_m, b.arm_pose().x_m);
  EXPECT_EQ(a.arm_pose().z_m, b.arm_pose().z_m);
  a.step(0.01);  // the old command is gone
  EXPECT_EQ(a.arm_pose().x_m, b.arm_pose().x_m);
  // A different seed gives a different scene.
  b.reset(43);
  EXPECT_NE(a.scene().objects[0].x_m, b.scene().objects[0].x_m);
  // Rendering the same state twice gives the same image.
  const vision::TabletopRenderer renderer;
  const CameraView va = a.camera_view();
  a.reset(42);
  const CameraView vb = a.camera_view();
  const cv::Mat ca = renderer.render(va.scene, va.camera, 3).color;
  const cv::Mat cb = renderer.render(vb.scene, vb.camera, 3).color;
  EXPECT_EQ(cv::norm(ca, cb, cv::NORM_INF), 0.0);
}

TEST(SimWorld, ClutteredScenesStackAndRefuseCoveredObjects) {
  // Find a cluttered scene with an object resting on another.
  for (std::uint64_t seed = 1; seed < 40; ++seed) {
    SimWorld w(quiet_config(seed, true));
    for (std::size_t i = 0; i < w.scene().objects.size(); ++i) {
      const int top = static_cast<int>(i) + 1;
      if (w.scene().objects[i].distractor || w.object_bottom_m(top) <= 0.0) continue;
      // Object `top` rests on something: a distractor counts too; find what is below.
      for (std::size_t j = 0; j < w.scene().objects.size(); ++j) {
        const int below = static_cast<int>(j) + 1;
        if (j == i || w.scene().objects[j].distractor ||
            std::abs(w.scene().objects[j].height_m - w.object_bottom_m(top)) > 1e-12)
          continue;
        w.set_arm_pose(grasp_pose(w, below));
        const GraspResult r = w.set_gripper(true);
        if (r.object_id != below) continue;  // another object's centre is nearer
        EXPECT_FALSE(r.success);
        if (r.reason.find("covered") != std::string::npos) return;  // seen
      }
    }
  }
  GTEST_SKIP() << "no covered object centred in the first cluttered seeds";
}

// A 6 x 4 cm box (top 9 cm) on a 14 x 10 cm slab (4 cm), their centres
// 1.6 cm apart: fingers at the box's grasp height 1.0 cm from its centre are
// 0.6 cm from the slab's, yet close on the box, which is what is at their
// height (the slab's top is 2.5 cm below them).
TEST(SimWorld, TheFingersCloseOnTheObjectAtTheirHeightNotTheNearestCentreBeneath) {
  vision::TabletopScene scene = one_box();
  vision::TabletopObject& slab = scene.objects[0];
  slab.length_m = 0.14;
  slab.width_m = 0.10;
  slab.height_m = 0.04;
  vision::TabletopObject box;
  box.length_m = 0.06;
  box.width_m = 0.04;
  box.x_m = 0.016;
  box.height_m = 0.09;
  scene.objects.push_back(box);
  SimWorld w(quiet_config());
  w.load_scene(scene);
  ASSERT_DOUBLE_EQ(w.object_bottom_m(2), 0.04);  // stacked on the slab
  ASSERT_NEAR(w.grasp_height_m(2), 0.065, 1e-12);
  w.set_arm_pose({0.006, 0.0, 0.065, aligned_roll(box)});
  const GraspResult r = w.set_gripper(true);
  EXPECT_EQ(r.object_id, 2);
  EXPECT_TRUE(r.success) << r.reason;
}

// Fingers too high over a low box are judged against that box (wrong
// height), not against a tall object 15 cm away whose sides span them.
TEST(SimWorld, AFarObjectAtTheFingersHeightIsNotTheOneJudged) {
  vision::TabletopScene scene = one_box();
  vision::TabletopObject tall;
  tall.length_m = 0.05;
  tall.width_m = 0.04;
  tall.height_m = 0.12;
  tall.x_m = 0.15;
  scene.objects.push_back(tall);
  SimWorld w(quiet_config());
  w.load_scene(scene);
  w.set_arm_pose({0.0, 0.0, 0.08, aligned_roll(scene.objects[0])});
  const GraspResult r = w.set_gripper(true);
  EXPECT_EQ(r.object_id, 1);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("wrong height"), std::string::npos) << r.reason;
}

TEST(SimWorld, ConfigValidationNamesTheKey) {
  SimConfig c;
  c.v_lim_mps = 0.0;
  try {
    SimWorld w(c);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SimConfig.v_lim_mps"), std::string::npos);
  }
}

TEST(SimWorld, ConfigValidationNamesTheNewKeys) {
  auto message = [](SimConfig c) {
    try {
      c.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no throw");
  };
  SimConfig c;
  c.slip.window_m = 0.0;
  EXPECT_NE(message(c).find("SimConfig.slip.window_m"), std::string::npos) << message(c);
  c = SimConfig{};
  c.command_latency_s = -0.1;
  EXPECT_NE(message(c).find("SimConfig.command_latency_s"), std::string::npos) << message(c);
  c = SimConfig{};
  c.object_similarity = 1.5;
  EXPECT_NE(message(c).find("SimConfig.object_similarity"), std::string::npos) << message(c);
  c = SimConfig{};
  c.scene_options.min_objects = 9;
  c.scene_options.max_objects = 2;
  EXPECT_NE(message(c).find("SimConfig.scene_options"), std::string::npos) << message(c);
}

// --- The non-ideal physics ---

// The box of one_box() grasped with the TCP `dx` along its long side from
// its centre, aligned and at its grasp height.
GraspResult grasp_box(SimWorld& w, double dx) {
  w.set_arm_pose({dx, 0.0, w.grasp_height_m(1), kPi / 2.0});  // fingers across the 4 cm side
  return w.set_gripper(true);
}

vision::TabletopScene one_box_seeded(std::uint64_t seed) {
  vision::TabletopScene s = one_box();
  s.seed = seed;
  return s;
}

TEST(SimWorld, DefaultsAreIdealSoNothingSlipsLagsOrIsOffset) {
  const SimConfig c;
  EXPECT_EQ(c.command_latency_s, 0.0);
  EXPECT_EQ(c.velocity_lag_s, 0.0);
  EXPECT_EQ(c.slip.base_probability, 0.0);
  EXPECT_EQ(c.slip.centre_50_m, 0.0);
  EXPECT_EQ(c.slip.angle_50_rad, 0.0);
  EXPECT_EQ(c.slip.height_50_m, 0.0);
  EXPECT_EQ(c.camera_xy_error_sd_m, 0.0);
  EXPECT_EQ(c.camera_roll_error_sd_rad, 0.0);
  EXPECT_EQ(c.object_similarity, 0.0);
  // A grasp near the edge of the centring tolerance holds through the lift.
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SimWorld w(quiet_config());
    w.load_scene(one_box_seeded(seed));
    const GraspResult r = grasp_box(w, 0.014);
    ASSERT_TRUE(r.success) << r.reason;
    EXPECT_EQ(r.slip_probability, 0.0);
    w.set_arm_pose({0.014, 0.0, w.arm_pose().z_m + 0.05, kPi / 2.0});
    EXPECT_EQ(w.held_object(), 1);
    EXPECT_TRUE(w.hold_verified());
    const vision::CameraPose cam = w.camera_pose();
    EXPECT_EQ(cam.x_m, w.arm_pose().x_m);
    EXPECT_EQ(cam.y_m, w.arm_pose().y_m);
  }
}

TEST(SimWorld, SlipProbabilityFollowsTheDocumentedFormula) {
  SlipModel m;
  m.centre_50_m = 0.01;
  m.angle_50_rad = 0.1;
  m.height_50_m = 0.008;
  // By hand: p = 1 - (1 - p0) * 0.5^(sum of squared ratios).
  EXPECT_NEAR(slip_probability(m, 0.0, 0.0, 0.0), 0.0, 1e-12);
  EXPECT_NEAR(slip_probability(m, 0.01, 0.0, 0.0), 0.5, 1e-12);
  EXPECT_NEAR(slip_probability(m, 0.0, 0.1, 0.0), 0.5, 1e-12);
  EXPECT_NEAR(slip_probability(m, 0.01, 0.1, 0.0), 0.75, 1e-12);
  EXPECT_NEAR(slip_probability(m, 0.0, 0.0, 0.016), 0.9375, 1e-12);  // ratio 2: 1 - 0.5^4
  m.base_probability = 0.2;
  EXPECT_NEAR(slip_probability(m, 0.0, 0.0, 0.0), 0.2, 1e-12);
  EXPECT_NEAR(slip_probability(m, 0.01, 0.0, 0.0), 0.6, 1e-12);  // 1 - 0.8 * 0.5
  // A zero *_50 switches its error off.
  SlipModel off;
  EXPECT_NEAR(slip_probability(off, 0.05, 1.0, 0.05), 0.0, 1e-12);
}

TEST(SimWorld, ASlipHappensEarlyInTheLiftAndIsAGraspFault) {
  SimConfig c = quiet_config();
  c.slip.base_probability = 1.0;  // it always slips
  c.slip.window_m = 0.02;
  SimWorld w(c);
  w.load_scene(one_box());
  const double bottom = w.object_bottom_m(1);
  const GraspResult r = grasp_box(w, 0.0);
  ASSERT_TRUE(r.success) << r.reason;  // in the fingers ...
  EXPECT_EQ(w.held_object(), 1);
  EXPECT_FALSE(w.hold_verified());  // ... not yet verified
  EXPECT_NEAR(r.slip_probability, 1.0, 1e-12);
  w.take_faults();
  const double z0 = w.arm_pose().z_m;
  w.set_arm_command(arm_twist(0.0, 0.0, -0.05));  // lift 5 cm in 1 s
  double slipped_at = -1.0;
  for (int i = 0; i < 100 && slipped_at < 0.0; ++i) {
    w.step(0.01);
    if (w.held_object() < 0) slipped_at = w.arm_pose().z_m - z0;
  }
  ASSERT_GT(slipped_at, 0.0) << "never slipped";
  run(w, 0.5);  // the lift goes on: the closed fingers rise out of the fallen object, no collision
  EXPECT_EQ(w.fault_counts().collisions, 0u);
  EXPECT_LE(slipped_at, 0.02 + 0.0005 + 1e-9);  // within the window (steps of 0.5 mm)
  EXPECT_FALSE(w.hold_verified());
  EXPECT_TRUE(w.gripper_closed());                   // closed on nothing now
  EXPECT_NEAR(w.object_bottom_m(1), bottom, 1e-12);  // fell back onto the table
  EXPECT_EQ(w.fault_counts().grasp_failures, 1u);
  const std::vector<Fault> faults = w.take_faults();
  ASSERT_TRUE(has_fault(faults, FaultKind::kGraspFailed));
  for (const Fault& f : faults)
    if (f.kind == FaultKind::kGraspFailed) {
      EXPECT_NE(f.message.find("slipped"), std::string::npos) << f.message;
      EXPECT_NE(f.message.find("centring offset"), std::string::npos) << f.message;
      EXPECT_EQ(f.object_id, 1);
    }
  EXPECT_TRUE(is_hard_fault(FaultKind::kGraspFailed));
}

TEST(SimWorld, AHoldThatSurvivesTheWindowIsVerified) {
  SimWorld w(quiet_config());
  w.load_scene(one_box());
  ASSERT_TRUE(grasp_box(w, 0.0).success);
  const double z0 = w.arm_pose().z_m;
  w.set_arm_pose({0.0, 0.0, z0 + 0.01, kPi / 2.0});
  EXPECT_NEAR(w.lift_m(), 0.01, 1e-12);
  EXPECT_FALSE(w.hold_verified());  // half way through the 2 cm window
  w.set_arm_pose({0.0, 0.0, z0 + 0.025, kPi / 2.0});
  EXPECT_TRUE(w.hold_verified());
  w.set_gripper(false);
  EXPECT_FALSE(w.hold_verified());
  EXPECT_EQ(w.lift_m(), 0.0);
}

// The lag carries the arm on after the fingers close: pressing the grasped
// object onto the table stops the arm there, and is no collision.
TEST(SimWorld, PressingAGraspedObjectOntoItsSupportIsNoCollision) {
  SimWorld w(quiet_config());
  w.load_scene(one_box());
  ASSERT_TRUE(grasp_box(w, 0.0).success);
  const double z0 = w.arm_pose().z_m;
  w.set_arm_command(arm_twist(0.0, 0.0, 0.02));  // on down
  run(w, 0.5);
  EXPECT_NEAR(w.arm_pose().z_m, z0, 1e-9);
  EXPECT_EQ(w.fault_counts().collisions, 0u);
  EXPECT_FALSE(w.in_collision());
  EXPECT_EQ(w.held_object(), 1);
}

TEST(SimWorld, LoweringAGraspedObjectOntoAnotherIsACollision) {
  vision::TabletopScene two = one_box();
  two.objects.push_back(two.objects[0]);
  two.objects[1].x_m = 0.3;
  SimWorld w(quiet_config());
  w.load_scene(two);
  ASSERT_TRUE(grasp_box(w, 0.0).success);
  const double z0 = w.arm_pose().z_m;
  w.set_arm_pose({0.0, 0.0, z0 + 0.10, kPi / 2.0});
  w.set_arm_pose({0.3, 0.0, z0 + 0.10, kPi / 2.0});  // over the other box
  w.set_arm_command(arm_twist(0.0, 0.0, 0.1));
  run(w, 1.0);
  EXPECT_EQ(w.fault_counts().collisions, 1u);
  EXPECT_NEAR(w.object_bottom_m(1), 0.04, 1e-9);  // resting on the other box's top
}

TEST(SimWorld, SlipFrequencyMatchesTheModelAndIsSeeded) {
  SimConfig c = quiet_config();
  c.slip.centre_50_m = 0.01;  // an offset of 1 cm slips half the time
  const int n = 400;
  int slips = 0;
  std::vector<int> first;
  for (int rep = 0; rep < 2; ++rep) {
    for (int seed = 1; seed <= n; ++seed) {
      SimWorld w(c);
      w.load_scene(one_box_seeded(static_cast<std::uint64_t>(seed)));
      const GraspResult r = grasp_box(w, 0.01);
      ASSERT_TRUE(r.success) << r.reason;
      ASSERT_NEAR(r.slip_probability, 0.5, 1e-9);
      w.set_arm_pose({0.01, 0.0, w.arm_pose().z_m + 0.05, kPi / 2.0});
      const int held = w.held_object();
      if (rep == 0) {
        first.push_back(held);
        slips += held < 0 ? 1 : 0;
      } else {
        EXPECT_EQ(held, first[static_cast<std::size_t>(seed - 1)]) << "seed " << seed;  // reproducible
      }
    }
  }
  // Binomial(400, 0.5): sd 10; 4 sd either side.
  EXPECT_GT(slips, n / 2 - 40);
  EXPECT_LT(slips, n / 2 + 40);
}

TEST(SimWorld, CommandLatencyDelaysTheMotion) {
  SimConfig c = quiet_config();
  c.command_latency_s = 0.1;
  SimWorld w(c);
  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  const teleop::Twist used = w.set_arm_command(arm_twist(0.1, 0.0, 0.0));
  EXPECT_DOUBLE_EQ(used.vx, 0.1);  // accepted now ...
  run(w, 0.1);
  EXPECT_NEAR(w.arm_pose().x_m, 0.0, 1e-12);  // ... acting 0.1 s later
  run(w, 0.2);
  EXPECT_NEAR(w.arm_pose().x_m, 0.02, 1e-9);
  w.set_arm_command(arm_twist(0.0, 0.0, 0.0));  // the stop is late too
  run(w, 0.1);
  EXPECT_NEAR(w.arm_pose().x_m, 0.03, 1e-9);
  run(w, 0.1);
  EXPECT_NEAR(w.arm_pose().x_m, 0.03, 1e-9);
}

TEST(SimWorld, VelocityFollowsAFirstOrderLag) {
  SimConfig c = quiet_config();
  c.velocity_lag_s = 0.2;
  SimWorld w(c);
  w.set_arm_pose({0.0, 0.0, 0.3, 0.0});
  const double v = 0.1, tau = 0.2, t = 0.5;
  w.set_arm_command(arm_twist(v, 0.0, 0.0));
  run(w, t);
  // x(t) = v (t - tau (1 - e^(-t/tau))) for a step from rest.
  const double x_t = v * (t - tau * (1.0 - std::exp(-t / tau)));
  EXPECT_NEAR(w.arm_pose().x_m, x_t, 1e-9);
  EXPECT_LT(w.arm_pose().x_m, v * t);  // behind the ideal arm
  // Commanded to stop, it coasts: v(t) tau more in the limit.
  w.set_arm_command(arm_twist(0.0, 0.0, 0.0));
  run(w, 3.0);
  const double v_t = v * (1.0 - std::exp(-t / tau));
  EXPECT_NEAR(w.arm_pose().x_m, x_t + v_t * tau, 1e-6);
}

TEST(SimWorld, CameraMountErrorIsSeededPerSceneAndTurnsWithTheWrist) {
  SimConfig c = quiet_config();
  c.camera_xy_error_sd_m = 0.003;
  c.camera_roll_error_sd_rad = 0.02;
  SimWorld w(c);
  double sum2 = 0.0, roll2 = 0.0;
  const int n = 300;
  for (int seed = 1; seed <= n; ++seed) {
    w.reset(static_cast<std::uint64_t>(seed));
    const CameraMountError e = w.camera_mount_error();
    sum2 += e.dx_m * e.dx_m + e.dy_m * e.dy_m;
    roll2 += e.droll_rad * e.droll_rad;
    // Where the camera is: the TCP plus the error in the gripper frame.
    w.set_arm_pose({0.0, 0.0, 0.3, kPi / 2.0});  // gripper x = world +y
    const vision::CameraPose cam = w.camera_pose();
    ASSERT_NEAR(cam.x_m, -e.dy_m, 1e-12);
    ASSERT_NEAR(cam.y_m, e.dx_m, 1e-12);
    ASSERT_NEAR(std::remainder(cam.roll_rad - kPi / 2.0, 2.0 * kPi), e.droll_rad, 1e-12);
  }
  // Sample sd against the configured one (chi-square with 600 and 300 dof: within 10% and 15%).
  EXPECT_NEAR(std::sqrt(sum2 / (2.0 * n)), 0.003, 0.0003);
  EXPECT_NEAR(std::sqrt(roll2 / n), 0.02, 0.003);
  // The same scene seed, the same error; another seed, another error.
  w.reset(5);
  const CameraMountError a = w.camera_mount_error();
  w.reset(6);
  const CameraMountError b = w.camera_mount_error();
  w.reset(5);
  EXPECT_EQ(w.camera_mount_error().dx_m, a.dx_m);
  EXPECT_NE(a.dx_m, b.dx_m);
}

TEST(SimWorld, MountErrorBiasesCentringOnTheImage) {
  // Centring the object under the camera (what vision-based centring does)
  // leaves the fingers off by the mount error.
  SimConfig c = quiet_config();
  c.camera_xy_error_sd_m = 0.004;
  SimWorld w(c);
  w.load_scene(one_box_seeded(11));
  const CameraMountError e = w.camera_mount_error();
  ASSERT_GT(std::hypot(e.dx_m, e.dy_m), 1e-4);
  w.set_arm_pose({-e.dx_m, -e.dy_m, 0.3, 0.0});  // camera over the box centre at roll 0
  EXPECT_NEAR(w.camera_pose().x_m, 0.0, 1e-12);
  EXPECT_NEAR(w.camera_pose().y_m, 0.0, 1e-12);
  EXPECT_NEAR(std::hypot(w.arm_pose().x_m, w.arm_pose().y_m), std::hypot(e.dx_m, e.dy_m), 1e-12);
}

TEST(SimWorld, SceneOptionsAndObjectSimilarityShapeTheScenes) {
  SimConfig c = quiet_config();
  c.scene_options.min_objects = 5;
  c.scene_options.max_objects = 5;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SimWorld w(c);
    w.reset(seed);
    EXPECT_EQ(w.scene().objects.size(), 5u) << "seed " << seed;
  }
  // Similarity 0: the generator's colours; 1: all alike; 0.5: half the spread.
  auto spread = [](const vision::TabletopScene& scene) {  // the widest channel's range
    double widest = 0.0;
    for (int ch = 0; ch < 3; ++ch) {
      double lo = 255, hi = 0;
      for (const auto& o : scene.objects) {
        lo = std::min(lo, static_cast<double>(o.color_bgr[ch]));
        hi = std::max(hi, static_cast<double>(o.color_bgr[ch]));
      }
      widest = std::max(widest, hi - lo);
    }
    return widest;
  };
  const vision::TabletopScene generated = vision::make_uncluttered_scene(3);
  SimConfig s = quiet_config(3);
  SimWorld same(s);
  ASSERT_EQ(same.scene().objects.size(), generated.objects.size());
  for (std::size_t i = 0; i < generated.objects.size(); ++i)
    EXPECT_EQ(same.scene().objects[i].color_bgr, generated.objects[i].color_bgr);
  s.object_similarity = 1.0;
  EXPECT_LE(spread(SimWorld(s).scene()), 1.0);
  s.object_similarity = 0.5;
  ASSERT_GT(spread(generated), 20.0);
  EXPECT_NEAR(spread(SimWorld(s).scene()), spread(generated) / 2.0, 1.5);
}

TEST(SimWorld, CollisionsAndFailedGraspsAreTheHardFaults) {
  EXPECT_TRUE(is_hard_fault(FaultKind::kCollision));
  EXPECT_TRUE(is_hard_fault(FaultKind::kGraspFailed));
  EXPECT_FALSE(is_hard_fault(FaultKind::kSpeedLimit));
  EXPECT_FALSE(is_hard_fault(FaultKind::kWorkspaceLimit));
}

}  // namespace
}  // namespace vap::sim
