// The operator's camera view (thesis fig. 2.5, 2.7,
// 4.2, 4.16, 4.17): the colour stream, letterboxed to keep its aspect ratio,
// with a head-up display drawn over it, and click-to-target.
//
// What is drawn (paintEvent, QPainter, antialiased; nothing blocks, nothing is
// computed beyond layout):
//  - the frame, scaled into image_rect() (centred, aspect ratio kept; the bars
//    beside or above it are kLetterboxColour), or, without a frame, the
//    "NO CAMERA" state: kNoCameraColour background, big "NO CAMERA" text and
//    the reason given by set_no_camera_reason();
//  - on the frame: the targeting reticle at the image centre (its centre dot is
//    kReticleColour), the centre distance under it and the left / right
//    distances at the left / right edges (cm; "--" when unknown); detected
//    objects as thin kObjectColour rotated boxes with their ids; the tracked
//    target as a thick kTargetColour box with its grasp line (kGraspColour)
//    through the centroid along the grasp angle; the yaw-selection line of
//    fig. 2.7 right (kYawColour) through the image centre;
//  - indicators (on the frame, or on the whole widget without one): AUTO /
//    MANUAL top left (kAutoColour / kManualColour fill), link and joystick
//    badges top right (kOkColour / kBadColour) with fps and image age under
//    them, speed bar and roll dial bottom left, the control-mode indicator
//    (manual axis set or autonomous phase) bottom right, the executive's
//    prompt bottom centre;
//  - when motion is zeroed (HudState::motion_note not empty): the reason in
//    large dark text on a kMotionNoteColour band across the lower middle of
//    the view (motion_note_rect()), where the operator looks, clear of the
//    e-stop band;
//  - when estop: a full-width kEstopColour band across the middle with
//    "E-STOP", and a red frame round the widget, over everything.
//
// Coordinates. "Image pixels" are the frame's pixel coordinates in OpenCV's
// convention: pixel (i, j) has its centre at (i, j), so the frame spans
// [-0.5, w - 0.5] x [-0.5, h - 0.5] and its centre is ((w-1)/2, (h-1)/2).
// "Widget" coordinates are QPainter's logical coordinates (widget pixel (X, Y)
// covers [X, X+1) x [Y, Y+1)); a click on widget pixel (X, Y) is taken at that
// pixel's centre.
//
// Click-to-target: a left click inside image_rect() emits target_requested
// with the clicked image point and the id of the detected object it hits
// (object_at()), or -1 for a point target. Clicks on the letterbox bars, other
// buttons, and clicks without a frame emit nothing.
//
// Keys: none are handled. The focus policy is Qt::StrongFocus (a click focuses
// the view), and every key event is ignored, so it propagates to the parent:
// the main window routes keys.
//
// Threads: GUI thread only (conventions rule 6). The station's frame mailbox
// converts with to_qimage() and hands the newest frame over with set_frame().
#pragma once

#include <QColor>
#include <QImage>
#include <QPointF>
#include <QPolygonF>
#include <QRectF>
#include <QString>
#include <QWidget>
#include <array>
#include <optional>
#include <vector>

namespace vap::vision {
struct DetectedObject;
}

class QPainter;

namespace vap::ui {

struct HudLayout;  // one paint's layout (camera_hud.cpp)

// A detected object as the HUD draws it; all in image pixels.
struct HudObject {
  int id = 0;
  QPointF centroid_px;
  std::array<QPointF, 4> corners_px{};  // rotated box, corners in order around it
  // Finger closing line, [0, 180) degrees from image +x, counter-clockwise on
  // screen (vision/grasp.hpp's convention).
  double grasp_angle_deg = 0.0;
  // How high its top stands above the table (vision::DetectedObject::height_m),
  // metres; labelled in cm beside its number so an operator can tell a flat
  // card from a box and a short object from its tall neighbour.
  std::optional<double> height_m;
  // The target's: where the open fingers come down (image px,
  // behaviors::finger_marks_px); the grasp line ends there. nullopt: the marks
  // go just beyond the box.
  std::optional<std::array<QPointF, 2>> finger_px;
};

// From the vision pipeline's object: the minimal box of its grasp pose (or
// its min_area_rect when the grasp pose is not valid).
HudObject to_hud_object(const vision::DetectedObject& object);
// The label above an object's box: its number and, when known, its height,
// e.g. "3  4.2 cm".
QString object_label(const HudObject& object);

// Everything the HUD shows besides the frame. Plain values; set as a whole.
struct HudState {
  bool autonomous = false;  // the AUTO / MANUAL indicator
  // Control-mode indicator (bottom right): the manual axis set, e.g. "ARM XY"
  // (teleop::mode_label), or the autonomous phase, e.g. "AUTO: DESCEND".
  QString mode_text;
  // HUD distances (vision Distances), metres; shown in cm.
  std::optional<double> centre_m;
  std::optional<double> left_m;
  std::optional<double> right_m;
  double speed_mps = 0.0;         // commanded / measured end-effector speed
  double speed_limit_mps = 0.40;  // full scale of the speed bar (V_LIM, thesis §4.1.16); > 0
  // End-effector roll: 0 = dial needle up, positive clockwise on screen.
  double roll_rad = 0.0;
  std::vector<HudObject> objects;   // drawn thin
  std::optional<HudObject> target;  // the tracked target: thick box + grasp line
  // Proposed gripper line of the yaw-selection gesture (teleop::YawSelection),
  // radians, same convention as the grasp angle; drawn through the image centre.
  std::optional<double> yaw_selection_rad;
  double fps = 0.0;           // <= 0: shown as "--"
  double image_age_s = -1.0;  // age of the shown frame; < 0: none
  bool link_up = false;
  QString link_text;  // e.g. "12 ms"; empty: "UP" / "DOWN"
  bool joystick_connected = false;
  QString joystick_text;  // e.g. "Logitech Extreme 3D"; empty: "OK" / "NONE"
  bool estop = false;
  QString prompt;  // the executive's prompt for a manual module; empty: none
  // Why motion is zeroed, in the operator's words (e.g. "Robot link down",
  // "Press R to resume the robot"); empty: motion is not zeroed, nothing shown.
  QString motion_note;
};

class CameraHud : public QWidget {
  Q_OBJECT

