// The station core over real ROS: each test starts its own roscore on a free
// port (ros_harness.hpp) and talks to the station with real ROS clients
// (`rostopic pub`, `rostopic echo`); the joystick is an SDL virtual joystick
// driven by this process, so the StationCore runs in-process. A subscriber of
// this process on arm/cmd_vel stands in for the robot (the link is up only
// while someone listens).
//
// roscpp allows one ros::init per process and no restart after
// ros::shutdown, so each test needs a process of its own: CTest runs every
// test separately (gtest_discover_tests); run directly, the second ROS test
// of a process skips.
#include "link/ros_link.hpp"

#include <SDL.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Bool.h>

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "../teleop/virtual_stick.hpp"
#include "core/station_core.hpp"
#include "ros_harness.hpp"
#include "vision/tabletop_renderer.hpp"

using namespace std::chrono_literals;
using vap::app::StationCore;
using vap::app::StationCoreConfig;
using vap::teleop::ControlMode;
using vap::teleop::test_support::VirtualStick;
using vap::test_support::Child;
using vap::test_support::PrivateRosMaster;
using vap::test_support::rostopic_pub;
using vap::test_support::rostopic_pub_once;
using vap::test_support::run_command;
using vap::test_support::test_log;
using vap::test_support::wait_for;

namespace {

const char* const kGoodColor =
    "{header: {stamp: now}, height: 2, width: 2, encoding: bgr8, step: 6, data: [1,2,3,4,5,6,7,8,9,10,11,12]}";

// linear.x of one message seen by `rostopic echo -n 1 arm/cmd_vel`; NaN on failure.
double echo_arm_vx(std::string* raw = nullptr) {
  std::string out;
  const int rc = run_command("/usr/bin/rostopic echo -n 1 arm/cmd_vel", &out, 15);
  if (raw != nullptr) *raw = out;
  std::smatch m;
  static const std::regex re(R"(linear:\s*\n\s*x:\s*([-0-9.eE+]+))");
  if (rc != 0 || !std::regex_search(out, m, re)) return std::nan("");
  return std::stod(m[1]);
}

// The `data:` of one std_msgs/Bool seen by `rostopic echo -n 1 TOPIC`
// ("True", "False"; "" on failure).
std::string echo_bool(const std::string& topic, std::string* raw = nullptr) {
  std::string out;
  const int rc = run_command("/usr/bin/rostopic echo -n 1 " + topic, &out, 15);
  if (raw != nullptr) *raw = out;
  std::smatch m;
  static const std::regex re(R"(data:\s*(True|False))");
  if (rc != 0 || !std::regex_search(out, m, re)) return {};
  return m[1];
}

struct StationFixture : ::testing::Test {
  void SetUp() override {
    if (ros::isInitialized())
      GTEST_SKIP() << "roscpp was already initialised in this process: run each test alone (ctest)";
    SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
    ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_JOYSTICK), 0) << SDL_GetError();
    sdl_ = true;
    if (SDL_NumJoysticks() != 0) GTEST_SKIP() << "a real joystick is attached; these tests need none";
    master_ = std::make_unique<PrivateRosMaster>();
  }
  void TearDown() override {
    robot_.shutdown();
    core_.reset();
    stick_.reset();
    children_.clear();
    master_.reset();
    if (sdl_) SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
  }

  // The station with a virtual stick, a colour stream from `rostopic pub`
  // and a robot (a subscriber on arm/cmd_vel).
  void start_station(bool with_stick = true, bool with_color = true, bool with_robot = true) {
    if (with_stick) stick_ = std::make_unique<VirtualStick>("VAP Station Stick", 0x1234, 0x0051);
    StationCoreConfig config;
    config.mapping = vap::teleop::load_mapping(VAP_RESOURCES_DIR "/teleop/joystick.yaml");
    core_ = std::make_unique<StationCore>(config, vap::app::ros_link_factory(vap::app::LinkConfig{}));
    if (with_color) children_.push_back(rostopic_pub("camera/color/image_raw", "sensor_msgs/Image", kGoodColor));
    if (with_robot) start_robot();
  }
  void start_robot() {
    ASSERT_TRUE(wait_for([&] { return core_->status().link.ros_started; }, 20s));
    ros::NodeHandle nh;
    const boost::function<void(const geometry_msgs::TwistConstPtr&)> listen = [](const geometry_msgs::TwistConstPtr&) {
    };
    robot_ = nh.subscribe<geometry_msgs::Twist>("arm/cmd_vel", 10, listen);
  }
  // Waits until the control loop has run `n` more ticks.
  bool ticks_pass(std::uint64_t n) {
    const std::uint64_t from = core_->status().control.ticks;
    return wait_for([&] { return core_->status().control.ticks >= from + n; }, 5s);
  }

  void enter_arm_xy() {
    const auto& mapping = core_->joystick().mapping();
    ASSERT_TRUE(wait_for([&] { return core_->status().control.joystick.connected; }, 5s));
    std::this_thread::sleep_for(100ms);  // the loop sees the stick at centre
    stick_->button(mapping.buttons.mode_cycle, true);
    ASSERT_TRUE(wait_for([&] { return core_->status().control.mode == ControlMode::kArmXY; }, 3s));
    stick_->button(mapping.buttons.mode_cycle, false);
  }
  void push_right(bool on) { stick_->axis(core_->joystick().mapping().x.index, on ? Sint16{32767} : Sint16{0}); }

  bool sdl_ = false;
  std::unique_ptr<PrivateRosMaster> master_;
  std::unique_ptr<VirtualStick> stick_;
  std::unique_ptr<StationCore> core_;
  ros::Subscriber robot_;
  std::vector<std::unique_ptr<Child>> children_;
};

}  // namespace

