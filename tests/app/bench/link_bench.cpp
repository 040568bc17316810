// link_bench: the ROS link's latency benchmark (the link table of README.md
// "The robot link and the simulated robot").
//
// Runs a StationCore in this process against a running master and
// vap-sim-robot (scripts/bench-link starts both) and measures:
//  (a) image stamp -> vision result inside the station: ROS now when the
//      vision worker has the result minus the image's header stamp, for
//      every frame processed during the phase (colour + depth from the
//      simulator at 30 Hz), plus the pipeline's own processing time;
//  (b) virtual joystick change -> Twist at a separate subscriber process:
//      the SDL virtual stick's x axis alternates 0, +full, 0, -full, ...
//      every ~150 ms with a random jitter (so that changes are not
//      phase-locked to the 50 Hz control loop); twist_probe, a roscpp
//      subscriber of arm/cmd_vel (TCP_NODELAY) in its own process, prints
//      the CLOCK_MONOTONIC time of every message whose linear.x changed;
//      each change is matched to the first probe line after it with the
//      expected sign (or zero). std::chrono::steady_clock is CLOCK_MONOTONIC
//      on Linux, the same clock in both processes.
//
// Output: a table, then one machine-readable line per metric:
//   metric NAME p50=.. p99=.. max=.. n=.. [more key=value]
// Exit status: 0 done; 1 no master / no simulator / no samples; 2 bad
// arguments. Never judges the timings.
#include <SDL.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iomanip>
#include <iostream>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "core/station_core.hpp"
#include "link/ros_link.hpp"
#include "teleop/modes.hpp"
#include "virtual_stick.hpp"

#ifndef VAP_TWIST_PROBE_EXE
#define VAP_TWIST_PROBE_EXE "twist_probe"
#endif

namespace {

using Steady = std::chrono::steady_clock;
using namespace std::chrono_literals;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr const char* kStickName = "VAP Link Bench Stick";

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

const char* const kUsage = R"(Usage: link_bench [--seconds N] [--quick] [--warmup S] [--probe PATH]

The ROS link's latency benchmark. Needs ROS_MASTER_URI pointing at
a running master with vap-sim-robot publishing (scripts/bench-link starts
both, then measures CPU as well). Runs the station core in this process with
an SDL virtual joystick and measures
  image_to_vision_ms    image stamp -> vision result inside the station
  vision_processing_ms  the vision pipeline's processing time per frame
  joystick_to_twist_ms  virtual stick change -> Twist (linear.x) received by
                        twist_probe, a separate roscpp subscriber process
Prints a table and one line `metric NAME p50=.. p99=.. max=.. n=..` each.

Options:
  --seconds N    duration of each of the two phases (default 30: ~900
                 frames, ~200 joystick changes)
  --quick        short run for a smoke test (--seconds 3, --warmup 1)
  --warmup S     seconds of frames ignored after the link is up (default 3)
  --probe PATH   the twist_probe executable (default: the one built with
                 this program)
  -h, --help     this text

Exit status: 0 done; 1 no master, no camera frames from the simulator, or no
samples; 2 invalid arguments.
)";

struct Stats {
  double p50 = 0.0, p99 = 0.0, max = 0.0, mean = 0.0;
  std::size_t n = 0;
};

// Nearest-rank percentiles.
Stats stats_of(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
  };
  s.p50 = rank(0.50);
  s.p99 = rank(0.99);
  s.max = v.back();
  double sum = 0.0;
  for (double x : v) sum += x;
  s.mean = sum / static_cast<double>(v.size());
  return s;
}

std::string fmt(double v, int precision = 2) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(precision) << v;
  return os.str();
}

