// vap-station-cli as a child process: usage errors exit 2, --help exits 0,
// and a run against a private roscore logs the link once per second and stops
// cleanly (exit 0) on its duration and on SIGINT. Mid-motion (a --pick on
// vap-sim-robot without a joystick), SIGUSR1 engages the e-stop and SIGTERM
// stops it, each leaving zero motion on the wire, seen by a roscpp subscriber
// of this test process.
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <signal.h>
#include <std_msgs/Bool.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "ros_harness.hpp"

using vap::test_support::PrivateRosMaster;
using vap::test_support::read_text;
using vap::test_support::run_command;
using vap::test_support::test_log;
using vap::test_support::topic_listed;
using vap::test_support::wait_for;
using namespace std::chrono_literals;

namespace {
const std::string kCli = VAP_STATION_CLI_EXE;
const std::string kNoJoystick = VAP_RESOURCES_DIR "/teleop/no-joystick.yaml";

bool is_zero(const geometry_msgs::Twist& t) {
  return t.linear.x == 0.0 && t.linear.y == 0.0 && t.linear.z == 0.0 && t.angular.x == 0.0 && t.angular.y == 0.0 &&
         t.angular.z == 0.0;
}

// What reaches the robot: arm/cmd_vel, base/cmd_vel and station/estop_state
// as received by a roscpp node of this process.
class Wire {
 public:
  Wire() {
    int argc = 1;
    char name[] = "station_cli_test";
    char* argv[] = {name, nullptr};
    ros::init(argc, argv, "station_cli_test", ros::init_options::NoSigintHandler);
    nh_ = std::make_unique<ros::NodeHandle>();
    arm_ = nh_->subscribe<geometry_msgs::Twist>("arm/cmd_vel", 100, [this](const geometry_msgs::TwistConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      arm_msgs_.push_back(*m);
    });
    base_ = nh_->subscribe<geometry_msgs::Twist>("base/cmd_vel", 100, [this](const geometry_msgs::TwistConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      base_msgs_.push_back(*m);
    });
    estop_ = nh_->subscribe<std_msgs::Bool>("station/estop_state", 10, [this](const std_msgs::BoolConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      estop_state_ = m->data;
    });
    spinner_ = std::make_unique<ros::AsyncSpinner>(1);
    spinner_->start();
  }
  ~Wire() {
    spinner_->stop();
    arm_.shutdown();
    base_.shutdown();
    estop_.shutdown();
  }
  std::vector<geometry_msgs::Twist> arm() {
    std::lock_guard<std::mutex> lock(mutex_);
    return arm_msgs_;
  }
  std::vector<geometry_msgs::Twist> base() {
    std::lock_guard<std::mutex> lock(mutex_);
    return base_msgs_;
  }
  std::optional<bool> estop_state() {
    std::lock_guard<std::mutex> lock(mutex_);
    return estop_state_;
  }
  bool moving() {
    std::lock_guard<std::mutex> lock(mutex_);
    return !arm_msgs_.empty() && !is_zero(arm_msgs_.back());
  }

 private:
  std::unique_ptr<ros::NodeHandle> nh_;
  ros::Subscriber arm_, base_, estop_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::mutex mutex_;
  std::vector<geometry_msgs::Twist> arm_msgs_, base_msgs_;
  std::optional<bool> estop_state_;
};

// The simulator and `vap-station-cli --pick` without a joystick, and the
// wire, until the pick moves the arm.
struct MovingPick : ::testing::Test {
  void SetUp() override {
    if (ros::isInitialized()) GTEST_SKIP() << "roscpp was already initialised in this process: run each test alone";
    master_ = std::make_unique<PrivateRosMaster>();
    sim_ = std::make_unique<vap::test_support::Child>(std::vector<std::string>{VAP_SIM_ROBOT_EXE, "_seed:=3"},
                                                      test_log("cli_moving_sim"));
    ASSERT_TRUE(topic_listed("/gripper/held", 20));
    wire_ = std::make_unique<Wire>();
    std::remove(log_.c_str());
    cli_ = std::make_unique<vap::test_support::Child>(
        std::vector<std::string>{kCli, "--pick", "--duration", "120", "--teleop-config", kNoJoystick}, log_);
    ASSERT_TRUE(wait_for([&] { return wire_->moving(); }, 60s)) << read_text(log_);
  }
  void TearDown() override {
    cli_.reset();
    wire_.reset();
    sim_.reset();
    master_.reset();
  }

