// The station's composition root behind the main window (issue 6): feeds the
// widgets from the headless core (StationCore: ROS link, vision, joystick,
// control loop) and runs the executive under the live plan.
//
// Per UI tick (GUI thread, ui_rate_hz): the newest processed frame and its
// result go to the HUD (only when new), the link/loop health to the status
// panel; the control loop's operator events (trigger = the manual module is
// done, e-stop) and the pick runner's outcome are applied to the executive;
// when the executive starts a module the controller sets it up from its
// subtask binding: a manual module gets its allowed control modes and
// prompt, an autonomous one starts its pick goal. A robot fault (collision)
// during a module is a detected hard fault. Plan changes (slider, plan view)
// go to the executive, which applies them at the next subtask boundary.
//
// Nothing here blocks: StationCore's getters copy under short locks.
#pragma once

#include <QFileSystemWatcher>
#include <QObject>
#include <QTimer>
#include <atomic>
#include <chrono>
#include <mutex>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "behaviors/pick_runner.hpp"
#include "link/station_core.hpp"
#include "planner/analysis.hpp"
#include "planner/executive.hpp"
#include "planner/task.hpp"
#include "station/subtask_bindings.hpp"
#include "ui/plan_view.hpp"

namespace vap::ui {
class MainWindow;
}

namespace vap::app {

struct StationOptions {
  behaviors::PickBehaviorConfig pick;  // intrinsics come from the camera info
  double ui_rate_hz = 30.0;
  double no_camera_after_s = 1.0;  // the HUD shows "no camera" when the newest frame is older
  // Headless runs (tests, scripted experiments): start a trial as soon as the
  // link is up and a frame was processed, and again after each trial until
  // `trials` have ended (0: never start by itself).
  int auto_trials = 0;
  ui::PlanChoice initial_choice{ui::PlanSource::kVapPlusOptimal, 0};
  int initial_level = 0;  // the VAP slider
  // The task's file: watched, and reloaded when it changes (between trials;
  // a file that no longer loads is reported and the previous task kept).
  // Empty or a Qt resource (":/..."): not watched.
  std::string task_file;
  BehaviorOverrides behavior_overrides;  // validated by the constructor (std::invalid_argument)
};

struct ControllerStats {
  std::uint64_t ui_ticks = 0;
  std::uint64_t frames_shown = 0;  // new frames handed to the HUD
  int trials_ended = 0, trials_succeeded = 0;
};

class StationController : public QObject {
  Q_OBJECT
 public:
  // core, window and the task outlive nothing: the controller keeps a copy of
  // the task; core and window must outlive the controller.
  StationController(StationCore& core, ui::MainWindow& window, planner::Task task, StationOptions options);
  ~StationController() override;

  const planner::Executive& executive() const { return executive_; }
  const planner::Task& task() const { return task_; }
  const ControllerStats& stats() const { return stats_; }
  // One UI tick, public so tests can drive it (the timer calls it too).
  void tick();

 signals:
  void trial_ended(bool success);
  void auto_trials_done();  // StationOptions::auto_trials trials have ended

 private:
  void apply_plan();
  void start_trial();
  void report(planner::ModuleOutcome outcome, const std::string& why = {});
  void on_module_started();
  bool ensure_runner();
  void finish_module_setup();
  void drain_executive_events();
  void update_hud(const StationStatus& status);
  void update_strip();
  void next_branch();
  void set_task(planner::Task task);
  void reload_task_file();
  std::string behavior_of(int subtask) const;

  StationCore& core_;
  ui::MainWindow& window_;
  planner::Task task_;
  StationOptions options_;
  planner::Executive executive_;
  ControllerStats stats_;
  QTimer timer_;
  QFileSystemWatcher watcher_;
  bool reload_pending_ = false;  // the task file changed during a trial

  void set_runner(std::unique_ptr<behaviors::PickRunner> runner);
  std::mutex runner_mutex_;  // guards frame_runner_ against the vision thread
  std::unique_ptr<behaviors::PickRunner> runner_;  // one per trial: the target persists across goals
  behaviors::PickRunner* frame_runner_ = nullptr;  // = runner_.get(), read by the vision listener
  std::atomic<bool> frame_pending_{false};         // a queued HUD update not yet run
  std::optional<cv::Point2d> pending_target_;       // clicked before the runner existed
  std::optional<SubtaskBinding> binding_;          // of the running module
  bool module_autonomous_ = false;
  bool goal_started_ = false;
  std::uint64_t faults_at_module_start_ = 0;
  int last_module_runs_ = -1;  // the executive's module_runs when we last set a module up
  int last_trial_ = 0;
  std::uint64_t last_frame_shown_ = 0;
  std::string last_failure_;
  struct Chip {
    int subtask;
    bool autonomous;
    planner::ModuleOutcome outcome;
    bool ended;
  };
  std::vector<Chip> chips_;
  std::uint64_t loop_ticks_since_ = 0;  // control loop rate, measured over >= 1 s
  std::chrono::steady_clock::time_point loop_rate_since_ = std::chrono::steady_clock::now();
  double loop_rate_hz_ = 0.0;
};

}  // namespace vap::app