 public:
  // Definite colours, public so that tests can check pixels.
  static constexpr QRgb kAutoColour = qRgb(0x1f, 0xa8, 0x4f);        // AUTO fill (green)
  static constexpr QRgb kManualColour = qRgb(0xff, 0xa0, 0x00);      // MANUAL fill (amber)
  static constexpr QRgb kReticleColour = qRgb(0x00, 0xe5, 0xff);     // reticle (cyan)
  static constexpr QRgb kObjectColour = qRgb(0xff, 0xf1, 0x76);      // detected objects (pale yellow)
  static constexpr QRgb kTargetColour = qRgb(0xff, 0x40, 0xc0);      // tracked target box (magenta)
  static constexpr QRgb kGraspColour = qRgb(0xc6, 0xff, 0x00);       // grasp line (lime)
  static constexpr QRgb kYawColour = qRgb(0xb3, 0x88, 0xff);         // yaw-selection line (violet)
  static constexpr QRgb kOkColour = qRgb(0x2e, 0x9e, 0x44);          // badge: link up / joystick
  static constexpr QRgb kBadColour = qRgb(0xd6, 0x2b, 0x2b);         // badge: down / missing
  static constexpr QRgb kEstopColour = qRgb(0xd0, 0x00, 0x00);       // e-stop band
  static constexpr QRgb kMotionNoteColour = qRgb(0xff, 0xe0, 0x1a);  // "motion zeroed" band (yellow)
  static constexpr QRgb kNoCameraColour = qRgb(0x17, 0x19, 0x1e);    // "NO CAMERA" background
  static constexpr QRgb kLetterboxColour = qRgb(0x0a, 0x0b, 0x0d);   // bars beside the frame
  // A click within this many image pixels of an object's centroid selects it.
  static constexpr double kSnapRadiusPx = 12.0;

  explicit CameraHud(QWidget* parent = nullptr);

  // Shows `frame` (the newest; the previous one is dropped) and schedules a
  // repaint. A null image is the same as clear_frame(). Any QImage format;
  // stored as RGB32 (ARGB32_Premultiplied with alpha) so that paint never
  // converts (one conversion per frame, not one per paint).
  void set_frame(const QImage& frame);
  // No frame: the "NO CAMERA" state with the reason text.
  void clear_frame();
  bool has_frame() const { return !frame_.isNull(); }
  QSize frame_size() const { return frame_.size(); }
  // Shown under "NO CAMERA", e.g. "link down: no colour frame for 1.2 s".
  void set_no_camera_reason(const QString& reason);
  const QString& no_camera_reason() const { return no_camera_reason_; }

  void set_state(const HudState& state);
  const HudState& state() const { return state_; }
  // The AUTO / MANUAL indicator's text: "AUTO" or "MANUAL".
  QString mode_indicator_text() const;

  // Where the frame is drawn (widget coordinates); empty without a frame.
  QRectF image_rect() const;
  // Where the motion note's band is drawn (widget coordinates): the width of
  // the frame (of the widget without one), centred at 72% of its height.
  QRectF motion_note_rect() const;
  // Image pixels <-> widget coordinates (see the header comment). Without a
  // frame both return their argument unchanged.
  QPointF widget_to_image(QPointF widget_pt) const;
  QPointF image_to_widget(QPointF image_px) const;
  // The id of the object a click at `image_px` selects: among the objects
  // whose rotated box contains the point or whose centroid is within
  // kSnapRadiusPx, the one with the nearest centroid; -1 when none.
  int object_at(QPointF image_px) const;

  QSize sizeHint() const override { return {960, 720}; }
  QSize minimumSizeHint() const override { return {320, 240}; }

 signals:
  // Left click inside the image: the clicked point (image pixels) and the
  // object_at() id there (-1: a point target).
  void target_requested(QPointF image_px, int object_id);

 protected:
  void paintEvent(QPaintEvent* event) override;
  void mousePressEvent(QMouseEvent* event) override;

 private:
  // The drawing steps of paintEvent, in painting order (camera_hud.cpp).
  void draw_no_camera(QPainter& p, const HudLayout& l) const;
  void draw_objects(QPainter& p, const HudLayout& l) const;
  void draw_target(QPainter& p, const HudLayout& l) const;
  void draw_yaw_selection(QPainter& p, const HudLayout& l) const;
  void draw_reticle_and_distances(QPainter& p, const HudLayout& l) const;
  void draw_mode_indicator(QPainter& p, const HudLayout& l) const;
  void draw_badges(QPainter& p, const HudLayout& l) const;
  QRectF draw_speed_and_roll(QPainter& p, const HudLayout& l) const;
  QRectF draw_control_mode(QPainter& p, const HudLayout& l) const;
  void draw_prompt(QPainter& p, const HudLayout& l, const QRectF& bottom_left, const QRectF& bottom_right) const;
  void draw_motion_note(QPainter& p, const HudLayout& l) const;
  void draw_estop(QPainter& p, const HudLayout& l) const;
  QPolygonF box_of(const HudObject& o) const;  // in widget coordinates

  QImage frame_;
  QString no_camera_reason_;
  HudState state_;
};

}  // namespace vap::ui
