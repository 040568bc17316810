// A private ROS master for one test (app::RosMaster: `roscore -p PORT` on a
// free port, ROS_MASTER_URI exported for this process and its children, ready
// once `rostopic list` answers, stopped with its process group in the
// destructor), the child processes of app/support/processes.hpp, and the
// tests' real-ROS-tool helpers. The ROS executables are called by absolute
// path (/usr/bin), because the PATH's python3 may not be Debian's.
#pragma once

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "support/processes.hpp"

namespace vap::test_support {

using app::free_port;
using app::run_command;
using Child = app::ChildProcess;

// A file under the tests' log folder whose name is unique to this test
// process: ctest runs tests in parallel, and two tests of one fixture that
// shared a log path once read (and deleted) each other's logs.
inline std::string test_log(const std::string& name) {
  return "/tmp/vap-ros-test-logs/" + name + "." + std::to_string(::getpid()) + ".log";
}

// The tests' master: app::RosMaster with the tests' log folder.
class PrivateRosMaster : public app::RosMaster {
 public:
  PrivateRosMaster() : app::RosMaster("/tmp/vap-ros-test-logs") {}
};

// Polls `rostopic list` until it lists `topic` or `limit_s` passes.
inline bool topic_listed(const std::string& topic, int limit_s) {
  for (int i = 0; i < limit_s * 2; ++i) {
    std::string out;
    if (run_command("/usr/bin/rostopic list", &out, 5) == 0 && out.find(topic + "\n") != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return false;
}

// The whole file (a log, a marks file), "" when it cannot be opened.
inline std::string read_text(const std::string& path) {
  std::string text;
  if (std::FILE* f = std::fopen(path.c_str(), "r")) {
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    std::fclose(f);
  }
  return text;
}

// Polls `done` every 20 ms until it holds or `limit` passes; never asserts a timing.
inline bool wait_for(const std::function<bool()>& done, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

// `rostopic pub -s -r RATE TOPIC TYPE YAML` as a child ('now' stamps each message).
inline std::unique_ptr<Child> rostopic_pub(const std::string& topic, const std::string& type, const std::string& yaml,
                                           const std::string& rate = "10",
                                           const std::string& log = test_log("rostopic_pub")) {
  return std::make_unique<Child>(
      std::vector<std::string>{"/usr/bin/rostopic", "pub", "-s", "-r", rate, topic, type, yaml}, log);
}

// `rostopic pub -1 TOPIC TYPE YAML` (one message, latched for 3 s so that
// every subscriber gets it, then exits), as node `node` when given; its exit
// status.
inline int rostopic_pub_once(const std::string& topic, const std::string& type, const std::string& yaml,
                             const std::string& node = "", std::string* out = nullptr) {
  const std::string name = node.empty() ? std::string() : " __name:=" + node;
  return run_command("/usr/bin/rostopic pub -1 " + topic + " " + type + " '" + yaml + "'" + name, out, 30);
}

}  // namespace vap::test_support
