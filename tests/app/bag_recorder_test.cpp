// BagRecorder over real ROS: each test starts its own
// roscore on a free port (ros_harness.hpp), publishes with `rostopic pub`,
// records, and checks the bags with `rosbag info` (/usr/bin/rosbag) and the
// C++ rosbag::View API.
//
// roscpp allows one ros::init per process, so each ROS test needs a process
// of its own: CTest runs every test separately (gtest_discover_tests); run
// directly, the tests after the first that initialised ROS skip.
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "link/bag_recorder.hpp"
#include "link/ros_link.hpp"
#include "ros_harness.hpp"
#include "vision/pipeline.hpp"

using namespace std::chrono_literals;
using vap::app::BagRecorder;
using vap::app::BagRecorderOptions;
using vap::app::BagRecorderState;
using vap::app::BagRecorderStatus;
using vap::test_support::Child;
using vap::test_support::PrivateRosMaster;
using vap::test_support::rostopic_pub;
using vap::test_support::run_command;
using vap::test_support::wait_for;
namespace fs = std::filesystem;

namespace {

const char* const kTwist = "{linear: {x: 0.1, y: 0.0, z: 0.0}, angular: {x: 0.0, y: 0.0, z: 0.5}}";

// Per topic: message count and type, from the C++ API.
struct BagContents {
  bool ok = false;
  std::string error;
  std::map<std::string, std::uint64_t> counts;
  std::map<std::string, std::string> types;
  std::uint64_t total = 0;
};
BagContents read_bag(const std::string& path) {
  BagContents c;
  try {
    rosbag::Bag bag(path, rosbag::bagmode::Read);
    rosbag::View view(bag);
    for (const rosbag::MessageInstance& m : view) {
      ++c.counts[m.getTopic()];
      c.types[m.getTopic()] = m.getDataType();
      ++c.total;
    }
    c.ok = true;
  } catch (const std::exception& e) {
    c.error = e.what();
  }
  return c;
}

// `rosbag info FILE`: exit status, and "topic -> (count, type)" from its
// "topics:" lines (e.g. "/chatter   100 msgs    : std_msgs/String").
struct RosbagInfo {
  int rc = -1;
  std::string text;
  std::map<std::string, std::pair<std::uint64_t, std::string>> topics;
};
RosbagInfo rosbag_info(const std::string& path) {
  RosbagInfo info;
  info.rc = run_command("/usr/bin/rosbag info " + path, &info.text, 60);
  static const std::regex re(R"((/\S+)\s+(\d+) msgs?\s*:\s*(\S+))");
  for (std::sregex_iterator it(info.text.begin(), info.text.end(), re), end; it != end; ++it) {
    info.topics[(*it)[1]] = {std::stoull((*it)[2]), (*it)[3]};
  }
  return info;
}

std::string describe(const BagRecorderStatus& s) {
  std::string out = std::string("state=") + vap::app::bag_recorder_state_name(s.state) + " reason='" + s.reason +
                    "' files=" + std::to_string(s.files.size()) + " messages=" + std::to_string(s.messages) +
                    " dropped=" + std::to_string(s.dropped) + " bytes=" + std::to_string(s.bytes);
  for (const auto& [topic, t] : s.topics) {
    out += " [" + topic + " " + t.type + " received=" + std::to_string(t.received) +
           " written=" + std::to_string(t.messages) + " dropped=" + std::to_string(t.dropped) + "]";
  }
  return out;
}

struct BagRecorderRos : ::testing::Test {
  void SetUp() override {
    if (ros::isInitialized())
      GTEST_SKIP() << "roscpp was already initialised in this process: run each test alone (ctest)";
    master_ = std::make_unique<PrivateRosMaster>();
    char tmpl[] = "/tmp/vap-bag-test-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override {
    children_.clear();
    if (own_ros_ && ros::isStarted()) ros::shutdown();
    master_.reset();
    if (!dir_.empty() && !HasFailure()) {
      std::error_code ec;
      fs::remove_all(dir_, ec);
    } else if (!dir_.empty()) {
      std::printf("bags kept in %s\n", dir_.c_str());
    }
  }

