// vap-study's ROS mode, run as a binary on a tiny real study of the
// uncluttered protocol: its own roscore, vap-sim-robot, the station's core
// over the ROS link and the simulated operator on a virtual joystick. The
// same checks as the --fast tiny study (tiny_study.hpp: schema, predictions
// equal to vap-plan --eval on the estimated task, sessions vap-stats reads),
// and every recorded trial's scene is the seed the study asked for (the
// simulator's reset reply, noted in the trial).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "study/study.hpp"
#include "tiny_study.hpp"

namespace fs = std::filesystem;
namespace ts = vap::test_support;
using nlohmann::json;
using vap::study::derive_seed;

namespace {

// What each trial of a session says of its scenes, in trial order: the seed
// of its first scene ("scene: scene seed N: ..." noted between its
// trial_start and trial_end; 0 without that note), the runs and seeds of the
// scenes laid out again after a hard fault ("scene laid out again for run R:
// scene seed N: ..."), and how many hard faults another module followed.
struct TrialScenes {
  std::uint64_t first = 0;
  std::vector<std::pair<int, std::uint64_t>> relaid;
  int restarts = 0;
};

std::vector<TrialScenes> trial_scenes(const fs::path& session) {
  std::vector<TrialScenes> trials;
  bool in_trial = false, fault_pending = false;
  std::istringstream lines(ts::read_file(session / "events.jsonl"));
  std::string line;
  const std::string first = "scene: scene seed ", relaid = "scene laid out again for run ";
  while (std::getline(lines, line)) {
    const json e = json::parse(line);
    const std::string kind = e.at("event");
    const std::string text = e.value("text", "");
    if (kind == "trial_start") {
      trials.emplace_back();
      in_trial = true;
    } else if (kind == "trial_end") {
      in_trial = false;
    } else if (in_trial && kind == "note" && text.rfind(first, 0) == 0) {
      trials.back().first = std::stoull(text.substr(first.size()));
    } else if (in_trial && kind == "note" && text.rfind(relaid, 0) == 0) {
      const std::size_t seed_at = text.find(": scene seed ");
      trials.back().relaid.emplace_back(std::stoi(text.substr(relaid.size())), std::stoull(text.substr(seed_at + 13)));
    } else if (in_trial && kind == "module_start" && std::exchange(fault_pending, false)) {
      ++trials.back().restarts;
    }
    if (kind == "module_end") fault_pending = e.at("outcome") == "hard_fault";
  }
  return trials;
}

std::vector<std::uint64_t> trial_scene_seeds(const fs::path& session) {
  std::vector<std::uint64_t> seeds;
  for (const TrialScenes& t : trial_scenes(session)) seeds.push_back(t.first);
  return seeds;
}

// A new empty folder for one test; the study goes to its `study`.
struct StudyDir {
  fs::path path =
      fs::temp_directory_path() /
      ("vap-study-ros-test-" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "-" +
       std::to_string(::getpid()));
  fs::path out = path / "study";
  StudyDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~StudyDir() { fs::remove_all(path); }
};

// vap-study in the ROS mode (no --fast) on the uncluttered protocol with one
// subject and `args`, the command line behind `prefix` (e.g. a timeout).
ts::Outcome run_ros_study(const StudyDir& dir, const std::string& args, const std::string& prefix = "") {
  return ts::run(prefix + VAP_STUDY_EXE + " " + VAP_RESOURCES_DIR +
                     "/studies/bin-picking-uncluttered.yaml --subjects 1 " + args + " --out " + dir.out.string(),
                 dir.path);
}

}  // namespace

TEST(StudyRos, TinyUnclutteredStudyThroughRos) {
  const StudyDir dir;
  const fs::path& tmp = dir.path;
  const fs::path& out = dir.out;
  const ts::Outcome r = run_ros_study(dir, ts::kTinyStudyArgs);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("vap-study: ROS mode: up (master http://127.0.0.1:"), std::string::npos) << r.err;
  ts::expect_tiny_study(out, tmp, "uncluttered", "ros", 1, r.err);

  // The scenes the study asked for (study.cpp's derivation): calibration
  // trial k of mode m of subject 0 on derive_seed(seed, 1, 0, 2k + m), and
  // trial 0 of every validation level on derive_seed(seed, 2, 0).
  const std::uint64_t seed = 5;
  EXPECT_EQ(trial_scene_seeds(out / "calibration" / "s01"),
            (std::vector<std::uint64_t>{derive_seed(seed, 1, 0, 0), derive_seed(seed, 1, 0, 1)}));
  EXPECT_EQ(trial_scene_seeds(out / "validation" / "s01"),
            (std::vector<std::uint64_t>{derive_seed(seed, 2, 0), derive_seed(seed, 2, 0)}));
  EXPECT_NE(ts::read_file(out / "report.md").find("- Mode: ros"), std::string::npos);
}

