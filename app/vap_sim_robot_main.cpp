// vap-sim-robot: the simulated bin-picking robot as a ROS 1 node.
// Behaviour: app/sim/sim_world.hpp (physics) and
// app/sim/sim_node.hpp (ROS, threads, time).
#include <ros/ros.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <thread>

#include "sim/scene_profile.hpp"
#include "sim/sim_node.hpp"

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

constexpr const char* kHelp = R"(Usage: vap-sim-robot [--master-timeout SECONDS] [ROS remappings and _param:=value ...]

The simulated bin-picking robot (thesis §6.1): a table with seeded objects, a
wrist camera, a 4-DOF end effector (x, y, z, roll), a mobile base and a
two-finger gripper with grasp and collision physics, served over ROS 1 with
the topics of the real robot (names relative to the node's namespace).

Publishes:
  camera/color/image_raw    sensor_msgs/Image bgr8 640x480, ~rate_hz
  camera/depth/image_raw    sensor_msgs/Image 16UC1 (mm), aligned with colour
  camera/color/camera_info  sensor_msgs/CameraInfo
  arm/pose                  geometry_msgs/PoseStamped, frame "table": the tool
                            centre point between the fingertips (z = fingertip
                            height above the table), orientation = roll about +z
  gripper/state             std_msgs/Bool, true = closed (latched, 10 Hz)
  gripper/held              std_msgs/Int32, object id held, -1 = none (latched, 10 Hz)
  robot/faults              diagnostic_msgs/DiagnosticArray: hard faults (ERROR:
                            collisions, failed grasps including a slip during
                            the lift), speed/workspace clamps (WARN), and a
                            1 Hz summary with counts
  /clock                    rosgraph_msgs/Clock, only with /use_sim_time true
Subscribes:
  arm/cmd_vel               geometry_msgs/Twist in the camera frame (+x image
                            right, +y image down, +z towards the table, wz roll)
  base/cmd_vel              geometry_msgs/Twist in the base frame (REP 103)
  gripper/command           std_msgs/Bool, true = close
  A Twist older than ~command_timeout_s counts as zero (watchdog).
Services:
  sim/reset                 std_srvs/Trigger: a new scene, seed = ~next_scene_seed
                            when that parameter is set (it is then deleted:
                            set it just before each call), else ~seed + resets;
                            the reply names the seed ("scene seed N: ...")
  sim/home_arm              std_srvs/Trigger: the reset move after a hard fault:
                            gripper open, the arm carried to the scene's imaging
                            pose over ~home_move_s (default 3) of node time, up
                            first, then across; replies when it is there, one
                            line per hard fault of the move after the first

Private parameters (e.g. _seed:=7):
  ~seed               integer >= 0, default 1
  ~cluttered          bool, default false
  ~camera_noise       bool, default true
  ~rate_hz            camera rate, default 30
  ~physics_hz         physics rate, default 100
  ~command_timeout_s  default 0.5
  ~next_scene_seed    the next sim/reset's seed (decimal string or integer)
  ~home_move_s        seconds of sim/home_arm's move, read at each call
  ~real_time_factor   default 1; only with /use_sim_time true, where the node
                      publishes /clock and runs this many times real time
  ~profile            a scene profile (e.g. uncluttered, cluttered): scene
                      density, lighting, noise, latency, velocity lag, grasp
                      slip, camera mount error; default none = the ideal
                      simulator. ~seed, ~cluttered, ~camera_noise given too
                      override the profile's
  ~profiles_file      where ~profile is looked up; default the bundled
                      resources/sim/scene-profiles.yaml of the source tree
                      this binary was built from (docs/simulator.md)

Options:
  --master-timeout S  seconds to wait for the ROS master (default 10)
  -h, --help          this text

Every topic, service and parameter: docs/ros-interface.md; the physics and
the profiles: docs/simulator.md.

Exit status: 0 after SIGINT/SIGTERM (clean shutdown); 2 bad arguments or
parameters; 1 runtime failure (e.g. no ROS master at ROS_MASTER_URI within the
timeout).
)";

int bad_arguments(const std::string& why) {
  std::cerr << "vap-sim-robot: " << why << "\n(see vap-sim-robot --help)\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
      std::cout << kHelp;
      return 0;
    }
  }
  ros::init(argc, argv, "vap_sim_robot", ros::init_options::NoSigintHandler);  // strips name:=value arguments
  double master_timeout_s = 10.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--master-timeout") {
      if (i + 1 >= argc) return bad_arguments("--master-timeout needs a value");
      char* end = nullptr;
      master_timeout_s = std::strtod(argv[++i], &end);
      if (end == argv[i] || *end != '\0' || !(master_timeout_s > 0.0) || master_timeout_s > 3600.0)
        return bad_arguments("--master-timeout: must be seconds in (0, 3600], got '" + std::string(argv[i]) + "'");
    } else {
      return bad_arguments("unknown argument '" + a + "'");
    }
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(master_timeout_s);
  while (!ros::master::check()) {
    if (g_stop.load()) return 0;
    if (std::chrono::steady_clock::now() > deadline) {
      std::cerr << "vap-sim-robot: no ROS master at ROS_MASTER_URI=" << ros::master::getURI() << " within "
                << master_timeout_s << " s (start roscore, or set ROS_MASTER_URI)\n";
      return 1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ros::start();

  vap::sim::SimNodeOptions options;
  options.profiles_file = vap::sim::bundled_profiles_path(VAP_RESOURCES_DIR);
  std::string error;
  if (!vap::sim::load_sim_node_options(&options, &error)) {
    std::cerr << "vap-sim-robot: " << error << "\n";
    ros::shutdown();
    return 2;
  }
  const int rc = vap::sim::run_sim_node(options, g_stop);
  ros::shutdown();
  return rc;
}
