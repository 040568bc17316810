// vap-sim-robot over real ROS: each test starts its own
// roscore on a free port (ros_harness.hpp), runs the real executable and
// checks it with Debian's own ROS tools (rostopic, rosservice, rosparam).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ros_harness.hpp"
#include "sim/sim_world.hpp"

namespace vap::test_support {
namespace {

using namespace std::chrono_literals;

const std::string kExe = VAP_SIM_ROBOT_EXE;
const std::string kLogDir = "/tmp/vap-ros-test-logs";

std::string log_path(const std::string& name) {
  std::system(("mkdir -p " + kLogDir).c_str());
  return kLogDir + "/sim-robot-" + name + ".log";
}

std::string test_name() { return ::testing::UnitTest::GetInstance()->current_test_info()->name(); }

std::unique_ptr<Child> start_sim(std::vector<std::string> args = {}) {
  std::vector<std::string> argv{kExe};
  argv.insert(argv.end(), args.begin(), args.end());
  return std::make_unique<Child>(argv, log_path(test_name()));
}

// One message of `topic` as rostopic prints it (arrays elided); empty on timeout.
std::string echo_once(const std::string& topic, int timeout_s = 10) {
  std::string out;
  if (run_command("/usr/bin/rostopic echo -n 1 --noarr " + topic, &out, timeout_s) != 0) return "";
  return out;
}

// Waits (bounded) until the node publishes its pose.
bool wait_for_sim(Child& sim, std::chrono::seconds limit = 30s) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (!sim.running()) return false;
    if (!echo_once("/arm/pose", 5).empty()) return true;
    std::this_thread::sleep_for(200ms);
  }
  return false;
}

double field(const std::string& text, const std::string& name, std::size_t from = 0) {
  const std::size_t p = text.find(name + ": ", from);
  if (p == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + p + name.size() + 2, nullptr);
}

struct Pose {
  double t = std::nan(""), x = std::nan(""), y = std::nan(""), z = std::nan("");
};

Pose read_pose() {
  const std::string s = echo_once("/arm/pose");
  Pose p;
  if (s.empty()) return p;
  p.t = field(s, "secs") + 1e-9 * field(s, "nsecs");
  const std::size_t pos = s.find("position:");
  p.x = field(s, "x", pos);
  p.y = field(s, "y", pos);
  p.z = field(s, "z", pos);
  return p;
}

// `rostopic pub -r 20 /arm/cmd_vel` of `twist` (YAML) until the child stops.
std::unique_ptr<Child> publish_twist(const std::string& twist) {
  return std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/rostopic", "pub", "-r", "20", "/arm/cmd_vel", "geometry_msgs/Twist", twist},
      log_path(test_name() + "-pub"));
}

// The arm's pose once its x is more than `dx` from `from`'s (the publisher
// takes a moment to start), or the last pose read after 15 s.
Pose wait_moved(const Pose& from, double dx) {
  const auto deadline = std::chrono::steady_clock::now() + 15s;
  Pose p = read_pose();
  while (!(std::abs(p.x - from.x) > dx) && std::chrono::steady_clock::now() < deadline) p = read_pose();
  return p;
}

// The last rate rostopic hz printed for `topic` (table or single-topic form).
double last_rate(const std::string& hz_output, const std::string& topic) {
  double rate = std::nan("");
  std::istringstream in(hz_output);
  std::string line;
  bool single_topic_block = false;
  while (std::getline(in, line)) {
    if (line.rfind(topic + " ", 0) == 0) {
      rate = std::strtod(line.c_str() + topic.size(), nullptr);
    } else if (line.find("subscribed to [" + topic + "]") != std::string::npos) {
      single_topic_block = true;
    } else if (single_topic_block && line.find("average rate:") != std::string::npos) {
      rate = std::strtod(line.c_str() + line.find(':') + 1, nullptr);
    }
  }
  return rate;
}

