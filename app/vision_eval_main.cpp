// vision-eval: the vision accuracy table, checked against its thresholds, on
// seeded synthetic scenes.
#include <charconv>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <system_error>

#include "vision/evaluation.hpp"

namespace {

constexpr const char* kUsage =
    "usage: vision-eval [--scenes N] [--seed S] [--tracking-frames F] [--json]\n"
    "\n"
    "Renders N seeded synthetic tabletop scenes of each mode (uncluttered and\n"
    "cluttered; scene i uses seed S + i) and prints the vision accuracy table:\n"
    "detection recall / precision (IoU >= 0.5), median centroid and grasp-angle\n"
    "errors, the share of grasp angles more than 5 deg off (reported only: the\n"
    "simulated grasp fails beyond 10 deg), plane and HUD distance errors\n"
    "(noise-free and default noise), and tracking on 20 moving uncluttered\n"
    "sequences of F frames each (the full 60-frame camera cycle by default;\n"
    "fewer frames run faster). Thresholds: recall\n"
    ">= 0.95, precision >= 0.9, median centroid error <= 3 px and median angle error\n"
    "<= 5 deg on uncluttered scenes (cluttered figures are reported only); every\n"
    "plane / HUD distance error <= 1 cm noise-free and <= 2 cm with default noise\n"
    "(both modes); tracking >= 95% frames kept, median centre error <= 5 px.\n"
    "The default run takes about 30 s on 2 cores.\n"
    "\n"
    "  --scenes N           scenes per mode, N >= 1 (default 100)\n"
    "  --seed S             first seed (default 1)\n"
    "  --tracking-frames F  frames per tracking sequence after the selection frame,\n"
    "                       F >= 1 (default 60)\n"
    "  --json               print one JSON object instead of the table\n"
    "  --help               this text\n"
    "\n"
    "Exit status: 0 when every threshold passes, 1 when any fails, 2 for bad\n"
    "arguments.\n";

template <class T>
bool parse_number(const char* text, T& out) {
  const char* end = text + std::strlen(text);
  const auto res = std::from_chars(text, end, out);
  return res.ec == std::errc() && res.ptr == end && res.ptr != text;
}

int bad_argument(const std::string& message) {
  std::fprintf(stderr, "vision-eval: %s\n%s", message.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  vap::vision::EvaluationOptions options;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (arg == "--json") {
      json = true;
    } else if (arg == "--scenes" || arg == "--tracking-frames") {
      int n = 0;
      if (!has_value || !parse_number(argv[++i], n) || n < 1) return bad_argument(arg + " needs an integer >= 1");
      (arg == "--scenes" ? options.scenes : options.tracking_frames) = n;
    } else if (arg == "--seed") {
      if (!has_value || !parse_number(argv[++i], options.seed)) return bad_argument("--seed needs an unsigned integer");
    } else {
      return bad_argument("unknown argument '" + arg + "'");
    }
  }
  try {
    const vap::vision::EvaluationReport report = vap::vision::run_evaluation(options);
    std::fputs((json ? format_report_json(report) : format_report_text(report)).c_str(), stdout);
    return report.passed() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vision-eval: %s\n", e.what());
    return 2;
  }
}
