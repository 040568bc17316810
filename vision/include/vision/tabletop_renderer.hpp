// Synthetic tabletop with ground truth (the bin-picking
// set-up of thesis §6.1 and §4.1.1): a textured, unevenly lit table at world
// z = 0 with prisms standing on it, seen by a wrist camera looking straight
// down, rendered to colour, aligned depth and a label mask.
//
// Frames. World: x, y on the table in metres, z up. Camera: optical axis =
// world -z; at roll 0 the image +x axis is world +x and the image +y axis
// (down on screen) is world -y, so the image is the table seen from above.
// Roll turns the camera about its optical axis: image +x = world
// (cos roll, sin roll). A world direction at angle a (from world +x, towards
// +y) appears on screen at a - roll, counter-clockwise as seen on screen.
//
// Angles on screen are measured from the image +x axis counter-clockwise as
// seen on screen, i.e. towards image -y, in degrees.
//
// Rendering: each top face is scan-converted (a pixel belongs to a face when
// its centre lies inside the projected outline), lower faces first, so higher
// objects hide lower ones; side faces are not drawn (the camera looks straight
// down, and the parallax of the top faces is exact). Depth and colour follow
// from the label of each pixel. Shadows darken the colour only.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace vap::vision {

enum class ShapeKind { kRectangle, kEllipse, kPolygon };

// A prism standing on the table; its top face is at z = height_m.
struct TabletopObject {
  ShapeKind kind = ShapeKind::kRectangle;
  double length_m = 0.08;               // extent along the object's local x axis (rectangle, ellipse)
  double width_m = 0.04;                // extent along the object's local y axis (rectangle, ellipse)
  std::vector<cv::Point2d> vertices_m;  // kPolygon: convex, counter-clockwise, object frame
  cv::Vec3b color_bgr{40, 40, 200};
  double x_m = 0.0;  // pose of the object frame on the table
  double y_m = 0.0;
  double yaw_rad = 0.0;  // from world +x towards world +y
  double height_m = 0.03;
  bool distractor = false;  // thin clutter (paper, cards), not a pick target
};

struct CameraPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double z_m = 0.5;  // height of the optical centre above the table
  double roll_rad = 0.0;
};

// Pinhole intrinsics; defaults like the RealSense D435 colour stream.
struct CameraIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 615.0;
  double fy = 615.0;
  double cx = 320.0;
  double cy = 240.0;
};

struct NoiseOptions {
  double color_sigma = 3.0;           // Gaussian colour noise, grey levels per channel
  double depth_sigma_mm_at_1m = 4.0;  // depth noise std = this * (z / 1 m)^2, in mm
  int depth_hole_count = 12;          // random blobs of 0 in the depth image per frame
  int depth_hole_max_radius_px = 4;   // blob radii are 1..this
  static NoiseOptions none() { return {0.0, 0.0, 0, 0}; }
};

struct RenderOptions {
  CameraIntrinsics intrinsics;
  NoiseOptions noise;
  bool shadows = true;                 // drop shadows away from the lamp (not noise; colour only)
  double light_falloff = 0.35;         // brightness lost per metre from the lamp
  cv::Point2d light_xy_m{0.35, 0.30};  // lamp position over the table
  std::uint64_t texture_seed = 7;      // the wood texture is fixed per renderer
  double texture_extent_m = 1.2;       // square of table texture centred on the world origin
  double texture_resolution_m = 0.001;
  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

struct TabletopScene {
  std::uint64_t seed = 0;
  bool cluttered = false;
  std::vector<TabletopObject> objects;  // object k (1-based label) = objects[k - 1]
  CameraPose camera;                    // the imaging pose the scene was made for
};

struct SceneOptions {
  CameraIntrinsics intrinsics;  // for the "fully in view" check
  int min_objects = 4;          // uncluttered
  int max_objects = 6;
  int clutter_min_objects = 6;  // cluttered, not counting distractors
  int clutter_max_objects = 9;
  int clutter_min_distractors = 1;
  int clutter_max_distractors = 3;
  // Cluttered: how many objects a pile may have one on another (1: nothing
  // lies on anything; 2: an object may lie on one that stands on the table).
  int clutter_max_levels = 2;
  // Cluttered: the chance that an object (from the third on) starts a heap
  // of its own instead of touching or overlapping an earlier one.
  double clutter_new_heap_probability = 0.2;
  double min_camera_z_m = 0.45;
  double max_camera_z_m = 0.6;
  double margin_m = 0.02;   // uncluttered: least gap between footprints (bounding circles)
  double margin_px = 12.0;  // uncluttered: least gap in the image and to the frame border
  // Throws std::invalid_argument naming the offending key.
  void validate() const;
};

// Deterministic for a seed on every platform (own PRNG and distributions).
TabletopScene make_uncluttered_scene(std::uint64_t seed, const SceneOptions& options = {});
TabletopScene make_cluttered_scene(std::uint64_t seed, const SceneOptions& options = {});

struct ObjectTruth {
  int id = 0;  // label in the mask, 1-based
  ShapeKind kind = ShapeKind::kRectangle;
  bool distractor = false;
  cv::Point2d centroid_px;            // centroid of the visible top face (from the label mask);
                                      // projected_centroid_px when nothing of it is visible
  int visible_area_px = 0;            // pixels of the visible top face; 0 when wholly hidden (cluttered)
  int full_area_px = 0;               // pixels of the top face were nothing in front of it
  cv::Rect bbox;                      // of the visible pixels
  cv::Point2d projected_centroid_px;  // area centroid of the whole top face, projected exactly
  double grasp_angle_deg = 0.0;       // [0, 180), fingers close along it, across the short side
  double height_m = 0.0;
  double distance_m = 0.0;  // from the camera along the optical axis to the top face
};

struct TabletopFrame {
  cv::Mat color;                     // CV_8UC3, BGR
  cv::Mat depth;                     // CV_16UC1, mm along the optical axis, 0 = hole; aligned with color
  cv::Mat labels;                    // CV_16UC1, 0 = table, k = object k
  std::vector<ObjectTruth> objects;  // objects[k - 1] is object k
  double table_distance_m = 0.0;     // camera to table plane along the optical axis
  CameraPose camera;
  CameraIntrinsics intrinsics;
};

// The footprint (top face outline) of an object in world metres, counter-clockwise.
std::vector<cv::Point2d> object_outline_world(const TabletopObject& object);
// Grasp direction of an object on screen, degrees in [0, 180): the direction of
// least width of its footprint (across the short side), seen from a camera with
// the given roll. Assumes square pixels (fx == fy) for the on-screen angle.
double grasp_angle_deg(const TabletopObject& object, double camera_roll_rad);
// Pixel coordinates of a world point (z below the camera).
cv::Point2d project_to_image(const cv::Point3d& world, const CameraPose& camera, const CameraIntrinsics& intrinsics);

class TabletopRenderer {
 public:
  explicit TabletopRenderer(RenderOptions options = {});

  // Renders from scene.camera.
  TabletopFrame render(const TabletopScene& scene, std::uint64_t noise_seed = 0) const;
  // Renders from any camera pose; noise_seed varies the noise between frames.
  TabletopFrame render(const TabletopScene& scene, const CameraPose& camera, std::uint64_t noise_seed = 0) const;

  const RenderOptions& options() const { return options_; }
  const cv::Mat& table_texture() const { return texture_; }

 private:
  RenderOptions options_;
  cv::Mat texture_;  // CV_8UC3, row 0 at world y = +extent/2, column 0 at x = -extent/2
};

}  // namespace vap::vision
