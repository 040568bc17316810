// Reading recorded sessions and estimating module statistics
// (docs/sessions.md, "Estimation"): per subtask and mode the number of
// executions n, the failures under a blame rule, p = 1 - failures / n with a
// 95% Wilson score interval and the mean cost with its sample standard
// deviation; per autonomy level the fixed-level summary of thesis tables 2.1
// and 2.2 and the favoured level.
//
// Input is untrusted. Events files are read line by line with a bounded
// buffer (kMaxEventLineBytes); every line that is not a valid event is
// reported as a SessionWarning ("FILE:LINE: warning: WHAT") and skipped.
// Only an unreadable file throws (SessionInputError).
//
// How trials are identified (per events file):
// - trial_start opens trial N; module_end events of trial N belong to it; the
//   trial_end of trial N closes it. A trial that never gets its trial_end
//   (the session was cut, or another trial_start came first) is *unfinished*
//   and ignored (counted in SessionData::unfinished_trials, with a warning).
// - module_start / module_end / trial_end outside an open trial, or naming
//   another trial number than the open one, are inconsistent: warned, ignored.
// - A trial_start repeating the open trial's number is a duplicate line:
//   warned, ignored. A trial_start reusing the number of a trial that already
//   ended in this file is warned and that whole trial is ignored (it is most
//   likely a copied block; trial numbers are unique within a file).
// - The subject and condition of a trial are those of the last session_start
//   before it, else session.json's, else "".
// - The *trial index* (grouping --by trial, the thesis's learning effect) of a
//   counted (finished, non-aborted) trial is its rank among the subject's
//   counted trials, in the order the files were given and then line order:
//   1 for each subject's first counted trial, 2 for the second, ...
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "planner/executive.hpp"
#include "planner/task.hpp"

namespace vap::planner {

// Longest events line read; a longer one is skipped without being held in memory.
constexpr std::size_t kMaxEventLineBytes = std::size_t{1} << 20;  // 1 MiB
// Largest session.json read.
constexpr std::size_t kMaxSessionJsonBytes = std::size_t{1} << 20;
// Deepest JSON nesting accepted on a line (events nest two levels).
constexpr int kMaxEventJsonDepth = 32;
// 97.5% quantile of the standard normal: the z of a 95% interval.
constexpr double kZ95 = 1.959963984540054;

enum class Blame : std::uint8_t {
  All,   // docs/sessions.md default: successes before a later hard fault count as failures
  Last,  // only the module that faulted is blamed
};
enum class GroupBy : std::uint8_t { None, Subject, Trial, Condition };

const char* to_string(Blame blame);  // "all", "last"

// What a soft error (the operator re-attempts the subtask in place) counts as.
enum class SoftErrors : std::uint8_t {
  Fail,  // docs/sessions.md default: a failed execution of the module
  // Time spent in the module: its duration is added to the retry that
  // follows it, and the module's execution is the retry's outcome. For a task
  // file that models the module's failures only as hard faults (a reset),
  // counting a soft error as a failure would charge it a reset and a whole
  // new attempt, where the station only retried in place.
  Fold,
};
const char* to_string(SoftErrors soft_errors);  // "fail", "fold"
// "fail" or "fold" (the command lines' --soft-errors); nullopt otherwise.
std::optional<SoftErrors> parse_soft_errors(const std::string& text);
const char* to_string(GroupBy by);   // "none", "subject", "trial", "condition"

// Thrown for a file that cannot be opened or read.
class SessionInputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SessionWarning {
  enum class Kind : std::uint8_t {
    Malformed,     // the line is not a valid event (syntax, types, fields, size, encoding)
    Inconsistent,  // a valid event that does not fit (outside its trial, duplicate trial)
    Unfinished,    // a trial without trial_end
    Session,       // session.json missing or invalid
    Unknown,       // an event type or key this reader does not know: ignored, not a bad line
  };
  Kind kind = Kind::Malformed;
  std::string file;
  std::size_t line = 0;  // 1-based; 0 when the warning is about the whole file
  std::string message;

