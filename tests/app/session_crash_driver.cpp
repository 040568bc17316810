// Writes a session until it is killed: the recorder's crash-safety test
// (recorder_test.cpp, SessionCrash.*) runs it and SIGKILLs it at random.
//
//   session_crash_driver DIR SEED [--file-size-limit BYTES]
//
// Opens (or reopens) the session in DIR and records trials in a loop with
// random module counts, outcomes, notes (some multi-byte UTF-8, some several
// pages long, some over the line limit) and e-stops. After each trial_end has
// returned true (its line written and fsync'ed) it prints
// `synced <trial> <size of events.jsonl>` on stdout, so the parent knows
// which trials must survive, and which bytes a power cut could not take.
//
// With --file-size-limit the process runs under RLIMIT_FSIZE (SIGXFSZ
// ignored), so the kernel cuts a write short at the limit: it records until
// the recorder fails, prints `failed <status().error>` and exits 0 (a real
// short write, which an unprivileged test cannot get from a full disk).
//
// Exit: 0 (only with --file-size-limit), 2 on usage or open errors.
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "session/recorder.hpp"

namespace {

void say(const std::string& line) {
  const std::string text = line + '\n';
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(1, text.data() + done, text.size() - done);
    if (n <= 0) return;
    done += static_cast<std::size_t>(n);
  }
}

std::string random_text(std::mt19937& rng, std::size_t length) {
  static const std::vector<std::string> pieces = {"a", "b", "grip ", "é", "→", "😀", "\"", "\\", "\t", "ß", "x"};
  std::uniform_int_distribution<std::size_t> pick(0, pieces.size() - 1);
  std::string out;
  while (out.size() < length) out += pieces[pick(rng)];
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 && argc != 5) {
    std::fprintf(stderr, "usage: session_crash_driver DIR SEED [--file-size-limit BYTES]\n");
    return 2;
  }
  const std::string dir = argv[1];
  const unsigned seed = static_cast<unsigned>(std::strtoul(argv[2], nullptr, 10));
  long long size_limit = -1;
  if (argc == 5) {
    if (std::string(argv[3]) != "--file-size-limit") {
      std::fprintf(stderr, "unknown option %s\n", argv[3]);
      return 2;
    }
    size_limit = std::atoll(argv[4]);
    ::signal(SIGXFSZ, SIG_IGN);
    struct rlimit limit {};
    limit.rlim_cur = static_cast<rlim_t>(size_limit);
    limit.rlim_max = static_cast<rlim_t>(size_limit);
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) {
      std::perror("setrlimit");
      return 2;
    }
  }

  vap::session::SessionInfo info;
  info.subject = "S01";  // every run resumes the same subject's session (the recorder refuses another)
  info.condition = "crash-test";
  info.task_name = "crash-driver";
  info.station_version = "session_crash_driver";
  vap::session::RecorderOptions options;
  options.min_free_bytes = 16u * 1024u * 1024u;
  vap::session::Recorder recorder(options);
  if (!recorder.open(dir, info)) {
    say("error " + recorder.status().error);
    return 2;
  }
  const vap::session::ResumeReport report = recorder.resume_report();
  say("opened " + report.summary());

  const std::string events_path = dir + "/" + vap::session::kEventsFile;
  std::mt19937 rng(seed);
  auto chance = [&rng](double p) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < p; };
  auto uniform = [&rng](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); };
  const std::vector<std::string> subtasks = {"xy", "yaw", "select", "height", "grasp"};
  const std::vector<std::string> planners = {"vap", "vap+", "fixed"};
  using vap::planner::Mode;
  using vap::planner::ModuleOutcome;
  using vap::planner::TrialOutcome;

  for (long iteration = 0; iteration < 1000000; ++iteration) {
    std::vector<std::pair<std::string, Mode>> plan;
    int level = 0;
    for (const std::string& s : subtasks) {
      const Mode mode = chance(0.5) ? Mode::Autonomous : Mode::Manual;
      if (mode == Mode::Autonomous) ++level;
      plan.emplace_back(s, mode);
    }
    if (chance(0.1)) recorder.level_changed(level, planners[static_cast<std::size_t>(uniform(0, 2))]);
    recorder.trial_start(level, planners[static_cast<std::size_t>(uniform(0, 2))], plan);
    const int modules = uniform(1, 6);
    for (int m = 0; m < modules; ++m) {
      const auto& [subtask, mode] = plan[static_cast<std::size_t>(uniform(0, 4))];
      const std::string node = "n_" + subtask;
      recorder.module_start(node, subtask, mode);
      std::this_thread::sleep_for(std::chrono::microseconds(uniform(0, 1500)));
      const int roll = uniform(0, 99);
      const ModuleOutcome outcome =
          roll < 60 ? ModuleOutcome::Success : (roll < 85 ? ModuleOutcome::SoftError : ModuleOutcome::HardFault);
      recorder.module_end(node, subtask, mode, outcome);
      if (chance(0.2)) recorder.note(random_text(rng, static_cast<std::size_t>(uniform(1, 3000))));
      if (chance(0.03)) recorder.note(random_text(rng, static_cast<std::size_t>(uniform(20000, 60000))));
      if (chance(0.01)) recorder.note(random_text(rng, 70000));  // over the limit: refused
      if (chance(0.03))
        recorder.estop(chance(0.5), vap::session::kEstopSources[static_cast<std::size_t>(uniform(0, 4))]);
      if (chance(0.02))
        recorder.estop_resolved(1, vap::session::kEstopChoices[static_cast<std::size_t>(uniform(0, 2))]);
    }
    const int roll = uniform(0, 99);
    const TrialOutcome outcome =
        roll < 60 ? TrialOutcome::Success : (roll < 90 ? TrialOutcome::Failure : TrialOutcome::Aborted);
    const bool synced = recorder.trial_end(outcome, chance(0.1) ? "dead end at n_xy" : "");
    const vap::session::RecorderStatus status = recorder.status();
    if (synced) {
      // The file's size now: everything up to here is on disk.
      struct stat st {};
      const long long size = ::stat(events_path.c_str(), &st) == 0 ? static_cast<long long>(st.st_size) : -1;
      say("synced " + std::to_string(status.trial) + " " + std::to_string(size));
    }
    if (status.failed) {
      say("failed " + status.error);
      recorder.close();
      return size_limit >= 0 ? 0 : 3;
    }
  }
  recorder.close();
  return 0;
}
