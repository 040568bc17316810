// The autonomous pick (thesis §4.1.16 and §6.1): from
// the wrist camera's vision results alone, choose an object, centre the gripper
// over it, align the fingers across its short side, lower to its grasp height,
// close and lift. Pure logic, no ROS, no clock of its own: the caller passes
// the time and what was sent to the robot, and feeds the returned twist and
// gripper command to the robot.
//
// What it uses. Only vision: VisionResult objects (centroid, grasp angle),
// distances.plane_m (camera to table) and the aligned depth frame (16UC1 mm,
// for the camera-to-top distance of the target), plus the arm displacement
// actually sent to the robot between steps (dead reckoning, see below), and,
// when the station has it, the measured arm pose (ArmPoseSample: arm/pose).
//
// Geometry (sim_world.hpp, teleop/command.hpp). The camera looks down the
// gripper's axis, camera_offset_m above the tool centre point (TCP), so the
// TCP is under the image centre (cx, cy): an object whose centroid is at pixel
// (u, v) and whose top is Z metres from the camera is at
//     ex = (u - cx) Z / fx,  ey = (v - cy) Z / fy      (camera frame, metres).
// The fingers close along image x, so an object is aligned when its on-screen
// grasp angle a is 0 or 180°; a changes at da/dt = +wz, so eroll = -a wrapped
// to (-90°, 90°]. The object's height is h = plane - Z (measured while high
// above it and then kept). What it stands on, b (0: the table), is first
// looked for under the object: on the sides that face the camera's axis the
// camera sees past the object's top edge, down its side wall to what the
// object stands on, and a depth sample whose surface point lies under the
// object's top footprint is such a view (whatever the camera sees under the
// object is at most as high as its support, and where the support reaches
// the edge, it is the support). b is also read in a thin band just outside
// its mask (VisionResult::labels), per direction around it: a stacked
// object's support shows there wherever the object sticks out over it, even
// as a sliver, as the highest surface below the object's top in enough
// directions; but so does a touching neighbour lower than its top. So the
// band's surface counts where nothing is seen under the object (seen
// straight from above), or where it is seen only on the far sides (then the
// selector wants room at the lower grasp height too), but not where the view
// under the object in the same directions shows something lower (it is a
// neighbour; docs/simulator.md has the rules). Its thickness is
// t = h - b, its grasp height b + t/2 (the middle of its side, thesis §6.1),
// where the camera-to-top distance is camera_offset_m - t/2:
// ez = Z - (offset - t/2).
//
// Clutter (thesis §6.2: collisions with non-target items are hard faults).
// The selector looks at select_frames frames and ranks the candidates of
// the last: first those not where a pick of this trial failed
// (note_run_failed), then those whose fingers and palm have room at the
// grasp height (see PickBehaviorConfig), then those without room by how
// much is in the way (whole millimetres: the least first), then those whose
// detection was not steady over the frames (its grasp angle, so where its
// fingers go, is not known); within each, the ones on top of the pile (no
// surface higher than their top in a ring around the mask: nothing rests on
// them, nothing beside them is taller), then the nearest to the image
// centre. The room is tested where the fingers and the
// palm will be, in metres across the camera's axis: every depth sample is
// back-projected, and those whose point lies in a finger's (or the palm's)
// column count, so the test does not depend on where it is seen from (testing
// the line of sight to a fingertip instead made a tall object's own top hide
// its fingertips close up, though not from high up: the descent then refused
// the object the selector had chosen, on every attempt). From high up
// neighbours can hide surfaces and the target's centre is less sure; so the
// selection widens the columns by far_margin_m, and the descent re-checks
// close up (camera within recheck_range_m of the target's top, the camera
// above it) and stops before touching anything:
// "descent would collide: ...". Trying another candidate then is
// max_candidate_retries (off by default: thesis §6.2, autonomous modules do
// not retry).
//
// Dead reckoning. Every error is kept as an estimate that the displacement of
// the arm moves between measurements: measured (the arm pose's change between
// two steps, turned into the camera frame) when both steps had a pose, else
// the displacement sent to the robot (de = -sent travel, per axis; the
// rotation of the (ex, ey) vector by the roll is neglected: it is mm-sized).
// The travel is what left the station after safety (ControlStatus::arm_travel),
// not what the behaviour asked for: a command zeroed by the e-stop or a
// watchdog moved nothing, so an e-stopped lift never "completes". When the
// target is not detected (segmentation drops it for a few frames, or it fills
// the view), ex, ey and eroll come from the estimate; when its depth sample is
// unusable (holes, out of the depth range), ez does; during the descent an
// undetected target's depth is read at the image centre (it is under the
// camera). The lift (lift_m up after closing) is dead reckoned throughout. A
// real arm lags its commands and a blocked one does not move at all: the pose
// tells what happened, the sent travel only what was asked.
//
// Phases: kSelect (nearest object to the image centre with room for the
// fingers, see PickBehaviorConfig) -> kCentre (ex, ey) ->
// kAlign (and eroll) -> kDescend (and ez) -> kClose (gripper closed, wait) ->
// kLift -> kDone; kFailed with a reason on a phase or total timeout, when
// the target is lost before the descent, when the close-up re-check finds no
// room for the gripper, or when the descent is blocked.
//
// Goals: the executive runs the five bin-picking
// subtasks of thesis §6.1 one at a time, autonomously or by the operator, in
// any order the task graph allows (select -> xy -> height/yaw either way ->
// grasp, or xy by hand first). So the pick is also runnable one goal at a time
// (begin(goal)); PickGoal::kFullPick is the whole sequence above, the default.
// Each goal runs the phases it needs and ends in kDone as soon as its
// criterion holds (phase() is then kDone with the goal's own completion, and
// the arm stops), or kFailed with a reason:
//  - kSelect (object_selection): the target is chosen (the selector above);
//  - kCentre (xy_positioning): ‖(ex, ey)‖ < centred_m;
//  - kAlign (yaw_rotation): |eroll| < aligned_rad, centring meanwhile;
//  - kDescend (height): |ez| < at_height_m and ‖(ex, ey)‖ < centred_m,
//    centring and aligning meanwhile. The descent starts, as in the full pick,
//    once centred within start_descent_m and aligned within start_descent_rad:
//    the open fingers are 2 finger_offset_m apart along the closing axis, so
//    lowering them unaligned (or rotating them at the grasp height) would put
//    one on any object longer than the opening. Thus "height, then yaw" (the
//    graph allows both orders) runs a coarse alignment (5°) inside the height
//    goal and leaves the fine one (2°, not required for the height's kDone) to
//    the yaw goal, which then turns at the grasp height; "yaw, then height"
//    aligns fully first. Both orders end in the same pose.
//  - kGraspLift (grasp_lift): with a target, first the fingers to its grasp
//    height, centred and aligned (kCentre, kAlign, kDescend as in the full
//    pick, without the close-up clearance check: the operator may have
//    lowered them, off centre or at a misjudged height); then, or at once
//    without a target (it grasps whatever the arm is at), close, wait
//    close_wait_s, lift lift_m (dead reckoned).
// Between goals the target is KEPT (and its measured height): a goal that needs
// one and has none selects it itself, as the thesis's autonomous selector
// (nearest the image centre; the step says so in AutonomousStep::note). As a
// manual module in between may move the arm, the target is re-associated by
// centroid (nearest within association_gate_px of its last centroid; while a
// goal moves the arm, of where the dead-reckoned errors put it, among the
// detections of its size and of its height above the table:
// association_area_ratio, association_height_m): feed the
// frames between goals to observe(), which follows it frame to frame without
// commanding anything; a goal's first frame also searches a wider gate
// (reacquire_gate_px) in case frames were missed. The dead-reckoned errors are
// dropped at begin() (the operator's motion is unknown) and re-measured: until
// the target is seen again the goal holds still (failing after
// max_lost_frames).
// set_target() is the manual object selection (the operator's click).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "teleop/command.hpp"
#include "teleop/controllers.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::behaviors {