// (a) Stick pushed in arm XY -> the Twist on arm/cmd_vel seen by `rostopic
// echo`; released -> zero.
TEST_F(StationFixture, RosLinkVirtualJoystickTwistOnArmCmdVel) {
  start_station();
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
  enter_arm_xy();
  push_right(true);
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.vx > 0.0; }, 3s));
  std::string raw;
  EXPECT_NEAR(echo_arm_vx(&raw), 0.10, 1e-9) << raw;  // ManualSpeeds::arm_xy_mps at full deflection
  push_right(false);
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.is_zero(); }, 3s));
  EXPECT_EQ(echo_arm_vx(&raw), 0.0) << raw;
}

// (b) The master killed mid-run: link down, commands zero; the master back on
// the same port: the station re-registers by itself and, once the stick has
// been centred and pushed again, commands flow again (to a new `rostopic
// echo`), over the colour stream that survived.
TEST_F(StationFixture, RosLinkMasterRestartReconnects) {
  start_station();
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
  enter_arm_xy();
  push_right(true);
  std::string raw;
  ASSERT_NEAR(echo_arm_vx(&raw), 0.10, 1e-9) << raw;

  master_->stop();
  ASSERT_TRUE(wait_for([&] { return !core_->status().link.link_up; }, 5s));
  ASSERT_TRUE(wait_for(
      [&] {
        const auto s = core_->status();
        return s.control.last.arm.is_zero() && (s.control.last.zero_reasons & vap::teleop::kZeroLinkDown) != 0;
      },
      3s));
  const auto down = core_->status().link;
  EXPECT_FALSE(down.master_up);
  EXPECT_NE(down.down_reason.find("master"), std::string::npos) << down.down_reason;

  master_->start();  // same port
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
  EXPECT_GE(core_->status().link.reconnections, 1u);
  // The held stick moves nothing until it has been back at centre (the re-arm
  // rule after a stop, safety.hpp).
  ASSERT_TRUE(ticks_pass(5));
  EXPECT_TRUE(core_->status().control.last.arm.is_zero());
  push_right(false);
  ASSERT_TRUE(ticks_pass(3));
  push_right(true);
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.vx > 0.0; }, 3s));
  EXPECT_NEAR(echo_arm_vx(&raw), 0.10, 1e-9) << raw;  // a new subscriber finds the station
  std::string state;
  ASSERT_EQ(run_command("/usr/bin/rostopic echo -n 1 station/state", &state, 15), 0) << state;
  EXPECT_NE(state.find("link_up\\\":true"), std::string::npos) << state;
}

