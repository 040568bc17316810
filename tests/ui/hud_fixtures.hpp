// Frames and HUD states shared by the CameraHud tests and the HUD benchmark.
#pragma once

#include <QImage>
#include <QPointF>

#include "ui/camera_hud.hpp"

namespace vap::ui::testing {

constexpr double kPi = 3.14159265358979323846;
constexpr QRgb kFrameGrey = qRgb(128, 128, 128);
constexpr QRgb kFrameBlock = qRgb(30, 90, 200);  // the coloured rectangle (RGB)

// 640x480 solid grey "table" with a blue block at x 80..239, y 300..419.
QImage synthetic_frame();

// A w x h box centred at `centre`, rotated by rot_deg (counter-clockwise on
// screen), with its grasp line at grasp_deg.
HudObject box_object(int id, QPointF centre, double w, double h, double rot_deg, double grasp_deg);

// The block as object 1, a rotated bar as object 2 (also the target), and a
// small object 3; manual mode with a prompt.
HudState manual_state();
// The same scene in an autonomous phase, without a prompt.
HudState auto_state();

}  // namespace vap::ui::testing