  const std::string log_ = test_log("cli_moving_station");
  std::unique_ptr<PrivateRosMaster> master_;
  std::unique_ptr<vap::test_support::Child> sim_;
  std::unique_ptr<Wire> wire_;
  std::unique_ptr<vap::test_support::Child> cli_;
};
}  // namespace

TEST(StationCli, HelpExitsZeroWithUsage) {
  std::string out;
  EXPECT_EQ(run_command(kCli + " --help", &out), 0) << out;
  EXPECT_NE(out.find("Usage: vap-station-cli"), std::string::npos) << out;
  EXPECT_NE(out.find("--allowed-modes"), std::string::npos) << out;
  EXPECT_NE(out.find("Exit codes"), std::string::npos) << out;
  EXPECT_NE(out.find("--pick"), std::string::npos) << out;
}

TEST(StationCli, BadArgumentsExitTwo) {
  for (const std::string args :
       {"--bogus", "--duration", "--duration -1", "--duration abc", "--allowed-modes arm_xy,warp", "--allowed-modes ,",
        "extra", "--camera-offset", "--camera-offset -0.1", "--camera-offset 3"}) {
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
      test_log("station_cli_remap"));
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
  vap::test_support::Child cli({kCli, "--duration", "40"}, test_log("station_cli_late_master"));
  std::this_thread::sleep_for(std::chrono::seconds(2));
  ASSERT_TRUE(cli.running());
  master.start();
  EXPECT_TRUE(topic_listed("/arm/cmd_vel", 20));
  EXPECT_TRUE(topic_listed("/station/state", 5));
}

// Without a joystick (no-joystick.yaml lets autonomy run without one) the log
// says plainly which e-stops remain.
TEST(StationCli, NoJoystickLogNamesTheRemainingEstops) {
  PrivateRosMaster master;
  std::string out;
  EXPECT_EQ(run_command(kCli + " --duration 2 --teleop-config " + kNoJoystick, &out, 30), 0) << out;
  EXPECT_NE(out.find("no joystick connected: the ONLY e-stops are the topic station/estop"), std::string::npos) << out;
  EXPECT_NE(out.find("SIGUSR1"), std::string::npos) << out;
}

// SIGUSR1 mid-motion: the e-stop engages (logged, station/estop_state true)
// and only zero twists go out after it.
TEST_F(MovingPick, Sigusr1EngagesTheEstop) {
  ASSERT_EQ(::kill(cli_->pid(), SIGUSR1), 0);
  ASSERT_TRUE(wait_for([&] { return wire_->estop_state() == std::optional<bool>(true); }, 10s)) << read_text(log_);
  const std::size_t seen = wire_->arm().size();
  ASSERT_TRUE(wait_for([&] { return wire_->arm().size() >= seen + 20; }, 10s));
  const std::vector<geometry_msgs::Twist> arm = wire_->arm();
  for (std::size_t k = seen; k < arm.size(); ++k) EXPECT_TRUE(is_zero(arm[k])) << "message " << k;
  EXPECT_TRUE(cli_->running());  // the e-stop stops the robot, not the station
  // The log line is written by the main thread after the e-stop took effect
  // on the loop's thread, and reaches the file when stdio flushes it.
  EXPECT_TRUE(wait_for([&] { return read_text(log_).find("SIGUSR1: e-stop engaged") != std::string::npos; }, 10s))
      << read_text(log_);
}

// SIGTERM mid-motion: the station exits cleanly and the last twists the robot
// received are zero (the control loop's final command), not the last motion.
TEST_F(MovingPick, SigtermLeavesZeroAsTheLastCommand) {
  ASSERT_EQ(::kill(cli_->pid(), SIGTERM), 0);
  int status = -2;
  ASSERT_TRUE(cli_->wait_exit(20s, &status)) << read_text(log_);
  std::this_thread::sleep_for(500ms);  // anything still in flight arrives
  const std::vector<geometry_msgs::Twist> arm = wire_->arm();
  const std::vector<geometry_msgs::Twist> base = wire_->base();
  ASSERT_FALSE(arm.empty());
  ASSERT_FALSE(base.empty());
  EXPECT_TRUE(is_zero(arm.back())) << "last arm twist vx " << arm.back().linear.x << " vy " << arm.back().linear.y
                                   << " vz " << arm.back().linear.z << " wz " << arm.back().angular.z;
  EXPECT_TRUE(is_zero(base.back()));
  EXPECT_NE(read_text(log_).find("stopping (signal)"), std::string::npos) << read_text(log_);
}