// The measured tool centre point (TCP) in the world frame (the table frame:
// x, y on the table, z up; roll = the world angle of the image +x axis, from
// world +x towards world +y), as the robot's arm/pose reports it.
struct ArmPoseSample {
  double x_m = 0.0, y_m = 0.0, z_m = 0.0, roll_rad = 0.0;
};

enum class PickPhase { kSelect, kCentre, kAlign, kDescend, kClose, kLift, kDone, kFailed };
const char* to_string(PickPhase phase);

// What one run of the behaviour achieves (see the file comment).
enum class PickGoal { kSelect, kCentre, kAlign, kDescend, kGraspLift, kFullPick };
const char* to_string(PickGoal goal);  // "select", "centre", "align", "descend", "grasp_lift", "full_pick"
// The goal of a task file's `behavior:` key (resources/tasks/*.yaml):
// object_selection, xy_positioning, yaw_rotation, height, grasp_lift; nullopt
// for any other name. kFullPick has no task name.
std::optional<PickGoal> goal_for_behavior(const std::string& name);

struct PickBehaviorConfig {
  vision::CameraIntrinsics intrinsics;  // of the colour/depth frames
  double camera_offset_m = 0.20;        // camera optical centre above the TCP
  teleop::ArmControllerConfig controller;
  // The phases overlap: centring goes on while aligning, aligning while
  // descending; each hand-over has a coarse threshold, the close a fine one.
  double start_align_m = 0.015;                    // kCentre -> kAlign: ‖(ex, ey)‖ below this
  double start_descent_m = 0.005;                  // kAlign -> kDescend: ‖(ex, ey)‖ below this
  double start_descent_rad = 0.08726646259971647;  // and |eroll| below this (5°)
  double centred_m = 0.005;                        // kDescend -> kClose: ‖(ex, ey)‖ below this,
  double aligned_rad = 0.03490658503988659;        // |eroll| below this (2°)
  double at_height_m = 0.004;                      // and |ez| below this; also the lift's tolerance
  double min_object_height_m = 0.008;              // thinner detections (paper, cards) are not chosen
  // Close up during the descent, a box nearly as wide as long can be read
  // across either side from one frame to the next (its grasp angle jumps by
  // tens of degrees); a reading this far from the alignment reached before
  // the descent (dead-reckoned since) is not taken: 20°.
  double descent_roll_jump_rad = 0.3490658503988659;
  // Selection prefers objects whose fingers have room: under each finger disc
  // (finger_radius_m, at finger_offset_m either side along the grasp
  // direction) the highest surface (from depth) must be at least
  // finger_clearance_m below the grasp height, and under the palm
  // (palm_radius_m around the axis, finger_length_m above the fingertips) at
  // least that much below the palm (else the open gripper would land on a
  // neighbour). With no such object, the one least in the way is taken. The geometry is
  // the simulated gripper's (sim/sim_world.hpp); the radius has a margin for
  // the position error of a finger seen from high up.
  double finger_offset_m = 0.05;  // half the gripper opening
  double finger_radius_m = 0.010;
  double finger_clearance_m = 0.005;
  double palm_radius_m = 0.025;
  double finger_length_m = 0.05;
  // Where the gripper lands relative to where the camera puts it: centring
  // the target in the image centres the camera, and the camera-to-gripper
  // mounting (hand-eye calibration) is only known to within this, per axis
  // (2 sigma of the scene profiles' camera_mount.xy_error_sd_m, 3 mm; see
  // docs/simulator.md). The finger and palm discs of the clearance checks are
  // widened by it, so an object that leaves the open fingers less room than
  // the calibration's tolerance is ranked as having none: one nearly as wide
  // as the opening (a finger would land on the edge of its own top), or one
  // with a neighbour that close (thesis §6.2: either collision is a hard
  // fault, and an autonomous module does not retry it).
  double mount_tolerance_m = 0.006;
  // The clearance is checked in metres across the camera's axis, so from high
  // up (the selection) and close up (the descent's re-check) it is the same
  // test; the selection widens the discs by far_margin_m more for what it
  // cannot resolve from there: the target's centre (its mask takes in the
  // side walls it sees in perspective) and the coarser pixels.
  double far_margin_m = 0.002;
  // The selection looks at select_frames frames (the arm still) before it
  // chooses, and takes a candidate's grasp angle as known only when every one
  // of them shows a detection within select_match_px of it whose angle is
  // within select_angle_rad of this frame's. In a pile the segmentation cuts
  // some pieces differently on every frame (a sliver between two objects, its
  // angle wandering by 20-30°); the clearance from high up was tested where
  // the fingers would go at that frame's angle, so such a candidate is ranked
  // with those that have no room, else the close-up re-check refuses it
  // (thesis §6.2: the refusal is a hard fault).
  int select_frames = 5;
  double select_match_px = 8.0;
  double select_angle_rad = 0.17453292519943295;  // 10°
  // Top of the pile: no surface higher than the object's top by more than
  // pile_tolerance_m (depth noise) within pile_ring_m of its mask.
  double pile_ring_m = 0.02;
  double pile_tolerance_m = 0.005;
  // The support (see the file comment): the band from support_gap_px to
  // support_gap_px + support_band_m around the mask (the gap skips the mask's
  // ragged edge), split into 5° directions around the centroid; a flat
  // surface counts when it is the highest surface below the object's top in
  // at least support_min_share of the directions that see any (within one
  // 5 mm bin). support_ring_m bounds the ring whose usable samples make the
  // surroundings known at all.
  int support_gap_px = 3;
  double support_ring_m = 0.015;
  double support_min_share = 0.025;
  double support_band_m = 0.005;  // the support cue's band (sectors of it), beyond the gap
  // The view under the object (see the file comment): a sample counts when
  // its surface point lies under the object's top more than support_gap_px
  // inside the mask's edge (a neighbour touching the object lies just outside
  // it, and the mask's edge is ragged by a pixel or two); the support seen
  // there is the highest 5 mm bin of at least support_under_min_px samples.
  int support_under_min_px = 8;
  // The descent re-checks the clearance once the camera is this close to the
  // target's top (or at its start when already closer).
  double recheck_range_m = 0.30;
  // After a failed clearance re-check, this many other candidates may be
  // tried (full pick only). 0: off (thesis §6.2: autonomous modules do not
  // retry after a failure).
  int max_candidate_retries = 0;
  // kDescend fails as blocked when ez has not dropped by stall_m in stall_s.
  double stall_m = 0.005;
  double stall_s = 1.0;
  double association_gate_px = 80.0;  // the target is the object nearest its last centroid within this
  double reacquire_gate_px = 160.0;   // the same on a goal's first frames, until it is found (>= the gate)
  // A detection whose area on its top (pixels at its depth, m²) is more than
  // this factor larger or smaller than the target's last is not the target:
  // in a pile the segmentation merges it with its neighbours on some frames
  // (one blob, its centroid elsewhere) and splits it on others, and following
  // that blob hands the target to whichever object is nearest it next frame.
  double association_area_ratio = 1.6;
  // Nor, before the descent, is a detection whose top stands more than this
  // higher or lower above the table than the target's when last seen: where
  // the pile splits into pieces of the target's size, one 72 px away at the
  // table's height took over the target while the arm centred over it, and the
  // descent's close-up check then found the pile beside that piece in the
  // fingers' way ("descent would collide", 86 mm over the grasp height).
  double association_height_m = 0.02;
  int min_height_samples = 3;  // depth samples of the target's height before a descent
  int depth_window_px = 5;     // half-side of the depth window at the centroid
  double depth_min_m = 0.11;   // depth samples outside [min, max] are unusable
  double depth_max_m = 3.0;
  // Frames in a row without the target (before the descent) -> kFailed; in
  // between, the errors are dead reckoned from the last sighting.
  int max_lost_frames = 45;
  double close_wait_s = 0.3;  // gripper closing time before the lift
  double lift_m = 0.05;
  double phase_timeout_s = 8.0;
  double total_timeout_s = 30.0;
  void validate() const;  // throws std::invalid_argument "PickBehaviorConfig.<key>: ..."
};

