// The station side of the ROS link: every topic name, rate and limit in one
// plain struct with its defaults. RosLink reads ROS private
// parameters (~name, see ros_link.hpp) over these defaults; topic names are
// relative, so namespaces and the usual `from:=to` remapping move them. No ROS
// header here.
#pragma once

#include <string>

#include "link/topics.hpp"

namespace vap::app {

struct LinkConfig {
  Topics topics;
  std::string node_name = "vap_station";  // used when RosLink calls ros::init

  // Supervision (a thread of RosLink, never the control thread).
  double supervisor_rate_hz = 2.0;      // master checks per second (0, 100]
  double color_stale_s = 1.0;           // link down when no colour frame was accepted for this long (> 0)
  double state_rate_hz = 1.0;           // station state and diagnostics (0, 100]
  double master_retry_timeout_s = 1.0;  // roscpp's blocking master calls give up after this (> 0)

  // Image checks.
  double max_image_age_s = 1.0;           // |now - header.stamp| above this: stale stamp, dropped (> 0)
  double depth_match_tolerance_s = 0.02;  // depth paired with the colour frame of the nearest stamp within this (>= 0)
  double depth_expected_s = 1.0;          // no depth for this long: colour frames go out without depth (> 0)
  int size_change_frames = 10;  // without camera info: this many consecutive frames of a new size adopt it (>= 1)
  // Larger images (and camera info announcing them) are dropped before
  // conversion: a frame is untrusted input ([1, 65535]).
  int max_image_width = 4096;
  int max_image_height = 4096;

  // Faults: robot/faults statuses count only at ERROR level and only from
  // this node (resolved like a topic name: relative to the station's
  // namespace). The default is vap-sim-robot's node name.
  std::string robot_node = "vap_sim_robot";

  // Commands.
  double command_max_age_s = 0.2;  // a command older than this when sent is published as zero motion (> 0)
  double gripper_repeat_hz = 1.0;  // the gripper command is published on change and at this rate (> 0)
  int command_queue_size = 1;      // publisher queues (>= 1)
  int image_queue_size = 2;        // image subscriber queues (>= 1)
  bool tcp_nodelay = true;         // ask image publishers for TCP_NODELAY

  // Throws std::invalid_argument naming the key.
  void validate() const;
};

}  // namespace vap::app
