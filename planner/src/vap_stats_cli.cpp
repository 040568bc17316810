#include "planner/vap_stats_cli.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <optional>
#include <sstream>

#include "cli_errors.hpp"
#include "planner/atomic_file.hpp"
#include "planner/session_stats.hpp"
#include "planner/task_loader.hpp"

namespace vap::planner {

namespace {

constexpr const char* kUsage =
    R"(Usage: vap-stats FILES... [--by subject|trial|condition] [--blame all|last]
                 [--soft-errors fail|fold] [--json] [--strict] [--task TASK.yaml]
                 [--into OUT.yaml | --in-place] [--per-node]

Estimates module success probabilities and costs from recorded sessions
(docs/sessions.md). Each of FILES is a session folder (its events.jsonl and
session.json) or an events.jsonl file.

For each subtask and mode, over the finished, non-aborted trials:
  n         number of module_end events
  failures  its soft errors + its hard faults (+ with --blame all, its
            successes in a trial that later had a hard fault; with
            --soft-errors fold, a soft error and the retry after it are one
            execution, with their durations added, not a failure)
  p         1 - failures/n, with a 95% Wilson score interval [low, high]
  cost      mean duration, with the sample standard deviation (n - 1)
Then per autonomy level (the level of each trial's trial_start): the number
of trials, mean and sample variance of the trial duration, the failure rate
failures / (successes + failures), and the favoured level: least failure
rate, then least mean duration, then the higher level.

Malformed lines (bad JSON, truncated, wrong types, missing fields, lines over
1 MiB, invalid UTF-8) and events that do not fit their trial are reported on
stderr as FILE:LINE: warning: WHAT and skipped. Event types and keys this
version does not know are reported the same way and ignored (they are not bad
lines for --strict). Trials without a trial_end (a cut session) are ignored as
unfinished.

Options:
  --by KEY           also estimate per group: subject, trial (the trial index
                     within each subject: 1 = its first counted trial, in the
                     order FILES are given) or condition
  --blame RULE       all (default, the thesis's rule) or last (only the module
                     that faulted is blamed)
  --soft-errors HOW  fail (default: a soft error is a failed execution) or
                     fold (it is time spent in the module: its duration goes
                     to the retry after it), for task files that model the
                     module's failures only as hard faults
  --json             print one JSON object (format vap-stats/1) instead of the
                     tables; an undefined SD or variance (fewer than two
                     values) is null; "trials" counts the finished,
                     non-aborted trials
  --strict           exit 2, printing no tables, if any line is malformed or
                     does not fit its trial
  --task TASK.yaml   the task file: orders the modules by its subtasks and
                     labels costs with its cost_unit (default: the task file
                     named in the first session.json, if readable)
  --into OUT.yaml    write a copy of the task file with the p and cost of
                     every module replaced by the estimates (only those
                     numbers change: comments and layout are kept, a comment
                     line is added at the top); modules without data keep
                     their values and are listed on stderr. Needs --task or a
                     session.json naming a readable task file. OUT.yaml must
                     not be the task file itself (see --in-place); another
                     existing OUT.yaml is replaced
  --in-place         replace the --task file itself with that copy (needs
                     --task; not with --into)
  --per-node         with --into or --in-place: also estimate every module
                     per task graph node, for subtasks that run at two or
                     more nodes (same blame and soft-error rules), print that
                     table, and give every group of such a node explicit
                     per-mode edge p in the copy: {autonomous: a, manual: m},
                     times the edge's share in a group of several edges (a
                     group that already gives its own p is left as it is, with
                     a warning). Each node estimate rests on fewer runs than
                     its module's: its interval is wider
  -h, --help         show this help

OUT.yaml (or the task file, with --in-place) is replaced atomically: the
copy is written to a temporary file in the same folder, synced to disk and
renamed over it, so a crash leaves the old file or the new one, never a mix;
the file keeps its permissions.

Exit codes: 0 success, 2 bad arguments (also --into naming the task file),
unreadable files, an invalid task file or (with --strict) a bad line, 1
anything else (e.g. OUT.yaml cannot be written: the message says why).
)";

struct Options {
  std::vector<std::string> files;
  StatsOptions stats;
  bool json = false;
  bool strict = false;
  std::optional<std::string> task;
  std::optional<std::string> into;
  bool in_place = false;
  bool per_node = false;
};

using cli::UsageError;

GroupBy group_by(const std::string& v) {
  if (v == "subject") return GroupBy::Subject;
  if (v == "trial") return GroupBy::Trial;
  if (v == "condition") return GroupBy::Condition;
  throw UsageError{"--by must be subject, trial or condition, got '" + v + "'"};
}

Blame blame(const std::string& v) {
  if (v == "all") return Blame::All;
  if (v == "last") return Blame::Last;
  throw UsageError{"--blame must be all or last, got '" + v + "'"};
}

// The options that need or exclude one another.
void check_combination(const Options& o) {
  if (o.files.empty()) throw UsageError{"no session folders or events files given"};
  if (o.in_place && o.into)
    throw UsageError{"--in-place replaces the --task file: give --into or --in-place, not both"};
  if (o.in_place && !o.task) throw UsageError{"--in-place needs --task TASK.yaml (the file it replaces)"};
  if (o.per_node && !o.into && !o.in_place) {
    throw UsageError{
        "--per-node needs --into OUT.yaml (or --in-place): the node estimates are written on the edges "
        "of the task file"};
  }
}

Options parse_arguments(const std::vector<std::string>& args, bool& help) {
  Options o;
  bool by_given = false, blame_given = false, soft_given = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string a = args[i];
    std::optional<std::string> inline_value;
    if (a.rfind("--", 0) == 0 && a.find('=') != std::string::npos) {
      inline_value = a.substr(a.find('=') + 1);
      a = a.substr(0, a.find('='));
    }
    auto value = [&](const char* name) {
      if (inline_value) return *inline_value;
      if (i + 1 >= args.size()) throw UsageError{std::string(name) + " needs a value"};
      return args[++i];
    };
    auto flag = [&](const char* name) {
      if (inline_value) throw UsageError{std::string(name) + " takes no value"};
    };
    if (a == "-h" || a == "--help") {
      flag("--help");
      help = true;
    } else if (a == "--json") {
      flag("--json");
      o.json = true;
    } else if (a == "--strict") {
      flag("--strict");
      o.strict = true;
    } else if (a == "--by") {
      if (by_given) throw UsageError{"--by given twice"};
      by_given = true;
      o.stats.by = group_by(value("--by"));
    } else if (a == "--blame") {
      if (blame_given) throw UsageError{"--blame given twice"};
      blame_given = true;
      o.stats.blame = blame(value("--blame"));
    } else if (a == "--soft-errors") {
      if (soft_given) throw UsageError{"--soft-errors given twice"};
      soft_given = true;
      const std::string v = value("--soft-errors");
      const std::optional<SoftErrors> rule = parse_soft_errors(v);
      if (!rule) throw UsageError{"--soft-errors must be fail or fold, got '" + v + "'"};
      o.stats.soft_errors = *rule;
    } else if (a == "--task") {
      if (o.task) throw UsageError{"--task given twice"};
      o.task = value("--task");
      if (o.task->empty()) throw UsageError{"--task needs a file name"};
    } else if (a == "--into") {
      if (o.into) throw UsageError{"--into given twice"};
      o.into = value("--into");
      if (o.into->empty()) throw UsageError{"--into needs a file name"};
    } else if (a == "--in-place") {
      flag("--in-place");
      o.in_place = true;
    } else if (a == "--per-node") {
      flag("--per-node");
      o.per_node = true;
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      throw UsageError{"unknown option '" + args[i] + "'"};
    } else {
      o.files.push_back(args[i]);
    }
  }
  if (!help) check_combination(o);
  return o;
}

