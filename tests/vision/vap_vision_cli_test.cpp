#include "vision/vap_vision_cli.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "vision/tabletop_renderer.hpp"

namespace vap::vision {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code = -1;
  std::string out;
  std::string err;
};

CliRun run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  CliRun r;
  r.code = run_vap_vision(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) {
    if (c == '\'') {
      q += "'\\''";
    } else {
      q += c;
    }
  }
  return q + "'";
}

// Exit code of a shell command.
int shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Valid JSON per Debian's python3 (not the pyenv one on PATH).
bool valid_json(const std::string& text, const fs::path& dir) {
  const fs::path file = dir / "check.json";
  std::ofstream(file, std::ios::binary) << text;
  return shell("/usr/bin/python3 -c 'import json,sys; json.load(sys.stdin)' < " + quote(file.string())) == 0;
}

std::vector<cv::Point2d> json_centroids(const std::string& json) {
  std::vector<cv::Point2d> c;
  const std::regex re(R"re("centroid": \[([-0-9.eE+]+), ([-0-9.eE+]+)\])re");
  for (auto it = std::sregex_iterator(json.begin(), json.end(), re); it != std::sregex_iterator(); ++it) {
    c.emplace_back(std::stod((*it)[1].str()), std::stod((*it)[2].str()));
  }
  return c;
}

std::optional<double> json_plane(const std::string& json) {
  std::smatch m;
  if (!std::regex_search(json, m, std::regex(R"re("plane_m": ([-0-9.eE+]+))re"))) return std::nullopt;
  return std::stod(m[1].str());
}

struct VapVisionCli : ::testing::Test {
  fs::path dir;
  TabletopFrame frame;  // noise-free
  TabletopFrame noisy;  // default noise
  std::string color, depth, noisy_color, noisy_depth;

  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir = fs::temp_directory_path() / ("vap_vision_cli_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
    const TabletopScene scene = make_uncluttered_scene(11);
    RenderOptions clean;
    clean.noise = NoiseOptions::none();
    frame = TabletopRenderer(clean).render(scene);
    noisy = TabletopRenderer().render(scene, 3);
    color = (dir / "color.png").string();
    depth = (dir / "depth.png").string();
    noisy_color = (dir / "noisy_color.png").string();
    noisy_depth = (dir / "noisy_depth.png").string();
    ASSERT_TRUE(cv::imwrite(color, frame.color));
    ASSERT_TRUE(cv::imwrite(depth, frame.depth));
    ASSERT_TRUE(cv::imwrite(noisy_color, noisy.color));
    ASSERT_TRUE(cv::imwrite(noisy_depth, noisy.depth));
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }

  void expect_matches_truth(const std::vector<cv::Point2d>& found, const TabletopFrame& f) {
    ASSERT_EQ(found.size(), f.objects.size());
    for (const ObjectTruth& t : f.objects) {
      double best = 1e9;
      for (const cv::Point2d& c : found)
        best = std::min(best, std::hypot(c.x - t.centroid_px.x, c.y - t.centroid_px.y));
      EXPECT_LE(best, 3.0) << "object " << t.id << " at " << t.centroid_px;
    }
  }

  void expect_invalid(const std::vector<std::string>& args, const std::string& needle) {
    const CliRun r = run(args);
    EXPECT_EQ(r.code, kVisionExitInvalid) << r.err;
    EXPECT_NE(r.err.find("vap-vision: error: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << "wanted '" << needle << "' in: " << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
};

TEST_F(VapVisionCli, HelpDocumentsOptionsFieldsConventionAndExitCodes) {
  const CliRun r = run({"--help"});
  EXPECT_EQ(r.code, kVisionExitOk);
  for (const char* s : {"--depth", "--json", "--annotate", "--help", "centroid", "bbox", "grasp_angle_deg", "center_m",
                        "left_m", "right_m", "plane_m", "timings", "counter-clockwise", "Exit codes", "vap-vision/1"}) {
    EXPECT_NE(r.out.find(s), std::string::npos) << s;
  }
  EXPECT_EQ(run({"-h"}).code, kVisionExitOk);
}

TEST_F(VapVisionCli, JsonListsTheObjectsAndThePlaneNoiseFree) {
  const CliRun r = run({color, "--depth", depth, "--json"});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir)) << r.out;
  EXPECT_NE(r.out.find("\"format\": \"vap-vision/1\""), std::string::npos);
  EXPECT_NE(r.out.find("\"width\": 640, \"height\": 480"), std::string::npos);
  expect_matches_truth(json_centroids(r.out), frame);
  const auto plane = json_plane(r.out);
  ASSERT_TRUE(plane);
  EXPECT_NEAR(*plane, frame.table_distance_m, 0.02);
}

TEST_F(VapVisionCli, JsonListsTheObjectsAndThePlaneWithDefaultNoise) {
  const CliRun r = run({noisy_color, "--json", "--depth", noisy_depth});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir)) << r.out;
  expect_matches_truth(json_centroids(r.out), noisy);
  const auto plane = json_plane(r.out);
  ASSERT_TRUE(plane);
  EXPECT_NEAR(*plane, noisy.table_distance_m, 0.02);
}

