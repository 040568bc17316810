#include "sim/scene_profile.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace vap::sim {
namespace {

constexpr const char* kFormat = "vap-scene-profiles/1";
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Reads one file's nodes with errors "FILE:LINE: KEY: what" (yaml-cpp marks
// are 0-based lines).
class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& what) const {
    throw ProfileError(path_ + ":" + std::to_string(line) + ": " + key + ": " + what);
  }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& what) const {
    fail(node.Mark().line + 1, key, what);
  }

  // A map whose keys are all in `known`; absent = an empty map.
  YAML::Node map(const YAML::Node& parent, const std::string& key, const std::string& path,
                 const std::set<std::string>& known) const {
    const YAML::Node n = parent[key];
    if (!n) return YAML::Node(YAML::NodeType::Map);
    if (!n.IsMap()) fail(n, path, "must be a map");
    check_keys(n, path, known);
    return n;
  }

  void check_keys(const YAML::Node& map, const std::string& path, const std::set<std::string>& known) const {
    for (const auto& kv : map) {
      const std::string k = kv.first.Scalar();
      if (known.count(k) == 0) {
        std::string list;
        for (const std::string& s : known) list += (list.empty() ? "" : ", ") + s;
        fail(kv.first, path + "." + k, "unknown key (known: " + list + ")");
      }
    }
  }

  // A number in [lo, hi] times `scale` (unit conversion) into *out, if present.
  void number(const YAML::Node& map, const std::string& path, const char* key, double lo, double hi, double* out,
              double scale = 1.0) const {
    const YAML::Node n = map[key];
    if (!n) return;
    const std::string name = path + "." + key;
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v)) fail(n, name, "must be a number");
    if (v < lo || v > hi) {
      std::ostringstream m;
      m << "must be in [" << lo << ", " << hi << "], got " << v;
      fail(n, name, m.str());
    }
    *out = v * scale;
  }

  void integer(const YAML::Node& map, const std::string& path, const char* key, int lo, int hi, int* out) const {
    const YAML::Node n = map[key];
    if (!n) return;
    const std::string name = path + "." + key;
    int v = 0;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v)) fail(n, name, "must be an integer");
    if (v < lo || v > hi)
      fail(n, name, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
    *out = v;
  }

  void boolean(const YAML::Node& map, const std::string& path, const char* key, bool* out) const {
    const YAML::Node n = map[key];
    if (!n) return;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, *out)) fail(n, path + "." + key, "must be true or false");
  }

  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

void read_scene(const Reader& r, const YAML::Node& profile, const std::string& p, SceneProfile* out) {
  const YAML::Node n = r.map(profile, "scene", p + ".scene",
                             {"cluttered", "min_objects", "max_objects", "clutter_min_objects", "clutter_max_objects",
                              "clutter_min_distractors", "clutter_max_distractors", "clutter_max_levels",
                              "clutter_new_heap_probability", "margin_m", "margin_px", "object_similarity"});
  const std::string s = p + ".scene";
  vision::SceneOptions& o = out->scene;
  r.boolean(n, s, "cluttered", &out->world.cluttered);
  r.integer(n, s, "min_objects", 1, 30, &o.min_objects);
  r.integer(n, s, "max_objects", 1, 30, &o.max_objects);
  r.integer(n, s, "clutter_min_objects", 1, 30, &o.clutter_min_objects);
  r.integer(n, s, "clutter_max_objects", 1, 30, &o.clutter_max_objects);
  r.integer(n, s, "clutter_min_distractors", 0, 10, &o.clutter_min_distractors);
  r.integer(n, s, "clutter_max_distractors", 0, 10, &o.clutter_max_distractors);
  r.integer(n, s, "clutter_max_levels", 1, 8, &o.clutter_max_levels);
  r.number(n, s, "clutter_new_heap_probability", 0.0, 1.0, &o.clutter_new_heap_probability);
  r.number(n, s, "margin_m", 0.0, 0.2, &o.margin_m);
  r.number(n, s, "margin_px", 0.0, 100.0, &o.margin_px);
  r.number(n, s, "object_similarity", 0.0, 1.0, &out->object_similarity);
}

void read_camera(const Reader& r, const YAML::Node& profile, const std::string& p, SceneProfile* out) {
  const std::string l = p + ".lighting";
  const YAML::Node light = r.map(profile, "lighting", l, {"shadows", "light_falloff", "light_x_m", "light_y_m"});
  vision::RenderOptions& ro = out->render;
  r.boolean(light, l, "shadows", &ro.shadows);
  r.number(light, l, "light_falloff", 0.0, 1.0, &ro.light_falloff);
  r.number(light, l, "light_x_m", -2.0, 2.0, &ro.light_xy_m.x);
  r.number(light, l, "light_y_m", -2.0, 2.0, &ro.light_xy_m.y);

  const std::string q = p + ".noise";
  const YAML::Node noise = r.map(
      profile, "noise", q, {"color_sigma", "depth_sigma_mm_at_1m", "depth_hole_count", "depth_hole_max_radius_px"});
  vision::NoiseOptions& no = out->noise;
  r.number(noise, q, "color_sigma", 0.0, 50.0, &no.color_sigma);
  r.number(noise, q, "depth_sigma_mm_at_1m", 0.0, 50.0, &no.depth_sigma_mm_at_1m);
  r.integer(noise, q, "depth_hole_count", 0, 500, &no.depth_hole_count);
  r.integer(noise, q, "depth_hole_max_radius_px", 0, 50, &no.depth_hole_max_radius_px);

  const std::string m = p + ".camera_mount";
  const YAML::Node mount = r.map(profile, "camera_mount", m, {"offset_m", "xy_error_sd_m", "roll_error_sd_deg"});
  SimConfig& w = out->world;
  r.number(mount, m, "offset_m", 0.15, 1.0, &w.camera_offset_m);
  r.number(mount, m, "xy_error_sd_m", 0.0, 0.05, &w.camera_xy_error_sd_m);
  r.number(mount, m, "roll_error_sd_deg", 0.0, 10.0, &w.camera_roll_error_sd_rad, kDeg);
}

