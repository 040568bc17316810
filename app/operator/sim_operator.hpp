// The simulated operator: does the manual modules of the bin-picking task
// through the inputs a person uses (joystick axes and buttons, clicks on the
// HUD, the E key for "I made a mistake, again") from what a person sees (the
// camera frame and the HUD's overlays), with a human's limits: reaction time,
// corrective sub-movements, noisy steering, misjudged depth and angle, and
// practice. docs/simulated-operator.md gives the model and its sources.
//
// No ground truth: everything it knows of the world comes from OperatorView,
// which holds only what the station's screen shows. It follows the object it
// works on by its own eyes (the HUD's target box only while the box stays on
// it) and remembers, within a trial, where its picks failed.
//
// Per manual module (OperatorView::manual_behavior, thesis §6.1 P_1..P_5):
//  - object_selection: looks for an object (the most room for the fingers,
//    nearest the centre, by the boxes and their height labels; not a flat
//    card, not one whose pick failed in this trial while another is there;
//    after xy by hand the one it centred), points at it (Fitts's
//    law), clicks, checks the HUD's target box, then pulls the trigger (or
//    presses E when it sees it took the wrong object);
//  - xy_positioning: mode button to ARM XY, steers the target (before any
//    selection: the object it chooses as for the selection) to the image
//    centre (the reticle: the gripper is under it), trigger;
//  - yaw_rotation: ARM ROLL and twist until the target's grasp line is level
//    (while the view has lost the object: the line last seen, in this module
//    or the ones since the selection, turned by the roll dial since), trigger; or (Subject::params.prefers_yaw_select)
//    YAW SELECT, twist the proposed line onto the grasp line, trigger, and the robot turns;
//  - height: ARM Z, lowers until the centre read-out says the fingertips are
//    at half the object's height (thickness = side read-out - centre read-out;
//    the fingertips are fingertip_offset_m below the camera; the side
//    read-outs alone while the centre one shows the table), never into the
//    lowest quarter of the object's side (the side read-outs show the table);
//    for an object lying on another one (its box over a lower one's, by the
//    HUD's height labels when it chose it) the same above that support;
//  - grasp_lift: gripper button, ARM Z, lifts until the side read-outs grew
//    by lift_m, trigger.
// Before a trigger that ends a steered module it takes a second look with a
// fresh judgement; when that disagrees with the first by more than the
// notice threshold it notices (notice_probability) and presses E.
//
// Buttons are held like a person's presses (press_hold_s, then released at
// least release_s before the next one): the rig turns the held state into
// press/release edges. The stick values are the physical deflection (+y
// pushed forward) before the station's axis shaping (deadzone): the operator
// pushes past the deadzone it has learnt (stick_deadzone, twist_deadzone).
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "teleop/joystick_state.hpp"
#include "teleop/modes.hpp"
#include "vision/pipeline.hpp"

