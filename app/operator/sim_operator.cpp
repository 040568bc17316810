#include "operator/sim_operator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "operator/human_model.hpp"
#include "vision/nearest_object.hpp"
#include "vision/splitmix.hpp"

namespace vap::simop {
namespace {

using teleop::ControlMode;

constexpr double kPi = 3.14159265358979323846;
// MacKenzie 1992: the effective target width of a pointing movement is 4.133
// standard deviations of its end points (96 % of the clicks on the target).
constexpr double kEffectiveWidthSd = 4.133;
// A second look that disagrees with the first by more than this many
// tolerances is a mistake the operator may notice (docs/simulated-operator.md).
constexpr double kNoticeTolerances = 3.0;
// The object it follows moves a few pixels between looks; a box farther than
// this from where it saw it last is another object (in clutter a neighbour
// is about an object's size, 40-70 px, away at the imaging pose).
constexpr double kFollowGatePx = 40.0;
constexpr double kClearanceCapPx = 60.0;     // farther neighbours do not make an object more attractive
constexpr double kCentrePreference = 0.2;    // px of clearance worth one px nearer the centre
constexpr double kTypicalThicknessM = 0.03;  // guessed before the read-outs tell the object's height
constexpr double kMinThicknessM = 0.005;     // a smaller difference of read-outs: both saw the table
constexpr double kMaxThicknessM = 0.25;
constexpr double kTableClearanceThickness = 4.0;  // the fingertips stay 1/4 of the object's side above the table
constexpr double kLiftTolerances = 3.0;           // the lift is judged more loosely than the height
constexpr int kMaxClicks = 3;
// What a person takes for a flat card from the HUD's height label (the
// simulator's flat clutter is 1-3 mm thick, a graspable object at least 1.5 cm).
constexpr double kFlatObjectM = 0.01;
// A neighbour at least this much lower than the fingertips at the grasp
// height is passed over by the fingers (they stop above it).
constexpr double kFingerPassM = 0.01;
// Taken off the score of an object with a taller one within kClearanceCapPx:
// more than any difference of room and centring, less than a failed pick. A
// person takes a pile from the top (thesis §6.2: a collision with another
// item is a hard fault; the fingers beside a low object come down on its
// tall neighbour).
constexpr double kOvertoppedPenalty = 200.0;
// The height labels are read with their own stream of noise, so that reading
// them leaves every other judgement of a trial as it was.
constexpr std::uint64_t kHeightStream = 1;
// An object whose box overlaps a lower one's by this fraction of the smaller
// box lies on it (in clutter the boxes of objects side by side touch or
// overlap by a sliver; one on top of another covers a good part of it) ...
constexpr double kStackedOverlap = 0.25;
// ... when the lower one reads at least this much lower (two objects side by
// side read about alike).
constexpr double kSupportStepM = 0.015;
// Taken off the score of an object where a pick failed in this trial: more
// than any difference of room and centring (px), so it is chosen only alone.
constexpr double kFailedPickPenalty = 1000.0;
// Where a pick failed is remembered to about half an object (in clutter the
// boxes' centroids shift by some pixels from frame to frame).
constexpr double kFailedGatePx = 20.0;
// Boxes within this of one at the last tick are taken as the same object
// when judging how far the view slid (at 30 Hz a view moves a few pixels a
// tick).
constexpr double kSceneMatchPx = 15.0;
// Each look adds a jitter of this fraction of the judgement's spread to the
// attempt's systematic misjudgement; the operator aims no finer than twice
// that jitter (it cannot see finer).
constexpr double kLookJitter = 0.25;
// A grasp line more than this off the one the operator has made out is
// another reading of the object; it takes it for the object's only after
// this many looks in a row (a quarter to half a second at 30 Hz).
constexpr double kLineJumpDeg = 20.0;
constexpr int kLineSteadyLooks = 15;

cv::Point2d image_centre(const OperatorView& v) {
  const cv::Size size = v.colour.empty() ? v.image_size : v.colour.size();
  return {size.width / 2.0, size.height / 2.0};
}

// The table is the farthest surface the side read-outs see.
std::optional<double> side_reading(const OperatorView& v) {
  if (v.left_m && v.right_m) return std::max(*v.left_m, *v.right_m);
  return v.left_m ? v.left_m : v.right_m;
}

std::optional<ControlMode> mode_needed(const std::string& behavior, const OperatorParams& p) {
  if (behavior == "xy_positioning") return ControlMode::kArmXY;
  if (behavior == "yaw_rotation") return p.prefers_yaw_select ? ControlMode::kYawSelect : ControlMode::kArmRoll;
  if (behavior == "height") return ControlMode::kArmZ;
  return std::nullopt;  // object selection: none; grasp_lift: after the gripper (work_grasp)
}

double box_gap_px(const cv::Rect& a, const cv::Rect& b) {
  const double dx = std::max({0, a.x - (b.x + b.width), b.x - (a.x + a.width)});
  const double dy = std::max({0, a.y - (b.y + b.height), b.y - (a.y + a.height)});
  return std::hypot(dx, dy);
}

}  // namespace

SimOperator::SimOperator(Subject subject, std::uint64_t seed)
    : subject_(std::move(subject)), seed_(seed), rng_(vision::split_seed(seed, 0)) {
  begin_trial(1);
}

void SimOperator::begin_trial(int practice) {
  factor_ = simop::practice_factor(subject_.params, practice);
  const std::uint64_t trial_seed = vision::split_seed(seed_, static_cast<std::uint64_t>(std::max(1, practice)));
  rng_.seed(trial_seed);
  height_rng_.seed(vision::split_seed(trial_seed, kHeightStream));
  behavior_.clear();
  attempt_ = -1;
  stage_ = Stage::kIdle;
  key_ = Key::kNone;
  key_free_s_ = 0.0;
  moving_ = false;
  last_behavior_.clear();
  task_run_ = 1;
  new_scene();
  // The internal model of the modes' rates is kept: it is part of practice.
}

void SimOperator::new_scene() {
  chosen_px_.reset();
  choice_px_.reset();  // so the restart's notice does not count it as failed in the new scene
  support_m_ = 0.0;
  failed_px_.clear();
  stale_target_ = false;
  stale_box_px_.reset();
  line_memory_.reset();
}

double SimOperator::gauss(double sd) {
  if (!(sd > 0.0)) return 0.0;
  return std::normal_distribution<double>(0.0, sd)(rng_);
}

// Misjudgement shrinks with practice like the times do (thesis §6.3: success
// rates improve from trial 2 to 3).
SimOperator::Judgement SimOperator::judge() {
  const OperatorParams& p = subject_.params;
  Judgement j;
  j.xy_px = {gauss(p.position_noise_px * factor_), gauss(p.position_noise_px * factor_)};
  j.angle_deg = gauss(p.angle_noise_deg * factor_);
  j.depth_m = gauss(p.depth_noise_m * factor_);
  return j;
}

void SimOperator::start_attempt(const OperatorView& view) {
  notice_restart(view);
  behavior_ = view.manual_behavior;
  attempt_ = view.module_attempt;
  stage_ = Stage::kReact;
  attempt_start_s_ = view.time_s;
  stage_until_s_ = view.time_s + reaction_time_s(subject_.params, factor_, rng_);
  step_ = 0;
  clicks_ = 0;
  judgement_ = judge();
  moving_ = false;
  saturated_ = false;
  rest_until_s_ = 0.0;
  last_error_.reset();
  thickness_sum_m_ = 0.0;
  thickness_looks_ = 0;
  lift_ref_m_.reset();
  pending_click_.reset();
  if (behavior_ == "object_selection") line_memory_.reset();  // a new object, a new line
}

// A restart (a hard fault or a failed module, thesis §6.2.1; the arm is back
// at the imaging pose) shows on the task strip. When it came while the
// operator lowered the fingers beside the object (the height) or as they
// closed on it, before the lift (the grasp), the object is hemmed in or not
// to be taken, and a person does not choose it again while another is there;
// a bump of its own twist or a slip in the lift is retried on the same object
// (docs/simulated-operator.md, "Remembering a failed pick"). Either way it
// chooses afresh: the object it followed was seen from where the arm was.
// (Inferring the restart from a module asked again missed it when the plan
// had one manual module: it kept following the centre of the old view.)
void SimOperator::notice_restart(const OperatorView& view) {
  if (view.task_run != task_run_) {
    task_run_ = view.task_run;
    // The strip's failed chip says which module failed, the robot's too (an
    // autonomous height that refused to descend beside the object it had
    // chosen was otherwise taken for a failure elsewhere, and the operator
    // chose that object again and again); whether the lift had begun it
    // knows only of its own grasp.
    const std::string& failed = view.failed_behavior.empty() ? last_behavior_ : view.failed_behavior;
    const bool own_grasp_before_lift = last_behavior_ == "grasp_lift" && step_ < 3;
    const bool object_failed = failed == "height" || (failed == "grasp_lift" && own_grasp_before_lift);
    if (choice_px_ && object_failed) failed_px_.push_back(*choice_px_);
    choice_px_.reset();
    support_m_ = 0.0;
    chosen_px_.reset();
    stale_target_ = false;  // judged again at its first look
    stale_box_px_.reset();
    line_memory_.reset();
  }
  last_behavior_ = view.manual_behavior;
}

OperatorAction SimOperator::act(const OperatorView& view) {
  OperatorAction out;
  const bool robot_works = view.manual_behavior.empty();
  if (robot_works) {
    behavior_.clear();
    stage_ = Stage::kIdle;
    moving_ = false;
  } else if (view.manual_behavior != behavior_ || view.module_attempt != attempt_) {
    start_attempt(view);
  }
  // While the robot works a person watches the object it chose slide
  // across the view. Without this, a manual yaw after the robot's XY
  // looked for its object where it had clicked it, found nothing there,
  // gave up and retried until the trial's limit (the uncluttered study's
  // levels 2 and 3 once their plans ran the XY autonomously and the yaw
  // manually).
  pursue(view);
  // It watches the object's grasp line too, while the robot works and in
  // its own modules before the yaw: the line stays in mind when the yaw's
  // close-up view then shows no box (the study's s08 trial 3: a yaw after
  // the height saw no box from its first tick; the cluttered validation's
  // s18 trial 1 after the robot's height: both gave up and retried the same
  // empty view until the trial's limit).
  if (behavior_ != "object_selection" && view.target_grasp_deg && trusts_hud_target(view)) {
    see_line(*view.target_grasp_deg, view.roll_rad);
  }
  if (!robot_works && !view.estop) advance(view, out);
  remember_boxes(view);
  hold_keys(view.time_s, out);
  return out;
}

void SimOperator::advance(const OperatorView& view, OperatorAction& out) {
  const double now = view.time_s;
  const bool trying = stage_ == Stage::kMode || stage_ == Stage::kWork || stage_ == Stage::kVerify;
  if (trying && now - attempt_start_s_ > subject_.params.give_up_s * factor_) stage_ = Stage::kSoftError;
  switch (stage_) {
    case Stage::kReact:
      if (now >= stage_until_s_) stage_ = Stage::kMode;
      break;
    case Stage::kMode: {
      const std::optional<ControlMode> needed = mode_needed(behavior_, subject_.params);
      if (!needed || ensure_mode(view, *needed)) stage_ = Stage::kWork;
      break;
    }
    case Stage::kWork:
      if (!view.motion_held) work(view, out);
      break;
    case Stage::kVerify:
      if (now < stage_until_s_) break;
      if (behavior_ == "object_selection") {
        verify_select(view);
      } else if (behavior_ == "grasp_lift") {
        stage_ = Stage::kConfirm;  // it saw the lift; whether the object came along is the lift's verdict
      } else {
        verify_steered(view);
      }
      break;
    case Stage::kConfirm:
    case Stage::kSoftError:
      if (key_busy(now)) break;
      press(stage_ == Stage::kConfirm ? Key::kTrigger : Key::kSoftError, now);
      stage_ = Stage::kWait;
      break;
    case Stage::kIdle:
    case Stage::kWait:
      break;
  }
}

void SimOperator::press(Key key, double now_s) {
  key_ = key;
  key_until_s_ = now_s + subject_.params.press_hold_s;
  key_free_s_ = key_until_s_ + subject_.params.release_s;
}

void SimOperator::hold_keys(double now_s, OperatorAction& out) {
  if (key_ != Key::kNone && now_s >= key_until_s_) key_ = Key::kNone;
  out.trigger = key_ == Key::kTrigger;
  out.mode_cycle = key_ == Key::kModeCycle;
  out.gripper_toggle = key_ == Key::kGripper;
  out.soft_error = key_ == Key::kSoftError;
  if (pending_click_) out.click_px = std::exchange(pending_click_, std::nullopt);
}

// The mode button walks the allowed modes in an order the operator does not
// need to know: press, glance at the indicator, press again until it shows
// the mode wanted (teleop::ModeCycler).
bool SimOperator::ensure_mode(const OperatorView& view, ControlMode needed) {
  if (view.mode == needed) return true;
  const double now = view.time_s;
  if (key_busy(now) || now < stage_until_s_) return false;
  press(Key::kModeCycle, now);
  stage_until_s_ = key_free_s_ + subject_.params.look_s * factor_;
  return false;
}

void SimOperator::work(const OperatorView& view, OperatorAction& out) {
  const double now = view.time_s;
  bool done = false;
  if (behavior_ == "object_selection") {
    work_select(view);
  } else if (behavior_ == "xy_positioning" || behavior_ == "yaw_rotation" || behavior_ == "height") {
    done = steer(steer_kind(), perceive(steer_kind(), view, judgement_), now, out);
  } else if (behavior_ == "grasp_lift") {
    work_grasp(view, out);
  } else {
    stage_ = Stage::kConfirm;  // a subtask without a model: the operator reports it done
  }
  if (done) {  // a second look before the trigger
    stage_ = Stage::kVerify;
    stage_until_s_ = now + subject_.params.look_s * factor_;
  }
}

// ------------------------------------------------------------ object selection

// The operator picks the object with the most room around it (the fingers
// need it, thesis §6.1 cluttered picking), nearer the centre on a tie; one
// where a pick failed in this trial only when no other is there. It reads
// the HUD's height labels: a flat card (under kFlatObjectM) is not worth a
// pick while another is there, nor one with a taller neighbour close by (a
// pile is taken from the top); an object whose box lies over a lower one's
// rests on it (support_under), and its fingertips go to half its own
// thickness above that; a neighbour lower than the fingertips there takes
// no room: the fingers pass over it.
const vision::DetectedObject* SimOperator::choose_object(const OperatorView& view) {
  const OperatorParams& p = subject_.params;
  const cv::Point2d centre = image_centre(view);
  std::normal_distribution<double> height_noise(0.0, std::max(1e-9, p.depth_noise_m * factor_));
  std::vector<std::optional<double>> seen_height;
  for (const vision::DetectedObject& o : view.objects)
    seen_height.push_back(o.height_m ? std::optional<double>(*o.height_m + height_noise(height_rng_)) : std::nullopt);
  const vision::DetectedObject* best = nullptr;
  double best_score = -std::numeric_limits<double>::infinity();
  double best_support = 0.0;
  for (std::size_t i = 0; i < view.objects.size(); ++i) {
    const vision::DetectedObject& o = view.objects[i];
    const double support = support_under(view.objects, seen_height, i);
    const std::optional<double> fingertips =
        seen_height[i] ? std::optional<double>((*seen_height[i] + support) / 2.0) : std::nullopt;
    double clearance = kClearanceCapPx;
    bool overtopped = false;
    for (std::size_t k = 0; k < view.objects.size(); ++k) {
      if (k == i) continue;
      const double gap = box_gap_px(o.bbox, view.objects[k].bbox);
      const bool passed_over = fingertips && seen_height[k] && *seen_height[k] < *fingertips - kFingerPassM;
      if (!passed_over) clearance = std::min(clearance, gap);
      overtopped |=
          gap < kClearanceCapPx && seen_height[i] && seen_height[k] && *seen_height[k] > *seen_height[i] + kFingerPassM;
    }
    const cv::Point2d seen = o.centroid_px + cv::Point2d(gauss(p.position_noise_px), gauss(p.position_noise_px));
    double score = clearance - kCentrePreference * cv::norm(seen - centre) + gauss(p.position_noise_px);
    if (failed_here(o)) score -= kFailedPickPenalty;
    if (seen_height[i] && *seen_height[i] < kFlatObjectM) score -= kFailedPickPenalty;
    if (overtopped) score -= kOvertoppedPenalty;
    if (score > best_score) {
      best_score = score;
      best = &o;
      best_support = support;
    }
  }
  if (best != nullptr && !choice_px_) {
    choice_px_ = best->centroid_px;
    support_m_ = best_support;
  }
  return best;
}

// What object i lies on, as its box and the labels show: the highest label
// among the boxes that overlap its own by at least kStackedOverlap of the
// smaller one and read at least kSupportStepM lower (0: the table).
double SimOperator::support_under(const std::vector<vision::DetectedObject>& objects,
                                  const std::vector<std::optional<double>>& seen_height, std::size_t i) {
  double support = 0.0;
  if (!seen_height[i]) return support;
  const cv::Rect& box = objects[i].bbox;
  for (std::size_t k = 0; k < objects.size(); ++k) {
    if (k == i || !seen_height[k] || *seen_height[k] > *seen_height[i] - kSupportStepM) continue;
    const cv::Rect& other = objects[k].bbox;
    const double smaller = std::min(box.area(), other.area());
    if (smaller > 0 && (box & other).area() >= kStackedOverlap * smaller) support = std::max(support, *seen_height[k]);
  }
  return support;
}

// A place where a pick failed: the restart brings the camera back to the
// same imaging pose, so the object is where it was seen then.
bool SimOperator::failed_near(cv::Point2d px, double gate_px) const {
  gate_px = std::max(gate_px, kFailedGatePx);
  return std::any_of(failed_px_.begin(), failed_px_.end(),
                     [&](const cv::Point2d& f) { return cv::norm(px - f) < gate_px; });
}

bool SimOperator::failed_here(const vision::DetectedObject& o) const {
  return failed_near(o.centroid_px, std::min(o.bbox.width, o.bbox.height) / 2.0);
}

// The HUD's target box is the object it works on unless the box jumped away
// from where it saw that object last (in clutter the tracker can flick to a
// neighbour and back: a person keeps turning the object it watches), or,
// before it chose an object in this run of the task, the box marks a place
// where its pick failed (the tracker kept the last run's target).
bool SimOperator::trusts_hud_target(const OperatorView& view) const {
  if (!view.target_px || stale_target_) return false;
  if (chosen_px_) return cv::norm(*view.target_px - *chosen_px_) < kFollowGatePx;
  return !failed_near(*view.target_px, 0.0);
}

// It points the mouse from the image centre to the object it chose: Fitts's
// law over the distance with the object's smaller side as the target width.
void SimOperator::work_select(const OperatorView& view) {
  const double now = view.time_s;
  const OperatorParams& p = subject_.params;
  const cv::Point2d centre = image_centre(view);
  if (step_ == 0) {
    // After positioning the camera by hand (xy before the selection) it
    // clicks the object it centred.
    const vision::DetectedObject* best =
        chosen_px_ ? nearest_object(view, *chosen_px_, kFollowGatePx) : choose_object(view);
    if (best == nullptr) return;  // nothing on screen yet: keeps looking
    aim_px_ = best->centroid_px + judgement_.xy_px;
    aim_width_px_ = std::max(2.0, static_cast<double>(std::min(best->bbox.width, best->bbox.height)));
    stage_until_s_ = now + fitts_duration_s(p, cv::norm(aim_px_ - centre), aim_width_px_, factor_);
    step_ = 1;
  } else if (step_ == 1 && now >= stage_until_s_) {
    const double sd = aim_width_px_ / kEffectiveWidthSd;
    pending_click_ = aim_px_ + cv::Point2d(gauss(sd), gauss(sd));
    chosen_px_ = aim_px_;
    ++clicks_;
    stage_ = Stage::kVerify;
    stage_until_s_ = now + reaction_time_s(p, factor_, rng_);
  }
}

// The HUD's target box tells whether the click took: none -> click again;
// on another object than the one aimed at -> a mistake it may notice (E).
void SimOperator::verify_select(const OperatorView& view) {
  const OperatorParams& p = subject_.params;
  if (!view.target_px) {
    if (clicks_ >= kMaxClicks) {
      stage_ = Stage::kSoftError;
      return;
    }
    stage_ = Stage::kWork;
    step_ = 1;
    stage_until_s_ = view.time_s + fitts_duration_s(p, 0.0, aim_width_px_, factor_);
    return;
  }
  const double off = cv::norm(*view.target_px - aim_px_);
  const bool wrong = off > aim_width_px_ / 2.0 + 2.0 * p.position_noise_px;
  std::bernoulli_distribution notice(p.notice_probability);
  stage_ = wrong && notice(rng_) ? Stage::kSoftError : Stage::kConfirm;
  stale_target_ = false;  // the box is on what it clicked
  // Noticed: the retry aims at the object it meant again.
  chosen_px_ = stage_ == Stage::kConfirm ? *view.target_px : aim_px_ - judgement_.xy_px;
}

// ------------------------------------------------------------------ grasp

// Gripper button (unless the indicator already shows it closed), a look at
// the closed fingers (a reaction time: does it hold?), ARM Z, lift by lift_m
// as the side read-outs tell (the table recedes), a look at the lifted object
// (a reaction time), trigger. Whether the object came along is the lift's
// verdict (thesis §6.1: the goal is verified by the lift), not the operator's.
void SimOperator::work_grasp(const OperatorView& view, OperatorAction& out) {
  const double now = view.time_s;
  if (step_ == 0) {
    if (view.gripper_closed) {
      step_ = 2;
    } else if (!key_busy(now) && now >= stage_until_s_) {
      press(Key::kGripper, now);
      stage_until_s_ = key_free_s_ + reaction_time_s(subject_.params, factor_, rng_);
      step_ = 1;
    }
  } else if (step_ == 1) {
    if (now >= stage_until_s_) step_ = view.gripper_closed ? 2 : 0;
  } else if (step_ == 2) {
    if (ensure_mode(view, ControlMode::kArmZ)) step_ = 3;
  } else if (steer(Steer::kZ, perceive_lift(view), now, out)) {
    stage_ = Stage::kVerify;
    stage_until_s_ = now + reaction_time_s(subject_.params, factor_, rng_);
  }
}

std::optional<SimOperator::Percept> SimOperator::perceive_lift(const OperatorView& view) {
  const OperatorParams& p = subject_.params;
  const std::optional<double> reading = side_reading(view) ? side_reading(view) : view.centre_m;
  if (!reading) return std::nullopt;
  const double jitter = kLookJitter * p.depth_noise_m * factor_;
  const double seen = *reading + gauss(jitter);
  if (!lift_ref_m_) lift_ref_m_ = seen;
  // Positive error = "go down", as for the height (Steer::kZ).
  return Percept{{(seen - *lift_ref_m_) - p.lift_m, 0.0},
                 kLiftTolerances * std::max(p.height_tolerance_m, 2.0 * jitter)};
}

// ------------------------------------------------------------------ percepts

// A person sees the camera image, not the HUD's boxes: in a pile the
// segmentation merges and splits the objects from frame to frame, and the
// box of the object being watched can vanish for seconds while the view
// slides under the stick, but the eye keeps to the object (smooth pursuit
// of the scene). Without this, the XY before the selection in clutter lost
// its object's box as the camera moved, kept the place where it had seen it
// (by then 90 px off the object), found no box there and gave up, again and
// again until the trial's limit (the cluttered study's calibration s02
// trial 1).
cv::Point2d SimOperator::scene_shift(const OperatorView& view) const {
  std::vector<double> dx, dy;
  for (const vision::DetectedObject& o : view.objects) {
    const cv::Point2d* nearest = nullptr;
    double best = kSceneMatchPx;
    for (const cv::Point2d& p : seen_px_) {
      const double d = cv::norm(o.centroid_px - p);
      if (d < best) {
        best = d;
        nearest = &p;
      }
    }
    if (nearest == nullptr) continue;
    dx.push_back(o.centroid_px.x - nearest->x);
    dy.push_back(o.centroid_px.y - nearest->y);
  }
  if (dx.size() < 2) return {};
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  return {median(dx), median(dy)};
}

void SimOperator::pursue(const OperatorView& view) {
  if (!chosen_px_) return;
  if (const vision::DetectedObject* o = nearest_object(view, *chosen_px_, kFollowGatePx))
    chosen_px_ = o->centroid_px;
  else
    *chosen_px_ += scene_shift(view);
}

void SimOperator::remember_boxes(const OperatorView& view) {
  seen_px_.clear();
  for (const vision::DetectedObject& o : view.objects) seen_px_.push_back(o.centroid_px);
}

const vision::DetectedObject* SimOperator::nearest_object(const OperatorView& view, cv::Point2d px,
                                                          double gate_px) const {
  return vision::nearest_object(view.objects, px, gate_px);
}

// The HUD's target when it shows one, else the object it chose followed from
// look to look; with none chosen yet (xy before the selection) it first
// decides which object it will pick, as it would for the selection.
// Until it clicks a new target, a box left on a failed pick stays that
// object's: it is neither followed nor stepped onto from its own object;
// unless the box jumps: its object left the view and the tracker took
// another (in the uncluttered study's calibration s03 trial 1 the XY before
// the selection carried the failed object out of view, the box jumped onto
// the object the operator was centring, which it then would not follow: it
// gave up and retried the same way until the trial's limit).
// When no box is near where it last saw its object, the TARGET box is it.
std::optional<cv::Point2d> SimOperator::follow_target(const OperatorView& view) {
  if (!chosen_px_ && view.target_px && failed_near(*view.target_px, 0.0)) stale_target_ = true;
  if (stale_target_ && view.target_px) {
    if (stale_box_px_ && cv::norm(*view.target_px - *stale_box_px_) > kFollowGatePx) stale_target_ = false;
    stale_box_px_ = *view.target_px;
  }
  if (!stale_target_) stale_box_px_.reset();
  if (trusts_hud_target(view)) return chosen_px_ = *view.target_px;
  const vision::DetectedObject* o = chosen_px_ ? nearest_object(view, *chosen_px_, kFollowGatePx) : choose_object(view);
  if (o != nullptr && stale_target_ && view.target_px && cv::norm(o->centroid_px - *view.target_px) < kFailedGatePx)
    o = nullptr;
  // Lost sight of it (a neighbour's box led the eye away while the robot
  // lowered the camera onto the object): a person looks for the TARGET box.
  if (o == nullptr && chosen_px_ && view.target_px && !stale_target_ && !failed_near(*view.target_px, 0.0))
    return chosen_px_ = *view.target_px;
  if (o == nullptr) return std::nullopt;
  return chosen_px_ = o->centroid_px;
}

// The grasp line on screen; while the object is out of sight (close up, the
// turning view can lose it), the line last seen turned back by how far the
// roll dial has turned since (the line turns against the roll).
std::optional<double> SimOperator::target_angle_deg(const OperatorView& view) {
  const std::optional<cv::Point2d> t = follow_target(view);
  std::optional<double> seen = trusts_hud_target(view) ? view.target_grasp_deg : std::nullopt;
  if (!seen && t) {
    const vision::DetectedObject* o = nearest_object(view, *t, kFollowGatePx);
    if (o != nullptr) seen = o->grasp_angle_deg;
  }
  if (seen) see_line(*seen, view.roll_rad);
  return remembered_line(view.roll_rad);
}

std::optional<double> SimOperator::remembered_line(double roll_rad) const {
  if (!line_memory_) return std::nullopt;
  return line_memory_->angle_deg - (roll_rad - line_memory_->roll_rad) * 180.0 / kPi;
}

// In clutter the box of the object watched is sometimes drawn around a
// neighbour or a merged pair for a frame or two, and its grasp line jumps to
// another axis (the cluttered study's calibration s03 trial 3: the line
// flicked between two directions 60 degrees apart every few frames, the
// operator twisted towards each in turn and gave up, six times until the
// limit). A person keeps the line it has made out, turned with the roll it
// applied, and takes a new one only when the image shows it steadily.
void SimOperator::see_line(double seen_deg, double roll_rad) {
  const std::optional<double> expected = remembered_line(roll_rad);
  if (expected && std::abs(wrap_half_turn_deg(seen_deg - *expected)) > kLineJumpDeg &&
      ++line_disagreements_ < kLineSteadyLooks)
    return;
  line_disagreements_ = 0;
  line_memory_ = LineMemory{seen_deg, roll_rad};
}

SimOperator::Steer SimOperator::steer_kind() const {
  if (behavior_ == "xy_positioning") return Steer::kXY;
  if (behavior_ == "height") return Steer::kZ;
  return subject_.params.prefers_yaw_select ? Steer::kYawSelect : Steer::kRoll;
}

// Each look: the attempt's systematic misjudgement `j` plus a jitter (kLookJitter).
std::optional<SimOperator::Percept> SimOperator::perceive(Steer kind, const OperatorView& view, const Judgement& j) {
  const OperatorParams& p = subject_.params;
  if (kind == Steer::kZ) return perceive_height(view, j);
  if (kind == Steer::kXY) {
    const std::optional<cv::Point2d> t = follow_target(view);
    if (!t) return std::nullopt;
    const double jitter = kLookJitter * p.position_noise_px * factor_;
    const cv::Point2d e = *t - image_centre(view) + j.xy_px + cv::Point2d(gauss(jitter), gauss(jitter));
    return Percept{e, std::max(p.xy_tolerance_px, 2.0 * jitter)};
  }
  const std::optional<double> a = target_angle_deg(view);
  if (!a) return std::nullopt;
  const double jitter = kLookJitter * p.angle_noise_deg * factor_;
  const double seen = *a + j.angle_deg + gauss(jitter);
  const double tolerance = std::max(p.angle_tolerance_deg, 2.0 * jitter);
  if (kind == Steer::kRoll) return Percept{{wrap_half_turn_deg(seen), 0.0}, tolerance};
  if (!view.yaw_proposal_rad) return std::nullopt;  // the gesture's line is not up yet
  return Percept{{wrap_half_turn_deg(*view.yaw_proposal_rad * 180.0 / kPi - seen), 0.0}, tolerance};
}

// The fingertips are at the grasp height (half the object's side, thesis
// §6.1 P_4) when the centre read-out (the object's top) shows
// fingertip_offset_m - thickness/2. The thickness is the side read-out (the
// table: the farther of the two) minus the centre one, averaged over the
// attempt's looks. A look whose centre read-out shows the table too (its
// region missed a small object) is judged by the side read-outs: the
// fingertips are there when they show fingertip_offset_m + thickness/2.
std::optional<SimOperator::Percept> SimOperator::perceive_height(const OperatorView& view, const Judgement& j) {
  const OperatorParams& p = subject_.params;
  const double jitter = kLookJitter * p.depth_noise_m * factor_;
  std::optional<double> side = side_reading(view);
  std::optional<double> centre = view.centre_m;
  if (side) side = *side + gauss(jitter);
  if (centre) centre = *centre + gauss(jitter);
  const bool on_object = !side || (centre && *side - *centre > kMinThicknessM);
  if (side && centre && on_object && *side - *centre < kMaxThicknessM) {
    thickness_sum_m_ += *side - *centre;
    ++thickness_looks_;
  }
  const double thickness = thickness_looks_ > 0 ? thickness_sum_m_ / thickness_looks_ : kTypicalThicknessM;
  // On another object (support_m_ from the labels when it chose it) the
  // fingertips go to half the object's own thickness above its support.
  const double own = std::max(kMinThicknessM, thickness - support_m_);
  const double tolerance = std::max(p.height_tolerance_m, 2.0 * jitter);
  double down = 0.0;  // how far it wants the fingertips lower
  if (centre && on_object) {
    down = *centre - (p.fingertip_offset_m - own / 2.0 + j.depth_m);
  } else if (side) {
    down = *side - (p.fingertip_offset_m + support_m_ + own / 2.0 + j.depth_m);
  } else {
    return std::nullopt;
  }
  // Whatever its judgement, a person watching the side read-outs knows how
  // high above the table the fingertips are (the read-out minus
  // fingertip_offset_m) and keeps them out of the lowest quarter of the
  // object's side, allowing for its own tolerance, instead of driving them
  // into what it stands on.
  if (side) {
    down = std::min(down, *side - p.fingertip_offset_m - support_m_ - own / kTableClearanceThickness - tolerance);
  }
  return Percept{{down, 0.0}, tolerance};
}

// ------------------------------------------------------------------ steering

double& SimOperator::rate(Steer kind) {
  switch (kind) {
    case Steer::kXY:
      return rate_xy_px_s_;
    case Steer::kZ:
      return rate_z_m_s_;
    case Steer::kRoll:
      return rate_roll_deg_s_;
    case Steer::kYawSelect:
      break;
  }
  return rate_yaw_deg_s_;
}

// Intermittent control (Craik 1947; Gawthrop, Loram, Lakie & Gollee 2011):
// the operator samples the error, makes one open-loop sub-movement of Fitts
// duration towards it, releases the stick and pauses (dwell_s) before the
// next sample; a sub-movement at full deflection is followed by the next
// without a pause (the stick stays pushed) while the error still needs it.
bool SimOperator::steer(Steer kind, const std::optional<Percept>& percept, double now_s, OperatorAction& out) {
  // Lead for the arm's lag (McRuer & Jex 1967: operators add lead to a
  // lagging plant): watching the view while pushing, the operator lets go as
  // soon as what remains along the push is what the arm coasts after a
  // release (lead_s at the push's rate), not when it has reached the goal.
  // The push was cut short, so it teaches the internal model nothing.
  const bool lets_coast =
      moving_ && percept && last_error_ &&
      percept->error.dot(*last_error_ / cv::norm(*last_error_)) <= push_ * rate(kind) * subject_.params.lead_s;
  if (lets_coast) last_error_.reset();
  if (moving_ && (now_s >= move_until_s_ || lets_coast)) {
    moving_ = false;
    // Near the goal the operator lets go and looks before a fine correction:
    // while the arm moves the view lags it.
    if (lets_coast || !saturated_ || !percept || !needs_full_deflection(kind, *percept)) {
      deflection_ = {};
      rest_until_s_ = now_s + subject_.params.dwell_s * factor_;
    }
  }
  if (!moving_ && now_s >= rest_until_s_) {
    if (!percept) {
      deflection_ = {};
    } else {
      learn_rate(kind, *percept);
      if (cv::norm(percept->error) < percept->tolerance) {
        deflection_ = {};
        return true;
      }
      plan_submovement(kind, *percept, now_s);
    }
  }
  if (kind == Steer::kXY) {
    out.x = deflection_.x;
    out.y = deflection_.y;
  } else if (kind == Steer::kZ) {
    out.y = deflection_.x;
  } else {
    out.twist = deflection_.x;
  }
  return false;
}

// Noisy proportional steering with overshoot: the deflection asks for the
// rate that would cover the perceived error (1 + overshoot) in the
// sub-movement's time, by the operator's internal model of the mode's rate,
// times its steering gain and a multiplicative noise (Meyer et al. 1988:
// aimed movements are a primary sub-movement and corrections).
double SimOperator::wanted_deflection(Steer kind, const Percept& percept, double overshoot) {
  const OperatorParams& p = subject_.params;
  const double d = cv::norm(percept.error);
  return p.steering_gain * d * (1.0 + overshoot) / fitts_duration_s(p, d, percept.tolerance, factor_) / rate(kind);
}

bool SimOperator::needs_full_deflection(Steer kind, const Percept& percept) {
  return cv::norm(percept.error) >= percept.tolerance &&
         wanted_deflection(kind, percept, subject_.params.overshoot) >= 1.0;
}

void SimOperator::plan_submovement(Steer kind, const Percept& percept, double now_s) {
  const OperatorParams& p = subject_.params;
  const double d = cv::norm(percept.error);
  const double duration = fitts_duration_s(p, d, percept.tolerance, factor_);
  const double overshoot = std::max(-0.5, p.overshoot + gauss(p.overshoot / 2.0));
  double r = wanted_deflection(kind, percept, overshoot) * std::max(0.0, 1.0 + gauss(p.steering_noise));
  saturated_ = r >= 1.0;
  r = std::min(r, 1.0);
  const cv::Point2d u = percept.error / d;
  // The stick component that reduces each error (teleop::manual_motion):
  // XY: right moves the image right, forward moves it up; Z: forward is up;
  // roll: clockwise twist turns the grasp line counter-clockwise (da/dt =
  // +wz); YAW SELECT: clockwise twist turns the proposed line clockwise.
  if (kind == Steer::kXY) {
    deflection_ = {deflection_for(r * u.x, p.stick_deadzone), deflection_for(-r * u.y, p.stick_deadzone)};
  } else if (kind == Steer::kZ) {
    deflection_ = {deflection_for(-r * u.x, p.stick_deadzone), 0.0};
  } else {
    const double sign = kind == Steer::kRoll ? -1.0 : 1.0;
    deflection_ = {deflection_for(sign * r * u.x, p.twist_deadzone), 0.0};
  }
  planned_effect_ = r * duration;
  push_ = r;
  last_error_ = percept.error;
  moving_ = true;
  move_until_s_ = now_s + duration;
}

// The internal model of a mode's rate follows what the last sub-movement
// achieved along its direction (halfway, geometrically, at most a factor 4 at
// once): operators calibrate their control gain from feedback (McRuer & Jex
// 1967's crossover model adapts to the plant). Only a sub-movement followed
// by a pause teaches: after one at full deflection the arm is still moving
// (and the view lags it), so what it achieved is not yet seen.
void SimOperator::learn_rate(Steer kind, const Percept& percept) {
  if (!last_error_ || planned_effect_ < 0.05 || saturated_) {
    last_error_.reset();
    return;
  }
  const double d = cv::norm(*last_error_);
  const double achieved = (*last_error_ - percept.error).dot(*last_error_ / d);
  last_error_.reset();
  if (achieved <= 0.0) return;
  double& r = rate(kind);
  const double observed = achieved / planned_effect_;
  r = std::clamp(std::sqrt(r * observed), r / 4.0, r * 4.0);
}

// The second look before confirming: a fresh judgement; a disagreement of
// more than kNoticeTolerances tolerances is a mistake noticed with
// notice_probability (E), otherwise the operator confirms.
void SimOperator::verify_steered(const OperatorView& view) {
  const Steer kind = steer_kind();
  const std::optional<Percept> second = perceive(kind, view, judge());
  std::bernoulli_distribution notice(subject_.params.notice_probability);
  const bool off = second && cv::norm(second->error) > kNoticeTolerances * second->tolerance;
  stage_ = off && notice(rng_) ? Stage::kSoftError : Stage::kConfirm;
}

}  // namespace vap::simop
