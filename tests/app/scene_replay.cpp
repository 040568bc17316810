#include "scene_replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "operator/population.hpp"
#include "planner/task.hpp"
#include "study/study.hpp"

namespace vap::study {

namespace fs = std::filesystem;

const Protocol& bundled_protocol(const std::string& file_name) {
  static std::map<std::string, Protocol> loaded;
  auto it = loaded.find(file_name);
  if (it == loaded.end())
    it = loaded.emplace(file_name, load_protocol(std::string(VAP_RESOURCES_DIR) + "/studies/" + file_name)).first;
  return it->second;
}

const Protocol& with_same_scene_restarts(const std::string& file_name) {
  static std::map<std::string, Protocol> made;
  auto it = made.find(file_name);
  if (it == made.end()) {
    Protocol p = bundled_protocol(file_name);
    p.restart_scene = RestartScene::Same;
    it = made.emplace(file_name, std::move(p)).first;
  }
  return it->second;
}

const Protocol& cluttered_protocol_with_towers() {
  static const Protocol towers = [] {
    Protocol p = bundled_protocol("bin-picking-cluttered.yaml");
    p.profile.scene.clutter_max_levels = 8;
    p.profile.scene.clutter_new_heap_probability = 0.2;
    p.restart_scene = RestartScene::Same;
    p.profile.world.scene_options = p.profile.scene;
    return p;
  }();
  return towers;
}

SceneRun study_trial(const Protocol& protocol, int phase, int s, const TrialSpec& spec, double max_trial_s) {
  const fs::path dir = fs::temp_directory_path() / ("vap-scene-replay-" + std::to_string(phase) + "-" +
                                                    std::to_string(spec.scene_seed) + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  RigConfig config;
  config.task = protocol.task;
  config.task_path = protocol.task_path;
  config.profile = protocol.profile;
  config.session_dir = dir.string();
  config.condition = phase == 1 ? "calibration" : "validation";
  config.max_trial_s = max_trial_s;
  config.restart_scene = protocol.restart_scene;
  const auto subject = static_cast<std::uint64_t>(s);
  SceneRun run;
  {
    TrialRig rig(config, simop::draw_population(protocol.population_seed, protocol.subjects).at(subject),
                 derive_seed(protocol.seed, static_cast<std::uint64_t>(phase), subject));
    run.result = rig.run_trial(spec);
  }
  std::ifstream events(dir / "events.jsonl");
  for (std::string line; std::getline(events, line);) {
    run.events.push_back(nlohmann::json::parse(line));
    if (run.events.back().value("event", "") == "note") run.notes.push_back(run.events.back().value("text", ""));
  }
  const TrialResult& r = run.result;
  std::printf("[scene replay] %s s%02d phase %d: %s after %.1f s, %d modules, %d hard faults%s%s\n",
              protocol.name.c_str(), s + 1, phase, planner::to_string(r.outcome), r.duration_s, r.modules,
              r.hard_faults, r.reason.empty() ? "" : ": ", r.reason.c_str());
  for (const std::string& n : run.notes) std::printf("[scene replay]   %s\n", n.c_str());
  fs::remove_all(dir);
  return run;
}

namespace {

TrialSpec calibration_spec(const Protocol& protocol, int s, int k, bool autonomous) {
  const std::vector<int> switchable = protocol.task.switchable();
  TrialSpec spec;
  spec.plan =
      autonomous ? planner::plan_with_autonomous(protocol.task, switchable) : planner::all_manual_plan(protocol.task);
  spec.info = {autonomous ? static_cast<int>(switchable.size()) : 0, "fixed"};
  spec.scene_seed = derive_seed(protocol.seed, 1, static_cast<std::uint64_t>(s),
                                static_cast<std::uint64_t>(2 * k + (autonomous ? 1 : 0)));
  spec.branch_rotation = s * protocol.calibration.trials_per_mode + k;
  spec.practice = k + 1;
  return spec;
}

}  // namespace

TrialSpec manual_calibration_spec(const Protocol& protocol, int s, int k) {
  return calibration_spec(protocol, s, k, false);
}

TrialSpec autonomous_calibration_spec(const Protocol& protocol, int s, int k) {
  return calibration_spec(protocol, s, k, true);
}

int most_soft_errors_in_a_row(const SceneRun& run, const std::string& subtask) {
  int in_a_row = 0, most = 0;
  for (const nlohmann::json& e : run.events) {
    if (e.value("event", "") != "module_end") continue;
    const bool soft_error = e.value("subtask", "") == subtask && e.value("outcome", "") == "soft_error";
    in_a_row = soft_error ? in_a_row + 1 : 0;
    most = std::max(most, in_a_row);
  }
  return most;
}

}  // namespace vap::study