struct AutonomousStep {
  PickPhase phase = PickPhase::kSelect;
  teleop::ArmError error;  // what the controller was given
  teleop::Twist arm;       // camera-frame arm twist (from the ArmController)
  // Open in the goals before the grasp (the fingers go down open), closed from
  // the close on; a finished goal's steps repeat what it left.
  teleop::Gripper gripper = teleop::Gripper::kOpen;
  // Set on the step that chose the target: where to click to start the
  // pipeline's tracker on it (VisionPipeline::select_target), e.g. for the HUD.
  std::optional<cv::Point> start_tracking_at;
  bool dead_reckoning = false;  // ez came from dead reckoning this step
  std::string failure;          // kFailed: why
  std::string note;             // e.g. "no target: selected the nearest object" (the step that did)
};

class PickBehavior {
 public:
  explicit PickBehavior(PickBehaviorConfig config = {});  // validates

  // Starts `goal` (ending any running one), keeping the target and its
  // measured height; its timeouts count from the next step(). Without a
  // begin(), the first step() begins kFullPick (the whole pick in one run).
  void begin(PickGoal goal);
  // One control step on the newest vision result and its depth frame (16UC1
  // mm; may be empty: then nothing is measured from depth). now_s does not
  // decrease; it is the behaviour's clock (the caller leaves paused time out
  // of it, see PickRunner). `sent` is the arm displacement sent to the robot
  // since the previous step, camera frame, per axis the integral of the sent
  // twist (vx -> x metres, ..., wz -> roll radians): differences of
  // ControlStatus::arm_travel. The goal's first step ignores it (its errors
  // are measured anew). Once the goal is done or failed, steps return that
  // phase and no motion (the gripper as the goal left it) until the next
  // begin().
  // `pose`: the arm's measured pose now, if the robot reports one; between two
  // steps with a pose, its change replaces `sent` (see "Dead reckoning").
  AutonomousStep step(const vision::VisionResult& vision, const cv::Mat& depth, double now_s, const teleop::Twist& sent,
                      const std::optional<ArmPoseSample>& pose = std::nullopt);
  // A frame while no goal steps (the operator drives, or the goal is paused):
  // follows the target by centroid, commands nothing, changes no estimate or
  // timer. Also remembers the objects for set_target().
  void observe(const vision::VisionResult& vision, const cv::Mat& depth);
  // Manual object selection: the operator clicked image_px in the last frame
  // seen (step or observe). The target becomes the detected object whose
  // centroid is nearest the click within association_gate_px, else the click
  // itself (an object segmentation merged or missed; the next frames associate
  // it by centroid). Returns the target's centroid. Resets the measured height.
  cv::Point2d set_target(cv::Point2d image_px);
  void clear_target();
  void reset();  // no target, no goal: as constructed
  // The run of the task after this behaviour's last selection failed (a hard
  // fault restarts it from the imaging pose, thesis §6.2.1): later
  // selections take that object only when every other candidate failed too.
  // The scene stays as it was, and a robot that chose by the same rule
  // again would fail the same way again, run after run, until the trial's
  // limit. A manual selection (set_target) is not remembered.
  void note_run_failed();

