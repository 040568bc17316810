#include "study/ros_trial_rig.hpp"

#include <SDL.h>
#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include "core/station_core.hpp"
#include "link/ros_link.hpp"
#include "link/topics.hpp"
#include "session/recorder.hpp"
#include "station/link_snapshot.hpp"
#include "station/trial_runner.hpp"
#include "study/rig_common.hpp"
#include "study/rig_joystick.hpp"
#include "support/processes.hpp"
#include "teleop/teleop_config.hpp"

namespace vap::study {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// The simulator's node name, hence its private parameters' namespace.
constexpr const char* kSimNode = "/vap_sim_robot";
// The station's UI tick (StationController's ui_rate_hz default): the
// runner and the operator's eyes and hands at 30 Hz of real time.
constexpr auto kTickPeriod = std::chrono::microseconds(33333);
// How long the stack may take to come up, and a new scene's frames to come.
constexpr auto kStartLimit = 90s;
constexpr auto kSceneLimit = 30s;
// Frames of the new scene the vision worker has processed before the trial
// starts (the first may be of the world before the reset).
constexpr double kSceneFramesS = 3.0 / 30.0;

std::string make_log_dir() {
  char templ[] = "/tmp/vap-study-ros-XXXXXX";
  if (::mkdtemp(templ) == nullptr) throw std::runtime_error("vap-study: cannot create a log folder under /tmp");
  return templ;
}

// Polls `done` every 20 ms until it holds or `limit` passes.
template <typename F>
bool wait_until(F done, std::chrono::steady_clock::duration limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

// The whole file, for an error message ("" when it cannot be read).
std::string tail_of(const std::string& path, std::size_t max_chars = 1500) {
  std::ifstream in(path);
  std::ostringstream os;
  os << in.rdbuf();
  const std::string text = os.str();
  return text.size() > max_chars ? "..." + text.substr(text.size() - max_chars) : text;
}

}  // namespace

std::string sim_robot_next_to_this_program() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("vap-study: cannot read /proc/self/exe: " + ec.message());
  const fs::path sim = self.parent_path() / "vap-sim-robot";
  if (!fs::exists(sim, ec)) {
    throw std::runtime_error("vap-study: the ROS mode needs vap-sim-robot next to vap-study, and " + sim.string() +
                             " does not exist (build the target vap-sim-robot, or use --fast)");
  }
  return sim.string();
}

struct RosStation::Impl {
  explicit Impl(const RosStationOptions& o);
  ~Impl();
  void start_simulator();
  void start_core();
  void wait_ready();
  void check_simulator();

  RosStationOptions options;
  std::string log_dir = make_log_dir();
  std::unique_ptr<app::RosMaster> master;
  std::unique_ptr<app::ChildProcess> sim;
  bool sdl = false;
  std::unique_ptr<OperatorStick> stick;
  app::RosLink* link = nullptr;  // owned by core
  std::unique_ptr<app::StationCore> core;
};

RosStation::Impl::Impl(const RosStationOptions& o) : options(o) {
  master = std::make_unique<app::RosMaster>(log_dir);
  // Simulated time for every node, set before any starts (roscpp reads it
  // when it starts): the simulator is the clock (docs/simulator.md).
  std::string out;
  if (app::run_command("/usr/bin/rosparam set /use_sim_time true", &out, 30) != 0)
    throw std::runtime_error("vap-study: cannot set /use_sim_time: " + out);
  start_simulator();
  start_core();
  wait_ready();
}

void RosStation::Impl::start_simulator() {
  std::ostringstream rtf;
  rtf << options.real_time_factor;
  sim = std::make_unique<app::ChildProcess>(
      std::vector<std::string>{options.sim_robot_exe, "__name:=vap_sim_robot", "_profile:=" + options.profile,
                               "_profiles_file:=" + options.profiles_file, "_real_time_factor:=" + rtf.str()},
      log_dir + "/vap-sim-robot.log");
}

