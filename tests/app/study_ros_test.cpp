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
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "study/study.hpp"
#include "tiny_study.hpp"

namespace fs = std::filesystem;
namespace ts = vap::test_support;
using nlohmann::json;
using vap::study::derive_seed;

namespace {

// The scene seed each trial of a session names ("scene: scene seed N: ..."
// noted between its trial_start and trial_end), in trial order; 0 for a
// trial without that note.
std::vector<std::uint64_t> trial_scene_seeds(const fs::path& session) {
  std::vector<std::uint64_t> seeds;
  bool in_trial = false;
  std::istringstream lines(ts::read_file(session / "events.jsonl"));
  std::string line;
  const std::string prefix = "scene: scene seed ";
  while (std::getline(lines, line)) {
    const json e = json::parse(line);
    if (e.at("event") == "trial_start") {
      seeds.push_back(0);
      in_trial = true;
    } else if (e.at("event") == "trial_end") {
      in_trial = false;
    } else if (in_trial && e.at("event") == "note" && e.at("text").get<std::string>().rfind(prefix, 0) == 0) {
      seeds.back() = std::stoull(e.at("text").get<std::string>().substr(prefix.size()));
    }
  }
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