std::string module_name(const std::pair<std::string, Mode>& m) { return "'" + m.first + "' " + to_string(m.second); }

// Where --into / --in-place write: --in-place replaces the file the task
// path leads to (through symbolic links); --into must not be the task file.
std::string output_path(const Options& o, const std::string& task_path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (o.in_place) {
    const fs::path target = fs::canonical(task_path, ec);
    return ec ? task_path : target.string();
  }
  if (fs::equivalent(*o.into, task_path, ec)) {
    throw UsageError{"--into " + *o.into + " is the task file " + task_path +
                     " itself: give another output file, or --in-place to replace the task file"};
  }
  return *o.into;
}

// The task file --into or --in-place copies, as read.
struct TaskSource {
  const std::string& text;
  const Task& task;
  const std::string& path;
};

// Writes the copy of the task with the estimates (and, with --per-node, the
// node estimates as edge p) to `written`, atomically; says on `err` what it
// kept and left alone.
IntoResult write_task_copy(const Options& o, const TaskSource& source, std::size_t sessions, const StatsReport& report,
                           const std::vector<NodeEstimate>& nodes, const std::string& written, std::ostream& err) {
  std::ostringstream header;
  header << "vap-stats " << (o.in_place ? "--in-place" : "--into") << ": p and cost estimated from "
         << report.all.trials << " trials (blame " << to_string(o.stats.blame) << ") of " << sessions
         << (sessions == 1 ? " session" : " sessions") << (o.per_node ? "; edge p per node (--per-node)" : "")
         << "; task file " << source.path;
  std::string comment = header.str();
  for (char& c : comment) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  IntoResult into = write_estimates_into(source.text, source.task, report.all.modules, comment, nodes);
  const std::string why = write_file_atomic(written, into.text);
  if (!why.empty()) throw std::runtime_error("cannot write " + why);
  for (const auto& m : into.kept) {
    const Module& module = *source.task.subtasks[source.task.subtask_index(m.first)].module(m.second);
    err << "vap-stats: no data for " << module_name(m) << ": " << written << " keeps p " << module.p << ", cost "
        << module.cost << "\n";
  }
  for (const auto& m : into.unknown) {
    err << "vap-stats: warning: " << source.path << " has no " << module_name(m) << " module: its estimate is not"
        << " written\n";
  }
  for (const std::string& w : into.warnings) err << "vap-stats: warning: " << w << "\n";
  return into;
}

}  // namespace