TEST_F(VapVisionCli, JsonWithoutDepthHasNullDistances) {
  const CliRun r = run({color, "--json"});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir)) << r.out;
  EXPECT_NE(r.out.find("\"depth\": null"), std::string::npos);
  EXPECT_NE(r.out.find("\"plane_m\": null"), std::string::npos);
  EXPECT_NE(r.out.find("\"center_m\": null"), std::string::npos);
  EXPECT_EQ(json_centroids(r.out).size(), frame.objects.size());
}

TEST_F(VapVisionCli, JsonEscapesThePaths) {
  const std::string odd = (dir / "we\"ird \\ name\t.png").string();
  ASSERT_TRUE(cv::imwrite(odd, frame.color));
  const CliRun r = run({odd, "--json"});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir)) << r.out;
  EXPECT_NE(r.out.find("we\\\"ird \\\\ name\\t.png"), std::string::npos) << r.out;
}

TEST_F(VapVisionCli, TextListsTheObjectsAndDistances) {
  const CliRun r = run({color, "--depth", depth});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_NE(r.out.find("objects: " + std::to_string(frame.objects.size()) + "\n"), std::string::npos) << r.out;
  std::vector<cv::Point2d> found;
  const std::regex row(R"re(\n +\d+ +\[([-0-9.]+), ([-0-9.]+)\])re");
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), row); it != std::sregex_iterator(); ++it) {
    found.emplace_back(std::stod((*it)[1].str()), std::stod((*it)[2].str()));
  }
  expect_matches_truth(found, frame);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex(R"re(plane_m ([0-9.]+) m)re"))) << r.out;
  EXPECT_NEAR(std::stod(m[1].str()), frame.table_distance_m, 0.02);
  EXPECT_NE(r.out.find("timings_ms: color "), std::string::npos);
  EXPECT_NE(r.out.find("center_m "), std::string::npos);
}

TEST_F(VapVisionCli, TextWithoutDepthSaysNone) {
  const CliRun r = run({color});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_NE(r.out.find("depth: none"), std::string::npos);
  EXPECT_NE(r.out.find("plane_m none"), std::string::npos);
}

TEST_F(VapVisionCli, AnnotateWritesAReadablePngOfTheSameSize) {
  const std::string png = (dir / "annotated.png").string();
  const CliRun r = run({color, "--depth", depth, "--annotate", png});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  const cv::Mat img = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.size(), frame.color.size());
  EXPECT_GT(cv::norm(img, frame.color, cv::NORM_L1), 0.0);  // something was drawn
}

TEST_F(VapVisionCli, JpegColourInputWorks) {
  const std::string jpg = (dir / "color.jpg").string();
  ASSERT_TRUE(cv::imwrite(jpg, frame.color, {cv::IMWRITE_JPEG_QUALITY, 95}));
  const CliRun r = run({jpg, "--depth", depth, "--json"});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir));
  EXPECT_NE(r.out.find("\"width\": 640, \"height\": 480"), std::string::npos);
  // JPEG artefacts can cost the segmentation an object (seen on this scene:
  // 3 of 4), so only ask that what is found is real.
  const std::vector<cv::Point2d> found = json_centroids(r.out);
  EXPECT_GE(found.size(), 1u);
  for (const cv::Point2d& c : found) {
    double best = 1e9;
    for (const ObjectTruth& t : frame.objects)
      best = std::min(best, std::hypot(c.x - t.centroid_px.x, c.y - t.centroid_px.y));
    EXPECT_LE(best, 3.0) << c;
  }
}

TEST_F(VapVisionCli, PgmDepthWorks) {
  const std::string pgm = (dir / "depth.pgm").string();
  ASSERT_TRUE(cv::imwrite(pgm, frame.depth));
  const CliRun r = run({color, "--depth", pgm, "--json"});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  const auto plane = json_plane(r.out);
  ASSERT_TRUE(plane);
  EXPECT_NEAR(*plane, frame.table_distance_m, 0.02);
}