  PickGoal goal() const { return goal_; }
  PickPhase phase() const { return phase_; }
  // The goal ended (kDone or kFailed).
  bool finished() const { return phase_ == PickPhase::kDone || phase_ == PickPhase::kFailed; }
  // The target's centroid where it was last seen (image pixels), if chosen.
  std::optional<cv::Point2d> target_px() const;
  teleop::Gripper gripper() const { return gripper_; }  // as last commanded
  const std::string& failure() const { return failure_; }
  double phase_started_s() const { return phase_start_s_; }
  // The target's thickness (top minus what it stands on), once measured.
  std::optional<double> object_height_m() const { return height_m_; }
  const PickBehaviorConfig& config() const { return config_; }

 private:
  struct Measurement {
    bool found = false;
    int label = 0;  // in VisionResult::labels (objects index + 1)
    cv::Point2d centroid_px;
    double grasp_angle_deg = 0.0;
    std::optional<double> top_m;  // camera to the object's top
  };

  // The median of the usable depth samples (metres) in the square window of
  // depth_window_px at px; nullopt when fewer than a third are usable.
  std::optional<double> depth_at(const cv::Mat& depth, cv::Point2d px) const;
  // What surrounds an object's mask, heights above the table (see the file comment).
  struct Surroundings {
    double highest_m = 0.0;           // within pile_ring_m
    std::optional<double> support_m;  // the flat surface it stands on; nullopt: the table
    bool seen_under = false;          // support_m was seen under the object (else read in the band)
    std::optional<double> refuted_m;  // the band's reading, refuted by the view under the object
    // The band's reading stands unverified (seen only on the far sides), and
    // this lower surface was seen under the object: the support may be as low.
    std::optional<double> unverified_under_m;
  };
  struct UnderView {
    std::optional<double> highest_m;   // the highest surface seen under the object (0: the table)
    std::vector<double> sector_max_m;  // per band sector, the highest seen under it there (-inf: none)
  };
  std::optional<Surroundings> surroundings(const vision::VisionResult& vision, int label, const cv::Mat& depth,
                                           double plane_m, double top_m) const;
  // What is seen under the object's top footprint in the region roi of the
  // frame (see support_under_min_px), heights above the table, per sector
  // around centroid (roi pixels) as the band's; highest_m nullopt when too
  // few samples lie under it. The table counts (0).
  UnderView support_seen_under(const cv::Mat& labels_roi, int label, cv::Rect roi, cv::Point2d centroid,
                               const cv::Mat& depth, double plane_m, double top_m) const;
  // Checks the band's reading s.support_m against the view under the object
  // (sector by sector) and sets s.support_m, seen_under, refuted_m and
  // unverified_under_m.
  void check_support_under(const UnderView& under, const std::vector<std::optional<double>>& band,
                           Surroundings& s) const;
  // The highest surface (a low quantile of the depth, metres from the camera)
  // in the vertical column over the disc of radius_m at centre_m (metres
  // across the camera's axis, camera frame), from the samples whose
  // back-projected point lies in it; nullopt when too few do (unknown).
  // far_m: the farthest surface there (the table).
  std::optional<double> column_top(const cv::Mat& depth, cv::Point2d centre_m, double radius_m, double far_m) const;
  // Whether the open fingers and the palm have room at the grasp height of an
  // object seen at o_px (grasp angle angle_deg), top_m away and thickness_m
  // thick (the table far_m away), each disc widened by margin_m besides the
  // mount tolerance. Unknown depth (out of view, holes, hidden) is not held
  // against it.
  struct Clearance {
    double shortfall_m = 0.0;  // > 0: the worst part lacks this much of finger_clearance_m
    std::string problem;       // what is in the way ("" with room)
  };
  Clearance clearance(cv::Point2d o_px, double angle_deg, const cv::Mat& depth, double top_m, double thickness_m,
                      double far_m, double margin_m) const;
  // The target in this frame: the detection nearest where it is expected,
  // within association_gate_px. stepping: a goal moves the arm, so it is
  // expected where the dead-reckoned errors put it, and only a detection of
  // its size counts (association_area_ratio); else (observe()) the nearest to
  // where it was last seen, as the HUD has always followed it.
  Measurement measure(const vision::VisionResult& vision, const cv::Mat& depth, bool stepping);
  cv::Point2d expected_centroid_px(bool stepping) const;
  std::optional<double> top_area_m2(const vision::DetectedObject& o, std::optional<double> top_m) const;
  bool target_sized(const vision::DetectedObject& o, std::optional<double> top_m) const;  // see association_area_ratio
  // See association_height_m: true when either height is unknown, or from the descent on.
  bool target_high(std::optional<double> top_m, std::optional<double> plane_m) const;
  // The selector (see the file comment), or nullptr. Skips the object at
  // excluded_px_ (a rejected candidate).
  const vision::DetectedObject* choose(const vision::VisionResult& vision, const cv::Mat& depth) const;
  // See select_frames: o (of the newest frame) was seen alike on every one.
  bool steady(const vision::DetectedObject& o) const;
  void new_target(cv::Point2d centroid_px);  // forgets the measured height and the estimates
  void collect_height(const Measurement& m, const vision::VisionResult& vision, const cv::Mat& depth, double plane_m);
  void fix_object_height();  // from the samples collected high up, once
  void enter(PickPhase phase, double now_s);
  void finish(double now_s);  // the goal's criterion holds: kDone
  AutonomousStep fail(const std::string& why, double now_s, std::string note);

