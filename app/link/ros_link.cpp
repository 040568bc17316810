// The station's ROS 1 adapter: see ros_link.hpp. The only station source that
// includes ros/.
#include "link/ros_link.hpp"

#include <cv_bridge/cv_bridge.h>
#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/master.h>
#include <ros/network.h>
#include <ros/publication.h>
#include <ros/ros.h>
#include <ros/topic_manager.h>
#include <ros/xmlrpc_manager.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/image_encodings.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int32.h>
#include <std_msgs/String.h>
#include <std_srvs/Trigger.h>
#include <xmlrpcpp/XmlRpcClient.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

namespace vap::app {

namespace {

using teleop::Clock;

// How long the destructor leaves roscpp to write the last commands (the
// control loop's final zero) to the robot's connections before the topics are
// shut down: roscpp writes from its own thread and drops what is still queued
// when a publisher shuts down, and offers no way to ask whether its queue is
// empty.
constexpr std::chrono::milliseconds kFinalCommandLinger{150};

diagnostic_msgs::KeyValue kv(const std::string& key, const std::string& value) {
  diagnostic_msgs::KeyValue k;
  k.key = key;
  k.value = value;
  return k;
}
template <typename T>
diagnostic_msgs::KeyValue kvn(const std::string& key, T value) {
  std::ostringstream os;
  os << value;
  return kv(key, os.str());
}

geometry_msgs::Twist to_msg(const teleop::Twist& t) {
  geometry_msgs::Twist m;
  m.linear.x = t.vx;
  m.linear.y = t.vy;
  m.linear.z = t.vz;
  m.angular.x = t.wx;
  m.angular.y = t.wy;
  m.angular.z = t.wz;
  return m;
}

// Bytes per pixel of the encodings accepted; 0 = unsupported.
int bytes_per_pixel(const std::string& encoding, bool depth) {
  namespace enc = sensor_msgs::image_encodings;
  if (!depth) {
    if (encoding == enc::BGR8 || encoding == enc::RGB8) return 3;
    return 0;
  }
  if (encoding == enc::TYPE_16UC1 || encoding == enc::MONO16) return 2;
  if (encoding == enc::TYPE_32FC1) return 4;
  return 0;
}

struct PendingColor {
  cv::Mat image;
  double stamp = 0.0;
};
struct BufferedDepth {
  cv::Mat image;
  double stamp = 0.0;
};

}  // namespace

struct RosLink::Impl {
  Impl(LinkConfig c, vision::FrameMailbox& m) : config_(std::move(c)), mailbox_(m) {}

  // Configuration: written only by start_ros() before any topic exists.
  LinkConfig config_;
  vision::FrameMailbox& mailbox_;

  // ROS objects (created and destroyed by the supervisor thread / destructor).
  std::unique_ptr<ros::NodeHandle> nh_;
  std::unique_ptr<ros::AsyncSpinner> spinner_;
  std::vector<ros::Subscriber> subscribers_;
  std::map<std::string, std::string> subscribed_types_;  // resolved topic -> datatype
  std::mutex pub_mutex_;                                 // guards the publishers against setup/teardown
  ros::Publisher arm_pub_, base_pub_, gripper_pub_, state_pub_, diag_pub_, estop_state_pub_;
  std::atomic<bool> started_{false};
  std::string robot_node_;  // config_.robot_node resolved (start_ros)

  // Command state (the control thread only, under pub_mutex_).
  std::optional<teleop::Gripper> last_gripper_sent_;
  Clock::time_point last_gripper_time_{};
  // The e-stop as the commands say (kZeroEstop), and what station/estop_state
  // last published.
  bool estop_engaged_ = false;
  std::optional<bool> estop_published_;

  // Everything below under mutex_.
  mutable std::mutex mutex_;
  LinkStatus status_;
  std::optional<Clock::time_point> last_color_steady_;
  std::optional<Clock::time_point> last_depth_steady_;
  double last_color_stamp_ = 0.0;
  int info_width_ = 0, info_height_ = 0;  // camera info; 0 = none yet
  int ref_width_ = 0, ref_height_ = 0;    // accepted colour size
  int candidate_width_ = 0, candidate_height_ = 0, candidate_count_ = 0;
  std::optional<PendingColor> pending_color_;
  std::deque<BufferedDepth> depth_buffer_;
  std::uint64_t fps_window_frames_ = 0;
  Clock::time_point fps_window_start_ = Clock::now();
  bool need_reregister_ = false;
  // The supervisor's last verdict, read by send(): motion goes out as zero
  // while the link is down, and when the verdict is older than three
  // supervisor periods (a supervisor stuck in a master call).
  bool verdict_up_ = false;
  Clock::time_point verdict_time_{};
  bool master_was_up_ = false;

  std::mutex listeners_mutex_;
  std::function<void(bool)> link_listener_;
  std::function<StationStateReport()> state_provider_;
  std::function<void()> frame_listener_;
  std::function<void()> estop_listener_;

  std::mutex stop_mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::thread supervisor_;

