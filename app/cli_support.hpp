// What the station's command-line programs (vap-station, vap-station-cli)
// share: argument reading with clear usage errors, the stop signals, the
// argv that goes to ros::init. Header-only; app/ only.
#pragma once

#include <signal.h>

#include <cstdlib>
#include <sstream>
#include <string>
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

// A NULL-terminated argv over `args` (which must outlive it), for ros::init.
inline std::vector<char*> c_argv(std::vector<std::string>& args) {
  std::vector<char*> out;
  for (std::string& a : args) out.push_back(a.data());
  out.push_back(nullptr);
  return out;
}

}  // namespace vap::app::cli
