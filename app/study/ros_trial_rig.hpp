// vap-study's ROS mode: the study's trials through the real ROS stack.
//
// RosStation (one per process: roscpp starts once, and SDL's joystick
// subsystem has one owner): a private `roscore -p PORT` on a free port of
// 127.0.0.1, /use_sim_time true, one `vap-sim-robot` (a separate process,
// with the protocol's scene profile and ~real_time_factor) publishing /clock,
// and in this process the station's headless core (app::StationCore: the
// RosLink, the vision worker, the joystick service, the real control loop at
// its real-time rate) with an SDL virtual joystick for the simulated
// operator's hands (OperatorStick), which the joystick service opens.
//
// The ROS rig (make_ros_trial_rig: one per subject, one at a time on a
// station): the real
// TrialRunner on the core's control loop (its behaviours step on the vision
// worker's frames), a session::Recorder and the simulated operator acting on
// what the station shows (the core's newest frame and result, the control
// status, the runner's task strip) at the station's 30 Hz UI tick. A trial is
// what it is in TrialRig (study/rig_common.hpp): the scene of spec.scene_seed
// (the simulator's sim/reset with ~next_scene_seed, the same
// SimWorld::reset(seed) as --fast), branch rotation, practice, the reset move
// after a hard fault (sim/home_arm over the failure's cost, hands off), the
// trial limit, the stop flag.
//
// Time. Trial durations, the recorder's clock and the operator's clock are
// the simulator's /clock (simulated seconds, whatever the machine's speed);
// the control loop, the trial runner's pauses and the UI tick run in real
// time, as on the real station. So a ROS-mode study is not bit-reproducible:
// the interleaving of camera frames, vision results and commands depends on
// the machine's timing; the scenes are the same as --fast's.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "operator/sim_operator.hpp"
#include "study/rig.hpp"

namespace vap::app {
class RosLink;
class StationCore;
}  // namespace vap::app

namespace vap::study {

class OperatorStick;

struct RosStationOptions {
  std::string sim_robot_exe;      // vap-sim-robot (sim_robot_next_to_this_program())
  std::string profile;            // its ~profile
  std::string profiles_file;      // its ~profiles_file
  double real_time_factor = 1.0;  // its ~real_time_factor: simulated seconds per real second
};

class RosStation {
 public:
  // Starts everything and waits (bounded) until the link is up, the camera's
  // frames are processed and the operator's stick is connected. Throws
  // std::runtime_error saying what did not come up (and where its log is).
  explicit RosStation(const RosStationOptions& options);
  // Stops the core, the simulator and the master, in that order.
  ~RosStation();
  RosStation(const RosStation&) = delete;
  RosStation& operator=(const RosStation&) = delete;

  app::StationCore& core();
  app::RosLink& link();
  OperatorStick& stick();
  double ros_now_s() const;  // the simulator's clock
  // Throws std::runtime_error (with the end of its log) when vap-sim-robot
  // has exited: its clock stopped, nothing else would end a trial.
  void check_simulator();
  const RosStationOptions& options() const;
  const std::string& log_dir() const;     // roscore's and vap-sim-robot's logs
  const std::string& master_uri() const;  // the private master's ROS_MASTER_URI

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// vap-sim-robot in the folder of the running program (/proc/self/exe);
// throws std::runtime_error naming the path when it is not there.
std::string sim_robot_next_to_this_program();

// The rig of one subject on `station` (one at a time per station). Its
// run_trial() throws std::runtime_error when the simulator refuses a reset or
// the new scene's frames do not come. Throws std::runtime_error when the
// session cannot be opened.
std::unique_ptr<Rig> make_ros_trial_rig(RosStation& station, RigConfig config, simop::Subject subject,
                                        std::uint64_t seed);

}  // namespace vap::study
