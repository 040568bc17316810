// The session recorder: writes a session folder exactly as docs/sessions.md
// says, `session.json` and `events.jsonl`, and survives crashes of the
// station. No ROS, no Qt: the
// station, the headless core and the tests all use it.
//
// Files:
//   session.json  one object: {"format": "vap-session/1", "subject",
//                 "condition", "notes", "task" (name), "task_path",
//                 "task_sha256", "station_version", "start" (wall-clock
//                 start of the session, ISO 8601 UTC, "2024-05-01T12:34:56.789Z"),
//                 "topics" (array of strings)}. Always replaced atomically
//                 (write_file_atomic: temp file in the folder + fsync +
//                 rename + fsync of the folder), so a reader sees the old or
//                 the new file, never half. A folder belongs to one subject:
//                 open() refuses a folder whose session.json names another
//                 subject (or is not a session file), and touches nothing.
//   events.jsonl  one JSON object per line, keys in this order: "event" (the
//                 docs/sessions.md event name), "t", then the event's fields as in
//                 docs/sessions.md's table, e.g.
//     {"event":"module_end","t":12.5,"trial":3,"node":"n_xy","subtask":"xy","mode":"manual","outcome":"success","duration":3.25}
//
// E-stops (a module's cost is its execution time, thesis §2.1; time the
// robot was held by an e-stop is not the module's execution): estop(true)
// during a trial starts a pause of every open module (and of modules started
// while it lasts); the pause ends at estop_resolved() (the operator's
// choice: resume, fail or abort) or at the module's end. A module_end's
// `duration` is its time minus its paused time, so it is no longer the
// difference of the two lines' `t` when an e-stop came in between. The reset
// (estop(false)) does not end the pause: nothing moves until the choice.
//
// Time: `t` is seconds since the session started on std::chrono::steady_clock
// (injectable), kept in whole microseconds, so without an e-stop
// `duration` is exactly the difference of the two lines' `t`. Reopening a session continues the time
// base: t resumes from the last event's t in the file (the time the station
// was down is unknown to a monotonic clock and counts as zero), so `t` never
// goes back within a file.
//
// Trial numbers: the recorder numbers trials within the session, 1, 2, ...,
// continuing after a reopen (from the highest trial_start in the file). The
// executive restarts at 1 after a task reload, so record() ignores the
// executive's trial numbers and writes the recorder's own: every event
// between a trial_start and its trial_end carries that trial's number.
//
// Durability (why it is safe to SIGKILL the station or pull the plug):
//   * each line is serialised whole first (at most kMaxLineBytes, else it is
//     refused, never truncated) and written with ONE write(2) on an O_APPEND
//     descriptor: there is no user-space buffer, so "flushed" is immediate and
//     a killed process loses nothing that was written;
//   * fsync at every trial_end, at open and at close: a trial whose trial_end
//     call returned true (with status().last_sync_t updated) survives power loss;
//   * a short write is undone at once (ftruncate back to the line start), so
//     the file never holds half a line while the recorder runs; a crash can
//     still cut the last line, and open() repairs that: from the end, lines
//     that are cut (no '\n') or are not a JSON object are dropped (ftruncate to
//     the end of the last complete valid line, then fsync). Invalid lines
//     further up are kept (vap-stats reports them); nothing valid is dropped
//     except a complete object whose '\n' was cut;
//   * a trial left open by the crash (a trial_start without trial_end) is
//     closed on reopen with `trial_end` outcome `aborted` (at the last event's
//     t) and a `note` saying so, so every trial in a file has its end;
//     close() likewise aborts a trial still open;
//   * the events file is flock()ed while open: a second recorder on the same
//     folder (two stations) is refused; the lock dies with the process.
//
// Errors never throw out of the recorder and never crash the station. A
// failed write, fsync or truncate (ENOSPC, EIO, EFBIG ...) puts it in the
// failed state: status().failed, status().error says why, every later event is
// ignored (returns false) and the file stays valid. A free-space guard runs
// before every write: below min_free_bytes on the folder's file system
// (statvfs) the recorder stops with "disk nearly full: N bytes free" and
// writes nothing more. A line over kMaxLineBytes (a giant note) is refused
// (status().lines_refused, last_refusal) and the recorder goes on.
//
// Threads: every member function locks one mutex, so the GUI, a worker and
// the e-stop handler may all record; but each call can wait for the disk
// (write, fsync): a GUI records through AsyncRecorder (async_recorder.hpp).
//
// Level changes: planner::Executive::set_plan already emits level_changed,
// so a station that records the executive's events must not also call
// level_changed() for the same change.
//
// The SHA-256 of the task file comes from OpenSSL's libcrypto (EVP).
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "planner/executive.hpp"
#include "planner/task.hpp"
#include "session/atomic_file.hpp"

