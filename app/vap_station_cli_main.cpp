// vap-station-cli: the headless station core (issue 5, deliverable 5). The
// same ROS link, vision pipeline, joystick service and control loop as the GUI
// will use, without widgets; logs once per second.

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
#include "link/station_core.hpp"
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

Topic names, rates and limits are ROS private parameters (~color_stale_s,
~topics/color_image, ...; see app/link/link_config.hpp); topics remap as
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

}  // namespace

int main(int argc, char** argv) {
  vap::app::StationCoreConfig config;
  double duration_s = 0.0;
  std::string mapping_file;
  std::string teleop_file;
  bool pick = false;
  double camera_offset_m = vap::behaviors::PickBehaviorConfig{}.camera_offset_m;
  std::vector<std::string> ros_args = {argc > 0 ? argv[0] : "vap-station-cli"};
  try {
    cli::Args args(argc, argv);
    std::string a;
    while (args.next(a)) {
      auto value = [&]() -> const std::string& { return args.value(a); };
      if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return kExitOk;
      } else if (a == "--mapping") {
        mapping_file = value();
      } else if (a == "--duration") {
        duration_s = cli::parse_number(a, value(), 0.0, 1e9);
      } else if (a == "--teleop-config") {
        teleop_file = value();
      } else if (a == "--pick") {
        pick = true;
      } else if (a == "--camera-offset") {
        camera_offset_m = cli::parse_number(a, value(), 0.0, 2.0);
      } else if (a == "--allowed-modes") {
        config.allowed_modes = parse_modes(value());
      } else if (a.find(":=") != std::string::npos) {
        ros_args.push_back(a);  // ROS remapping or parameter
      } else {
        throw cli::UsageError{"unknown argument '" + a + "'"};
      }
    }
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-station-cli: error: " << e.message << "\n(try vap-station-cli --help)\n";
    return kExitUsage;
  }

  int exit_code = kExitOk;
  volatile sig_atomic_t& g_stop = cli::install_stop_signals();

  try {
    if (!mapping_file.empty()) config.mapping = vap::teleop::load_mapping(mapping_file);
    vap::teleop::TeleopConfig teleop;
    if (!teleop_file.empty()) teleop = vap::teleop::load_teleop_config(teleop_file);
    config.loop = teleop.loop;
    std::vector<char*> ros_argv = cli::c_argv(ros_args);
    vap::app::StationCore core(std::move(config), static_cast<int>(ros_args.size()), ros_argv.data());
    std::cout << "vap-station-cli: running" << (duration_s > 0.0 ? " for " + fmt(duration_s, 1) + " s" : "")
              << "; Ctrl-C stops" << std::endl;
    const auto start = std::chrono::steady_clock::now();
    auto next_log = start + std::chrono::seconds(1);
    std::unique_ptr<vap::behaviors::PickRunner> runner;
    std::optional<vap::behaviors::PickPhase> logged_phase;
    std::optional<std::chrono::steady_clock::time_point> pick_ended;
    while (g_stop == 0) {
      const auto now = std::chrono::steady_clock::now();
      if (duration_s > 0.0 && std::chrono::duration<double>(now - start).count() >= duration_s) break;
      if (pick && !runner) {
        const vap::app::LinkStatus link = core.link().status();
        if (link.camera && link.link_up) {
          vap::behaviors::PickBehaviorConfig pc;
          pc.intrinsics = *link.camera;
          pc.camera_offset_m = camera_offset_m;
          pc.controller = teleop.arm;
          runner = std::make_unique<vap::behaviors::PickRunner>(pc, core.control());
          vap::behaviors::PickRunner* r = runner.get();
          core.set_vision_listener(
              [r](const vap::app::ProcessedFrame& f) { r->on_frame(f.result, f.depth, f.stamp, f.taken); });
          std::cout << "pick: started (camera " << pc.intrinsics.width << "x" << pc.intrinsics.height << ", fx "
                    << fmt(pc.intrinsics.fx, 1) << ")" << std::endl;
        }
      }
      if (runner) {
        const vap::behaviors::PickRunnerStatus ps = runner->status();
        if (ps.phase != logged_phase) {
          std::cout << "pick: " << vap::behaviors::to_string(ps.phase)
                    << (ps.failure.empty() ? "" : " (" + ps.failure + ")") << std::endl;
          logged_phase = ps.phase;
        }
        if (ps.finished() && !pick_ended) pick_ended = now;
        // The robot's report of what is held follows the close by a few messages.
        if (pick_ended) {
          const int held = core.link().status().robot.held_object;
          if (ps.phase == vap::behaviors::PickPhase::kFailed) {
            exit_code = kExitPickFailed;
            break;
          }
          if (held >= 0) {
            std::cout << "pick: the robot reports object " << held << " held" << std::endl;
            break;
          }
          if (now - *pick_ended > std::chrono::seconds(2)) {
            std::cout << "pick: the robot reports nothing held" << std::endl;
            exit_code = kExitPickFailed;
            break;
          }
        }
      }
      if (now >= next_log) {
        std::cout << log_line(core.status()) << std::endl;
        next_log += std::chrono::seconds(1);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (pick && !pick_ended) exit_code = kExitPickFailed;
    core.set_vision_listener(nullptr);
    runner.reset();
    std::cout << "vap-station-cli: stopping" << (g_stop != 0 ? " (signal)" : "") << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "vap-station-cli: error: " << e.what() << "\n";
    return kExitFailure;
  }
  return exit_code;
}
