#include "station/station_controller.hpp"

#include <QComboBox>
#include <QFile>
#include <QPointF>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <utility>

#include "planner/task_loader.hpp"
#include "teleop/safety.hpp"
#include "ui/autonomy_panel.hpp"
#include "ui/camera_hud.hpp"
#include "ui/experimenter_panel.hpp"
#include "ui/image_convert.hpp"
#include "ui/main_window.hpp"
#include "ui/status_panel.hpp"
#include "ui/task_strip.hpp"

namespace vap::app {
namespace {

using planner::Mode;
using planner::ModuleOutcome;

std::string describe(const planner::ExecutiveEvent& event) {
  std::string out = planner::event_name(event);
  if (const auto* e = std::get_if<planner::TrialStartEvent>(&event)) {
    out += " trial=" + std::to_string(e->trial) + " level=" + std::to_string(e->level) + " planner=" + e->planner;
  } else if (const auto* m = std::get_if<planner::ModuleStartEvent>(&event)) {
    out += " trial=" + std::to_string(m->trial) + " node=" + m->node + " subtask=" + m->subtask +
           " mode=" + planner::to_string(m->mode);
  } else if (const auto* me = std::get_if<planner::ModuleEndEvent>(&event)) {
    out += " trial=" + std::to_string(me->trial) + " node=" + me->node + " subtask=" + me->subtask +
           " mode=" + planner::to_string(me->mode) + " outcome=" + planner::to_string(me->outcome);
  } else if (const auto* t = std::get_if<planner::TrialEndEvent>(&event)) {
    out += " trial=" + std::to_string(t->trial) + " outcome=" + planner::to_string(t->outcome);
    if (!t->reason.empty()) out += " reason=\"" + t->reason + "\"";
  } else if (const auto* l = std::get_if<planner::LevelChangedEvent>(&event)) {
    out += " level=" + std::to_string(l->level) + " planner=" + l->planner;
  }
  return out;
}

}  // namespace

StationController::StationController(StationCore& core, ui::MainWindow& window, planner::Task task,
                                     StationOptions options)
    : core_(core), window_(window), task_(std::move(task)), options_(std::move(options)), executive_(task_) {
  validate_behavior_overrides(task_, options_.behavior_overrides);
  window_.plan()->set_task(task_);
  window_.autonomy()->set_task(task_, window_.plan()->analysis());
  window_.autonomy()->set_level(options_.initial_level);
  window_.plan()->set_operator_level(options_.initial_level);
  window_.plan()->set_choice(options_.initial_choice);
  apply_plan();

  connect(window_.autonomy(), &ui::AutonomyPanel::level_changed, this, [this](int level) {
    window_.plan()->set_operator_level(level);
    apply_plan();
  });
  connect(window_.plan(), &ui::PlanView::choice_changed, this, [this](const ui::PlanChoice&) { apply_plan(); });
  // Engaging is recorded from the loop's kEstopEngaged event (the joystick's
  // button and this path alike); a reset has no event, so it is recorded here.
  connect(&window_, &ui::MainWindow::estop_requested, this, [this] { core_.control().engage_estop(); });
  connect(&window_, &ui::MainWindow::estop_reset_requested, this, [this] {
    const bool was = core_.control().status().estop;
    if (core_.control().reset_estop() && was && recorder_) recorder_->estop(false);
  });
  connect(&window_, &ui::MainWindow::next_branch_requested, this, [this] { next_branch(); });
  connect(window_.hud(), &ui::CameraHud::target_requested, this, [this](QPointF px, int) {
    core_.request_target(cv::Point(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))));
    const cv::Point2d target(px.x(), px.y());
    if (runner_) {
      runner_->set_target(target);
    } else {
      pending_target_ = target;
    }
  });
  ui::TaskStrip* strip = window_.strip();
  connect(strip, &ui::TaskStrip::start_requested, this, [this] { start_trial(); });
  connect(strip, &ui::TaskStrip::success_requested, this, [this] { report(ModuleOutcome::Success); });
  connect(strip, &ui::TaskStrip::soft_error_requested, this, [this] { report(ModuleOutcome::SoftError); });
  connect(strip, &ui::TaskStrip::hard_fault_requested, this,
          [this] { report(ModuleOutcome::HardFault, "marked by the operator"); });
  connect(strip, &ui::TaskStrip::abort_requested, this, [this] {
    const planner::Phase phase = executive_.state().phase;
    if (phase != planner::Phase::Running && phase != planner::Phase::Branch) return;
    executive_.abort_trial();
    if (runner_) runner_->cancel();
    if (!chips_.empty() && !chips_.back().ended) {
      chips_.back().ended = true;
      chips_.back().outcome = ModuleOutcome::HardFault;
    }
    on_module_started();
  });
  connect(strip, &ui::TaskStrip::branch_requested, this, [this](int index) {
    const std::vector<int> groups = executive_.enabled_groups();
    if (index >= 0 && index < static_cast<int>(groups.size()))
      executive_.choose_group(groups[static_cast<std::size_t>(index)]);
    update_strip();
  });

  ui::ExperimenterPanel* ex = window_.experimenter();
  connect(ex, &ui::ExperimenterPanel::open_session_requested, this, [this](const ui::SessionForm& f) {
    open_session(f.folder.toStdString(), f.subject.toStdString(), f.condition.toStdString());
  });
  connect(ex, &ui::ExperimenterPanel::close_session_requested, this, [this] { close_session(); });
  connect(ex, &ui::ExperimenterPanel::note_requested, this, [this](const QString& text) {
    if (recorder_ && !recorder_->note(text.toStdString())) session_message_ = "note not recorded";
    update_session_panel();
  });
  connect(ex, &ui::ExperimenterPanel::start_trial_requested, this, [this] { start_trial(); });
  connect(ex, &ui::ExperimenterPanel::stop_trial_requested, this, [this] {
    const planner::Phase phase = executive_.state().phase;
    if (phase != planner::Phase::Running && phase != planner::Phase::Branch) return;
    executive_.stop_trial("stopped by the experimenter");
    if (runner_) runner_->cancel();
    on_module_started();
  });
  connect(ex, &ui::ExperimenterPanel::abort_trial_requested, strip, &ui::TaskStrip::abort_requested);
  connect(ex, &ui::ExperimenterPanel::soft_error_requested, this, [this] { report(ModuleOutcome::SoftError); });
  connect(ex, &ui::ExperimenterPanel::hard_fault_requested, this,
          [this] { report(ModuleOutcome::HardFault, "marked by the experimenter"); });
  connect(window_.plan(), &ui::PlanView::load_estimates_requested, this, [this] { load_session_estimates(); });
  connect(window_.plan(), &ui::PlanView::save_task_requested, this, [this] { save_task_with_estimates(); });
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
    {
      std::lock_guard<std::mutex> lock(runner_mutex_);
      if (frame_runner_ != nullptr) frame_runner_->on_frame(f.result, f.depth, f.stamp, f.taken);
    }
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
  core_.set_vision_listener(nullptr);  // returns once no call runs: nothing uses the runner after this
  set_runner(nullptr);
  wait_for_summary();
  if (bag_) bag_->stop();
  if (recorder_) recorder_->close();
}