// (c) Bad images from `rostopic pub`: counted per reason, dropped, reported in
// /diagnostics; the station keeps running on the good stream.
TEST_F(StationFixture, RosLinkBadImagesCountedAndDropped) {
  start_station(/*with_stick=*/false);
  children_.push_back(rostopic_pub("camera/color/camera_info", "sensor_msgs/CameraInfo",
                                   "{header: {stamp: now}, height: 2, width: 2, K: [1, 0, 1, 0, 1, 1, 0, 0, 1]}", "2"));
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;

  // Diagnostics, seen by a subscriber of this process.
  std::mutex diag_mutex;
  std::map<std::string, std::string> drop_values;
  ros::NodeHandle nh;
  ros::Subscriber diag = nh.subscribe<diagnostic_msgs::DiagnosticArray>(
      "/diagnostics", 10, [&](const diagnostic_msgs::DiagnosticArrayConstPtr& m) {
        std::lock_guard<std::mutex> lock(diag_mutex);
        for (const auto& s : m->status) {
          if (s.name != "vap_station: dropped frames") continue;
          for (const auto& kv : s.values) drop_values[kv.key] = kv.value;
        }
      });

  const std::string img = "sensor_msgs/Image";
  children_.push_back(
      rostopic_pub("camera/color/image_raw", img,
                   "{header: {stamp: now}, height: 2, width: 2, encoding: mono8, step: 2, data: [1,2,3,4]}", "5"));
  children_.push_back(rostopic_pub("camera/color/image_raw", img,
                                   "{header: {stamp: now}, height: 0, width: 0, encoding: bgr8, step: 0, data: []}",
                                   "5"));
  children_.push_back(
      rostopic_pub("camera/color/image_raw", img,
                   "{header: {stamp: now}, height: 2, width: 2, encoding: bgr8, step: 6, data: [1,2,3,4,5,6]}", "5"));
  children_.push_back(rostopic_pub(
      "camera/color/image_raw", img,
      "{header: {stamp: now}, height: 1, width: 3, encoding: rgb8, step: 9, data: [1,2,3,4,5,6,7,8,9]}", "5"));
  children_.push_back(rostopic_pub("camera/color/image_raw", img,
                                   "{header: {stamp: {secs: 100, nsecs: 0}}, height: 2, width: 2, encoding: bgr8, "
                                   "step: 6, data: [1,2,3,4,5,6,7,8,9,10,11,12]}",
                                   "5"));
  children_.push_back(rostopic_pub("camera/depth/image_raw", img,
                                   "{header: {stamp: now}, height: 1, width: 1, encoding: 16UC1, step: 2, data: [1,2]}",
                                   "5"));

  const auto all_counted = [&] {
    const auto d = core_->status().link.drops;
    return d.unsupported_encoding > 0 && d.empty_data > 0 && d.bad_data_size > 0 && d.wrong_size > 0 &&
           d.stale_stamp > 0 && d.depth_size_mismatch > 0;
  };
  ASSERT_TRUE(wait_for(all_counted, 45s))
      << "drops: enc " << core_->status().link.drops.unsupported_encoding << " empty "
      << core_->status().link.drops.empty_data << " data " << core_->status().link.drops.bad_data_size << " size "
      << core_->status().link.drops.wrong_size << " stale " << core_->status().link.drops.stale_stamp << " depth "
      << core_->status().link.drops.depth_size_mismatch;
  const auto s = core_->status();
  EXPECT_TRUE(s.link.link_up) << s.link.down_reason;  // the good stream still counts
  EXPECT_EQ(s.link.depth_frames, 0u);                 // every depth frame was bad
  EXPECT_EQ(s.link.drops.conversion_error, 0u);
  const auto frames = s.link.color_frames;
  EXPECT_TRUE(wait_for([&] { return core_->status().link.color_frames > frames + 3; }, 5s));  // still accepting
  EXPECT_EQ(core_->status().vision.errors, 0u);
  ASSERT_TRUE(wait_for(
      [&] {
        std::lock_guard<std::mutex> lock(diag_mutex);
        return drop_values.count("depth_size_mismatch") && drop_values["depth_size_mismatch"] != "0" &&
               drop_values["unsupported_encoding"] != "0" && drop_values["stale_stamp"] != "0";
      },
      10s));
}

