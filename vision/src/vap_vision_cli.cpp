#include "vision/vap_vision_cli.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <string_view>

#include "vision/depth.hpp"
#include "vision/pipeline.hpp"

namespace vap::vision {

namespace {

constexpr const char* kUsage =
    R"(Usage: vap-vision COLOR_IMAGE [--depth DEPTH_IMAGE] [--json] [--annotate OUT.png]

Runs the perception pipeline (colour segmentation; with depth also depth
segmentation, fusion and the plane / HUD distances; grasp poses) on one frame
and prints what it found.

COLOR_IMAGE is any image OpenCV reads (PNG, JPEG, BMP, PPM/PGM, TIFF, ...); it
is read as 8-bit BGR colour.

Options:
  --depth DEPTH_IMAGE  aligned depth image of the same size as COLOR_IMAGE:
                       16-bit single-channel PNG or PGM in millimetres (0 = hole),
                       or a 32-bit float single-channel image in metres;
                       8-bit or multi-channel depth images are rejected
  --json               print one JSON object instead of text
  --annotate OUT.png   also write the frame with the object boxes, ids, grasp
                       lines and distance readouts drawn on it (the extension
                       picks the format)
  -h, --help           show this help

Output. For every object: id (1-based, this frame's numbering), centroid
[x, y] in pixels, area in pixels, bbox [x, y, w, h] in pixels (axis-aligned),
grasp_angle_deg. Then the distances in metres: center_m, left_m, right_m
(median depth of the centre, left and right regions of the frame) and plane_m
(camera to the table plane); each is unknown ("none" in text, null in JSON)
without depth or when the depth has no valid pixels there. Then the stage
timings in milliseconds: color, depth, fusion, distances, tracking, total
(0 for a stage that did not run).

JSON keys: "format": "vap-vision/1", "image", "depth" (path or null), "width",
"height", "objects": [{"id", "centroid", "area", "bbox", "grasp_angle_deg"}],
"distances": {"center_m", "left_m", "right_m", "plane_m"},
"timings_ms": {"color", "depth", "fusion", "distances", "tracking", "total"}.

Grasp angle convention: grasp_angle_deg in [0, 180) is the direction of the
line along which the gripper fingers close (across the object's short side),
measured from the image +x axis counter-clockwise as seen on screen, i.e.
towards image -y (image y points down, so the direction is (cos a, -sin a)).

Exit codes: 0 success (also when no objects are found), 2 invalid arguments
or input (missing or unreadable image, unsupported depth format, colour and
depth of different sizes, unwritable --annotate path), 1 anything else.
Errors are printed as "vap-vision: error: ...".
)";

struct Options {
  std::string color;
  std::optional<std::string> depth;
  bool json = false;
  std::optional<std::string> annotate;
};

struct UsageError {  // bad arguments: add the --help hint
  std::string message;
};

struct InputError {  // bad input files
  std::string message;
};

Options parse_arguments(const std::vector<std::string>& args, bool& help) {
  Options o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](const char* name) {
      if (i + 1 >= args.size()) throw UsageError{std::string(name) + " needs a value"};
      return args[++i];
    };
    if (a == "-h" || a == "--help") {
      help = true;
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--depth") {
      if (o.depth) throw UsageError{"--depth given twice"};
      o.depth = value("--depth");
    } else if (a == "--annotate") {
      if (o.annotate) throw UsageError{"--annotate given twice"};
      o.annotate = value("--annotate");
    } else if (!a.empty() && a[0] == '-' && a != "-") {
      throw UsageError{"unknown option '" + a + "'"};
    } else {
      if (!o.color.empty()) throw UsageError{"one colour image only (got '" + o.color + "' and '" + a + "')"};
      o.color = a;
    }
  }
  if (!help && o.color.empty()) throw UsageError{"no colour image given"};
  return o;
}

void check_readable_file(const std::string& path, const char* what) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw InputError{std::string(what) + " '" + path + "': no such file"};
  if (std::filesystem::is_directory(status)) throw InputError{std::string(what) + " '" + path + "' is a directory"};
}

cv::Mat read_color(const std::string& path) {
  check_readable_file(path, "colour image");
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) throw InputError{"colour image '" + path + "': cannot read it (not an image format OpenCV reads)"};
  return m;
}

cv::Mat read_depth(const std::string& path) {
  check_readable_file(path, "depth image");
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) throw InputError{"depth image '" + path + "': cannot read it (not an image format OpenCV reads)"};
  if (m.type() != CV_16UC1 && m.type() != CV_32FC1) {
    throw InputError{
        "depth image '" + path + "' is " + mat_type_name(m.type()) +
        "; need a 16-bit single-channel image in millimetres (CV_16UC1) or 32-bit float metres (CV_32FC1)"};
  }
  return m;
}

// ---- JSON -----------------------------------------------------------------