int run_vap_stats(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  return cli::run_reporting_errors("vap-stats", err, [&]() -> int {
    bool help = false;
    const Options o = parse_arguments(args, help);
    if (help) {
      out << kUsage;
      return kExitOk;
    }
    // The task given on the command line is read first: a bad one is an argument error.
    std::optional<Task> task;
    std::string task_text, task_path;
    if (o.task) {
      task_path = *o.task;
      task_text = read_task_text(task_path);
      task = parse_task(task_text, task_path);
    }

    const SessionData data = read_sessions(o.files);
    for (const SessionWarning& w : data.warnings) err << w.text() << "\n";
    if (data.warning_count > data.warnings.size()) {
      err << "vap-stats: warning: " << data.warning_count - data.warnings.size() << " more warnings not shown\n";
    }
    if (o.strict && data.bad_lines() > 0) {
      err << "vap-stats: error: --strict: " << data.bad_lines() << " malformed or inconsistent line"
          << (data.bad_lines() == 1 ? "" : "s") << "\n";
      return kExitInvalid;
    }

    if (!task) {
      for (const SessionFile& f : data.files) {
        if (!f.task_path) continue;
        try {
          task_text = read_task_text(*f.task_path);
          task = parse_task(task_text, *f.task_path);
          task_path = *f.task_path;
        } catch (const TaskError& e) {
          err << e.what() << "\n"
              << "vap-stats: warning: the task file named in the session cannot be used\n";
        }
        break;
      }
    }
    const bool write_task = o.into || o.in_place;
    if (write_task && !task) {
      err << "vap-stats: error: --into needs a task file: give --task TASK.yaml (no session.json names a readable "
             "one)\n";
      return kExitInvalid;
    }

    const StatsReport report = compute_stats(data, o.stats, task ? &*task : nullptr);
    if (task) {
      for (const ModuleEstimate& m : report.all.modules) {
        if (task->subtask_index(m.subtask) < 0) {
          err << "vap-stats: warning: subtask '" << m.subtask << "' of the sessions is not in " << task_path << "\n";
        }
      }
    }

    std::optional<IntoResult> into;
    std::string written;
    std::vector<NodeEstimate> nodes;
    if (write_task) {
      written = output_path(o, task_path);
      if (o.per_node) nodes = estimate_nodes(trial_pointers(data), o.stats.blame, *task, o.stats.soft_errors);
      into = write_task_copy(o, {task_text, *task, task_path}, data.files.size(), report, nodes, written, err);
    }

    if (o.json) {
      write_stats_json(out, report);
    } else {
      write_stats_text(out, report, data, task ? task->cost_unit : "");
      if (o.per_node) {
        out << "\n";
        write_node_estimates_text(out, nodes);
      }
      if (into) {
        out << "\nWrote " << written << ": " << into->replaced.size() << " modules estimated, " << into->kept.size()
            << " kept";
        if (o.per_node) out << ", edge p per node at " << into->nodes.size() << " nodes";
        out << "\n";
      }
    }
    return kExitOk;
  });
}

}  // namespace vap::planner