void read_robot(const Reader& r, const YAML::Node& profile, const std::string& p, SceneProfile* out) {
  SimConfig& w = out->world;
  const std::string a = p + ".actuation";
  const YAML::Node act = r.map(profile, "actuation", a, {"command_latency_s", "velocity_lag_s"});
  r.number(act, a, "command_latency_s", 0.0, 2.0, &w.command_latency_s);
  r.number(act, a, "velocity_lag_s", 0.0, 5.0, &w.velocity_lag_s);

  const std::string g = p + ".grasp";
  const YAML::Node grasp =
      r.map(profile, "grasp", g,
            {"centre_tolerance_m", "angle_tolerance_deg", "height_tolerance_m", "slip_base_probability",
             "slip_centre_50_m", "slip_angle_50_deg", "slip_height_50_m", "slip_window_m"});
  r.number(grasp, g, "centre_tolerance_m", 1e-4, 0.1, &w.centre_tolerance_m);
  r.number(grasp, g, "angle_tolerance_deg", 0.1, 90.0, &w.angle_tolerance_rad, kDeg);
  r.number(grasp, g, "height_tolerance_m", 1e-4, 0.1, &w.height_tolerance_m);
  r.number(grasp, g, "slip_base_probability", 0.0, 1.0, &w.slip.base_probability);
  r.number(grasp, g, "slip_centre_50_m", 0.0, 0.1, &w.slip.centre_50_m);
  r.number(grasp, g, "slip_angle_50_deg", 0.0, 90.0, &w.slip.angle_50_rad, kDeg);
  r.number(grasp, g, "slip_height_50_m", 0.0, 0.1, &w.slip.height_50_m);
  r.number(grasp, g, "slip_window_m", 1e-3, 0.2, &w.slip.window_m);
}

SceneProfile read_profile(const Reader& r, const YAML::Node& n, std::size_t index) {
  const std::string at = "profiles[" + std::to_string(index) + "]";
  if (!n.IsMap()) r.fail(n, at, "must be a map");
  r.check_keys(n, at, {"name", "description", "scene", "lighting", "noise", "camera_mount", "actuation", "grasp"});
  const YAML::Node name = n["name"];
  if (!name || !name.IsScalar() || name.Scalar().empty()) r.fail(name ? name : n, at + ".name", "needs a name");
  SceneProfile out;
  out.name = name.Scalar();
  out.line = n.Mark().line + 1;
  const std::string p = "profiles." + out.name;
  read_scene(r, n, p, &out);
  read_camera(r, n, p, &out);
  read_robot(r, n, p, &out);
  out.render.noise = out.noise;
  out.world.noise =
      out.noise.color_sigma > 0.0 || out.noise.depth_sigma_mm_at_1m > 0.0 || out.noise.depth_hole_count > 0;
  out.world.scene_options = out.scene;
  out.world.object_similarity = out.object_similarity;
  try {  // the checks across keys (e.g. min <= max)
    out.world.validate();
    out.render.validate();
  } catch (const std::invalid_argument& e) {
    r.fail(n, p, e.what());
  }
  return out;
}

}  // namespace

std::vector<SceneProfile> load_scene_profiles(const std::string& path) {
  const Reader r(path);
  std::ifstream in(path);
  if (!in) r.fail(0, "(file)", "cannot be read");
  YAML::Node root;
  try {
    root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    r.fail(e.mark.line + 1, "(syntax)", e.msg);
  }
  if (!root.IsMap()) r.fail(root, "(file)", std::string("must be a map with format: ") + kFormat);
  r.check_keys(root, "(file)", {"format", "profiles"});
  const YAML::Node format = root["format"];
  if (!format || !format.IsScalar() || format.Scalar() != kFormat)
    r.fail(format ? format : root, "format", std::string("must be ") + kFormat);
  const YAML::Node list = root["profiles"];
  if (!list || !list.IsSequence() || list.size() == 0)
    r.fail(list ? list : root, "profiles", "needs a list of profiles");
  std::vector<SceneProfile> out;
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    SceneProfile p = read_profile(r, list[i], i);
    if (!names.insert(p.name).second) r.fail(list[i]["name"], "profiles." + p.name, "the name is used twice");
    out.push_back(std::move(p));
  }
  return out;
}

SceneProfile find_scene_profile(const std::string& path, const std::string& name) {
  std::string known;
  for (SceneProfile& p : load_scene_profiles(path)) {
    if (p.name == name) return p;
    known += (known.empty() ? "" : ", ") + p.name;
  }
  throw ProfileError(path + ":0: " + name + ": no such profile (known: " + known + ")");
}

std::string bundled_profiles_path(const std::string& resources_dir) {
  return resources_dir + "/sim/scene-profiles.yaml";
}

}  // namespace vap::sim
