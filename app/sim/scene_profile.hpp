// Scene difficulty as data: a profile names the scene generator (uncluttered
// or cluttered), how dense and how alike the objects are, the lighting and
// camera noise, the actuation (command latency, velocity lag) and the grasp
// physics (slip during the lift), and the seeded camera-to-gripper offset
// error of each scene. Profiles are bundled in
// resources/sim/scene-profiles.yaml (format vap-scene-profiles/1); the
// simulator (`_profile:=NAME`), vap-study and the tests read them here.
// docs/simulator.md describes every key and its default.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/sim_world.hpp"
#include "vision/tabletop_renderer.hpp"

namespace vap::sim {

// A profile file that cannot be read or is wrong: what() is
// "FILE:LINE: KEY: what is wrong" (LINE 0 when the file itself is at fault).
class ProfileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What a profile does not set keeps the default of its struct: SimConfig's
// are ideal (sim_world.hpp), vision's are the renderer's and generator's.
struct SceneProfile {
  std::string name;
  SimConfig world;  // generator, actuation, grasp physics, offset error (seed set per scene)
  // The same as world.scene_options and world.object_similarity (the world
  // generates the scenes from those); here for readers of the profile.
  vision::SceneOptions scene;      // clutter density (object counts, spacing)
  vision::RenderOptions render;    // lighting, and render.noise == noise
  vision::NoiseOptions noise;      // camera noise
  double object_similarity = 0.0;  // 0..1: how far object colours are pulled towards one another
  int line = 0;                    // where the profile starts in its file
};

// Reads every profile of a vap-scene-profiles/1 file. Throws ProfileError.
std::vector<SceneProfile> load_scene_profiles(const std::string& path);
// The profile called `name`; ProfileError naming the file and the known names.
SceneProfile find_scene_profile(const std::string& path, const std::string& name);
// The bundled profiles file of a source tree (resources/sim/scene-profiles.yaml).
std::string bundled_profiles_path(const std::string& resources_dir);

}  // namespace vap::sim
