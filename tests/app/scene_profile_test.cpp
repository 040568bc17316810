// Scene profiles (app/sim/scene_profile.hpp): the bundled file, the errors
// naming file, line and key, and a seeded mutation test of the loader.
#include "sim/scene_profile.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace vap::sim {
namespace {

const std::string kBundled = bundled_profiles_path(VAP_RESOURCES_DIR);

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::string join(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

// A file in the test's temporary folder.
std::string write_temp(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "scene-profile-" + name + ".yaml";
  std::ofstream(path) << text;
  return path;
}

TEST(SceneProfile, BundledFileHasTheThesisRegimesWithRealisticValues) {
  const std::vector<SceneProfile> all = load_scene_profiles(kBundled);
  ASSERT_GE(all.size(), 2u);
  const SceneProfile u = find_scene_profile(kBundled, "uncluttered");
  const SceneProfile c = find_scene_profile(kBundled, "cluttered");
  EXPECT_FALSE(u.world.cluttered);
  EXPECT_TRUE(c.world.cluttered);
  for (const SceneProfile& p : {u, c}) {
    // The realistic values live in the profiles, not in SimConfig's defaults.
    EXPECT_GT(p.world.command_latency_s, 0.0) << p.name;
    EXPECT_GT(p.world.velocity_lag_s, 0.0) << p.name;
    EXPECT_GT(p.world.slip.centre_50_m, 0.0) << p.name;
    EXPECT_GT(p.world.slip.angle_50_rad, 0.0) << p.name;
    EXPECT_GT(p.world.slip.height_50_m, 0.0) << p.name;
    EXPECT_GT(p.world.camera_xy_error_sd_m, 0.0) << p.name;
    EXPECT_TRUE(p.world.noise) << p.name;
    EXPECT_GT(p.noise.color_sigma, 0.0) << p.name;
    // The world generates what the profile says.
    EXPECT_EQ(p.world.scene_options.clutter_max_objects, p.scene.clutter_max_objects) << p.name;
    EXPECT_EQ(p.world.scene_options.clutter_max_levels, p.scene.clutter_max_levels) << p.name;
    EXPECT_EQ(p.world.scene_options.clutter_new_heap_probability, p.scene.clutter_new_heap_probability) << p.name;
    EXPECT_EQ(p.world.object_similarity, p.object_similarity) << p.name;
    EXPECT_EQ(p.render.noise.depth_hole_count, p.noise.depth_hole_count) << p.name;
    EXPECT_NO_THROW(SimWorld{p.world}) << p.name;
  }
  // Clutter is harder: look-alike objects.
  EXPECT_GT(c.object_similarity, u.object_similarity);
  // Piles of two, no towers (thesis §6.1).
  EXPECT_EQ(c.scene.clutter_max_levels, 2);
  // Heaps spread out so that module success rates fall in the thesis's
  // cluttered range (tables 6.1-6.2; docs/simulator.md "Heaps").
  EXPECT_EQ(c.scene.clutter_new_heap_probability, 0.5);
  EXPECT_EQ(u.scene.clutter_new_heap_probability, vision::SceneOptions{}.clutter_new_heap_probability);
  // Units: the file says degrees, the config holds radians (10° tolerance).
  EXPECT_NEAR(u.world.angle_tolerance_rad, 10.0 * 3.14159265358979323846 / 180.0, 1e-12);
}

TEST(SceneProfile, AbsentKeysKeepTheIdealDefaults) {
  const std::vector<SceneProfile> p =
      load_scene_profiles(write_temp("minimal", "format: vap-scene-profiles/1\nprofiles:\n  - name: bare\n"));
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].name, "bare");
  EXPECT_EQ(p[0].world.command_latency_s, 0.0);
  EXPECT_EQ(p[0].world.slip.base_probability, 0.0);
  EXPECT_EQ(p[0].world.camera_xy_error_sd_m, 0.0);
  EXPECT_EQ(p[0].line, 3);
}