TEST(SimRobot, PublishesColourAndDepthAtThirtyHz) {
  PrivateRosMaster master;
  auto sim = start_sim();
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());

  std::string out;
  run_command(
      "env PYTHONUNBUFFERED=1 /usr/bin/rostopic hz -w 100 /camera/color/image_raw /camera/depth/image_raw "
      "/camera/color/camera_info",
      &out, 8);
  const double color = last_rate(out, "/camera/color/image_raw");
  const double depth = last_rate(out, "/camera/depth/image_raw");
  const double info = last_rate(out, "/camera/color/camera_info");
  std::printf("measured rates: colour %.2f Hz, depth %.2f Hz, camera_info %.2f Hz\n", color, depth, info);
  EXPECT_GE(color, 25.0) << out;
  EXPECT_LE(color, 35.0) << out;
  EXPECT_GE(depth, 25.0) << out;
  EXPECT_LE(depth, 35.0) << out;
  EXPECT_GE(info, 25.0) << out;
  EXPECT_LE(info, 35.0) << out;

  const std::string c = echo_once("/camera/color/image_raw");
  EXPECT_NE(c.find("encoding: \"bgr8\""), std::string::npos) << c;
  EXPECT_EQ(field(c, "height"), 480.0);
  EXPECT_EQ(field(c, "width"), 640.0);
  EXPECT_EQ(field(c, "step"), 640.0 * 3);
  EXPECT_NE(c.find("length: 921600"), std::string::npos) << c;
  EXPECT_NE(c.find("frame_id: \"camera_color_optical_frame\""), std::string::npos) << c;
  const std::string d = echo_once("/camera/depth/image_raw");
  EXPECT_NE(d.find("encoding: \"16UC1\""), std::string::npos) << d;
  EXPECT_EQ(field(d, "height"), 480.0);
  EXPECT_EQ(field(d, "width"), 640.0);
  EXPECT_EQ(field(d, "step"), 640.0 * 2);
  EXPECT_EQ(field(d, "is_bigendian"), 0.0);
  EXPECT_NE(d.find("length: 614400"), std::string::npos) << d;
  std::string info_text;
  ASSERT_EQ(run_command("/usr/bin/rostopic echo -n 1 /camera/color/camera_info", &info_text, 10), 0);
  EXPECT_EQ(field(info_text, "width"), 640.0);
  EXPECT_EQ(field(info_text, "height"), 480.0);
  EXPECT_NE(info_text.find("K: [615.0, 0.0, 320.0, 0.0, 615.0, 240.0, 0.0, 0.0, 1.0]"), std::string::npos) << info_text;
  EXPECT_TRUE(sim->running());
}

TEST(SimRobot, ArmTwistMovesThePoseByTheIntegratedAmount) {
  PrivateRosMaster master;
  auto sim = start_sim();
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  const Pose start = read_pose();
  ASSERT_FALSE(std::isnan(start.x));

  // Camera frame at roll 0: +x image right = world +x, +y image down = world -y.
  const double vx = 0.05, vy = 0.02;
  auto pub = publish_twist("{linear: {x: " + std::to_string(vx) + ", y: " + std::to_string(vy) + "}}");
  const Pose a = wait_moved(start, 1e-4);
  ASSERT_GT(std::abs(a.x - start.x), 1e-4) << "the arm did not move";
  std::this_thread::sleep_for(2s);
  const Pose b = read_pose();
  pub->stop();
  const double dt = b.t - a.t;
  ASSERT_GT(dt, 1.5);
  const double dx = b.x - a.x, dy = b.y - a.y;
  std::printf("moved dx %.4f m, dy %.4f m in %.3f s (expected %.4f, %.4f)\n", dx, dy, dt, vx * dt, -vy * dt);
  EXPECT_NEAR(dx, vx * dt, 0.1 * vx * dt);
  EXPECT_NEAR(dy, -vy * dt, 0.1 * vy * dt);
  EXPECT_NEAR(b.z, start.z, 1e-9);

  // Without new commands the watchdog stops the arm within 0.5 s.
  std::this_thread::sleep_for(1500ms);
  const Pose c = read_pose();
  std::this_thread::sleep_for(500ms);
  const Pose d = read_pose();
  EXPECT_GT(d.t, c.t);
  EXPECT_EQ(c.x, d.x);
  EXPECT_EQ(c.y, d.y);
}

TEST(SimRobot, ResetServiceLoadsANewSeededScene) {
  PrivateRosMaster master;
  auto sim = start_sim({"_seed:=1"});
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  const Pose first = read_pose();
  std::string out;
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
  EXPECT_NE(out.find("success: True"), std::string::npos) << out;
  EXPECT_NE(out.find("scene seed 2"), std::string::npos) << out;
  // Scenes differ in their imaging height: the arm starts elsewhere.
  std::this_thread::sleep_for(200ms);
  const Pose second = read_pose();
  EXPECT_GT(std::abs(second.z - first.z), 1e-3) << first.z << " vs " << second.z;
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
  EXPECT_NE(out.find("scene seed 3"), std::string::npos) << out;
  EXPECT_TRUE(sim->running());
}

