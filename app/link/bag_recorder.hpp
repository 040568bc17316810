// Records chosen ROS topics, of any type, to SESSION_DIR/record.bag
// (docs/sessions.md). ROS-free header: the
// implementation (bag_recorder.cpp, which includes ros/ and rosbag/) hides
// behind a pointer.
//
// How it works:
//  - Subscribes every topic as topic_tools::ShapeShifter (any type, the
//    publisher's own type, md5sum and definition go into the bag), on its own
//    ros::NodeHandle, callback queue and AsyncSpinner (1 thread): recording
//    never competes with RosLink's callbacks, and works whether or not anyone
//    spins the global queue.
//  - The callbacks only push the message into a bounded queue
//    (queue_max_messages / queue_max_bytes); a message that does not fit is
//    dropped and counted (per topic). Memory stays bounded.
//  - One writer thread of its own takes messages from the queue and writes
//    them with rosbag::Bag (librosbag_storage), stamped with their receipt
//    time (wall time if ROS time is still zero, e.g. sim time before /clock).
//
// ROS. It never calls ros::init or ros::start. It creates its NodeHandle only
// once ros::isStarted() (RosLink does that on its supervisor thread when the
// master answers) and the master answers; until then start() still succeeds,
// the bag is open, and status() says "ROS not initialised" / "ROS not
// started" / "ROS master not reachable" (state kWaitingForRos). Messages
// are recorded from the moment the subscriptions are made.
//
// Files. The first file of a recording is DIR/<base_name>.bag
// ("record.bag"). With split_bytes > 0, when the current file reaches
// split_bytes it is closed (a complete, indexed bag) and recording continues
// in DIR/<base_name>_1.bag, then _2, ... . Existing files are never
// overwritten: if DIR already holds <base_name>.bag or <base_name>_N.bag (an
// earlier recording of the same session), this recording starts at
// <base_name>_(M+1).bag, M being the highest index present (record.bag
// counts as 0). status().files lists this recording's files in order.
//
// Free-space guard. statvfs (f_bavail * f_frsize) on DIR before opening each
// file, before every write, and once a second while idle: below
// min_free_bytes (counting the message about to be written), recording stops
// cleanly (subscriptions shut down, queue discarded, bag closed and indexed),
// status().failed with reason "disk nearly full: N bytes free".
//
// Errors. A failure to open or write (rosbag::BagException, e.g. ENOSPC or
// EFBIG, or any std::exception) stops the recording the same way, with reason
// "write error: ...". They are reported, never thrown and never block the
// caller. If even closing fails, the file is left unindexed (`rosbag reindex`
// repairs it) and that rosbag::Bag object is deliberately leaked: its
// destructor would close again and could throw. Neither start() nor stop()
// throws.
//
// Threads. All members are thread-safe. start() opens the first file on the
// caller's thread (a bad directory is reported at once) and returns; the
// rest happens on the writer thread. stop() shuts the subscriptions down,
// writes what is queued, closes the file and returns (bounded by the queue
// bounds; if the writer is inside a master call, by the master retry timeout
// that RosLink sets). The destructor stops.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace vap::app {

enum class BagCompression { kNone, kLz4, kBz2 };

struct BagRecorderOptions {
  // Split: 0 = never; else a new file once the current one reaches this size.
  std::uint64_t split_bytes = 0;
  // Free-space guard (see above). Default 256 MiB.
  std::uint64_t min_free_bytes = std::uint64_t{256} << 20;
  // Bounds of the queue between the ROS callbacks and the writer (both
  // apply; at least one message is always accepted into an empty queue, so a
  // single message larger than queue_max_bytes is still recorded).
  std::uint64_t queue_max_messages = 10000;
  std::uint64_t queue_max_bytes = std::uint64_t{64} << 20;
  // roscpp's own subscriber queue per topic (messages; roscpp drops the
  // oldest, uncounted, if the spinner thread itself falls behind).
  std::uint32_t subscriber_queue_size = 100;
  BagCompression compression = BagCompression::kNone;
  std::string base_name = "record";  // files <base_name>.bag, <base_name>_1.bag, ...
};

enum class BagRecorderState {
  kIdle,            // never started
  kWaitingForRos,   // started, bag open, subscriptions not made yet (see reason)
  kRecording,       // subscribed, writing
  kStopped,         // stop() done: every file closed and valid
  kFailed,          // stopped by itself or could not start: see reason
};
const char* bag_recorder_state_name(BagRecorderState state);

struct BagTopicStatus {
  std::string type;            // datatype of the first message received; empty before
  std::uint64_t received = 0;  // messages the callbacks saw
  std::uint64_t messages = 0;  // written to the bag(s)
  std::uint64_t bytes = 0;     // serialized bytes of the messages written
  std::uint64_t dropped = 0;   // queue full
};

struct BagRecorderStatus {
  BagRecorderState state = BagRecorderState::kIdle;
  bool recording = false;  // kWaitingForRos or kRecording
  std::string directory;
  std::vector<std::string> files;  // paths of this recording's files, in order
  std::uint64_t bytes = 0;         // total size of those files (the open one: as written so far)
  std::uint64_t messages = 0;      // written, all topics
  std::uint64_t dropped = 0;       // queue full, all topics
  std::uint64_t queued = 0;        // in the queue now
  std::uint64_t queued_bytes = 0;
  std::uint64_t queue_peak = 0;  // most messages ever queued at once (<= queue_max_messages)
  // Keyed by resolved topic name (as in the bag, e.g. "/chatter") once ROS is
  // initialised; by the name given to start() before that.
  std::map<std::string, BagTopicStatus> topics;
  std::int64_t free_bytes = -1;  // at the last statvfs; -1 before any
  bool failed = false;           // state kFailed
  // Why it failed or what it waits for ("ROS not started", "ROS master not
  // reachable", "disk nearly full: N bytes free", "write error: ...",
  // "cannot create directory ...", "ROS shut down: recording ended");
  // empty while recording normally and after a clean stop.
  std::string reason;
};

class BagRecorder {
 public:
  BagRecorder();
  ~BagRecorder();  // stop()
  BagRecorder(const BagRecorder&) = delete;
  BagRecorder& operator=(const BagRecorder&) = delete;

  // Starts recording `topics` (names as for ros::NodeHandle::subscribe,
  // relative names resolve in the node's namespace; duplicates after
  // resolution are recorded once) into `directory` (created if missing).
  // Returns true once the first file is open and the writer runs. Returns
  // false, with status() unchanged, while already recording; and false with
  // status().failed and the reason when the arguments are invalid (no or
  // empty or invalid topic names, empty directory, bad options), the
  // directory cannot be made, the first file cannot be opened, or free space
  // is already below min_free_bytes (then an empty, valid bag is left).
  // Otherwise counters and files of an earlier recording are reset.
  bool start(const std::vector<std::string>& topics, const std::string& directory,
             const BagRecorderOptions& options = {});
  // Stops and closes (see above). Idempotent; a no-op when not recording.
  void stop();
  BagRecorderStatus status() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vap::app
