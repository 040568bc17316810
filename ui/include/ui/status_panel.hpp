// The status panel: link, camera, joystick and
// control-loop health at a glance, the e-stop state and the controls that
// engage and reset it. Plain data in, two signals out; the panel never asks
// anything of the station itself.
#pragma once

#include <QString>
#include <QWidget>

class QLabel;
class QPushButton;

namespace vap::ui {

struct StationHealth {
  bool link_up = false;
  QString link_text;  // e.g. "UP" or the down reason
  double camera_fps = 0.0;
  double image_age_s = -1.0;              // < 0: no image yet
  unsigned long long dropped_frames = 0;  // bad images dropped by the link
  double vision_ms = 0.0;                 // processing time of the newest frame
  double vision_latency_p99_ms = 0.0;
  bool joystick_connected = false;
  QString joystick_name;
  double loop_rate_hz = 0.0;  // control loop ticks per second, measured; 0: not yet
  double loop_late_p99_ms = 0.0;
  QString zero_reasons;  // why the last command was zeroed, "" when it was not
  bool estop = false;
};

class StatusPanel : public QWidget {
  Q_OBJECT
 public:
  explicit StatusPanel(QWidget* parent = nullptr);
  void set_health(const StationHealth& health);
  const StationHealth& health() const { return health_; }

  // For tests and keyboard routing: the two e-stop buttons.
  QPushButton* estop_button() const { return estop_button_; }
  QPushButton* reset_button() const { return reset_button_; }

 signals:
  void estop_requested();
  void estop_reset_requested();

 private:
  StationHealth health_;
  QLabel* link_ = nullptr;
  QLabel* camera_ = nullptr;
  QLabel* vision_ = nullptr;
  QLabel* joystick_ = nullptr;
  QLabel* loop_ = nullptr;
  QLabel* zeroed_ = nullptr;
  QLabel* estop_ = nullptr;
  QPushButton* estop_button_ = nullptr;
  QPushButton* reset_button_ = nullptr;
};

}  // namespace vap::ui