// ~next_scene_seed: the next reset's scene is SimWorld::reset(that seed)
// (vap-study's ROS rig asks for each trial's scene so), the parameter is
// used once, and a value that is not a seed is refused by name.
TEST(SimRobot, ResetTakesTheSeedAskedForInNextSceneSeed) {
  PrivateRosMaster master;
  auto sim = start_sim({"_seed:=1"});
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  const std::uint64_t seed = 12345678901234567890ull;  // beyond an XML-RPC integer: given as a string
  std::string out;
  ASSERT_EQ(
      run_command("/usr/bin/rosparam set /vap_sim_robot/next_scene_seed \"'" + std::to_string(seed) + "'\"", &out, 15),
      0)
      << out;
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
  EXPECT_NE(out.find("success: True"), std::string::npos) << out;
  EXPECT_NE(out.find("scene seed " + std::to_string(seed) + ":"), std::string::npos) << out;
  // The scene is the world's of that seed: the arm starts at its imaging pose.
  sim::SimWorld world;
  world.reset(seed);
  std::this_thread::sleep_for(200ms);
  EXPECT_NEAR(read_pose().z, world.arm_pose().z_m, 1e-9);
  EXPECT_NE(run_command("/usr/bin/rosparam get /vap_sim_robot/next_scene_seed", &out, 15), 0) << "not deleted: " << out;

  // Without it, the seed counts on from ~seed (1 + resets so far + 1).
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
  EXPECT_NE(out.find("scene seed 3:"), std::string::npos) << out;

  ASSERT_EQ(run_command("/usr/bin/rosparam set /vap_sim_robot/next_scene_seed \"'x7'\"", &out, 15), 0) << out;
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
  EXPECT_NE(out.find("success: False"), std::string::npos) << out;
  EXPECT_NE(out.find("/vap_sim_robot/next_scene_seed: must be a seed"), std::string::npos) << out;
  EXPECT_TRUE(sim->running());
}

// sim/home_arm, the reset move after a hard fault: the gripper opens and the
// arm is back at the scene's imaging pose when the reply comes, after
// ~home_move_s of the node's time.
TEST(SimRobot, HomeArmOpensTheGripperAndCarriesTheArmToTheImagingPose) {
  PrivateRosMaster master;
  auto sim = start_sim();
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  const Pose home = read_pose();
  std::string out;
  ASSERT_EQ(run_command("/usr/bin/rostopic pub -1 /gripper/command std_msgs/Bool true", &out, 15), 0) << out;
  auto pub = publish_twist("{linear: {x: 0.05, y: 0.05}, angular: {z: 0.3}}");
  wait_moved(home, 0.02);
  pub->stop();
  const Pose moved = read_pose();
  ASSERT_GT(std::abs(moved.x - home.x), 0.02) << "the arm did not move";
  EXPECT_NE(echo_once("/gripper/state").find("data: True"), std::string::npos);

  ASSERT_EQ(run_command("/usr/bin/rosparam set /vap_sim_robot/home_move_s 1.5", &out, 15), 0) << out;
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/home_arm", &out, 30), 0) << out;
  EXPECT_NE(out.find("success: True"), std::string::npos) << out;
  EXPECT_NE(out.find("arm at the imaging pose after 1.5 s, gripper open"), std::string::npos) << out;
  const Pose back = read_pose();
  EXPECT_NEAR(back.x, home.x, 1e-9);
  EXPECT_NEAR(back.y, home.y, 1e-9);
  EXPECT_NEAR(back.z, home.z, 1e-9);
  EXPECT_GE(back.t - moved.t, 1.5);  // the move took its time in the node's clock
  EXPECT_NE(echo_once("/gripper/state").find("data: False"), std::string::npos);
  EXPECT_TRUE(sim->running());
}

TEST(SimRobot, GripperClosesAndReportsWhatItHolds) {
  PrivateRosMaster master;
  auto sim = start_sim();
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  EXPECT_NE(echo_once("/gripper/state").find("data: False"), std::string::npos);
  EXPECT_NE(echo_once("/gripper/held").find("data: -1"), std::string::npos);
  std::string out;
  ASSERT_EQ(run_command("/usr/bin/rostopic pub -1 /gripper/command std_msgs/Bool true", &out, 15), 0) << out;
  EXPECT_NE(echo_once("/gripper/state").find("data: True"), std::string::npos);
  // Closed high above the table: nothing held, a failed grasp reported.
  EXPECT_NE(echo_once("/gripper/held").find("data: -1"), std::string::npos);
  std::string faults;
  run_command("/usr/bin/rostopic echo -n 1 /robot/faults", &faults, 10);  // latched: the last array
  EXPECT_NE(faults.find("vap_sim_robot/"), std::string::npos) << faults;
}