std::int64_t steady_ns(Steady::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

bool wait_for(const std::function<bool()>& done, std::chrono::milliseconds limit) {
  const auto deadline = Steady::now() + limit;
  while (!done()) {
    if (g_stop.load() || Steady::now() > deadline) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

void sleep_interruptible(std::chrono::milliseconds d) {
  const auto end = Steady::now() + d;
  while (!g_stop.load() && Steady::now() < end)
    std::this_thread::sleep_for(std::min<Steady::duration>(20ms, end - Steady::now()));
}

// twist_probe as a child with its stdout on a pipe; a reader thread collects
// its lines. The child stays in this process group (stopping the bench's
// group stops it) and gets SIGTERM if this process dies.
class Probe {
 public:
  struct Line {
    std::int64_t ns;
    double x;
  };

  explicit Probe(const std::string& exe) {
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error("pipe() failed");
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ < 0) throw std::runtime_error("fork() failed");
    if (pid_ == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != parent) std::_Exit(125);
      ::dup2(fds[1], STDOUT_FILENO);
      ::close(fds[0]);
      ::close(fds[1]);
      std::vector<std::string> argv = {exe, "__name:=vap_link_bench_probe"};
      std::vector<char*> args;
      for (std::string& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      std::fprintf(stderr, "link_bench: cannot run %s: %s\n", exe.c_str(), std::strerror(errno));
      std::_Exit(127);
    }
    ::close(fds[1]);
    fd_ = fds[0];
    reader_ = std::thread([this] { read_loop(); });
  }
  ~Probe() { stop(); }
  Probe(const Probe&) = delete;
  Probe& operator=(const Probe&) = delete;

  bool connected() const { return connected_.load(); }
  bool exited() const { return eof_.load(); }
  std::vector<Line> lines() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return lines_;
  }

  void stop() {
    if (pid_ > 0) {
      ::kill(pid_, SIGINT);
      int status = 0;
      const auto deadline = Steady::now() + 3s;
      while (::waitpid(pid_, &status, WNOHANG) == 0) {
        if (Steady::now() > deadline) {
          ::kill(pid_, SIGKILL);
          ::waitpid(pid_, &status, 0);
          break;
        }
        std::this_thread::sleep_for(10ms);
      }
      pid_ = -1;
    }
    if (reader_.joinable()) reader_.join();  // EOF once the child is gone
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  void read_loop() {
    std::string buffer;
    char chunk[4096];
    for (;;) {
      const ssize_t got = ::read(fd_, chunk, sizeof chunk);
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) break;
      buffer.append(chunk, static_cast<std::size_t>(got));
      std::size_t start = 0, nl;
      while ((nl = buffer.find('\n', start)) != std::string::npos) {
        parse(buffer.substr(start, nl - start));
        start = nl + 1;
      }
      buffer.erase(0, start);
    }
    eof_.store(true);
  }
  void parse(const std::string& line) {
    if (line.rfind("# connected", 0) == 0) {
      connected_.store(true);
      return;
    }
    std::istringstream is(line);
    long long ns = 0;
    double x = 0.0;
    if (!(is >> ns >> x)) return;
    std::lock_guard<std::mutex> lock(mutex_);
    lines_.push_back({static_cast<std::int64_t>(ns), x});
  }

  pid_t pid_ = -1;
  int fd_ = -1;
  std::thread reader_;
  std::atomic<bool> connected_{false}, eof_{false};
  mutable std::mutex mutex_;
  std::vector<Line> lines_;
};

struct VisionSample {
  double latency_ms;
  double processing_ms;
  bool used_depth;
};

struct Options {
  double seconds = 30.0;
  double warmup_s = 3.0;
  std::string probe = VAP_TWIST_PROBE_EXE;
};

int fail(const std::string& why) {
  std::cerr << "link_bench: error: " << why << "\n";
  return kExitFailure;
}

void print_metric(const std::string& name, const Stats& s, const std::string& extra = "") {
  std::cout << "metric " << name << " p50=" << fmt(s.p50, 3) << " p99=" << fmt(s.p99, 3) << " max=" << fmt(s.max, 3)
            << " n=" << s.n << extra << "\n";
}

int run(const Options& opt) {
  const char* master = std::getenv("ROS_MASTER_URI");
  if (master == nullptr || *master == '\0') {
    return fail("ROS_MASTER_URI is not set: start a master and vap-sim-robot first (scripts/bench-link does)");
  }

  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  if (SDL_InitSubSystem(SDL_INIT_JOYSTICK) != 0) return fail(std::string("SDL joystick subsystem: ") + SDL_GetError());
  struct SdlGuard {
    ~SdlGuard() { SDL_QuitSubSystem(SDL_INIT_JOYSTICK); }
  } sdl_guard;

  auto stick = std::make_unique<vap::teleop::test_support::VirtualStick>(kStickName, 0x1234, 0x0b5c);
  vap::app::StationCoreConfig config;  // defaults: the built-in mapping (axis 0 = x, arm_xy -> linear.x)
  config.mapping.device = vap::teleop::DeviceByName{kStickName};  // never a real stick that happens to be index 0
  std::vector<std::string> ros_args = {"link_bench", "__name:=vap_link_bench"};
  std::vector<char*> ros_argv;
  for (std::string& a : ros_args) ros_argv.push_back(a.data());
  ros_argv.push_back(nullptr);
  auto core = std::make_unique<vap::app::StationCore>(
      config, vap::app::ros_link_factory(vap::app::LinkConfig{}, static_cast<int>(ros_args.size()), ros_argv.data()));

  std::cerr << "link_bench: waiting for the ROS master at " << master << "\n";
  if (!wait_for([&] { return core->status().link.master_up && core->status().link.ros_started; }, 15s)) {
    return fail(g_stop ? "interrupted" : std::string("no ROS master answers at ") + master);
  }
  std::cerr << "link_bench: waiting for camera frames (vap-sim-robot)\n";
  if (!wait_for([&] { return core->status().link.link_up; }, 15s)) {
    return fail(g_stop ? "interrupted"
                       : "no camera frames on camera/color/image_raw within 15 s (is vap-sim-robot running?): " +
                             core->status().link.down_reason);
  }
  const bool have_depth = wait_for([&] { return core->status().link.posted_with_depth > 0; }, 5s);
  if (!have_depth) std::cerr << "link_bench: warning: no depth frames paired with colour; measuring colour only\n";

  // The probe connects during the warm-up.
  Probe probe(opt.probe);
  sleep_interruptible(std::chrono::milliseconds(static_cast<int>(opt.warmup_s * 1000)));
  if (g_stop) return fail("interrupted");

  // ---- Phase A: image stamp -> vision result. ----
  std::cerr << "link_bench: phase 1/2: image -> vision for " << opt.seconds << " s\n";
  std::mutex samples_mutex;
  std::vector<VisionSample> samples;
  vap::app::RobotLink& link = core->link();
  const vap::app::LinkStatus link_before = link.status();
  const vap::app::VisionSummary vision_before = core->vision();
  core->set_vision_listener([&](const vap::app::ProcessedFrame& f) {
    const double now = link.ros_now_s();
    const VisionSample s{(now - f.stamp) * 1000.0, f.result.timings.total_ms, f.result.used_depth};
    std::lock_guard<std::mutex> lock(samples_mutex);
    samples.push_back(s);
  });
  const auto phase_a_start = Steady::now();
  sleep_interruptible(std::chrono::milliseconds(static_cast<int>(opt.seconds * 1000)));
  core->set_vision_listener(nullptr);
  const double phase_a_s = std::chrono::duration<double>(Steady::now() - phase_a_start).count();
  const vap::app::LinkStatus link_after = link.status();
  const vap::app::VisionSummary vision_after = core->vision();
  if (g_stop) return fail("interrupted");

  // ---- Phase B: joystick -> Twist at the probe. ----
  std::cerr << "link_bench: phase 2/2: joystick -> Twist for " << opt.seconds << " s\n";
  if (!wait_for([&] { return core->status().control.joystick.connected; }, 5s)) {
    return fail("the station did not open the virtual joystick");
  }
  std::this_thread::sleep_for(100ms);  // the loop sees the stick at centre
  const auto& mapping = core->joystick().mapping();
  stick->button(mapping.buttons.mode_cycle, true);
  if (!wait_for([&] { return core->status().control.mode == vap::teleop::ControlMode::kArmXY; }, 3s)) {
    return fail("the mode button did not select arm_xy");
  }
  stick->button(mapping.buttons.mode_cycle, false);
  if (!wait_for([&] { return probe.connected() || probe.exited(); }, 10s) || !probe.connected()) {
    return fail("twist_probe (" + opt.probe + ") received nothing on arm/cmd_vel");
  }
  std::this_thread::sleep_for(200ms);

  struct Change {
    std::int64_t ns;
    int sign;  // expected sign of linear.x: -1, 0, +1
  };
  std::vector<Change> changes;
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> jitter_ms(-50, 50);
  const int pattern[4] = {+1, 0, -1, 0};
  const auto phase_b_end = Steady::now() + std::chrono::milliseconds(static_cast<int>(opt.seconds * 1000));
  for (std::size_t k = 0; Steady::now() < phase_b_end && !g_stop; ++k) {
    const int sign = pattern[k % 4];
    const Sint16 value = sign > 0 ? Sint16{32767} : sign < 0 ? Sint16{-32768} : Sint16{0};
    const auto t = Steady::now();
    stick->axis(mapping.x.index, value);
    changes.push_back({steady_ns(t), sign});
    std::this_thread::sleep_for(std::chrono::milliseconds(150 + jitter_ms(rng)));
  }
  stick->axis(mapping.x.index, 0);
  std::this_thread::sleep_for(300ms);
  const vap::teleop::TickStats ticks = core->control().tick_stats();
  core.reset();  // stops the loop; the probe sees no more messages
  probe.stop();
  stick.reset();
  if (g_stop) return fail("interrupted");

  const std::vector<Probe::Line> lines = probe.lines();
  std::vector<double> twist_ms;
  std::size_t missed = 0;
  auto sign_of = [](double x) { return x > 0.0 ? 1 : x < 0.0 ? -1 : 0; };
  std::size_t from = 0;
  for (std::size_t i = 0; i < changes.size(); ++i) {
    const std::int64_t t = changes[i].ns;
    const std::int64_t next = i + 1 < changes.size() ? changes[i + 1].ns : INT64_MAX;
    while (from < lines.size() && lines[from].ns < t) ++from;
    bool found = false;
    for (std::size_t j = from; j < lines.size() && lines[j].ns < next; ++j) {
      if (sign_of(lines[j].x) == changes[i].sign) {
        twist_ms.push_back(static_cast<double>(lines[j].ns - t) / 1e6);
        found = true;
        break;
      }
    }
    if (!found) ++missed;
  }

  // ---- Report. ----
  std::vector<double> lat, proc;
  std::size_t with_depth = 0;
  for (const VisionSample& s : samples) {
    lat.push_back(s.latency_ms);
    proc.push_back(s.processing_ms);
    if (s.used_depth) ++with_depth;
  }
  const Stats lat_s = stats_of(lat), proc_s = stats_of(proc), twist_s = stats_of(twist_ms);
  const double colour_fps = static_cast<double>(link_after.color_frames - link_before.color_frames) / phase_a_s;
  const double depth_fps = static_cast<double>(link_after.depth_frames - link_before.depth_frames) / phase_a_s;
  const double processed_fps = static_cast<double>(samples.size()) / phase_a_s;
  const std::uint64_t superseded = vision_after.superseded - vision_before.superseded;

  std::cout << "\nROS link latency (link_bench, " << fmt(opt.seconds, 1) << " s per phase, master " << master << ")\n";
  std::cout << "  streams: colour " << fmt(colour_fps, 1) << " fps, depth " << fmt(depth_fps, 1)
            << " fps accepted; vision processed " << fmt(processed_fps, 1) << " fps (" << with_depth << "/"
            << samples.size() << " with depth), " << superseded << " frames superseded in the mailbox\n\n";
  std::cout << "  " << std::left << std::setw(44) << "metric (ms)" << std::right << std::setw(9) << "p50"
            << std::setw(9) << "p99" << std::setw(9) << "max" << std::setw(9) << "mean" << std::setw(7) << "n"
            << "\n";
  auto row = [](const std::string& name, const Stats& s) {
    std::cout << "  " << std::left << std::setw(44) << name << std::right << std::setw(9) << fmt(s.p50) << std::setw(9)
              << fmt(s.p99) << std::setw(9) << fmt(s.max) << std::setw(9) << fmt(s.mean) << std::setw(7) << s.n << "\n";
  };
  row("image stamp -> vision result (in station)", lat_s);
  row("  of which vision processing", proc_s);
  row("joystick change -> Twist at twist_probe", twist_s);
  std::cout << "  joystick changes: " << changes.size() << ", matched " << twist_ms.size() << ", missed " << missed
            << "; control loop ticks " << ticks.ticks << ", overruns " << ticks.overruns << ", tick lateness p99 "
            << fmt(ticks.p99_late_ms) << " ms\n";
  std::cout << "  StationCore::vision() (last <= " << vap::app::VisionSummary::kLatencyWindow
            << " frames, incl. warm-up): p50 " << fmt(vision_after.latency_p50_ms) << ", p99 "
            << fmt(vision_after.latency_p99_ms) << ", max " << fmt(vision_after.latency_max_ms) << " ms\n\n";

  print_metric("image_to_vision_ms", lat_s, " with_depth=" + std::to_string(with_depth));
  print_metric("vision_processing_ms", proc_s);
  print_metric("joystick_to_twist_ms", twist_s,
               " changes=" + std::to_string(changes.size()) + " missed=" + std::to_string(missed));
  std::cout << "metric camera_fps colour=" << fmt(colour_fps, 2) << " depth=" << fmt(depth_fps, 2)
            << " processed=" << fmt(processed_fps, 2) << " superseded=" << superseded << "\n";
  std::cout.flush();

  if (lat_s.n == 0) return fail("no vision results during the phase");
  if (twist_s.n == 0) return fail("no joystick change reached twist_probe");
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  const std::vector<std::string> args(argv + 1, argv + argc);
  auto number = [&](std::size_t& i, double min) {
    if (i + 1 >= args.size()) throw std::invalid_argument(args[i] + ": missing value");
    char* end = nullptr;
    const std::string& text = args[++i];
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !(v >= min) || v > 1e6) {
      throw std::invalid_argument(args[i - 1] + ": expected a number >= " + fmt(min, 1) + ", got '" + text + "'");
    }
    return v;
  };
  try {
    for (std::size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      if (a == "-h" || a == "--help") {
        std::cout << kUsage;
        return kExitOk;
      } else if (a == "--seconds") {
        opt.seconds = number(i, 0.5);
      } else if (a == "--warmup") {
        opt.warmup_s = number(i, 0.0);
      } else if (a == "--quick") {
        opt.seconds = 3.0;
        opt.warmup_s = 1.0;
      } else if (a == "--probe") {
        if (i + 1 >= args.size()) throw std::invalid_argument("--probe: missing value");
        opt.probe = args[++i];
      } else {
        throw std::invalid_argument("unknown argument '" + a + "'");
      }
    }
  } catch (const std::invalid_argument& e) {
    std::cerr << "link_bench: error: " << e.what() << "\n(try link_bench --help)\n";
    return kExitUsage;
  }
  if (::access(opt.probe.c_str(), X_OK) != 0) {
    std::cerr << "link_bench: error: twist_probe not found or not executable: " << opt.probe << "\n";
    return kExitFailure;
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  try {
    return run(opt);
  } catch (const std::exception& e) {
    return fail(e.what());
  }
}