// restart_scene `new` through the ROS stack: in a world where every grasp
// slips (a profile of this test's), every restart after the robot's failed
// grasp lays the bin out again through sim/reset with the seed the run's
// number gives, and the session notes the simulator's reply naming it.
TEST(StudyRos, EveryRestartLaysTheBinOutAgainThroughSimReset) {
  const StudyDir dir;
  {
    std::ofstream profiles(dir.path / "profiles.yaml");
    profiles << "format: vap-scene-profiles/1\nprofiles:\n  - name: slippery\n    description: every grasp slips\n"
                "    grasp:\n      slip_base_probability: 1.0\n";
    std::ofstream protocol(dir.path / "protocol.yaml");
    protocol << "format: vap-study/1\ntask: " << VAP_RESOURCES_DIR
             << "/tasks/bin-picking-uncluttered-trial3.yaml\nprofile: slippery\nprofiles_file: profiles.yaml\n"
                "restart_scene: new\nsubjects: {count: 1}\ncalibration: {trials_per_mode: 1}\n"
                "validation: {trials_per_level: 1, levels: [5]}\n";
  }
  const ts::Outcome r = ts::run(std::string(VAP_STUDY_EXE) + " " + (dir.path / "protocol.yaml").string() +
                                    " --max-trial-s 14 --out " + dir.out.string(),
                                dir.path);
  ASSERT_EQ(r.code, 0) << r.err;
  int restarts = 0;
  for (const fs::path session : {dir.out / "calibration" / "s01", dir.out / "validation" / "s01"}) {
    for (const TrialScenes& t : trial_scenes(session)) {
      ASSERT_NE(t.first, 0u) << session;
      ASSERT_EQ(static_cast<int>(t.relaid.size()), t.restarts) << session;
      for (std::size_t i = 0; i < t.relaid.size(); ++i) {
        const int run = static_cast<int>(i) + 2;
        EXPECT_EQ(t.relaid[i].first, run) << session;
        EXPECT_EQ(t.relaid[i].second, vap::study::relaid_scene_seed(t.first, run)) << session;
      }
      restarts += t.restarts;
    }
  }
  // The all-autonomous calibration trial and level 5's: a grasp within 14 s each.
  EXPECT_GE(restarts, 2) << r.err;
}

// Ctrl-C in the ROS mode: the running trial is aborted and recorded, the
// report of what ran is written, exit 130, and the roscore vap-study started
// is gone with it (its master no longer answers).
TEST(StudyRos, SigintAbortsTheTrialAndStopsTheStack) {
  const StudyDir dir;
  const fs::path& out = dir.out;
  const ts::Outcome r = run_ros_study(dir, "", "timeout --preserve-status -s INT 35 ");
  ASSERT_EQ(r.code, 130) << r.err;
  const json s = json::parse(ts::read_file(out / "study.json"));
  EXPECT_EQ(s.at("mode"), "ros");
  EXPECT_EQ(s.at("complete"), false);
  EXPECT_NE(ts::read_file(out / "calibration" / "s01" / "events.jsonl").find(R"("outcome":"aborted")"),
            std::string::npos);
  const std::string marker = "(master ";
  const std::size_t at = r.err.find(marker);
  ASSERT_NE(at, std::string::npos) << r.err;
  const std::string uri = r.err.substr(at + marker.size(), r.err.find(')', at) - at - marker.size());
  const ts::Outcome list = ts::run("env ROS_MASTER_URI=" + uri + " timeout 15 /usr/bin/rostopic list", dir.path);
  EXPECT_NE(list.code, 0) << "the master at " << uri << " still answers:\n" << list.out;
}
