// The simulated bin-picking robot without ROS (the set-up of thesis
// §6.1): a table with seeded prisms (vision's tabletop scenes,
// uncluttered or cluttered), a 4-DOF end effector (x, y, z, roll) carrying a
// wrist camera and a two-finger gripper, a mobile base, and the grasp and
// collision rules. Pure logic, deterministic, no clock: the ROS node
// (sim_node.hpp) owns time, threads and the watchdog.
//
// Frames and conventions.
//  - World (= table frame, published as "table"): x, y on the table, z up, the
//    table top at z = 0 (vision/tabletop_renderer.hpp).
//  - Base (REP 103): a planar pose (x, y, yaw) in the world; at reset it is the
//    world origin. The arm is mounted on the base: the arm's workspace limits
//    are in the base frame, so moving the base shifts the whole view.
//  - End effector = the tool centre point (TCP) between the fingertips. Its
//    world pose (x, y, z, roll) is what `arm/pose` reports: z is the height of
//    the fingertips above the table; roll is the world angle of the image +x
//    axis (from world +x towards world +y), as CameraPose::roll_rad.
//  - The wrist camera looks straight down along the gripper's axis; its
//    optical centre is camera_offset_m above the TCP. So the rendered camera is
//    CameraPose{x, y, z + camera_offset_m, roll}.
//  - Arm Twists are in the camera frame of teleop/command.hpp: +vx = image
//    right = world (cos roll, sin roll), +vy = image down = world (sin roll,
//    -cos roll), +vz = along the optical axis = world -z (down, towards the
//    table), +wz turns image +x towards image +y, i.e. d(roll)/dt = -wz.
//    Example: vx > 0 at roll = 90° moves along world +y.
//  - Base Twists are in the base frame (REP 103): +vx forward, +vy left, +wz
//    counter-clockwise seen from above.
//  - The fingers close along the image x axis. An object is aligned when its
//    grasp angle on screen (vision::grasp_angle_deg: across its short side) is
//    within angle_tolerance of 0° (or 180°).
//
// Limits. Commands faster than v_lim (translation, as a vector: its direction
// is kept) or w_lim (roll) are clamped and counted (a kSpeedLimit fault per
// clamped command). The TCP stays inside the workspace box (base frame); a
// clamp is a kWorkspaceLimit fault when it starts.
//
// Collisions. The gripper is three parts: two finger discs (radius
// finger_radius_m) whose tips are at the TCP height, at ±opening/2 along the
// closing axis when open (at the TCP when closed), and the palm, a disc of
// palm_radius_m around the axis, finger_length_m above the TCP; a held object
// hangs below the TCP. A part may not go below the surface under it (the table,
// z = 0, or the top of an object whose footprint it overlaps). A motion that
// would do so is a collision: a descent stops at the surface, a sideways motion
// into an object is not made. The start of a collision is a kCollision fault.
//
// Grasps. Closing the gripper grasps object k when all hold:
//  - centred: the TCP is within centre_tolerance_m of the object's centre
//    (xy; of the objects within that tolerance whose sides span the
//    fingertips' height, within height_tolerance_m, the nearest; the nearest
//    of all when none does);
//  - aligned: the closing axis is across the object's short side within
//    angle_tolerance_rad;
//  - at height: the TCP (fingertips) is within height_tolerance_m of the
//    object's grasp height, the middle of its side: bottom + thickness / 2;
//  - the object is pickable: not a distractor (paper, cards), no wider across
//    its short side than the opening, and nothing rests on it.
// The held object then moves rigidly with the gripper (and is rendered where
// it is); opening the gripper drops it onto the surface below it. A failed
// grasp closes the gripper on nothing and reports why (kGraspFailed).
//
// The lift decides the grasp (thesis §6.1: the goal is "positive contact with
// the object, verified ... by attempting to lift the object"). Closing within
// the tolerances puts the object in the fingers (held_object()); whether it
// stays there is decided during the first slip.window_m of the lift: the slip
// probability grows with the centring offset, the angle error and the height
// error at closing (slip_probability(), a seeded draw per grasp). A slip drops
// the object back onto the surface under it, leaves the gripper closed on
// nothing and is a kGraspFailed fault naming the errors; a hold that survives
// the window is verified (hold_verified()). A 5 cm lift thus always knows.
// The fallen object is not in the closed fingers' way until they rise above
// it (it slid out from between them). Pressing a grasped object further onto
// what it stood on (the arm coasting on after the close) stops the arm there
// without a collision; lowering it onto anything higher is one.
//
// Actuation. A command acts command_latency_s after it is given, and the
// velocity follows it with a first-order lag (time constant velocity_lag_s),
// integrated exactly over each step. The wrist camera is mounted with a
// seeded calibration error per scene (camera_xy_error_sd_m,
// camera_roll_error_sd_rad): the rendered camera is offset from where the
// nominal offset puts it, so centring the target in the image leaves the
// fingers off centre.
//
// Hard faults (is_hard_fault): collisions and failed grasps; the ROS node
// publishes them as ERROR (thesis §6.2: "failure to successfully grasp the
// object, collisions of the robot with the workspace or non-target items").
//
// The defaults of SimConfig are IDEAL: no latency, no lag, no slip, no camera
// error, the default scene generator, distinct colours. That is the simulator
// of the unit tests; the realistic values live in the scene profiles
// (resources/sim/scene-profiles.yaml, sim/scene_profile.hpp, docs/simulator.md).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "teleop/command.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::sim {

