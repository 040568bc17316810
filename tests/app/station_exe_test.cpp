// vap-station as a child process: --help, argument
// and task-file errors with their documented exit codes, --screenshot-after
// on a private roscore (offscreen), before any camera frame; the signals
// (SIGUSR1 e-stop, SIGTERM exit), and SIGTERM and SIGINT mid-motion on
// vap-sim-robot, after which the last twists on the wire are zero.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "ros_harness.hpp"

using vap::test_support::Child;
using vap::test_support::PrivateRosMaster;
using vap::test_support::read_text;
using vap::test_support::run_command;
using vap::test_support::test_log;

namespace {
const std::string kStation = std::string("env QT_QPA_PLATFORM=offscreen ") + VAP_STATION_EXE;

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/vap-ros-test-logs/" + name;
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return path;
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return path;
}
}  // namespace

TEST(StationExe, HelpExitsZeroAndNamesEveryOption) {
  std::string out;
  EXPECT_EQ(run_command(kStation + " --help", &out), 0) << out;
  for (const char* option : {"Usage: vap-station", "--task", "--config", "--mapping", "--behavior", "--level", "--plan",
                             "--trials", "--reset-service", "--session", "--subject", "--condition", "--record-topics",
                             "--bag-split-mb", "--duration", "--screenshot-after", "Exit codes"}) {
    EXPECT_NE(out.find(option), std::string::npos) << option << "\n" << out;
  }
}

TEST(StationExe, BadArgumentsExitTwo) {
  for (const std::string args : {"--bogus",
                                 "--task",
                                 "--level",
                                 "--level -1",
                                 "--level 6",
                                 "--level 1.5",
                                 "--plan warp",
                                 "--plan vap+:9",
                                 "--screenshot-after 2",
                                 "--screenshot-after x y.png",
                                 "--trials 0",
                                 "--behavior",
                                 "--behavior xy",
                                 "--behavior nosuch=height",
                                 "--behavior xy=fly",
                                 "--session /tmp/x",
                                 "--subject s01",
                                 "--record-topics /a",
                                 "--session /tmp/x --subject s --record-topics ,",
                                 "--bag-split-mb 0",
                                 "extra"}) {
    std::string out;
    EXPECT_EQ(run_command(kStation + " " + args, &out), 2) << args << ": " << out;
    EXPECT_NE(out.find("vap-station: error:"), std::string::npos) << args << ": " << out;
  }
}

TEST(StationExe, InvalidTaskFileExitsTwoNamingFileAndLine) {
  const std::string path =
      write_file("bad-task.yaml",
                 "format: vap-task/1\nname: x\nsubtasks:\n  - id: a\n    manual: {p: 1.5, cost: 1}\n"
                 "graph:\n  start: S\n  goal: G\n  nodes:\n    - {id: S, next: [{to: n}]}\n"
                 "    - {id: n, subtask: a, next: [{to: G}]}\n    - {id: G}\n");
  std::string out;
  EXPECT_EQ(run_command(kStation + " --task " + path, &out), 2) << out;
  EXPECT_NE(out.find(path + ":5:"), std::string::npos) << out;
  EXPECT_EQ(run_command(kStation + " --task /nonexistent/task.yaml", &out), 2) << out;
  EXPECT_NE(out.find("/nonexistent/task.yaml"), std::string::npos) << out;
}