  // What one phase decided on a step: the errors for the controller, or no
  // motion (`still`: a wait, or the goal just ended), or a failure.
  struct PhaseStep {
    teleop::ArmError error;
    bool still = false;
    std::string failure;  // non-empty: the goal fails with it
  };
  // The displacement since the previous step, camera frame: measured by the
  // pose when both steps had one, else `sent`.
  teleop::Twist displacement(const teleop::Twist& sent, const std::optional<ArmPoseSample>& pose);
  void dead_reckon(const teleop::Twist& moved);
  std::string timeout_failure(double now_s) const;   // "" within the phase and total timeouts
  void sight(const Measurement& m, double range_m);  // ex, ey, eroll from a sighting range_m away
  PhaseStep step_select(const vision::VisionResult& vision, const cv::Mat& depth, double now_s, AutonomousStep& out);
  PhaseStep step_centre_align(const vision::VisionResult& vision, const cv::Mat& depth, double now_s);
  bool centre_align_progress(const teleop::ArmError& error, double now_s);  // true: the goal is done
  PhaseStep step_descend(const vision::VisionResult& vision, const cv::Mat& depth, double now_s, AutonomousStep& out);
  std::string descent_stall(double ez, double now_s);  // "" while ez keeps dropping
  // The close-up clearance check (once per descent): "" when clear (or not
  // close yet), else the failure; with retries left, the next candidate is
  // selected instead (phase kSelect, "" returned).
  std::string recheck_clearance(const Measurement& m, const cv::Mat& depth, std::optional<double> plane_m,
                                double now_s);
  PhaseStep step_close(double now_s);
  PhaseStep step_lift(double now_s);

