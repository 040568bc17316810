// The closed loop through ROS: vap-sim-robot and `vap-station-cli
// --pick` as processes on a private roscore. Real time on a 2-core machine:
// these run alone (RUN_SERIAL), away from other tests' load.
#include <gtest/gtest.h>

#include <cstdio>
#include <stdexcept>
#include <string>

#include "ros_harness.hpp"

using vap::test_support::PrivateRosMaster;
using vap::test_support::run_command;
using vap::test_support::test_log;
using vap::test_support::topic_listed;

namespace {
const std::string kCli = VAP_STATION_CLI_EXE;
}  // namespace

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

// The closed loop through ROS: vap-sim-robot and `vap-station-cli
// --pick` on a private roscore. The station sees the simulator only through
// its topics (images, camera info, gripper/held); the pick ends held, which
// the test reads from the simulator itself with `rostopic echo`.
TEST(StationCli, PicksAnObjectFromTheSimulatorThroughRos) {
  for (const int seed : {3, 11}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    PrivateRosMaster master;
    vap::test_support::Child sim({VAP_SIM_ROBOT_EXE, "_seed:=" + std::to_string(seed)},
                                 test_log("pick_sim_" + std::to_string(seed)));
    ASSERT_TRUE(topic_listed("/gripper/held", 20));
    std::string out;
    const int rc = run_command(kCli + " --pick --duration 60 --teleop-config " + no_joystick_config(), &out, 90);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("pick: started (camera 640x480"), std::string::npos) << out;
    for (const char* phase :
         {"pick: centre", "pick: align", "pick: descend", "pick: close", "pick: lift", "pick: done"}) {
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
  vap::test_support::Child sim({VAP_SIM_ROBOT_EXE, "_seed:=3"}, test_log("pick_sim_nojoy"));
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