  // ros::init + ros::start by the test itself (the other way is RosLink).
  void init_ros() {
    int argc = 1;
    char name[] = "bag_recorder_test";
    char* argv[] = {name, nullptr};
    ros::init(argc, argv, "bag_recorder_test", ros::init_options::NoSigintHandler);
    ros::start();
    own_ros_ = true;
  }

  void publish(const std::string& topic, const std::string& type, const std::string& yaml,
               const std::string& rate = "50") {
    children_.push_back(rostopic_pub(topic, type, yaml, rate));
  }
  void wait_listed(const std::vector<std::string>& topics) {
    for (const std::string& t : topics) ASSERT_TRUE(vap::test_support::topic_listed(t, 20)) << t;
  }
  // Until every topic has delivered at least one message.
  ::testing::AssertionResult wait_flowing(const BagRecorder& r, const std::vector<std::string>& topics,
                                          std::chrono::milliseconds limit = 20s) {
    const bool ok = wait_for(
        [&] {
          const BagRecorderStatus s = r.status();
          for (const std::string& t : topics) {
            const auto it = s.topics.find(t);
            if (it == s.topics.end() || it->second.received == 0) return false;
          }
          return true;
        },
        limit);
    if (ok) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "topics not flowing: " << describe(r.status());
  }

  std::unique_ptr<PrivateRosMaster> master_;
  std::vector<std::unique_ptr<Child>> children_;
  std::string dir_;
  bool own_ros_ = false;
};

}  // namespace

// Two topics (std_msgs/String, geometry_msgs/Twist) at 50 Hz, recorded for
// 2 s next to a RosLink that initialised ROS (as in the station); the
// recorder is started before RosLink's supervisor has started ROS, so it
// waits first. `rosbag info` shows both topics with status()'s counts.
TEST_F(BagRecorderRos, BagRecorderTwoTopicsWithRosLinkMatchRosbagInfo) {
  publish("/chatter", "std_msgs/String", "{data: hello}");
  publish("/cmd", "geometry_msgs/Twist", kTwist);
  wait_listed({"/chatter", "/cmd"});

  vap::vision::FrameMailbox mailbox;
  auto link = std::make_unique<vap::app::RosLink>(vap::app::LinkConfig{}, mailbox);
  {
    BagRecorder recorder;
    ASSERT_TRUE(recorder.start({"chatter", "/cmd"}, dir_)) << describe(recorder.status());
    const BagRecorderStatus first = recorder.status();
    EXPECT_TRUE(first.recording);
    EXPECT_EQ(first.files, std::vector<std::string>{dir_ + "/record.bag"});
    ASSERT_TRUE(wait_for([&] { return recorder.status().state == BagRecorderState::kRecording; }, 20s))
        << describe(recorder.status());
    ASSERT_TRUE(wait_flowing(recorder, {"/chatter", "/cmd"}));
    std::this_thread::sleep_for(2s);
    recorder.stop();

    const BagRecorderStatus s = recorder.status();
    SCOPED_TRACE(describe(s));
    EXPECT_EQ(s.state, BagRecorderState::kStopped);
    EXPECT_FALSE(s.failed);
    EXPECT_TRUE(s.reason.empty());
    EXPECT_FALSE(s.recording);
    ASSERT_EQ(s.files, std::vector<std::string>{dir_ + "/record.bag"});
    ASSERT_EQ(s.topics.size(), 2u);
    const auto& chatter = s.topics.at("/chatter");
    const auto& cmd = s.topics.at("/cmd");
    EXPECT_EQ(chatter.type, "std_msgs/String");
    EXPECT_EQ(cmd.type, "geometry_msgs/Twist");
    // ~2 s at 50 Hz (python's rate is approximate; the machine is shared).
    EXPECT_GE(chatter.messages, 40u);
    EXPECT_GE(cmd.messages, 40u);
    EXPECT_EQ(s.dropped, 0u);
    EXPECT_EQ(chatter.messages, chatter.received);
    EXPECT_EQ(s.messages, chatter.messages + cmd.messages);
    EXPECT_EQ(s.bytes, fs::file_size(s.files[0]));

    const RosbagInfo info = rosbag_info(s.files[0]);
    std::printf("rosbag info %s:\n%s", s.files[0].c_str(), info.text.c_str());
    ASSERT_EQ(info.rc, 0) << info.text;
    ASSERT_EQ(info.topics.count("/chatter"), 1u) << info.text;
    ASSERT_EQ(info.topics.count("/cmd"), 1u) << info.text;
    EXPECT_EQ(info.topics.at("/chatter").first, chatter.messages) << info.text;
    EXPECT_EQ(info.topics.at("/chatter").second, "std_msgs/String") << info.text;
    EXPECT_EQ(info.topics.at("/cmd").first, cmd.messages) << info.text;
    EXPECT_EQ(info.topics.at("/cmd").second, "geometry_msgs/Twist") << info.text;

    const BagContents c = read_bag(s.files[0]);
    ASSERT_TRUE(c.ok) << c.error;
    EXPECT_EQ(c.counts.at("/chatter"), chatter.messages);
    EXPECT_EQ(c.counts.at("/cmd"), cmd.messages);
  }
  link.reset();
}

