// vap-station-cli: the headless station core. The same ROS link, vision
// pipeline, joystick service and control loop as the GUI, without widgets;
// logs once per second. SIGUSR1 engages the e-stop (as station/estop does);
// every way out (SIGINT, SIGTERM, --duration, --pick's end, an error) stops
// the control loop, whose final zero motion reaches the robot before the ROS
// node shuts down (StationCore's and RosLink's destructors).

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "behaviors/pick_runner.hpp"
#include "cli_support.hpp"
#include "core/station_core.hpp"
#include "link/ros_link.hpp"
#include "teleop/mapping.hpp"
#include "teleop/modes.hpp"
#include "teleop/teleop_config.hpp"

namespace cli = vap::app::cli;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int kExitPickFailed = 3;

const char* const kUsage = R"(Usage: vap-station-cli [OPTIONS] [ROS remappings name:=value, __name:=..., _param:=...]

The headless VAP station: ROS link, vision pipeline, joystick and control
loop, without widgets. Talks to the robot (or vap-sim-robot) at
ROS_MASTER_URI; logs the link state, camera rate and image age, detected
objects and the last command once per second.

Options:
  --mapping FILE          joystick mapping (format vap-joystick/1); default:
                          the built-in mapping, which equals
                          resources/teleop/joystick.yaml
  --duration SECONDS      run this long, then exit; 0 (default) = until
                          SIGINT/SIGTERM (Ctrl-C)
  --allowed-modes LIST    comma-separated control modes the mode button
                          cycles through (default arm_xy,arm_z,arm_roll,hold);
                          names: hold, arm_xy, arm_z, arm_roll, arm_pitch,
                          base_xy, base_rotation, yaw_select
  --teleop-config FILE    control loop, safety limits and controller gains
                          (format vap-teleop/1; default: the built-in values,
                          which equal resources/teleop/teleop.yaml)
  --pick                  run one autonomous pick (select the object nearest
                          the image centre, centre over it, align, lower,
                          grasp, lift 5 cm) from the vision results as soon
                          as camera info and images arrive; the joystick
                          takes over afterwards. The program then exits when
                          the pick ends (see exit codes). By default the
                          joystick carries the operator's e-stop and
                          autonomous motion needs it connected; to pick
                          without one set control_loop.safety.
                          joystick_required_for_autonomy: false in a
                          --teleop-config file
  --camera-offset METRES  height of the camera above the gripper's tool
                          centre point, for --pick (default 0.20, as on
                          vap-sim-robot)
  -h, --help              show this help and exit

