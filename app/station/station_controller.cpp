#include "station/station_controller.hpp"

#include <QFile>
#include <QPointF>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <utility>

#include "behaviors/pick_runner.hpp"
#include "planner/task_loader.hpp"
#include "session/atomic_file.hpp"
#include "station/link_snapshot.hpp"
#include "teleop/keyboard_input.hpp"
#include "teleop/safety.hpp"
#include "ui/autonomy_panel.hpp"
#include "ui/camera_hud.hpp"
#include "ui/experimenter_panel.hpp"
#include "ui/image_convert.hpp"
#include "ui/main_window.hpp"
#include "ui/status_panel.hpp"
#include "ui/task_strip.hpp"

namespace vap::app {

// The runner's session events into the AsyncRecorder (none of its calls
// waits for the disk).
class StationController::SessionRecording : public TrialRecording {
 public:
  explicit SessionRecording(session::AsyncRecorder& recorder) : recorder_(recorder) {}
  void record(const planner::ExecutiveEvent& event) override { recorder_.record(event); }
  void estop(bool engaged, const std::string& source) override { recorder_.estop(engaged, source); }
  void estop_resolved(int trial, const std::string& choice) override { recorder_.estop_resolved(trial, choice); }
  void note(const std::string& text) override { recorder_.note(text); }
  // An open that failed counts as stopped too: the experimenter asked for a
  // recorded session and is not getting one.
  bool failed() const override {
    const session::AsyncRecorderStatus st = recorder_.status();
    return st.failed || (!st.opening && !st.open);
  }