namespace {

// The task file's text: a file or a Qt resource (":/..."); empty when unreadable.
std::string read_task_text(const std::string& path) {
  QFile f(QString::fromStdString(path));
  if (!f.open(QIODevice::ReadOnly)) return {};
  return f.readAll().toStdString();
}

}  // namespace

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
  info.task_name = task_.name;
  info.task_path = options_.task_file;
  const std::string text = read_task_text(options_.task_file);
  if (!text.empty()) info.task_sha256 = session::sha256_hex(text);
  info.station_version = options_.station_version;
  info.topics_recorded = options_.record_topics;
  auto recorder = std::make_unique<session::Recorder>();
  if (!recorder->open(dir, info)) {
    session_message_ = "cannot record to " + dir + ": " + recorder->status().error;
    update_session_panel();
    return false;
  }
  const session::ResumeReport resume = recorder->resume_report();
  session_message_ = resume.resumed ? resume.summary() : "new session";
  recorder_ = std::move(recorder);
  session_dir_ = dir;
  if (!options_.record_topics.empty()) {
    bag_ = std::make_unique<BagRecorder>();
    if (!bag_->start(options_.record_topics, dir, options_.bag_options)) {
      session_message_ += "; rosbag not recording: " + bag_->status().reason;
    }
  }
  // The live plan, so the session says what level runs from the start.
  const planner::PlanInfo& pi = executive_.plan_info();
  recorder_->level_changed(pi.level, pi.planner);
  refresh_summary();
  update_session_panel();
  return true;
}