E-stop: the joystick's e-stop button; `rostopic pub -1 station/estop
std_msgs/Bool true` (any node; false does nothing); SIGUSR1 (kill -USR1 PID).
Only the operator at the station resets it. station/estop_state (std_msgs/Bool,
latched) tells whether it is engaged. Without a joystick the topic and the
signal are the only e-stops.

Topic names, rates and limits are ROS private parameters (~color_stale_s,
~topics/color_image, ...; see docs/ros-interface.md); topics remap as
usual (arm/cmd_vel:=/robot/arm/cmd_vel).

Exit codes: 0 clean stop (duration elapsed, SIGINT or SIGTERM; with --pick:
the pick completed and the robot reports an object held on gripper/held),
1 failure at run time (unreadable or invalid mapping or teleop config, joystick or ROS
start-up error), 2 invalid arguments, 3 (--pick) the pick failed, the robot
reports nothing held after it, or the run stopped before it ended.
)";

std::vector<vap::teleop::ControlMode> parse_modes(const std::string& list) {
  std::vector<vap::teleop::ControlMode> modes;
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    if (name.empty()) throw cli::UsageError{"--allowed-modes: empty mode name in '" + list + "'"};
    try {
      modes.push_back(vap::teleop::mode_from_name(name));
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError{std::string("--allowed-modes: ") + e.what()};
    }
  }
  if (modes.empty()) throw cli::UsageError{"--allowed-modes: no modes given"};
  return modes;
}

std::string fmt(double v, int precision = 2) {
  std::ostringstream os;
  os.precision(precision);
  os << std::fixed << v;
  return os.str();
}

std::string log_line(const vap::app::StationStatus& s) {
  std::ostringstream os;
  os << "link " << (s.link.link_up ? "UP" : "DOWN");
  if (!s.link.link_up) os << " (" << s.link.down_reason << ")";
  os << " | camera " << fmt(s.link.camera_fps, 1) << " fps, age "
     << (s.link.image_age_s < 0.0 ? std::string("-") : fmt(s.link.image_age_s, 3) + " s");
  if (s.link.drops.total() > 0) os << ", " << s.link.drops.total() << " bad dropped";
  os << " | objects " << s.vision.objects << (s.vision.used_depth ? " (colour+depth)" : " (colour only)");
  if (s.vision.nearest_centroid_px) {
    os << " nearest (" << fmt(s.vision.nearest_centroid_px->x, 0) << ", " << fmt(s.vision.nearest_centroid_px->y, 0)
       << ")";
  }
  if (s.vision.processed > 0) {
    os << " | vision " << fmt(s.vision.processing_ms, 1) << " ms, stamp->result p50 " << fmt(s.vision.latency_p50_ms, 1)
       << " p99 " << fmt(s.vision.latency_p99_ms, 1) << " ms";
  }
  const vap::teleop::MotionCommand& c = s.control.last;
  os << " | mode " << vap::teleop::mode_name(s.control.mode) << ", joystick "
     << (s.control.joystick.connected ? "on" : "off") << " | cmd #" << c.sequence << " arm v=(" << fmt(c.arm.vx, 3)
     << ", " << fmt(c.arm.vy, 3) << ", " << fmt(c.arm.vz, 3) << ") wz=" << fmt(c.arm.wz, 3) << " base v=("
     << fmt(c.base.vx, 3) << ", " << fmt(c.base.vy, 3) << ") wz=" << fmt(c.base.wz, 3) << " gripper "
     << (c.gripper == vap::teleop::Gripper::kClosed ? "closed" : "open");
  if (c.zero_reasons != vap::teleop::kZeroNone)
    os << " zeroed (" << vap::teleop::zero_reason_names(c.zero_reasons) << ")";
  if (s.control.estop) os << " ESTOP";
  return os.str();
}

struct Options {
  vap::app::StationCoreConfig config;
  double duration_s = 0.0;
  std::string mapping_file;
  std::string teleop_file;
  bool pick = false;
  double camera_offset_m = vap::behaviors::PickBehaviorConfig{}.camera_offset_m;
  std::vector<std::string> ros_args;
};

// The options into `o`; throws cli::UsageError. false: --help was shown.
bool parse_args(int argc, char** argv, Options& o) {
  o.ros_args = {argc > 0 ? argv[0] : "vap-station-cli"};
  cli::Args args(argc, argv);
  std::string a;
  while (args.next(a)) {
    auto value = [&]() -> const std::string& { return args.value(a); };
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return false;
    } else if (a == "--mapping") {
      o.mapping_file = value();
    } else if (a == "--duration") {
      o.duration_s = cli::parse_number(a, value(), 0.0, 1e9);
    } else if (a == "--teleop-config") {
      o.teleop_file = value();
    } else if (a == "--pick") {
      o.pick = true;
    } else if (a == "--camera-offset") {
      o.camera_offset_m = cli::parse_number(a, value(), 0.0, 2.0);
    } else if (a == "--allowed-modes") {
      o.config.allowed_modes = parse_modes(value());
    } else if (a.find(":=") != std::string::npos) {
      o.ros_args.push_back(a);  // ROS remapping or parameter
    } else {
      throw cli::UsageError{"unknown argument '" + a + "'"};
    }
  }
  return true;
}

// --pick: one PickRunner, started once camera info and the link are there.
class PickSession {
 public:
  PickSession(vap::app::StationCore& core, vap::teleop::ArmControllerConfig controller, double camera_offset_m)
      : core_(core), controller_(controller), camera_offset_m_(camera_offset_m) {}
  ~PickSession() { core_.set_vision_listener(nullptr); }
  PickSession(const PickSession&) = delete;
  PickSession& operator=(const PickSession&) = delete;

  // Once per main-loop pass; an exit code when the run is over.
  std::optional<int> poll(std::chrono::steady_clock::time_point now) {
    if (!runner_) {
      start_when_ready();
      return std::nullopt;
    }
    const vap::behaviors::PickRunnerStatus ps = runner_->status();
    if (ps.phase != logged_phase_) {
      std::cout << "pick: " << vap::behaviors::to_string(ps.phase)
                << (ps.failure.empty() ? "" : " (" + ps.failure + ")") << std::endl;
      logged_phase_ = ps.phase;
    }
    if (ps.finished() && !ended_) ended_ = now;
    if (!ended_) return std::nullopt;
    if (ps.phase == vap::behaviors::PickPhase::kFailed) return kExitPickFailed;
    // The robot's report of what is held follows the close by a few messages.
    const int held = core_.link().status().robot.held_object;
    if (held >= 0) {
      std::cout << "pick: the robot reports object " << held << " held" << std::endl;
      return kExitOk;
    }
    if (now - *ended_ > std::chrono::seconds(2)) {
      std::cout << "pick: the robot reports nothing held" << std::endl;
      return kExitPickFailed;
    }
    return std::nullopt;
  }
  bool ended() const { return ended_.has_value(); }

 private:
  void start_when_ready() {
    const vap::app::LinkStatus link = core_.link().status();
    if (!link.camera || !link.link_up) return;
    vap::behaviors::PickBehaviorConfig pc;
    pc.intrinsics = *link.camera;
    pc.camera_offset_m = camera_offset_m_;
    pc.controller = controller_;
    runner_ = std::make_unique<vap::behaviors::PickRunner>(pc, core_.control());
    vap::behaviors::PickRunner* r = runner_.get();
    core_.set_vision_listener(
        [r](const vap::app::ProcessedFrame& f) { r->on_frame(f.result, f.depth, f.stamp, f.taken); });
    std::cout << "pick: started (camera " << pc.intrinsics.width << "x" << pc.intrinsics.height << ", fx "
              << fmt(pc.intrinsics.fx, 1) << ")" << std::endl;
  }

  vap::app::StationCore& core_;
  vap::teleop::ArmControllerConfig controller_;
  double camera_offset_m_;
  std::unique_ptr<vap::behaviors::PickRunner> runner_;
  std::optional<vap::behaviors::PickPhase> logged_phase_;
  std::optional<std::chrono::steady_clock::time_point> ended_;
};

// What stops the robot from here, said once at start: with no joystick
// connected its e-stop button is not at hand.
void log_estops(vap::app::StationCore& core) {
  const vap::app::Topics topics;
  if (core.joystick().state().connected) {
    std::cout << "vap-station-cli: e-stop: the joystick's e-stop button, " << topics.estop << " (std_msgs/Bool true)"
              << " or SIGUSR1 (kill -USR1 " << ::getpid() << ")" << std::endl;
    return;
  }
  std::cout << "vap-station-cli: no joystick connected: the ONLY e-stops are the topic " << topics.estop
            << " (rostopic pub -1 " << topics.estop << " std_msgs/Bool true) and SIGUSR1 (kill -USR1 " << ::getpid()
            << ")" << std::endl;
}

// Runs until a stop signal, the duration or the pick's end; the exit code.
int run(Options o, volatile sig_atomic_t& stop) {
  if (!o.mapping_file.empty()) o.config.mapping = vap::teleop::load_mapping(o.mapping_file);
  vap::teleop::TeleopConfig teleop;
  if (!o.teleop_file.empty()) teleop = vap::teleop::load_teleop_config(o.teleop_file);
  o.config.loop = teleop.loop;
  std::vector<char*> ros_argv = cli::c_argv(o.ros_args);
  vap::app::StationCore core(
      std::move(o.config),
      vap::app::ros_link_factory(vap::app::LinkConfig{}, static_cast<int>(o.ros_args.size()), ros_argv.data()));
  const cli::SignalThread estop_signal(SIGUSR1, [&core] {
    core.control().engage_estop(vap::teleop::EstopSource::kSignal);
    std::cout << "vap-station-cli: SIGUSR1: e-stop engaged (reset it at the station)" << std::endl;
  });
  std::cout << "vap-station-cli: running" << (o.duration_s > 0.0 ? " for " + fmt(o.duration_s, 1) + " s" : "")
            << "; Ctrl-C stops" << std::endl;
  log_estops(core);
  std::optional<PickSession> pick;
  if (o.pick) pick.emplace(core, teleop.arm, o.camera_offset_m);
  const auto start = std::chrono::steady_clock::now();
  auto next_log = start + std::chrono::seconds(1);
  int exit_code = kExitOk;
  while (stop == 0) {
    const auto now = std::chrono::steady_clock::now();
    if (o.duration_s > 0.0 && std::chrono::duration<double>(now - start).count() >= o.duration_s) break;
    if (pick) {
      if (const std::optional<int> done = pick->poll(now)) {
        exit_code = *done;
        break;
      }
    }
    if (now >= next_log) {
      std::cout << log_line(core.status()) << std::endl;
      next_log += std::chrono::seconds(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (pick && !pick->ended()) exit_code = kExitPickFailed;
  std::cout << "vap-station-cli: stopping" << (stop != 0 ? " (signal)" : "") << "; zero motion goes out first"
            << std::endl;
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread starts, so that only the SignalThread takes it.
  cli::block_signal(SIGUSR1);
  Options options;
  try {
    if (!parse_args(argc, argv, options)) return kExitOk;
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-station-cli: error: " << e.message << "\n(try vap-station-cli --help)\n";
    return kExitUsage;
  }
  volatile sig_atomic_t& stop = cli::install_stop_signals();
  try {
    return run(std::move(options), stop);
  } catch (const std::exception& e) {
    // The core (if it was made) is gone by now: its final zero went out.
    std::cerr << "vap-station-cli: error: " << e.what() << "\n";
    return kExitFailure;
  }
}
