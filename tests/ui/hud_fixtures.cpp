#include "hud_fixtures.hpp"

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "ui/image_convert.hpp"

namespace vap::ui::testing {

QImage synthetic_frame() {
  cv::Mat bgr(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::rectangle(bgr, cv::Rect(80, 300, 160, 120), cv::Scalar(200, 90, 30), cv::FILLED);  // BGR
  return to_qimage(bgr);
}

HudObject box_object(int id, QPointF centre, double w, double h, double rot_deg, double grasp_deg) {
  HudObject o;
  o.id = id;
  o.centroid_px = centre;
  const double a = rot_deg * kPi / 180.0;
  const QPointF u(std::cos(a) * w / 2, -std::sin(a) * w / 2);
  const QPointF v(std::sin(a) * h / 2, std::cos(a) * h / 2);
  o.corners_px = {centre - u - v, centre + u - v, centre + u + v, centre - u + v};
  o.grasp_angle_deg = grasp_deg;
  return o;
}

HudState manual_state() {
  HudState s;
  s.autonomous = false;
  s.mode_text = QStringLiteral("ARM XY");
  s.centre_m = 0.423;
  s.left_m = 0.401;
  s.right_m = 0.385;
  s.speed_mps = 0.12;
  s.roll_rad = 0.35;
  s.objects = {box_object(1, {159.5, 359.5}, 160, 120, 0, 90), box_object(2, {470, 330}, 110, 40, 35, 125),
               box_object(3, {430, 120}, 16, 14, 0, 0)};
  s.target = s.objects[1];
  s.fps = 29.8;
  s.image_age_s = 0.045;
  s.link_up = true;
  s.link_text = QStringLiteral("12 ms");
  s.joystick_connected = true;
  s.joystick_text = QStringLiteral("Extreme 3D");
  s.prompt = QStringLiteral("Move over the object, then pull the trigger");
  return s;
}

HudState auto_state() {
  HudState s = manual_state();
  s.autonomous = true;
  s.mode_text = QStringLiteral("AUTO: DESCEND");
  s.prompt.clear();
  s.speed_mps = 0.38;
  return s;
}

}  // namespace vap::ui::testing
