#include "sim/sim_node.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <std_msgs/Bool.h>
#include <std_msgs/Int32.h>
#include <std_srvs/Trigger.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <vector>

#include "sim/scene_profile.hpp"

namespace vap::sim {
namespace {

using SteadyClock = std::chrono::steady_clock;

// A parameter that may be absent (keeps `value`), must have the right type.
bool read_double(const ros::NodeHandle& nh, const std::string& key, double* value, std::string* error) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) return true;
  if (v.getType() == XmlRpc::XmlRpcValue::TypeDouble) {
    *value = static_cast<double>(v);
  } else if (v.getType() == XmlRpc::XmlRpcValue::TypeInt) {
    *value = static_cast<int>(v);
  } else {
    *error = "parameter " + nh.resolveName(key) + ": must be a number";
    return false;
  }
  return true;
}

bool read_string(const ros::NodeHandle& nh, const std::string& key, std::string* value, std::string* error) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) return true;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeString) {
    *error = "parameter " + nh.resolveName(key) + ": must be a string";
    return false;
  }
  *value = static_cast<std::string>(v);
  return true;
}

bool read_bool(const ros::NodeHandle& nh, const std::string& key, bool* value, std::string* error) {
  XmlRpc::XmlRpcValue v;
  if (!nh.getParam(key, v)) return true;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeBoolean) {
    *error = "parameter " + nh.resolveName(key) + ": must be true or false";
    return false;
  }
  *value = static_cast<bool>(v);
  return true;
}

teleop::Twist from_msg(const geometry_msgs::Twist& m) {
  teleop::Twist t;
  t.vx = m.linear.x;
  t.vy = m.linear.y;
  t.vz = m.linear.z;
  t.wx = m.angular.x;
  t.wy = m.angular.y;
  t.wz = m.angular.z;
  return t;
}

void fill_image(sensor_msgs::Image* msg, const cv::Mat& mat, const std::string& encoding, const std_msgs::Header& h) {
  msg->header = h;
  msg->height = static_cast<std::uint32_t>(mat.rows);
  msg->width = static_cast<std::uint32_t>(mat.cols);
  msg->encoding = encoding;
  msg->is_bigendian = 0;
  msg->step = static_cast<std::uint32_t>(mat.cols * mat.elemSize());
  msg->data.resize(static_cast<std::size_t>(msg->step) * static_cast<std::size_t>(mat.rows));
  if (mat.isContinuous()) {
    std::memcpy(msg->data.data(), mat.data, msg->data.size());
  } else {
    for (int r = 0; r < mat.rows; ++r)
      std::memcpy(msg->data.data() + static_cast<std::size_t>(r) * msg->step, mat.ptr(r), msg->step);
  }
}

sensor_msgs::CameraInfo camera_info(const vision::CameraIntrinsics& k, const std_msgs::Header& h) {
  sensor_msgs::CameraInfo info;
  info.header = h;
  info.width = static_cast<std::uint32_t>(k.width);
  info.height = static_cast<std::uint32_t>(k.height);
  info.distortion_model = "plumb_bob";
  info.D = {0.0, 0.0, 0.0, 0.0, 0.0};
  info.K = {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0};
  info.R = {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0};
  info.P = {k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0};
  return info;
}

diagnostic_msgs::KeyValue kv(const std::string& key, const std::string& value) {
  diagnostic_msgs::KeyValue out;
  out.key = key;
  out.value = value;
  return out;
}

