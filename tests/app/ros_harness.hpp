// A private ROS master for one test: `roscore -p PORT` on a free port,
// ROS_MASTER_URI exported for this process and its children, ready once
// `rostopic list` answers, stopped (whole process group) in the destructor.
// Real ROS tools only; the ROS executables are called by absolute path
// (/usr/bin), because the PATH's python3 may not be Debian's.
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

namespace vap::test_support {

// A TCP port that was free a moment ago (bound to 0, read back, closed).
// A file under the tests' log folder whose name is unique to this test
// process: ctest runs tests in parallel, and two tests of one fixture that
// shared a log path once read (and deleted) each other's logs.
inline std::string test_log(const std::string& name) {
  return "/tmp/vap-ros-test-logs/" + name + "." + std::to_string(::getpid()) + ".log";
}

inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("socket() failed");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof addr;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    ::close(fd);
    throw std::runtime_error("bind() failed");
  }
  const int port = ntohs(addr.sin_port);
  ::close(fd);
  return port;
}

// A child process in its own process group (so that everything it starts is
// stopped with it); argv[0] is the executable path.
class Child {
 public:
  explicit Child(const std::vector<std::string>& argv, const std::string& log_path = "/dev/null") {
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork() failed");
    if (pid_ == 0) {
      ::setpgid(0, 0);
      if (std::freopen(log_path.c_str(), "a", stdout) == nullptr ||
          std::freopen(log_path.c_str(), "a", stderr) == nullptr) {
        std::_Exit(126);
      }
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      std::_Exit(127);
    }
    ::setpgid(pid_, pid_);
  }
  ~Child() { stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  // Waits (bounded) for the child to exit by itself; true and its exit status
  // (-1: killed by a signal) when it did, and then it is reaped.
  bool wait_exit(std::chrono::milliseconds limit, int* exit_status = nullptr) {
    const auto deadline = std::chrono::steady_clock::now() + limit;
    int status = 0;
    while (pid_ > 0 && ::waitpid(pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (exit_status != nullptr) *exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    pid_ = -1;
    return true;
  }
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    return ::waitpid(pid_, &status, WNOHANG) == 0;
  }
  // SIGINT, then SIGKILL after `grace`; reaps the child.
  void stop(std::chrono::milliseconds grace = std::chrono::milliseconds(3000)) {
    if (pid_ <= 0) return;
    ::kill(-pid_, SIGINT);
    const auto deadline = std::chrono::steady_clock::now() + grace;
    int status = 0;
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(-pid_, SIGKILL);
        ::waitpid(pid_, &status, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

// Runs a command to completion (bounded), returns its exit status; output to
// `out` if given.
inline int run_command(const std::string& shell_command, std::string* out = nullptr, int timeout_s = 20) {
  const std::string cmd = "timeout " + std::to_string(timeout_s) + " " + shell_command + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return -1;
  char buf[4096];
  std::string text;
  while (std::fgets(buf, sizeof buf, p) != nullptr) text += buf;
  const int status = ::pclose(p);
  if (out != nullptr) *out = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

class PrivateRosMaster {
 public:
  PrivateRosMaster() : port_(free_port()), uri_("http://127.0.0.1:" + std::to_string(port_)) {
    ::setenv("ROS_MASTER_URI", uri_.c_str(), 1);
    ::setenv("ROS_IP", "127.0.0.1", 1);
    ::unsetenv("ROS_HOSTNAME");
    ::setenv("ROS_LOG_DIR", "/tmp/vap-ros-test-logs", 1);
    start();
  }
  ~PrivateRosMaster() { stop(); }

  void start() {
    master_ = std::make_unique<Child>(std::vector<std::string>{"/usr/bin/roscore", "-p", std::to_string(port_)});
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (run_command("/usr/bin/rostopic list", nullptr, 5) != 0) {
      if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("roscore did not come up on " + uri_);
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  }
  void stop() { master_.reset(); }
  const std::string& uri() const { return uri_; }
  int port() const { return port_; }

 private:
  int port_;
  std::string uri_;
  std::unique_ptr<Child> master_;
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