 private:
  session::AsyncRecorder& recorder_;
};

namespace {

TrialRunnerOptions runner_options(const StationOptions& options) {
  TrialRunnerOptions r;
  r.pick = options.pick;
  r.behavior_overrides = options.behavior_overrides;
  return r;
}

// The task file's text: a file or a Qt resource (":/..."); empty when unreadable.
std::string read_task_text(const std::string& path) {
  QFile f(QString::fromStdString(path));
  if (!f.open(QIODevice::ReadOnly)) return {};
  return f.readAll().toStdString();
}

// The strip rebuilds its chips on every set_progress: only when it changed.
bool same_progress(const ui::TrialProgress& a, const ui::TrialProgress& b) {
  const auto same_chip = [](const ui::ModuleChip& x, const ui::ModuleChip& y) {
    return x.subtask == y.subtask && x.autonomous == y.autonomous && x.state == y.state;
  };
  return a.trial == b.trial && a.running == b.running && a.outcome == b.outcome && a.prompt == b.prompt &&
         a.branches == b.branches && a.branch == b.branch && a.can_report == b.can_report && a.paused == b.paused &&
         a.pause_reason == b.pause_reason &&
         std::equal(a.chips.begin(), a.chips.end(), b.chips.begin(), b.chips.end(), same_chip);
}

}  // namespace

StationController::StationController(StationCore& core, ui::MainWindow& window, planner::Task task,
                                     StationOptions options)
    : core_(core),
      window_(window),
      options_(std::move(options)),
      runner_(std::move(task), core_.control(), runner_options(options_), [] { return teleop::Clock::now(); }) {
  runner_.set_listener({[this](bool ok) { on_trial_ended(ok); }, [this] { on_task_replaced(); }});
  window_.plan()->set_task(runner_.task());
  window_.autonomy()->set_task(runner_.task(), window_.plan()->analysis());
  window_.autonomy()->set_level(options_.initial_level);
  window_.plan()->set_operator_level(options_.initial_level);
  window_.plan()->set_choice(options_.initial_choice);
  apply_plan();
  connect_window();
  connect_strip();
  connect_experimenter();
  connect_keyboard();
  if (!options_.session_dir.empty()) {
    window_.experimenter()->set_form({QString::fromStdString(options_.subject),
                                      QString::fromStdString(options_.condition),
                                      QString::fromStdString(options_.session_dir)});
    open_session(options_.session_dir, options_.subject, options_.condition);
  }
  update_session_panel();
  if (!options_.task_file.empty() && options_.task_file.rfind(":/", 0) != 0) {
    watcher_.addPath(QString::fromStdString(options_.task_file));
    // Editors often replace the file (write a new one, rename it over): wait
    // for the writes to settle, then watch the new file again.
    connect(&watcher_, &QFileSystemWatcher::fileChanged, this,
            [this] { QTimer::singleShot(300, this, [this] { reload_task_file(); }); });
  }
  // Every processed frame: the pick runner steps on it (vision thread), and
  // the GUI is told with a payload-free queued call, coalesced (conventions
  // rule 5), so the HUD shows each new frame without polling for it.
  core_.set_vision_listener([this](const ProcessedFrame& f) {
    runner_.on_frame(f.result, f.depth, f.stamp, f.taken);
    if (!frame_pending_.exchange(true)) {
      QMetaObject::invokeMethod(
          this,
          [this] {
            frame_pending_ = false;
            update_hud(core_.status());
          },
          Qt::QueuedConnection);
    }
  });
  connect(&timer_, &QTimer::timeout, this, [this] { tick(); });
  timer_.start(static_cast<int>(std::lround(1000.0 / options_.ui_rate_hz)));
}

StationController::~StationController() {
  core_.set_vision_listener(nullptr);  // returns once no call runs: nothing steps the runner after this
  wait_for_workers();
  if (bag_) bag_->stop();
  recording_.reset();
  recorder_.reset();  // carries out what is queued, closes the session
}

void StationController::connect_window() {
  connect(window_.autonomy(), &ui::AutonomyPanel::level_changed, this, [this](int level) {
    window_.plan()->set_operator_level(level);
    apply_plan();
  });
  connect(window_.plan(), &ui::PlanView::choice_changed, this, [this](const ui::PlanChoice&) { apply_plan(); });
  // Engaging and resetting are recorded by the runner from the loop's events
  // (every source alike).
  connect(&window_, &ui::MainWindow::estop_requested, this,
          [this] { core_.control().engage_estop(teleop::EstopSource::kKey); });
  connect(&window_, &ui::MainWindow::estop_reset_requested, this, [this] { core_.control().reset_estop(); });
  connect(&window_, &ui::MainWindow::resume_requested, this, [this] {
    runner_.resume();
    update_strip();
  });
  connect(&window_, &ui::MainWindow::next_branch_requested, this, [this] {
    runner_.next_branch();
    update_strip();
  });
  connect(window_.hud(), &ui::CameraHud::target_requested, this, [this](QPointF px, int) {
    core_.request_target(cv::Point(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))));
    runner_.set_target(cv::Point2d(px.x(), px.y()));
  });
  connect(window_.plan(), &ui::PlanView::load_estimates_requested, this, [this] { load_session_estimates(); });
  connect(window_.plan(), &ui::PlanView::save_task_requested, this, [this] { save_task_with_estimates(); });
}

void StationController::connect_strip() {
  using planner::ModuleOutcome;
  ui::TaskStrip* strip = window_.strip();
  connect(strip, &ui::TaskStrip::start_requested, this, [this] { start_trial(); });
  connect(strip, &ui::TaskStrip::resume_requested, &window_, &ui::MainWindow::resume_requested);
  auto outcome = [this](ModuleOutcome o, const std::string& why) {
    // F on a module paused after an e-stop is the operator's "mark failed".
    if (o == ModuleOutcome::HardFault && runner_.view().awaiting_choice) {
      runner_.resolve(EstopChoice::kFail);
    } else {
      runner_.report(o, why);
    }
    update_strip();
  };
  connect(strip, &ui::TaskStrip::success_requested, this, [outcome] { outcome(ModuleOutcome::Success, {}); });
  connect(strip, &ui::TaskStrip::soft_error_requested, this, [outcome] { outcome(ModuleOutcome::SoftError, {}); });
  connect(strip, &ui::TaskStrip::hard_fault_requested, this,
          [outcome] { outcome(ModuleOutcome::HardFault, "marked by the operator"); });
  connect(strip, &ui::TaskStrip::abort_requested, this, [this] {
    runner_.abort_trial();
    update_strip();
  });
  connect(strip, &ui::TaskStrip::branch_requested, this, [this](int index) {
    runner_.choose_branch(index);
    update_strip();
  });
}

