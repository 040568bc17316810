// vap-study: runs a study protocol end to end (calibration, estimation,
// prediction, validation) and writes study.json, report.md and
// cost-curves.png beside the session folders (docs/studies.md).

#include <signal.h>

#include <QApplication>
#include <atomic>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "study/protocol.hpp"
#include "study/report.hpp"
#include "study/study.hpp"

namespace cli = vap::app::cli;
namespace study = vap::study;

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

const char* const kUsage = R"(Usage: vap-study PROTOCOL.yaml --out DIR --fast [OPTIONS]

Runs the study a protocol (format vap-study/1) describes: all-manual and
all-autonomous calibration trials by simulated subjects, the module estimates
from their recorded sessions (as vap-stats --into), the VAP+ (or VAP) plan of
every autonomy level with its predicted cost and 95% interval, validation
trials at each level, the measured costs and the model's assumption checks.
DIR receives calibration/sNN and validation/sNN (session folders vap-stats
reads), estimated-task.yaml, study.json, report.md and cost-curves.png.

Options:
  --out DIR               output folder (created; must be new or empty)
  --fast                  run in lockstep in one process, without ROS (the
                          only mode so far: without --fast vap-study refuses,
                          "ROS mode is not built yet; use --fast")
  --seed N                seed of the scenes and the trial noise (default:
                          the protocol's `seed`); the same seed gives the same
                          study
  --quick                 5 subjects, 3 calibration trials each per mode, 5
                          validation trials per level
  --subjects N            number of subjects (after --quick)
  --trials-per-mode N     calibration trials per subject and mode (after --quick)
  --trials-per-level N    validation trials per level (after --quick)
  --levels L,L,...        the validation levels to run (e.g. 0,5), replacing
                          the protocol's `validation.levels`
  --max-trial-s S         simulated seconds before a trial is stopped and
                          counted as a failure (replaces `max_trial_s`)
  --jobs N                worker threads over subjects (default 2)
  -h, --help              show this help and exit

A progress line goes to stderr after every trial. SIGINT (Ctrl-C) or SIGTERM
aborts the running trials (recorded as aborted), keeps every finished trial
and writes the report of what ran.

Exit codes: 0 the study ran; 1 it could not run (a trial rig or a file
failed); 2 bad arguments, a wrong protocol, an output folder that is not
empty, or no --fast; 130 stopped by SIGINT, 143 stopped by SIGTERM (the
report then says what ran).
)";

struct Options {
  std::string protocol;
  study::StudyOptions study;
  bool fast = false;
};

// "0,3,5": the levels, each an integer (their range is checked against the task).
std::vector<int> parse_levels(const std::string& option, const std::string& text) {
  std::vector<int> levels;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) levels.push_back(cli::parse_int(option, item, 0, 1000));
  if (levels.empty() || text.back() == ',') throw cli::UsageError{option + ": expected levels like 0,3,5, got '" + text + "'"};
  return levels;
}

Options parse(int argc, char** argv) {
  cli::Args args(argc, argv);
  Options o;
  std::string a;
  while (args.next(a)) {
    if (a == "--out") {
      o.study.out_dir = args.value(a);
    } else if (a == "--fast") {
      o.fast = true;
    } else if (a == "--quick") {
      o.study.quick = true;
    } else if (a == "--seed") {
      o.study.seed = static_cast<std::uint64_t>(cli::parse_number(a, args.value(a), 0, 9007199254740992.0));
    } else if (a == "--subjects") {
      o.study.subjects = cli::parse_int(a, args.value(a), 1, 1000);
    } else if (a == "--trials-per-mode") {
      o.study.trials_per_mode = cli::parse_int(a, args.value(a), 1, 100);
    } else if (a == "--trials-per-level") {
      o.study.trials_per_level = cli::parse_int(a, args.value(a), 1, 1000);
    } else if (a == "--levels") {
      o.study.levels = parse_levels(a, args.value(a));
    } else if (a == "--max-trial-s") {
      o.study.max_trial_s = cli::parse_number(a, args.value(a), 1.0, 86400.0);
    } else if (a == "--jobs") {
      o.study.jobs = cli::parse_int(a, args.value(a), 1, 64);
    } else if (!a.empty() && a[0] == '-') {
      throw cli::UsageError{"unknown option " + a};
    } else if (o.protocol.empty()) {
      o.protocol = a;
    } else {
      throw cli::UsageError{"one protocol only, got '" + o.protocol + "' and '" + a + "'"};
    }
  }
  if (o.protocol.empty()) throw cli::UsageError{"no protocol given"};
  if (o.study.out_dir.empty()) throw cli::UsageError{"--out DIR is required"};
  return o;
}

// SIGINT and SIGTERM set the stop flag the running trials watch; lock-free
// atomics are safe to store from a signal handler.
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

void install_signals() {
  struct sigaction sa {};
  sa.sa_handler = [](int signo) {
    g_signal.store(signo);
    g_stop.store(true);
  };
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void write_reports(const study::StudyResult& result, const std::string& dir) {
  const std::filesystem::path d(dir);
  study::write_study_json(result, (d / "study.json").string());
  study::write_report_md(result, (d / "report.md").string());
  study::write_cost_curves_png(result, (d / "cost-curves.png").string());
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return kExitOk;
    }
  }
  Options o;
  try {
    o = parse(argc, argv);
  } catch (const cli::UsageError& e) {
    std::cerr << "vap-study: error: " << e.message << "\n(try vap-study --help)\n";
    return kExitUsage;
  }
  if (!o.fast) {
    std::cerr << "vap-study: error: ROS mode is not built yet; use --fast\n";
    return kExitUsage;
  }
  study::Protocol protocol;
  try {
    protocol = study::sized_protocol(study::load_protocol(o.protocol), o.study);
  } catch (const study::ProtocolError& e) {
    std::cerr << e.what() << "\n";
    return kExitUsage;
  } catch (const std::invalid_argument& e) {
    std::cerr << "vap-study: error: " << e.what() << "\n";
    return kExitUsage;
  }
  // The cost curves are drawn with Qt Charts offscreen: no display is needed.
  qputenv("QT_QPA_PLATFORM", "offscreen");
  int qt_argc = 1;
  QApplication app(qt_argc, argv);
  install_signals();
  o.study.stop = &g_stop;
  o.study.progress = [](const study::Progress& p) { std::cerr << study::progress_line(p) << std::endl; };
  try {
    const study::StudyResult result = study::run_study(protocol, o.study);
    write_reports(result, o.study.out_dir);
    std::cerr << "vap-study: wrote " << o.study.out_dir << "/study.json, report.md, cost-curves.png"
              << (result.complete ? "" : " (stopped " + result.stopped + ")") << "\n";
  } catch (const std::invalid_argument& e) {  // the output folder
    std::cerr << "vap-study: error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "vap-study: error: " << e.what() << "\n";
    return kExitFailure;
  }
  const int signo = g_signal.load();
  return signo == 0 ? kExitOk : 128 + signo;
}