struct Workspace {  // TCP limits in the base frame
  double x_min_m = -0.40, x_max_m = 0.40;
  double y_min_m = -0.40, y_max_m = 0.40;
  double z_min_m = 0.0, z_max_m = 0.60;
};

// The chance that a grasp closed within the tolerances slips during the lift:
//   p = 1 - (1 - base_probability) * 0.5 ^ ((e_c / centre_50_m)^2
//                                           + (e_a / angle_50_rad)^2 + (e_h / height_50_m)^2)
// with e_c the centring offset, e_a the angle error and e_h the height error
// at closing: each *_50 is the error that alone gives a 50% slip (0 = that
// error does not matter). All zero = nothing slips (the ideal default).
struct SlipModel {
  double base_probability = 0.0;  // a perfect grasp still slips this often
  double centre_50_m = 0.0;
  double angle_50_rad = 0.0;
  double height_50_m = 0.0;
  double window_m = 0.02;  // a slip happens, if at all, within this much lift
};

struct SimConfig {
  std::uint64_t seed = 1;
  bool cluttered = false;
  double camera_offset_m = 0.20;  // camera optical centre above the TCP
  // Speed limits (teleop's V_LIM; the roll limit is teleop's safety w_lim).
  double v_lim_mps = 0.40;
  double w_lim_radps = 1.0;
  double base_v_lim_mps = 0.40;
  double base_w_lim_radps = 1.0;
  double base_range_m = 0.50;  // |base x|, |base y| <= this
  Workspace workspace;
  // Gripper geometry.
  double opening_m = 0.10;  // finger span when open
  double finger_radius_m = 0.008;
  double finger_length_m = 0.05;  // palm above the fingertips
  double palm_radius_m = 0.025;
  // Grasp tolerances.
  double centre_tolerance_m = 0.015;
  double angle_tolerance_rad = 0.17453292519943295;  // 10°
  double height_tolerance_m = 0.01;
  bool noise = true;  // camera noise (vision::NoiseOptions defaults), else none
  // Actuation (ideal: 0 = the command acts at once, at full speed).
  double command_latency_s = 0.0;  // a velocity command acts this long after it is given
  double velocity_lag_s = 0.0;     // time constant of the velocity's first-order lag
  // Grasp physics during the lift (ideal: nothing slips).
  SlipModel slip;
  // Camera-to-gripper calibration error, drawn per scene (ideal: none).
  double camera_xy_error_sd_m = 0.0;      // per axis, Gaussian
  double camera_roll_error_sd_rad = 0.0;  // Gaussian
  // Scene generation: clutter density (vision's defaults), and how far the
  // object colours are pulled towards their mean (0 = as generated, 1 = alike).
  vision::SceneOptions scene_options;
  double object_similarity = 0.0;
  // Throws std::invalid_argument "SimConfig.<key>: ..." on the first bad key.
  void validate() const;
};