// Rendered tabletop frames (colour + aligned 16UC1 depth, equal stamps) from
// a roscpp publisher: paired, posted, and the vision worker finds the objects.
TEST_F(StationFixture, RosLinkRenderedFramesReachVision) {
  start_station(/*with_stick=*/false, /*with_color=*/false);
  ASSERT_TRUE(wait_for([&] { return core_->status().link.ros_started; }, 20s));
  const vap::vision::TabletopRenderer renderer;
  const vap::vision::TabletopScene scene = vap::vision::make_uncluttered_scene(3);
  const vap::vision::TabletopFrame frame = renderer.render(scene);
  ros::NodeHandle nh;
  ros::Publisher color = nh.advertise<sensor_msgs::Image>("camera/color/image_raw", 2);
  ros::Publisher depth = nh.advertise<sensor_msgs::Image>("camera/depth/image_raw", 2);
  ros::Publisher info = nh.advertise<sensor_msgs::CameraInfo>("camera/color/camera_info", 1, true);
  sensor_msgs::CameraInfo ci;
  ci.width = static_cast<uint32_t>(frame.color.cols);
  ci.height = static_cast<uint32_t>(frame.color.rows);
  info.publish(ci);
  auto to_msg = [](const cv::Mat& m, const std::string& enc, const ros::Time& t) {
    sensor_msgs::Image im;
    im.header.stamp = t;
    im.height = static_cast<uint32_t>(m.rows);
    im.width = static_cast<uint32_t>(m.cols);
    im.encoding = enc;
    im.step = static_cast<uint32_t>(m.cols * m.elemSize());
    im.data.assign(m.data, m.data + m.total() * m.elemSize());
    return im;
  };
  const auto done = [&] {
    const auto s = core_->status();
    return s.link.posted_with_depth >= 3 && s.vision.processed >= 3 && s.vision.used_depth && s.link.link_up;
  };
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    const ros::Time t = ros::Time::now();
    color.publish(to_msg(frame.color, "bgr8", t));
    depth.publish(to_msg(frame.depth, "16UC1", t));
    std::this_thread::sleep_for(100ms);
  }
  const auto s = core_->status();
  ASSERT_TRUE(done()) << "posted with depth " << s.link.posted_with_depth << ", processed " << s.vision.processed
                      << ", link " << s.link.down_reason;
  EXPECT_EQ(s.link.drops.total(), 0u);
  EXPECT_GE(s.vision.objects, 4u);
  EXPECT_TRUE(s.vision.nearest_centroid_px.has_value());
  EXPECT_TRUE(s.link.link_up) << s.link.down_reason;
}

// The config's validation names the key (no ROS needed).
TEST(RosLinkConfig, DefaultsValidAndBadValuesNamed) {
  EXPECT_NO_THROW(vap::app::LinkConfig{}.validate());
  vap::app::LinkConfig c;
  c.color_stale_s = 0.0;
  try {
    c.validate();
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("color_stale_s"), std::string::npos) << e.what();
  }
  c = {};
  c.topics.arm_cmd_vel.clear();
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = {};
  c.image_queue_size = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = {};
  EXPECT_EQ(c.max_image_width, 4096);
  EXPECT_EQ(c.max_image_height, 4096);
  c.max_image_width = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = {};
  c.robot_node.clear();
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = {};
  c.topics.estop.clear();
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