void StationController::close_session() {
  if (!recorder_) return;
  wait_for_summary();
  if (bag_) bag_->stop();
  bag_.reset();
  recorder_->close();
  recorder_.reset();
  session_message_ = "session " + session_dir_ + " closed";
  session_dir_.clear();
  update_session_panel();
}

void StationController::wait_for_summary() {
  if (summary_thread_.joinable()) summary_thread_.join();
}

// The session's estimates are computed from its files on a worker thread
// (reading them is I/O; the GUI never waits for it) and shown when ready.
void StationController::refresh_summary() {
  if (!recorder_) return;
  wait_for_summary();
  summary_thread_ = std::thread([this, dir = session_dir_, task = task_] {
    planner::SessionData data = planner::read_sessions({dir});
    planner::StatsReport report = planner::compute_stats(data, {}, &task);
    QMetaObject::invokeMethod(
        this, [this, report = std::move(report), data = std::move(data)] { show_summary(report, data); },
        Qt::QueuedConnection);
  });
}

void StationController::show_summary(const planner::StatsReport& report, const planner::SessionData& data) {
  last_report_ = report;
  int successes = 0;
  double duration = 0.0;
  int counted = 0;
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

void StationController::update_session_panel() {
  ui::SessionSummary s = summary_;
  s.recording = recorder_ != nullptr;
  if (recorder_) {
    const session::RecorderStatus st = recorder_->status();
    s.failed = st.failed;
    std::string text = st.failed ? "recording stopped: " + st.error
                                 : "recording to " + session_dir_ + " (" + std::to_string(st.lines_written) +
                                       " lines; " + session_message_ + ")";
    if (bag_) {
      // A full disk or a write error stops the bag, not the station.
      const BagRecorderStatus b = bag_->status();
      text += "; rosbag " + std::string(bag_recorder_state_name(b.state)) + ": " + std::to_string(b.messages) +
              " messages, " + std::to_string(b.bytes / 1024) + " KiB in " + std::to_string(b.files.size()) + " file(s)";
      if (b.dropped > 0) text += ", " + std::to_string(b.dropped) + " dropped";
      if (!b.reason.empty()) text += " (" + b.reason + ")";
      s.failed = s.failed || b.failed;
    }
    s.status = QString::fromStdString(text);
  } else {
    s.failed = false;
    s.status = QString::fromStdString(session_message_);
    s.estimates.clear();
    s.trials = 0;
  }
  window_.experimenter()->set_summary(s);
  window_.plan()->set_estimates_available(recorder_ && !summary_.estimates.empty(), estimated_task_text_.has_value());
}

bool StationController::load_session_estimates() {
  if (!recorder_ || !last_report_ || last_report_->all.modules.empty()) {
    session_message_ = "no session estimates yet";
    update_session_panel();
    return false;
  }
  const std::string text = read_task_text(options_.task_file);
  try {
    const planner::IntoResult into = planner::write_estimates_into(
        text, task_, last_report_->all.modules, "estimates of session " + session_dir_ + " (not saved)");
    planner::Task updated = planner::parse_task(into.text, options_.task_file + " + session estimates");
    estimated_task_text_ = into.text;
    set_task(std::move(updated));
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
  QFile f(QString::fromStdString(path));
  const QByteArray bytes = QByteArray::fromStdString(*estimated_task_text_);
  if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate) || f.write(bytes) != bytes.size() || !f.flush()) {
    session_message_ = "cannot write " + path;
    update_session_panel();
    return {};
  }
  f.close();
  estimated_task_text_.reset();
  session_message_ = "saved " + path + " (vap-station --task " + path + ")";
  update_session_panel();
  return path;
}

void StationController::set_runner(std::unique_ptr<behaviors::PickRunner> runner) {
  std::lock_guard<std::mutex> lock(runner_mutex_);
  runner_ = std::move(runner);
  frame_runner_ = runner_.get();
}

std::string StationController::behavior_of(int subtask) const {
  const planner::Subtask& s = task_.subtasks[static_cast<std::size_t>(subtask)];
  const auto it = options_.behavior_overrides.find(s.id);
  return it != options_.behavior_overrides.end() ? it->second : s.behavior;
}