struct ArmPose {  // TCP in the world frame
  double x_m = 0.0, y_m = 0.0, z_m = 0.0, roll_rad = 0.0;
};

// The reset move after a hard fault (thesis §6.2.1: "the entire process must
// be restarted"), a timed, perception-free move of the TCP back to the
// scene's imaging pose `home` (base frame), at fraction f in [0, 1] of its
// time: up to the imaging height first (nothing is below the fingers' way
// up), then across and turning (at the imaging height nothing is in the way).
// The lockstep study rig and vap-sim-robot's sim/home_arm both move so.
ArmPose reset_move_pose(const ArmPose& from, const ArmPose& home, double f);

struct BasePose {  // base in the world frame
  double x_m = 0.0, y_m = 0.0, yaw_rad = 0.0;
};

enum class FaultKind { kCollision, kSpeedLimit, kWorkspaceLimit, kGraspFailed };
const char* to_string(FaultKind kind);
// Collisions and failed grasps: the trial must restart (thesis §6.2). Clamps are advice.
bool is_hard_fault(FaultKind kind);

struct Fault {
  FaultKind kind = FaultKind::kCollision;
  std::string message;
  int object_id = -1;   // kCollision with an object, kGraspFailed on a candidate; -1 otherwise
  double time_s = 0.0;  // world time of the event
};

struct FaultCounts {
  std::uint64_t collisions = 0;        // collision onsets
  std::uint64_t collision_ticks = 0;   // physics steps spent pushing into a surface
  std::uint64_t speed_clamps = 0;      // commands clamped to the speed limits
  std::uint64_t workspace_clamps = 0;  // workspace clamp onsets
  std::uint64_t grasp_failures = 0;
};

struct GraspResult {
  bool success = false;
  int object_id = -1;             // the grasped object (success) or the nearest candidate (failure), 1-based
  std::string reason;             // why it failed; empty on success
  double slip_probability = 0.0;  // success: the chance it slips during the lift
};

// The camera's mounting error of a scene, in the gripper frame (x = image x).
struct CameraMountError {
  double dx_m = 0.0, dy_m = 0.0, droll_rad = 0.0;
};

// What the camera sees now: the scene with every object where it is (a held
// object lifted with the gripper) and the camera pose.
struct CameraView {
  vision::TabletopScene scene;
  vision::CameraPose camera;
};

class SimWorld {
 public:
  explicit SimWorld(SimConfig config = {});  // validates, then reset(config.seed)

  // A new scene from `seed` (uncluttered or cluttered as configured): base at
  // the origin, the TCP under the scene's imaging camera pose, gripper open,
  // nothing held, commands zero, pending faults cleared (counts kept).
  void reset(std::uint64_t seed);
  // The same with a given scene (objects standing on the table or stacked as
  // by the scene generator: each on the highest earlier footprint it overlaps).
  void load_scene(const vision::TabletopScene& scene);

  // Commands (kept until replaced). Returns the clamped command actually used.
  teleop::Twist set_arm_command(const teleop::Twist& camera_frame_twist);
  teleop::Twist set_base_command(const teleop::Twist& base_frame_twist);
  void zero_commands();
  // Close (true) or open (false). Closing an open gripper tries a grasp;
  // opening releases what is held. Repeating the current state does nothing
  // (the result says so).
  GraspResult set_gripper(bool close);

  // Puts the TCP at a base-frame pose (clamped to the workspace), without
  // motion or collision checks: for tests and tools, not for the station.
  void set_arm_pose(const ArmPose& base_frame_pose);

  // Integrates the commands for dt seconds (> 0), with limits and collisions.
  void step(double dt_s);