  // --- set-up -------------------------------------------------------------
  void read_params() {
    ros::NodeHandle pnh("~");
    LinkConfig c = config_;
    auto d = [&](const char* key, double& v) { pnh.param(key, v, v); };
    auto i = [&](const char* key, int& v) { pnh.param(key, v, v); };
    auto s = [&](const std::string& key, std::string& v) { pnh.param("topics/" + key, v, v); };
    d("supervisor_rate_hz", c.supervisor_rate_hz);
    d("color_stale_s", c.color_stale_s);
    d("state_rate_hz", c.state_rate_hz);
    d("master_retry_timeout_s", c.master_retry_timeout_s);
    d("max_image_age_s", c.max_image_age_s);
    d("depth_match_tolerance_s", c.depth_match_tolerance_s);
    d("depth_expected_s", c.depth_expected_s);
    i("size_change_frames", c.size_change_frames);
    i("max_image_width", c.max_image_width);
    i("max_image_height", c.max_image_height);
    pnh.param("robot_node", c.robot_node, c.robot_node);
    d("command_max_age_s", c.command_max_age_s);
    d("gripper_repeat_hz", c.gripper_repeat_hz);
    i("command_queue_size", c.command_queue_size);
    i("image_queue_size", c.image_queue_size);
    pnh.param("tcp_nodelay", c.tcp_nodelay, c.tcp_nodelay);
    s("color_image", c.topics.color_image);
    s("depth_image", c.topics.depth_image);
    s("camera_info", c.topics.camera_info);
    s("arm_pose", c.topics.arm_pose);
    s("gripper_state", c.topics.gripper_state);
    s("held_object", c.topics.held_object);
    s("faults", c.topics.faults);
    s("arm_cmd_vel", c.topics.arm_cmd_vel);
    s("base_cmd_vel", c.topics.base_cmd_vel);
    s("gripper_command", c.topics.gripper_command);
    s("station_state", c.topics.station_state);
    s("diagnostics", c.topics.diagnostics);
    s("estop", c.topics.estop);
    s("estop_state", c.topics.estop_state);
    try {
      c.validate();
      std::lock_guard<std::mutex> lock(mutex_);
      config_ = c;
    } catch (const std::invalid_argument& e) {
      ROS_ERROR("vap station: ROS parameters rejected, keeping the defaults: %s", e.what());
    }
  }

  template <typename M, typename F>
  void subscribe(const std::string& topic, uint32_t queue, F&& callback, bool nodelay) {
    ros::TransportHints hints;
    if (nodelay) hints = hints.tcpNoDelay();
    keep<M>(nh_->subscribe<M>(topic, queue, std::forward<F>(callback), ros::VoidConstPtr(), hints));
  }
  template <typename M>
  void subscribe_event(const std::string& topic, uint32_t queue,
                       boost::function<void(const ros::MessageEvent<M const>&)> callback) {
    keep<M>(nh_->subscribe<M, const ros::MessageEvent<M const>&>(topic, queue, callback));
  }
  // Kept for reregister(), which needs every subscription's type.
  template <typename M>
  void keep(const ros::Subscriber& sub) {
    subscribed_types_[sub.getTopic()] = ros::message_traits::datatype<M>();
    subscribers_.push_back(sub);
  }

  // Safe to repeat after a failure (e.g. an invalid topic name): the
  // NodeHandle is kept (dropping the last one would ros::shutdown, and roscpp
  // cannot start again), the topics are made anew.
  void start_ros() {
    if (!nh_) nh_ = std::make_unique<ros::NodeHandle>();
    for (ros::Subscriber& sub : subscribers_) sub.shutdown();
    subscribers_.clear();
    subscribed_types_.clear();
    read_params();
    robot_node_ = ros::names::resolve(config_.robot_node);
    advertise_all();
    subscribe_all();
    if (!spinner_) {
      spinner_ = std::make_unique<ros::AsyncSpinner>(2);
      spinner_->start();
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      status_.ros_started = true;
    }
    started_.store(true, std::memory_order_release);
  }

  void advertise_all() {
    const LinkConfig& c = config_;
    const auto q = static_cast<uint32_t>(c.command_queue_size);
    std::lock_guard<std::mutex> lock(pub_mutex_);
    arm_pub_ = nh_->advertise<geometry_msgs::Twist>(c.topics.arm_cmd_vel, q);
    base_pub_ = nh_->advertise<geometry_msgs::Twist>(c.topics.base_cmd_vel, q);
    gripper_pub_ = nh_->advertise<std_msgs::Bool>(c.topics.gripper_command, q, /*latch=*/true);
    state_pub_ = nh_->advertise<std_msgs::String>(c.topics.station_state, 1, /*latch=*/true);
    diag_pub_ = nh_->advertise<diagnostic_msgs::DiagnosticArray>(c.topics.diagnostics, 10);
    estop_state_pub_ = nh_->advertise<std_msgs::Bool>(c.topics.estop_state, 1, /*latch=*/true);
    // Once at start (the state the commands have shown so far), then on change.
    estop_published_.reset();
    publish_estop_state_locked();
  }

