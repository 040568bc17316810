#include "core/station_core.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <utility>

namespace vap::app {

StationCore::StationCore(StationCoreConfig config, const RobotLinkFactory& make_link) : config_(std::move(config)) {
  config_.loop.validate();
  config_.vision.validate();
  link_ = make_link(mailbox_);
  if (!link_) throw std::invalid_argument("station core: the link factory made no link");
  joystick_ = std::make_unique<teleop::JoystickService>(config_.mapping);
  teleop::JoystickInput* input = joystick_.get();
  if (config_.keyboard_fallback) {
    input_ = std::make_unique<teleop::FallbackInput>(*joystick_, keyboard_);
    input = input_.get();
  }
  loop_ = std::make_unique<teleop::ControlLoop>(config_.loop, *input, *link_);
  loop_->set_allowed_modes(config_.allowed_modes);
  loop_->set_link_up(false);
  teleop::ControlLoop* loop = loop_.get();
  link_->set_link_listener([loop](bool up) { loop->set_link_up(up); });
  link_->set_estop_listener([loop] { loop->engage_estop(teleop::EstopSource::kTopic); });
  link_->set_state_provider([loop] {
    const teleop::ControlStatus s = loop->status();
    StationStateReport r;
    r.estop = s.estop;
    r.mode = teleop::mode_name(s.mode);
    r.autonomous = s.autonomous;
    r.joystick_connected = s.joystick.connected && s.joystick.device_name != teleop::KeyboardInput::kDeviceName;
    r.joystick_name = s.joystick.device_name;
    return r;
  });
  link_->set_frame_listener([this] {
    {
      std::lock_guard<std::mutex> lock(wake_mutex_);
      frame_ready_ = true;
    }
    wake_cv_.notify_one();
  });
  worker_ = std::thread([this] { vision_worker(); });
  loop_->start();
}

StationCore::~StationCore() {
  // Detach the link's callbacks first: they call into the loop and the worker.
  link_->set_link_listener(nullptr);
  link_->set_estop_listener(nullptr);
  link_->set_state_provider(nullptr);
  link_->set_frame_listener(nullptr);
  set_vision_listener(nullptr);
  loop_->stop();  // its final zero goes to the link, which outlives it
  {
    std::lock_guard<std::mutex> lock(wake_mutex_);
    stop_ = true;
  }
  wake_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  loop_.reset();
  link_.reset();
  input_.reset();
  joystick_.reset();
}

void StationCore::vision_worker() {
  std::unique_ptr<vision::VisionPipeline> pipeline;
  if (config_.run_vision) pipeline = std::make_unique<vision::VisionPipeline>(config_.vision);
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(wake_mutex_);
      wake_cv_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_ || frame_ready_; });
      if (stop_) return;
      frame_ready_ = false;
    }
    std::optional<vision::FrameMailbox::Frame> frame = mailbox_.take();
    if (!frame || !pipeline) continue;
    try {
      process_frame(*pipeline, *frame);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(vision_mutex_);
      ++summary_.errors;
      summary_.last_error = e.what();
    }
  }
}

void StationCore::process_frame(vision::VisionPipeline& pipeline, const vision::FrameMailbox::Frame& frame) {
  const teleop::Clock::time_point taken = teleop::Clock::now();
  std::optional<cv::Point> click;
  std::uint64_t request = 0;
  bool clear = false;
  {
    std::lock_guard<std::mutex> lock(vision_mutex_);
    click.swap(pending_click_);
    request = click_requests_;
    clear = std::exchange(pending_clear_, false);
  }
  if (clear) pipeline.clear_target();
  if (click) {
    SelectionOutcome outcome{request, pipeline.select_target(*click)};
    std::lock_guard<std::mutex> lock(vision_mutex_);
    selection_ = outcome;
  }
  vision::VisionResult r = pipeline.process(frame.color, frame.depth);
  const double latency_ms = (link_->ros_now_s() - frame.stamp) * 1000.0;
  {
    std::lock_guard<std::mutex> lock(listener_mutex_);
    if (vision_listener_) vision_listener_(ProcessedFrame{r, frame.depth, frame.stamp, taken});
  }
  record_result(std::move(r), frame, latency_ms);
}

void StationCore::record_result(vision::VisionResult r, const vision::FrameMailbox::Frame& frame, double latency_ms) {
  std::lock_guard<std::mutex> lock(vision_mutex_);
  VisionSummary& s = summary_;
  ++s.processed;
  s.stamp = frame.stamp;
  s.objects = r.objects.size();
  s.used_depth = r.used_depth;
  s.processing_ms = r.timings.total_ms;
  s.nearest_centroid_px.reset();
  const cv::Point2d centre(frame.color.cols / 2.0, frame.color.rows / 2.0);
  double best = 0.0;
  for (const vision::DetectedObject& o : r.objects) {
    const double d = std::hypot(o.centroid_px.x - centre.x, o.centroid_px.y - centre.y);
    if (!s.nearest_centroid_px || d < best) {
      best = d;
      s.nearest_centroid_px = o.centroid_px;
    }
  }
  if (latency_ms_.size() < VisionSummary::kLatencyWindow) {
    latency_ms_.push_back(latency_ms);
  } else {
    latency_ms_[latency_next_] = latency_ms;
    latency_next_ = (latency_next_ + 1) % latency_ms_.size();
  }
  result_ = std::move(r);
  result_color_ = frame.color;
}
void StationCore::set_vision_listener(std::function<void(const ProcessedFrame&)> listener) {
  std::lock_guard<std::mutex> lock(listener_mutex_);
  vision_listener_ = std::move(listener);
}

VisionSummary StationCore::vision() const {
  VisionSummary s;
  std::vector<double> latency;
  {
    std::lock_guard<std::mutex> lock(vision_mutex_);
    s = summary_;
    latency = latency_ms_;
  }
  s.superseded = mailbox_.dropped();
  if (!latency.empty()) {
    std::sort(latency.begin(), latency.end());
    auto at = [&](double q) { return latency[static_cast<std::size_t>(q * static_cast<double>(latency.size() - 1))]; };
    s.latency_p50_ms = at(0.50);
    s.latency_p99_ms = at(0.99);
    s.latency_max_ms = latency.back();
  }
  return s;
}

std::optional<vision::VisionResult> StationCore::latest_vision_result() const {
  std::lock_guard<std::mutex> lock(vision_mutex_);
  return result_;
}

std::optional<DisplayFrame> StationCore::latest_frame() const {
  std::lock_guard<std::mutex> lock(vision_mutex_);
  if (!result_) return std::nullopt;
  return DisplayFrame{result_color_, *result_, summary_.stamp, summary_.processed};
}

void StationCore::request_target(cv::Point click) {
  std::lock_guard<std::mutex> lock(vision_mutex_);
  pending_click_ = click;
  ++click_requests_;
}

void StationCore::clear_target() {
  std::lock_guard<std::mutex> lock(vision_mutex_);
  pending_click_.reset();
  pending_clear_ = true;
}

StationCore::SelectionOutcome StationCore::last_selection() const {
  std::lock_guard<std::mutex> lock(vision_mutex_);
  return selection_;
}

StationStatus StationCore::status() const {
  StationStatus s;
  s.link = link_->status();
  s.control = loop_->status();
  s.vision = vision();
  return s;
}

}  // namespace vap::app
