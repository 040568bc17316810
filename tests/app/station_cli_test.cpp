// vap-station-cli as a child process (issue 5, deliverable 5): usage errors
// exit 2, --help exits 0, and a run against a private roscore logs the link
// once per second and stops cleanly (exit 0) on its duration and on SIGINT.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>

#include "ros_harness.hpp"

using vap::test_support::PrivateRosMaster;
using vap::test_support::run_command;

namespace {
const std::string kCli = VAP_STATION_CLI_EXE;
}

TEST(StationCli, HelpExitsZeroWithUsage) {
  std::string out;
  EXPECT_EQ(run_command(kCli + " --help", &out), 0) << out;
  EXPECT_NE(out.find("Usage: vap-station-cli"), std::string::npos) << out;
  EXPECT_NE(out.find("--allowed-modes"), std::string::npos) << out;
  EXPECT_NE(out.find("Exit codes"), std::string::npos) << out;
  EXPECT_NE(out.find("--pick"), std::string::npos) << out;
}

TEST(StationCli, BadArgumentsExitTwo) {
  for (const std::string args : {"--bogus", "--duration", "--duration -1", "--duration abc",
                                 "--allowed-modes arm_xy,warp", "--allowed-modes ,", "extra",
                                 "--camera-offset", "--camera-offset -0.1", "--camera-offset 3"}) {
    std::string out;
    EXPECT_EQ(run_command(kCli + " " + args, &out), 2) << args << ": " << out;
    EXPECT_NE(out.find("vap-station-cli: error:"), std::string::npos) << args << ": " << out;
  }
}

TEST(StationCli, UnreadableMappingExitsOne) {
  std::string out;
  EXPECT_EQ(run_command(kCli + " --mapping /nonexistent/joystick.yaml --duration 1", &out), 1) << out;
}

TEST(StationCli, RunsForItsDurationAndLogsTheLink) {
  PrivateRosMaster master;
  std::string out;
  EXPECT_EQ(run_command(kCli + " --duration 3 --mapping " VAP_RESOURCES_DIR "/teleop/joystick.yaml", &out, 30), 0)
      << out;
  EXPECT_NE(out.find("link DOWN (no colour frame"), std::string::npos) << out;  // no camera on this master
  EXPECT_NE(out.find("| mode hold"), std::string::npos) << out;
  EXPECT_NE(out.find("vap-station-cli: stopping"), std::string::npos) << out;
}

TEST(StationCli, StopsCleanlyOnSigint) {
  PrivateRosMaster master;
  std::string out;
  // timeout sends SIGINT after 4 s; --preserve-status returns the CLI's own status.
  EXPECT_EQ(run_command("timeout --preserve-status -s INT 4 " + kCli + " --duration 0", &out, 30), 0) << out;
  EXPECT_NE(out.find("stopping (signal)"), std::string::npos) << out;
}