TEST(SimRobot, PushingIntoTheTableIsPublishedAsAFault) {
  PrivateRosMaster master;
  auto sim = start_sim();
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  // Down (+z along the optical axis) at 0.3 m/s: the table or an object within ~1.5 s.
  Child pub({"/usr/bin/rostopic", "pub", "-r", "20", "/arm/cmd_vel", "geometry_msgs/Twist", "{linear: {z: 0.3}}"},
            log_path(test_name() + "-pub"));
  std::string out;
  run_command("env PYTHONUNBUFFERED=1 /usr/bin/rostopic echo /robot/faults", &out, 8);
  const Pose p = read_pose();
  pub.stop();
  EXPECT_NE(out.find("name: \"vap_sim_robot/collision\""), std::string::npos) << out;
  EXPECT_NE(out.find("level: 2"), std::string::npos) << out;  // ERROR
  EXPECT_GE(p.z, 0.0);
  EXPECT_LT(p.z, 0.15);  // stopped on a surface, not below the table
  std::this_thread::sleep_for(1s);
  EXPECT_NEAR(read_pose().z, p.z, 1e-9);
}

TEST(SimRobot, SimulatedTimeRunsFasterThanRealTime) {
  PrivateRosMaster master;
  ASSERT_EQ(run_command("/usr/bin/rosparam set /use_sim_time true"), 0);
  auto sim = start_sim({"_real_time_factor:=2.0"});
  ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
  auto clock_now = [] {
    std::string s;
    run_command("/usr/bin/rostopic echo -n 1 /clock", &s, 10);
    return field(s, "secs") + 1e-9 * field(s, "nsecs");
  };
  const auto w0 = std::chrono::steady_clock::now();
  const double s0 = clock_now();
  std::this_thread::sleep_for(4s);
  const auto w1 = std::chrono::steady_clock::now();
  const double s1 = clock_now();
  const double wall = std::chrono::duration<double>(w1 - w0).count();
  const double factor = (s1 - s0) / wall;
  std::printf("simulated %.3f s in %.3f s of wall time: x%.2f\n", s1 - s0, wall, factor);
  // Faster than real time, never faster than asked. Not closer: on a loaded
  // 2-core machine the renderer can hold the simulation below x2, and each
  // reading includes a rostopic start-up.
  EXPECT_GT(factor, 1.2);
  EXPECT_LT(factor, 2.4);
  // Stamps follow the simulated clock: a pose read between two /clock readings
  // is stamped between them (each reading takes a rostopic start-up, so the
  // bracket is seconds wide, but wall time is already far behind).
  const double before = clock_now();
  const Pose p = read_pose();
  const double after = clock_now();
  EXPECT_GE(p.t, before - 0.1);
  EXPECT_LE(p.t, after + 0.1);
}

TEST(SimRobot, LaunchFileStartsTheNodeWithItsArguments) {
  PrivateRosMaster master;
  // The build's ROS package (app/CMakeLists.txt): <build>/ros/vap_station.
  const std::string build_dir = kExe.substr(0, kExe.rfind("/app/"));
  ::setenv("ROS_PACKAGE_PATH", (build_dir + "/ros").c_str(), 1);
  Child launch(
      {"/usr/bin/roslaunch", std::string(VAP_RESOURCES_DIR) + "/launch/sim_robot.launch", "seed:=3", "cluttered:=true"},
      log_path(test_name()));
  ASSERT_TRUE(wait_for_sim(launch)) << "see " << log_path(test_name());
  std::string out;
  ASSERT_EQ(run_command("/usr/bin/rosparam get /vap_sim_robot/seed", &out), 0) << out;
  EXPECT_EQ(std::strtol(out.c_str(), nullptr, 10), 3) << out;
  ASSERT_EQ(run_command("/usr/bin/rosparam get /vap_sim_robot/cluttered", &out), 0) << out;
  EXPECT_NE(out.find("true"), std::string::npos) << out;
  ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
  EXPECT_NE(out.find("scene seed 4"), std::string::npos) << out;
  EXPECT_NE(out.find("(cluttered)"), std::string::npos) << out;
}

// Runs the executable to completion (bounded); its exit status and output.
int run_sim_command(const std::string& args, std::string* out) { return run_command(kExe + " " + args, out, 20); }