TEST(StationExe, ScreenshotAfterSavesTheWindowAndExits) {
  PrivateRosMaster master;
  const std::string shot = "/tmp/vap-ros-test-logs/station-exe-shot.png";
  std::remove(shot.c_str());
  std::string out;
  EXPECT_EQ(run_command(kStation + " --screenshot-after 2 " + shot, &out, 60), 0) << out;
  EXPECT_NE(out.find("vap-station: screenshot saved to " + shot), std::string::npos) << out;
  std::FILE* f = std::fopen(shot.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  unsigned char magic[8] = {};
  EXPECT_EQ(std::fread(magic, 1, 8, f), 8u);
  std::fclose(f);
  EXPECT_EQ(magic[1], 'P');
  EXPECT_EQ(magic[2], 'N');
  EXPECT_EQ(magic[3], 'G');
  // An unwritable target: reported, exit 1.
  EXPECT_EQ(run_command(kStation + " --screenshot-after 1 /nonexistent/dir/shot.png", &out, 60), 1) << out;
  EXPECT_NE(out.find("NOT saved to /nonexistent/dir/shot.png"), std::string::npos) << out;
}

// --help names the reference documents by their place in the repository,
// and each of them is there (no pointer to files users do not have).
TEST(StationExe, HelpPointsOnlyToFilesInTheRepository) {
  std::string out;
  ASSERT_EQ(run_command(kStation + " --help", &out), 0) << out;
  EXPECT_EQ(out.find("shared/"), std::string::npos) << out;
  int docs = 0;
  for (std::size_t at = out.find("docs/"); at != std::string::npos; at = out.find("docs/", at + 1)) {
    const std::size_t end = out.find(".md", at);
    ASSERT_NE(end, std::string::npos) << out.substr(at, 40);
    const std::string doc = out.substr(at, end + 3 - at);
    std::FILE* f = std::fopen((std::string(VAP_RESOURCES_DIR) + "/../" + doc).c_str(), "r");
    EXPECT_NE(f, nullptr) << doc << " is not in the repository";
    if (f != nullptr) std::fclose(f);
    ++docs;
  }
  EXPECT_GE(docs, 3) << out;
  EXPECT_NE(out.find("docs/safety.md"), std::string::npos) << out;
}

namespace {

bool log_has(const std::string& path, const std::string& text, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (read_text(path).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

using Twist = std::array<double, 6>;  // linear x y z, angular x y z

// `rostopic echo -p TOPIC` as a child writing one line per geometry_msgs/Twist
// received (receipt time, then the six fields) to `path`; unbuffered, so
// that the file is current while it runs.
std::unique_ptr<Child> record_twists(const std::string& topic, const std::string& path) {
  std::remove(path.c_str());
  return std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/env", "PYTHONUNBUFFERED=1", "/usr/bin/rostopic", "echo", "-p", topic}, path);
}

// The twists in such a file, in the order received. Other lines (the CSV
// header, rostopic's warnings on the same file) are not twists.
std::vector<Twist> twists_in(const std::string& path) {
  std::vector<Twist> twists;
  std::istringstream lines(read_text(path));
  std::string line;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string field;
    std::vector<double> values;
    while (std::getline(fields, field, ',')) {
      char* end = nullptr;
      const double v = std::strtod(field.c_str(), &end);
      if (field.empty() || *end != '\0') break;
      values.push_back(v);
    }
    if (values.size() == 7) twists.push_back({values[1], values[2], values[3], values[4], values[5], values[6]});
  }
  return twists;
}

bool is_zero(const Twist& t) {
  return std::all_of(t.begin(), t.end(), [](double v) { return v == 0.0; });
}

std::string describe(const Twist& t) {
  std::ostringstream out;
  out << "linear (" << t[0] << ", " << t[1] << ", " << t[2] << ") angular (" << t[3] << ", " << t[4] << ", " << t[5]
      << ")";
  return out.str();
}
}  // namespace

// SIGUSR1 engages the e-stop (it used to kill the station: the default
// action), station/estop_state says so, and SIGTERM then ends the station
// normally, zero motion first.
TEST(StationExe, Sigusr1EngagesTheEstopAndSigtermExitsCleanly) {
  PrivateRosMaster master;
  ::setenv("QT_QPA_PLATFORM", "offscreen", 1);
  const std::string log = test_log("station_exe_signals");
  std::remove(log.c_str());
  vap::test_support::Child station({VAP_STATION_EXE}, log);
  ASSERT_TRUE(log_has(log, "event level_changed", std::chrono::seconds(60)));
  ASSERT_EQ(::kill(station.pid(), SIGUSR1), 0);
  EXPECT_TRUE(log_has(log, "SIGUSR1: e-stop engaged", std::chrono::seconds(10)));
  std::string out;
  EXPECT_EQ(run_command("/usr/bin/rostopic echo -n 1 /station/estop_state", &out, 20), 0) << out;
  EXPECT_NE(out.find("data: True"), std::string::npos) << out;
  ASSERT_EQ(::kill(station.pid(), SIGTERM), 0);
  int status = -2;
  ASSERT_TRUE(station.wait_exit(std::chrono::seconds(20), &status));
  EXPECT_EQ(status, 0);
  EXPECT_TRUE(log_has(log, "zero motion goes out first", std::chrono::seconds(1)));
}

// Every exit of the window station sends zero motion first: mid-motion (an
// all-autonomous trial on vap-sim-robot, no joystick: no-joystick.yaml lets
// autonomy run without one), SIGTERM and then, on a second station, SIGINT end
// it with exit 0 (--help), and the last arm and base twists the robot
// received (`rostopic echo`) are zero, not the last motion.
TEST(StationExe, SigtermAndSigintMidMotionLeaveZeroAsTheLastCommand) {
  PrivateRosMaster master;
  ::setenv("QT_QPA_PLATFORM", "offscreen", 1);
  Child sim({VAP_SIM_ROBOT_EXE, "_seed:=3"}, test_log("station_exe_moving_sim"));
  ASSERT_TRUE(vap::test_support::topic_listed("/gripper/held", 20));
  for (const auto& [sig, name] : {std::pair{SIGTERM, "SIGTERM"}, std::pair{SIGINT, "SIGINT"}}) {
    SCOPED_TRACE(name);
    const std::string prefix = std::string("/tmp/vap-ros-test-logs/station_exe_moving_") + name;
    const std::string arm_log = prefix + "_arm.csv", base_log = prefix + "_base.csv", log = prefix + ".log";
    std::unique_ptr<Child> arm = record_twists("/arm/cmd_vel", arm_log);
    std::unique_ptr<Child> base = record_twists("/base/cmd_vel", base_log);
    std::remove(log.c_str());
    Child station({VAP_STATION_EXE, "--trials", "1", "--plan", "vap+:5", "--config",
                   VAP_RESOURCES_DIR "/teleop/no-joystick.yaml"},
                  log);
    ASSERT_TRUE(vap::test_support::wait_for(
        [&] {
          // Both recorders must be connected before the signal: under load
          // rostopic's subscriber to the base can connect seconds after the arm's.
          const std::vector<Twist> twists = twists_in(arm_log);
          return !twists.empty() && !is_zero(twists.back()) && !twists_in(base_log).empty();
        },
        std::chrono::seconds(90)))
        << read_text(log);
    ASSERT_EQ(::kill(station.pid(), sig), 0);
    int status = -2;
    ASSERT_TRUE(station.wait_exit(std::chrono::seconds(20), &status)) << read_text(log);
    EXPECT_EQ(status, 0) << read_text(log);
    std::this_thread::sleep_for(std::chrono::seconds(1));  // anything still in flight arrives
    arm.reset();
    base.reset();
    const std::vector<Twist> arm_twists = twists_in(arm_log), base_twists = twists_in(base_log);
    ASSERT_FALSE(arm_twists.empty());
    ASSERT_FALSE(base_twists.empty());
    EXPECT_TRUE(is_zero(arm_twists.back())) << "last arm twist " << describe(arm_twists.back());
    EXPECT_TRUE(is_zero(base_twists.back())) << "last base twist " << describe(base_twists.back());
    EXPECT_NE(read_text(log).find("zero motion goes out first"), std::string::npos) << read_text(log);
  }
}
