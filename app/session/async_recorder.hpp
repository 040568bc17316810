// The session recorder on its own thread, for callers that must never wait
// for the disk: the station's GUI thread, which also delivers the keyboard
// e-stop. A Recorder (recorder.hpp) can block for as long as a write or an
// fsync takes (a trial_end fsyncs; a slow or failing USB disk takes seconds);
// here every call only puts a request in a queue and returns, and one worker
// thread, which owns the Recorder, carries the requests out in order.
//
// Times: each request is stamped with the clock when it is made, and the
// worker hands that time to the Recorder, so `t` and every `duration` are the
// times of the calls, however late the worker writes them.
//
// The queue is bounded (AsyncRecorderOptions::capacity). When it is full:
//   * note() drops the note and counts it (status().notes_dropped): notes
//     are commentary, never data the statistics use;
//   * every other call (trials, modules, e-stops, open, close, session
//     info) waits for room (counted in status().waits_for_room): a trial_end
//     or an e-stop is never lost. The worker takes requests as fast as the
//     disk allows, so a caller waits only once `capacity` requests are
//     stuck behind a stalled disk; make the safety action (stopping the
//     robot) before recording it.
// A recorder that has stopped (status().failed, e.g. the disk is full)
// carries out requests at once (each is refused), so the queue does not fill
// behind it.
//
// Results: a call returns nothing; status() is the Recorder's status after
// the last request carried out, plus the state of the queue and of the last
// open() (`opening` while one is queued or running, then `open` or
// `open_error`). on_status_changed (an option) runs on the worker after each
// request, e.g. to wake the GUI, which then reads status().
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "planner/executive.hpp"
#include "session/recorder.hpp"

namespace vap::session {

struct AsyncRecorderOptions {
  // The Recorder's options. Its `clock` stamps the requests when they are
  // made (on the caller's thread).
  RecorderOptions recorder;
  // Requests that may wait in the queue (at least 1).
  std::size_t capacity = 4096;
  // Test hook: runs on the worker before each request is carried out (e.g.
  // blocks until released, standing for a slow disk).
  std::function<void()> before_request;
  // Runs on the worker after each request (status() then shows its result),
  // e.g. to post a queued signal to the GUI. Neither hook may call the
  // AsyncRecorder: the worker would wait for itself.
  std::function<void()> on_status_changed;
};

struct AsyncRecorderStatus : RecorderStatus {
  bool opening = false;              // an open() is queued or running
  std::string open_error;            // why the last open() failed ("" when it opened, or before any)
  std::size_t queued = 0;            // requests waiting for the worker
  std::uint64_t notes_dropped = 0;   // note() calls dropped because the queue was full
  std::uint64_t waits_for_room = 0;  // calls that waited because the queue was full
};

class AsyncRecorder {
 public:
  explicit AsyncRecorder(AsyncRecorderOptions options = {});
  // Carries out every queued request, closes the session and joins the worker.
  ~AsyncRecorder();
  AsyncRecorder(const AsyncRecorder&) = delete;
  AsyncRecorder& operator=(const AsyncRecorder&) = delete;

  // As the Recorder calls of the same names, queued (see the header comment).
  void open(std::string dir, SessionInfo info);
  void update_info(SessionInfo info);
  void close();
  void record(planner::ExecutiveEvent event);
  void estop(bool engaged, std::string source);
  void estop_resolved(int trial, std::string choice);
  void note(std::string text);
  void level_changed(int level, std::string planner);
  void set_min_free_bytes(std::uint64_t bytes);

  // Waits until every request made before this call has been carried out
  // (for tests and shutdown; never from the GUI thread while a trial runs).
  void flush();
  AsyncRecorderStatus status() const;
  ResumeReport resume_report() const;

 private:
  struct Request {
    std::function<bool(Recorder&)> call;
    std::chrono::steady_clock::time_point made;
    bool is_open = false;
  };

  void post(std::function<bool(Recorder&)> call, bool droppable, bool is_open = false);
  void run();
  void carry_out(Request& request);

  AsyncRecorderOptions options_;
  std::function<std::chrono::steady_clock::time_point()> caller_clock_;
  std::chrono::steady_clock::time_point request_time_{};  // worker thread only
  Recorder recorder_;                                     // worker thread only (after construction)

  mutable std::mutex mutex_;
  std::condition_variable work_;  // a request or stop for the worker
  std::condition_variable room_;  // the queue has room
  std::condition_variable done_;  // a request was carried out
  std::deque<Request> queue_;
  std::uint64_t posted_ = 0;
  std::uint64_t finished_ = 0;
  bool stopping_ = false;
  AsyncRecorderStatus status_;
  ResumeReport resume_;
  std::thread worker_;  // last: starts after everything above is built
};

}  // namespace vap::session