void json_string(std::ostream& out, std::string_view s) {
  out << '"';
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"':
        out << "\\\"";
        break;
      case '\\':
        out << "\\\\";
        break;
      case '\b':
        out << "\\b";
        break;
      case '\f':
        out << "\\f";
        break;
      case '\n':
        out << "\\n";
        break;
      case '\r':
        out << "\\r";
        break;
      case '\t':
        out << "\\t";
        break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(c));
          out << buf;
        } else {
          out << ch;  // UTF-8 bytes pass through
        }
    }
  }
  out << '"';
}

// Shortest representation that reads back to the same double; null when not finite.
void json_number(std::ostream& out, double v) {
  if (!std::isfinite(v)) {
    out << "null";
    return;
  }
  std::array<char, 64> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  out << std::string_view(buf.data(), static_cast<std::size_t>(r.ptr - buf.data()));
}

void json_optional(std::ostream& out, const std::optional<double>& v) {
  if (v) {
    json_number(out, *v);
  } else {
    out << "null";
  }
}

void write_json(std::ostream& out, const Options& o, const cv::Mat& color, const VisionResult& r) {
  out << "{\"format\": \"vap-vision/1\", \"image\": ";
  json_string(out, o.color);
  out << ", \"depth\": ";
  if (o.depth) {
    json_string(out, *o.depth);
  } else {
    out << "null";
  }
  out << ", \"width\": " << color.cols << ", \"height\": " << color.rows << ",\n \"objects\": [";
  for (std::size_t i = 0; i < r.objects.size(); ++i) {
    const DetectedObject& ob = r.objects[i];
    out << (i ? ",\n  " : "\n  ") << "{\"id\": " << ob.id << ", \"centroid\": [";
    json_number(out, ob.centroid_px.x);
    out << ", ";
    json_number(out, ob.centroid_px.y);
    out << "], \"area\": " << ob.area_px << ", \"bbox\": [" << ob.bbox.x << ", " << ob.bbox.y << ", " << ob.bbox.width
        << ", " << ob.bbox.height << "], \"grasp_angle_deg\": ";
    json_number(out, ob.grasp_angle_deg);
    out << "}";
  }
  out << (r.objects.empty() ? "]" : "\n ]") << ",\n \"distances\": {\"center_m\": ";
  json_optional(out, r.distances.center_m);
  out << ", \"left_m\": ";
  json_optional(out, r.distances.left_m);
  out << ", \"right_m\": ";
  json_optional(out, r.distances.right_m);
  out << ", \"plane_m\": ";
  json_optional(out, r.distances.plane_m);
  const StageTimings& t = r.timings;
  const std::pair<const char*, double> timings[] = {{"color", t.color_ms},       {"depth", t.depth_ms},
                                                    {"fusion", t.fusion_ms},     {"distances", t.distances_ms},
                                                    {"tracking", t.tracking_ms}, {"total", t.total_ms}};
  out << "},\n \"timings_ms\": {";
  bool first = true;
  for (const auto& [name, ms] : timings) {
    out << (first ? "" : ", ") << '"' << name << "\": ";
    json_number(out, ms);
    first = false;
  }
  out << "}}\n";
}

// ---- text -----------------------------------------------------------------

std::string fixed(double v, int decimals) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(decimals) << v;
  return s.str();
}

std::string distance_text(const std::optional<double>& v) { return v ? fixed(*v, 3) + " m" : std::string("none"); }

void write_text(std::ostream& out, const Options& o, const cv::Mat& color, const VisionResult& r) {
  out << "image: " << o.color << " (" << color.cols << "x" << color.rows << ")\n";
  out << "depth: " << (o.depth ? *o.depth : std::string("none")) << "\n";
  out << "objects: " << r.objects.size() << "\n";
  if (!r.objects.empty()) {
    out << "  " << std::setw(3) << "id"
        << "  " << std::setw(16) << "centroid [x, y]"
        << "  " << std::setw(7) << "area"
        << "  " << std::setw(22) << "bbox [x, y, w, h]"
        << "  " << std::setw(15) << "grasp_angle_deg"
        << "\n";
    for (const DetectedObject& ob : r.objects) {
      const std::string c = "[" + fixed(ob.centroid_px.x, 1) + ", " + fixed(ob.centroid_px.y, 1) + "]";
      const std::string b = "[" + std::to_string(ob.bbox.x) + ", " + std::to_string(ob.bbox.y) + ", " +
                            std::to_string(ob.bbox.width) + ", " + std::to_string(ob.bbox.height) + "]";
      out << "  " << std::setw(3) << ob.id << "  " << std::setw(16) << c << "  " << std::setw(7) << ob.area_px << "  "
          << std::setw(22) << b << "  " << std::setw(15) << fixed(ob.grasp_angle_deg, 1) << "\n";
    }
  }
  out << "distances: center_m " << distance_text(r.distances.center_m) << ", left_m "
      << distance_text(r.distances.left_m) << ", right_m " << distance_text(r.distances.right_m) << ", plane_m "
      << distance_text(r.distances.plane_m) << "\n";
  const StageTimings& t = r.timings;
  out << "timings_ms: color " << fixed(t.color_ms, 2) << ", depth " << fixed(t.depth_ms, 2) << ", fusion "
      << fixed(t.fusion_ms, 2) << ", distances " << fixed(t.distances_ms, 2) << ", tracking " << fixed(t.tracking_ms, 2)
      << ", total " << fixed(t.total_ms, 2) << "\n";
}