// split_bytes 20 kB: several files record.bag, record_1.bag, ..., each a
// valid bag near the split size; together they hold exactly status()'s
// messages.
TEST_F(BagRecorderRos, BagRecorderSplitBySize) {
  publish("/chatter", "std_msgs/String", "{data: " + std::string(1000, 'x') + "}");
  publish("/cmd", "geometry_msgs/Twist", kTwist);
  wait_listed({"/chatter", "/cmd"});
  init_ros();

  BagRecorder recorder;
  BagRecorderOptions options;
  options.split_bytes = 20000;
  ASSERT_TRUE(recorder.start({"/chatter", "/cmd"}, dir_, options)) << describe(recorder.status());
  ASSERT_TRUE(wait_flowing(recorder, {"/chatter", "/cmd"}));
  std::this_thread::sleep_for(2s);
  recorder.stop();

  const BagRecorderStatus s = recorder.status();
  std::printf("%s\n", describe(s).c_str());
  SCOPED_TRACE(describe(s));
  EXPECT_EQ(s.state, BagRecorderState::kStopped);
  ASSERT_GE(s.files.size(), 3u);
  std::map<std::string, std::uint64_t> totals;
  std::uint64_t total = 0, bytes = 0;
  for (std::size_t i = 0; i < s.files.size(); ++i) {
    const std::string expected = dir_ + (i == 0 ? "/record.bag" : "/record_" + std::to_string(i) + ".bag");
    EXPECT_EQ(s.files[i], expected);
    const BagContents c = read_bag(s.files[i]);
    ASSERT_TRUE(c.ok) << s.files[i] << ": " << c.error;
    const RosbagInfo info = rosbag_info(s.files[i]);
    EXPECT_EQ(info.rc, 0) << info.text;
    std::uint64_t info_total = 0;
    for (const auto& [topic, v] : info.topics) info_total += v.first;
    EXPECT_EQ(info_total, c.total) << info.text;
    for (const auto& [topic, n] : c.counts) totals[topic] += n;
    total += c.total;
    const auto size = fs::file_size(s.files[i]);
    bytes += size;
    if (i + 1 < s.files.size()) {
      EXPECT_GE(size, options.split_bytes) << s.files[i];
      EXPECT_LT(size, options.split_bytes + 12000) << s.files[i];  // one message and the index past it
    }
  }
  EXPECT_EQ(total, s.messages);
  EXPECT_EQ(totals["/chatter"], s.topics.at("/chatter").messages);
  EXPECT_EQ(totals["/cmd"], s.topics.at("/cmd").messages);
  EXPECT_EQ(bytes, s.bytes);
  EXPECT_FALSE(fs::exists(dir_ + "/record_" + std::to_string(s.files.size()) + ".bag"));
}