  void subscribe_all() {
    const LinkConfig& c = config_;
    const auto iq = static_cast<uint32_t>(c.image_queue_size);
    subscribe<sensor_msgs::Image>(
        c.topics.color_image, iq, [this](const sensor_msgs::ImageConstPtr& m) { on_color(*m); }, c.tcp_nodelay);
    subscribe<sensor_msgs::Image>(
        c.topics.depth_image, iq, [this](const sensor_msgs::ImageConstPtr& m) { on_depth(*m); }, c.tcp_nodelay);
    subscribe<sensor_msgs::CameraInfo>(
        c.topics.camera_info, 1, [this](const sensor_msgs::CameraInfoConstPtr& m) { on_info(*m); }, false);
    subscribe<geometry_msgs::PoseStamped>(
        c.topics.arm_pose, 10, [this](const geometry_msgs::PoseStampedConstPtr& m) { on_pose(*m); }, false);
    subscribe<std_msgs::Bool>(
        c.topics.gripper_state, 10,
        [this](const std_msgs::BoolConstPtr& m) {
          std::lock_guard<std::mutex> lock(mutex_);
          status_.robot.have_gripper = true;
          status_.robot.gripper_closed = m->data;
        },
        false);
    subscribe<std_msgs::Int32>(
        c.topics.held_object, 10,
        [this](const std_msgs::Int32ConstPtr& m) {
          std::lock_guard<std::mutex> lock(mutex_);
          status_.robot.held_object = m->data;
        },
        false);
    // These two need the publisher's node name (MessageEvent).
    using FaultsEvent = ros::MessageEvent<diagnostic_msgs::DiagnosticArray const>;
    using EstopEvent = ros::MessageEvent<std_msgs::Bool const>;
    subscribe_event<diagnostic_msgs::DiagnosticArray>(c.topics.faults, 10,
                                                      [this](const FaultsEvent& e) { on_faults(e); });
    subscribe_event<std_msgs::Bool>(c.topics.estop, 10, [this](const EstopEvent& e) { on_estop(e); });
  }

  void stop_ros() {
    started_.store(false);
    if (spinner_) spinner_->stop();
    spinner_.reset();
    for (ros::Subscriber& s : subscribers_) s.shutdown();
    subscribers_.clear();
    {
      std::lock_guard<std::mutex> lock(pub_mutex_);
      for (ros::Publisher* p : {&arm_pub_, &base_pub_, &gripper_pub_, &state_pub_, &diag_pub_, &estop_state_pub_}) {
        p->shutdown();
      }
    }
    nh_.reset();
  }

  // --- images -------------------------------------------------------------
  // Structural checks of a message; returns the counter to bump, or nullptr.
  std::uint64_t* check_image(const sensor_msgs::Image& m, bool depth) {
    ImageDropCounters& d = status_.drops;
    const int bpp = bytes_per_pixel(m.encoding, depth);
    if (bpp == 0) return &d.unsupported_encoding;
    if (m.width == 0 || m.height == 0 || m.data.empty()) return &d.empty_data;
    if (m.width > static_cast<std::uint32_t>(config_.max_image_width) ||
        m.height > static_cast<std::uint32_t>(config_.max_image_height)) {
      return &d.too_large;
    }
    if (static_cast<std::uint64_t>(m.step) < static_cast<std::uint64_t>(m.width) * static_cast<std::uint64_t>(bpp) ||
        static_cast<std::uint64_t>(m.data.size()) !=
            static_cast<std::uint64_t>(m.step) * static_cast<std::uint64_t>(m.height)) {
      return &d.bad_data_size;
    }
    if (m.header.stamp.isZero()) return &d.stale_stamp;
    const ros::Time now = ros::Time::now();
    if (!now.isZero() && std::fabs((now - m.header.stamp).toSec()) > config_.max_image_age_s) return &d.stale_stamp;
    return nullptr;
  }

  // Colour size against camera info, or against the previous frames (a new
  // size is adopted after size_change_frames consecutive frames of it).
  bool color_size_ok(int w, int h) {
    if (info_width_ > 0 && info_height_ > 0) return w == info_width_ && h == info_height_;
    if (ref_width_ == 0 || (w == ref_width_ && h == ref_height_)) {
      ref_width_ = w;
      ref_height_ = h;
      candidate_count_ = 0;
      return true;
    }
    if (w == candidate_width_ && h == candidate_height_) {
      ++candidate_count_;
    } else {
      candidate_width_ = w;
      candidate_height_ = h;
      candidate_count_ = 1;
    }
    if (candidate_count_ >= config_.size_change_frames) {
      ref_width_ = w;
      ref_height_ = h;
      candidate_count_ = 0;
      return true;
    }
    return false;
  }

  void post_locked(const cv::Mat& color, const cv::Mat& depth, double stamp) {
    mailbox_.post(color, depth, stamp);
    ++status_.posted_frames;
    if (!depth.empty()) ++status_.posted_with_depth;
  }

  // Listeners are called under listeners_mutex_, so that once a setter
  // returns the old listener is never called again.
  void notify_frame() {
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    if (frame_listener_) frame_listener_();
  }