// The operator's stick is attached before the core's joystick service starts,
// so that the service opens it at once (the mapping's device 0).
void RosStation::Impl::start_core() {
  // SDL must not take SIGINT/SIGTERM from vap-study (they stop the study).
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  if (SDL_InitSubSystem(SDL_INIT_JOYSTICK) != 0)
    throw std::runtime_error(std::string("vap-study: SDL joystick subsystem: ") + SDL_GetError());
  sdl = true;
  if (SDL_NumJoysticks() != 0)
    throw std::runtime_error("vap-study: a joystick is attached; the ROS mode's simulated operator needs device 0");
  app::StationCoreConfig config;
  config.loop = teleop::TeleopConfig{}.loop;  // as the lockstep rig's loop
  stick = std::make_unique<OperatorStick>(config.mapping);
  core = std::make_unique<app::StationCore>(config, [this](vision::FrameMailbox& mailbox) {
    auto l = std::make_unique<app::RosLink>(app::LinkConfig{}, mailbox);
    link = l.get();
    return l;
  });
}

void RosStation::Impl::wait_ready() {
  const bool ready = wait_until(
      [&] {
        const app::StationStatus s = core->status();
        return !sim->running() ||
               (s.link.link_up && s.link.camera && s.vision.processed > 0 && s.control.joystick.connected);
      },
      kStartLimit);
  check_simulator();
  if (!ready) {
    const app::StationStatus s = core->status();
    std::string why = !s.link.link_up           ? "the link is down: " + s.link.down_reason
                      : !s.link.camera          ? "no camera info"
                      : s.vision.processed == 0 ? "no frame processed"
                                                : "the operator's virtual joystick is not connected";
    throw std::runtime_error("vap-study: the ROS stack did not come up within " +
                             std::to_string(std::chrono::duration_cast<std::chrono::seconds>(kStartLimit).count()) +
                             " s (" + why + "); logs in " + log_dir);
  }
}

void RosStation::Impl::check_simulator() {
  if (sim->running()) return;
  throw std::runtime_error("vap-study: vap-sim-robot exited; its log (" + log_dir + "/vap-sim-robot.log):\n" +
                           tail_of(log_dir + "/vap-sim-robot.log"));
}

RosStation::Impl::~Impl() {
  core.reset();  // the loop's final zero, the vision worker, the link (and roscpp)
  stick.reset();
  if (sdl) SDL_QuitSubSystem(SDL_INIT_JOYSTICK);
  sim.reset();
  master.reset();
}

RosStation::RosStation(const RosStationOptions& options) : impl_(std::make_unique<Impl>(options)) {}
RosStation::~RosStation() = default;
app::StationCore& RosStation::core() { return *impl_->core; }
app::RosLink& RosStation::link() { return *impl_->link; }
OperatorStick& RosStation::stick() { return *impl_->stick; }
double RosStation::ros_now_s() const { return impl_->link->ros_now_s(); }
void RosStation::check_simulator() { impl_->check_simulator(); }
const RosStationOptions& RosStation::options() const { return impl_->options; }
const std::string& RosStation::log_dir() const { return impl_->log_dir; }
const std::string& RosStation::master_uri() const { return impl_->master->uri(); }

// ---- The rig

class RosTrialRig final : public Rig {
 public:
  RosTrialRig(RosStation& station, RigConfig c, simop::Subject subject, std::uint64_t seed);
  ~RosTrialRig() override { close(); }
  TrialResult run_trial(const TrialSpec& spec) override { return run(spec); }
  void close() override;

 private:
  double now_s() const { return station.ros_now_s() - epoch_s; }
  TrialResult run(const TrialSpec& spec);
  void begin(const TrialSpec& spec);
  std::string new_scene(std::uint64_t seed);
  void tick();
  void operate();
  app::LinkSnapshot snapshot();
  void reset_move(double cost_s);
  std::pair<std::string, std::string> home_arm(double cost_s);

  RosStation& station;
  RigConfig config;
  simop::Subject subject;
  const double epoch_s;  // the simulator's clock when the rig was made
  const teleop::Clock::time_point epoch = teleop::Clock::now();
  app::TrialRunner runner;
  session::Recorder recorder;
  simop::SimOperator op;
  RigRecording recording;
  BranchRotation branches;
  app::Topics topics;
  bool soft_error_held = false;
  std::uint64_t spec_scene_seed = 0;  // the running trial's first scene
  std::uint64_t reset_faults = 0;     // robot faults of reset moves: charged to no module
  std::uint64_t faults_given = 0;     // the runner's fault count so far (never goes back)
  bool closed = false;
};