void StationController::reload_task_file() {
  const QString path = QString::fromStdString(options_.task_file);
  if (!watcher_.files().contains(path)) watcher_.addPath(path);
  const planner::Phase phase = executive_.state().phase;
  if (phase == planner::Phase::Running || phase == planner::Phase::Branch) {
    reload_pending_ = true;  // applied when the trial ends
    return;
  }
  reload_pending_ = false;
  try {
    set_task(planner::load_task_file(options_.task_file));
    last_failure_ = "task file reloaded";
  } catch (const std::exception& e) {
    window_.plan()->set_error(QString::fromStdString(e.what()));
    last_failure_ = std::string("task file not reloaded, the previous version stays: ") + e.what();
  }
  update_strip();
}

// A new task (or new statistics in it): new analysis, slider range and
// executive (its trial count starts again at 1).
void StationController::set_task(planner::Task task) {
  task_ = std::move(task);
  executive_ = planner::Executive(task_);
  window_.plan()->set_task(task_);
  window_.autonomy()->set_task(task_, window_.plan()->analysis());
  apply_plan();
}

void StationController::apply_plan() {
  const ui::PlanChoice choice = window_.plan()->choice();
  const planner::Analysis& analysis = window_.plan()->analysis();
  executive_.set_plan(ui::plan_for(task_, analysis, choice), ui::plan_info(analysis, choice));
  drain_executive_events();
  update_strip();
}

void StationController::start_trial() {
  if (executive_.state().phase == planner::Phase::Running || executive_.state().phase == planner::Phase::Branch) return;
  set_runner(nullptr);
  pending_target_.reset();
  chips_.clear();
  last_failure_.clear();
  ensure_runner();
  const planner::TrialStart t = executive_.start_trial();
  trial_started_ = std::chrono::steady_clock::now();
  if (!t.feasible) last_failure_ = "warning: this plan cannot reach the goal with certainty (infeasible)";
  last_trial_ = t.trial;
  on_module_started();
}

void StationController::on_module_started() {
  drain_executive_events();
  const planner::ExecutiveState& s = executive_.state();
  if (s.phase != planner::Phase::Running) {
    binding_.reset();
    core_.control().set_autonomous(std::nullopt);
    if (s.phase == planner::Phase::Ended) {
      ++stats_.trials_ended;
      const bool ok = s.outcome == planner::TrialOutcome::Success;
      if (ok) ++stats_.trials_succeeded;
      if (!s.reason.empty()) last_failure_ = s.reason;
      emit trial_ended(ok);
      refresh_summary();
      if (reload_pending_) reload_task_file();
      if (options_.auto_trials > 0 && stats_.trials_ended >= options_.auto_trials) emit auto_trials_done();
    }
    update_strip();
    return;
  }
  last_module_runs_ = s.module_runs;
  binding_ = binding_for(behavior_of(s.subtask));
  module_autonomous_ = s.mode == Mode::Autonomous;
  goal_started_ = false;
  faults_at_module_start_ = core_.link().status().robot.faults;
  chips_.push_back(Chip{s.subtask, module_autonomous_, ModuleOutcome::Success, false});
  if (module_autonomous_) {
    core_.control().set_allowed_modes({teleop::ControlMode::kHold});
  } else {
    core_.control().set_autonomous(std::nullopt);
    core_.control().set_allowed_modes(binding_->manual_modes);
  }
  finish_module_setup();
  update_strip();
}

// The runner lives for a trial (the target persists across its goals) and
// needs the camera's intrinsics: it is made once the camera info has arrived.
// Until then an autonomous goal waits (the HUD says so) and a click on the
// HUD is kept for it.
bool StationController::ensure_runner() {
  if (runner_) return true;
  const LinkStatus link = core_.link().status();
  if (!link.camera) return false;
  behaviors::PickBehaviorConfig pc = options_.pick;
  pc.intrinsics = *link.camera;
  auto runner = std::make_unique<behaviors::PickRunner>(pc, core_.control(), std::nullopt);
  if (pending_target_) runner->set_target(*pending_target_);
  pending_target_.reset();
  set_runner(std::move(runner));
  return true;
}

void StationController::finish_module_setup() {
  if (!binding_ || !module_autonomous_ || goal_started_ || !binding_->goal) return;
  if (!ensure_runner()) return;
  runner_->start(*binding_->goal);
  goal_started_ = true;
}