  void on_color(const sensor_msgs::Image& m) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (std::uint64_t* reason = check_image(m, false)) {
        ++*reason;
        return;
      }
      if (!color_size_ok(static_cast<int>(m.width), static_cast<int>(m.height))) {
        ++status_.drops.wrong_size;
        return;
      }
    }
    cv::Mat bgr;
    try {
      bgr = cv_bridge::toCvCopy(m, sensor_msgs::image_encodings::BGR8)->image;
    } catch (const std::exception&) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.drops.conversion_error;
      return;
    }
    const double stamp = m.header.stamp.toSec();
    const Clock::time_point now = Clock::now();
    bool posted = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.color_frames;
      ++fps_window_frames_;
      last_color_steady_ = now;
      last_color_stamp_ = stamp;
      // Nearest buffered depth within the tolerance.
      int best = -1;
      double best_dt = 0.0;
      for (std::size_t k = 0; k < depth_buffer_.size(); ++k) {
        const double dt = std::fabs(depth_buffer_[k].stamp - stamp);
        if (dt <= config_.depth_match_tolerance_s && (best < 0 || dt < best_dt) &&
            depth_buffer_[k].image.size() == bgr.size()) {
          best = static_cast<int>(k);
          best_dt = dt;
        }
      }
      if (best >= 0) {
        const cv::Mat depth = depth_buffer_[static_cast<std::size_t>(best)].image;
        depth_buffer_.erase(depth_buffer_.begin(), depth_buffer_.begin() + best + 1);
        pending_color_.reset();
        post_locked(bgr, depth, stamp);
        posted = true;
      } else if (last_depth_steady_ && teleop::seconds_between(*last_depth_steady_, now) < config_.depth_expected_s) {
        // Depth flows: wait for this frame's depth; a superseded pending frame goes alone.
        if (pending_color_) {
          post_locked(pending_color_->image, cv::Mat(), pending_color_->stamp);
          posted = true;
        }
        pending_color_ = PendingColor{bgr, stamp};
      } else {
        pending_color_.reset();
        post_locked(bgr, cv::Mat(), stamp);
        posted = true;
      }
    }
    if (posted) notify_frame();
  }

  void on_depth(const sensor_msgs::Image& m) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (std::uint64_t* reason = check_image(m, true)) {
        ++*reason;
        return;
      }
      const int w = static_cast<int>(m.width), h = static_cast<int>(m.height);
      const int cw = ref_width_ > 0 ? ref_width_ : info_width_;
      const int ch = ref_width_ > 0 ? ref_height_ : info_height_;
      if (cw > 0 && (w != cw || h != ch)) {
        ++status_.drops.depth_size_mismatch;
        return;
      }
    }
    cv::Mat depth;
    try {
      depth = cv_bridge::toCvCopy(m)->image;
      if (m.encoding == sensor_msgs::image_encodings::MONO16) depth = depth.reshape(1);
    } catch (const std::exception&) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.drops.conversion_error;
      return;
    }
    const double stamp = m.header.stamp.toSec();
    bool posted = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.depth_frames;
      last_depth_steady_ = Clock::now();
      if (pending_color_ && std::fabs(pending_color_->stamp - stamp) <= config_.depth_match_tolerance_s &&
          pending_color_->image.size() == depth.size()) {
        post_locked(pending_color_->image, depth, pending_color_->stamp);
        pending_color_.reset();
        posted = true;
      } else {
        depth_buffer_.push_back(BufferedDepth{depth, stamp});
        while (depth_buffer_.size() > 5) depth_buffer_.pop_front();
      }
    }
    if (posted) notify_frame();
  }

  // Why a camera info cannot be used ("" when it can): K = [fx 0 cx; 0 fy
  // cy; 0 0 1], row major, must give finite positive focal lengths and a
  // principal point inside an image of at most the maximum size.
  std::string camera_info_problem(const sensor_msgs::CameraInfo& m) const {
    const double fx = m.K[0], fy = m.K[4], cx = m.K[2], cy = m.K[5];
    if (m.width == 0 || m.height == 0) return "no image size";
    if (m.width > static_cast<std::uint32_t>(config_.max_image_width) ||
        m.height > static_cast<std::uint32_t>(config_.max_image_height)) {
      return "image size " + std::to_string(m.width) + "x" + std::to_string(m.height) + " above the maximum";
    }
    if (!(std::isfinite(fx) && fx > 0.0 && std::isfinite(fy) && fy > 0.0)) return "fx and fy must be finite and > 0";
    if (!(std::isfinite(cx) && cx >= 0.0 && cx <= m.width && std::isfinite(cy) && cy >= 0.0 && cy <= m.height)) {
      return "cx and cy must be finite and inside the image";
    }
    return {};
  }

  void on_info(const sensor_msgs::CameraInfo& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const std::string problem = camera_info_problem(m);
    if (!problem.empty()) {
      ++status_.rejected_camera_info;
      ROS_WARN_THROTTLE(10.0, "vap station: camera info on %s ignored: %s", config_.topics.camera_info.c_str(),
                        problem.c_str());
      return;
    }
    info_width_ = static_cast<int>(m.width);
    info_height_ = static_cast<int>(m.height);
    ref_width_ = info_width_;
    ref_height_ = info_height_;
    vision::CameraIntrinsics k;
    k.width = info_width_;
    k.height = info_height_;
    k.fx = m.K[0];
    k.fy = m.K[4];
    k.cx = m.K[2];
    k.cy = m.K[5];
    status_.camera = k;
  }

  void on_pose(const geometry_msgs::PoseStamped& m) {
    const auto& q = m.pose.orientation;
    std::lock_guard<std::mutex> lock(mutex_);
    RobotState& r = status_.robot;
    r.have_pose = true;
    r.x = m.pose.position.x;
    r.y = m.pose.position.y;
    r.z = m.pose.position.z;
    r.roll = std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
  }

  // A fault is an ERROR from the robot's own node: WARN is advice (e.g. the
  // simulator's clamped commands) and any other node may publish here.
  void on_faults(const ros::MessageEvent<diagnostic_msgs::DiagnosticArray const>& event) {
    const bool from_robot = event.getPublisherName() == robot_node_;
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& s : event.getMessage()->status) {
      if (s.level == diagnostic_msgs::DiagnosticStatus::OK) continue;
      if (!from_robot || s.level != diagnostic_msgs::DiagnosticStatus::ERROR) {
        ++status_.robot.ignored_fault_reports;
        continue;
      }
      ++status_.robot.faults;
      status_.robot.last_fault = s.name + ": " + s.message;
    }
  }

  void on_estop(const ros::MessageEvent<std_msgs::Bool const>& event) {
    if (!event.getMessage()->data) return;  // false does nothing: only the operator resets
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++status_.estop_requests;
    }
    ROS_WARN("vap station: e-stop requested on %s by %s", config_.topics.estop.c_str(),
             event.getPublisherName().c_str());
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    if (estop_listener_) estop_listener_();
  }

  // --- commands -----------------------------------------------------------
  void send(const teleop::MotionCommand& command) {
    if (!started_.load(std::memory_order_acquire)) return;
    teleop::MotionCommand c = command;
    const Clock::time_point now = Clock::now();
    const bool stale = teleop::seconds_between(c.stamp, now) > config_.command_max_age_s;
    bool verdict_ok = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      verdict_ok = verdict_up_ && teleop::seconds_between(verdict_time_, now) <= 3.0 / config_.supervisor_rate_hz;
    }
    if (stale || !verdict_ok) {
      c.arm = {};
      c.base = {};
    }
    {
      std::lock_guard<std::mutex> lock(pub_mutex_);
      if (!started_.load()) return;
      arm_pub_.publish(to_msg(c.arm));
      base_pub_.publish(to_msg(c.base));
      const bool changed = !last_gripper_sent_ || *last_gripper_sent_ != c.gripper;
      if (changed || teleop::seconds_between(last_gripper_time_, now) >= 1.0 / config_.gripper_repeat_hz) {
        std_msgs::Bool g;
        g.data = c.gripper == teleop::Gripper::kClosed;
        gripper_pub_.publish(g);
        last_gripper_sent_ = c.gripper;
        last_gripper_time_ = now;
      }
      // The final command at shutdown says nothing about the e-stop.
      if ((command.zero_reasons & teleop::kZeroShutdown) == 0) {
        estop_engaged_ = (command.zero_reasons & teleop::kZeroEstop) != 0;
        publish_estop_state_locked();
      }
    }
    std::lock_guard<std::mutex> lock(mutex_);
    ++status_.commands_sent;
    if (stale) ++status_.stale_commands;
    if (!verdict_ok && !command.arm.is_zero()) ++status_.zeroed_by_link;
    status_.last_command = c;
  }

  // station/estop_state on change (pub_mutex_ held).
  void publish_estop_state_locked() {
    if (estop_published_ == estop_engaged_) return;
    std_msgs::Bool m;
    m.data = estop_engaged_;
    estop_state_pub_.publish(m);
    estop_published_ = estop_engaged_;
  }

  // --- supervision --------------------------------------------------------
  // Re-registers every advertised and subscribed topic of this process with
  // the master (see ros_link.hpp). True when every call succeeded.
  bool reregister() {
    const std::string me = ros::this_node::getName();
    const std::string uri = ros::XMLRPCManager::instance()->getServerURI();
    const ros::TopicManagerPtr& tm = ros::TopicManager::instance();
    bool ok = true;
    ros::V_string advertised;
    tm->getAdvertisedTopics(advertised);
    for (const std::string& topic : advertised) {
      const ros::PublicationPtr pub = tm->lookupPublication(topic);
      XmlRpc::XmlRpcValue args, result, payload;
      args[0] = me;
      args[1] = topic;
      args[2] = pub ? pub->getDataType() : std::string("*");
      args[3] = uri;
      if (!ros::master::execute("registerPublisher", args, result, payload, false)) ok = false;
    }
    ros::V_string subscribed;
    tm->getSubscribedTopics(subscribed);
    std::string host;
    uint32_t port = 0;
    const bool self_ok = ros::network::splitURI(uri, host, port);
    for (const std::string& topic : subscribed) {
      const auto type = subscribed_types_.find(topic);
      XmlRpc::XmlRpcValue args, result, payload;
      args[0] = me;
      args[1] = topic;
      args[2] = type != subscribed_types_.end() ? type->second : std::string("*");
      args[3] = uri;
      if (!ros::master::execute("registerSubscriber", args, result, payload, false)) {
        ok = false;
        continue;
      }
      if (!self_ok || payload.getType() != XmlRpc::XmlRpcValue::TypeArray) continue;
      // What the master would send (publisherUpdate, to our own slave API):
      // its current publishers, plus the peers we are still connected to
      // (a publisher not re-registered with the new master keeps streaming
      // over its TCPROS connection; roscpp drops links missing from the list).
      std::vector<std::string> publishers;
      for (int k = 0; k < payload.size(); ++k) {
        if (payload[k].getType() == XmlRpc::XmlRpcValue::TypeString) publishers.push_back(payload[k]);
      }
      for (const std::string& peer : connected_publishers(host, port, me, topic)) {
        if (std::find(publishers.begin(), publishers.end(), peer) == publishers.end()) publishers.push_back(peer);
      }
      XmlRpc::XmlRpcValue list;
      list.setSize(static_cast<int>(publishers.size()));
      for (std::size_t k = 0; k < publishers.size(); ++k) list[static_cast<int>(k)] = publishers[k];
      XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
      XmlRpc::XmlRpcValue update, reply;
      update[0] = me;
      update[1] = topic;
      update[2] = list;
      if (!client.execute("publisherUpdate", update, reply)) ok = false;
      client.close();
    }
    return ok;
  }

  // The XML-RPC URIs of the publishers a subscription of this node is
  // connected to, from the node's own slave API (getBusInfo: [id, peer URI,
  // direction "i" for inbound, transport, topic, ...]).
  static std::vector<std::string> connected_publishers(const std::string& host, uint32_t port, const std::string& me,
                                                       const std::string& topic) {
    std::vector<std::string> out;
    XmlRpc::XmlRpcClient client(host.c_str(), static_cast<int>(port), "/");
    XmlRpc::XmlRpcValue args, reply;
    args[0] = me;
    if (!client.execute("getBusInfo", args, reply)) return out;
    client.close();
    if (reply.getType() != XmlRpc::XmlRpcValue::TypeArray || reply.size() < 3 ||
        reply[2].getType() != XmlRpc::XmlRpcValue::TypeArray) {
      return out;
    }
    XmlRpc::XmlRpcValue& info = reply[2];
    for (int k = 0; k < info.size(); ++k) {
      XmlRpc::XmlRpcValue& c = info[k];
      if (c.getType() != XmlRpc::XmlRpcValue::TypeArray || c.size() < 5) continue;
      if (c[1].getType() != XmlRpc::XmlRpcValue::TypeString || c[2].getType() != XmlRpc::XmlRpcValue::TypeString ||
          c[4].getType() != XmlRpc::XmlRpcValue::TypeString) {
        continue;
      }
      const std::string direction = c[2], peer = c[1], t = c[4];
      if (direction == "i" && t == topic) out.push_back(peer);
    }
    return out;
  }

  bool node_known_to_master() {
    XmlRpc::XmlRpcValue args, result, payload;
    args[0] = ros::this_node::getName();
    args[1] = ros::this_node::getName();
    return ros::master::execute("lookupNode", args, result, payload, false);
  }

  void supervise_once() {
    const bool master_up = ros::master::check();
    if (master_up && !started_.load()) {
      start_ros();
      std::lock_guard<std::mutex> lock(mutex_);
      need_reregister_ = false;
    } else if (master_up) {
      bool redo = false;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        redo = need_reregister_ || !master_was_up_;
      }
      if (redo || !node_known_to_master()) {
        const bool ok = reregister();
        std::lock_guard<std::mutex> lock(mutex_);
        need_reregister_ = !ok;
        if (ok) {
          ++status_.reconnections;
          ROS_INFO("vap station: re-registered with the master (%llu)",
                   static_cast<unsigned long long>(status_.reconnections));
        }
      }
    }
    bool robot_listens = false;
    {
      std::lock_guard<std::mutex> lock(pub_mutex_);
      robot_listens = started_.load() && arm_pub_.getNumSubscribers() > 0;
    }
    const bool up = update_verdict(master_up, robot_listens);
    std::lock_guard<std::mutex> lock(listeners_mutex_);
    if (link_listener_) link_listener_(up);
  }

  // The link verdict, its reason and the camera figures; returns the verdict.
  bool update_verdict(bool master_up, bool robot_listens) {
    std::lock_guard<std::mutex> lock(mutex_);
    const Clock::time_point now = Clock::now();
    master_was_up_ = master_up;
    status_.master_up = master_up;
    const double since = last_color_steady_ ? teleop::seconds_between(*last_color_steady_, now) : -1.0;
    status_.since_last_color_s = since;
    const bool fresh = since >= 0.0 && since <= config_.color_stale_s;
    const bool up = master_up && started_.load() && fresh && robot_listens;
    status_.link_up = up;
    verdict_up_ = up;
    verdict_time_ = now;
    if (up) {
      status_.down_reason.clear();
    } else if (!master_up) {
      status_.down_reason = "ROS master unreachable (" + ros::master::getURI() + ")";
    } else if (since < 0.0) {
      status_.down_reason = "no colour frame received on " + config_.topics.color_image;
    } else if (!fresh) {
      std::ostringstream os;
      os.precision(2);
      os << std::fixed << "no colour frame for " << since << " s (limit " << config_.color_stale_s << " s)";
      status_.down_reason = os.str();
    } else {
      status_.down_reason = "no robot subscribed to " + config_.topics.arm_cmd_vel;
    }
    update_camera_rate_locked(now, since);
    return up;
  }

  void update_camera_rate_locked(Clock::time_point now, double since) {
    const double window = teleop::seconds_between(fps_window_start_, now);
    if (window >= 1.0) {
      status_.camera_fps = static_cast<double>(fps_window_frames_) / window;
      fps_window_frames_ = 0;
      fps_window_start_ = now;
    } else if (since < 0.0 || since > config_.color_stale_s) {
      status_.camera_fps = 0.0;
    } else if (status_.camera_fps == 0.0 && window > 0.2) {
      status_.camera_fps = static_cast<double>(fps_window_frames_) / window;  // first, partial window
    }
    const ros::Time rnow = (started_.load() && ros::Time::isValid()) ? ros::Time::now() : ros::Time();
    status_.image_age_s = (last_color_stamp_ > 0.0 && !rnow.isZero()) ? rnow.toSec() - last_color_stamp_ : -1.0;
  }

  void publish_state() {
    if (!started_.load()) return;
    StationStateReport report;
    {
      std::lock_guard<std::mutex> lock(listeners_mutex_);
      if (state_provider_) report = state_provider_();
    }
    const LinkStatus s = snapshot();
    const nlohmann::json js = {{"node", report.node},
                               {"module", report.module},
                               {"autonomy_level", report.autonomy_level},
                               {"estop", report.estop},
                               {"mode", report.mode},
                               {"autonomous", report.autonomous},
                               {"link_up", s.link_up},
                               {"joystick_connected", report.joystick_connected}};
    std_msgs::String state;
    // Invalid UTF-8 in a name is replaced, never thrown on.
    state.data = js.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    const diagnostic_msgs::DiagnosticArray diag = diagnostics(report, s);
    std::lock_guard<std::mutex> lock(pub_mutex_);
    if (!started_.load()) return;
    state_pub_.publish(state);
    diag_pub_.publish(diag);
  }

  diagnostic_msgs::DiagnosticArray diagnostics(const StationStateReport& report, const LinkStatus& s) const {
    diagnostic_msgs::DiagnosticArray diag;
    diag.header.stamp = ros::Time::now();
    diag.status = {link_diagnostics(s), camera_diagnostics(s), drop_diagnostics(s)};
    using DS = diagnostic_msgs::DiagnosticStatus;
    DS joy;
    joy.name = "vap_station: joystick";
    joy.hardware_id = "vap_station";
    joy.level = report.joystick_connected ? DS::OK : DS::WARN;
    joy.message = report.joystick_connected ? "connected: " + report.joystick_name : "not connected";
    joy.values = {kv("connected", report.joystick_connected ? "true" : "false"), kv("name", report.joystick_name),
                  kv("mode", report.mode), kv("estop", report.estop ? "true" : "false")};
    diag.status.push_back(joy);
    return diag;
  }

  static diagnostic_msgs::DiagnosticStatus link_diagnostics(const LinkStatus& s) {
    using DS = diagnostic_msgs::DiagnosticStatus;
    DS link;
    link.name = "vap_station: link";
    link.hardware_id = "vap_station";
    link.level = s.link_up ? DS::OK : DS::ERROR;
    link.message = s.link_up ? "up" : "down: " + s.down_reason;
    link.values = {kv("link_up", s.link_up ? "true" : "false"),
                   kv("master_up", s.master_up ? "true" : "false"),
                   kv("reason", s.down_reason),
                   kvn("reconnections", s.reconnections),
                   kvn("since_last_color_s", s.since_last_color_s),
                   kvn("commands_sent", s.commands_sent),
                   kvn("stale_commands", s.stale_commands),
                   kvn("zeroed_by_link", s.zeroed_by_link),
                   kvn("estop_requests", s.estop_requests),
                   kvn("robot_faults", s.robot.faults),
                   kvn("ignored_fault_reports", s.robot.ignored_fault_reports)};
    return link;
  }

  static diagnostic_msgs::DiagnosticStatus camera_diagnostics(const LinkStatus& s) {
    using DS = diagnostic_msgs::DiagnosticStatus;
    DS cam;
    cam.name = "vap_station: camera";
    cam.hardware_id = "vap_station";
    cam.level = s.camera_fps > 0.0 ? DS::OK : DS::WARN;
    std::ostringstream os;
    os.precision(1);
    os << std::fixed << s.camera_fps << " fps, image age " << s.image_age_s << " s";
    cam.message = os.str();
    cam.values = {kvn("fps", s.camera_fps),
                  kvn("image_age_s", s.image_age_s),
                  kvn("color_frames", s.color_frames),
                  kvn("depth_frames", s.depth_frames),
                  kvn("posted_frames", s.posted_frames),
                  kvn("posted_with_depth", s.posted_with_depth),
                  kvn("rejected_camera_info", s.rejected_camera_info)};
    return cam;
  }

  diagnostic_msgs::DiagnosticStatus drop_diagnostics(const LinkStatus& s) const {
    using DS = diagnostic_msgs::DiagnosticStatus;
    DS drops;
    drops.name = "vap_station: dropped frames";
    drops.hardware_id = "vap_station";
    drops.level = s.drops.total() > 0 ? DS::WARN : DS::OK;
    drops.message = std::to_string(s.drops.total()) + " bad images dropped";
    drops.values = {kvn("unsupported_encoding", s.drops.unsupported_encoding),
                    kvn("empty_data", s.drops.empty_data),
                    kvn("too_large", s.drops.too_large),
                    kvn("bad_data_size", s.drops.bad_data_size),
                    kvn("wrong_size", s.drops.wrong_size),
                    kvn("stale_stamp", s.drops.stale_stamp),
                    kvn("depth_size_mismatch", s.drops.depth_size_mismatch),
                    kvn("conversion_error", s.drops.conversion_error),
                    kvn("superseded_before_vision", mailbox_.dropped())};
    return drops;
  }

  LinkStatus snapshot() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return status_;
  }

  void run() {
    Clock::time_point next_state = Clock::now();
    for (;;) {
      try {
        supervise_once();
      } catch (const std::exception& e) {
        // E.g. an invalid topic name from a parameter: report, keep trying.
        ROS_ERROR_THROTTLE(10.0, "vap station: link supervision: %s", e.what());
        std::lock_guard<std::mutex> lock(mutex_);
        status_.link_up = false;
        verdict_up_ = false;
        status_.down_reason = std::string("link set-up failed: ") + e.what();
      }
      const Clock::time_point now = Clock::now();
      double period_s = 0.5, state_period_s = 1.0;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        period_s = 1.0 / config_.supervisor_rate_hz;
        state_period_s = 1.0 / config_.state_rate_hz;
      }
      if (now >= next_state) {
        publish_state();
        next_state = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(state_period_s));
      }
      const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period_s));
      std::unique_lock<std::mutex> lock(stop_mutex_);
      if (stop_cv_.wait_for(lock, std::min(period, std::max(Clock::duration::zero(), next_state - Clock::now())),
                            [this] { return stop_; })) {
        return;
      }
    }
  }
};

