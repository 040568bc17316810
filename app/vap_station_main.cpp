// vap-station: the operator station (issue 6). Builds the headless core, the
// main window and the controller between them, and runs Qt's event loop.

#include <QApplication>
#include <QFile>
#include <QTimer>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "link/station_core.hpp"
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
robot (or vap-sim-robot) at ROS_MASTER_URI. Keys: Space e-stop, Ctrl+R reset
it, Enter start a trial, S success, E soft error, F hard fault, Esc abort,
B next branch, +/- autonomy level, 1/2/3 plan source (see the window).

Options:
  --task FILE             task file (format vap-task/1, see vap-plan); default:
                          the built-in bin-picking-uncluttered-trial2.yaml.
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
                          (session.json + events.jsonl, shared/docs/
                          sessions.md; an existing session is resumed, a
                          cut last line repaired); needs --subject. The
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

vap::planner::Task load_task(const std::string& path) {
  if (path.rfind(":/", 0) != 0) return vap::planner::load_task_file(path);
  QFile f(QString::fromStdString(path));
  if (!f.open(QIODevice::ReadOnly)) throw std::runtime_error("built-in task " + path + " missing");
  return vap::planner::parse_task(f.readAll().toStdString(), path.substr(2));
}

}  // namespace

int main(int argc, char** argv) {
  std::string task_file = kDefaultTask, config_file, mapping_file, screenshot_file, plan_text = "vap+";
  double screenshot_after_s = -1.0, camera_offset_m = 0.20, duration_s = 0.0;
  int level = 0, trials = 0;
  vap::app::BehaviorOverrides behavior_overrides;
  std::string session_dir, subject, condition, reset_service;
  std::vector<std::string> record_topics;
  double bag_split_mb = 0.0;
  std::vector<std::string> ros_args = {argc > 0 ? argv[0] : "vap-station"};
  std::vector<std::string> qt_args = {argc > 0 ? argv[0] : "vap-station"};
  try {
    cli::Args args(argc, argv);
    std::string a;
    while (args.next(a)) {
      auto value = [&]() -> const std::string& { return args.value(a); };
      if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return kExitOk;
      } else if (a == "--task") {
        task_file = value();
      } else if (a == "--config") {
        config_file = value();
      } else if (a == "--mapping") {
        mapping_file = value();
      } else if (a == "--behavior") {
        const std::string& binding = value();
        const std::size_t eq = binding.find('=');
        if (eq == std::string::npos || eq == 0 || eq + 1 == binding.size()) {
          throw cli::UsageError{"--behavior: expected SUBTASK=NAME, got '" + binding + "'"};
        }
        behavior_overrides[binding.substr(0, eq)] = binding.substr(eq + 1);
      } else if (a == "--reset-service") {
        reset_service = value();
      } else if (a == "--session") {
        session_dir = value();
      } else if (a == "--record-topics") {
        std::stringstream list(value());
        std::string topic;
        while (std::getline(list, topic, ',')) {
          if (topic.empty()) throw cli::UsageError{"--record-topics: empty topic name"};
          record_topics.push_back(topic);
        }
        if (record_topics.empty()) throw cli::UsageError{"--record-topics: no topics given"};
      } else if (a == "--bag-split-mb") {
        bag_split_mb = cli::parse_number(a, value(), 1.0, 1e6);
      } else if (a == "--subject") {
        subject = value();
      } else if (a == "--condition") {
        condition = value();
      } else if (a == "--level") {
        level = cli::parse_int(a, value(), 0, 64);
      } else if (a == "--plan") {
        plan_text = value();
      } else if (a == "--camera-offset") {
        camera_offset_m = cli::parse_number(a, value(), 0.0, 2.0);
      } else if (a == "--trials") {
        trials = cli::parse_int(a, value(), 1, 1000000);
      } else if (a == "--duration") {
        duration_s = cli::parse_number(a, value(), 0.0, 1e9);
      } else if (a == "--screenshot-after") {
        screenshot_after_s = cli::parse_number(a, value(), 0.0, 3600.0);
        screenshot_file = value();
      } else if (a.find(":=") != std::string::npos) {
        ros_args.push_back(a);
      } else if (a.rfind("-", 0) == 0 && (a == "-platform" || a == "-style" || a == "-display")) {
        qt_args.push_back(a);
        qt_args.push_back(value());
      } else {
        throw cli::UsageError{"unknown argument '" + a + "'"};
      }
    }
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-station: error: " << e.message << "\n(try vap-station --help)\n";
    return kExitUsage;
  }

  vap::planner::Task task;
  try {
    task = load_task(task_file);
  } catch (const vap::planner::TaskError& e) {
    std::cerr << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "vap-station: error: " << e.what() << "\n";
    return kExitFailure;
  }

  vap::app::StationOptions options;
  options.initial_level = level;
  options.auto_trials = trials;
  options.task_file = task_file;
  options.behavior_overrides = behavior_overrides;
  options.session_dir = session_dir;
  options.reset_service = reset_service;
  options.record_topics = record_topics;
  options.bag_options.split_bytes = static_cast<std::uint64_t>(bag_split_mb * 1e6);
  options.subject = subject;
  options.condition = condition;
  options.pick.camera_offset_m = camera_offset_m;
  const int k = static_cast<int>(task.switchable().size());
  try {
    try {
      vap::app::validate_behavior_overrides(task, behavior_overrides);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError{e.what()};
    }
    if (!session_dir.empty() && subject.empty()) throw cli::UsageError{"--session needs --subject"};
    if (session_dir.empty() && (!record_topics.empty() || bag_split_mb > 0.0)) {
      throw cli::UsageError{"--record-topics and --bag-split-mb go with --session"};
    }
    if (session_dir.empty() && (!subject.empty() || !condition.empty())) {
      throw cli::UsageError{"--subject and --condition go with --session"};
    }
    if (level > k) throw cli::UsageError{"--level: the task has " + std::to_string(k) + " switchable subtasks"};
    if (plan_text == "vap") {
      options.initial_choice = {vap::ui::PlanSource::kVapOperatorLevel, level};
    } else if (plan_text == "vap+") {
      options.initial_choice = {vap::ui::PlanSource::kVapPlusOptimal, 0};
    } else if (plan_text.rfind("vap+:", 0) == 0) {
      options.initial_choice = {vap::ui::PlanSource::kVapPlusChosenLevel,
                                cli::parse_int("--plan", plan_text.substr(5), 0, k)};
    } else {
      throw cli::UsageError{"--plan: expected vap, vap+ or vap+:LEVEL, got '" + plan_text + "'"};
    }
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-station: error: " << e.message << "\n(try vap-station --help)\n";
    return kExitUsage;
  }

  // After every input check, so that errors need no display.
  std::vector<char*> qt_argv = cli::c_argv(qt_args);
  int qt_argc = static_cast<int>(qt_args.size());
  QApplication app(qt_argc, qt_argv.data());
  volatile sig_atomic_t& g_stop = cli::install_stop_signals();

  try {
    vap::app::StationCoreConfig config;
    if (!mapping_file.empty()) config.mapping = vap::teleop::load_mapping(mapping_file);
    vap::teleop::TeleopConfig teleop;
    if (!config_file.empty()) teleop = vap::teleop::load_teleop_config(config_file);
    config.loop = teleop.loop;
    options.pick.controller = teleop.arm;
    std::vector<char*> ros_argv = cli::c_argv(ros_args);
    vap::app::StationCore core(std::move(config), static_cast<int>(ros_args.size()), ros_argv.data());
    vap::ui::MainWindow window;
    vap::app::StationController controller(core, window, task, options);
    if (!session_dir.empty() && controller.recorder() == nullptr) {
      std::cerr << "vap-station: error: " << window.experimenter()->summary().status.toStdString() << "\n";
      return kExitFailure;
    }
    window.show();

    int exit_code = kExitOk;
    QTimer signal_poll;
    QObject::connect(&signal_poll, &QTimer::timeout, [&g_stop] {
      if (g_stop != 0) QApplication::quit();
    });
    signal_poll.start(100);
    QObject::connect(&controller, &vap::app::StationController::auto_trials_done, [&] {
      const vap::app::ControllerStats& s = controller.stats();
      std::cout << "vap-station: " << s.trials_succeeded << " of " << s.trials_ended << " trials succeeded"
                << std::endl;
      if (s.trials_ended < trials || s.trials_succeeded != s.trials_ended) exit_code = kExitTrialsFailed;
      QApplication::quit();
    });
    if (duration_s > 0.0) QTimer::singleShot(static_cast<int>(duration_s * 1000.0), [] { QApplication::quit(); });
    if (screenshot_after_s >= 0.0) {
      QTimer::singleShot(static_cast<int>(screenshot_after_s * 1000.0), [&] {
        const bool saved = window.grab().save(QString::fromStdString(screenshot_file));
        std::cout << "vap-station: screenshot " << (saved ? "saved to " : "NOT saved to ") << screenshot_file
                  << std::endl;
        if (!saved) exit_code = kExitFailure;
        QApplication::quit();
      });
    }
    const auto started = std::chrono::steady_clock::now();
    const int qt_code = QApplication::exec();
    const double ran_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const vap::app::ControllerStats& st = controller.stats();
    std::cout << "vap-station: ran " << ran_s << " s; the HUD showed " << st.frames_shown << " camera frames ("
              << (ran_s > 0.0 ? static_cast<double>(st.frames_shown) / ran_s : 0.0) << " per second), " << st.ui_ticks
              << " UI ticks; " << st.trials_ended << " trials ended, " << st.trials_succeeded << " succeeded"
              << std::endl;
    if (qt_code != 0) return kExitFailure;
    return exit_code;
  } catch (const std::exception& e) {
    std::cerr << "vap-station: error: " << e.what() << "\n";
    return kExitFailure;
  }
}