namespace {
// Polls `rostopic list` until it lists `topic` or `limit_s` passes.
bool topic_listed(const std::string& topic, int limit_s) {
  for (int i = 0; i < limit_s * 2; ++i) {
    std::string out;
    if (run_command("/usr/bin/rostopic list", &out, 5) == 0 && out.find(topic + "\n") != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return false;
}
}  // namespace

// Remapping and private parameters reach the link (ros::init arguments).
TEST(StationCli, RemappingAndPrivateParameters) {
  PrivateRosMaster master;
  vap::test_support::Child cli(
      {kCli, "--duration", "30", "arm/cmd_vel:=/robot1/arm/cmd_vel", "__name:=station_x", "_color_stale_s:=7.5"},
      "/tmp/vap-ros-test-logs/station_cli_remap.log");
  EXPECT_TRUE(topic_listed("/robot1/arm/cmd_vel", 20));
  std::string out;
  EXPECT_EQ(run_command("/usr/bin/rosparam get /station_x/color_stale_s", &out, 10), 0) << out;
  EXPECT_NE(out.find("7.5"), std::string::npos) << out;
  EXPECT_TRUE(cli.running());
}

// Started before the master exists: the station waits, then sets up its
// topics by itself once the master answers.
TEST(StationCli, StartsBeforeTheMaster) {
  PrivateRosMaster master;
  master.stop();
  vap::test_support::Child cli({kCli, "--duration", "40"}, "/tmp/vap-ros-test-logs/station_cli_late_master.log");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_TRUE(cli.running());
  master.start();
  EXPECT_TRUE(topic_listed("/arm/cmd_vel", 20));
  EXPECT_TRUE(topic_listed("/station/state", 5));
}

namespace {
// The pick runs with no joystick attached: a teleop config that lets
// autonomous motion go without one (the default zeroes it).
std::string no_joystick_config() {
  const std::string path = "/tmp/vap-ros-test-logs/teleop-no-joystick.yaml";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + path);
  std::fputs("format: vap-teleop/1\ncontrol_loop:\n  safety:\n    joystick_required_for_autonomy: false\n", f);
  std::fclose(f);
  return path;
}
}  // namespace

// The closed loop through ROS (issue 5): vap-sim-robot and `vap-station-cli
// --pick` on a private roscore. The station sees the simulator only through
// its topics (images, camera info, gripper/held); the pick ends held, which
// the test reads from the simulator itself with `rostopic echo`.
TEST(StationCli, PicksAnObjectFromTheSimulatorThroughRos) {
  for (const int seed : {3, 11}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    PrivateRosMaster master;
    vap::test_support::Child sim({VAP_SIM_ROBOT_EXE, "_seed:=" + std::to_string(seed)},
                                 "/tmp/vap-ros-test-logs/pick_sim_" + std::to_string(seed) + ".log");
    ASSERT_TRUE(topic_listed("/gripper/held", 20));
    std::string out;
    const int rc = run_command(kCli + " --pick --duration 60 --teleop-config " + no_joystick_config(), &out, 90);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("pick: started (camera 640x480"), std::string::npos) << out;
    for (const char* phase : {"pick: centre", "pick: align", "pick: descend", "pick: close", "pick: lift", "pick: done"}) {
      EXPECT_NE(out.find(phase), std::string::npos) << phase << "\n" << out;
    }
    EXPECT_NE(out.find("pick: the robot reports object "), std::string::npos) << out;
    // The simulator still holds it after the station has gone (gripper stays
    // closed: the simulator's watchdog zeroes motion, not the gripper).
    std::string held;
    ASSERT_EQ(run_command("/usr/bin/rostopic echo -n 1 /gripper/held", &held, 15), 0) << held;
    const std::size_t at = held.find("data: ");
    ASSERT_NE(at, std::string::npos) << held;
    EXPECT_GE(std::stoi(held.substr(at + 6)), 0) << held;
  }
}

// With the default safety configuration and no joystick, autonomous motion is
// zeroed (the joystick carries the e-stop) and the log says why.
TEST(StationCli, PickWithoutAJoystickIsZeroedByDefault) {
  PrivateRosMaster master;
  vap::test_support::Child sim({VAP_SIM_ROBOT_EXE, "_seed:=3"}, "/tmp/vap-ros-test-logs/pick_sim_nojoy.log");
  ASSERT_TRUE(topic_listed("/gripper/held", 20));
  std::string out;
  EXPECT_EQ(run_command(kCli + " --pick --duration 4", &out, 30), 3) << out;
  EXPECT_NE(out.find("pick: started"), std::string::npos) << out;
  EXPECT_NE(out.find("zeroed (joystick_lost)"), std::string::npos) << out;
  EXPECT_EQ(out.find("pick: done"), std::string::npos) << out;
}

TEST(StationCli, PickWithoutACameraExitsThree) {
  PrivateRosMaster master;
  std::string out;
  EXPECT_EQ(run_command(kCli + " --pick --duration 3", &out, 30), 3) << out;
  EXPECT_EQ(out.find("pick: started"), std::string::npos) << out;
}
