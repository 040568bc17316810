// Records chosen ROS topics to a bag: see bag_recorder.hpp.
#include "link/bag_recorder.hpp"

#include <ros/callback_queue.h>
#include <ros/master.h>
#include <ros/names.h>
#include <ros/ros.h>
#include <ros/subscription_callback_helper.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <sys/statvfs.h>
#include <topic_tools/shape_shifter.h>

#include <boost/function.hpp>
#include <boost/make_shared.hpp>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <set>
#include <system_error>
#include <thread>
#include <utility>

namespace vap::app {

namespace {

namespace fs = std::filesystem;
using SteadyClock = std::chrono::steady_clock;
using ShapeShifterEvent = ros::MessageEvent<topic_tools::ShapeShifter const>;

// Free bytes for an unprivileged writer on the file system of `dir`; -1 when
// statvfs fails (the guard then cannot judge and lets the write go on).
std::int64_t free_bytes_of(const std::string& dir) {
  struct statvfs s {};
  if (::statvfs(dir.c_str(), &s) != 0) return -1;
  const unsigned long long bytes =
      static_cast<unsigned long long>(s.f_bavail) * static_cast<unsigned long long>(s.f_frsize);
  constexpr unsigned long long kMax = static_cast<unsigned long long>(INT64_MAX);
  return static_cast<std::int64_t>(bytes > kMax ? kMax : bytes);
}

std::string disk_full_reason(std::int64_t free_bytes) {
  return "disk nearly full: " + std::to_string(free_bytes) + " bytes free";
}

// The index of `name` in the naming scheme <base>.bag (0), <base>_N.bag (N);
// -1 when it is not one of ours.
long file_index_of(const std::string& name, const std::string& base) {
  const std::string ext = ".bag";
  if (name.size() < base.size() + ext.size() || name.compare(0, base.size(), base) != 0 ||
      name.compare(name.size() - ext.size(), ext.size(), ext) != 0) {
    return -1;
  }
  const std::string middle = name.substr(base.size(), name.size() - base.size() - ext.size());
  if (middle.empty()) return 0;
  if (middle.size() < 2 || middle[0] != '_' || middle.size() > 10) return -1;
  long n = 0;
  for (std::size_t i = 1; i < middle.size(); ++i) {
    if (middle[i] < '0' || middle[i] > '9') return -1;
    n = n * 10 + (middle[i] - '0');
  }
  return n >= 1 && middle[1] != '0' ? n : -1;
}

rosbag::CompressionType to_rosbag(BagCompression c) {
  switch (c) {
    case BagCompression::kLz4:
      return rosbag::compression::LZ4;
    case BagCompression::kBz2:
      return rosbag::compression::BZ2;
    case BagCompression::kNone:
      break;
  }
  return rosbag::compression::Uncompressed;
}

std::string with_errno(const std::string& what, int err) {
  if (err == 0) return what;
  return what + " (" + std::strerror(err) + ")";
}

struct QueuedMessage {
  std::size_t topic = 0;  // index into Impl::topics_
  ros::Time time;
  boost::shared_ptr<topic_tools::ShapeShifter const> message;
  boost::shared_ptr<ros::M_string> connection_header;
  std::uint64_t size = 0;
};

struct TopicEntry {
  std::string name;  // resolved once ROS is initialised, else as given
  BagTopicStatus status;
};

}  // namespace

const char* bag_recorder_state_name(BagRecorderState state) {
  switch (state) {
    case BagRecorderState::kIdle:
      return "idle";
    case BagRecorderState::kWaitingForRos:
      return "waiting for ROS";
    case BagRecorderState::kRecording:
      return "recording";
    case BagRecorderState::kStopped:
      return "stopped";
    case BagRecorderState::kFailed:
      return "failed";
  }
  return "?";
}

struct BagRecorder::Impl {
  // --- ROS plumbing: made by the writer thread once ROS is up, kept for the
  // object's life (the callback queue outlives the NodeHandle and spinner).
  ros::CallbackQueue callback_queue_;
  std::unique_ptr<ros::NodeHandle> nh_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::vector<ros::Subscriber> subscribers_;  // writer thread only

