#include "study/study.hpp"

#include <algorithm>
#include <atomic>
#include <boost/math/constants/constants.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include "operator/population.hpp"
#include "planner/analysis.hpp"
#include "planner/assumptions.hpp"
#include "planner/atomic_file.hpp"
#include "planner/evaluator.hpp"
#include "planner/task_loader.hpp"
#include "planner/uncertainty.hpp"
#include "study/trial_rig.hpp"
#include "vision/splitmix.hpp"

namespace vap::study {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

std::string clock_text(double seconds) {
  const long s = std::lround(std::max(seconds, 0.0));
  char buf[32];
  if (s >= 3600) {
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ld:%02ld", s / 60, s % 60);
  }
  return buf;
}

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

const char* to_string(StudyMode mode) { return mode == StudyMode::kRos ? "ros" : "fast"; }

std::string progress_line(const Progress& p) {
  std::ostringstream os;
  os << "vap-study: " << p.phase << ": trial " << p.done << "/" << p.total << ", elapsed " << clock_text(p.elapsed_s)
     << ", remaining ~" << clock_text(p.remaining_s);
  return os.str();
}

namespace {

// Soft errors are folded into the retry after them: the station retries a
// soft error in place, while the bundled tasks model a module's failures as
// hard faults (a reset to the start), so counting a soft error as a failure
// would predict a reset and a whole new attempt for it.
constexpr planner::SoftErrors kSoftErrors = planner::SoftErrors::Fold;

// Levels asked for on the command line: each in 0..K (K switchable subtasks), once; ascending.
std::vector<int> checked_levels(std::vector<int> levels, const planner::Task& task) {
  const int max_level = static_cast<int>(task.switchable().size());
  std::sort(levels.begin(), levels.end());
  if (levels.empty()) throw std::invalid_argument("no validation level given");
  for (std::size_t i = 0; i < levels.size(); ++i) {
    if (levels[i] < 0 || levels[i] > max_level)
      throw std::invalid_argument("level " + std::to_string(levels[i]) + " is outside 0.." + std::to_string(max_level) +
                                  " (the task has " + std::to_string(max_level) + " switchable subtasks)");
    if (i > 0 && levels[i] == levels[i - 1])
      throw std::invalid_argument("level " + std::to_string(levels[i]) + " given twice");
  }
  return levels;
}

}  // namespace

Protocol sized_protocol(Protocol protocol, const StudyOptions& options) {
  if (options.quick) {
    protocol.subjects = kQuickSubjects;
    protocol.calibration.trials_per_mode = kQuickTrialsPerMode;
    protocol.validation.trials_per_level = kQuickTrialsPerLevel;
  }
  if (options.subjects) protocol.subjects = *options.subjects;
  if (options.trials_per_mode) protocol.calibration.trials_per_mode = *options.trials_per_mode;
  if (options.trials_per_level) protocol.validation.trials_per_level = *options.trials_per_level;
  if (options.seed) protocol.seed = *options.seed;
  if (options.max_trial_s) {
    if (!(*options.max_trial_s > 0.0)) throw std::invalid_argument("the trial limit must be positive");
    protocol.max_trial_s = *options.max_trial_s;
  }
  if (options.levels) protocol.validation.levels = checked_levels(*options.levels, protocol.task);
  if (protocol.subjects < 1 || protocol.calibration.trials_per_mode < 1 || protocol.validation.trials_per_level < 1)
    throw std::invalid_argument("a study needs at least one subject, one trial per mode and one trial per level");
  CalibrationSpec& c = protocol.calibration;
  c.estimate_from_trial = std::min(c.estimate_from_trial, c.trials_per_mode);
  return protocol;
}

std::vector<TrialSpec> calibration_round(const Protocol& protocol, int s, int k) {
  const std::vector<int> switchable = protocol.task.switchable();
  const auto round = static_cast<std::uint64_t>(k);
  // A mixed plan's scenes come from a stream of their own, so that adding
  // one leaves every other trial as it was.
  std::vector<std::pair<std::vector<int>, std::uint64_t>> plans = {{{}, 2 * round}, {switchable, 2 * round + 1}};
  if (k + 1 >= protocol.calibration.estimate_from_trial) {
    for (std::size_t m = 0; m < protocol.calibration.mixed.size(); ++m)
      plans.emplace_back(protocol.calibration.mixed[m], ((m + 1) << 32) + round);
  }
  std::vector<TrialSpec> specs;
  for (const auto& [autonomous, scene] : plans) {
    TrialSpec spec;
    spec.plan = planner::plan_with_autonomous(protocol.task, autonomous);
    spec.info = {static_cast<int>(autonomous.size()), "fixed"};
    spec.scene_seed = derive_seed(protocol.seed, 1, static_cast<std::uint64_t>(s), scene);
    spec.branch_rotation =
        protocol.calibration.rotate_branches ? s * protocol.calibration.trials_per_mode + k : -1;  // -1: the policy
    spec.practice = k + 1;
    specs.push_back(std::move(spec));
  }
  return specs;
}

std::uint64_t derive_seed(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  using vision::splitmix64;  // its finaliser applied to each part in turn
  return splitmix64(splitmix64(splitmix64(splitmix64(seed) ^ a) ^ b) ^ c);
}

// ---- Estimation and prediction

namespace {

// Each subject's all-manual trials before `from_trial` are practice (thesis
// table 6.2 reports the third trial); all-autonomous trials always count,
// and mixed plans run only in the counted rounds (calibration_round).
std::vector<const planner::TrialRecord*> estimation_trials(const planner::SessionData& data, int from_trial) {
  std::vector<const planner::TrialRecord*> kept;
  std::map<std::pair<std::string, int>, int> seen;  // (events file, level) -> trials so far
  for (const planner::TrialRecord& t : data.trials) {
    if (t.outcome == planner::TrialOutcome::Aborted) continue;
    const int ordinal = ++seen[{t.file, t.level}];
    if (t.level == 0 && ordinal < from_trial) continue;
    kept.push_back(&t);
  }
  return kept;
}

}  // namespace

EstimatedTask estimate_task(const Protocol& protocol, const std::vector<std::string>& session_dirs,
                            const std::string& out_path) {
  const planner::SessionData data = planner::read_sessions(session_dirs);
  EstimatedTask out;
  for (const planner::TrialRecord& t : data.trials) out.trials += t.outcome != planner::TrialOutcome::Aborted;
  const std::vector<const planner::TrialRecord*> used =
      estimation_trials(data, protocol.calibration.estimate_from_trial);
  out.trials_used = static_cast<int>(used.size());
  // Blame only the module that faulted: in the task graph a failure already
  // sends the trial back to the start at the reset's cost, so each module's p
  // must be its own success rate when it runs (an execution's outcome). The
  // thesis's rule `all` (§6.2.1) would also count the earlier successes of
  // the attempt as failures, charging their repetition a second time.
  // Soft errors: kSoftErrors.
  const planner::Estimates estimates = planner::estimate(used, planner::Blame::Last, &protocol.task, kSoftErrors);
  out.evidence = estimates.modules;
  // The same trials and rules per node: each node estimate rests on fewer
  // runs than its module's, so its interval is wider.
  if (protocol.calibration.per_node) {
    out.node_evidence = planner::estimate_nodes(used, planner::Blame::Last, protocol.task, kSoftErrors);
  }

  std::ostringstream header;
  header << "vap-study: p and cost estimated from " << out.trials_used << " of " << out.trials
         << " calibration trials (blame last, soft errors folded into their retries, all-manual trials from each "
            "subject's trial "
         << protocol.calibration.estimate_from_trial << " on"
         << (protocol.calibration.per_node ? "; edge p per node where a subtask runs at several nodes" : "")
         << (protocol.calibration.mixed.empty()
                 ? ""
                 : "; " + std::to_string(protocol.calibration.mixed.size()) + " mixed calibration plans")
         << "); task file " << protocol.task_path;
  const planner::IntoResult into =
      planner::write_estimates_into(protocol.task_text, protocol.task, out.evidence, header.str(), out.node_evidence);
  const std::string why = planner::write_file_atomic(out_path, into.text);
  if (!why.empty()) throw std::runtime_error("cannot write " + why);
  out.task = planner::parse_task(into.text, out_path);
  for (const planner::SessionWarning& w : data.warnings) out.warnings.push_back(w.text());
  for (const auto& [subtask, mode] : into.unknown)
    out.warnings.push_back(protocol.task_path + " has no '" + subtask + "' " + planner::to_string(mode) +
                           " module: its estimate is not used");
  out.warnings.insert(out.warnings.end(), into.warnings.begin(), into.warnings.end());
  return out;
}

std::vector<LevelResult> predict_levels(const Protocol& protocol, const EstimatedTask& estimated, int samples,
                                        std::uint64_t seed) {
  const planner::Task& task = estimated.task;
  planner::Evaluator evaluator(task);
  std::vector<planner::LevelPlan> plans;
  if (protocol.validation.planner == StudyPlanner::Vap) {
    plans = planner::vap_levels(task, planner::vap_ranking(task), evaluator);
  } else {
    for (const planner::VapPlusLevel& l : planner::vap_plus(task, evaluator).levels) plans.push_back(l);
  }
  std::vector<LevelResult> levels;
  for (const int level : protocol.validation.levels) {
    const planner::LevelPlan& lp = plans.at(static_cast<std::size_t>(level));
    const planner::Plan plan = planner::plan_with_autonomous(task, lp.autonomous);
    LevelResult r;
    r.level = level;
    for (const int s : lp.autonomous) r.autonomous.push_back(task.subtasks[s].id);
    r.predicted = planner::evaluate_plan(task, plan).expected_cost;
    planner::UncertaintyOptions u;
    u.samples = samples;
    u.seed = derive_seed(seed, 0x1e7e1, static_cast<std::uint64_t>(level));
    const planner::CostInterval ci =
        planner::predicted_cost_interval(task, plan, estimated.evidence, u, estimated.node_evidence);
    r.predicted_ci = {ci.low, ci.high};
    levels.push_back(std::move(r));
  }
  return levels;
}

RangeCi t_interval(double mean, double variance, int n) {
  if (n < 2 || !std::isfinite(variance)) return {mean, mean};
  const boost::math::students_t t(n - 1);
  const double half = boost::math::quantile(t, 0.975) * std::sqrt(variance / n);
  return {mean - half, mean + half};
}

void measure_levels(const std::vector<std::string>& session_dirs, const planner::Task& task,
                    std::vector<LevelResult>& levels) {
  if (session_dirs.empty()) return;
  const planner::SessionData data = planner::read_sessions(session_dirs);
  const planner::StatsReport stats = planner::compute_stats(data, {}, &task);
  for (LevelResult& r : levels) {
    for (const planner::LevelSummary& s : stats.all.levels) {
      if (s.level != r.level) continue;
      r.trials = s.trials;
      r.successes = s.successes;
      r.measured_mean = s.duration_mean;
      r.measured_ci = t_interval(s.duration_mean, s.duration_var, s.trials);
      // A trial never costs less than nothing: a t interval wider than its
      // mean (few trials, one of them long) is cut at 0.
      r.measured_ci.low = std::max(0.0, r.measured_ci.low);
      r.measured_sd = s.trials > 1 && std::isfinite(s.duration_var) ? std::sqrt(s.duration_var) : 0.0;
    }
  }
}

void summarise(StudyResult& result) {
  // E|mean - true mean| = sqrt(2 / pi) standard errors for a normal mean.
  const double kMeanAbsDeviation = std::sqrt(boost::math::constants::two_div_pi<double>());
  double sum = 0.0, sampling = 0.0, best_predicted = planner::kInfeasible, best_measured = planner::kInfeasible;
  int measured = 0, trials = 0;
  result.predictions_inside_measured_ci = 0;
  result.predicted_optimum = result.measured_optimum = -1;
  for (LevelResult& r : result.levels) {
    if (r.predicted < best_predicted) {
      best_predicted = r.predicted;
      result.predicted_optimum = r.level;
    }
    // No error without a measurement, or against an infeasible prediction
    // (a module estimated never to succeed): NaN, written as null.
    r.error_pct = std::numeric_limits<double>::quiet_NaN();
    if (r.trials == 0 || !std::isfinite(r.predicted)) continue;
    // Relative to the measured cost, as thesis tables 6.3 and 6.4 give it.
    r.error_pct = 100.0 * (r.measured_mean - r.predicted) / r.measured_mean;
    sum += std::abs(r.error_pct);
    sampling += 100.0 * kMeanAbsDeviation * r.measured_sd / std::sqrt(r.trials) / r.measured_mean;
    trials += r.trials;
    if (r.predicted >= r.measured_ci.low && r.predicted <= r.measured_ci.high) ++result.predictions_inside_measured_ci;
    ++measured;
    if (r.measured_mean < best_measured) {
      best_measured = r.measured_mean;
      result.measured_optimum = r.level;
    }
  }
  result.mean_abs_error_pct = measured > 0 ? sum / measured : 0.0;
  result.sampling_error_pct = measured > 0 ? sampling / measured : 0.0;
  // The error of a mean falls as 1 / sqrt(trials).
  const double per_level = measured > 0 ? static_cast<double>(trials) / measured : 0.0;
  const double ratio = result.sampling_error_pct / 10.0;
  result.trials_for_10pct = measured > 0 ? static_cast<int>(std::ceil(per_level * ratio * ratio)) : 0;
}

// ---- Running the phases

namespace {

// One subject's trials of one phase, recorded in one session folder.
struct SubjectWork {
  int subject = 0;      // index into the population
  std::string session;  // relative to the output folder
  RigConfig config;
  std::vector<TrialSpec> trials;
};

// Runs phases over subjects on worker threads; tracks progress and stops.
class PhaseRunner {
 public:
  PhaseRunner(const StudyOptions& options, std::vector<simop::Subject> subjects, std::uint64_t seed)
      : options_(options), subjects_(std::move(subjects)), seed_(seed), start_(Clock::now()) {}

