// The headless station core: a robot link, the vision pipeline on a worker
// thread, the operator's input device and the control loop, composed without
// widgets and without ROS (the link is a RobotLink, made by the factory the
// caller passes: app/link's ros_link_factory for the robot, a fake in tests).
// vap-station-cli and vap-station run it.
//
// Threads: the link posts frames to the FrameMailbox and wakes the vision
// worker, which processes the newest frame only (never blocking the link's
// callbacks; frames overwritten meanwhile are counted by the mailbox); the
// control loop (its own thread, ControlLoopConfig::rate_hz) reads the input
// device and hands every command to the link; the link's supervisor sets
// ControlLoop::set_link_up from the link verdict, and an e-stop asked from
// outside (RobotLink::set_estop_listener) engages the loop's e-stop.
//
// The input device: the SDL joystick; with keyboard_fallback, the keyboard
// while no joystick is connected (teleop::FallbackInput; the GUI feeds
// keyboard() with its key events and window focus, after the convention of
// ROS's teleop_twist_keyboard).
//
// One per process: the joystick service owns SDL's joystick subsystem (and
// the ROS link calls ros::init).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/robot_link.hpp"
#include "teleop/control_loop.hpp"
#include "teleop/joystick.hpp"
#include "teleop/keyboard_input.hpp"
#include "teleop/mapping.hpp"
#include "teleop/modes.hpp"
#include "vision/pipeline.hpp"

namespace vap::app {

// Makes the link over the core's mailbox (called once, by the constructor).
using RobotLinkFactory = std::function<std::unique_ptr<RobotLink>(vision::FrameMailbox& mailbox)>;

struct StationCoreConfig {
  teleop::JoystickMapping mapping;  // e.g. teleop::load_mapping("resources/teleop/joystick.yaml")
  teleop::ControlLoopConfig loop;
  std::vector<teleop::ControlMode> allowed_modes = {teleop::ControlMode::kArmXY, teleop::ControlMode::kArmZ,
                                                    teleop::ControlMode::kArmRoll, teleop::ControlMode::kHold};
  vision::VisionPipelineConfig vision;
  bool run_vision = true;
  // The keyboard stands in for a missing joystick (the windowed station,
  // which feeds keyboard() from its key events). A headless core has no
  // keyboard: without a joystick its operator device is simply lost.
  bool keyboard_fallback = false;
};

// The vision worker's latest output, condensed.
struct VisionSummary {
  std::uint64_t processed = 0;  // frames processed
  std::uint64_t errors = 0;     // frames the pipeline rejected (std::exception)
  std::string last_error;
  double stamp = 0.0;  // of the newest processed frame (ROS time, s)
  std::size_t objects = 0;
  std::optional<cv::Point2d> nearest_centroid_px;  // the object nearest the image centre
  bool used_depth = false;
  double processing_ms = 0.0;
  std::uint64_t superseded = 0;  // frames overwritten in the mailbox before vision took them
  // Image stamp to result: ROS now when the result was ready minus the
  // image's stamp, over the last kLatencyWindow results (0 before any).
  double latency_p50_ms = 0.0, latency_p99_ms = 0.0, latency_max_ms = 0.0;
  static constexpr std::size_t kLatencyWindow = 1000;
};

// One processed frame, as the vision listener sees it (on the vision worker
// thread; the references live for the call only).
struct ProcessedFrame {
  const vision::VisionResult& result;
  const cv::Mat& depth;             // the frame's aligned depth as received (16UC1 mm or 32FC1 m); may be empty
  double stamp;                     // the image's stamp (ROS time, s; simulated time under use_sim_time)
  teleop::Clock::time_point taken;  // when the worker took the frame from the mailbox
};

// The newest processed frame with its result, for display.
struct DisplayFrame {
  cv::Mat color;  // BGR, shared with the vision worker's input (never written after posting)
  vision::VisionResult result;
  double stamp = 0.0;
  std::uint64_t processed = 0;  // VisionSummary::processed when it was stored: tells new from seen
};

struct StationStatus {
  LinkStatus link;
  teleop::ControlStatus control;
  VisionSummary vision;
};

class StationCore {
 public:
  // Builds and starts everything (see the class comment). Throws
  // std::invalid_argument for an invalid configuration, std::runtime_error /
  // std::logic_error from the joystick service, and whatever make_link
  // throws.
  StationCore(StationCoreConfig config, const RobotLinkFactory& make_link);
  // Stops the control loop (which sends a final zero motion to the link), the
  // vision worker and the link, in that order.
  ~StationCore();
  StationCore(const StationCore&) = delete;
  StationCore& operator=(const StationCore&) = delete;

  StationStatus status() const;
  VisionSummary vision() const;
  std::optional<vision::VisionResult> latest_vision_result() const;
  std::optional<DisplayFrame> latest_frame() const;
  // Asks the vision worker to start the tracker at `click` (image pixels)
  // before it processes the next frame (VisionPipeline::select_target); the
  // outcome is in last_selection() once that frame is processed. A newer
  // request replaces one not yet served.
  void request_target(cv::Point click);
  struct SelectionOutcome {
    std::uint64_t request = 0;                         // 1, 2, ... per request_target call
    std::optional<vision::TargetSelection> selection;  // nullopt: nothing selectable there
  };
  SelectionOutcome last_selection() const;
  // Asks the vision worker to drop its tracked target before the next frame
  // (VisionPipeline::clear_target), e.g. on a new scene; a click requested
  // earlier and not yet served is dropped with it.
  void clear_target();
  // Called on the vision worker thread after every processed frame (keep it
  // short: it delays the next frame). nullptr detaches; returns once no call
  // of the previous listener is running.
  void set_vision_listener(std::function<void(const ProcessedFrame&)> listener);

  RobotLink& link() { return *link_; }
  teleop::ControlLoop& control() { return *loop_; }
  teleop::JoystickService& joystick() { return *joystick_; }
  // The operator's device while no joystick is connected.
  teleop::KeyboardInput& keyboard() { return keyboard_; }

 private:
  void vision_worker();
  void process_frame(vision::VisionPipeline& pipeline, const vision::FrameMailbox::Frame& frame);
  void record_result(vision::VisionResult r, const vision::FrameMailbox::Frame& frame, double latency_ms);

  StationCoreConfig config_;
  vision::FrameMailbox mailbox_;
  std::unique_ptr<RobotLink> link_;
  std::unique_ptr<teleop::JoystickService> joystick_;
  teleop::KeyboardInput keyboard_;
  std::unique_ptr<teleop::FallbackInput> input_;  // joystick_, else keyboard_ (keyboard_fallback only)
  std::unique_ptr<teleop::ControlLoop> loop_;

  mutable std::mutex vision_mutex_;  // guards the two below
  VisionSummary summary_;
  std::optional<vision::VisionResult> result_;
  cv::Mat result_color_;
  std::optional<cv::Point> pending_click_;
  bool pending_clear_ = false;
  std::uint64_t click_requests_ = 0;
  SelectionOutcome selection_;
  std::vector<double> latency_ms_;  // ring, kLatencyWindow
  std::size_t latency_next_ = 0;

  std::mutex listener_mutex_;  // held while the listener runs
  std::function<void(const ProcessedFrame&)> vision_listener_;

  std::mutex wake_mutex_;
  std::condition_variable wake_cv_;
  bool frame_ready_ = false;
  bool stop_ = false;
  std::thread worker_;
};

}  // namespace vap::app
