// HUD benchmark. Prints numbers; asserts none.
//
//   build/tests/ui/ui_bench [--quick]
//
// CameraHud paint time of a 640x480 frame into a 1280x720 widget with the full
// HUD (objects, target, yaw line, prompt, motion note), via grab() on the
// offscreen platform: mean, p50 and p99 over the runs; then the frame path
// (BGR cv::Mat -> to_qimage -> set_frame -> paint) and the conversion alone.
#include <QApplication>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <numeric>
#include <opencv2/core.hpp>
#include <vector>

#include "bench_timer.hpp"
#include "hud_fixtures.hpp"
#include "ui/camera_hud.hpp"
#include "ui/image_convert.hpp"

namespace {

struct Summary {
  double mean_ms = 0, p50_ms = 0, p99_ms = 0;
};

// Times `op` `runs` times after a warm-up of five calls.
Summary time_calls(const std::function<void()>& op, int runs) {
  for (int i = 0; i < 5; ++i) op();
  std::vector<double> ms;
  ms.reserve(static_cast<std::size_t>(runs));
  for (int i = 0; i < runs; ++i) {
    const auto t0 = vap::bench::Clock::now();
    op();
    ms.push_back(1e3 * vap::bench::seconds_since(t0));
  }
  std::sort(ms.begin(), ms.end());
  auto quantile = [&](double q) { return ms[static_cast<std::size_t>(q * static_cast<double>(ms.size() - 1))]; };
  return {std::accumulate(ms.begin(), ms.end(), 0.0) / static_cast<double>(ms.size()), quantile(0.5), quantile(0.99)};
}

void print(const char* what, const Summary& s, int runs) {
  std::printf("%-58s mean %7.3f  p50 %7.3f  p99 %7.3f ms  (%d runs)\n", what, s.mean_ms, s.p50_ms, s.p99_ms, runs);
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const int runs = quick ? 40 : 400;
  if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM")) qputenv("QT_QPA_PLATFORM", "offscreen");
  QApplication app(argc, argv);

  vap::ui::CameraHud hud;
  hud.resize(1280, 720);
  hud.set_frame(vap::ui::testing::synthetic_frame());
  vap::ui::HudState s = vap::ui::testing::manual_state();
  s.yaw_selection_rad = 0.5;
  s.motion_note = QStringLiteral("Press R to resume the robot");
  hud.set_state(s);

  std::printf("CameraHud benchmark (ms per call, %s platform)%s\n", qPrintable(QGuiApplication::platformName()),
              quick ? " (quick)" : "");
  print("paint 640x480 into 1280x720, full HUD (grab)", time_calls([&] { (void)hud.grab(); }, runs), runs);
  const cv::Mat bgr(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  print("to_qimage + set_frame + paint",
        time_calls(
            [&] {
              hud.set_frame(vap::ui::to_qimage(bgr));
              (void)hud.grab();
            },
            runs),
        runs);
  print("to_qimage(640x480 BGR)", time_calls([&] { (void)vap::ui::to_qimage(bgr); }, runs), runs);
  return 0;
}