TEST(SimRobot, BadArgumentsExitTwoAndHelpIsTrue) {
  std::string out;
  EXPECT_EQ(run_sim_command("--bogus", &out), 2) << out;
  EXPECT_NE(out.find("unknown argument"), std::string::npos) << out;
  EXPECT_EQ(run_sim_command("--master-timeout nope", &out), 2) << out;
  EXPECT_EQ(run_sim_command("--help", &out), 0) << out;
  for (const char* word :
       {"camera/color/image_raw", "camera/depth/image_raw", "arm/cmd_vel", "gripper/command", "sim/reset", "~seed",
        "~cluttered", "~rate_hz", "~physics_hz", "~real_time_factor", "~profile", "~profiles_file", "Exit status"})
    EXPECT_NE(out.find(word), std::string::npos) << word;

  // No master: a clear runtime failure naming ROS_MASTER_URI.
  const std::string saved = std::getenv("ROS_MASTER_URI") != nullptr ? std::getenv("ROS_MASTER_URI") : "";
  ::setenv("ROS_MASTER_URI", ("http://127.0.0.1:" + std::to_string(free_port())).c_str(), 1);
  EXPECT_EQ(run_sim_command("--master-timeout 1", &out), 1) << out;
  EXPECT_NE(out.find("ROS_MASTER_URI"), std::string::npos) << out;
  ::setenv("ROS_MASTER_URI", saved.c_str(), 1);

  // Bad parameter values, with a master.
  PrivateRosMaster master;
  EXPECT_EQ(run_sim_command("_rate_hz:=-5", &out), 2) << out;
  EXPECT_NE(out.find("rate_hz"), std::string::npos) << out;
  EXPECT_EQ(run_sim_command("_cluttered:=maybe", &out), 2) << out;
  EXPECT_EQ(run_sim_command("_seed:=-1", &out), 2) << out;
  EXPECT_EQ(run_sim_command("_real_time_factor:=3", &out), 2) << out;  // needs /use_sim_time
}

// _profile:=NAME loads a bundled scene profile (resources/sim/scene-profiles.yaml);
// an unknown name or a bad file is a parameter error (exit 2) that says why.
TEST(SimRobot, ProfileParameterSelectsASceneProfile) {
  PrivateRosMaster master;
  {
    auto sim = start_sim({"_profile:=cluttered", "_seed:=5"});
    ASSERT_TRUE(wait_for_sim(*sim)) << "see " << log_path(test_name());
    std::string out;
    ASSERT_EQ(run_command("/usr/bin/rosservice call /sim/reset", &out, 15), 0) << out;
    EXPECT_NE(out.find("scene seed 6"), std::string::npos) << out;
    EXPECT_NE(out.find("(cluttered)"), std::string::npos) << out;  // the profile's generator
  }
  std::string out;
  EXPECT_EQ(run_sim_command("_profile:=foggy", &out), 2) << out;
  EXPECT_NE(out.find("foggy: no such profile"), std::string::npos) << out;
  EXPECT_NE(out.find("uncluttered"), std::string::npos) << out;
  const std::string bad = ::testing::TempDir() + "bad-profiles.yaml";
  std::ofstream(bad)
      << "format: vap-scene-profiles/1\nprofiles:\n  - name: x\n    actuation: {command_latency_s: -1}\n";
  EXPECT_EQ(run_sim_command("_profile:=x _profiles_file:=" + bad, &out), 2) << out;
  EXPECT_NE(out.find(bad + ":4: profiles.x.actuation.command_latency_s"), std::string::npos) << out;
}

TEST(SimRobot, ExitsCleanlyOnSigintAndSigterm) {
  PrivateRosMaster master;
  for (int sig : {SIGINT, SIGTERM}) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      if (std::freopen(log_path(test_name()).c_str(), "a", stdout) == nullptr) std::_Exit(126);
      if (std::freopen(log_path(test_name()).c_str(), "a", stderr) == nullptr) std::_Exit(126);
      ::execl(kExe.c_str(), kExe.c_str(), static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    // Up once it publishes.
    bool up = false;
    for (int i = 0; i < 60 && !up; ++i) up = !echo_once("/arm/pose", 5).empty();
    EXPECT_TRUE(up);
    ::kill(pid, sig);
    int status = 0;
    const auto deadline = std::chrono::steady_clock::now() + 10s;
    pid_t r = 0;
    while ((r = ::waitpid(pid, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(20ms);
    if (r == 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "no exit within 10 s of signal " << sig;
      continue;
    }
    EXPECT_TRUE(WIFEXITED(status)) << "signal " << sig;
    EXPECT_EQ(WEXITSTATUS(status), 0) << "signal " << sig;
  }
}

}  // namespace
}  // namespace vap::test_support