// ---- annotation -------------------------------------------------------------

std::string short_distance(const char* name, const std::optional<double>& v) {
  return std::string(name) + " " + (v ? fixed(*v, 3) + " m" : std::string("--"));
}

cv::Mat annotate(const cv::Mat& color, const VisionResult& r) {
  cv::Mat img = color.clone();
  const int thickness = std::max(1, std::min(img.cols, img.rows) / 320);
  const double font = std::max(0.35, std::min(img.cols, img.rows) / 960.0);
  const cv::Scalar box_color(0, 255, 0), grasp_color(0, 0, 255), text_color(255, 255, 255);
  for (const DetectedObject& ob : r.objects) {
    cv::rectangle(img, ob.bbox, box_color, thickness);
    // Grasp line through the centroid along the closing direction; image y points down.
    const double a = ob.grasp_angle_deg * CV_PI / 180.0;
    const double half = 0.5 * std::max(8.0, static_cast<double>(std::max(ob.bbox.width, ob.bbox.height)));
    const cv::Point2d d(std::cos(a) * half, -std::sin(a) * half);
    const cv::Point2d c = ob.centroid_px;
    cv::line(img, cv::Point(cvRound(c.x - d.x), cvRound(c.y - d.y)), cv::Point(cvRound(c.x + d.x), cvRound(c.y + d.y)),
             grasp_color, thickness + 1, cv::LINE_AA);
    cv::circle(img, cv::Point(cvRound(c.x), cvRound(c.y)), thickness + 2, grasp_color, cv::FILLED);
    const std::string label = std::to_string(ob.id) + " " + fixed(ob.grasp_angle_deg, 0) + "deg";
    const cv::Point org(ob.bbox.x, std::max(12, ob.bbox.y - 4));
    cv::putText(img, label, org, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), thickness + 2, cv::LINE_AA);
    cv::putText(img, label, org, cv::FONT_HERSHEY_SIMPLEX, font, box_color, thickness, cv::LINE_AA);
  }
  const std::string lines[] = {
      short_distance("center", r.distances.center_m) + "  " + short_distance("left", r.distances.left_m) + "  " +
          short_distance("right", r.distances.right_m),
      short_distance("plane", r.distances.plane_m) + "  objects " + std::to_string(r.objects.size())};
  // Readouts in the bottom-left corner, both lines inside the frame.
  int baseline = 0;
  const int text_h = cv::getTextSize("Ag", cv::FONT_HERSHEY_SIMPLEX, font, thickness, &baseline).height;
  const int line_h = text_h + baseline + 4;
  int y = img.rows - 4 - 2 * line_h;  // top of the first line
  for (const std::string& s : lines) {
    const cv::Point org(6, y + 2 + text_h);
    cv::putText(img, s, org, cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(0, 0, 0), thickness + 2, cv::LINE_AA);
    cv::putText(img, s, org, cv::FONT_HERSHEY_SIMPLEX, font, text_color, thickness, cv::LINE_AA);
    y += line_h;
  }
  return img;
}

void write_annotation(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  std::string why;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    ok = false;
    why = std::string(": ") + e.err;
  }
  if (!ok) {
    throw InputError{"--annotate '" + path + "': cannot write the image (unwritable path or unknown image extension" +
                     why + ")"};
  }
}

}  // namespace

int run_vap_vision(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  try {
    bool help = false;
    const Options o = parse_arguments(args, help);
    if (help) {
      out << kUsage;
      return kVisionExitOk;
    }
    const cv::Mat color = read_color(o.color);
    cv::Mat depth;
    if (o.depth) {
      depth = read_depth(*o.depth);
      if (depth.size() != color.size()) {
        throw InputError{"colour image '" + o.color + "' is " + std::to_string(color.cols) + "x" +
                         std::to_string(color.rows) + " but depth image '" + *o.depth + "' is " +
                         std::to_string(depth.cols) + "x" + std::to_string(depth.rows) +
                         "; they must be the same size"};
      }
    }
    VisionPipeline pipeline;
    const VisionResult result = pipeline.process(color, depth);
    if (o.annotate) write_annotation(*o.annotate, annotate(color, result));
    if (o.json) {
      write_json(out, o, color, result);
    } else {
      write_text(out, o, color, result);
    }
    return kVisionExitOk;
  } catch (const UsageError& e) {
    err << "vap-vision: error: " << e.message << "\n(try vap-vision --help)\n";
    return kVisionExitInvalid;
  } catch (const InputError& e) {
    err << "vap-vision: error: " << e.message << "\n";
    return kVisionExitInvalid;
  } catch (const std::exception& e) {
    err << "vap-vision: error: " << e.what() << "\n";
    return kVisionExitFailure;
  }
}

}  // namespace vap::vision