  // State.
  ArmPose arm_pose() const;  // TCP, world frame
  BasePose base_pose() const { return base_; }
  ArmPose arm_local() const { return arm_; }  // TCP, base frame
  bool gripper_closed() const { return closed_; }
  int held_object() const { return held_; }  // in the fingers now: 1-based id, -1 = none
  // The held object survived the slip window of the lift: the grasp succeeded.
  bool hold_verified() const { return held_ > 0 && verified_; }
  // How far the TCP is above where the gripper closed on the held object (0 = none held).
  double lift_m() const;
  CameraMountError camera_mount_error() const { return mount_; }  // ground truth, for tests
  bool in_collision() const { return colliding_; }
  double time_s() const { return time_s_; }
  std::uint64_t seed() const { return seed_; }
  std::uint64_t reset_count() const { return resets_; }
  const vision::TabletopScene& scene() const { return scene_; }  // objects where they are now
  // Grasp height (TCP z) of object id (1-based): its bottom + thickness / 2.
  double grasp_height_m(int object_id) const;
  double object_bottom_m(int object_id) const;
  vision::CameraPose camera_pose() const;
  CameraView camera_view() const { return {scene_, camera_pose()}; }
  const SimConfig& config() const { return config_; }

  // Faults since the last call, oldest first.
  std::vector<Fault> take_faults();
  const FaultCounts& fault_counts() const { return counts_; }

 private:
  struct Placed {  // per object: what the scene does not say
    double bottom_m = 0.0;
    double thickness_m = 0.0;
  };
  struct Attachment {                                 // held object pose in the gripper frame
    double dx = 0.0, dy = 0.0, dyaw = 0.0, dz = 0.0;  // dz = object bottom - TCP z
  };

  ArmPose to_world(const BasePose& base, const ArmPose& local) const;
  // The lowest TCP z allowed at a world pose (max over gripper parts of the
  // surface under them); `hit` gets the object that sets it (-1 = table/none),
  // `by_held` whether the held object's underside sets it.
  double floor_z(const ArmPose& world, int* hit, bool* by_held = nullptr) const;
  void move_held(const ArmPose& world);
  void drop_held();  // onto the surface under it; the gripper stays as it is
  // The object the closing fingers judge (1-based id, -1 in an empty scene) and
  // its centre's distance from the TCP.
  std::pair<int, double> object_at_fingers(const ArmPose& pose) const;
  void decide_slip(int object_id, double centre_error_m, double angle_error_rad, double height_error_m);
  void check_slip();
  void give(bool arm, const teleop::Twist& twist);
  void apply_due_commands();
  ArmPose integrate_arm(double dt);
  BasePose integrate_base(double dt);
  void record(FaultKind kind, std::string message, int object_id = -1);

  SimConfig config_;
  vision::TabletopScene scene_;
  std::vector<Placed> placed_;
  std::uint64_t seed_ = 0;
  std::uint64_t resets_ = 0;
  BasePose base_;
  ArmPose arm_;            // base frame
  teleop::Twist arm_cmd_;  // in effect now (after the latency)
  teleop::Twist base_cmd_;
  teleop::Twist arm_vel_;  // actual velocity (after the lag)
  teleop::Twist base_vel_;
  struct Pending {
    double due_s = 0.0;
    bool arm = true;
    teleop::Twist twist;
  };
  std::vector<Pending> pending_;  // commands given, not yet in effect; oldest first
  CameraMountError mount_;
  std::uint64_t grasps_ = 0;   // grasp attempts since the reset (seeds each slip draw)
  double close_z_ = 0.0;       // TCP z when the gripper closed on the held object
  double slip_lift_m_ = -1.0;  // the lift at which the held object slips; < 0 = it does not
  bool verified_ = false;
  double slip_p_ = 0.0;
  int slipped_ = -1;  // the object that slipped out, below the closed fingers until they rise above it
  std::string slip_why_;
  bool closed_ = false;
  int held_ = -1;
  Attachment attach_;
  bool colliding_ = false;
  bool clamping_ = false;
  bool arm_clamped_ = false;  // the last arm command was clamped (a fault at the onset only)
  bool base_clamped_ = false;
  double time_s_ = 0.0;
  FaultCounts counts_;
  std::vector<Fault> faults_;
};

// The gripper's closing axis and the object's grasp direction: the angle
// between them in [0, pi/2] (0 = fingers across the short side).
double grasp_misalignment_rad(const vision::TabletopObject& object, double roll_rad);

// SlipModel's probability for the errors at closing (metres, radians; >= 0).
double slip_probability(const SlipModel& model, double centre_error_m, double angle_error_rad, double height_error_m);

}  // namespace vap::sim
