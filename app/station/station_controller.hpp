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
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "behaviors/pick_runner.hpp"
#include "link/bag_recorder.hpp"
#include "link/station_core.hpp"
#include "planner/analysis.hpp"
#include "planner/executive.hpp"
#include "planner/session_stats.hpp"
#include "planner/task.hpp"
#include "session/recorder.hpp"
#include "station/subtask_bindings.hpp"
#include "ui/experimenter_panel.hpp"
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
  // Before each of those trials, call this std_srvs/Trigger service (the
  // simulator's sim/reset: a new scene); "" for none. A failed call stops the
  // run (auto_trials_done) with the reason.
  std::string reset_service;
  ui::PlanChoice initial_choice{ui::PlanSource::kVapPlusOptimal, 0};
  int initial_level = 0;  // the VAP slider
  // The task's file: watched, and reloaded when it changes (between trials;
  // a file that no longer loads is reported and the previous task kept).
  // Empty or a Qt resource (":/..."): not watched.
  std::string task_file;
  BehaviorOverrides behavior_overrides;  // validated by the constructor (std::invalid_argument)
  // Open this session at start (the experimenter panel can open one later).
  std::string session_dir;
  std::string subject, condition;
  std::string station_version = "vap-station 0.1.0";
  // ROS topics recorded into the session folder's record.bag while a session
  // is open (empty: none); split and free-space guard as in bag_options.
  std::vector<std::string> record_topics;
  BagRecorderOptions bag_options;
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
  // The session being recorded (nullptr when none).
  const session::Recorder* recorder() const { return recorder_.get(); }
  // Opens a session folder (creating it, or resuming it after a crash) and
  // records from now on; false with the reason in the experimenter panel.
  bool open_session(const std::string& dir, const std::string& subject, const std::string& condition);
  void close_session();
  // The current session's estimates into the live task, in memory (the task
  // file is untouched until save_task_with_estimates()); false when there are
  // none (the panel says why).
  bool load_session_estimates();
  // Writes the live task with its estimates into the session folder; the path
  // written, empty on failure.
  std::string save_task_with_estimates();
  // Blocks until the summary worker has finished (tests).
  void wait_for_summary();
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
  void refresh_summary();
  void show_summary(const planner::StatsReport& report, const planner::SessionData& data);
  void update_session_panel();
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
  std::unique_ptr<session::Recorder> recorder_;
  std::unique_ptr<BagRecorder> bag_;
  std::string session_dir_;
  std::string session_message_;  // the last thing said about the session
  std::optional<std::chrono::steady_clock::time_point> trial_started_;
  std::thread summary_thread_;                       // session estimates off the GUI thread
  std::optional<std::string> estimated_task_text_;   // the live task with estimates, not saved yet
  std::optional<planner::StatsReport> last_report_;  // the session's latest estimates
  ui::SessionSummary summary_;
  double trial_elapsed_s_ = 0.0;
  bool waiting_for_new_scene_ = false;  // auto trials: reset called, frames of the new scene awaited
  std::uint64_t frames_at_reset_ = 0;
  bool reload_pending_ = false;  // the task file changed during a trial

  void set_runner(std::unique_ptr<behaviors::PickRunner> runner);
  std::mutex runner_mutex_;                        // guards frame_runner_ against the vision thread
  std::unique_ptr<behaviors::PickRunner> runner_;  // one per trial: the target persists across goals
  behaviors::PickRunner* frame_runner_ = nullptr;  // = runner_.get(), read by the vision listener
  std::atomic<bool> frame_pending_{false};         // a queued HUD update not yet run
  std::optional<cv::Point2d> pending_target_;      // clicked before the runner existed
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
