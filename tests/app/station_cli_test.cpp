// vap-station-cli as a child process (issue 5, deliverable 5): usage errors
// exit 2, --help exits 0, and a run against a private roscore logs the link
// once per second and stops cleanly (exit 0) on its duration and on SIGINT.
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

#include "ros_harness.hpp"

using vap::test_support::PrivateRosMaster;
using vap::test_support::run_command;
using vap::test_support::topic_listed;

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