namespace vap::simop {

// One subject's traits (drawn by population.hpp). Times in seconds. The
// defaults are the population's average practised subject (calibrated against
// thesis table 6.2, docs/simulated-operator.md).
struct OperatorParams {
  double reaction_median_s = 0.45;  // log-normal reaction time: median and
  double reaction_sigma = 0.25;     //   sigma of its log
  double fitts_a_s = 0.10;          // sub-movement duration a + b log2(2D/W + 1)
  double fitts_b_s = 0.12;
  double steering_gain = 1.0;       // deflection against what its internal model of the rate asks for
  double steering_noise = 0.10;     // multiplicative noise on each deflection
  double overshoot = 0.10;          // fraction by which a sub-movement overshoots
  double position_noise_px = 3.0;   // perceptual noise of a position on screen
  double angle_noise_deg = 1.5;     // of an angle on screen (against level: the oblique effect)
  double depth_noise_m = 0.0025;    // of the goal depth worked out from the HUD's read-outs (mm digits)
  double notice_probability = 0.6;  // chance of noticing a mistake before confirming it
  double learning_rate = 1.0;       // power law of practice: time - T_practised ∝ trial^-rate
  double first_trial_factor = 1.5;  // trial 1 against a practised operator
  // Added by the model (docs/simulated-operator.md).
  double dwell_s = 0.15;              // pause between sub-movements (intermittent control)
  double look_s = 0.25;               // a glance at an indicator after a press
  double press_hold_s = 0.12;         // how long a button is held
  double release_s = 0.10;            // released at least this long between presses
  double xy_tolerance_px = 5.0;       // "centred" for this subject
  double angle_tolerance_deg = 2.0;   // "level"
  double height_tolerance_m = 0.003;  // "at the height"
  double lift_m = 0.05;               // how far it lifts
  double fingertip_offset_m = 0.20;   // camera to fingertips, as the subject was told
  double lead_s = 0.15;               // how long the arm coasts after a release, as the subject has learnt it
  double give_up_s = 20.0;            // a module attempt this long without success: E
  bool prefers_yaw_select = false;    // yaw by the YAW SELECT gesture instead of ARM ROLL
  double stick_deadzone = 0.10;       // the stick's deadzones as the subject has learnt them
  double twist_deadzone = 0.15;
};

struct Subject {
  std::string id;  // "s01", ...
  OperatorParams params;
};

// What the station's screen shows at one tick.
struct OperatorView {
  double time_s = 0.0;
  cv::Mat colour;                                          // the camera frame on the HUD (BGR8); may be empty
  std::vector<vision::DetectedObject> objects;             // the HUD's object boxes
  std::optional<cv::Point2d> target_px;                    // the HUD's tracked target, if any
  std::optional<double> target_grasp_deg;                  // its grasp line on screen
  std::optional<double> centre_m, left_m, right_m;         // the HUD's distance read-outs
  double roll_rad = 0.0;                                   // the roll dial
  std::optional<double> yaw_proposal_rad;                  // the yaw gesture's proposed line
  teleop::ControlMode mode = teleop::ControlMode::kArmXY;  // the mode indicator
  bool gripper_closed = false;                             // the gripper indicator
  bool estop = false;
  bool motion_held = false;  // the HUD says motion is zeroed
  // The task strip: which manual module the operator is asked to do
  // (its task-file behaviour, e.g. "height"); empty when none is asked.
  std::string manual_behavior;
  int module_attempt = 0;  // increments at every manual module start (retries too)
  // The task strip's run of the task: 1 at the trial's start, +1 each time a
  // hard fault restarts the task (thesis §6.2.1; the strip shows the failure
  // and its chips start over, the arm goes back to the imaging pose).
  int task_run = 1;
  // The task strip's failed chip: the task behaviour of the module whose hard
  // fault restarted the task (the robot's or the operator's own); empty in
  // the first run.
  std::string failed_behavior;
  // The camera frame's size (the reticle is at its centre); used when
  // `colour` is empty.
  cv::Size image_size{640, 480};
};

// What the operator does at one tick.
struct OperatorAction {
  double x = 0.0, y = 0.0, twist = 0.0;                              // stick, [-1, 1], as JoystickState
  bool trigger = false, mode_cycle = false, gripper_toggle = false;  // held now
  std::optional<cv::Point2d> click_px;                               // a click on the HUD (object selection)
  bool soft_error = false;                                           // the E key: this module again (held like a key)
};

class SimOperator {
 public:
  SimOperator(Subject subject, std::uint64_t seed);
  // A new trial; practice = how many trials this subject has done before + 1.
  void begin_trial(int practice);
  // The bin was laid out again in front of the operator between two runs of
  // the task (a study's re-laid scene after a hard fault): what it knew of
  // the old scene (the object it chose, the ones it failed on) goes.
  void new_scene();
  OperatorAction act(const OperatorView& view);
  const Subject& subject() const { return subject_; }
  // The speed factor of the current trial (power law of practice, >= 1).
  double practice_factor() const { return factor_; }

 private:
  enum class Stage { kIdle, kReact, kMode, kWork, kVerify, kConfirm, kWait, kSoftError };
  enum class Key { kNone, kTrigger, kModeCycle, kGripper, kSoftError };
  // What a steered module's look tells: the error in the mode's units (px on
  // screen, m of depth, deg of angle) and the tolerance the operator aims for.
  struct Percept {
    cv::Point2d error;
    double tolerance = 1.0;
  };
  enum class Steer { kXY, kZ, kRoll, kYawSelect };

  // One judgement of the scene: the systematic misjudgement of positions,
  // angles and depths during a module attempt (thesis §6.2: failed manual
  // grasps); a second look is a new judgement.
  struct Judgement {
    cv::Point2d xy_px;
    double angle_deg = 0.0;
    double depth_m = 0.0;
  };

