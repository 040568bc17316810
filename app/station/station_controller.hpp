// The station's presenter behind the main window: widgets <-> the trial runner
// (trial_runner.hpp, which holds the whole trial flow and the e-stop policy)
// and the headless core (StationCore: robot link, vision, joystick and
// keyboard, control loop). It owns the timers, the task file watcher and the
// session (open/close, the rosbag), and nothing of the trial logic.
//
// Per UI tick (GUI thread, ui_rate_hz): the runner ticks on a snapshot of the
// link; the newest processed frame goes to the HUD (only when new), with why
// motion is zeroed in words; the strip, the status panel and the experimenter
// panel show the runner's view.
//
// Nothing here blocks the GUI thread, which also delivers the keyboard
// e-stop: the session recorder runs on its own thread (session::
// AsyncRecorder), and the scene reset service call, the rosbag start/stop
// and the session summary run on worker threads whose results come back by
// queued calls. StationCore's getters copy under short locks.
#pragma once

#include <QFileSystemWatcher>
#include <QObject>
#include <QTimer>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/station_core.hpp"
#include "link/bag_recorder.hpp"
#include "planner/analysis.hpp"
#include "planner/session_stats.hpp"
#include "planner/task.hpp"
#include "session/async_recorder.hpp"
#include "station/trial_runner.hpp"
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
  // The session recorder's options (tests: a slow disk through before_request).
  session::AsyncRecorderOptions recorder;
};

struct ControllerStats {
  std::uint64_t ui_ticks = 0;
  std::uint64_t frames_shown = 0;  // new frames handed to the HUD
  int trials_ended = 0, trials_succeeded = 0;
};

class StationController : public QObject {
  Q_OBJECT
 public:
  // core and window must outlive the controller.
  StationController(StationCore& core, ui::MainWindow& window, planner::Task task, StationOptions options);
  ~StationController() override;

  const planner::Executive& executive() const { return runner_.executive(); }
  const planner::Task& task() const { return runner_.task(); }
  TrialRunner& runner() { return runner_; }
  // The session being recorded (nullptr when none).
  session::AsyncRecorder* recorder() { return recorder_.get(); }
  // Starts recording to a session folder (creating it, or resuming it after
  // a crash) off the GUI thread; false when the form is incomplete. Whether
  // it opened shows in the experimenter panel (and recorder()->status()).
  bool open_session(const std::string& dir, const std::string& subject, const std::string& condition);
  void close_session();
  // The current session's estimates into the live task, in memory (the task
  // file is untouched until save_task_with_estimates()); false when there are
  // none or a trial runs (the panel says why).
  bool load_session_estimates();
  // Writes the live task with its estimates into the session folder
  // (atomically); the path written, empty on failure.
  std::string save_task_with_estimates();
  // Blocks until the summary and the other workers have finished (tests).
  void wait_for_workers();
  const ControllerStats& stats() const { return stats_; }
  // One UI tick, public so tests can drive it (the timer calls it too).
  void tick();

 signals:
  void trial_ended(bool success);
  void auto_trials_done();  // StationOptions::auto_trials trials have ended

 private:
  class SessionRecording;

  void connect_window();
  void connect_strip();
  void connect_experimenter();
  void connect_keyboard();
  void apply_plan();
  void start_trial();
  void on_trial_ended(bool success);
  void on_task_replaced();
  void auto_trial_tick(const StationStatus& status);
  void update_hud(const StationStatus& status);
  void update_health(const StationStatus& status);
  void update_strip();
  void refresh_summary();
  void show_summary(const planner::StatsReport& report, const planner::SessionData& data);
  void update_session_panel();
  std::string session_text(const session::AsyncRecorderStatus& st) const;
  void reload_task_file();
  void run_in_background(std::function<void()> work);

  StationCore& core_;
  ui::MainWindow& window_;
  StationOptions options_;
  TrialRunner runner_;
  ControllerStats stats_;
  QTimer timer_;
  QFileSystemWatcher watcher_;
  std::unique_ptr<session::AsyncRecorder> recorder_;
  std::unique_ptr<SessionRecording> recording_;
  std::shared_ptr<BagRecorder> bag_;
  std::string session_dir_;
  std::string session_message_;  // the last thing said about the session
  std::thread summary_thread_;   // session estimates off the GUI thread
  struct Worker {
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  std::vector<Worker> background_;                   // reset calls, bag start/stop, recorder close
  std::optional<std::string> estimated_task_text_;   // the live task with estimates, not saved yet
  std::optional<planner::StatsReport> last_report_;  // the session's latest estimates
  ui::SessionSummary summary_;
  bool reset_running_ = false;          // auto trials: the reset service call is on its way
  bool waiting_for_new_scene_ = false;  // auto trials: reset done, frames of the new scene awaited
  std::uint64_t frames_at_reset_ = 0;
  std::atomic<bool> frame_pending_{false};  // a queued HUD update not yet run
  std::uint64_t last_frame_shown_ = 0;
  std::uint64_t loop_ticks_since_ = 0;  // control loop rate, measured over >= 1 s
  std::chrono::steady_clock::time_point loop_rate_since_ = std::chrono::steady_clock::now();
  double loop_rate_hz_ = 0.0;
};

}  // namespace vap::app