template <typename T>
std::string str(const T& v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

class SimNode {
 public:
  explicit SimNode(const SimNodeOptions& o) : opt_(o), world_(o.world), renderer_(render_options(o)) {
    ros::NodeHandle& nh = nh_;
    const app::Topics& t = opt_.topics;
    color_pub_ = nh.advertise<sensor_msgs::Image>(t.color_image, 2);
    depth_pub_ = nh.advertise<sensor_msgs::Image>(t.depth_image, 2);
    info_pub_ = nh.advertise<sensor_msgs::CameraInfo>(t.camera_info, 2);
    pose_pub_ = nh.advertise<geometry_msgs::PoseStamped>(t.arm_pose, 10);
    gripper_pub_ = nh.advertise<std_msgs::Bool>(t.gripper_state, 2, true);
    held_pub_ = nh.advertise<std_msgs::Int32>(t.held_object, 2, true);
    faults_pub_ = nh.advertise<diagnostic_msgs::DiagnosticArray>(t.faults, 20, true);
    if (opt_.use_sim_time) clock_pub_ = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
    arm_sub_ = nh.subscribe(t.arm_cmd_vel, 10, &SimNode::on_arm, this, ros::TransportHints().tcpNoDelay());
    base_sub_ = nh.subscribe(t.base_cmd_vel, 10, &SimNode::on_base, this, ros::TransportHints().tcpNoDelay());
    gripper_sub_ = nh.subscribe(t.gripper_command, 10, &SimNode::on_gripper, this);
    reset_srv_ = nh.advertiseService(t.reset_service, &SimNode::on_reset, this);
    home_srv_ = nh.advertiseService(t.home_arm_service, &SimNode::on_home_arm, this);
    sim_now_ = ros::Time(ros::WallTime::now().toSec());
    home_ = world_.arm_local();
  }

  int run(const std::atomic<bool>& stop) {
    ros::AsyncSpinner spinner(2);
    spinner.start();
    ROS_INFO("vap-sim-robot: profile %s, %s scene, seed %llu, %zu objects; camera %.1f Hz, physics %.1f Hz, %s time%s",
             opt_.profile.empty() ? "(none: ideal)" : opt_.profile.c_str(),
             opt_.world.cluttered ? "cluttered" : "uncluttered", static_cast<unsigned long long>(world_.seed()),
             world_.scene().objects.size(), opt_.rate_hz, opt_.physics_hz, opt_.use_sim_time ? "simulated" : "real",
             opt_.use_sim_time ? (" x" + str(opt_.real_time_factor)).c_str() : "");
    std::thread physics([this] { physics_loop(); });
    std::thread camera([this] { camera_loop(); });
    while (!stop.load() && ros::ok() && !failed_.load()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    done_.store(true);
    tick_cv_.notify_all();
    home_cv_.notify_all();
    physics.join();
    camera.join();
    spinner.stop();
    return failed_.load() ? 1 : 0;
  }

 private:
  static vision::RenderOptions render_options(const SimNodeOptions& o) {
    vision::RenderOptions r = o.render;
    if (!o.world.noise) r.noise = vision::NoiseOptions::none();
    return r;
  }

  ros::Time now_locked() const { return opt_.use_sim_time ? sim_now_ : ros::Time::now(); }

  void on_arm(const geometry_msgs::Twist::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    world_.set_arm_command(from_msg(*m));
    arm_stamp_ = now_locked();
    arm_active_ = true;
  }
  void on_base(const geometry_msgs::Twist::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    world_.set_base_command(from_msg(*m));
    base_stamp_ = now_locked();
    base_active_ = true;
  }
  void on_gripper(const std_msgs::Bool::ConstPtr& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const GraspResult r = world_.set_gripper(m->data);
    if (m->data && r.success && r.reason.empty())
      ROS_INFO("vap-sim-robot: grasped object %d", r.object_id);
    else if (m->data && !r.success && r.reason != "already closed")
      ROS_INFO("vap-sim-robot: grasp failed: %s", r.reason.c_str());
    state_dirty_ = true;
  }
  // ~next_scene_seed (a decimal string, as an XML-RPC integer holds only 32
  // bits, or an integer >= 0), taken and deleted: the seed of the next reset,
  // so that a study rig gets the scene its trial asks for. False with `error`
  // when it is set but not a seed.
  bool take_next_seed(std::optional<std::uint64_t>* seed, std::string* error) {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam("next_scene_seed", v)) return true;
    pnh_.deleteParam("next_scene_seed");
    const std::string name = pnh_.resolveName("next_scene_seed");
    if (v.getType() == XmlRpc::XmlRpcValue::TypeInt && static_cast<int>(v) >= 0) {
      *seed = static_cast<std::uint64_t>(static_cast<int>(v));
      return true;
    }
    if (v.getType() == XmlRpc::XmlRpcValue::TypeString) {
      const std::string text = static_cast<std::string>(v);
      char* end = nullptr;
      errno = 0;
      const unsigned long long n = std::strtoull(text.c_str(), &end, 10);
      if (!text.empty() && text[0] != '-' && *end == '\0' && errno == 0) {
        *seed = n;
        return true;
      }
    }
    *error = "parameter " + name + ": must be a seed (an integer >= 0, or its decimal digits as a string)";
    return false;
  }

  bool on_reset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    std::optional<std::uint64_t> given;
    std::string error;
    if (!take_next_seed(&given, &error)) {  // read before the lock: a master round trip
      res.success = false;
      res.message = error;
      return true;
    }
    std::lock_guard<std::mutex> lock(mutex_);
    const std::uint64_t seed = given.value_or(opt_.world.seed + world_.reset_count() + 1);
    world_.reset(seed);
    home_ = world_.arm_local();
    homing_.reset();
    home_cv_.notify_all();
    arm_active_ = base_active_ = false;
    state_dirty_ = true;
    std::ostringstream m;
    m << "scene seed " << seed << ": " << world_.scene().objects.size() << " objects ("
      << (opt_.world.cluttered ? "cluttered" : "uncluttered") << ")";
    res.success = true;
    res.message = m.str();
    ROS_INFO("vap-sim-robot: reset: %s", res.message.c_str());
    return true;
  }

  // sim/home_arm: the reset move after a hard fault (thesis §6.2.1), as the
  // lockstep rig makes it: the gripper opens (what is held drops), commands
  // are ignored, and the physics thread carries the arm to the scene's
  // imaging pose over ~home_move_s (read at each call) of node time along
  // reset_move_pose. Answers when the arm is there: the first line says so,
  // each further line is a hard fault of the move ("collision: ...").
  bool on_home_arm(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
    double move_s = 3.0;
    std::string error;
    if (!read_double(pnh_, "home_move_s", &move_s, &error) || !(move_s >= 0.0) || move_s > 600.0) {
      res.success = false;
      res.message = error.empty() ? "parameter " + pnh_.resolveName("home_move_s") + ": must be in [0, 600]" : error;
      return true;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    world_.zero_commands();
    world_.set_gripper(false);
    arm_active_ = base_active_ = false;
    state_dirty_ = true;
    homing_ = Homing{world_.arm_local(), home_, 0.0, move_s, false, {}};
    home_cv_.wait(lock, [&] { return done_.load() || !homing_ || homing_->finished; });
    if (!homing_) {
      res.success = false;
      res.message = done_.load() ? "shutting down" : "the scene was reset during the move";
      return true;
    }
    std::ostringstream m;
    m << "arm at the imaging pose after " << homing_->move_s << " s, gripper open";
    for (const std::string& f : homing_->faults) m << "\n" << f;
    homing_.reset();
    res.success = true;
    res.message = m.str();
    return true;
  }

  // One physics step of the reset move (under the lock): the pose along the
  // move, then the step, which notes what the fingers hit on the way.
  void step_homing(double dt) {
    homing_->t_s = std::min(homing_->t_s + dt, homing_->move_s);
    const double f = homing_->move_s > 0.0 ? homing_->t_s / homing_->move_s : 1.0;
    world_.zero_commands();
    world_.set_arm_pose(reset_move_pose(homing_->from, homing_->home, f));
    world_.step(dt);
    homing_->finished = f >= 1.0;
  }

  void physics_loop() {
    const double nominal_dt = 1.0 / opt_.physics_hz;
    const auto period = std::chrono::duration_cast<SteadyClock::duration>(
        std::chrono::duration<double>(nominal_dt / (opt_.use_sim_time ? opt_.real_time_factor : 1.0)));
    auto next = SteadyClock::now();
    auto last = next;
    const int state_every = std::max(1, static_cast<int>(std::lround(opt_.physics_hz / 10.0)));
    const int summary_every = std::max(1, static_cast<int>(std::lround(opt_.physics_hz)));
    std::uint64_t tick = 0;
    while (!done_.load()) {
      next += period;
      std::this_thread::sleep_until(next);
      const auto wall = SteadyClock::now();
      if (wall - next > std::chrono::milliseconds(200)) next = wall;  // far behind (suspended?): do not catch up
      double dt = nominal_dt;
      if (!opt_.use_sim_time) dt = std::clamp(std::chrono::duration<double>(wall - last).count(), 1e-4, 0.05);
      last = wall;
      ++tick;

      geometry_msgs::PoseStamped pose;
      std_msgs::Bool closed;
      std_msgs::Int32 held;
      bool publish_state = false;
      std::vector<Fault> faults;
      FaultCounts counts;
      bool colliding = false;
      bool homing = false;
      ros::Time stamp;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (opt_.use_sim_time) sim_now_ += ros::Duration(dt);
        stamp = now_locked();
        const ros::Duration timeout(opt_.command_timeout_s);
        if (arm_active_ && stamp - arm_stamp_ > timeout) {
          world_.set_arm_command({});
          arm_active_ = false;
        }
        if (base_active_ && stamp - base_stamp_ > timeout) {
          world_.set_base_command({});
          base_active_ = false;
        }
        homing = homing_ && !homing_->finished;
        if (homing) {
          step_homing(dt);
        } else {
          world_.step(dt);
        }
        const ArmPose a = world_.arm_pose();
        pose.header.stamp = stamp;
        pose.header.frame_id = opt_.frame_table;
        pose.pose.position.x = a.x_m;
        pose.pose.position.y = a.y_m;
        pose.pose.position.z = a.z_m;
        pose.pose.orientation.z = std::sin(a.roll_rad / 2.0);
        pose.pose.orientation.w = std::cos(a.roll_rad / 2.0);
        closed.data = world_.gripper_closed();
        held.data = world_.held_object();
        publish_state = state_dirty_ || tick % static_cast<std::uint64_t>(state_every) == 0;
        state_dirty_ = false;
        faults = world_.take_faults();
        if (homing) {
          for (const Fault& f : faults) {
            if (is_hard_fault(f.kind)) homing_->faults.push_back(std::string(to_string(f.kind)) + ": " + f.message);
          }
        }
        counts = world_.fault_counts();
        colliding = world_.in_collision();
      }
      tick_cv_.notify_all();
      if (homing) home_cv_.notify_all();
      if (opt_.use_sim_time) {
        rosgraph_msgs::Clock c;
        c.clock = stamp;
        clock_pub_.publish(c);
      }
      pose_pub_.publish(pose);
      if (publish_state) {
        gripper_pub_.publish(closed);
        held_pub_.publish(held);
      }
      if (!faults.empty()) publish_faults(faults, stamp);
      if (tick % static_cast<std::uint64_t>(summary_every) == 0) publish_summary(counts, colliding, stamp);
    }
  }

  void publish_faults(const std::vector<Fault>& faults, const ros::Time& stamp) {
    diagnostic_msgs::DiagnosticArray arr;
    arr.header.stamp = stamp;
    for (const Fault& f : faults) {
      diagnostic_msgs::DiagnosticStatus s;
      s.level =
          is_hard_fault(f.kind) ? diagnostic_msgs::DiagnosticStatus::ERROR : diagnostic_msgs::DiagnosticStatus::WARN;
      s.name = std::string("vap_sim_robot/") + to_string(f.kind);
      s.hardware_id = "vap-sim-robot";
      s.message = f.message;
      s.values.push_back(kv("kind", to_string(f.kind)));
      s.values.push_back(kv("object_id", str(f.object_id)));
      s.values.push_back(kv("sim_time_s", str(f.time_s)));
      arr.status.push_back(s);
      if (is_hard_fault(f.kind)) ROS_WARN("vap-sim-robot: %s", f.message.c_str());
    }
    faults_pub_.publish(arr);
  }

  void publish_summary(const FaultCounts& c, bool colliding, const ros::Time& stamp) {
    diagnostic_msgs::DiagnosticArray arr;
    arr.header.stamp = stamp;
    diagnostic_msgs::DiagnosticStatus s;
    s.level = colliding ? diagnostic_msgs::DiagnosticStatus::ERROR : diagnostic_msgs::DiagnosticStatus::OK;
    s.name = "vap_sim_robot/summary";
    s.hardware_id = "vap-sim-robot";
    s.message = colliding ? "in collision" : "ok";
    s.values.push_back(kv("collisions", str(c.collisions)));
    s.values.push_back(kv("collision_ticks", str(c.collision_ticks)));
    s.values.push_back(kv("speed_clamps", str(c.speed_clamps)));
    s.values.push_back(kv("workspace_clamps", str(c.workspace_clamps)));
    s.values.push_back(kv("grasp_failures", str(c.grasp_failures)));
    s.values.push_back(kv("frames_rendered", str(frames_.load())));
    arr.status.push_back(s);
    faults_pub_.publish(arr);
  }

  void camera_loop() {
    const double period_s = 1.0 / opt_.rate_hz;
    std::uint64_t frame_no = 0;
    try {
      if (opt_.use_sim_time) {
        ros::Time next;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          next = sim_now_;
        }
        while (!done_.load()) {
          {
            std::unique_lock<std::mutex> lock(mutex_);
            tick_cv_.wait(lock, [&] { return done_.load() || sim_now_ >= next; });
            if (done_.load()) break;
            // Frames due while rendering was behind are dropped, not bunched.
            next += ros::Duration(period_s);
            if (sim_now_ >= next) next = sim_now_ + ros::Duration(period_s);
          }
          render_and_publish(++frame_no);
        }
      } else {
        const auto period = std::chrono::duration_cast<SteadyClock::duration>(std::chrono::duration<double>(period_s));
        auto next = SteadyClock::now();
        while (!done_.load()) {
          render_and_publish(++frame_no);
          next += period;
          const auto wall = SteadyClock::now();
          if (wall > next) next = wall;  // behind: the next frame as soon as possible, no burst
          std::this_thread::sleep_until(next);
        }
      }
    } catch (const std::exception& e) {
      std::cerr << "vap-sim-robot: camera failed: " << e.what() << "\n";
      failed_.store(true);
    }
  }

  void render_and_publish(std::uint64_t frame_no) {
    CameraView view;
    std_msgs::Header h;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      view = world_.camera_view();
      h.stamp = now_locked();
    }
    h.frame_id = opt_.frame_camera;
    h.seq = static_cast<std::uint32_t>(frame_no);
    info_pub_.publish(camera_info(renderer_.options().intrinsics, h));
    const bool want_color = color_pub_.getNumSubscribers() > 0;
    const bool want_depth = depth_pub_.getNumSubscribers() > 0;
    if (!want_color && !want_depth) return;  // nobody looks: save the render
    const vision::TabletopFrame f = renderer_.render(view.scene, view.camera, frame_no);
    ++frames_;
    if (want_color) {
      sensor_msgs::ImagePtr img(new sensor_msgs::Image);
      fill_image(img.get(), f.color, "bgr8", h);
      color_pub_.publish(img);
    }
    if (want_depth) {
      sensor_msgs::ImagePtr img(new sensor_msgs::Image);
      fill_image(img.get(), f.depth, "16UC1", h);
      depth_pub_.publish(img);
    }
  }

  struct Homing {        // a reset move under way (sim/home_arm)
    ArmPose from, home;  // base frame
    double t_s = 0.0, move_s = 0.0;
    bool finished = false;            // the arm is at `home`
    std::vector<std::string> faults;  // hard faults of the move, "kind: message"
  };

  SimNodeOptions opt_;
  ros::NodeHandle nh_;        // owns the publishers, subscribers and the services
  ros::NodeHandle pnh_{"~"};  // ~next_scene_seed, ~home_move_s
  std::mutex mutex_;          // guards world_, sim_now_ and the command stamps
  std::condition_variable tick_cv_;
  std::condition_variable home_cv_;  // a reset move advanced or ended
  SimWorld world_;
  ArmPose home_;  // the scene's imaging pose (base frame)
  std::optional<Homing> homing_;
  const vision::TabletopRenderer renderer_;
  ros::Time sim_now_;
  ros::Time arm_stamp_, base_stamp_;
  bool arm_active_ = false, base_active_ = false;
  bool state_dirty_ = true;
  std::atomic<bool> done_{false};
  std::atomic<bool> failed_{false};
  std::atomic<std::uint64_t> frames_{0};
  ros::Publisher color_pub_, depth_pub_, info_pub_, pose_pub_, gripper_pub_, held_pub_, faults_pub_, clock_pub_;
  ros::Subscriber arm_sub_, base_sub_, gripper_sub_;
  ros::ServiceServer reset_srv_, home_srv_;
};

}  // namespace