RosLink::RosLink(LinkConfig config, vision::FrameMailbox& mailbox, int argc, char** argv) {
  config.validate();
  impl_ = std::make_unique<Impl>(std::move(config), mailbox);
  if (!ros::isInitialized()) {
    int n = argc;
    char fallback[] = "vap_station";
    char* fallback_argv[] = {fallback, nullptr};
    if (argv == nullptr || argc <= 0) {
      n = 1;
      argv = fallback_argv;
    }
    ros::init(n, argv, impl_->config_.node_name, ros::init_options::NoSigintHandler);
  }
  ros::master::setRetryTimeout(ros::WallDuration(impl_->config_.master_retry_timeout_s));
  impl_->supervisor_ = std::thread([this] { impl_->run(); });
}

RosLink::~RosLink() {
  {
    std::lock_guard<std::mutex> lock(impl_->stop_mutex_);
    impl_->stop_ = true;
  }
  impl_->stop_cv_.notify_all();
  if (impl_->supervisor_.joinable()) impl_->supervisor_.join();
  if (impl_->started_.load()) std::this_thread::sleep_for(kFinalCommandLinger);
  impl_->stop_ros();
}

void RosLink::send(const teleop::MotionCommand& command) { impl_->send(command); }

void RosLink::set_link_listener(std::function<void(bool)> listener) {
  std::lock_guard<std::mutex> lock(impl_->listeners_mutex_);
  impl_->link_listener_ = std::move(listener);
}