TEST(SceneProfile, ErrorsNameFileLineAndKey) {
  const std::string head = "format: vap-scene-profiles/1\nprofiles:\n  - name: a\n";
  struct Case {
    const char* name;
    std::string text;
    const char* expected;  // regex on the message after the path
  };
  const std::vector<Case> cases{
      {"format", "format: other/1\nprofiles: []\n", "^:1: format: must be vap-scene-profiles/1"},
      {"unknown", head + "    grasp:\n      slip_windw_m: 0.02\n", "^:5: profiles.a.grasp.slip_windw_m: unknown key"},
      {"type", head + "    actuation:\n      command_latency_s: soon\n",
       "^:5: profiles.a.actuation.command_latency_s: must be a number"},
      {"range", head + "    grasp:\n      slip_window_m: 0.5\n",
       "^:5: profiles.a.grasp.slip_window_m: must be in \\[0.001, 0.2\\], got 0.5"},
      {"bool", head + "    scene:\n      cluttered: maybe\n", "^:5: profiles.a.scene.cluttered: must be true or false"},
      {"integer", head + "    noise:\n      depth_hole_count: 2.5\n",
       "^:5: profiles.a.noise.depth_hole_count: must be an integer"},
      {"section", head + "    grasp: 3\n", "^:4: profiles.a.grasp: must be a map"},
      {"levels", head + "    scene:\n      clutter_max_levels: 0\n",
       "^:5: profiles.a.scene.clutter_max_levels: must be in \\[1, 8\\], got 0"},
      {"heaps", head + "    scene:\n      clutter_new_heap_probability: -0.1\n",
       "^:5: profiles.a.scene.clutter_new_heap_probability: must be in \\[0, 1\\], got -0.1"},
      {"across keys", head + "    scene:\n      min_objects: 9\n      max_objects: 2\n",
       "^:3: profiles.a: SimConfig.scene_options"},
      {"duplicate", head + "  - name: a\n", "^:4: profiles.a: the name is used twice"},
      {"no name", "format: vap-scene-profiles/1\nprofiles:\n  - scene: {}\n",
       "^:3: profiles\\[0\\].name: needs a name"},
      {"syntax", head + "    grasp: [\n", "^:[0-9]+: \\(syntax\\): "},
  };
  for (const Case& c : cases) {
    const std::string path = write_temp(c.name, c.text);
    std::string what = "loaded";
    try {
      load_scene_profiles(path);
    } catch (const ProfileError& e) {
      what = e.what();
    }
    ASSERT_EQ(what.rfind(path, 0), 0u) << c.name << ": " << what;
    EXPECT_TRUE(std::regex_search(what.substr(path.size()), std::regex(c.expected))) << c.name << ": " << what;
  }
}

TEST(SceneProfile, MissingFileAndUnknownNameSayWhat) {
  try {
    load_scene_profiles("/nonexistent/profiles.yaml");
    FAIL() << "no throw";
  } catch (const ProfileError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/profiles.yaml:0: (file): cannot be read");
  }
  try {
    find_scene_profile(kBundled, "foggy");
    FAIL() << "no throw";
  } catch (const ProfileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("foggy: no such profile"), std::string::npos) << what;
    EXPECT_NE(what.find("uncluttered"), std::string::npos) << what;
    EXPECT_NE(what.find("cluttered"), std::string::npos) << what;
  }
}

// Seeded mutations of the bundled file. A value made wrong (not a number,
// out of every range) must be reported at its own line and key; a key
// misspelt at its line; any deleted line either still loads or fails with a
// ProfileError that names the file and a line in it.
TEST(SceneProfile, MutationsOfTheBundledFileAreCaughtWhereTheyAre) {
  const std::vector<std::string> lines = split_lines(read_text(kBundled));
  ASSERT_FALSE(lines.empty());
  const std::regex value_line(R"(^(\s+)([a-z_0-9]+): (\S.*)$)");
  std::mt19937 rng(20261216u);
  int value_mutations = 0, key_mutations = 0, deletions = 0;
  for (int round = 0; round < 150; ++round) {
    const std::size_t i = rng() % lines.size();
    std::smatch m;
    const bool is_value = std::regex_match(lines[i], m, value_line) && m[2] != "name" && m[2] != "description";
    std::vector<std::string> mutated = lines;
    const std::string line_no = ":" + std::to_string(i + 1) + ": ";
    const std::string path = write_temp("mutant", "");
    const int kind = static_cast<int>(rng() % 3);
    if (is_value && kind < 2) {
      const std::string key = m[2];
      if (kind == 0) {
        mutated[i] = std::string(m[1]) + key + (rng() % 2 ? ": oops" : ": -500");
        ++value_mutations;
      } else {
        mutated[i] = std::string(m[1]) + key + "x: " + std::string(m[3]);
        ++key_mutations;
      }
      std::ofstream(path) << join(mutated);
      try {
        load_scene_profiles(path);
        ADD_FAILURE() << "loaded with line " << i + 1 << " = '" << mutated[i] << "'";
      } catch (const ProfileError& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.rfind(path + line_no, 0), 0u) << mutated[i] << " -> " << what;
        EXPECT_NE(what.find("." + key + (kind == 0 ? ":" : "x:")), std::string::npos) << mutated[i] << " -> " << what;
      }
    } else {
      mutated.erase(mutated.begin() + static_cast<std::ptrdiff_t>(i));
      ++deletions;
      std::ofstream(path) << join(mutated);
      try {
        load_scene_profiles(path);
      } catch (const ProfileError& e) {
        const std::string what = e.what();
        EXPECT_EQ(what.rfind(path + ":", 0), 0u) << what;
        const int line = std::atoi(what.c_str() + path.size() + 1);
        EXPECT_GE(line, 0) << what;
        EXPECT_LE(line, static_cast<int>(mutated.size()) + 1) << what;
      }
    }
  }
  // The seed reaches every kind of mutation.
  EXPECT_GT(value_mutations, 10);
  EXPECT_GT(key_mutations, 10);
  EXPECT_GT(deletions, 10);
}

}  // namespace
}  // namespace vap::sim
