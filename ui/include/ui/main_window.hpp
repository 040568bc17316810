// The station's main window (issue 6): the camera HUD in the centre; on the
// right the autonomy panel (VAP slider and ranking), the plan view (VAP+
// table and cost curves) and, in tabs, the status panel and the
// experimenter panel (issue 7); the task strip below. It owns
// no station logic: the composition root (app/station/) feeds the widgets and
// connects their signals.
//
// Every action has a keyboard path (window-wide shortcuts, so they work
// whichever widget has focus):
//   Space   engage the e-stop          Ctrl+R  reset the e-stop
//   Enter   start a trial               Esc     abort the trial
//   S       the running module succeeded (the joystick trigger does the same)
//   E       soft error: retry the module
//   F       hard fault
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
class PlanView;
class StatusPanel;
class TaskStrip;

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  explicit MainWindow(QWidget* parent = nullptr);

  CameraHud* hud() const { return hud_; }
  AutonomyPanel* autonomy() const { return autonomy_; }
  PlanView* plan() const { return plan_; }
  StatusPanel* status() const { return status_; }
  ExperimenterPanel* experimenter() const { return experimenter_; }
  QTabWidget* bottom_tabs() const { return bottom_tabs_; }
  TaskStrip* strip() const { return strip_; }

 signals:
  // Also emitted by the status panel's buttons.
  void estop_requested();
  void estop_reset_requested();
  // B: the composition root knows the branches; it picks the next one.
  void next_branch_requested();

 private:
  void add_shortcut(const QKeySequence& keys, const std::function<void()>& action);

  CameraHud* hud_ = nullptr;
  AutonomyPanel* autonomy_ = nullptr;
  PlanView* plan_ = nullptr;
  StatusPanel* status_ = nullptr;
  ExperimenterPanel* experimenter_ = nullptr;
  QTabWidget* bottom_tabs_ = nullptr;
  TaskStrip* strip_ = nullptr;
};

}  // namespace vap::ui