// min_free_bytes absurdly high: start() refuses at once with the reason and
// leaves a valid, empty bag.
TEST_F(BagRecorderRos, BagRecorderFreeSpaceGuardStopsAtOnce) {
  init_ros();
  BagRecorder recorder;
  BagRecorderOptions options;
  options.min_free_bytes = std::uint64_t{1} << 62;
  EXPECT_FALSE(recorder.start({"/chatter"}, dir_, options));
  const BagRecorderStatus s = recorder.status();
  SCOPED_TRACE(describe(s));
  EXPECT_EQ(s.state, BagRecorderState::kFailed);
  EXPECT_TRUE(s.failed);
  EXPECT_FALSE(s.recording);
  EXPECT_TRUE(std::regex_match(s.reason, std::regex(R"(disk nearly full: \d+ bytes free)"))) << s.reason;
  EXPECT_GE(s.free_bytes, 0);
  ASSERT_EQ(s.files, std::vector<std::string>{dir_ + "/record.bag"});
  const BagContents c = read_bag(s.files[0]);
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.total, 0u);
  const RosbagInfo info = rosbag_info(s.files[0]);
  EXPECT_EQ(info.rc, 0) << info.text;
  recorder.stop();
  EXPECT_EQ(recorder.status().reason, s.reason);
}

// The guard while recording: min_free_bytes just below the free space now
// (50 kB less), so the start passes (header only) but the first 100 kB
// message would cross it. Under /dev/shm when there (a tmpfs nobody else here
// fills or empties by the megabyte in the second this takes). Recording stops
// cleanly with the reason; the bag is valid.
TEST_F(BagRecorderRos, BagRecorderFreeSpaceGuardStopsWhileRecording) {
  publish("/big", "std_msgs/String", "{data: " + std::string(100000, 'y') + "}", "5");
  wait_listed({"/big"});
  init_ros();
  std::string dir = dir_;
  char tmpl[] = "/dev/shm/vap-bag-test-XXXXXX";
  if (fs::is_directory("/dev/shm") && ::mkdtemp(tmpl) != nullptr) dir = tmpl;
  struct statvfs v {};
  ASSERT_EQ(::statvfs(dir.c_str(), &v), 0);
  const std::uint64_t free_now = static_cast<std::uint64_t>(v.f_bavail) * v.f_frsize;
  ASSERT_GT(free_now, 100000u);

  BagRecorder recorder;
  BagRecorderOptions options;
  options.min_free_bytes = free_now - 50000;
  ASSERT_TRUE(recorder.start({"/big"}, dir, options)) << describe(recorder.status());
  ASSERT_TRUE(wait_for([&] { return recorder.status().failed; }, 20s)) << describe(recorder.status());
  const BagRecorderStatus s = recorder.status();
  std::printf("%s\n", describe(s).c_str());
  SCOPED_TRACE(describe(s));
  EXPECT_EQ(s.state, BagRecorderState::kFailed);
  EXPECT_FALSE(s.recording);
  EXPECT_TRUE(std::regex_match(s.reason, std::regex(R"(disk nearly full: \d+ bytes free)"))) << s.reason;
  EXPECT_EQ(s.messages, 0u);
  EXPECT_GE(s.topics.at("/big").received, 1u);
  recorder.stop();  // returns, nothing left to do
  EXPECT_EQ(recorder.status().state, BagRecorderState::kFailed);
  ASSERT_EQ(s.files.size(), 1u);
  const BagContents c = read_bag(s.files[0]);
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.total, 0u);
  if (dir != dir_) fs::remove_all(dir);
}

// A directory that cannot be made (its parent is a regular file: refused even
// for root) and one without write permission (when not root): reported, no
// crash, nothing recorded. Bad arguments likewise.
TEST_F(BagRecorderRos, BagRecorderBadDirectoryReportsFailure) {
  init_ros();
  const std::string plain = dir_ + "/plain.txt";
  std::ofstream(plain) << "not a directory\n";
  BagRecorder recorder;
  EXPECT_FALSE(recorder.start({"/chatter"}, plain + "/session"));
  BagRecorderStatus s = recorder.status();
  EXPECT_EQ(s.state, BagRecorderState::kFailed);
  EXPECT_TRUE(s.failed);
  EXPECT_FALSE(s.recording);
  EXPECT_NE(s.reason.find("cannot create directory"), std::string::npos) << s.reason;
  EXPECT_TRUE(s.files.empty());
  recorder.stop();

  EXPECT_FALSE(recorder.start({"/chatter"}, plain));  // a file, not a directory
  EXPECT_TRUE(recorder.status().failed);

  if (::geteuid() != 0) {
    const std::string locked = dir_ + "/locked";
    fs::create_directory(locked);
    fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_FALSE(recorder.start({"/chatter"}, locked));
    s = recorder.status();
    EXPECT_TRUE(s.failed);
    EXPECT_NE(s.reason.find("write error: cannot open"), std::string::npos) << s.reason;
    fs::permissions(locked, fs::perms::owner_all);
  }

  EXPECT_FALSE(recorder.start({}, dir_));
  EXPECT_NE(recorder.status().reason.find("no topics"), std::string::npos);
  EXPECT_FALSE(recorder.start({"/chatter"}, ""));
  EXPECT_FALSE(recorder.start({"bad topic name!"}, dir_));
  EXPECT_NE(recorder.status().reason.find("invalid topic name"), std::string::npos) << recorder.status().reason;
  BagRecorderOptions zero_queue;
  zero_queue.queue_max_messages = 0;
  EXPECT_FALSE(recorder.start({"/chatter"}, dir_, zero_queue));
  recorder.stop();
  recorder.stop();
}