void StationController::report(ModuleOutcome outcome, const std::string& why) {
  const planner::Phase phase = executive_.state().phase;
  if (phase == planner::Phase::Running) {
    if (runner_) runner_->cancel();
    if (!chips_.empty()) {
      chips_.back().outcome = outcome;
      chips_.back().ended = true;
    }
    try {
      switch (outcome) {
        case ModuleOutcome::Success:
          executive_.success();
          break;
        case ModuleOutcome::SoftError:
          executive_.soft_error();
          break;
        case ModuleOutcome::HardFault:
          executive_.hard_fault();
          break;
      }
    } catch (const std::invalid_argument& e) {
      // A group with several success targets: the station cannot tell which
      // one happened (no such group in the bundled tasks).
      last_failure_ = e.what();
      if (!chips_.empty()) chips_.back().ended = false;
      update_strip();
      return;
    }
    if (!why.empty()) last_failure_ = why;
    on_module_started();
  }
}

void StationController::next_branch() {
  const planner::Phase phase = executive_.state().phase;
  if (phase != planner::Phase::Running && phase != planner::Phase::Branch) return;
  const std::vector<int> groups = executive_.enabled_groups();
  if (groups.size() < 2) return;
  std::size_t i = 0;
  while (i < groups.size() && groups[i] != executive_.state().group) ++i;
  executive_.choose_group(groups[(i + 1) % groups.size()]);
  update_strip();
}

void StationController::drain_executive_events() {
  for (const planner::ExecutiveEvent& e : executive_.take_events()) {
    std::cout << "event " << describe(e) << std::endl;
    if (recorder_) recorder_->record(e);  // a trial_end's reason goes in as a note before it
  }
}