namespace vap::session {

inline constexpr const char* kSessionFormat = "vap-session/1";
inline constexpr const char* kSessionFile = "session.json";
inline constexpr const char* kEventsFile = "events.jsonl";
// Longest line written, '\n' included.
inline constexpr std::size_t kMaxLineBytes = 64u * 1024u;
inline constexpr std::uint64_t kDefaultMinFreeBytes = 64ull * 1024ull * 1024ull;

// What session.json says about the session.
struct SessionInfo {
  std::string subject;
  std::string condition;
  std::string notes;  // the operator's / experimenter's notes
  std::string task_name;
  std::string task_path;
  // Hex SHA-256 of the task file; when empty, open() computes it from
  // task_path (it stays empty if the file cannot be read).
  std::string task_sha256;
  std::string station_version;
  std::vector<std::string> topics_recorded;  // ROS topics in record.bag
};

// The `source` values of an `estop` event and the `choice` values of an
// `estop_resolved` event (docs/sessions.md).
inline constexpr const char* kEstopSources[] = {"key", "joystick", "topic", "signal", "api"};
inline constexpr const char* kEstopChoices[] = {"resume", "fail", "abort"};

// Lower-case hex SHA-256 (FIPS 180-4) of `data`.
std::string sha256_hex(std::string_view data);
// Of a file's bytes; nullopt when it cannot be read.
std::optional<std::string> sha256_file(const std::string& path);

// The system calls the recorder's durability rests on, behind a narrow
// interface so that a test can make them fail (conventions §12). Same
// contract as the POSIX calls: -1 and errno on failure.
class SystemCalls {
 public:
  virtual ~SystemCalls() = default;
  virtual std::int64_t write(int fd, const void* data, std::size_t size) = 0;
  virtual int fsync(int fd) = 0;
  virtual int ftruncate(int fd, std::int64_t length) = 0;
  // Bytes available to unprivileged users on the file system holding
  // `path` (statvfs f_bavail * f_frsize); nullopt when statvfs fails.
  virtual std::optional<std::uint64_t> free_bytes(const std::string& path) = 0;
};
// The real ones (::write, ::fsync, ::ftruncate, ::statvfs).
std::shared_ptr<SystemCalls> posix_system_calls();

struct RecorderOptions {
  // Free-space guard; 0 turns it off.
  std::uint64_t min_free_bytes = kDefaultMinFreeBytes;
  // Monotonic clock of `t` (default std::chrono::steady_clock::now).
  std::function<std::chrono::steady_clock::time_point()> clock;
  // Wall clock of `wall` and session.json's `start` (default system_clock::now).
  std::function<std::chrono::system_clock::time_point()> wall_clock;
  // Null: posix_system_calls().
  std::shared_ptr<SystemCalls> system;
};

// What open() found in an existing session folder.
struct ResumeReport {
  bool resumed = false;                  // events.jsonl existed and was not empty
  std::uint64_t lines_kept = 0;          // complete lines left in the file
  std::uint64_t invalid_lines_kept = 0;  // not JSON objects, but followed by valid lines
  std::uint64_t lines_dropped = 0;       // the cut / invalid tail
  std::uint64_t bytes_dropped = 0;
  int last_trial = 0;    // highest trial_start in the file
  double last_t = 0.0;   // t of the last event: the new time base
  int closed_trial = 0;  // the trial left open, closed as aborted (0: none)
  // One line for a log or the status bar ("resumed: 120 lines kept, 37 bytes
  // of a cut last line dropped, trial 5 closed as aborted").
  std::string summary() const;
};

struct RecorderStatus {
  bool open = false;
  bool failed = false;  // stopped by an error; `error` says why
  std::string error;    // also why open() failed
  std::string dir;
  std::uint64_t lines_written = 0;  // since open()
  std::uint64_t bytes_written = 0;
  std::uint64_t syncs = 0;            // successful fsyncs of events.jsonl
  std::optional<double> last_sync_t;  // session t of the last one
  std::uint64_t lines_refused = 0;    // over kMaxLineBytes
  std::string last_refusal;
  // Calls that made no sense (a module event outside a trial, a module_end
  // without its module_start, a trial_start while a trial is open); what
  // was done about it is in `last_anomaly`.
  std::uint64_t anomalies = 0;
  std::string last_anomaly;
  int trial = 0;  // the current or last trial (recorder numbering)
  bool in_trial = false;
};

class Recorder {
 public:
  explicit Recorder(RecorderOptions options = {});
  ~Recorder();  // close()
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // Refuses (false, status().error names the folder and both subjects) a
  // folder whose session.json names a subject other than info.subject, and
  // one whose session.json is not a session file; then nothing is touched.
  // Otherwise creates `dir` if needed, (re)writes session.json, opens events.jsonl
  // (repairing it when it exists, see the header comment) and appends
  // `session_start`. On reopen, session.json keeps its `start` and takes the
  // other fields from `info`. False (status().error says why) when the folder
  // or files cannot be made, the folder is in use by another recorder, or the
  // free-space guard trips; then nothing more is written. Closes a session
  // already open first.
  bool open(const std::string& dir, const SessionInfo& info);
  // Aborts a trial still open, fsyncs and closes. Idempotent.
  void close();
  bool is_open() const;

