#include "session/async_recorder.hpp"

#include <algorithm>
#include <utility>

namespace vap::session {

namespace {

RecorderOptions worker_options(RecorderOptions options, const std::chrono::steady_clock::time_point* request_time) {
  // The Recorder reads the time of the request being carried out, not the
  // time the worker gets to it.
  options.clock = [request_time] { return *request_time; };
  return options;
}

std::function<std::chrono::steady_clock::time_point()> caller_clock(const RecorderOptions& options) {
  if (options.clock) return options.clock;
  return [] { return std::chrono::steady_clock::now(); };
}

}  // namespace

AsyncRecorder::AsyncRecorder(AsyncRecorderOptions options)
    : options_(std::move(options)),
      caller_clock_(caller_clock(options_.recorder)),
      recorder_(worker_options(options_.recorder, &request_time_)) {
  options_.capacity = std::max<std::size_t>(options_.capacity, 1);
  worker_ = std::thread([this] { run(); });
}

AsyncRecorder::~AsyncRecorder() {
  post(
      [](Recorder& r) {
        r.close();
        return true;
      },
      false);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  work_.notify_all();
  worker_.join();
}

void AsyncRecorder::post(std::function<bool(Recorder&)> call, bool droppable, bool is_open) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (queue_.size() >= options_.capacity) {
    if (droppable) {
      ++status_.notes_dropped;
      return;
    }
    ++status_.waits_for_room;
    room_.wait(lock, [this] { return queue_.size() < options_.capacity; });
  }
  queue_.push_back(Request{std::move(call), caller_clock_(), is_open});
  ++posted_;
  if (is_open) status_.opening = true;
  status_.queued = queue_.size();
  lock.unlock();
  work_.notify_one();
}

void AsyncRecorder::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    work_.wait(lock, [this] { return stopping_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopping, and everything is carried out
    Request request = std::move(queue_.front());
    queue_.pop_front();
    status_.queued = queue_.size();
    lock.unlock();
    room_.notify_one();
    carry_out(request);
    lock.lock();
  }
}

void AsyncRecorder::carry_out(Request& request) {
  if (options_.before_request) options_.before_request();
  request_time_ = request.made;
  const bool ok = request.call(recorder_);
  const RecorderStatus now = recorder_.status();
  const ResumeReport resume = recorder_.resume_report();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    static_cast<RecorderStatus&>(status_) = now;
    resume_ = resume;
    if (request.is_open) {
      status_.open_error = ok ? "" : now.error;
      status_.opening = std::any_of(queue_.begin(), queue_.end(), [](const Request& r) { return r.is_open; });
    }
    ++finished_;
  }
  done_.notify_all();
  if (options_.on_status_changed) options_.on_status_changed();
}

void AsyncRecorder::flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  const std::uint64_t target = posted_;
  done_.wait(lock, [&] { return finished_ >= target; });
}

AsyncRecorderStatus AsyncRecorder::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

ResumeReport AsyncRecorder::resume_report() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return resume_;
}

void AsyncRecorder::open(std::string dir, SessionInfo info) {
  post([dir = std::move(dir), info = std::move(info)](Recorder& r) { return r.open(dir, info); }, false, true);
}

void AsyncRecorder::update_info(SessionInfo info) {
  post([info = std::move(info)](Recorder& r) { return r.update_info(info); }, false);
}

void AsyncRecorder::close() {
  post(
      [](Recorder& r) {
        r.close();
        return true;
      },
      false);
}

void AsyncRecorder::record(planner::ExecutiveEvent event) {
  post([event = std::move(event)](Recorder& r) { return r.record(event); }, false);
}

void AsyncRecorder::estop(bool engaged, std::string source) {
  post([engaged, source = std::move(source)](Recorder& r) { return r.estop(engaged, source); }, false);
}

void AsyncRecorder::estop_resolved(int trial, std::string choice) {
  post([trial, choice = std::move(choice)](Recorder& r) { return r.estop_resolved(trial, choice); }, false);
}

void AsyncRecorder::note(std::string text) {
  post([text = std::move(text)](Recorder& r) { return r.note(text); }, true);
}

void AsyncRecorder::level_changed(int level, std::string planner) {
  post([level, planner = std::move(planner)](Recorder& r) { return r.level_changed(level, planner); }, false);
}

void AsyncRecorder::set_min_free_bytes(std::uint64_t bytes) {
  post(
      [bytes](Recorder& r) {
        r.set_min_free_bytes(bytes);
        return true;
      },
      false);
}

}  // namespace vap::session
