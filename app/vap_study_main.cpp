// vap-study: runs a study protocol end to end (calibration, estimation,
// prediction, validation) and writes study.json, report.md and
// cost-curves.png beside the session folders (docs/studies.md).

#include <signal.h>

#include <QApplication>
#include <atomic>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "study/protocol.hpp"
#include "study/report.hpp"
#include "study/ros_trial_rig.hpp"
#include "study/study.hpp"

namespace cli = vap::app::cli;
namespace study = vap::study;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

const char* const kUsage = R"(Usage: vap-study PROTOCOL.yaml --out DIR [--fast] [OPTIONS]

Runs the study a protocol (format vap-study/1) describes: all-manual and
all-autonomous calibration trials by simulated subjects (and the protocol's
mixed plans, calibration.mixed, in the counted rounds), the module estimates
from their recorded sessions (as vap-stats --into), the VAP+ (or VAP) plan of
every autonomy level with its predicted cost and 95% interval, validation
trials at each level, the measured costs and the model's assumption checks.
DIR receives calibration/sNN and validation/sNN (session folders vap-stats
reads), estimated-task.yaml, study.json, report.md and cost-curves.png.

Two modes (study.json's "mode" and report.md say which ran):
  ROS mode (the default): the trials run through the real ROS stack. vap-study
    starts a private roscore on a free port of 127.0.0.1, /use_sim_time true,
    and vap-sim-robot (from vap-study's own folder) with the protocol's scene
    profile, and runs in its own process the station's headless core over the
    ROS link (vision worker, joystick service, the real control loop) with the
    trial runner, its behaviours and the session recorder. The simulated
    operator acts on what the station shows, its stick and buttons through an
    SDL virtual joystick opened by the station's joystick service, its clicks
    through the station's target selection. Each trial's scene is the same
    seeded scene as in --fast (sim/reset with ~next_scene_seed); after a hard
    fault the simulator's sim/home_arm makes the reset move (and, with the
    protocol's restart_scene: new, sim/reset lays out a new scene, as
    --fast does; docs/studies.md). Durations are in
    the simulator's time (/clock); the control loop and the trial runner tick
    in real time, as on the real station, so results are NOT bit-reproducible
    and a trial takes its simulated time divided by --real-time-factor in
    wall time. One subject's rig at a time: --jobs is ignored. Needs roscore
    (/usr/bin), no real joystick attached; logs go to a new
    /tmp/vap-study-ros-* folder, printed at the start.
  --fast: the same station code in lockstep in one process, without ROS, on
    a simulated clock: reproducible from the seeds, as fast as the CPU, with
    --jobs worker threads.

Options:
  --out DIR               output folder (created; must be new or empty)
  --fast                  the lockstep mode (see above)
  --real-time-factor X    ROS mode: simulated seconds per real second of
                          vap-sim-robot (default 1; in (0, 100]); the station
                          keeps its real-time rates, so above 1 it reacts
                          less often per simulated second
  --seed N                seed of the scenes and the trial noise (default:
                          the protocol's `seed`); the same seed gives the same
                          study (in the ROS mode the same scenes)
  --quick                 5 subjects, 3 calibration trials each per mode, 5
                          validation trials per level
  --subjects N            number of subjects (after --quick)
  --trials-per-mode N     calibration trials per subject and mode (after --quick)
  --trials-per-level N    validation trials per level (after --quick)
  --levels L,L,...        the validation levels to run (e.g. 0,5), replacing
                          the protocol's `validation.levels`
  --max-trial-s S         simulated seconds before a trial is stopped and
                          counted as a failure (replaces `max_trial_s`)
  --jobs N                --fast: worker threads over subjects (default 2);
                          the ROS mode runs one subject at a time
  -h, --help              show this help and exit

A progress line goes to stderr after every trial. SIGINT (Ctrl-C) or SIGTERM
aborts the running trials (recorded as aborted), keeps every finished trial
and writes the report of what ran (the ROS mode then stops the simulator and
roscore it started).

Exit codes: 0 the study ran; 1 it could not run (a trial rig, the ROS stack
or a file failed); 2 bad arguments, a wrong protocol or an output folder that
is not empty; 130 stopped by SIGINT, 143 stopped by SIGTERM (the report then
says what ran).
)";

struct Options {
  std::string protocol;
  study::StudyOptions study;
  double real_time_factor = 1.0;
};

// "0,3,5": the levels, each an integer (their range is checked against the task).
std::vector<int> parse_levels(const std::string& option, const std::string& text) {
  std::vector<int> levels;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) levels.push_back(cli::parse_int(option, item, 0, 1000));
  if (levels.empty() || text.back() == ',')
    throw cli::UsageError{option + ": expected levels like 0,3,5, got '" + text + "'"};
  return levels;
}