  // Replaces session.json atomically with `info` (same `start`), e.g. when
  // the experimenter edits the notes. False when it could not be written
  // (the old file is then untouched).
  bool update_info(const SessionInfo& info);

  // Events. Each returns true when its line is in the file (and for
  // trial_end, synced to disk); false when refused, failed or closed.
  bool trial_start(int level, const std::string& planner,
                   const std::vector<std::pair<std::string, planner::Mode>>& plan);
  bool module_start(const std::string& node, const std::string& subtask, planner::Mode mode);
  bool module_end(const std::string& node, const std::string& subtask, planner::Mode mode,
                  planner::ModuleOutcome outcome);
  // `reason` (why a trial failed, e.g. the executive's "dead end ...") is not
  // a trial_end field in docs/sessions.md: when not empty it is written as a
  // `note` just before the trial_end.
  bool trial_end(planner::TrialOutcome outcome, const std::string& reason = {});
  bool level_changed(int level, const std::string& planner);
  // `source` is one of kEstopSources; another value is refused (an anomaly,
  // nothing written). See "E-stops" above for what engaged=true pauses.
  bool estop(bool engaged, const std::string& source);
  // What the operator chose for the module an e-stop paused: one of
  // kEstopChoices (another value is refused). Ends the pause. Written with
  // the recorder's number of the open trial; `trial` (the caller's number,
  // e.g. the executive's) is not written, as in record(). Outside a trial:
  // an anomaly, not written.
  bool estop_resolved(int trial, const std::string& choice);
  bool note(const std::string& text);
  // One of the executive's events, mapped to the calls above (its trial
  // number ignored: see "Trial numbers").
  bool record(const planner::ExecutiveEvent& event);

  // Seconds since the session started (the `t` the next event would get).
  double now() const;
  RecorderStatus status() const;
  ResumeReport resume_report() const;
  // Changes the free-space guard of an open recorder.
  void set_min_free_bytes(std::uint64_t bytes);

 private:
  struct OpenModule {
    std::string node;
    std::string subtask;
    std::int64_t start_us = 0;
    std::int64_t paused_us = 0;  // e-stop pauses that ended before now
  };

  std::int64_t now_us_locked() const;
  bool write_line_locked(const std::string& line);
  bool sync_locked();
  void fail_locked(std::string why);
  void anomaly_locked(std::string what);
  bool note_locked(const std::string& text);
  bool trial_end_locked(planner::TrialOutcome outcome, const std::string& reason);
  bool write_session_json_locked(const SessionInfo& info);
  std::int64_t paused_us_locked(const OpenModule& module, std::int64_t now_us) const;
  void end_pause_locked(std::int64_t now_us);
  void close_locked();

  mutable std::mutex mutex_;
  RecorderOptions options_;
  std::shared_ptr<SystemCalls> sys_;
  int fd_ = -1;
  std::string dir_;
  std::string start_wall_;  // session.json `start`
  std::uint64_t size_ = 0;  // bytes in events.jsonl (the next line's start)
  // t = offset_us_ + (clock() - base_), never below last_t_us_.
  std::chrono::steady_clock::time_point base_{};
  std::int64_t offset_us_ = 0;
  mutable std::int64_t last_t_us_ = 0;
  int trial_ = 0;
  bool in_trial_ = false;
  std::int64_t trial_start_us_ = 0;
  std::vector<OpenModule> modules_;
  std::optional<std::int64_t> paused_since_us_;  // an e-stop holds the open modules
  ResumeReport resume_;
  RecorderStatus status_;
};

}  // namespace vap::session