namespace {

// The recorder's clock: the simulator's, so that `t` and every duration in
// the session are simulated seconds.
session::RecorderOptions sim_clock_recorder(const RosStation& station, double epoch_s,
                                            teleop::Clock::time_point epoch) {
  session::RecorderOptions o;
  o.clock = [&station, epoch_s, epoch] {
    return epoch + std::chrono::duration_cast<teleop::Clock::duration>(
                       std::chrono::duration<double>(station.ros_now_s() - epoch_s));
  };
  return o;
}

}  // namespace

RosTrialRig::RosTrialRig(RosStation& s, RigConfig c, simop::Subject subj, std::uint64_t seed)
    : station(s),
      config(std::move(c)),
      subject(std::move(subj)),
      epoch_s(s.ros_now_s()),
      runner(config.task, s.core().control(), rig_runner_options(config.profile), [] { return teleop::Clock::now(); }),
      recorder(sim_clock_recorder(s, epoch_s, epoch)),
      op(subject, seed),
      recording(
          recorder, runner, [this] { return now_s(); }, [this](double cost_s) { reset_move(cost_s); }) {
  open_rig_session(recorder, config, subject.id,
                   "vap-study ROS rig (vap-sim-robot, profile " + config.profile.name + ", real-time factor " +
                       std::to_string(station.options().real_time_factor) + ")");
  runner.set_recording(&recording);
  branches.attach(runner);
  app::TrialRunner* r = &runner;
  station.core().set_vision_listener(
      [r](const app::ProcessedFrame& f) { r->on_frame(f.result, f.depth, f.stamp, f.taken); });
}

void RosTrialRig::close() {
  if (std::exchange(closed, true)) return;
  station.core().set_vision_listener(nullptr);  // returns once no call runs
  runner.set_recording(nullptr);
  station.stick().release();
  recorder.close();
}

// The scene of `seed` (sim/reset with ~next_scene_seed), the tracker
// cleared, and frames of the new scene processed; the reply ("scene seed N:
// ...") is checked to name the seed.
std::string RosTrialRig::new_scene(std::uint64_t seed) {
  app::RosLink& link = station.link();
  std::string why = link.set_param(std::string(kSimNode) + "/next_scene_seed", std::to_string(seed));
  std::string reply;
  if (why.empty()) why = link.call_trigger(topics.reset_service, 30.0, &reply);
  if (why.empty() && reply.rfind("scene seed " + std::to_string(seed) + ":", 0) != 0)
    why = "it answered \"" + reply + "\"";
  if (!why.empty()) throw std::runtime_error("ROS rig: the scene of seed " + std::to_string(seed) + ": " + why);
  station.core().clear_target();
  const double reset_at = station.ros_now_s();
  if (!wait_until([&] { return station.core().vision().stamp > reset_at + kSceneFramesS; }, kSceneLimit))
    throw std::runtime_error("ROS rig: no frame of the new scene (seed " + std::to_string(seed) + ") was processed");
  return reply;
}

app::LinkSnapshot RosTrialRig::snapshot() {
  app::LinkSnapshot s = app::link_snapshot(station.core().status().link);
  const std::uint64_t faults = s.robot_faults > reset_faults ? s.robot_faults - reset_faults : 0;
  faults_given = std::max(faults_given, faults);  // a reset's faults may arrive after its reply
  s.robot_faults = faults_given;
  return s;
}

// The operator's hands: the stick and buttons through the virtual joystick
// and the core's joystick service, clicks and E as on the station
// (apply_clicks_and_keys), on what the station's screen shows now.
void RosTrialRig::operate() {
  const app::StationStatus status = station.core().status();
  const std::optional<app::DisplayFrame> frame = station.core().latest_frame();
  StationScreen screen;
  screen.time_s = now_s();
  if (status.link.camera) screen.image_size = cv::Size(status.link.camera->width, status.link.camera->height);
  if (frame) {
    screen.result = &frame->result;
    screen.colour = frame->color;
  }
  screen.roll_rad = status.link.robot.roll;
  screen.control = status.control;
  const simop::OperatorAction a = op.act(operator_view(screen, runner, recording));
  station.stick().hold(a);
  apply_clicks_and_keys(
      a, runner, [this](cv::Point p) { station.core().request_target(p); }, soft_error_held);
}