// stop() before start, twice after, and a second recording after stop that
// goes to record_1.bag (the first is never overwritten).
TEST_F(BagRecorderRos, BagRecorderStopIsIdempotentAndNeverOverwrites) {
  publish("/chatter", "std_msgs/String", "{data: hello}");
  wait_listed({"/chatter"});
  init_ros();
  BagRecorder recorder;
  recorder.stop();
  EXPECT_EQ(recorder.status().state, BagRecorderState::kIdle);

  ASSERT_TRUE(recorder.start({"/chatter"}, dir_));
  EXPECT_FALSE(recorder.start({"/chatter"}, dir_));  // already recording
  EXPECT_TRUE(recorder.status().recording);
  ASSERT_TRUE(wait_flowing(recorder, {"/chatter"}));
  recorder.stop();
  const BagRecorderStatus first = recorder.status();
  recorder.stop();
  recorder.stop();
  const BagRecorderStatus again = recorder.status();
  EXPECT_EQ(again.state, BagRecorderState::kStopped);
  EXPECT_EQ(again.messages, first.messages);
  EXPECT_EQ(again.files, first.files);
  ASSERT_EQ(first.files, std::vector<std::string>{dir_ + "/record.bag"});
  EXPECT_GE(first.messages, 1u);
  EXPECT_EQ(read_bag(first.files[0]).total, first.messages);

  ASSERT_TRUE(recorder.start({"/chatter"}, dir_));
  ASSERT_TRUE(wait_flowing(recorder, {"/chatter"}));
  recorder.stop();
  const BagRecorderStatus second = recorder.status();
  ASSERT_EQ(second.files, std::vector<std::string>{dir_ + "/record_1.bag"});
  EXPECT_EQ(read_bag(second.files[0]).total, second.messages);
  EXPECT_EQ(read_bag(first.files[0]).total, first.messages);  // untouched

  // The destructor of a recorder still recording stops and closes.
  {
    BagRecorder other;
    ASSERT_TRUE(other.start({"/chatter"}, dir_));
    ASSERT_TRUE(wait_flowing(other, {"/chatter"}));
  }
  const BagContents third = read_bag(dir_ + "/record_2.bag");
  ASSERT_TRUE(third.ok) << third.error;
  EXPECT_GE(third.total, 1u);
}

// A tiny queue and a fast publisher of 10 kB messages, bz2 compression (the
// writer stalls while it compresses a chunk): drops are counted, the queue
// never holds more than its bound, and every message is either in the bag
// or counted as dropped.
TEST_F(BagRecorderRos, BagRecorderQueueBoundCountsDrops) {
  publish("/fast", "std_msgs/String", "{data: " + std::string(10000, 'z') + "}", "1000");
  wait_listed({"/fast"});
  init_ros();
  BagRecorder recorder;
  BagRecorderOptions options;
  options.queue_max_messages = 2;
  options.compression = vap::app::BagCompression::kBz2;
  ASSERT_TRUE(recorder.start({"/fast"}, dir_, options));
  ASSERT_TRUE(wait_flowing(recorder, {"/fast"}));
  ASSERT_TRUE(wait_for([&] { return recorder.status().dropped > 0; }, 15s)) << describe(recorder.status());
  recorder.stop();
  const BagRecorderStatus s = recorder.status();
  std::printf("%s queue_peak=%llu\n", describe(s).c_str(), static_cast<unsigned long long>(s.queue_peak));
  SCOPED_TRACE(describe(s));
  EXPECT_EQ(s.state, BagRecorderState::kStopped);
  EXPECT_GT(s.dropped, 0u);
  EXPECT_LE(s.queue_peak, 2u);
  const auto& fast = s.topics.at("/fast");
  EXPECT_EQ(fast.dropped, s.dropped);
  EXPECT_EQ(fast.messages + fast.dropped, fast.received);
  EXPECT_GE(fast.messages, 1u);
  const BagContents c = read_bag(s.files.at(0));
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.total, s.messages);
  const RosbagInfo info = rosbag_info(s.files.at(0));
  EXPECT_EQ(info.rc, 0) << info.text;
  EXPECT_NE(info.text.find("bz2"), std::string::npos) << info.text;
}