TEST_F(VapVisionCli, OneByOneImageGivesNoObjects) {
  const std::string tiny = (dir / "tiny.png").string();
  const std::string tiny_depth = (dir / "tiny_depth.png").string();
  ASSERT_TRUE(cv::imwrite(tiny, cv::Mat(1, 1, CV_8UC3, cv::Scalar(10, 20, 30))));
  ASSERT_TRUE(cv::imwrite(tiny_depth, cv::Mat(1, 1, CV_16UC1, cv::Scalar(500))));
  const CliRun r = run({tiny, "--depth", tiny_depth, "--json", "--annotate", (dir / "tiny_out.png").string()});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir));
  EXPECT_NE(r.out.find("\"objects\": []"), std::string::npos) << r.out;
  const CliRun t = run({tiny});
  EXPECT_EQ(t.code, kVisionExitOk) << t.err;
  EXPECT_NE(t.out.find("objects: 0"), std::string::npos);
}

TEST_F(VapVisionCli, AllHoleDepthGivesNullDistances) {
  const std::string holes = (dir / "holes.png").string();
  ASSERT_TRUE(cv::imwrite(holes, cv::Mat(480, 640, CV_16UC1, cv::Scalar(0))));
  const CliRun r = run({color, "--depth", holes, "--json"});
  ASSERT_EQ(r.code, kVisionExitOk) << r.err;
  EXPECT_TRUE(valid_json(r.out, dir)) << r.out;
  EXPECT_NE(r.out.find("\"center_m\": null, \"left_m\": null, \"right_m\": null, \"plane_m\": null"), std::string::npos)
      << r.out;
}

TEST_F(VapVisionCli, ArgumentErrorsExitTwo) {
  expect_invalid({}, "no colour image given");
  expect_invalid({color, "--frobnicate"}, "unknown option '--frobnicate'");
  expect_invalid({color, "--depth"}, "--depth needs a value");
  expect_invalid({color, "--annotate"}, "--annotate needs a value");
  expect_invalid({color, color}, "one colour image only");
}

TEST_F(VapVisionCli, InputErrorsExitTwoNamingTheFile) {
  const std::string missing = (dir / "missing.png").string();
  expect_invalid({missing}, missing);
  expect_invalid({color, "--depth", missing}, missing);
  const std::string junk = (dir / "junk.png").string();
  std::ofstream(junk) << "not an image";
  expect_invalid({junk}, junk);
  expect_invalid({dir.string()}, "directory");
  // 8-bit and multi-channel depth images are not depth.
  const std::string depth8 = (dir / "depth8.png").string();
  ASSERT_TRUE(cv::imwrite(depth8, cv::Mat(480, 640, CV_8UC1, cv::Scalar(100))));
  expect_invalid({color, "--depth", depth8}, depth8);
  expect_invalid({color, "--depth", depth8}, "CV_8UC1");
  expect_invalid({color, "--depth", color}, "CV_8UC3");
  // Colour and depth of different sizes.
  const std::string small_depth = (dir / "small_depth.png").string();
  ASSERT_TRUE(cv::imwrite(small_depth, cv::Mat(240, 320, CV_16UC1, cv::Scalar(500))));
  expect_invalid({color, "--depth", small_depth}, "640x480 but depth image '" + small_depth + "' is 320x240");
  // Unwritable annotation path.
  const std::string unwritable = (dir / "no_such_dir" / "out.png").string();
  expect_invalid({color, "--annotate", unwritable}, unwritable);
}

#ifdef VAP_VISION_EXE
TEST_F(VapVisionCli, ExecutableRunsAndExitsWithTheDocumentedCodes) {
  const std::string exe = quote(VAP_VISION_EXE);
  const fs::path out = dir / "out.txt", err = dir / "err.txt";
  const std::string redirect = " > " + quote(out.string()) + " 2> " + quote(err.string());

  EXPECT_EQ(shell(exe + " --help" + redirect), 0);
  EXPECT_NE(read_all(out).find("Usage: vap-vision"), std::string::npos);

  EXPECT_EQ(shell(exe + " " + quote(color) + " --depth " + quote(depth) + " --json" + redirect), 0) << read_all(err);
  const std::string json = read_all(out);
  EXPECT_TRUE(valid_json(json, dir)) << json;
  expect_matches_truth(json_centroids(json), frame);

  const std::string annotated = (dir / "exe_annotated.png").string();
  EXPECT_EQ(shell(exe + " " + quote(color) + " --annotate " + quote(annotated) + redirect), 0) << read_all(err);
  EXPECT_EQ(cv::imread(annotated).size(), frame.color.size());

  EXPECT_EQ(shell(exe + " " + quote((dir / "missing.png").string()) + redirect), 2);
  EXPECT_NE(read_all(err).find("vap-vision: error: "), std::string::npos);
  EXPECT_EQ(shell(exe + " " + quote(color) + " --bogus" + redirect), 2);
  EXPECT_NE(read_all(err).find("unknown option '--bogus'"), std::string::npos);
}
#endif

}  // namespace
}  // namespace vap::vision