  // Runs every subject's trials; returns false when stopped before the end.
  bool run(const std::string& phase, std::uint64_t phase_id, const std::vector<SubjectWork>& work, StudyResult& result);
  bool stopped() const { return (options_.stop && options_.stop->load()) || failed_.load(); }
  double elapsed_s() const { return seconds_since(start_); }

 private:
  void run_subject(const SubjectWork& w, std::uint64_t phase_id);
  void trial_done(const TrialResult& r);

  const StudyOptions& options_;
  std::vector<simop::Subject> subjects_;
  std::uint64_t seed_;
  Clock::time_point start_;
  std::mutex mutex_;
  std::string phase_;
  int done_ = 0, total_ = 0;
  double phase_wall_ = 0.0, simulated_ = 0.0;
  Clock::time_point phase_start_;
  std::atomic<bool> failed_{false};
  std::exception_ptr error_;
};

void PhaseRunner::trial_done(const TrialResult& r) {
  const std::lock_guard<std::mutex> lock(mutex_);
  ++done_;
  simulated_ += r.duration_s;
  if (!options_.progress) return;
  const double phase_elapsed = seconds_since(phase_start_);
  Progress p;
  p.phase = phase_;
  p.done = done_;
  p.total = total_;
  p.elapsed_s = elapsed_s();
  p.remaining_s = phase_elapsed / done_ * (total_ - done_);
  options_.progress(p);
}

void PhaseRunner::run_subject(const SubjectWork& w, std::uint64_t phase_id) {
  try {
    const simop::Subject& subject = subjects_.at(static_cast<std::size_t>(w.subject));
    const std::uint64_t seed = derive_seed(seed_, phase_id, static_cast<std::uint64_t>(w.subject));
    std::unique_ptr<Rig> rig;
    if (options_.make_rig) {
      rig = options_.make_rig(w.config, subject, seed);
    } else if (options_.mode == StudyMode::kFast) {
      rig = std::make_unique<TrialRig>(w.config, subject, seed);
    } else {
      throw std::logic_error("the ROS mode needs its rig factory (StudyOptions::make_rig)");
    }
    for (const TrialSpec& spec : w.trials) {
      if (stopped()) break;
      trial_done(rig->run_trial(spec));
    }
    rig->close();
  } catch (...) {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (!error_) error_ = std::current_exception();
    failed_ = true;
  }
}

bool PhaseRunner::run(const std::string& phase, std::uint64_t phase_id, const std::vector<SubjectWork>& work,
                      StudyResult& result) {
  phase_ = phase;
  done_ = total_ = 0;
  simulated_ = 0.0;
  for (const SubjectWork& w : work) total_ += static_cast<int>(w.trials.size());
  phase_start_ = Clock::now();
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i = next++; i < work.size() && !stopped(); i = next++) run_subject(work[i], phase_id);
  };
  std::vector<std::thread> threads;
  // The ROS mode has one station (one roscpp, one joystick service) per process.
  const int wanted = options_.mode == StudyMode::kRos ? 1 : options_.jobs;
  const int jobs = std::max(1, std::min<int>(wanted, static_cast<int>(work.size())));
  for (int j = 0; j < jobs; ++j) threads.emplace_back(worker);
  for (std::thread& t : threads) t.join();
  result.simulated_s += simulated_;
  if (error_) std::rethrow_exception(error_);
  return !stopped();
}

