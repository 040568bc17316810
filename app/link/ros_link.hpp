// The station's ROS 1 adapter (issue 5, deliverables 1 and 2): the only
// station code that includes ros/ (in ros_link.cpp; this header is ROS-free,
// the implementation hides behind a pointer).
//
// What it does:
//  - ros::init (once per process, NoSigintHandler: the application owns
//    SIGINT), then, on its supervisor thread as soon as the master answers,
//    the NodeHandle, the publishers, the subscribers and an AsyncSpinner
//    (2 threads). Construction never blocks on a missing master.
//  - Subscribes colour and depth (sensor_msgs/Image through cv_bridge; colour
//    bgr8/rgb8 -> BGR CV_8UC3, depth 16UC1 mm / 32FC1 m kept as they are),
//    camera info, arm pose, gripper state, held object, faults. Checks every
//    image and drops bad ones, counted by reason (ImageDropCounters). Pairs a
//    depth frame with the colour frame of the nearest stamp within
//    depth_match_tolerance_s and posts colour (+ depth) to the vision
//    FrameMailbox; with no depth for depth_expected_s, colour goes alone.
//  - Implements teleop::CommandSink: arm and base geometry_msgs/Twist every
//    tick, the gripper std_msgs/Bool on change and at gripper_repeat_hz.
//    Motion goes out as zero when the command is older than
//    command_max_age_s or the link is down (see zeroed_by_link).
//  - At state_rate_hz publishes the station state (std_msgs/String, JSON) and
//    diagnostic_msgs/DiagnosticArray (link, camera, image drops, joystick).
//
// Link supervision. The supervisor thread (supervisor_rate_hz) asks the
// master about this node (lookupNode). The link is up when the master answers
// AND a colour frame was accepted within color_stale_s; the link listener is
// called with that verdict at every check (StationCore wires it to
// ControlLoop::set_link_up, so commands go to zero while it is down).
//
// Reconnection. roscpp registers publishers and subscribers with the master
// once, when they are created, and never again: a restarted master knows
// nothing of the node (and roscpp does not support ros::shutdown followed by a
// new ros::init/start in one process: ros/ros_comm#185). Peer-to-peer TCPROS
// connections survive the master, so the node keeps the existing streams. When
// the supervisor finds the master up but this node unknown to it, it
// re-registers, through the master's own XML-RPC API, every topic the
// process advertises (registerPublisher, with the type roscpp holds) and
// subscribes (registerSubscriber), and hands each subscription the master's
// current publisher list through the node's own slave API (publisherUpdate),
// as the master would. New subscribers (e.g. `rostopic echo`) then find the
// station, and the station connects to publishers registered with the new
// master. Nothing is torn down. See tests/app/ros_link_test.cpp.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "link/link_config.hpp"
#include "teleop/command.hpp"
#include "teleop/control_loop.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::app {

// Images dropped, by reason.
struct ImageDropCounters {
  std::uint64_t unsupported_encoding = 0;
  std::uint64_t empty_data = 0;           // width, height or data empty
  std::uint64_t bad_data_size = 0;        // data.size() != step * height, or step < width * pixel size
  std::uint64_t wrong_size = 0;           // colour size differs from camera info / previous frames
  std::uint64_t stale_stamp = 0;          // zero stamp, or |now - stamp| > max_image_age_s
  std::uint64_t depth_size_mismatch = 0;  // depth size differs from the colour size
  std::uint64_t conversion_error = 0;     // cv_bridge threw
  std::uint64_t total() const {
    return unsupported_encoding + empty_data + bad_data_size + wrong_size + stale_stamp + depth_size_mismatch +
           conversion_error;
  }
};

// The robot's state as last received.
struct RobotState {
  bool have_pose = false;
  double x = 0.0, y = 0.0, z = 0.0, roll = 0.0;  // arm/pose (roll from the quaternion)
  bool have_gripper = false;
  bool gripper_closed = false;
  int held_object = -1;
  std::uint64_t faults = 0;  // fault messages received with a non-OK status
  std::string last_fault;    // "name: message"
};

struct LinkStatus {
  bool ros_started = false;  // NodeHandle, topics and spinner set up
  bool master_up = false;
  bool link_up = false;
  std::string down_reason;           // empty while up
  std::uint64_t reconnections = 0;   // re-registrations with a (re)started master
  double camera_fps = 0.0;           // accepted colour frames per second, last supervisor window
  double image_age_s = -1.0;         // ROS now - stamp of the newest accepted colour frame; -1: none yet
  double since_last_color_s = -1.0;  // steady time since the newest accepted colour frame; -1: none yet
  std::uint64_t color_frames = 0;    // accepted
  std::uint64_t depth_frames = 0;    // accepted
  std::uint64_t posted_frames = 0;   // to the mailbox
  std::uint64_t posted_with_depth = 0;
  ImageDropCounters drops;
  std::uint64_t commands_sent = 0;
  std::uint64_t stale_commands = 0;  // published as zero: older than command_max_age_s
  // Moving commands published as zero because the link was down (or its
  // verdict older than three supervisor periods): a second guard behind
  // ControlLoop::set_link_up.
  std::uint64_t zeroed_by_link = 0;
  teleop::MotionCommand last_command;
  RobotState robot;
  // From the newest camera info with a valid K (fx, fy > 0); none before.
  std::optional<vision::CameraIntrinsics> camera;
};

// What the station publishes on station/state, asked from the state thread.
struct StationStateReport {
  std::string node;         // executive node, empty when none
  std::string module;       // running module, empty when none
  int autonomy_level = -1;  // -1: none chosen
  bool estop = false;
  std::string mode;  // control mode name (teleop::mode_name)
  bool autonomous = false;
  bool joystick_connected = false;
  std::string joystick_name;
};

class RosLink : public teleop::CommandSink {
 public:
  // Validates the config (std::invalid_argument naming the key), calls
  // ros::init (argc/argv carry remappings and __name etc.; may be 0/nullptr)
  // unless the process already did, and starts the supervisor thread. The
  // ROS private parameters ~<key> for every scalar of LinkConfig and
  // ~topics/<name> for every topic override the config when ROS starts.
  RosLink(LinkConfig config, vision::FrameMailbox& mailbox, int argc = 0, char** argv = nullptr);
  // Stops the supervisor and the spinner, shuts the topics down.
  ~RosLink() override;
  RosLink(const RosLink&) = delete;
  RosLink& operator=(const RosLink&) = delete;

  // teleop::CommandSink (the control thread): publishes without blocking.
  void send(const teleop::MotionCommand& command) override;

  // Called from the supervisor thread at every check with the link verdict.
  void set_link_listener(std::function<void(bool up)> listener);
  // Called by the supervisor at state_rate_hz for station/state and
  // diagnostics.
  void set_state_provider(std::function<StationStateReport()> provider);
  // Called from a ROS callback thread after each post to the mailbox (keep
  // it short: e.g. notify a condition variable).
  void set_frame_listener(std::function<void()> listener);

  LinkStatus status() const;
  // Calls a std_srvs/Trigger service (e.g. the simulator's sim/reset, a
  // remappable name) and waits for it at most timeout_s; "" on success,
  // else why not (ROS not started, no such service, refused: its message).
  // Blocks the caller: not for the GUI thread of an operator.
  std::string call_trigger(const std::string& service, double timeout_s);
  // ROS time in seconds (simulated time under use_sim_time): the clock of the
  // image stamps. 0 before ROS has started or while no /clock has arrived.
  double ros_now_s() const;
  // The effective configuration (after ROS parameters, once started).
  LinkConfig config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vap::app