Options parse(int argc, char** argv) {
  cli::Args args(argc, argv);
  Options o;
  o.study.mode = study::StudyMode::kRos;
  bool fast = false, rtf = false;
  std::string a;
  while (args.next(a)) {
    if (a == "--out") {
      o.study.out_dir = args.value(a);
    } else if (a == "--fast") {
      o.study.mode = study::StudyMode::kFast;
      fast = true;
    } else if (a == "--real-time-factor") {
      o.real_time_factor = cli::parse_number(a, args.value(a), 0.01, 100.0);
      rtf = true;
    } else if (a == "--quick") {
      o.study.quick = true;
    } else if (a == "--seed") {
      o.study.seed = static_cast<std::uint64_t>(cli::parse_number(a, args.value(a), 0, 9007199254740992.0));
    } else if (a == "--subjects") {
      o.study.subjects = cli::parse_int(a, args.value(a), 1, 1000);
    } else if (a == "--trials-per-mode") {
      o.study.trials_per_mode = cli::parse_int(a, args.value(a), 1, 100);
    } else if (a == "--trials-per-level") {
      o.study.trials_per_level = cli::parse_int(a, args.value(a), 1, 1000);
    } else if (a == "--levels") {
      o.study.levels = parse_levels(a, args.value(a));
    } else if (a == "--max-trial-s") {
      o.study.max_trial_s = cli::parse_number(a, args.value(a), 1.0, 86400.0);
    } else if (a == "--jobs") {
      o.study.jobs = cli::parse_int(a, args.value(a), 1, 64);
    } else if (!a.empty() && a[0] == '-') {
      throw cli::UsageError{"unknown option " + a};
    } else if (o.protocol.empty()) {
      o.protocol = a;
    } else {
      throw cli::UsageError{"one protocol only, got '" + o.protocol + "' and '" + a + "'"};
    }
  }
  if (o.protocol.empty()) throw cli::UsageError{"no protocol given"};
  if (o.study.out_dir.empty()) throw cli::UsageError{"--out DIR is required"};
  if (fast && rtf) throw cli::UsageError{"--real-time-factor is for the ROS mode, not --fast"};
  return o;
}

// SIGINT and SIGTERM set the stop flag the running trials watch; lock-free
// atomics are safe to store from a signal handler.
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

void install_signals() {
  struct sigaction sa {};
  sa.sa_handler = [](int signo) {
    g_signal.store(signo);
    g_stop.store(true);
  };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void write_reports(const study::StudyResult& result, const std::string& dir) {
  const std::filesystem::path d(dir);
  study::write_study_json(result, (d / "study.json").string());
  study::write_report_md(result, (d / "report.md").string());
  study::write_cost_curves_png(result, (d / "cost-curves.png").string());
}

// The ROS mode's stack, and rigs over it for run_study.
std::unique_ptr<study::RosStation> start_ros_station(const study::Protocol& protocol, Options& o) {
  study::RosStationOptions ro;
  ro.sim_robot_exe = study::sim_robot_next_to_this_program();
  ro.profile = protocol.profile.name;
  ro.profiles_file = protocol.profiles_path;
  ro.real_time_factor = o.real_time_factor;
  std::cerr << "vap-study: ROS mode: starting roscore, vap-sim-robot (profile " << ro.profile << ", real-time factor "
            << ro.real_time_factor << ") and the station" << std::endl;
  auto station = std::make_unique<study::RosStation>(ro);
  std::cerr << "vap-study: ROS mode: up (master " << station->master_uri() << "); logs in " << station->log_dir()
            << std::endl;
  study::RosStation* s = station.get();
  o.study.make_rig = [s](const study::RigConfig& config, const vap::simop::Subject& subject, std::uint64_t seed) {
    return study::make_ros_trial_rig(*s, config, subject, seed);
  };
  return station;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return kExitOk;
    }
  }
  Options o;
  try {
    o = parse(argc, argv);
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-study: error: " << e.message << "\n(try vap-study --help)\n";
    return kExitUsage;
  }
  study::Protocol protocol;
  try {
    protocol = study::sized_protocol(study::load_protocol(o.protocol), o.study);
  } catch (const study::ProtocolError& e) {
    std::cerr << e.what() << "\n";
    return kExitUsage;
  } catch (const std::invalid_argument& e) {
    std::cerr << "vap-study: error: " << e.what() << "\n";
    return kExitUsage;
  }
  // The cost curves are drawn with Qt Charts offscreen: no display is needed.
  qputenv("QT_QPA_PLATFORM", "offscreen");
  int qt_argc = 1;
  QApplication app(qt_argc, argv);
  install_signals();
  o.study.stop = &g_stop;
  o.study.progress = [](const study::Progress& p) { std::cerr << study::progress_line(p) << std::endl; };
  try {
    std::unique_ptr<study::RosStation> station;
    if (o.study.mode == study::StudyMode::kRos) station = start_ros_station(protocol, o);
    const study::StudyResult result = study::run_study(protocol, o.study);
    write_reports(result, o.study.out_dir);
    for (const std::string& w : result.estimation_warnings) std::cerr << "vap-study: warning: " << w << "\n";
    std::cerr << "vap-study: wrote " << o.study.out_dir << "/study.json, report.md, cost-curves.png"
              << (result.complete ? "" : " (stopped " + result.stopped + ")") << "\n";
  } catch (const std::invalid_argument& e) {  // the output folder
    std::cerr << "vap-study: error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "vap-study: error: " << e.what() << "\n";
    return kExitFailure;
  }
  const int signo = g_signal.load();
  return signo == 0 ? kExitOk : 128 + signo;
}