std::string subject_dir(const std::string& phase, const simop::Subject& s) { return phase + "/" + s.id; }

RigConfig rig_config(const Protocol& protocol, const planner::Task& task, const std::string& task_path,
                     const std::string& session_dir, const std::string& condition, const StudyOptions& options) {
  RigConfig c;
  c.task = task;
  c.task_path = task_path;
  c.profile = protocol.profile;
  c.session_dir = session_dir;
  c.condition = condition;
  c.max_trial_s = protocol.max_trial_s;
  c.restart_scene = protocol.restart_scene;
  c.stop = options.stop;
  return c;
}

// Each subject alternates an all-manual and an all-autonomous trial (then
// the mixed plans, in the counted rounds: calibration_round); with
// rotate_branches, branch choices rotate over all of the phase's trials of a
// mode, so even one trial per subject samples every transition (thesis §5.2).
std::vector<SubjectWork> calibration_work(const Protocol& protocol, const std::vector<simop::Subject>& subjects,
                                          const StudyOptions& options) {
  std::vector<SubjectWork> work;
  for (int s = 0; s < protocol.subjects; ++s) {
    SubjectWork w;
    w.subject = s;
    w.session = subject_dir("calibration", subjects[static_cast<std::size_t>(s)]);
    w.config = rig_config(protocol, protocol.task, protocol.task_path, (fs::path(options.out_dir) / w.session).string(),
                          "calibration", options);
    for (int k = 0; k < protocol.calibration.trials_per_mode; ++k) {
      for (TrialSpec& spec : calibration_round(protocol, s, k)) w.trials.push_back(std::move(spec));
    }
    work.push_back(std::move(w));
  }
  return work;
}