// rgb8 colour and 32FC1 (metres) depth are accepted and paired too.
TEST_F(StationFixture, RosLinkRgb8And32FC1Accepted) {
  start_station(/*with_stick=*/false, /*with_color=*/false);
  ASSERT_TRUE(wait_for([&] { return core_->status().link.ros_started; }, 20s));
  ros::NodeHandle nh;
  ros::Publisher color = nh.advertise<sensor_msgs::Image>("camera/color/image_raw", 2);
  ros::Publisher depth = nh.advertise<sensor_msgs::Image>("camera/depth/image_raw", 2);
  const cv::Mat rgb(48, 64, CV_8UC3, cv::Scalar(30, 20, 10));
  const cv::Mat metres(48, 64, CV_32FC1, cv::Scalar(0.5));
  auto to_msg = [](const cv::Mat& m, const std::string& enc, const ros::Time& t) {
    sensor_msgs::Image im;
    im.header.stamp = t;
    im.height = static_cast<uint32_t>(m.rows);
    im.width = static_cast<uint32_t>(m.cols);
    im.encoding = enc;
    im.step = static_cast<uint32_t>(m.cols * m.elemSize());
    im.data.assign(m.data, m.data + m.total() * m.elemSize());
    return im;
  };
  const auto done = [&] { return core_->status().link.posted_with_depth >= 3; };
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    const ros::Time t = ros::Time::now();
    color.publish(to_msg(rgb, "rgb8", t));
    depth.publish(to_msg(metres, "32FC1", t));
    std::this_thread::sleep_for(100ms);
  }
  const auto s = core_->status();
  EXPECT_TRUE(done()) << "posted with depth " << s.link.posted_with_depth;
  EXPECT_EQ(s.link.drops.total(), 0u);
  EXPECT_GT(s.link.depth_frames, 0u);
  EXPECT_TRUE(wait_for([&] { return core_->status().vision.processed > 0; }, 5s));
  EXPECT_EQ(core_->status().vision.errors, 0u) << core_->status().vision.last_error;
}

// The robot's camera going away (master still up): link down with the reason,
// commands zero; the camera back: link up, but the stick still held does not
// move the robot (thesis §4.1.16's operator stays in charge: nothing moves by
// itself after a stop) until it has been seen at centre; pushed again, it
// moves.
TEST_F(StationFixture, RosLinkCameraLossAndReturn) {
  start_station();
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
  enter_arm_xy();
  push_right(true);
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.vx > 0.0; }, 3s));

  children_.clear();  // the colour publisher stops
  ASSERT_TRUE(wait_for([&] { return !core_->status().link.link_up; }, 5s));
  const auto down = core_->status();
  EXPECT_TRUE(down.link.master_up);
  EXPECT_NE(down.link.down_reason.find("no colour frame"), std::string::npos) << down.link.down_reason;
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.is_zero(); }, 3s));
  std::string raw;
  EXPECT_EQ(echo_arm_vx(&raw), 0.0) << raw;

  children_.push_back(rostopic_pub("camera/color/image_raw", "sensor_msgs/Image", kGoodColor));
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
  ASSERT_TRUE(ticks_pass(10));
  const auto back = core_->status().control;
  EXPECT_TRUE(back.link_up);
  EXPECT_TRUE(back.last.arm.is_zero());
  EXPECT_NE(back.last.zero_reasons & vap::teleop::kZeroAwaitingCentre, 0u) << back.last.zero_reasons;
  EXPECT_EQ(echo_arm_vx(&raw), 0.0) << raw;

  push_right(false);
  ASSERT_TRUE(ticks_pass(3));
  push_right(true);
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.vx > 0.0; }, 3s));
  EXPECT_NEAR(echo_arm_vx(&raw), 0.10, 1e-9) << raw;
}