void StationController::connect_experimenter() {
  ui::ExperimenterPanel* ex = window_.experimenter();
  connect(ex, &ui::ExperimenterPanel::open_session_requested, this, [this](const ui::SessionForm& f) {
    open_session(f.folder.toStdString(), f.subject.toStdString(), f.condition.toStdString());
  });
  connect(ex, &ui::ExperimenterPanel::close_session_requested, this, [this] { close_session(); });
  connect(ex, &ui::ExperimenterPanel::continue_without_recording_requested, this, [this] {
    runner_.continue_without_recording();
    session_message_ = "trials go on without recording";
    update_session_panel();
    update_strip();
  });
  connect(ex, &ui::ExperimenterPanel::note_requested, this, [this](const QString& text) {
    if (recorder_) recorder_->note(text.toStdString());
  });
  connect(ex, &ui::ExperimenterPanel::start_trial_requested, this, [this] { start_trial(); });
  connect(ex, &ui::ExperimenterPanel::stop_trial_requested, this, [this] {
    runner_.stop_trial("stopped by the experimenter");
    update_strip();
  });
  connect(ex, &ui::ExperimenterPanel::abort_trial_requested, window_.strip(), &ui::TaskStrip::abort_requested);
  connect(ex, &ui::ExperimenterPanel::soft_error_requested, window_.strip(), &ui::TaskStrip::soft_error_requested);
  connect(ex, &ui::ExperimenterPanel::hard_fault_requested, this, [this] {
    runner_.report(planner::ModuleOutcome::HardFault, "marked by the experimenter");
    update_strip();
  });
}

// Without a joystick the keyboard is the operator's device (StationCore's
// fallback input): the drive keys while held, and autonomy only while the
// window has focus (the dead-man of teleop_twist_keyboard's convention).
void StationController::connect_keyboard() {
  connect(&window_, &ui::MainWindow::drive_key, this, [this](char letter, bool pressed) {
    if (const std::optional<teleop::KeyboardInput::Key> key = teleop::key_for_letter(letter)) {
      core_.keyboard().set_key(*key, pressed);
    }
  });
  connect(&window_, &ui::MainWindow::window_focus_changed, this,
          [this](bool focused) { core_.keyboard().set_focused(focused); });
}

bool StationController::open_session(const std::string& dir, const std::string& subject, const std::string& condition) {
  if (dir.empty() || subject.empty()) {
    session_message_ = "a session needs a subject and a folder";
    update_session_panel();
    return false;
  }
  close_session();
  session::SessionInfo info;
  info.subject = subject;
  info.condition = condition;
  info.task_name = runner_.task().name;
  info.task_path = options_.task_file;
  const std::string text = read_task_text(options_.task_file);
  if (!text.empty()) info.task_sha256 = session::sha256_hex(text);
  info.station_version = options_.station_version;
  info.topics_recorded = options_.record_topics;
  recorder_ = std::make_unique<session::AsyncRecorder>(options_.recorder);
  recorder_->open(dir, info);
  // The live plan, so the session says what level runs from the start.
  const planner::PlanInfo& pi = runner_.executive().plan_info();
  recorder_->level_changed(pi.level, pi.planner);
  recording_ = std::make_unique<SessionRecording>(*recorder_);
  runner_.set_recording(recording_.get());
  session_dir_ = dir;
  session_message_.clear();
  if (!options_.record_topics.empty()) {
    bag_ = std::make_shared<BagRecorder>();
    run_in_background([bag = bag_, topics = options_.record_topics, dir, opts = options_.bag_options] {
      bag->start(topics, dir, opts);
    });
  }
  refresh_summary();
  update_session_panel();
  return true;
}

void StationController::close_session() {
  if (!recorder_) return;
  if (summary_thread_.joinable()) summary_thread_.join();
  if (bag_) run_in_background([bag = std::move(bag_)] { bag->stop(); });
  bag_.reset();
  runner_.set_recording(nullptr);
  recording_.reset();
  recorder_->close();
  // The worker finishes what is queued and closes the files, off this thread.
  run_in_background([recorder = std::shared_ptr<session::AsyncRecorder>(std::move(recorder_))] {});
  session_message_ = "session " + session_dir_ + " closed";
  session_dir_.clear();
  summary_ = {};
  last_report_.reset();
  update_session_panel();
}