// Trial j of every level runs on the same scene (common random numbers:
// the levels' differences are not blurred by scene luck), and the trials go
// round the subjects.
std::vector<SubjectWork> validation_work(const Protocol& protocol, const std::vector<simop::Subject>& subjects,
                                         const EstimatedTask& estimated, const std::vector<LevelResult>& levels,
                                         const std::string& estimated_path, const StudyOptions& options) {
  std::vector<SubjectWork> work(static_cast<std::size_t>(protocol.subjects));
  for (int s = 0; s < protocol.subjects; ++s) {
    SubjectWork& w = work[static_cast<std::size_t>(s)];
    w.subject = s;
    w.session = subject_dir("validation", subjects[static_cast<std::size_t>(s)]);
    w.config = rig_config(protocol, estimated.task, estimated_path, (fs::path(options.out_dir) / w.session).string(),
                          "validation", options);
  }
  int next = 0;
  for (const LevelResult& level : levels) {
    std::vector<int> autonomous;
    for (const std::string& id : level.autonomous) autonomous.push_back(estimated.task.subtask_index(id));
    for (int j = 0; j < protocol.validation.trials_per_level; ++j) {
      TrialSpec spec;
      spec.plan = planner::plan_with_autonomous(estimated.task, autonomous);
      spec.info = {level.level, to_string(protocol.validation.planner)};
      spec.scene_seed = derive_seed(protocol.seed, 2, static_cast<std::uint64_t>(j));
      spec.branch_rotation = -1;  // each level's plan as planned, with its policy
      spec.practice = protocol.validation_practice();
      work[static_cast<std::size_t>(next++ % protocol.subjects)].trials.push_back(std::move(spec));
    }
  }
  std::vector<SubjectWork> busy;
  for (SubjectWork& w : work) {
    if (!w.trials.empty()) busy.push_back(std::move(w));
  }
  return busy;
}