// station/estop from `rostopic pub` (any node, outside the station): true
// engages the e-stop at the control loop's next tick (zero twists on the
// wire, the gripper button ignored), station/estop_state says true (latched:
// a late `rostopic echo` gets it); false does not reset it.
TEST_F(StationFixture, RosLinkEstopTopicEngagesAndFalseDoesNotReset) {
  start_station();
  ASSERT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
  std::string raw;
  EXPECT_EQ(echo_bool("station/estop_state", &raw), "False") << raw;  // once at start
  enter_arm_xy();
  push_right(true);
  ASSERT_TRUE(wait_for([&] { return core_->status().control.last.arm.vx > 0.0; }, 3s));

  vap::test_support::Child estop({"/usr/bin/rostopic", "pub", "-1", "station/estop", "std_msgs/Bool", "true"},
                                 test_log("rostopic_estop"));
  ASSERT_TRUE(wait_for([&] { return core_->status().control.estop; }, 20s));
  const std::uint64_t engaged_at = core_->status().control.ticks;
  ASSERT_TRUE(wait_for([&] { return core_->status().control.ticks > engaged_at; }, 3s));
  const auto stopped = core_->status();  // one tick later at most
  EXPECT_TRUE(stopped.control.last.arm.is_zero());
  EXPECT_TRUE(stopped.control.last.base.is_zero());
  EXPECT_NE(stopped.control.last.zero_reasons & vap::teleop::kZeroEstop, 0u);
  EXPECT_EQ(stopped.link.estop_requests, 1u);
  EXPECT_EQ(echo_arm_vx(&raw), 0.0) << raw;
  EXPECT_EQ(echo_bool("station/estop_state", &raw), "True") << raw;

  // The gripper holds while stopped: its button does nothing.
  const auto gripper_button = core_->joystick().mapping().buttons.gripper_toggle;
  stick_->button(gripper_button, true);
  ASSERT_TRUE(ticks_pass(5));
  stick_->button(gripper_button, false);
  ASSERT_TRUE(ticks_pass(5));
  EXPECT_EQ(core_->status().control.last.gripper, vap::teleop::Gripper::kOpen);
  EXPECT_EQ(echo_bool("gripper/command", &raw), "False") << raw;

  ASSERT_TRUE(estop.wait_exit(30s));  // the message went out
  ASSERT_EQ(rostopic_pub_once("station/estop", "std_msgs/Bool", "false", "", &raw), 0) << raw;
  ASSERT_TRUE(ticks_pass(5));
  EXPECT_TRUE(core_->status().control.estop);
  EXPECT_TRUE(core_->status().control.last.arm.is_zero());
  EXPECT_EQ(echo_bool("station/estop_state", &raw), "True") << raw;
}

// Nobody subscribed to arm/cmd_vel: the link is down and says so, though the
// master answers and the camera streams; a robot subscribing brings it up.
TEST_F(StationFixture, RosLinkDownWhileNoRobotSubscribes) {
  start_station(/*with_stick=*/false, /*with_color=*/true, /*with_robot=*/false);
  ASSERT_TRUE(wait_for([&] { return core_->status().link.color_frames > 3; }, 20s));
  ASSERT_TRUE(wait_for([&] { return core_->status().link.down_reason == "no robot subscribed to arm/cmd_vel"; }, 5s))
      << core_->status().link.down_reason;
  const auto s = core_->status().link;
  EXPECT_FALSE(s.link_up);
  EXPECT_TRUE(s.master_up);
  children_.push_back(std::make_unique<Child>(std::vector<std::string>{"/usr/bin/rostopic", "echo", "arm/cmd_vel"}));
  EXPECT_TRUE(wait_for([&] { return core_->status().link.link_up; }, 20s)) << core_->status().link.down_reason;
}

namespace {
sensor_msgs::Image bgr_image(std::uint32_t width, std::uint32_t height) {
  sensor_msgs::Image im;
  im.header.stamp = ros::Time::now();
  im.width = width;
  im.height = height;
  im.encoding = "bgr8";
  im.step = width * 3;
  im.data.assign(static_cast<std::size_t>(im.step) * height, 7);
  return im;
}
}  // namespace