// Workers that have finished are joined when the next one starts, so a long
// headless run does not pile up threads.
void StationController::run_in_background(std::function<void()> work) {
  for (auto it = background_.begin(); it != background_.end();) {
    if (*it->done) {
      it->thread.join();
      it = background_.erase(it);
    } else {
      ++it;
    }
  }
  auto done = std::make_shared<std::atomic<bool>>(false);
  background_.push_back({std::thread([work = std::move(work), done] {
                           work();
                           *done = true;
                         }),
                         done});
}

void StationController::wait_for_workers() {
  if (summary_thread_.joinable()) summary_thread_.join();
  for (Worker& w : background_) w.thread.join();
  background_.clear();
}

// The session's estimates are computed from its files on a worker thread
// (reading them is I/O; the GUI never waits for it) and shown when ready;
// the recorder is flushed there first, so the trial just ended is in them.
void StationController::refresh_summary() {
  if (!recorder_) return;
  if (summary_thread_.joinable()) summary_thread_.join();
  summary_thread_ = std::thread([this, recorder = recorder_.get(), dir = session_dir_, task = runner_.task()] {
    recorder->flush();
    planner::SessionData data = planner::read_sessions({dir});
    planner::StatsReport report = planner::compute_stats(data, {}, &task);
    QMetaObject::invokeMethod(
        this, [this, report = std::move(report), data = std::move(data)] { show_summary(report, data); },
        Qt::QueuedConnection);
  });
}

void StationController::show_summary(const planner::StatsReport& report, const planner::SessionData& data) {
  if (!recorder_) return;
  last_report_ = report;
  int successes = 0, counted = 0;
  double duration = 0.0;
  for (const planner::TrialRecord& t : data.trials) {
    if (t.outcome == planner::TrialOutcome::Aborted) continue;
    ++counted;
    duration += t.duration;
    if (t.outcome == planner::TrialOutcome::Success) ++successes;
  }
  summary_.trials = counted;
  summary_.successes = successes;
  summary_.mean_duration_s = counted > 0 ? duration / counted : 0.0;
  summary_.estimates.clear();
  for (const planner::ModuleEstimate& m : report.all.modules) {
    ui::EstimateRow row;
    row.subtask = QString::fromStdString(m.subtask);
    row.mode = planner::to_string(m.mode);
    row.n = m.n;
    row.p = m.p;
    row.p_low = m.p_low;
    row.p_high = m.p_high;
    row.cost = m.cost;
    row.cost_sd = std::isnan(m.cost_sd) ? 0.0 : m.cost_sd;
    summary_.estimates.push_back(row);
  }
  update_session_panel();
}

std::string StationController::session_text(const session::AsyncRecorderStatus& st) const {
  if (st.opening) return "opening " + session_dir_ + "...";
  if (!st.open_error.empty()) return "cannot record to " + session_dir_ + ": " + st.open_error;
  if (st.failed) return "recording stopped: " + st.error;
  std::string text = "recording to " + session_dir_ + " (" + std::to_string(st.lines_written) + " lines; " +
                     (session_message_.empty() ? recorder_->resume_report().summary() : session_message_) + ")";
  if (bag_) {
    // A full disk or a write error stops the bag, not the station.
    const BagRecorderStatus b = bag_->status();
    text += "; rosbag " + std::string(bag_recorder_state_name(b.state)) + ": " + std::to_string(b.messages) +
            " messages, " + std::to_string(b.bytes / 1024) + " KiB in " + std::to_string(b.files.size()) + " file(s)";
    if (b.dropped > 0) text += ", " + std::to_string(b.dropped) + " dropped";
    if (!b.reason.empty()) text += " (" + b.reason + ")";
  }
  return text;
}