void RosLink::set_state_provider(std::function<StationStateReport()> provider) {
  std::lock_guard<std::mutex> lock(impl_->listeners_mutex_);
  impl_->state_provider_ = std::move(provider);
}

void RosLink::set_frame_listener(std::function<void()> listener) {
  std::lock_guard<std::mutex> lock(impl_->listeners_mutex_);
  impl_->frame_listener_ = std::move(listener);
}

void RosLink::set_estop_listener(std::function<void()> listener) {
  std::lock_guard<std::mutex> lock(impl_->listeners_mutex_);
  impl_->estop_listener_ = std::move(listener);
}

LinkStatus RosLink::status() const { return impl_->snapshot(); }

namespace {

// ros::param::set gives no answer; the master's own call says whether it took it.
std::string set_master_param(bool started, const std::string& name, const XmlRpc::XmlRpcValue& value) {
  if (!started) return "ROS is not started (no master yet)";
  XmlRpc::XmlRpcValue params, result, payload;
  params[0] = ros::this_node::getName();
  params[1] = ros::names::resolve(name);
  params[2] = value;
  if (!ros::master::execute("setParam", params, result, payload, true)) return "the master refused to set " + name;
  return {};
}

}  // namespace

std::string RosLink::set_param(const std::string& name, const std::string& value) {
  return set_master_param(impl_->started_.load(), name, XmlRpc::XmlRpcValue(value));
}