// A write error (the file size limit of this process, RLIMIT_FSIZE: writes
// fail with EFBIG as they would with ENOSPC on a full disk): reported,
// recording stops, the caller is never blocked and the process lives on.
TEST_F(BagRecorderRos, BagRecorderWriteErrorStopsWithoutCrash) {
  publish("/chatter", "std_msgs/String", "{data: " + std::string(1000, 'w') + "}", "200");
  wait_listed({"/chatter"});
  init_ros();
  BagRecorder recorder;
  ASSERT_TRUE(recorder.start({"/chatter"}, dir_));
  ASSERT_TRUE(wait_flowing(recorder, {"/chatter"}));

  rlimit old_limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  struct sigaction ignore {}, old_action {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  ASSERT_EQ(::sigaction(SIGXFSZ, &ignore, &old_action), 0);
  rlimit small = old_limit;
  small.rlim_cur = 64 * 1024;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const bool failed = wait_for([&] { return recorder.status().failed; }, 15s);
  const auto t0 = std::chrono::steady_clock::now();
  recorder.stop();
  const auto stop_took = std::chrono::steady_clock::now() - t0;
  ::setrlimit(RLIMIT_FSIZE, &old_limit);
  ::sigaction(SIGXFSZ, &old_action, nullptr);

  const BagRecorderStatus s = recorder.status();
  std::printf("%s\n", describe(s).c_str());
  SCOPED_TRACE(describe(s));
  ASSERT_TRUE(failed);
  EXPECT_EQ(s.state, BagRecorderState::kFailed);
  EXPECT_FALSE(s.recording);
  EXPECT_EQ(s.reason.rfind("write error: ", 0), 0u) << s.reason;
  EXPECT_LT(stop_took, 2s);
  EXPECT_GT(s.messages, 10u);
  // The station goes on: a new recording in another folder works.
  ASSERT_TRUE(recorder.start({"/chatter"}, dir_ + "/after"));
  ASSERT_TRUE(wait_flowing(recorder, {"/chatter"}));
  recorder.stop();
  EXPECT_EQ(recorder.status().state, BagRecorderState::kStopped);
  EXPECT_EQ(read_bag(recorder.status().files.at(0)).total, recorder.status().messages);
}

// Without ROS (no ros::init in this process): start() opens the bag and
// waits, saying so; stop() leaves a valid empty bag.
TEST_F(BagRecorderRos, BagRecorderWaitsWhileRosNotStarted) {
  BagRecorder recorder;
  ASSERT_TRUE(recorder.start({"/chatter"}, dir_));
  std::this_thread::sleep_for(300ms);
  BagRecorderStatus s = recorder.status();
  EXPECT_EQ(s.state, BagRecorderState::kWaitingForRos);
  EXPECT_TRUE(s.recording);
  EXPECT_NE(s.reason.find("ROS not started"), std::string::npos) << s.reason;
  EXPECT_EQ(s.topics.count("/chatter"), 1u);
  recorder.stop();
  s = recorder.status();
  EXPECT_EQ(s.state, BagRecorderState::kStopped);
  ASSERT_EQ(s.files.size(), 1u);
  const BagContents c = read_bag(s.files[0]);
  ASSERT_TRUE(c.ok) << c.error;
  EXPECT_EQ(c.total, 0u);
  EXPECT_FALSE(ros::isInitialized());
}