void StationController::update_session_panel() {
  ui::SessionSummary s = summary_;
  s.recording = recorder_ != nullptr;
  if (recorder_) {
    const session::AsyncRecorderStatus st = recorder_->status();
    s.failed = recording_->failed() || (bag_ && bag_->status().failed);
    s.status = QString::fromStdString(session_text(st));
  } else {
    s.failed = false;
    s.status = QString::fromStdString(session_message_);
  }
  window_.experimenter()->set_summary(s);
  // No new executive under a running trial: the estimates wait for its end.
  window_.plan()->set_estimates_available(recorder_ && !summary_.estimates.empty() && !runner_.trial_running(),
                                          estimated_task_text_.has_value());
}

bool StationController::load_session_estimates() {
  if (runner_.trial_running()) {
    session_message_ = "estimates are loaded between trials";
    update_session_panel();
    return false;
  }
  if (!recorder_ || !last_report_ || last_report_->all.modules.empty()) {
    session_message_ = "no session estimates yet";
    update_session_panel();
    return false;
  }
  const std::string text = read_task_text(options_.task_file);
  try {
    const planner::IntoResult into = planner::write_estimates_into(
        text, runner_.task(), last_report_->all.modules, "estimates of session " + session_dir_ + " (not saved)");
    planner::Task updated = planner::parse_task(into.text, options_.task_file + " + session estimates");
    estimated_task_text_ = into.text;
    runner_.replace_task(std::move(updated));
    session_message_ = std::to_string(into.replaced.size()) + " modules now use the session's estimates (" +
                       std::to_string(into.kept.size()) + " without data kept)";
  } catch (const std::exception& e) {
    session_message_ = std::string("estimates not loaded: ") + e.what();
    update_session_panel();
    return false;
  }
  update_session_panel();
  return true;
}

std::string StationController::save_task_with_estimates() {
  if (!estimated_task_text_ || session_dir_.empty()) return {};
  const std::string path = session_dir_ + "/task-with-estimates.yaml";
  const std::string error = session::write_file_atomic(path, *estimated_task_text_);
  if (!error.empty()) {
    session_message_ = "cannot write " + path + ": " + error;
    update_session_panel();
    return {};
  }
  estimated_task_text_.reset();
  session_message_ = "saved " + path + " (vap-station --task " + path + ")";
  update_session_panel();
  return path;
}

void StationController::reload_task_file() {
  const QString path = QString::fromStdString(options_.task_file);
  if (!watcher_.files().contains(path)) watcher_.addPath(path);
  try {
    // Applied (the plan view's set_task clears an error shown before), or
    // deferred to the end of the running trial.
    const bool now = runner_.replace_task(planner::load_task_file(options_.task_file));
    if (!now) std::cout << "vap-station: task file changed: reloaded when the trial ends" << std::endl;
  } catch (const std::exception& e) {
    window_.plan()->set_error(QString::fromStdString(e.what()));
    std::cout << "vap-station: task file not reloaded, the previous version stays: " << e.what() << std::endl;
  }
  update_strip();
}

// A new task (or new statistics in it) took effect in the runner: new
// analysis, slider range and plan.
void StationController::on_task_replaced() {
  window_.plan()->set_task(runner_.task());
  window_.autonomy()->set_task(runner_.task(), window_.plan()->analysis());
  apply_plan();
}

void StationController::apply_plan() {
  const ui::PlanChoice choice = window_.plan()->choice();
  const planner::Analysis& analysis = window_.plan()->analysis();
  runner_.set_plan(ui::plan_for(runner_.task(), analysis, choice), ui::plan_info(analysis, choice));
  update_strip();
}

void StationController::start_trial() {
  runner_.start_trial();  // a refusal shows in the strip
  update_strip();
}

void StationController::on_trial_ended(bool success) {
  ++stats_.trials_ended;
  if (success) ++stats_.trials_succeeded;
  emit trial_ended(success);
  refresh_summary();
  if (options_.auto_trials > 0 && stats_.trials_ended >= options_.auto_trials) emit auto_trials_done();
}

