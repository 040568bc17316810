// The ROS 1 node of the simulated robot `vap-sim-robot`: serves the robot's
// side of app/link/topics.hpp around a SimWorld.
//
// Threads: an AsyncSpinner (2 threads) for the subscriptions and the reset
// service; a physics thread (~physics_hz, default 100 Hz) that integrates the
// commands, runs the watchdog, publishes arm/pose every step, gripper/state and
// gripper/held at 10 Hz and on change, faults as they happen (and a 1 Hz
// summary), and /clock in simulated time; a camera thread (~rate_hz, default
// 30 Hz) that renders colour, depth and camera info outside the world's lock,
// so rendering never stalls physics. One mutex guards the world.
//
// Time. Real time (default): stamps from ros::Time::now(), the physics step is
// the elapsed steady time. Simulated time (/use_sim_time true when the node
// starts): the node is the clock: it starts at the wall time, advances by
// 1/physics_hz per step, publishes /clock every step and paces the steps at
// real_time_factor times real time; every stamp and the watchdog use it.
//
// Services (std_srvs/Trigger). sim/reset: a new scene; its seed is the
// private parameter ~next_scene_seed when set (decimal digits as a string, an
// XML-RPC integer having 32 bits; taken and deleted by the call, so a client
// sets it just before each call), else ~seed + the resets so far; the reply
// names it ("scene seed N: ..."). vap-study's ROS rig asks for each trial's
// scene so, as the lockstep rig resets its world (docs/studies.md).
// sim/home_arm: the reset move after a hard fault (thesis §6.2.1: "the entire
// process must be restarted"): the gripper opens and the physics thread
// carries the arm to the scene's imaging pose over ~home_move_s (read at each
// call, default 3 s of node time) along sim::reset_move_pose, ignoring
// commands meanwhile; the reply comes when the arm is there, its first line
// saying so and one more line per hard fault of the move ("collision: ...",
// also published on robot/faults as every fault is).
//
// Watchdog: an arm or base Twist older than command_timeout_s (0.5 s, in the
// node's time) is replaced by zero, as a real robot driver does.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "link/topics.hpp"
#include "sim/sim_world.hpp"

namespace vap::sim {

struct SimNodeOptions {
  SimConfig world;                 // ~profile, then ~seed, ~cluttered, ~camera_noise
  vision::RenderOptions render;    // ~profile's lighting and noise (no noise: world.noise false)
  std::string profile;             // ~profile: a scene profile's name, empty = SimConfig's ideal defaults
  std::string profiles_file;       // ~profiles_file: where ~profile is looked up
  double rate_hz = 30.0;           // ~rate_hz: camera frames per second of node time
  double physics_hz = 100.0;       // ~physics_hz
  double real_time_factor = 1.0;   // ~real_time_factor: simulated time only
  double command_timeout_s = 0.5;  // ~command_timeout_s
  bool use_sim_time = false;       // /use_sim_time
  std::string frame_table = "table";
  std::string frame_camera = "camera_color_optical_frame";
  app::Topics topics;
};

// Reads the private parameters (and /use_sim_time) from the parameter server:
// ~profile first (from ~profiles_file, default options->profiles_file), then
// the single parameters over it. Returns false with `error` naming the
// parameter (or the profile file, line and key) on a wrong type or value.
bool load_sim_node_options(SimNodeOptions* options, std::string* error);

// Runs until `stop` becomes true or ROS shuts down. Returns 0, or 1 on a
// runtime failure (message on stderr). ros::init must have been called and the
// master must be up.
int run_sim_node(const SimNodeOptions& options, const std::atomic<bool>& stop);

}  // namespace vap::sim