void StationController::tick() {
  ++stats_.ui_ticks;
  const StationStatus status = core_.status();
  const planner::ExecutiveState& s = executive_.state();

  if (options_.auto_trials > 0 && stats_.trials_ended < options_.auto_trials && !waiting_for_new_scene_ &&
      s.phase != planner::Phase::Running && s.phase != planner::Phase::Branch && status.link.link_up &&
      status.link.camera && status.vision.processed > 0) {
    if (!options_.reset_service.empty()) {
      const std::string error = core_.link().call_trigger(options_.reset_service, 5.0);
      if (!error.empty()) {
        last_failure_ = "cannot reset the scene: " + error;
        std::cout << "vap-station: " << last_failure_ << std::endl;
        options_.auto_trials = 0;
        emit auto_trials_done();
        return;
      }
      // The new scene's first frames are processed before the trial starts.
      frames_at_reset_ = status.vision.processed;
      waiting_for_new_scene_ = true;
      return;
    }
    start_trial();
  }
  if (waiting_for_new_scene_ && status.vision.processed >= frames_at_reset_ + 10) {
    waiting_for_new_scene_ = false;
    start_trial();
  }
  for (const teleop::ControlEvent& e : core_.control().take_events()) {
    if (e.kind == teleop::ControlEvent::Kind::kEstopEngaged && recorder_) recorder_->estop(true);
    if (e.kind == teleop::ControlEvent::Kind::kConfirm && executive_.state().phase == planner::Phase::Running &&
        !module_autonomous_) {
      report(ModuleOutcome::Success);
    }
  }
  if (executive_.state().phase == planner::Phase::Running) {
    finish_module_setup();
    if (module_autonomous_ && goal_started_ && runner_) {
      const behaviors::PickRunnerStatus rs = runner_->status();
      if (rs.phase == behaviors::PickPhase::kDone) {
        report(ModuleOutcome::Success);
      } else if (rs.phase == behaviors::PickPhase::kFailed) {
        report(ModuleOutcome::HardFault, "robot: " + rs.failure);
      }
    }
  }
  if (executive_.state().phase == planner::Phase::Running && status.link.robot.faults > faults_at_module_start_) {
    report(ModuleOutcome::HardFault, "robot fault: " + status.link.robot.last_fault);
  }

  // New frames update the HUD as they come; without them (camera lost) the
  // tick does, so that the "no camera" state shows.
  if (status.link.since_last_color_s < 0.0 || status.link.since_last_color_s > options_.no_camera_after_s) {
    update_hud(status);
  }
  // Text changes relayout their widgets: the status panel at 5 Hz is enough.
  if (stats_.ui_ticks % static_cast<std::uint64_t>(std::max(1.0, options_.ui_rate_hz / 5.0)) != 0) return;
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
  ui::TrialClock clock;
  clock.trial = recorder_ ? recorder_->status().trial : executive_.state().trial;
  clock.running =
      executive_.state().phase == planner::Phase::Running || executive_.state().phase == planner::Phase::Branch;
  if (trial_started_ && clock.running) {
    clock.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - *trial_started_).count();
    trial_elapsed_s_ = clock.elapsed_s;
  } else {
    clock.elapsed_s = trial_elapsed_s_;
  }
  window_.experimenter()->set_clock(clock);
  if (recorder_) update_session_panel();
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
  if (c.autonomous && runner_) {
    h.mode_text = QString("AUTO: %1").arg(behaviors::to_string(runner_->status().phase)).toUpper();
  } else {
    h.mode_text = QString(teleop::mode_name(c.mode)).toUpper().replace('_', ' ');
  }
  if (frame) {
    const vision::VisionResult& r = frame->result;
    h.centre_m = r.distances.center_m;
    h.left_m = r.distances.left_m;
    h.right_m = r.distances.right_m;
    for (const vision::DetectedObject& o : r.objects) h.objects.push_back(ui::to_hud_object(o));
    if (r.target && !r.target->track.lost) {
      for (const vision::DetectedObject& o : r.objects) {
        if (o.id == r.target->object_id) h.target = ui::to_hud_object(o);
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
  if (binding_) {
    h.prompt = QString::fromStdString(module_autonomous_ ? binding_->autonomous_prompt : binding_->manual_prompt);
    if (module_autonomous_ && binding_->goal && !goal_started_) h.prompt = "Robot: waiting for the camera info";
  }
  hud->set_state(h);
}

void StationController::update_strip() {
  ui::TrialProgress p;
  const planner::ExecutiveState& s = executive_.state();
  p.trial = s.trial;
  p.running = s.phase == planner::Phase::Running || s.phase == planner::Phase::Branch;
  if (s.outcome) p.outcome = planner::to_string(*s.outcome);
  for (const Chip& c : chips_) {
    ui::ModuleChip chip;
    chip.subtask = QString::fromStdString(task_.subtasks[static_cast<std::size_t>(c.subtask)].name);
    chip.autonomous = c.autonomous;
    if (!c.ended) {
      chip.state = ui::ModuleChip::State::kRunning;
    } else if (c.outcome == ModuleOutcome::Success) {
      chip.state = ui::ModuleChip::State::kDone;
    } else {
      chip.state =
          c.outcome == ModuleOutcome::SoftError ? ui::ModuleChip::State::kSoftError : ui::ModuleChip::State::kHardFault;
    }
    p.chips.push_back(chip);
  }
  if (s.phase == planner::Phase::Running && binding_) {
    const std::string& name = task_.subtasks[static_cast<std::size_t>(s.subtask)].name;
    p.prompt = QString::fromStdString(name + (module_autonomous_ ? " [robot]: " : " [operator]: ") +
                                      (module_autonomous_ ? binding_->autonomous_prompt : binding_->manual_prompt));
    p.can_report = true;
  } else if (s.phase == planner::Phase::Ended) {
    p.prompt = QString::fromStdString("Trial " + std::to_string(s.trial) + " ended: " + planner::to_string(*s.outcome) +
                                      ". Enter starts the next.");
  } else {
    p.prompt = "Press Enter to start a trial";
  }
  if (!last_failure_.empty()) p.prompt += QString::fromStdString("  (" + last_failure_ + ")");
  if (p.running) {
    const std::vector<int> groups = executive_.enabled_groups();
    const planner::Node& node = task_.nodes[static_cast<std::size_t>(s.node)];
    for (std::size_t i = 0; i < groups.size(); ++i) {
      const planner::Group& g = node.groups[static_cast<std::size_t>(groups[i])];
      std::string label = "then";
      for (const planner::Edge& e : g.edges) label += " " + task_.nodes[static_cast<std::size_t>(e.to)].id;
      if (groups[i] == executive_.policy_group()) label += " (plan)";
      p.branches << QString::fromStdString(label);
      if (groups[i] == s.group) p.branch = static_cast<int>(i);
    }
  }
  window_.strip()->set_progress(p);
}

}  // namespace vap::app