// A frame wider than max_image_width (default 4096) is dropped as too_large,
// before conversion; the link stays on the good frames.
TEST_F(StationFixture, RosLinkOversizedImageDropped) {
  start_station(/*with_stick=*/false, /*with_color=*/false);
  ros::NodeHandle nh;
  ros::Publisher color = nh.advertise<sensor_msgs::Image>("camera/color/image_raw", 2);
  const auto published = [&](const std::function<bool()>& done, std::uint32_t w, std::uint32_t h) {
    return wait_for(
        [&] {
          color.publish(bgr_image(w, h));
          return done();
        },
        20s);
  };
  ASSERT_TRUE(published([&] { return core_->status().link.drops.too_large >= 3; }, 4097, 2));
  EXPECT_EQ(core_->status().link.color_frames, 0u);
  ASSERT_TRUE(published([&] { return core_->status().link.color_frames >= 3; }, 4096, 2));  // at the limit: fine
  EXPECT_EQ(core_->status().link.drops.total(), core_->status().link.drops.too_large);
}

// Camera info with fx = +inf, or cx = NaN, or cx outside the image, is ignored
// and counted; a valid one gives the intrinsics.
TEST_F(StationFixture, RosLinkInvalidCameraInfoIgnored) {
  start_station(/*with_stick=*/false);
  const std::string type = "sensor_msgs/CameraInfo";
  std::string raw;
  ASSERT_EQ(rostopic_pub_once("camera/color/camera_info", type,
                              "{height: 2, width: 2, K: [.inf, 0, 1, 0, 500, 1, 0, 0, 1]}", "", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.rejected_camera_info >= 1; }, 10s));
  ASSERT_EQ(rostopic_pub_once("camera/color/camera_info", type,
                              "{height: 2, width: 2, K: [500, 0, .nan, 0, 500, 1, 0, 0, 1]}", "", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.rejected_camera_info >= 2; }, 10s));
  ASSERT_EQ(rostopic_pub_once("camera/color/camera_info", type,
                              "{height: 2, width: 2, K: [500, 0, 3, 0, 500, 1, 0, 0, 1]}", "", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.rejected_camera_info >= 3; }, 10s));
  EXPECT_FALSE(core_->status().link.camera.has_value());
  ASSERT_EQ(rostopic_pub_once("camera/color/camera_info", type,
                              "{height: 2, width: 2, K: [500, 0, 1, 0, 500, 1, 0, 0, 1]}", "", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.camera.has_value(); }, 10s));
  EXPECT_EQ(core_->status().link.camera->fx, 500.0);
  EXPECT_EQ(core_->status().link.rejected_camera_info, 3u);
}

// robot/faults: an ERROR from another node and a WARN from the robot's own
// node (vap_sim_robot by default) are not robot faults; an ERROR from the
// robot is.
TEST_F(StationFixture, RosLinkFaultsOnlyErrorsFromTheRobotNode) {
  start_station(/*with_stick=*/false);
  const std::string type = "diagnostic_msgs/DiagnosticArray";
  std::string raw;
  ASSERT_EQ(rostopic_pub_once("robot/faults", type, "{status: [{level: 2, name: intruder, message: boom}]}",
                              "some_other_node", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.robot.ignored_fault_reports >= 1; }, 10s));
  ASSERT_EQ(rostopic_pub_once("robot/faults", type, "{status: [{level: 1, name: clamp, message: slow}]}",
                              "vap_sim_robot", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.robot.ignored_fault_reports >= 2; }, 10s));
  EXPECT_EQ(core_->status().link.robot.faults, 0u);
  ASSERT_EQ(rostopic_pub_once("robot/faults", type, "{status: [{level: 2, name: collision, message: hit}]}",
                              "vap_sim_robot", &raw),
            0)
      << raw;
  ASSERT_TRUE(wait_for([&] { return core_->status().link.robot.faults >= 1; }, 10s));
  EXPECT_EQ(core_->status().link.robot.faults, 1u);
  EXPECT_EQ(core_->status().link.robot.last_fault, "collision: hit");
  EXPECT_EQ(core_->status().link.robot.ignored_fault_reports, 2u);
}