  void start_attempt(const OperatorView& view);
  Judgement judge();
  void press(Key key, double now_s);
  void hold_keys(double now_s, OperatorAction& out);
  bool key_busy(double now_s) const { return now_s < key_free_s_; }
  bool ensure_mode(const OperatorView& view, teleop::ControlMode needed);
  void advance(const OperatorView& view, OperatorAction& out);
  void work(const OperatorView& view, OperatorAction& out);
  void work_select(const OperatorView& view);
  Steer steer_kind() const;
  void verify_select(const OperatorView& view);
  void work_grasp(const OperatorView& view, OperatorAction& out);
  void verify_steered(const OperatorView& view);
  // One tick of intermittent steering on `percept`; true when it judges the
  // error within tolerance (the stick is then released).
  bool steer(Steer kind, const std::optional<Percept>& percept, double now_s, OperatorAction& out);
  void plan_submovement(Steer kind, const Percept& percept, double now_s);
  // The effective deflection that covers the percept's error (1 + overshoot)
  // in a Fitts-timed sub-movement, by the internal model of the rate.
  double wanted_deflection(Steer kind, const Percept& percept, double overshoot);
  bool needs_full_deflection(Steer kind, const Percept& percept);
  void learn_rate(Steer kind, const Percept& percept);
  std::optional<Percept> perceive(Steer kind, const OperatorView& view, const Judgement& j);
  std::optional<Percept> perceive_lift(const OperatorView& view);
  std::optional<cv::Point2d> follow_target(const OperatorView& view);
  // How far the whole view slid since the last tick: the median displacement
  // of the boxes that stayed (zero when fewer than two did).
  cv::Point2d scene_shift(const OperatorView& view) const;
  // Keeps the chosen object under the eye: on its box when it shows one,
  // else carried along with the view's slide.
  void pursue(const OperatorView& view);
  void remember_boxes(const OperatorView& view);
  const vision::DetectedObject* nearest_object(const OperatorView& view, cv::Point2d px, double gate_px) const;
  // The object it decides to pick (work_select's judgement), not one where a
  // pick already failed in this trial while another is there.
  const vision::DetectedObject* choose_object(const OperatorView& view);
  static double support_under(const std::vector<vision::DetectedObject>& objects,
                              const std::vector<std::optional<double>>& seen_height, std::size_t i);
  bool failed_near(cv::Point2d px, double gate_px) const;
  bool failed_here(const vision::DetectedObject& o) const;
  bool trusts_hud_target(const OperatorView& view) const;
  // The task strip shows a new run of the task: it was restarted after a
  // failure (thesis §6.2.1: a hard fault restarts the process).
  void notice_restart(const OperatorView& view);
  std::optional<double> target_angle_deg(const OperatorView& view);
  // The line it made out, turned by the roll since it saw it.
  std::optional<double> remembered_line(double roll_rad) const;
  void see_line(double seen_deg, double roll_rad);
  std::optional<Percept> perceive_height(const OperatorView& view, const Judgement& j);
  double gauss(double sd);
  double& rate(Steer kind);

  Subject subject_;
  std::uint64_t seed_ = 0;
  std::mt19937_64 rng_;
  std::mt19937_64 height_rng_;  // the reading of the HUD's height labels
  double factor_ = 1.0;

  // The module attempt being done.
  std::string behavior_;
  int attempt_ = -1;
  Stage stage_ = Stage::kIdle;
  double stage_until_s_ = 0.0;  // the current stage waits until then
  double attempt_start_s_ = 0.0;
  int step_ = 0;         // the step inside a module's work
  Judgement judgement_;  // of this attempt
  int clicks_ = 0;       // object selection: clicks in this attempt
  // Buttons.
  Key key_ = Key::kNone;
  double key_until_s_ = 0.0;
  double key_free_s_ = 0.0;
  std::optional<cv::Point2d> pending_click_;
  // The sub-movement in progress.
  bool moving_ = false;
  bool saturated_ = false;  // full deflection: the next sub-movement follows without a pause
  double move_until_s_ = 0.0;
  double rest_until_s_ = 0.0;
  cv::Point2d deflection_;                 // stick x/y or (twist, 0) while moving
  double planned_effect_ = 0.0;            // effective deflection x duration of the last sub-movement
  double push_ = 0.0;                      // its effective deflection
  std::optional<cv::Point2d> last_error_;  // percept at the start of the last sub-movement
  // The subject's internal model of each mode's rate (error units per second
  // at full effective deflection); learnt across modules and trials.
  double rate_xy_px_s_ = 130.0, rate_z_m_s_ = 0.05, rate_roll_deg_s_ = 34.0, rate_yaw_deg_s_ = 86.0;
  // Memory of the scene.
  std::optional<cv::Point2d> chosen_px_;  // the object it chose, followed frame to frame
  std::vector<cv::Point2d> seen_px_;      // the object boxes' centres at the last tick (scene_shift)
  // Where it chose the object of this run of the task (the imaging pose, to
  // which every restart returns), and where it chose the objects of the
  // trial's earlier runs that failed in the height or as the fingers closed:
  // it does not choose them again while another is there.
  std::optional<cv::Point2d> choice_px_;
  double support_m_ = 0.0;  // how high what that object lies on stands (its label), 0: the table
  std::vector<cv::Point2d> failed_px_;
  bool stale_target_ = false;                // the HUD's target box is still on a failed pick (not clicked since)
  std::optional<cv::Point2d> stale_box_px_;  // where that box was at the last look
  std::string last_behavior_;                // the last manual module it was asked (kept while none is)
  int task_run_ = 1;                         // the task strip's run it last saw
  // The chosen object's grasp line when last seen, and the roll dial then.
  struct LineMemory {
    double angle_deg = 0.0;
    double roll_rad = 0.0;
  };
  std::optional<LineMemory> line_memory_;
  int line_disagreements_ = 0;    // looks in a row whose line is far from the remembered one
  double thickness_sum_m_ = 0.0;  // of this attempt's looks (side read-out - centre read-out)
  int thickness_looks_ = 0;
  std::optional<double> lift_ref_m_;
  cv::Point2d aim_px_;         // object selection: where it points
  double aim_width_px_ = 0.0;  // and the target's width there
};

}  // namespace vap::simop
