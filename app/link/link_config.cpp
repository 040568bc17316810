#include "link/link_config.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace vap::app {

namespace {

void require(bool ok, const char* key, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("link config: ") + key + ": " + what);
}

bool positive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

void LinkConfig::validate() const {
  const std::string* names[] = {
      &topics.color_image,   &topics.depth_image, &topics.camera_info, &topics.arm_pose,     &topics.gripper_state,
      &topics.held_object,   &topics.faults,      &topics.arm_cmd_vel, &topics.base_cmd_vel, &topics.gripper_command,
      &topics.station_state, &topics.diagnostics, &topics.estop,       &topics.estop_state};
  for (const std::string* n : names) require(!n->empty(), "topics", "every topic name must be non-empty");
  require(!node_name.empty(), "node_name", "must be non-empty");
  require(positive(supervisor_rate_hz) && supervisor_rate_hz <= 100.0, "supervisor_rate_hz", "must be in (0, 100]");
  require(positive(color_stale_s), "color_stale_s", "must be finite and > 0");
  require(positive(state_rate_hz) && state_rate_hz <= 100.0, "state_rate_hz", "must be in (0, 100]");
  require(positive(master_retry_timeout_s), "master_retry_timeout_s", "must be finite and > 0");
  require(positive(max_image_age_s), "max_image_age_s", "must be finite and > 0");
  require(std::isfinite(depth_match_tolerance_s) && depth_match_tolerance_s >= 0.0, "depth_match_tolerance_s",
          "must be finite and >= 0");
  require(positive(depth_expected_s), "depth_expected_s", "must be finite and > 0");
  require(size_change_frames >= 1, "size_change_frames", "must be >= 1");
  require(max_image_width >= 1 && max_image_width <= 65535, "max_image_width", "must be in [1, 65535]");
  require(max_image_height >= 1 && max_image_height <= 65535, "max_image_height", "must be in [1, 65535]");
  require(!robot_node.empty(), "robot_node", "must be non-empty");
  require(positive(command_max_age_s), "command_max_age_s", "must be finite and > 0");
  require(positive(gripper_repeat_hz), "gripper_repeat_hz", "must be finite and > 0");
  require(command_queue_size >= 1, "command_queue_size", "must be >= 1");
  require(image_queue_size >= 1, "image_queue_size", "must be >= 1");
}

}  // namespace vap::app