// The sessions of `work` that were recorded (a stopped study may not have
// reached every subject), relative to the output folder.
std::vector<std::string> recorded_sessions(const std::string& out_dir, const std::vector<SubjectWork>& work) {
  std::vector<std::string> names;
  for (const SubjectWork& w : work) {
    if (fs::exists(fs::path(out_dir) / w.session / "events.jsonl")) names.push_back(w.session);
  }
  return names;
}

std::vector<std::string> under(const std::string& out_dir, const std::vector<std::string>& names) {
  std::vector<std::string> paths;
  for (const std::string& n : names) paths.push_back((fs::path(out_dir) / n).string());
  return paths;
}

std::string mode_name(planner::Mode mode) { return planner::to_string(mode); }

std::vector<AssumptionFinding> findings(const planner::Task& task, const std::vector<std::string>& sessions) {
  const planner::SessionData data = planner::read_sessions(sessions);
  const std::vector<const planner::TrialRecord*> trials = planner::trial_pointers(data);
  // The same soft-error rule as the estimates: the checks test the model the
  // predictions were made with.
  const planner::AssumptionReport report = planner::check_assumptions(task, trials, kSoftErrors);
  std::vector<AssumptionFinding> out;
  for (const planner::ModeContextTest& m : report.mode_context) {
    std::ostringstream os;
    os << "after manual " << m.after_manual_success << " ok / " << m.after_manual_failure
       << " failed, after autonomous " << m.after_autonomous_success << " ok / " << m.after_autonomous_failure
       << " failed" << (m.testable ? "" : " (not testable: one context only)");
    out.push_back({m.subtask + " (" + mode_name(m.mode) + ")", "mode-context (Fisher)", m.p_value, m.violated, os.str(),
                   m.testable});
  }
  for (const planner::RetryTest& t : report.retries) {
    std::ostringstream os;
    os << "first tries " << t.first_success << " ok / " << t.first_failure << " failed, retries after a hard fault "
       << t.retry_success << " ok / " << t.retry_failure << " failed"
       << (t.testable ? "" : " (not testable: no retry or no first try)");
    out.push_back({t.subtask + " (" + mode_name(t.mode) + ")", "retry independence (Fisher)", t.p_value, t.violated,
                   os.str(), t.testable});
  }
  for (const planner::NodeTest& t : report.nodes) {
    std::ostringstream os;
    for (const planner::NodeCount& n : t.nodes) {
      os << (&n == &t.nodes.front() ? "" : ", ") << "at " << n.node << " " << n.success << " ok / " << n.failure
         << " failed";
    }
    if (!t.testable) os << " (not testable: runs at one node only)";
    out.push_back(
        {t.subtask + " (" + mode_name(t.mode) + ")", "node (Fisher)", t.p_value, t.violated, os.str(), t.testable});
  }
  for (const planner::FailureModelCheck& f : report.failure_model) {
    std::ostringstream os;
    os << f.soft_errors << " soft errors, " << f.hard_faults << " hard faults";
    if (f.folded > 0) os << " (" << f.folded << " soft errors folded into their retries)";
    if (!f.message.empty()) os << ": " << f.message;
    out.push_back({f.subtask + " (" + mode_name(f.mode) + ")", "failure model", 1.0, f.violated, os.str()});
  }
  return out;
}

