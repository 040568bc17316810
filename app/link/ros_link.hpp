// The station's ROS 1 adapter, the RobotLink the station runs on: the only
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
//    camera info, arm pose, gripper state, held object, faults. Everything
//    from the robot is untrusted input: checks every image and drops bad
//    ones, counted by reason (ImageDropCounters; wider or taller than
//    max_image_width/height: too_large, before any conversion); ignores and
//    counts camera info whose K is not finite, fx, fy <= 0, or whose
//    principal point lies outside the image; counts as robot faults only
//    ERROR-level statuses published by the robot's own node (robot_node):
//    WARN (e.g. the simulator's clamped commands) and other nodes are
//    ignored (counted apart). Pairs a
//    depth frame with the colour frame of the nearest stamp within
//    depth_match_tolerance_s and posts colour (+ depth) to the vision
//    FrameMailbox; with no depth for depth_expected_s, colour goes alone.
//  - Implements teleop::CommandSink: arm and base geometry_msgs/Twist every
//    tick, the gripper std_msgs/Bool on change and at gripper_repeat_hz.
//    Motion goes out as zero when the command is older than
//    command_max_age_s or the link is down (see zeroed_by_link).
//  - At state_rate_hz publishes the station state (std_msgs/String, JSON) and
//    diagnostic_msgs/DiagnosticArray (link, camera, image drops, joystick).
//  - E-stop from outside the station: station/estop (std_msgs/Bool) true
//    calls the e-stop listener (StationCore engages the control loop's
//    e-stop); false does nothing, only the operator resets.
//    station/estop_state (std_msgs/Bool, latched) is published once at start
//    and whenever the commands' kZeroEstop changes, so within a tick.
//  - Shutdown: the destructor leaves roscpp time to write the last commands
//    (the control loop's final zero) before the topics go.
//
// Link supervision. The supervisor thread (supervisor_rate_hz) asks the
// master about this node (lookupNode). The link is up when the master answers,
// a colour frame was accepted within color_stale_s AND someone subscribes to
// the arm command topic (a robot listens: otherwise the reason is "no robot
// subscribed to arm/cmd_vel"); the link listener is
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

#include <functional>
#include <memory>
#include <string>

#include "core/robot_link.hpp"
#include "core/station_core.hpp"
#include "link/link_config.hpp"
#include "vision/pipeline.hpp"

namespace vap::app {

class RosLink : public RobotLink {
 public:
  // Validates the config (std::invalid_argument naming the key), calls
  // ros::init (argc/argv carry remappings and __name etc.; may be 0/nullptr)
  // unless the process already did, and starts the supervisor thread. The
  // ROS private parameters ~<key> for every scalar of LinkConfig and
  // ~topics/<name> for every topic override the config when ROS starts.
  RosLink(LinkConfig config, vision::FrameMailbox& mailbox, int argc = 0, char** argv = nullptr);
  // Waits (at most flush_timeout_s) until the commands already published
  // have left the process, so that the control loop's final zero reaches the
  // robot; then stops the supervisor and the spinner, shuts the topics down.
  ~RosLink() override;
  RosLink(const RosLink&) = delete;
  RosLink& operator=(const RosLink&) = delete;

  // teleop::CommandSink (the control thread): publishes without blocking.
  void send(const teleop::MotionCommand& command) override;

  // Called from the supervisor thread at every check with the link verdict.
  void set_link_listener(std::function<void(bool up)> listener) override;
  // Called by the supervisor at state_rate_hz for station/state and
  // diagnostics.
  void set_state_provider(std::function<StationStateReport()> provider) override;
  // Called from a ROS callback thread after each post to the mailbox (keep
  // it short: e.g. notify a condition variable).
  void set_frame_listener(std::function<void()> listener) override;
  // Called from a ROS callback thread for each station/estop message with
  // data true (false does nothing: only the operator resets).
  void set_estop_listener(std::function<void()> listener) override;

  LinkStatus status() const override;
  // Calls a std_srvs/Trigger service (e.g. the simulator's sim/reset, a
  // remappable name) and waits for it at most timeout_s; "" on success,
  // else why not (ROS not started, no such service, refused: its message).
  // The reply's message goes to `message` when given. Blocks the caller: not
  // for the GUI thread of an operator.
  std::string call_trigger(const std::string& service, double timeout_s, std::string* message = nullptr) override;
  // Sets a parameter on the master (e.g. the simulator's ~next_scene_seed
  // before its sim/reset) and waits for its answer; "" on success, else why not.
  std::string set_param(const std::string& name, const std::string& value);
  std::string set_param(const std::string& name, double value);
  // ROS time in seconds (simulated time under use_sim_time): the clock of the
  // image stamps. 0 before ROS has started or while no /clock has arrived.
  double ros_now_s() const override;
  // The effective configuration (after ROS parameters, once started).
  LinkConfig config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The factory StationCore takes: a RosLink with this config over the core's
// mailbox (argc/argv as for RosLink's constructor, and must outlive the call).
RobotLinkFactory ros_link_factory(LinkConfig config, int argc = 0, char** argv = nullptr);

}  // namespace vap::app