// Headless runs: the next trial once the camera is up; with a reset service,
// the call runs on a worker (up to 5 s) and the trial starts on the new
// scene's frames.
void StationController::auto_trial_tick(const StationStatus& status) {
  // While no trial may start (a trial runs, the e-stop is engaged, recording
  // stopped) the scene is not reset either: a real robot's reset may move it.
  if (options_.auto_trials <= 0 || stats_.trials_ended >= options_.auto_trials || reset_running_ ||
      !runner_.start_refusal().empty()) {
    return;
  }
  if (waiting_for_new_scene_) {
    if (status.vision.processed < frames_at_reset_ + 10) return;
    waiting_for_new_scene_ = false;
    start_trial();
    return;
  }
  if (!status.link.link_up || !status.link.camera || status.vision.processed == 0) return;
  if (options_.reset_service.empty()) {
    start_trial();
    return;
  }
  reset_running_ = true;
  run_in_background([this, service = options_.reset_service] {
    const std::string error = core_.link().call_trigger(service, 5.0);
    QMetaObject::invokeMethod(
        this,
        [this, error] {
          reset_running_ = false;
          if (!error.empty()) {
            std::cout << "vap-station: cannot reset the scene: " << error << std::endl;
            options_.auto_trials = 0;
            emit auto_trials_done();
            return;
          }
          frames_at_reset_ = core_.status().vision.processed;  // the new scene's frames come after this
          waiting_for_new_scene_ = true;
        },
        Qt::QueuedConnection);
  });
}

void StationController::tick() {
  ++stats_.ui_ticks;
  const StationStatus status = core_.status();
  auto_trial_tick(status);
  runner_.tick(link_snapshot(status.link));
  // New frames update the HUD as they come; without them (camera lost) the
  // tick does, so that the "no camera" state shows.
  if (status.link.since_last_color_s < 0.0 || status.link.since_last_color_s > options_.no_camera_after_s) {
    update_hud(status);
  }
  update_strip();
  // Text changes relayout their widgets: the status panel at 5 Hz is enough.
  if (stats_.ui_ticks % static_cast<std::uint64_t>(std::max(1.0, options_.ui_rate_hz / 5.0)) != 0) return;
  update_health(status);
  if (recorder_) update_session_panel();
}

void StationController::update_health(const StationStatus& status) {
  ui::StationHealth h;
  h.link_up = status.link.link_up;
  h.link_text = QString::fromStdString(status.link.link_up ? "UP" : status.link.down_reason);
  h.camera_fps = status.link.camera_fps;
  h.image_age_s = status.link.image_age_s;
  h.dropped_frames = status.link.drops.total();
  h.vision_ms = status.vision.processing_ms;
  h.vision_latency_p99_ms = status.vision.latency_p99_ms;
  h.joystick_connected = status.control.joystick.connected;
  h.joystick_name = QString::fromStdString(status.control.joystick.device_name);
  const auto now = std::chrono::steady_clock::now();
  const teleop::TickStats ticks = core_.control().tick_stats();
  const double dt = std::chrono::duration<double>(now - loop_rate_since_).count();
  if (dt >= 1.0) {
    loop_rate_hz_ = static_cast<double>(ticks.ticks - loop_ticks_since_) / dt;
    loop_ticks_since_ = ticks.ticks;
    loop_rate_since_ = now;
  }
  h.loop_rate_hz = loop_rate_hz_;
  h.loop_late_p99_ms = ticks.p99_late_ms;
  h.zero_reasons = QString::fromStdString(teleop::zero_reason_names(status.control.last.zero_reasons));
  h.estop = status.control.estop;
  window_.status()->set_health(h);
  const TrialView v = runner_.view();
  ui::TrialClock clock;
  clock.trial = recorder_ ? recorder_->status().trial : runner_.executive().state().trial;
  clock.running = v.running;
  clock.elapsed_s = v.elapsed_s;
  window_.experimenter()->set_clock(clock);
}

