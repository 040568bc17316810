// vap-station: the operator station. Builds the headless core, the main
// window and the controller between them, and runs Qt's event loop.
//
// Exits: the window closed, --duration or --trials over, SIGINT/SIGTERM (Qt
// quits from a poll of the signal flag) and an exception all leave
// run_station() through its scope, where the controller, the window and then
// the core are destroyed in that order: the core's control loop stops and
// sends zero arm and base twists before the link closes (docs/safety.md).
// SIGUSR1 engages the e-stop (EstopSource::kSignal) from a thread of its own.

#include <QApplication>
#include <QFile>
#include <QTimer>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "core/station_core.hpp"
#include "link/ros_link.hpp"
#include "planner/task_loader.hpp"
#include "station/station_controller.hpp"
#include "teleop/mapping.hpp"
#include "teleop/teleop_config.hpp"
#include "ui/experimenter_panel.hpp"
#include "ui/main_window.hpp"

namespace cli = vap::app::cli;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int kExitTrialsFailed = 3;
const char* const kDefaultTask = ":/tasks/bin-picking-uncluttered-trial2.yaml";

const char* const kUsage = R"(Usage: vap-station [OPTIONS] [Qt options] [ROS remappings name:=value ...]

The VAP operator station: the robot's camera with the HUD, the VAP autonomy
slider, the VAP+ plan, the trial strip and the status panel, driving the
robot (or vap-sim-robot) at ROS_MASTER_URI. Keys: Space e-stop (from any
widget), Ctrl+R reset it, R resume the robot after a stop, Enter start a
trial, S success, E soft error, F hard fault (after an e-stop: mark the
paused module failed), Esc abort, B next branch, +/- autonomy level, 1/2/3
plan source (see the window). Without a joystick the keyboard drives: I/K
up/down, J/L left/right, U/O twist, M mode, G gripper, T trigger, while the
window has focus (losing focus zeroes motion).

