// Child processes for the programs that start their own ROS stack (vap-study's
// ROS mode) and for the ROS tests (tests/app/ros_harness.hpp): a free port, a
// child in its own process group, a bounded shell command, and a private
// `roscore -p PORT`. No ROS code: the ROS executables are run by absolute
// path (/usr/bin), because the PATH's python3 may not be Debian's
// (docs/ros-interface.md).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

namespace vap::app {

// A TCP port on 127.0.0.1 that was free a moment ago (bound to 0, read back,
// closed). Throws std::runtime_error when no socket can be bound.
int free_port();

// A child process in its own process group (so that everything it starts is
// stopped with it); argv[0] is the executable path; stdout and stderr are
// appended to log_path. Throws std::runtime_error when fork fails; a child
// that cannot exec exits 127 (126: the log cannot be opened).
class ChildProcess {
 public:
  explicit ChildProcess(const std::vector<std::string>& argv, const std::string& log_path = "/dev/null");
  ~ChildProcess() { stop(); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // Waits (bounded) for the child to exit by itself; true and its exit status
  // (-1: killed by a signal) when it did, and then it is reaped.
  bool wait_exit(std::chrono::milliseconds limit, int* exit_status = nullptr);
  bool running();
  // SIGINT to the group, then SIGKILL after `grace`; reaps the child.
  void stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000));

 private:
  pid_t pid_ = -1;
};

// Runs a shell command to completion (bounded by `timeout`), returns its exit
// status (-1 when it could not run or was killed); its output to `out` if given.
int run_command(const std::string& shell_command, std::string* out = nullptr, int timeout_s = 20);

// A private ROS master: `roscore -p PORT` on a free port of 127.0.0.1, with
// ROS_MASTER_URI, ROS_IP (127.0.0.1) and ROS_LOG_DIR (log_dir) exported for
// this process and its children (ROS_HOSTNAME unset), ready once `rostopic
// list` answers; stopped (its whole process group) by stop() and the
// destructor. start() after stop() starts it again on the same port.
class RosMaster {
 public:
  // Throws std::runtime_error when roscore does not answer within 30 s.
  explicit RosMaster(const std::string& log_dir);
  ~RosMaster() { stop(); }
  RosMaster(const RosMaster&) = delete;
  RosMaster& operator=(const RosMaster&) = delete;

  void start();
  void stop() { master_.reset(); }
  const std::string& uri() const { return uri_; }
  int port() const { return port_; }

 private:
  int port_;
  std::string uri_;
  std::string log_dir_;
  std::unique_ptr<ChildProcess> master_;
};

}  // namespace vap::app