  std::mutex control_mutex_;  // serialises start() and stop()
  std::thread worker_;

  // --- the bag: the writer thread only (start() before launching it).
  std::unique_ptr<rosbag::Bag> bag_;
  long file_index_ = 0;             // index of the open file in the naming scheme
  std::uint64_t closed_bytes_ = 0;  // sizes of the files already closed

  // --- everything below under mutex_.
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  BagRecorderOptions options_;
  std::string directory_;
  bool running_ = false;  // the writer thread has not finished
  bool stop_requested_ = false;
  bool accepting_ = false;  // the callbacks queue messages
  bool names_resolved_ = false;
  std::vector<TopicEntry> topics_;
  std::deque<QueuedMessage> queue_;
  std::uint64_t queued_bytes_ = 0;
  BagRecorderStatus status_;  // all but topics, queued, queued_bytes (built in status())

  ~Impl() {
    if (spinner_) spinner_->stop();
    spinner_.reset();
    nh_.reset();
  }

  std::string file_path(long index) const {
    const std::string name = index == 0 ? options_.base_name + ".bag"
                                        : options_.base_name + "_" + std::to_string(index) + ".bag";
    return (fs::path(directory_) / name).string();
  }

  // Under mutex_: marks the recording failed; the writer then closes up.
  void fail_locked(const std::string& reason) {
    if (!status_.failed) {
      status_.failed = true;
      status_.reason = reason;
      ROS_WARN("vap bag recorder: %s", reason.c_str());
    }
    status_.state = BagRecorderState::kFailed;
    status_.recording = false;
    accepting_ = false;
    queue_.clear();
    queued_bytes_ = 0;
    cv_.notify_all();
  }
  void fail(const std::string& reason) {
    std::lock_guard<std::mutex> lock(mutex_);
    fail_locked(reason);
  }
  bool failed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_.failed;
  }

  // Checks free space; false (and failed) when below the guard.
  bool free_space_ok(std::uint64_t about_to_write) {
    const std::int64_t free = free_bytes_of(directory_);
    std::lock_guard<std::mutex> lock(mutex_);
    status_.free_bytes = free;
    if (free >= 0 && static_cast<std::uint64_t>(free) < options_.min_free_bytes + about_to_write) {
      fail_locked(disk_full_reason(free));
      return false;
    }
    return true;
  }

  // Closes bag_ (if open), whatever happens; returns an error text or "".
  // A Bag whose close() threw is leaked on purpose: its destructor would call
  // close() again, and a throw from there terminates the process.
  std::string close_bag() {
    if (!bag_) return "";
    const std::string path = file_path(file_index_);
    std::string error;
    errno = 0;
    try {
      bag_->close();
      bag_.reset();
    } catch (const std::exception& e) {
      error = with_errno("closing " + path + ": " + e.what(), errno);
      (void)bag_.release();
    }
    std::error_code ec;
    const std::uintmax_t size = fs::file_size(path, ec);
    if (!ec) closed_bytes_ += static_cast<std::uint64_t>(size);
    std::lock_guard<std::mutex> lock(mutex_);
    status_.bytes = closed_bytes_;
    return error;
  }

  // Opens file `index`; false (and failed) on error.
  bool open_bag(long index) {
    const std::string path = file_path(index);
    auto bag = std::make_unique<rosbag::Bag>();
    errno = 0;
    try {
      bag->setCompression(to_rosbag(options_.compression));
      if (options_.split_bytes > 0 && options_.compression != BagCompression::kNone) {
        // Compressed data reaches the file a chunk at a time: keep chunks
        // small against the split size so the split happens near it.
        const std::uint64_t chunk = std::max<std::uint64_t>(
            1024, std::min<std::uint64_t>(options_.split_bytes / 4, bag->getChunkThreshold()));
        bag->setChunkThreshold(static_cast<std::uint32_t>(chunk));
      }
      bag->open(path, rosbag::bagmode::Write);
    } catch (const std::exception& e) {
      const std::string reason = with_errno("write error: cannot open " + path + ": " + e.what(), errno);
      try {
        bag->close();
      } catch (const std::exception&) {
        (void)bag.release();
      }
      fail(reason);
      return false;
    }
    bag_ = std::move(bag);
    file_index_ = index;
    std::lock_guard<std::mutex> lock(mutex_);
    status_.files.push_back(path);
    status_.bytes = closed_bytes_ + bag_->getSize();
    return true;
  }