void RosTrialRig::tick() {
  const auto next = std::chrono::steady_clock::now() + kTickPeriod;
  station.check_simulator();
  operate();
  runner.tick(snapshot());
  branches.choose(runner);
  std::this_thread::sleep_until(next);
}

// sim/home_arm over cost_s (its ~home_move_s), on a thread of its own while
// this one keeps the loop's gripper command open; the error ("" when none)
// and the reply.
std::pair<std::string, std::string> RosTrialRig::home_arm(double cost_s) {
  app::RosLink& link = station.link();
  std::string why = link.set_param(std::string(kSimNode) + "/home_move_s", cost_s);
  if (!why.empty()) return {why, {}};
  const double limit_s = cost_s / station.options().real_time_factor + 30.0;
  auto call = std::async(std::launch::async, [&link, service = topics.home_arm_service, limit_s] {
    std::string reply;
    std::string error = link.call_trigger(service, limit_s, &reply);
    return std::make_pair(error, reply);
  });
  const double until = now_s() + cost_s;
  teleop::AutonomousCommand open;
  open.gripper = teleop::Gripper::kOpen;
  for (;;) {
    const bool answered = call.wait_for(kTickPeriod) == std::future_status::ready;
    if (answered && now_s() >= until) break;
    if (answered) std::this_thread::sleep_for(kTickPeriod);
    station.check_simulator();
    open.vision_stamp = teleop::Clock::now();
    station.core().control().set_autonomous(open);
  }
  station.core().control().set_autonomous(std::nullopt);
  return call.get();
}

// The reset move after a hard fault (thesis §6.2.1), as TrialRig's: the
// gripper opens through the control loop (so its gripper state is the
// robot's again), the simulator carries the arm to the scene's imaging pose,
// and the rig waits the failure's cost in simulated time, the operator's
// hands off the stick. The move's hard faults (each reply line after the
// first) are noted and charged to no module. With RestartScene::New the bin
// is then laid out again (sim/reset with the run's seed, as between trials)
// and both agents forget the old scene.
void RosTrialRig::reset_move(double cost_s) {
  station.stick().release();
  const auto [why, reply] = home_arm(cost_s);
  if (!why.empty()) throw std::runtime_error("ROS rig: the reset move failed: " + why);
  std::istringstream lines(reply);
  std::string line;
  std::getline(lines, line);  // "arm at the imaging pose after ..."
  while (std::getline(lines, line)) {
    recording.note_reset_fault(line);
    ++reset_faults;
  }
  if (config.restart_scene != RestartScene::New) return;
  const int run = recording.task_run() + 1;
  const std::string scene = new_scene(relaid_scene_seed(spec_scene_seed, run));
  runner.forget_scene();
  op.new_scene();
  recording.note("scene laid out again for run " + std::to_string(run) + ": " + scene);
}

// A new scene (scene_seed), the plan set and the trial started; the session
// notes the simulator's reply naming the scene's seed.
void RosTrialRig::begin(const TrialSpec& spec) {
  recording.begin_trial();
  branches.begin(spec.branch_rotation);
  station.stick().release();
  spec_scene_seed = spec.scene_seed;
  const std::string scene = new_scene(spec.scene_seed);
  op.begin_trial(spec.practice);
  runner.set_plan(spec.plan, spec.info);
  runner.tick(snapshot());  // the runner sees the camera before the trial starts
  const std::string refusal = runner.start_trial();
  if (!refusal.empty()) throw std::runtime_error("ROS rig: the trial did not start: " + refusal);
  recording.note("scene: " + scene);
  branches.choose(runner);
}

TrialResult RosTrialRig::run(const TrialSpec& spec) {
  const auto wall_start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_s();
  begin(spec);
  run_until_end(runner, config, recording, [this] { tick(); });
  station.stick().release();
  return recording.result(wall_start, cpu_start);
}

std::unique_ptr<Rig> make_ros_trial_rig(RosStation& station, RigConfig config, simop::Subject subject,
                                        std::uint64_t seed) {
  return std::make_unique<RosTrialRig>(station, std::move(config), std::move(subject), seed);
}

}  // namespace vap::study
