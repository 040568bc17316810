// The station's view of the robot, without ROS (the ROS link, behind an
// interface): what StationCore needs from a link. RosLink (app/link, the only
// ROS code) is the real implementation; tests put a fake in its place.
//
// Threads: send() is called from the control thread; the listeners are called
// from the link's own threads (see each setter); status() and the rest are
// thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "teleop/command.hpp"
#include "teleop/control_loop.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::app {

// Images dropped, by reason.
struct ImageDropCounters {
  std::uint64_t unsupported_encoding = 0;
  std::uint64_t empty_data = 0;           // width, height or data empty
  std::uint64_t too_large = 0;            // width or height above the configured maximum
  std::uint64_t bad_data_size = 0;        // data.size() != step * height, or step < width * pixel size
  std::uint64_t wrong_size = 0;           // colour size differs from camera info / previous frames
  std::uint64_t stale_stamp = 0;          // zero stamp, or |now - stamp| > max_image_age_s
  std::uint64_t depth_size_mismatch = 0;  // depth size differs from the colour size
  std::uint64_t conversion_error = 0;     // the conversion to an OpenCV image threw
  std::uint64_t total() const {
    return unsupported_encoding + empty_data + too_large + bad_data_size + wrong_size + stale_stamp +
           depth_size_mismatch + conversion_error;
  }
};

// The robot's state as last received.
struct RobotState {
  bool have_pose = false;
  double x = 0.0, y = 0.0, z = 0.0, roll = 0.0;  // arm/pose (roll from the quaternion)
  bool have_gripper = false;
  bool gripper_closed = false;
  int held_object = -1;
  // ERROR-level statuses received from the robot's own node; WARN (e.g. a
  // clamped command) and anything from other nodes are not faults.
  std::uint64_t faults = 0;
  std::string last_fault;                   // "name: message"
  std::uint64_t ignored_fault_reports = 0;  // non-OK statuses not counted (WARN, or another node)
};

struct LinkStatus {
  bool ros_started = false;  // the link's transport is set up
  bool master_up = false;
  // Up: the master answers, colour frames arrive, and a robot subscribes to
  // the arm command topic (someone listens to what the station sends).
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
  std::uint64_t rejected_camera_info = 0;  // camera info with non-finite or out-of-image intrinsics, ignored
  std::uint64_t commands_sent = 0;
  std::uint64_t stale_commands = 0;  // published as zero: older than command_max_age_s
  // Moving commands published as zero because the link was down (or its
  // verdict older than three supervisor periods): a second guard behind
  // ControlLoop::set_link_up.
  std::uint64_t zeroed_by_link = 0;
  std::uint64_t estop_requests = 0;  // e-stop requests received from outside the station (station/estop true)
  teleop::MotionCommand last_command;
  RobotState robot;
  // From the newest valid camera info; none before.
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

class RobotLink : public teleop::CommandSink {
 public:
  ~RobotLink() override = default;

  virtual LinkStatus status() const = 0;
  // Called from the link's supervision thread at every check with the link
  // verdict. nullptr detaches; once a setter returns, the previous listener is
  // never called again (the same for every setter below).
  virtual void set_link_listener(std::function<void(bool up)> listener) = 0;
  // Asked by the link at its state rate for what it reports about the station.
  virtual void set_state_provider(std::function<StationStateReport()> provider) = 0;
  // Called after each frame posted to the mailbox (keep it short: e.g. notify
  // a condition variable).
  virtual void set_frame_listener(std::function<void()> listener) = 0;
  // Called when someone outside the station asks for the e-stop (the
  // station/estop topic with true). Only engaging comes this way: resetting
  // is the operator's, at the station.
  virtual void set_estop_listener(std::function<void()> listener) = 0;
  // Calls a trigger service of the robot (e.g. the simulator's scene reset)
  // and waits for it at most timeout_s; "" on success, else why not. The
  // service's reply message goes to `message` when given. Blocks the caller.
  virtual std::string call_trigger(const std::string& service, double timeout_s, std::string* message = nullptr) = 0;
  // The robot's clock in seconds (the clock of the image stamps); 0 while
  // unknown.
  virtual double ros_now_s() const = 0;
};

}  // namespace vap::app
