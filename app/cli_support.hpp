// What the station's command-line programs (vap-station, vap-station-cli)
// share: argument reading with clear usage errors, the stop signals, the
// e-stop signal, the argv that goes to ros::init. Header-only; app/ only.
#pragma once

#include <signal.h>
#include <time.h>

#include <atomic>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace vap::app::cli {

struct UsageError {
  std::string message;
};

// The arguments after argv[0], read one by one.
class Args {
 public:
  Args(int argc, char** argv) : args_(argv + 1, argv + argc) {}
  // The next argument into `arg`; false at the end.
  bool next(std::string& arg) {
    if (i_ >= args_.size()) return false;
    arg = args_[i_++];
    return true;
  }
  // The value of option `option` (the next argument); UsageError when missing.
  const std::string& value(const std::string& option) {
    if (i_ >= args_.size()) throw UsageError{option + ": missing value"};
    return args_[i_++];
  }

 private:
  std::vector<std::string> args_;
  std::size_t i_ = 0;
};

inline double parse_number(const std::string& option, const std::string& text, double min, double max) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !(v >= min) || v > max) {
    std::ostringstream os;
    os << option << ": expected a number in [" << min << ", " << max << "], got '" << text << "'";
    throw UsageError{os.str()};
  }
  return v;
}

inline int parse_int(const std::string& option, const std::string& text, int min, int max) {
  const double v = parse_number(option, text, min, max);
  if (v != static_cast<int>(v)) throw UsageError{option + ": expected an integer, got '" + text + "'"};
  return static_cast<int>(v);
}

// SIGINT and SIGTERM set the returned flag (the program polls it and stops
// cleanly); the handler does nothing else, so it is async-signal-safe.
inline volatile sig_atomic_t& install_stop_signals() {
  static volatile sig_atomic_t stop = 0;
  struct sigaction sa {};
  sa.sa_handler = [](int) { stop = 1; };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return stop;
}

// Blocks `signo` in the calling thread and so in every thread it starts
// later (call it in main before anything starts a thread); a SignalThread then
// takes it. A signal that arrives meanwhile stays pending until then.
inline void block_signal(int signo) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, signo);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

// Waits for a blocked signal (block_signal) on a thread of its own and calls
// `on_signal` there for each one: unlike a signal handler, the callback may
// take locks (e.g. ControlLoop::engage_estop), and it runs at once, not at a
// main loop's next poll.
class SignalThread {
 public:
  SignalThread(int signo, std::function<void()> on_signal) : signo_(signo), on_signal_(std::move(on_signal)) {
    thread_ = std::thread([this] { run(); });
  }
  ~SignalThread() {
    stop_.store(true);
    thread_.join();
  }
  SignalThread(const SignalThread&) = delete;
  SignalThread& operator=(const SignalThread&) = delete;

 private:
  void run() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, signo_);
    const timespec poll{0, 100 * 1000 * 1000};  // to see stop_
    while (!stop_.load()) {
      if (sigtimedwait(&set, nullptr, &poll) == signo_) on_signal_();
    }
  }

  int signo_;
  std::function<void()> on_signal_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A NULL-terminated argv over `args` (which must outlive it), for ros::init.
inline std::vector<char*> c_argv(std::vector<std::string>& args) {
  std::vector<char*> out;
  for (std::string& a : args) out.push_back(a.data());
  out.push_back(nullptr);
  return out;
}

}  // namespace vap::app::cli
