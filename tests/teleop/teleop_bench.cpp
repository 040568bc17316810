// Teleop benchmarks (the teleop table of README.md "Performance and fuzzing").
// Prints numbers; asserts none.
//
//   build/tests/teleop/teleop_bench [--quick]
//
// 1. Latency from a virtual SDL axis change to the command handed to the sink
//    (p50, p99), through the real JoystickService and ControlLoop, at 50 and
//    200 Hz. Aim: p99 under one tick plus 1 ms.
// 2. The loop's wake-up lateness (jitter) at 50 and 200 Hz.
// 3. The per-tick logic (manual command + safety) alone.
#include <SDL.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "bench_timer.hpp"
#include "teleop/control_loop.hpp"
#include "teleop/joystick.hpp"
#include "teleop/mapping.hpp"
#include "virtual_stick.hpp"

using namespace vap::teleop;
using namespace std::chrono_literals;

namespace {

// Records when the first command with arm.vx above a threshold arrives.
class LatencySink : public CommandSink {
 public:
  void send(const MotionCommand& c) override {
    if (armed_ && c.arm.vx > 0.0) {
      seen_ = Clock::now();
      armed_ = false;
    }
  }
  void arm() {
    seen_ = {};
    armed_ = true;
  }
  bool seen() const { return !armed_; }
  Clock::time_point when() const { return seen_; }

 private:
  std::atomic<bool> armed_{false};
  Clock::time_point seen_{};
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)];
}

void latency_and_jitter(double rate_hz, int samples) {
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  if (SDL_InitSubSystem(SDL_INIT_JOYSTICK) != 0) {
    std::printf("  SDL joystick init failed: %s\n", SDL_GetError());
    return;
  }
  {
    test_support::VirtualStick virt("VAP Bench Stick", 0x1234, 0x0002);
    JoystickService service(JoystickMapping{});
    LatencySink sink;
    ControlLoopConfig config;
    config.rate_hz = rate_hz;
    ControlLoop loop(config, service, sink);
    loop.set_link_up(true);
    loop.set_allowed_modes({ControlMode::kArmXY});
    loop.start();
    const auto wait_until = [](const std::function<bool()>& done) {
      return test_support::wait_until(done, std::chrono::milliseconds(2000));
    };
    wait_until([&] { return service.state().connected; });
    std::this_thread::sleep_for(100ms);  // the stick is seen at centre
    // Cycle hold -> arm XY with the mode button.
    const JoystickMapping mapping;
    virt.button(mapping.buttons.mode_cycle, true);
    wait_until([&] { return service.state().mode_cycle; });
    virt.button(mapping.buttons.mode_cycle, false);
    wait_until([&] { return loop.status().mode == ControlMode::kArmXY; });

    std::vector<double> latency_ms;
    for (int i = 0; i < samples; ++i) {
      sink.arm();
      const Clock::time_point t0 = Clock::now();
      virt.axis(mapping.x.index, 32767);
      if (wait_until([&] { return sink.seen(); })) latency_ms.push_back(1e3 * seconds_between(t0, sink.when()));
      virt.axis(mapping.x.index, 0);
      wait_until([&] { return loop.status().last.arm.vx == 0.0; });
      // A random phase against the loop's ticks.
      std::this_thread::sleep_for(std::chrono::microseconds(1000 + (i * 7919) % 20000));
    }
    loop.stop();
    const TickStats ticks = loop.tick_stats();
    std::printf("  %5.0f Hz (tick %.1f ms): axis -> sink latency p50 %.2f ms, p99 %.2f ms (%zu samples; aim p99 < %.1f ms)\n",
                rate_hz, 1e3 / rate_hz, percentile(latency_ms, 0.5), percentile(latency_ms, 0.99), latency_ms.size(),
                1e3 / rate_hz + 1.0);
    std::printf("  %5.0f Hz: wake-up lateness p50 %.3f ms, p99 %.3f ms, max %.3f ms over %llu ticks, %llu overruns\n",
                rate_hz, ticks.p50_late_ms, ticks.p99_late_ms, ticks.max_late_ms,
                static_cast<unsigned long long>(ticks.ticks), static_cast<unsigned long long>(ticks.overruns));
  }
  SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const int samples = quick ? 40 : 300;
  std::printf("Teleop benchmark%s\n\nJoystick -> control loop -> sink (SDL virtual joystick, real service and loop)\n",
              quick ? " (quick)" : "");
  for (const double rate : {50.0, 200.0}) latency_and_jitter(rate, samples);

  std::printf("\nPer-tick logic\n");
  SafetyMonitor safety;
  SafetyInputs in;
  in.link_up = true;
  in.joystick.connected = true;
  in.joystick.connection = 1;
  const ManualSpeeds speeds;
  double sink_value = 0.0;
  const double s = vap::bench::seconds_per_call(
      [&] {
        in.now = Clock::now();
        in.joystick.stamp = in.now;
        const ManualMotion m = manual_motion(ControlMode::kArmXY, {0.3, -0.2, 0.1}, speeds);
        MotionCommand c;
        c.source = CommandSource::kManual;
        c.arm = m.arm;
        sink_value += safety.apply(c, in).arm.vx;
      },
      quick ? 0.05 : 0.5);
  std::printf("  manual command + safety: %.3f us per tick (checksum %.1f)\n", 1e6 * s, sink_value > 0 ? 1.0 : 0.0);
  return 0;
}