void StationController::update_hud(const StationStatus& status) {
  ui::CameraHud* hud = window_.hud();
  const std::optional<DisplayFrame> frame = core_.latest_frame();
  const bool fresh =
      frame && status.link.since_last_color_s >= 0.0 && status.link.since_last_color_s <= options_.no_camera_after_s;
  if (!fresh) {
    hud->set_no_camera_reason(QString::fromStdString(status.link.link_up ? "no processed frame yet"
                                                                         : "link down: " + status.link.down_reason));
    hud->clear_frame();
  } else if (frame->processed != last_frame_shown_) {
    last_frame_shown_ = frame->processed;
    hud->set_frame(ui::to_qimage(frame->color));
    ++stats_.frames_shown;
  }
  ui::HudState h;
  const teleop::ControlStatus& c = status.control;
  h.autonomous = c.autonomous;
  const std::optional<behaviors::PickRunnerStatus> pick = runner_.pick_status();
  if (c.autonomous && pick && pick->running) {
    h.mode_text = QString("AUTO: %1").arg(behaviors::to_string(pick->phase)).toUpper();
  } else {
    h.mode_text = QString(teleop::mode_name(c.mode)).toUpper().replace('_', ' ');
  }
  if (frame) {
    const vision::VisionResult& r = frame->result;
    h.centre_m = r.distances.center_m;
    h.left_m = r.distances.left_m;
    h.right_m = r.distances.right_m;
    for (const vision::DetectedObject& o : r.objects) h.objects.push_back(ui::to_hud_object(o));
    if (const vision::DetectedObject* t = behaviors::shown_target(r, pick)) {
      h.target = ui::to_hud_object(*t);
      if (status.link.camera) {
        if (const auto fingers = behaviors::finger_marks_px(*t, r, *status.link.camera, runner_.finger_offset_m()))
          h.target->finger_px = {
              {QPointF((*fingers)[0].x, (*fingers)[0].y), QPointF((*fingers)[1].x, (*fingers)[1].y)}};
      }
    }
  }
  const teleop::Twist& v = c.last.arm;
  h.speed_mps = std::sqrt(v.vx * v.vx + v.vy * v.vy + v.vz * v.vz);
  h.roll_rad = status.link.robot.roll;
  h.yaw_selection_rad = c.yaw_proposal_rad;
  h.fps = status.link.camera_fps;
  h.image_age_s = status.link.image_age_s;
  h.link_up = status.link.link_up;
  if (status.link.image_age_s >= 0.0) h.link_text = QString("%1 ms").arg(status.link.image_age_s * 1000.0, 0, 'f', 0);
  h.joystick_connected = c.joystick.connected;
  h.joystick_text = QString::fromStdString(c.joystick.device_name);
  h.estop = c.estop;
  h.motion_note = QString::fromStdString(teleop::zero_reason_text(c.last.zero_reasons));
  h.prompt = QString::fromStdString(runner_.view().hud_prompt);
  hud->set_state(h);
}

void StationController::update_strip() {
  const TrialView v = runner_.view();
  const planner::Task& task = runner_.task();
  const planner::ExecutiveState& s = runner_.executive().state();
  ui::TrialProgress p;
  p.trial = s.trial;
  p.running = v.running;
  if (s.outcome) p.outcome = planner::to_string(*s.outcome);
  for (const TrialChip& c : v.chips) {
    ui::ModuleChip chip;
    chip.subtask = QString::fromStdString(task.subtasks[static_cast<std::size_t>(c.subtask)].name);
    chip.autonomous = c.autonomous;
    if (!c.ended) {
      chip.state = ui::ModuleChip::State::kRunning;
    } else if (c.outcome == planner::ModuleOutcome::Success) {
      chip.state = ui::ModuleChip::State::kDone;
    } else {
      chip.state = c.outcome == planner::ModuleOutcome::SoftError ? ui::ModuleChip::State::kSoftError
                                                                  : ui::ModuleChip::State::kHardFault;
    }
    p.chips.push_back(chip);
  }
  p.prompt = QString::fromStdString(v.strip_prompt);
  p.can_report = v.can_report;
  p.paused = v.paused;
  p.pause_reason = QString::fromStdString(v.pause_reason);
  for (const std::string& b : v.branches) p.branches << QString::fromStdString(b);
  p.branch = v.branch;
  if (!same_progress(p, window_.strip()->progress())) window_.strip()->set_progress(p);
  // Closing the session mid-trial asks the experimenter first.
  window_.experimenter()->set_trial_running(v.running);
}

}  // namespace vap::app