  // Resolves and de-duplicates the topic names (before any subscription).
  // Throws ros::InvalidNameException.
  void resolve_names_locked() {
    if (names_resolved_) return;
    std::vector<TopicEntry> resolved;
    std::set<std::string> seen;
    for (const TopicEntry& t : topics_) {
      const std::string name = ros::names::resolve(t.name);
      if (seen.insert(name).second) resolved.push_back(TopicEntry{name, t.status});
    }
    topics_ = std::move(resolved);
    names_resolved_ = true;
  }

  // "" when ROS is up and the master answers, else what is missing.
  static std::string ros_missing() {
    if (!ros::isInitialized()) return "ROS not started (ros::init not called yet)";
    if (!ros::isStarted()) return "ROS not started";
    if (ros::isShuttingDown() || !ros::ok()) return "ROS shutting down";
    if (!ros::master::check()) return "ROS master not reachable";
    return "";
  }

  void on_message(std::size_t index, const ShapeShifterEvent& event) {
    const boost::shared_ptr<topic_tools::ShapeShifter const> message = event.getConstMessage();
    if (!message) return;
    ros::Time time = event.getReceiptTime();
    if (time < ros::TIME_MIN) {
      const ros::WallTime wall = ros::WallTime::now();
      time = ros::Time(wall.sec, wall.nsec);
    }
    const std::uint64_t size = message->size();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!accepting_ || index >= topics_.size()) return;
      BagTopicStatus& t = topics_[index].status;
      ++t.received;
      if (t.type.empty()) t.type = message->getDataType();
      const bool fits = queue_.empty() || (queue_.size() < options_.queue_max_messages &&
                                           queued_bytes_ + size <= options_.queue_max_bytes);
      if (!fits) {
        ++t.dropped;
        ++status_.dropped;
        return;
      }
      queue_.push_back(QueuedMessage{index, time, message, event.getConnectionHeaderPtr(), size});
      queued_bytes_ += size;
      if (queue_.size() > status_.queue_peak) status_.queue_peak = queue_.size();
    }
    cv_.notify_one();
  }

  // Writer thread: NodeHandle (once), names, subscriptions. False on failure.
  bool subscribe_all() {
    try {
      if (!nh_) {
        nh_ = std::make_unique<ros::NodeHandle>();
        nh_->setCallbackQueue(&callback_queue_);
      }
      if (!spinner_) {
        spinner_ = std::make_unique<ros::AsyncSpinner>(1, &callback_queue_);
        spinner_->start();
      }
      std::vector<std::string> names;
      std::uint32_t queue_size = 0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        resolve_names_locked();
        for (const TopicEntry& t : topics_) names.push_back(t.name);
        queue_size = options_.subscriber_queue_size;
        accepting_ = true;
      }
      for (std::size_t i = 0; i < names.size(); ++i) {
        ros::SubscribeOptions ops;
        ops.topic = names[i];
        ops.queue_size = queue_size;
        ops.md5sum = ros::message_traits::md5sum<topic_tools::ShapeShifter>();
        ops.datatype = ros::message_traits::datatype<topic_tools::ShapeShifter>();
        ops.callback_queue = &callback_queue_;
        const boost::function<void(const ShapeShifterEvent&)> callback = [this, i](const ShapeShifterEvent& e) {
          on_message(i, e);
        };
        ops.helper = boost::make_shared<ros::SubscriptionCallbackHelperT<const ShapeShifterEvent&>>(callback);
        subscribers_.push_back(nh_->subscribe(ops));
      }
    } catch (const std::exception& e) {
      fail(std::string("subscribe failed: ") + e.what());
      return false;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    if (status_.failed) return false;
    status_.state = BagRecorderState::kRecording;
    status_.reason.clear();
    return true;
  }

  void shutdown_subscribers() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      accepting_ = false;
    }
    // Waits for a callback in progress (which only takes mutex_ briefly).
    for (ros::Subscriber& s : subscribers_) s.shutdown();
    subscribers_.clear();
  }

  // Writer thread: one message; false when the recording failed.
  bool write_one(const QueuedMessage& m) {
    if (!bag_) return false;
    if (!free_space_ok(m.size)) return false;
    std::string topic;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      topic = topics_[m.topic].name;
    }
    errno = 0;
    try {
      bag_->write(topic, m.time, *m.message, m.connection_header);
    } catch (const std::exception& e) {
      fail(with_errno(std::string("write error: ") + e.what(), errno));
      return false;
    }
    const std::uint64_t size = bag_->getSize();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      BagTopicStatus& t = topics_[m.topic].status;
      ++t.messages;
      t.bytes += m.size;
      ++status_.messages;
      status_.bytes = closed_bytes_ + size;
    }
    if (options_.split_bytes > 0 && size >= options_.split_bytes) {
      const std::string error = close_bag();
      if (!error.empty()) {
        fail("write error: " + error);
        return false;
      }
      if (!free_space_ok(0)) return false;
      return open_bag(file_index_ + 1);
    }
    return true;
  }

  // The writer thread.
  void run() {
    bool subscribed = false;
    auto last_check = SteadyClock::now();
    // 1. Wait for ROS.
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (stop_requested_ || status_.failed) break;
      }
      const std::string missing = ros_missing();
      if (missing.empty()) {
        subscribed = subscribe_all();
        break;
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        status_.state = BagRecorderState::kWaitingForRos;
        status_.reason = missing;
      }
      if (SteadyClock::now() - last_check >= std::chrono::seconds(1)) {
        last_check = SteadyClock::now();
        if (!free_space_ok(0)) break;
      }
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_requested_ || status_.failed; });
    }
    // 2. Write until stopped (then drain) or failed.
    if (subscribed) {
      bool shut = false;
      std::unique_lock<std::mutex> lock(mutex_);
      while (!status_.failed) {
        if (stop_requested_ && !shut) {
          lock.unlock();
          shutdown_subscribers();  // nothing new arrives; what is queued is written
          shut = true;
          lock.lock();
          continue;
        }
        if (queue_.empty()) {
          if (stop_requested_) break;
          const bool woke = cv_.wait_for(lock, std::chrono::seconds(1),
                                         [this] { return !queue_.empty() || stop_requested_ || status_.failed; });
          if (!woke) {  // idle: the guard, and whether ROS still runs
            lock.unlock();
            if (free_space_ok(0) && (ros::isShuttingDown() || !ros::ok())) {
              fail("ROS shut down: recording ended");
            }
            lock.lock();
          }
          continue;
        }
        QueuedMessage m = std::move(queue_.front());
        queue_.pop_front();
        queued_bytes_ -= m.size;
        lock.unlock();
        write_one(m);
        lock.lock();
      }
    }
    // 3. Close up.
    shutdown_subscribers();
    const std::string error = close_bag();
    std::lock_guard<std::mutex> lock(mutex_);
    if (!error.empty()) fail_locked("write error: " + error);
    queue_.clear();
    queued_bytes_ = 0;
    status_.recording = false;
    if (status_.failed) {
      status_.state = BagRecorderState::kFailed;
    } else {
      status_.state = BagRecorderState::kStopped;
      status_.reason.clear();
    }
    running_ = false;
  }

  // Under control_mutex_: a failure before the writer thread runs.
  bool refuse(const std::string& reason) {
    std::lock_guard<std::mutex> lock(mutex_);
    fail_locked(reason);
    return false;
  }

  bool start(const std::vector<std::string>& topics, const std::string& directory, const BagRecorderOptions& options) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (running_) return false;  // already recording: status unchanged
    }
    if (worker_.joinable()) worker_.join();  // a recording that ended by itself
    {
      std::lock_guard<std::mutex> lock(mutex_);
      options_ = options;
      directory_ = directory;
      stop_requested_ = false;
      accepting_ = false;
      names_resolved_ = false;
      queue_.clear();
      queued_bytes_ = 0;
      topics_.clear();
      for (const std::string& t : topics) topics_.push_back(TopicEntry{t, {}});
      status_ = BagRecorderStatus{};
      status_.directory = directory;
    }
    bag_.reset();
    closed_bytes_ = 0;
    file_index_ = 0;

    if (topics.empty()) return refuse("no topics to record");
    for (const std::string& t : topics) {
      if (t.empty()) return refuse("empty topic name");
    }
    if (directory.empty()) return refuse("no directory given");
    if (options.base_name.empty() || options.base_name.find('/') != std::string::npos) {
      return refuse("invalid base_name '" + options.base_name + "'");
    }
    if (options.queue_max_messages == 0 || options.queue_max_bytes == 0 || options.subscriber_queue_size == 0) {
      return refuse("queue_max_messages, queue_max_bytes and subscriber_queue_size must be > 0");
    }
    if (ros::isInitialized()) {
      try {
        std::lock_guard<std::mutex> lock(mutex_);
        resolve_names_locked();
      } catch (const std::exception& e) {
        return refuse(std::string("invalid topic name: ") + e.what());
      }
    }

    std::error_code ec;
    fs::create_directories(directory, ec);
    if (ec || !fs::is_directory(directory, ec)) {
      return refuse("cannot create directory " + directory + (ec ? ": " + ec.message() : std::string()));
    }
    // Never overwrite: continue after the highest index present.
    long first = 0;
    bool any = false;
    for (fs::directory_iterator it(directory, ec), end; !ec && it != end; it.increment(ec)) {
      const long index = file_index_of(it->path().filename().string(), options.base_name);
      if (index < 0) continue;
      if (!any || index + 1 > first) first = index + 1;
      any = true;
    }
    if (ec) return refuse("cannot read directory " + directory + ": " + ec.message());

    if (!open_bag(first)) return false;
    if (!free_space_ok(0)) {
      close_bag();  // an empty, valid bag
      std::lock_guard<std::mutex> lock(mutex_);
      status_.state = BagRecorderState::kFailed;
      return false;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      running_ = true;
      status_.recording = true;
      status_.state = BagRecorderState::kWaitingForRos;
      status_.reason = ros_missing_cheap();
    }
    worker_ = std::thread([this] { run(); });
    return true;
  }

  // What start() reports before the writer has looked (no master call on
  // the caller's thread).
  static std::string ros_missing_cheap() {
    if (!ros::isInitialized()) return "ROS not started (ros::init not called yet)";
    if (!ros::isStarted()) return "ROS not started";
    return "";
  }

  void stop() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_requested_ = true;
    }
    cv_.notify_all();
    if (worker_.joinable()) worker_.join();
  }

  BagRecorderStatus status() const {
    std::lock_guard<std::mutex> lock(mutex_);
    BagRecorderStatus s = status_;
    s.queued = queue_.size();
    s.queued_bytes = queued_bytes_;
    for (const TopicEntry& t : topics_) s.topics[t.name] = t.status;
    return s;
  }
};

BagRecorder::BagRecorder() : impl_(std::make_unique<Impl>()) {}

BagRecorder::~BagRecorder() { stop(); }

bool BagRecorder::start(const std::vector<std::string>& topics, const std::string& directory,
                        const BagRecorderOptions& options) {
  std::lock_guard<std::mutex> lock(impl_->control_mutex_);
  try {
    return impl_->start(topics, directory, options);
  } catch (const std::exception& e) {
    // Not expected (every ROS and file call above is guarded); never thrown to the caller.
    impl_->stop();
    impl_->close_bag();
    return impl_->refuse(std::string("start failed: ") + e.what());
  }
}

void BagRecorder::stop() {
  std::lock_guard<std::mutex> lock(impl_->control_mutex_);
  impl_->stop();
}

BagRecorderStatus BagRecorder::status() const { return impl_->status(); }

}  // namespace vap::app
