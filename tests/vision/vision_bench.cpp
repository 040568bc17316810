// Vision benchmarks (the vision table of README.md "Performance and fuzzing").
// Prints numbers; asserts none.
//
//   build/tests/vision/vision_bench [--quick]
//
// Each stage at 640x480 and 1280x720 on rendered tabletop frames (default
// noise), with one OpenCV thread and with OpenCV's default thread count.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bench_timer.hpp"
#include "vision/color_segmentation.hpp"
#include "vision/depth.hpp"
#include "vision/fusion.hpp"
#include "vision/grasp.hpp"
#include "vision/pipeline.hpp"
#include "vision/tabletop_renderer.hpp"

using namespace vap::vision;

namespace {

double ms_per_call(const std::function<void()>& op, double min_seconds) {
  return 1e3 * vap::bench::seconds_per_call(op, min_seconds);
}

CameraIntrinsics intrinsics_for(int width, int height) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = 615.0 * width / 640.0;  // same field of view at every size
  k.cx = width / 2.0;
  k.cy = height / 2.0;
  return k;
}

}  // namespace

int main(int argc, char** argv) {
  const bool quick = argc > 1 && std::strcmp(argv[1], "--quick") == 0;
  const double min_seconds = quick ? 0.05 : 0.5;
  const int default_threads = cv::getNumThreads();

  std::printf("Vision benchmark (ms per call)%s\n", quick ? " (quick)" : "");
  for (const auto& size : std::vector<std::pair<int, int>>{{640, 480}, {1280, 720}}) {
    RenderOptions render_options;
    render_options.intrinsics = intrinsics_for(size.first, size.second);
    SceneOptions scene_options;
    scene_options.intrinsics = render_options.intrinsics;
    const TabletopRenderer renderer(render_options);
    const TabletopScene scene = make_uncluttered_scene(1, scene_options);
    const TabletopFrame frame = renderer.render(scene, 1);
    cv::Mat object_mask = frame.labels == 1;
    const ColorSegmentation color = segment_color(frame.color);
    const cv::Mat depth_labels = segment_depth(frame.depth).labels;

    for (const int threads : {1, default_threads}) {
      cv::setNumThreads(threads);
      std::printf("\n%dx%d, %d OpenCV thread%s\n", size.first, size.second, threads, threads == 1 ? "" : "s");
      auto row = [&](const char* what, double ms, const char* budget) {
        std::printf("  %-44s %9.3f   %s\n", what, ms, budget);
      };
      row("render a tabletop frame (default noise)", ms_per_call([&] { renderer.render(scene, 2); }, min_seconds), "");
      row("colour segmentation (alg. 4.1-4.4, regions)", ms_per_call([&] { segment_color(frame.color); }, min_seconds),
          "");
      row("  localized gamma (alg. 4.1)", ms_per_call([&] { localized_gamma(frame.color); }, min_seconds), "");
      row("  histogram thresholds (alg. 4.2)", ms_per_call([&] { histogram_thresholds(color.gamma); }, min_seconds),
          "");
      row("  local complexity (alg. 4.3)",
          ms_per_call([&] { local_complexity_segmentation(color.gamma, color.thresholds); }, min_seconds), "");
      row("  pseudo-unsharp mask (alg. 4.4)",
          ms_per_call([&] { unsharp_segmentation(color.gamma, color.thresholds); }, min_seconds), "");
      row("  fill outlines", ms_per_call([&] { fill_regions(color.edges); }, min_seconds), "");
      row("  split into regions", ms_per_call([&] { split_regions(color.mask, color.edges); }, min_seconds), "");
      ColorSegmentation reused;
      row("colour segmentation, buffers reused",
          ms_per_call([&] { segment_color(frame.color, ColorSegmentationConfig{}, reused); }, min_seconds), "");
      row("HUD distances", ms_per_call([&] { hud_distances(frame.depth); }, min_seconds),
          size.first == 640 ? "budget 0.5" : "");
      row("plane distance", ms_per_call([&] { plane_distance_m(frame.depth); }, min_seconds), "");
      row("depth segmentation (alg. 4.5)", ms_per_call([&] { segment_depth(frame.depth); }, min_seconds), "");
      row("grasp angle of one object mask", ms_per_call([&] { grasp_from_mask(object_mask); }, min_seconds), "");
      row("fusion (alg. of 4.1.4, grasp poses)", ms_per_call([&] { fuse(color, depth_labels); }, min_seconds), "");
      VisionPipeline pipeline;
      row("whole pipeline, colour + depth",
          ms_per_call([&] { pipeline.process(frame.color, frame.depth); }, min_seconds),
          size.first == 640 ? "budget 15" : "budget 35");
      VisionPipeline tracking_pipeline;
      tracking_pipeline.process(frame.color, frame.depth);
      tracking_pipeline.select_target(
          cv::Point(cvRound(frame.objects[0].centroid_px.x), cvRound(frame.objects[0].centroid_px.y)));
      row("whole pipeline, colour + depth + tracking",
          ms_per_call([&] { tracking_pipeline.process(frame.color, frame.depth); }, min_seconds), "");
    }
  }
  return 0;
}