void prepare_out_dir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec))
    throw std::invalid_argument("--out " + dir + " is not empty: give a new or empty folder");
  fs::create_directories(fs::path(dir) / "calibration", ec);
  if (!ec) fs::create_directories(fs::path(dir) / "validation", ec);
  if (ec) throw std::runtime_error("cannot create " + dir + ": " + ec.message());
}

StudyResult initial_result(const Protocol& protocol, const StudyOptions& options) {
  StudyResult r;
  r.task = protocol.task.name;
  r.protocol = protocol.path;
  r.profile = protocol.profile.name;
  r.restart_scene = to_string(protocol.restart_scene);
  r.mode = to_string(options.mode);
  r.seed = protocol.seed;
  r.quick = options.quick;
  for (const std::vector<int>& plan : protocol.calibration.mixed) {
    std::vector<std::string> ids;
    for (const int s : plan) ids.push_back(protocol.task.subtasks[static_cast<std::size_t>(s)].id);
    r.calibration_mixed.push_back(std::move(ids));
  }
  return r;
}

void mark_stopped(StudyResult& result, const std::string& phase) {
  result.complete = false;
  result.stopped = "during " + phase;
}

}  // namespace

StudyResult run_study(const Protocol& protocol, const StudyOptions& options) {
  prepare_out_dir(options.out_dir);
  StudyResult result = initial_result(protocol, options);
  const std::vector<simop::Subject> subjects = simop::draw_population(protocol.population_seed, protocol.subjects);
  PhaseRunner runner(options, subjects, protocol.seed);

  const std::vector<SubjectWork> calibration = calibration_work(protocol, subjects, options);
  const bool calibrated = runner.run("calibration", 1, calibration, result);
  result.calibration_sessions = recorded_sessions(options.out_dir, calibration);
  const std::vector<std::string> calibration_paths = under(options.out_dir, result.calibration_sessions);
  const std::string estimated_path = (fs::path(options.out_dir) / "estimated-task.yaml").string();
  EstimatedTask estimated;
  if (!calibration_paths.empty()) {
    estimated = estimate_task(protocol, calibration_paths, estimated_path);
    result.calibration_trials = estimated.trials;
    result.estimated_task = "estimated-task.yaml";
    result.estimation_warnings = estimated.warnings;
  }
  if (!calibrated) {
    mark_stopped(result, "calibration");
    result.elapsed_s = runner.elapsed_s();
    return result;
  }
  result.levels = predict_levels(protocol, estimated, options.interval_samples, protocol.seed);

  const std::vector<SubjectWork> validation =
      validation_work(protocol, subjects, estimated, result.levels, estimated_path, options);
  if (!runner.run("validation", 2, validation, result)) mark_stopped(result, "validation");
  result.validation_sessions = recorded_sessions(options.out_dir, validation);
  const std::vector<std::string> validation_paths = under(options.out_dir, result.validation_sessions);
  measure_levels(validation_paths, estimated.task, result.levels);
  summarise(result);

  std::vector<std::string> all = calibration_paths;
  all.insert(all.end(), validation_paths.begin(), validation_paths.end());
  result.assumptions = findings(estimated.task, all);
  result.elapsed_s = runner.elapsed_s();
  return result;
}

}  // namespace vap::study