// ~profile (and ~profiles_file): the profile's world and rendering, the seed kept.
bool load_profile(const ros::NodeHandle& pnh, SimNodeOptions* o, std::string* error) {
  if (!read_string(pnh, "profiles_file", &o->profiles_file, error)) return false;
  if (!read_string(pnh, "profile", &o->profile, error)) return false;
  if (o->profile.empty()) return true;
  try {
    const SceneProfile p = find_scene_profile(o->profiles_file, o->profile);
    const std::uint64_t seed = o->world.seed;
    o->world = p.world;
    o->world.seed = seed;
    o->render = p.render;
  } catch (const ProfileError& e) {
    *error = "parameter " + pnh.resolveName("profile") + ": " + e.what();
    return false;
  }
  return true;
}

bool load_sim_node_options(SimNodeOptions* o, std::string* error) {
  ros::NodeHandle pnh("~");
  ros::NodeHandle nh;
  if (!load_profile(pnh, o, error)) return false;
  double seed = static_cast<double>(o->world.seed);
  if (!read_double(pnh, "seed", &seed, error)) return false;
  if (!(seed >= 0.0) || seed != std::floor(seed) || seed > 9.0e15) {
    *error = "parameter " + pnh.resolveName("seed") + ": must be an integer >= 0";
    return false;
  }
  o->world.seed = static_cast<std::uint64_t>(seed);
  if (!read_bool(pnh, "cluttered", &o->world.cluttered, error)) return false;
  if (!read_bool(pnh, "camera_noise", &o->world.noise, error)) return false;
  struct Positive {
    const char* key;
    double* value;
    double max;
  };
  for (const Positive& p : {Positive{"rate_hz", &o->rate_hz, 1000.0}, Positive{"physics_hz", &o->physics_hz, 2000.0},
                            Positive{"real_time_factor", &o->real_time_factor, 100.0},
                            Positive{"command_timeout_s", &o->command_timeout_s, 60.0}}) {
    if (!read_double(pnh, p.key, p.value, error)) return false;
    if (!(*p.value > 0.0) || *p.value > p.max) {
      *error = "parameter " + pnh.resolveName(p.key) + ": must be in (0, " + str(p.max) + "], got " + str(*p.value);
      return false;
    }
  }
  if (!read_bool(nh, "/use_sim_time", &o->use_sim_time, error)) return false;
  if (!o->use_sim_time && o->real_time_factor != 1.0) {
    *error = "parameter " + pnh.resolveName("real_time_factor") + ": needs /use_sim_time true (simulated time)";
    return false;
  }
  try {
    o->world.validate();
  } catch (const std::exception& e) {
    *error = e.what();
    return false;
  }
  return true;
}

int run_sim_node(const SimNodeOptions& options, const std::atomic<bool>& stop) {
  try {
    SimNode node(options);
    return node.run(stop);
  } catch (const std::exception& e) {
    std::cerr << "vap-sim-robot: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace vap::sim