E-stops: Space, the joystick's e-stop button, `rostopic pub -1 station/estop
std_msgs/Bool true`, SIGUSR1 (kill -USR1 PID). After the reset nothing moves
until the stick is centred and, for a robot module, the operator chooses
Resume, Mark failed or Abort. Every exit sends zero motion first. See
docs/safety.md and docs/ros-interface.md in the repository.

Options:
  --task FILE             task file (format vap-task/1, docs/task-files.md);
                          default: the built-in
                          bin-picking-uncluttered-trial2.yaml.
                          The file is watched: when it changes (new
                          statistics, say) the plan is recomputed; during a
                          trial, at its end. A file that no longer loads is
                          reported in the plan view and the previous task kept
  --config FILE           control loop, safety limits and controller gains
                          (format vap-teleop/1); default: the built-in values,
                          which equal resources/teleop/teleop.yaml
  --mapping FILE          joystick mapping (format vap-joystick/1); default:
                          the built-in mapping (resources/teleop/joystick.yaml)
  --behavior SUBTASK=NAME bind a subtask to a behaviour over the task file's
                          `behavior:` key (repeatable); names: object_selection,
                          xy_positioning, yaw_rotation, height, grasp_lift
  --level K               initial VAP slider level, 0..K (default 0)
  --plan SOURCE           initial plan: vap (the slider's level), vap+
                          (VAP+ optimal level, the default), or vap+:L (VAP+
                          level L)
  --camera-offset METRES  camera height above the gripper's tool centre
                          point (default 0.20, as on vap-sim-robot)
  --session DIR           record to this session folder from the start
                          (session.json + events.jsonl, docs/sessions.md;
                          an existing session is resumed, a cut last line
                          repaired); needs --subject. The
                          Experiment tab opens, closes and annotates sessions
  --record-topics LIST    comma-separated ROS topics to record into the
                          session folder's record.bag while a session is
                          open (any type; e.g. /arm/cmd_vel,/arm/pose)
  --bag-split-mb MB       start a new bag file (record_1.bag, ...) after MB
                          megabytes (default: never)
  --subject ID            the subject of --session
  --condition TEXT        the condition of --session (free text)
  --trials N              headless runs: start a trial as soon as the robot's
                          camera is up, and the next when one ends, N times;
                          then exit (0 when every trial succeeded, else 3)
  --duration SECONDS      quit after SECONDS (0, the default: run until the
                          window is closed or SIGINT/SIGTERM)
  --reset-service NAME    with --trials: call this std_srvs/Trigger service
                          before each trial (vap-sim-robot's sim/reset: a new
                          scene); a failed call ends the run (exit 3)
  --screenshot-after SECONDS FILE.png
                          render the main window to FILE.png after SECONDS
                          and exit (0 when saved, 1 when not)
  -h, --help              show this help and exit

Exit codes: 0 normal exit (window closed, --duration over, SIGINT/SIGTERM, --trials all
succeeded, screenshot saved), 1 failure (unreadable task, config or mapping;
a --session folder that cannot be recorded to;
ROS or joystick start-up error; screenshot not saved), 2 invalid arguments or
an invalid task file (the message names FILE:LINE:COL), 3 (--trials) a trial
did not succeed.
)";

struct Args {
  std::string task_file = kDefaultTask, config_file, mapping_file, screenshot_file, plan_text = "vap+";
  double screenshot_after_s = -1.0, camera_offset_m = 0.20, duration_s = 0.0;
  int level = 0, trials = 0;
  vap::app::BehaviorOverrides behavior_overrides;
  std::string session_dir, subject, condition, reset_service;
  std::vector<std::string> record_topics;
  double bag_split_mb = 0.0;
  std::vector<std::string> ros_args, qt_args;
};

vap::planner::Task load_task(const std::string& path) {
  if (path.rfind(":/", 0) != 0) return vap::planner::load_task_file(path);
  QFile f(QString::fromStdString(path));
  if (!f.open(QIODevice::ReadOnly)) throw std::runtime_error("built-in task " + path + " missing");
  return vap::planner::parse_task(f.readAll().toStdString(), path.substr(2));
}

void parse_behavior(const std::string& binding, Args& a) {
  const std::size_t eq = binding.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == binding.size()) {
    throw cli::UsageError{"--behavior: expected SUBTASK=NAME, got '" + binding + "'"};
  }
  a.behavior_overrides[binding.substr(0, eq)] = binding.substr(eq + 1);
}

void parse_topics(const std::string& list_text, Args& a) {
  std::stringstream list(list_text);
  std::string topic;
  while (std::getline(list, topic, ',')) {
    if (topic.empty()) throw cli::UsageError{"--record-topics: empty topic name"};
    a.record_topics.push_back(topic);
  }
  if (a.record_topics.empty()) throw cli::UsageError{"--record-topics: no topics given"};
}

// One option with its value; false when `opt` is not one of these.
bool parse_valued(const std::string& opt, cli::Args& args, Args& a) {
  static const std::map<std::string, std::string Args::*> kText = {
      {"--task", &Args::task_file},       {"--config", &Args::config_file},
      {"--mapping", &Args::mapping_file}, {"--reset-service", &Args::reset_service},
      {"--session", &Args::session_dir},  {"--subject", &Args::subject},
      {"--condition", &Args::condition},  {"--plan", &Args::plan_text}};
  if (const auto it = kText.find(opt); it != kText.end()) {
    a.*(it->second) = args.value(opt);
    return true;
  }
  const auto value = [&]() -> const std::string& { return args.value(opt); };
  if (opt == "--behavior") {
    parse_behavior(value(), a);
  } else if (opt == "--record-topics") {
    parse_topics(value(), a);
  } else if (opt == "--bag-split-mb") {
    a.bag_split_mb = cli::parse_number(opt, value(), 1.0, 1e6);
  } else if (opt == "--level") {
    a.level = cli::parse_int(opt, value(), 0, 64);
  } else if (opt == "--camera-offset") {
    a.camera_offset_m = cli::parse_number(opt, value(), 0.0, 2.0);
  } else if (opt == "--trials") {
    a.trials = cli::parse_int(opt, value(), 1, 1000000);
  } else if (opt == "--duration") {
    a.duration_s = cli::parse_number(opt, value(), 0.0, 1e9);
  } else if (opt == "--screenshot-after") {
    a.screenshot_after_s = cli::parse_number(opt, value(), 0.0, 3600.0);
    a.screenshot_file = value();
  } else {
    return false;
  }
  return true;
}

// false: --help was shown. Throws cli::UsageError.
bool parse_args(int argc, char** argv, Args& a) {
  a.ros_args = {argc > 0 ? argv[0] : "vap-station"};
  a.qt_args = a.ros_args;
  cli::Args args(argc, argv);
  std::string opt;
  while (args.next(opt)) {
    if (opt == "-h" || opt == "--help") {
      std::cout << kUsage;
      return false;
    }
    if (parse_valued(opt, args, a)) continue;
    if (opt.find(":=") != std::string::npos) {
      a.ros_args.push_back(opt);
    } else if (opt == "-platform" || opt == "-style" || opt == "-display") {
      a.qt_args.push_back(opt);
      a.qt_args.push_back(args.value(opt));
    } else {
      throw cli::UsageError{"unknown argument '" + opt + "'"};
    }
  }
  return true;
}

vap::ui::PlanChoice plan_choice(const Args& a, int k) {
  if (a.plan_text == "vap") return {vap::ui::PlanSource::kVapOperatorLevel, a.level};
  if (a.plan_text == "vap+") return {vap::ui::PlanSource::kVapPlusOptimal, 0};
  if (a.plan_text.rfind("vap+:", 0) == 0) {
    return {vap::ui::PlanSource::kVapPlusChosenLevel, cli::parse_int("--plan", a.plan_text.substr(5), 0, k)};
  }
  throw cli::UsageError{"--plan: expected vap, vap+ or vap+:LEVEL, got '" + a.plan_text + "'"};
}

// The controller's options, checked against the task. Throws cli::UsageError.
vap::app::StationOptions make_options(const Args& a, const vap::planner::Task& task) {
  try {
    vap::app::validate_behavior_overrides(task, a.behavior_overrides);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError{e.what()};
  }
  if (!a.session_dir.empty() && a.subject.empty()) throw cli::UsageError{"--session needs --subject"};
  if (a.session_dir.empty() && (!a.record_topics.empty() || a.bag_split_mb > 0.0)) {
    throw cli::UsageError{"--record-topics and --bag-split-mb go with --session"};
  }
  if (a.session_dir.empty() && (!a.subject.empty() || !a.condition.empty())) {
    throw cli::UsageError{"--subject and --condition go with --session"};
  }
  const int k = static_cast<int>(task.switchable().size());
  if (a.level > k) throw cli::UsageError{"--level: the task has " + std::to_string(k) + " switchable subtasks"};
  vap::app::StationOptions options;
  options.initial_choice = plan_choice(a, k);
  options.initial_level = a.level;
  options.auto_trials = a.trials;
  options.task_file = a.task_file;
  options.behavior_overrides = a.behavior_overrides;
  options.session_dir = a.session_dir;
  options.reset_service = a.reset_service;
  options.record_topics = a.record_topics;
  options.bag_options.split_bytes = static_cast<std::uint64_t>(a.bag_split_mb * 1e6);
  options.subject = a.subject;
  options.condition = a.condition;
  options.pick.camera_offset_m = a.camera_offset_m;
  return options;
}

// The timers that end a run: signals, --duration, --screenshot-after, --trials.
void schedule_exits(const Args& a, vap::ui::MainWindow& window, vap::app::StationController& controller,
                    volatile sig_atomic_t& g_stop, QTimer& signal_poll, int& exit_code) {
  QObject::connect(&signal_poll, &QTimer::timeout, [&g_stop] {
    if (g_stop != 0) QApplication::quit();
  });
  signal_poll.start(100);
  QObject::connect(&controller, &vap::app::StationController::auto_trials_done, [&controller, &exit_code, &a] {
    const vap::app::ControllerStats& s = controller.stats();
    std::cout << "vap-station: " << s.trials_succeeded << " of " << s.trials_ended << " trials succeeded" << std::endl;
    if (s.trials_ended < a.trials || s.trials_succeeded != s.trials_ended) exit_code = kExitTrialsFailed;
    QApplication::quit();
  });
  if (a.duration_s > 0.0) QTimer::singleShot(static_cast<int>(a.duration_s * 1000.0), [] { QApplication::quit(); });
  if (a.screenshot_after_s >= 0.0) {
    QTimer::singleShot(static_cast<int>(a.screenshot_after_s * 1000.0), [&window, &exit_code, &a] {
      const bool saved = window.grab().save(QString::fromStdString(a.screenshot_file));
      std::cout << "vap-station: screenshot " << (saved ? "saved to " : "NOT saved to ") << a.screenshot_file
                << std::endl;
      if (!saved) exit_code = kExitFailure;
      QApplication::quit();
    });
  }
}

// Builds everything, runs the event loop; the exit code. Every way out of
// this function (return or exception) destroys the controller, the window and
// then the core, whose control loop sends the final zero motion.
int run_station(const Args& a, const vap::planner::Task& task, vap::app::StationOptions options,
                volatile sig_atomic_t& g_stop) {
  vap::app::StationCoreConfig config;
  config.keyboard_fallback = true;  // the window's keys drive when no joystick is connected
  if (!a.mapping_file.empty()) config.mapping = vap::teleop::load_mapping(a.mapping_file);
  vap::teleop::TeleopConfig teleop;
  if (!a.config_file.empty()) teleop = vap::teleop::load_teleop_config(a.config_file);
  config.loop = teleop.loop;
  options.pick.controller = teleop.arm;
  std::vector<std::string> ros_args = a.ros_args;  // ros::init may rewrite argv
  std::vector<char*> ros_argv = cli::c_argv(ros_args);
  vap::app::StationCore core(
      std::move(config),
      vap::app::ros_link_factory(vap::app::LinkConfig{}, static_cast<int>(ros_args.size()), ros_argv.data()));
  const cli::SignalThread estop_signal(SIGUSR1, [&core] {
    core.control().engage_estop(vap::teleop::EstopSource::kSignal);
    std::cout << "vap-station: SIGUSR1: e-stop engaged (reset it at the station)" << std::endl;
  });
  vap::ui::MainWindow window;
  vap::app::StationController controller(core, window, task, options);
  // Destroyed before the controller, whose destructor waits for its workers
  // (a reset call may take its whole timeout): the robot gets its final zero
  // first, on every way out of this function.
  struct StopLoopFirst {
    vap::teleop::ControlLoop& loop;
    ~StopLoopFirst() { loop.stop(); }
  } stop_loop_first{core.control()};
  if (!a.session_dir.empty()) {
    controller.recorder()->flush();  // at start-up, before any trial: the open's verdict
    const std::string error = controller.recorder()->status().open_error;
    if (!error.empty()) {
      std::cerr << "vap-station: error: cannot record to " << a.session_dir << ": " << error << "\n";
      return kExitFailure;
    }
  }
  window.show();
  int exit_code = kExitOk;
  QTimer signal_poll;
  schedule_exits(a, window, controller, g_stop, signal_poll, exit_code);
  const auto started = std::chrono::steady_clock::now();
  const int qt_code = QApplication::exec();
  const double ran_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  const vap::app::ControllerStats& st = controller.stats();
  std::cout << "vap-station: ran " << ran_s << " s; the HUD showed " << st.frames_shown << " camera frames ("
            << (ran_s > 0.0 ? static_cast<double>(st.frames_shown) / ran_s : 0.0) << " per second), " << st.ui_ticks
            << " UI ticks; " << st.trials_ended << " trials ended, " << st.trials_succeeded
            << " succeeded; stopping: zero motion goes out first" << std::endl;
  return qt_code != 0 ? kExitFailure : exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread starts, so that only the SignalThread takes it.
  cli::block_signal(SIGUSR1);
  Args a;
  try {
    if (!parse_args(argc, argv, a)) return kExitOk;
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-station: error: " << e.message << "\n(try vap-station --help)\n";
    return kExitUsage;
  }
  vap::planner::Task task;
  try {
    task = load_task(a.task_file);
  } catch (const vap::planner::TaskError& e) {
    std::cerr << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "vap-station: error: " << e.what() << "\n";
    return kExitFailure;
  }
  vap::app::StationOptions options;
  try {
    options = make_options(a, task);
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-station: error: " << e.message << "\n(try vap-station --help)\n";
    return kExitUsage;
  }
  // After every input check, so that errors need no display.
  std::vector<char*> qt_argv = cli::c_argv(a.qt_args);
  int qt_argc = static_cast<int>(a.qt_args.size());
  QApplication app(qt_argc, qt_argv.data());
  volatile sig_atomic_t& g_stop = cli::install_stop_signals();
  try {
    return run_station(a, task, std::move(options), g_stop);
  } catch (const std::exception& e) {
    // The core (if it was made) is gone by now: its final zero went out.
    std::cerr << "vap-station: error: " << e.what() << "\n";
    return kExitFailure;
  }
}