std::string RosLink::set_param(const std::string& name, double value) {
  return set_master_param(impl_->started_.load(), name, XmlRpc::XmlRpcValue(value));
}

std::string RosLink::call_trigger(const std::string& service, double timeout_s, std::string* message) {
  if (!impl_->started_.load()) return "ROS is not started (no master yet)";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  if (!ros::service::waitForService(service, ros::Duration(timeout_s))) return "no service " + service;
  // roscpp's service call has no timeout: it runs on a thread of its own that
  // owns everything it touches, and is left to finish by itself (detached)
  // when the server does not answer in time, so no caller, and no shutdown
  // waiting for one, hangs on a stuck server.
  using Answer = std::pair<std::string, std::string>;  // why not, the reply's message
  auto answer = std::make_shared<std::promise<Answer>>();
  std::future<Answer> result = answer->get_future();
  std::thread([service, answer] {
    std_srvs::Trigger srv;
    if (!ros::service::call(service, srv)) {
      answer->set_value({"the call to " + service + " failed", {}});
    } else {
      answer->set_value(
          {srv.response.success ? std::string() : service + " refused: " + srv.response.message, srv.response.message});
    }
  }).detach();
  if (result.wait_until(deadline) != std::future_status::ready) {
    return "no answer from " + service + " within " + std::to_string(timeout_s) + " s";
  }
  const Answer a = result.get();
  if (message != nullptr) *message = a.second;
  return a.first;
}

double RosLink::ros_now_s() const {
  if (!impl_->started_.load() || !ros::Time::isValid()) return 0.0;
  return ros::Time::now().toSec();
}

LinkConfig RosLink::config() const {
  std::lock_guard<std::mutex> lock(impl_->mutex_);
  return impl_->config_;
}

RobotLinkFactory ros_link_factory(LinkConfig config, int argc, char** argv) {
  return [config = std::move(config), argc, argv](vision::FrameMailbox& mailbox) -> std::unique_ptr<RobotLink> {
    return std::make_unique<RosLink>(config, mailbox, argc, argv);
  };
}

}  // namespace vap::app