  // "FILE:LINE: warning: MESSAGE" (or "FILE: warning: MESSAGE" when line is 0).
  std::string text() const;
};

// One module execution (a module_end event).
struct ModuleRun {
  std::string subtask;
  Mode mode = Mode::Manual;
  ModuleOutcome outcome = ModuleOutcome::Success;
  double duration = 0.0;
  std::string node;  // the task graph node it ran at
};

// A trial's module runs with each soft error folded into the retry of the
// same module that follows it (SoftErrors::Fold: one execution, the durations
// added, the retry's outcome); a soft error that no retry follows is kept.
std::vector<ModuleRun> fold_soft_errors(const std::vector<ModuleRun>& runs);

// A finished trial (it has its trial_end), aborted or not.
struct TrialRecord {
  std::string file;      // the events file
  std::size_t line = 0;  // of its trial_start
  std::string subject;
  std::string condition;
  int trial = 0;                // the number recorded in the file
  int index = 0;                // trial index within the subject (see above); 0 for aborted trials
  int level = 0;                // of its trial_start
  std::string planner;          // of its trial_start
  std::vector<ModuleRun> runs;  // in file order
  TrialOutcome outcome = TrialOutcome::Success;
  double duration = 0.0;  // of its trial_end
};

// What session.json said (all optional).
struct SessionInfo {
  std::string subject;
  std::string condition;
  std::string task;       // task name
  std::string task_file;  // as written ("task_file", or "task_path")
  std::string task_sha256;
};

struct SessionFile {
  std::string events_path;               // the events.jsonl read
  std::optional<SessionInfo> info;       // from session.json (folder arguments only)
  std::optional<std::string> task_path;  // info's task file, resolved and readable
};

struct ReadOptions {
  // Warnings kept in SessionData::warnings; the rest are only counted.
  std::size_t max_warnings = 1000;
};

struct SessionData {
  std::vector<SessionFile> files;
  std::vector<TrialRecord> trials;       // finished trials, files in order, then line order
  std::vector<SessionWarning> warnings;  // the first ReadOptions::max_warnings
  std::size_t warning_count = 0;         // all of them
  std::size_t malformed_lines = 0;       // Kind::Malformed
  std::size_t inconsistent_lines = 0;    // Kind::Inconsistent
  std::size_t unfinished_trials = 0;     // Kind::Unfinished
  std::size_t unknown = 0;               // Kind::Unknown
  std::size_t lines = 0;                 // lines read