  PickBehaviorConfig config_;
  teleop::ArmController controller_;
  PickGoal goal_ = PickGoal::kFullPick;
  PickPhase phase_ = PickPhase::kSelect;
  teleop::Gripper gripper_ = teleop::Gripper::kOpen;
  bool have_target_ = false;
  bool reacquiring_ = false;                          // wider gate until the target is seen after begin()
  std::vector<vision::DetectedObject> last_objects_;  // of the last frame (set_target)
  std::string failure_;
  std::string note_;  // reported on the goal's next step
  double start_s_ = -1.0;
  double phase_start_s_ = 0.0;
  cv::Point2d last_centroid_px_;
  int lost_frames_ = 0;
  std::optional<double> height_m_;  // thickness (kept once measured high up)
  double height_sum_ = 0.0;         // of the top above the table
  int height_samples_ = 0;
  std::vector<double> band_support_m_;  // the support read in the band, per frame (0 = the table)
  std::vector<double> refuted_m_;       // band readings the view under the target refuted
  // The support seen under the target, per frame that saw under it
  // (fix_object_height takes the highest that frames did not refute).
  std::vector<double> under_support_m_;
  // Last measured errors, dead reckoned with the travel sent since then (ex,
  // ey, eroll from the last sighting; ez from the last good depth sample).
  teleop::ArmError estimate_;
  bool have_xy_estimate_ = false;
  double sight_range_m_ = 0.4;            // the range of the last sighting (scales estimate_ back to pixels)
  std::optional<double> target_area_m2_;  // the target's area on its top when last seen
  std::optional<double> target_top_h_m_;  // its top's height above the table when last seen
  std::optional<double> ez_estimate_;
  double lift_remaining_m_ = 0.0;
  double stall_ref_m_ = 0.0;  // kDescend: ez at stall_ref_s_
  double stall_ref_s_ = 0.0;
  bool rechecked_ = false;                                         // the descent's close-up clearance check ran
  int retries_ = 0;                                                // candidates rejected in this goal
  std::optional<cv::Point2d> excluded_px_;                         // the rejected candidate, for the next selection
  std::vector<std::vector<vision::DetectedObject>> select_views_;  // the selection's frames so far
  // Where this behaviour's last selection found its target (the imaging
  // pose), and where the targets of its selections were whose run of the
  // task then failed (note_run_failed): for as long as the behaviour lives.
  std::optional<cv::Point2d> selected_px_;
  std::vector<cv::Point2d> failed_picks_px_;
  std::optional<ArmPoseSample> last_pose_;  // at the goal's previous step
};

}  // namespace vap::behaviors
