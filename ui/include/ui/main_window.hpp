// The station's main window: the camera HUD in the centre; on the
// right the autonomy panel (VAP slider and ranking), the plan view (VAP+
// table and cost curves) and, in tabs, the status panel and the
// experimenter panel; the task strip below. It owns
// no station logic: the composition root (app/station/) feeds the widgets and
// connects their signals.
//
// Every action has a keyboard path. The safety and driving keys are read by
// an application event filter (ui/key_filter.hpp, installed on qApp while the
// window exists), so that no focused widget can swallow them:
//   Space   engage the e-stop, whatever has focus (text fields, spin boxes,
//           other tabs, the window's dialogs); in a text field the space is
//           typed as well
//   Enter   start a trial (not while typing in a text field)
//   R       resume the robot after a stop (not while typing)
//   I J K L U O M G T   keyboard drive keys, press and release (not while
//           typing): drive_key()
// The others are window shortcuts (QShortcut; a text field keeps its letters):
//   Ctrl+R  reset the e-stop            Esc     abort the trial
//   S       the running module succeeded (the joystick trigger does the same)
//   E       soft error: retry the module
//   F       hard fault (when a module is paused after an e-stop: mark it failed)
//   B       next enabled branch at this node
//   + / -   autonomy level up / down (the slider; PageUp/PageDown on it too)
//   1 2 3   plan: VAP operator's level / VAP+ optimal / VAP+ chosen level
#pragma once

#include <QMainWindow>

class QTabWidget;
#include <functional>

namespace vap::ui {

class AutonomyPanel;
class CameraHud;
class ExperimenterPanel;
class KeyFilter;
class PlanView;
class StatusPanel;
class TaskStrip;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(QWidget* parent = nullptr);
  ~MainWindow() override;

  CameraHud* hud() const { return hud_; }
  AutonomyPanel* autonomy() const { return autonomy_; }
  PlanView* plan() const { return plan_; }
  StatusPanel* status() const { return status_; }
  ExperimenterPanel* experimenter() const { return experimenter_; }
  QTabWidget* bottom_tabs() const { return bottom_tabs_; }
  TaskStrip* strip() const { return strip_; }
  // This window or one of its dialogs is active: the state window_focus_changed
  // last reported (false until the window is first activated).
  bool station_focused() const;

 signals:
  // Also emitted by the status panel's buttons.
  void estop_requested();
  void estop_reset_requested();
  // B: the composition root knows the branches; it picks the next one.
  void next_branch_requested();
  // R, and the task strip's Resume button.
  void resume_requested();
  // A drive key (one of KeyFilter::kDriveKeys, upper case) went down or up.
  void drive_key(char letter, bool pressed);
  // The station (this window or one of its dialogs) became active / inactive.
  void window_focus_changed(bool focused);

 private:
  void add_shortcut(const QKeySequence& keys, const std::function<void()>& action);

  CameraHud* hud_ = nullptr;
  AutonomyPanel* autonomy_ = nullptr;
  PlanView* plan_ = nullptr;
  StatusPanel* status_ = nullptr;
  ExperimenterPanel* experimenter_ = nullptr;
  QTabWidget* bottom_tabs_ = nullptr;
  TaskStrip* strip_ = nullptr;
  KeyFilter* keys_ = nullptr;
};

}  // namespace vap::ui
