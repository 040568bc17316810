#include "ui/status_panel.hpp"

#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QVBoxLayout>

namespace vap::ui {
namespace {

void set_badge(QLabel* label, bool ok, const QString& text) {
  label->setText(text);
  label->setStyleSheet(ok ? "color: #1b7f2a; font-weight: bold;" : "color: #c62828; font-weight: bold;");
}

}  // namespace

StatusPanel::StatusPanel(QWidget* parent) : QWidget(parent) {
  auto* form = new QFormLayout;
  link_ = new QLabel;
  camera_ = new QLabel;
  vision_ = new QLabel;
  joystick_ = new QLabel;
  loop_ = new QLabel;
  zeroed_ = new QLabel;
  estop_ = new QLabel;
  for (QLabel* l : {link_, camera_, vision_, joystick_, loop_, zeroed_}) l->setWordWrap(true);
  form->addRow(tr("Link"), link_);
  form->addRow(tr("Camera"), camera_);
  form->addRow(tr("Vision"), vision_);
  form->addRow(tr("Joystick"), joystick_);
  form->addRow(tr("Control loop"), loop_);
  form->addRow(tr("Motion"), zeroed_);
  form->addRow(tr("E-stop"), estop_);

  estop_button_ = new QPushButton(tr("E-STOP (Space)"));
  estop_button_->setStyleSheet("QPushButton { background: #c62828; color: white; font-weight: bold; padding: 6px; }");
  estop_button_->setFocusPolicy(Qt::NoFocus);  // Space belongs to the window's e-stop shortcut
  reset_button_ = new QPushButton(tr("Reset e-stop (Ctrl+R)"));
  reset_button_->setFocusPolicy(Qt::NoFocus);
  connect(estop_button_, &QPushButton::clicked, this, &StatusPanel::estop_requested);
  connect(reset_button_, &QPushButton::clicked, this, &StatusPanel::estop_reset_requested);
  auto* buttons = new QHBoxLayout;
  buttons->addWidget(estop_button_);
  buttons->addWidget(reset_button_);

  auto* layout = new QVBoxLayout(this);
  layout->addLayout(form);
  layout->addLayout(buttons);
  set_health(health_);
}

void StatusPanel::set_health(const StationHealth& h) {
  health_ = h;
  set_badge(link_, h.link_up, h.link_up ? tr("UP") : tr("DOWN: %1").arg(h.link_text));
  const bool camera_ok = h.image_age_s >= 0.0 && h.camera_fps > 0.0;
  QString camera = h.image_age_s < 0.0
                       ? tr("no image yet")
                       : tr("%1 fps, age %2 ms").arg(h.camera_fps, 0, 'f', 1).arg(h.image_age_s * 1000.0, 0, 'f', 0);
  if (h.dropped_frames > 0) camera += tr(", %1 bad dropped").arg(h.dropped_frames);
  set_badge(camera_, camera_ok, camera);
  vision_->setText(tr("%1 ms per frame, stamp to result p99 %2 ms")
                       .arg(h.vision_ms, 0, 'f', 1)
                       .arg(h.vision_latency_p99_ms, 0, 'f', 0));
  set_badge(joystick_, h.joystick_connected, h.joystick_connected ? h.joystick_name : tr("not connected"));
  loop_->setText(
      h.loop_rate_hz > 0.0
          ? tr("%1 Hz, wake-up p99 late %2 ms").arg(h.loop_rate_hz, 0, 'f', 1).arg(h.loop_late_p99_ms, 0, 'f', 2)
          : tr("measuring..."));
  set_badge(zeroed_, h.zero_reasons.isEmpty(),
            h.zero_reasons.isEmpty() ? tr("passing") : tr("zeroed: %1").arg(h.zero_reasons));
  set_badge(estop_, !h.estop, h.estop ? tr("ENGAGED") : tr("released"));
  reset_button_->setEnabled(h.estop);
}

}  // namespace vap::ui
