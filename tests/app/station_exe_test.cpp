// vap-station as a child process (issue 6, deliverable 7): --help, argument
// and task-file errors with their documented exit codes, --screenshot-after
// on a private roscore (offscreen), before any camera frame.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "ros_harness.hpp"

using vap::test_support::PrivateRosMaster;
using vap::test_support::run_command;

namespace {
const std::string kStation = std::string("env QT_QPA_PLATFORM=offscreen ") + VAP_STATION_EXE;

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = "/tmp/vap-ros-test-logs/" + name;
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return path;
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return path;
}
}  // namespace

TEST(StationExe, HelpExitsZeroAndNamesEveryOption) {
  std::string out;
  EXPECT_EQ(run_command(kStation + " --help", &out), 0) << out;
  for (const char* option : {"Usage: vap-station", "--task", "--config", "--mapping", "--behavior", "--level", "--plan",
                             "--trials", "--reset-service", "--session", "--subject", "--condition", "--record-topics",
                             "--bag-split-mb", "--duration", "--screenshot-after", "Exit codes"}) {
    EXPECT_NE(out.find(option), std::string::npos) << option << "\n" << out;
  }
}

TEST(StationExe, BadArgumentsExitTwo) {
  for (const std::string args : {"--bogus",
                                 "--task",
                                 "--level",
                                 "--level -1",
                                 "--level 6",
                                 "--level 1.5",
                                 "--plan warp",
                                 "--plan vap+:9",
                                 "--screenshot-after 2",
                                 "--screenshot-after x y.png",
                                 "--trials 0",
                                 "--behavior",
                                 "--behavior xy",
                                 "--behavior nosuch=height",
                                 "--behavior xy=fly",
                                 "--session /tmp/x",
                                 "--subject s01",
                                 "--record-topics /a",
                                 "--session /tmp/x --subject s --record-topics ,",
                                 "--bag-split-mb 0",
                                 "extra"}) {
    std::string out;
    EXPECT_EQ(run_command(kStation + " " + args, &out), 2) << args << ": " << out;
    EXPECT_NE(out.find("vap-station: error:"), std::string::npos) << args << ": " << out;
  }
}

TEST(StationExe, InvalidTaskFileExitsTwoNamingFileAndLine) {
  const std::string path =
      write_file("bad-task.yaml",
                 "format: vap-task/1\nname: x\nsubtasks:\n  - id: a\n    manual: {p: 1.5, cost: 1}\n"
                 "graph:\n  start: S\n  goal: G\n  nodes:\n    - {id: S, next: [{to: n}]}\n"
                 "    - {id: n, subtask: a, next: [{to: G}]}\n    - {id: G}\n");
  std::string out;
  EXPECT_EQ(run_command(kStation + " --task " + path, &out), 2) << out;
  EXPECT_NE(out.find(path + ":5:"), std::string::npos) << out;
  EXPECT_EQ(run_command(kStation + " --task /nonexistent/task.yaml", &out), 2) << out;
  EXPECT_NE(out.find("/nonexistent/task.yaml"), std::string::npos) << out;
}

TEST(StationExe, ScreenshotAfterSavesTheWindowAndExits) {
  PrivateRosMaster master;
  const std::string shot = "/tmp/vap-ros-test-logs/station-exe-shot.png";
  std::remove(shot.c_str());
  std::string out;
  EXPECT_EQ(run_command(kStation + " --screenshot-after 2 " + shot, &out, 60), 0) << out;
  EXPECT_NE(out.find("vap-station: screenshot saved to " + shot), std::string::npos) << out;
  std::FILE* f = std::fopen(shot.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  unsigned char magic[8] = {};
  EXPECT_EQ(std::fread(magic, 1, 8, f), 8u);
  std::fclose(f);
  EXPECT_EQ(magic[1], 'P');
  EXPECT_EQ(magic[2], 'N');
  EXPECT_EQ(magic[3], 'G');
  // An unwritable target: reported, exit 1.
  EXPECT_EQ(run_command(kStation + " --screenshot-after 1 /nonexistent/dir/shot.png", &out, 60), 1) << out;
  EXPECT_NE(out.find("NOT saved to /nonexistent/dir/shot.png"), std::string::npos) << out;
}