  // Lines that --strict refuses: malformed or inconsistent.
  std::size_t bad_lines() const { return malformed_lines + inconsistent_lines; }
};

// Reads one events stream (events.jsonl) into `data`. `file` labels warnings;
// `info` gives the default subject and condition. Never throws for content.
void read_events(std::istream& in, const std::string& file, const SessionInfo& info, SessionData& data,
                 const ReadOptions& options = {});

// Reads each path: a directory means DIR/events.jsonl and DIR/session.json
// (missing or invalid session.json is a warning), a file is an events file.
// Then numbers the trial indices. Throws SessionInputError for a path that
// cannot be read.
SessionData read_sessions(const std::vector<std::string>& paths, const ReadOptions& options = {});

// Sets TrialRecord::index (see the header comment). read_sessions calls it.
void number_trials(std::vector<TrialRecord>& trials);

// ---- Estimation

struct Interval {
  double low = 0.0;
  double high = 0.0;
};

// The Wilson score interval of a proportion successes / n (0 <= successes <= n,
// n >= 1), with quantile z: (phat + z²/2n ± z·sqrt(phat(1-phat)/n + z²/4n²)) / (1 + z²/n),
// clamped to [0, 1].
Interval wilson_interval(int successes, int n, double z = kZ95);

struct ModuleEstimate {
  std::string subtask;
  Mode mode = Mode::Manual;
  int n = 0;                         // module_end events (>= 1: modules without data are absent)
  int failures = 0;                  // under the blame rule
  double p = 0.0;                    // 1 - failures / n
  double p_low = 0.0, p_high = 0.0;  // 95% Wilson interval
  double cost = 0.0;                 // mean duration
  double cost_sd = std::numeric_limits<double>::quiet_NaN();  // sample SD; NaN when n < 2
};

struct LevelSummary {
  int level = 0;
  int trials = 0;  // non-aborted finished trials at this level
  int successes = 0;
  int failures = 0;
  double duration_mean = 0.0;
  double duration_var = std::numeric_limits<double>::quiet_NaN();  // sample variance; NaN when trials < 2
  double failure_rate = 0.0;                                       // failures / (successes + failures)
};

struct Estimates {
  int trials = 0;                       // counted trials: finished and not aborted
  int aborted = 0;                      // finished aborted trials (ignored)
  std::vector<ModuleEstimate> modules;  // see order_modules
  std::vector<LevelSummary> levels;     // by level
  std::optional<int> favoured_level;    // none without levels
};

// The favoured level (docs/sessions.md): least failure rate (compared exactly, as
// fractions), then least mean duration (equal within 1e-9 relative), then
// the higher level. nullopt when `levels` is empty.
std::optional<int> favoured_level(const std::vector<LevelSummary>& levels);

// Orders modules: by the task's subtask order when `task` is given (subtasks
// the task lacks come after, by id), else by id; autonomous before manual.
void order_modules(std::vector<ModuleEstimate>& modules, const Task* task);

// Estimates over `trials` (aborted ones are counted in `aborted` and ignored).
// With SoftErrors::Fold a module's soft errors and the retry after them are
// one execution (a soft error with no retry after it stays a failed one).
Estimates estimate(const std::vector<const TrialRecord*>& trials, Blame blame, const Task* task = nullptr,
                   SoftErrors soft_errors = SoftErrors::Fail);

// The success of one module at one task graph node: the estimates of
// `estimate`, split by the node each execution ran at. The thesis's model has
// one p per module, yet where a subtask can run at several nodes its success
// may depend on where it runs (§6.2.1: users did better lowering before
// rotating than after), and then the pooled p predicts neither order.
struct NodeEstimate {
  std::string node;
  std::string subtask;
  Mode mode = Mode::Manual;
  int n = 0;                         // executions at this node (>= 1)
  int failures = 0;                  // under the blame rule, as `estimate` counts them
  double p = 0.0;                    // 1 - failures / n
  double p_low = 0.0, p_high = 0.0;  // 95% Wilson interval
};

// The node estimates of the modules of every subtask that runs at two or more
// nodes of `task` (for a subtask at one node the node estimate is the module
// estimate, so there is none), counted exactly as `estimate` counts (blame
// rule, soft-error rule, aborted trials ignored). Executions recorded at a
// node the task lacks, or at a node that runs another subtask, are not
// counted. Task node order, autonomous before manual.
std::vector<NodeEstimate> estimate_nodes(const std::vector<const TrialRecord*>& trials, Blame blame, const Task& task,
                                         SoftErrors soft_errors = SoftErrors::Fail);

// Every trial of `data`, in order, as the estimators take them.
std::vector<const TrialRecord*> trial_pointers(const SessionData& data);

// The node estimates as a table (vap-stats --per-node).
void write_node_estimates_text(std::ostream& out, const std::vector<NodeEstimate>& nodes);

struct StatsOptions {
  Blame blame = Blame::All;
  GroupBy by = GroupBy::None;
  SoftErrors soft_errors = SoftErrors::Fail;
};

struct StatsReport {
  Blame blame = Blame::All;
  SoftErrors soft_errors = SoftErrors::Fail;
  GroupBy by = GroupBy::None;
  Estimates all;  // every file together
  // With `by`: group value -> its estimates. Subjects and conditions in
  // string order, trial indices in numeric order ("1", "2", ..., "10").
  std::vector<std::pair<std::string, Estimates>> groups;
};

// Groups only hold counted trials, so a group value appears only when it has one.
StatsReport compute_stats(const SessionData& data, const StatsOptions& options, const Task* task = nullptr);

// ---- Output

// The --json object of docs/sessions.md (format vap-stats/1), one line per module
// and level. NaN (an undefined SD or variance) is written as null.
void write_stats_json(std::ostream& out, const StatsReport& report);
// The human-readable tables. `cost_unit` labels costs when not empty.
void write_stats_text(std::ostream& out, const StatsReport& report, const SessionData& data,
                      const std::string& cost_unit = "");

// ---- Writing estimates into a task file (--into)

struct IntoResult {
  std::string text;                                    // the new task file
  std::vector<std::pair<std::string, Mode>> replaced;  // modules given estimates, task order
  std::vector<std::pair<std::string, Mode>> kept;      // task modules without data, task order
  std::vector<std::pair<std::string, Mode>> unknown;   // estimates the task has no module for
  std::vector<std::string> nodes;     // nodes whose groups were given per-mode edge p, task order
  std::vector<std::string> warnings;  // groups left as they were (their own explicit p), in words
};

// Replaces, in `task_text` (the text `task` was parsed from), the `p` and
// `cost` scalar of every module that has an estimate, at the locations the
// loader recorded (Subtask::module_locations): only those characters change,
// so comments and layout stay. A quoted scalar is replaced whole by a plain
// number. Values are written in their shortest round-trip form. Prepends
// `header_comment` (one line, without '#') when not empty. Throws
// std::runtime_error when a value cannot be located (e.g. it is shared
// through a YAML alias, or the text does not match the task).
//
// With `nodes` (estimate_nodes), every group of a node that has a node
// estimate gets explicit per-mode edge probabilities, so that the evaluator
// uses the module's success at that node (docs/task-files.md §5: an edge's
// explicit p replaces p x share). For each mode of the node's subtask the
// value is the node estimate, else the module estimate, else the file's
// module p; a single-edge group gets `p: {autonomous: a, manual: m}` on its
// edge, a group of several edges share x p on each (its `share:` entries are
// replaced). Flow-map edges get `, p: {...}` before their closing brace (or in
// place of their `share` entry), block-map edges a `p:` line at the edge's
// indentation (or in place of their `share:`). A group that already gives
// explicit p is the author's transition model: it is left as it is and named
// in `warnings`.
IntoResult write_estimates_into(const std::string& task_text, const Task& task,
                                const std::vector<ModuleEstimate>& modules, const std::string& header_comment = "",
                                const std::vector<NodeEstimate>& nodes = {});

}  // namespace vap::planner
