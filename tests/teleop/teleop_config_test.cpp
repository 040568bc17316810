#include "teleop/teleop_config.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <iomanip>
#include <locale>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>
#include "yaml_mutation.hpp"

namespace vap::teleop {
namespace {

const std::string kShipped = std::string(VAP_RESOURCES_DIR) + "/teleop/teleop.yaml";

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

// Every field of TeleopConfig by its key path in the file, written out here by
// hand (not taken from the parser) so that a field the parser forgets shows up.
struct FieldRef {
  std::string path;
  std::function<double&(TeleopConfig&)> number;  // one of the two
  std::function<bool&(TeleopConfig&)> flag;
};

#define VAP_NUMBER(path, member)                                       \
  FieldRef {                                                           \
    path, [](TeleopConfig& c) -> double& { return c.member; }, nullptr \
  }
#define VAP_FLAG(path, member)                                       \
  FieldRef {                                                         \
    path, nullptr, [](TeleopConfig& c) -> bool& { return c.member; } \
  }
#define VAP_REGIONS(path, member)                                                           \
  VAP_NUMBER(path ".threshold", member.threshold), VAP_NUMBER(path ".outer", member.outer), \
      VAP_NUMBER(path ".inner", member.inner)

const std::vector<FieldRef>& all_fields() {
  static const std::vector<FieldRef> fields = {
      VAP_NUMBER("control_loop.rate_hz", loop.rate_hz),
      VAP_NUMBER("control_loop.safety.v_lim_mps", loop.safety.v_lim_mps),
      VAP_NUMBER("control_loop.safety.w_lim_radps", loop.safety.w_lim_radps),
      VAP_NUMBER("control_loop.safety.joystick_max_age_s", loop.safety.joystick_max_age_s),
      VAP_FLAG("control_loop.safety.require_deadman", loop.safety.require_deadman),
      VAP_FLAG("control_loop.safety.joystick_required_for_autonomy", loop.safety.joystick_required_for_autonomy),
      VAP_NUMBER("control_loop.safety.centre_tolerance", loop.safety.centre_tolerance),
      VAP_NUMBER("control_loop.manual_speeds.arm_xy_mps", loop.speeds.arm_xy_mps),
      VAP_NUMBER("control_loop.manual_speeds.arm_z_mps", loop.speeds.arm_z_mps),
      VAP_NUMBER("control_loop.manual_speeds.arm_roll_radps", loop.speeds.arm_roll_radps),
      VAP_NUMBER("control_loop.manual_speeds.arm_pitch_radps", loop.speeds.arm_pitch_radps),
      VAP_NUMBER("control_loop.manual_speeds.base_xy_mps", loop.speeds.base_xy_mps),
      VAP_NUMBER("control_loop.manual_speeds.base_rotation_radps", loop.speeds.base_rotation_radps),
      VAP_NUMBER("control_loop.manual_speeds.yaw_select_radps", loop.speeds.yaw_select_radps),
      VAP_REGIONS("arm_controller.x", arm.x),
      VAP_REGIONS("arm_controller.y", arm.y),
      VAP_REGIONS("arm_controller.z", arm.z),
      VAP_REGIONS("arm_controller.roll", arm.roll),
      VAP_NUMBER("arm_controller.v_lim", arm.v_lim),
      VAP_NUMBER("arm_controller.w_lim", arm.w_lim),
      VAP_NUMBER("arm_controller.tolerance_m", arm.tolerance_m),
      VAP_NUMBER("arm_controller.tolerance_rad", arm.tolerance_rad),
      VAP_NUMBER("arm_controller.hold_m", arm.hold_m),
      VAP_NUMBER("arm_controller.hold_rad", arm.hold_rad),
      VAP_REGIONS("base_controller.forward", base.forward),
      VAP_REGIONS("base_controller.lateral", base.lateral),
      VAP_NUMBER("base_controller.lateral_far_distance_m", base.lateral_far_distance_m),
      VAP_NUMBER("base_controller.lateral_far_factor", base.lateral_far_factor),
      VAP_NUMBER("base_controller.lateral_near_factor", base.lateral_near_factor),
      VAP_NUMBER("base_controller.lateral_close_distance_m", base.lateral_close_distance_m),
      VAP_NUMBER("base_controller.lateral_close_factor", base.lateral_close_factor),
      VAP_NUMBER("base_controller.rotation_gain", base.rotation_gain),
      VAP_NUMBER("base_controller.rotate_within_m", base.rotate_within_m),
      VAP_NUMBER("base_controller.v_lim", base.v_lim),
      VAP_NUMBER("base_controller.w_lim", base.w_lim),
      VAP_NUMBER("base_controller.tolerance_m", base.tolerance_m),
      VAP_NUMBER("base_controller.tolerance_rad", base.tolerance_rad),
      VAP_NUMBER("base_controller.hold_m", base.hold_m),
      VAP_NUMBER("base_controller.hold_rad", base.hold_rad),
  };
  return fields;
}

#undef VAP_NUMBER
#undef VAP_FLAG
#undef VAP_REGIONS

// A field added to a struct must be added to the list above (and to the parser
// and the shipped file): the sizes catch one added without (LP64 layouts).
#if defined(__x86_64__) || defined(__aarch64__)
static_assert(sizeof(SafetyConfig) == 5 * sizeof(double), "SafetyConfig changed: update all_fields()");
static_assert(sizeof(ManualSpeeds) == 7 * sizeof(double), "ManualSpeeds changed: update all_fields()");
static_assert(sizeof(ControlLoopConfig) == sizeof(double) + sizeof(SafetyConfig) + sizeof(ManualSpeeds),
              "ControlLoopConfig changed: update all_fields()");
static_assert(sizeof(GainRegions) == 3 * sizeof(double), "GainRegions changed: update all_fields()");
static_assert(sizeof(ArmControllerConfig) == 4 * sizeof(GainRegions) + 6 * sizeof(double),
              "ArmControllerConfig changed: update all_fields()");
static_assert(sizeof(BaseControllerConfig) == 2 * sizeof(GainRegions) + 13 * sizeof(double),
              "BaseControllerConfig changed: update all_fields()");
#endif

std::string text_of(double v) {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os << std::setprecision(17) << v;
  return os.str();
}

// The key paths whose values differ between a and b, "path: a vs b" each.
std::vector<std::string> differences(TeleopConfig a, TeleopConfig b) {
  std::vector<std::string> out;
  for (const FieldRef& f : all_fields()) {
    if (f.number && !(f.number(a) == f.number(b))) {
      out.push_back(f.path + ": " + text_of(f.number(a)) + " vs " + text_of(f.number(b)));
    }
    if (f.flag && f.flag(a) != f.flag(b)) out.push_back(f.path + ": " + (f.flag(a) ? "true" : "false") + " vs other");
  }
  return out;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += "\n  " + l;
  return out;
}

// "format: vap-teleop/1" and `value` at the nested key `path` ("a.b.c").
std::string file_setting(const std::string& path, const std::string& value) {
  std::string out = "format: vap-teleop/1\n";
  std::string indent;
  std::size_t from = 0;
  for (std::size_t dot = path.find('.'); dot != std::string::npos; dot = path.find('.', from)) {
    out += indent + path.substr(from, dot - from) + ":\n";
    indent += "  ";
    from = dot + 1;
  }
  return out + indent + path.substr(from) + ": " + value + "\n";
}

std::string error_of(const std::string& text) {
  try {
    parse_teleop_config(text, "test.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(TeleopConfig, ShippedFileEqualsTheDefaultsInCode) {
  const TeleopConfig shipped = load_teleop_config(kShipped);
  EXPECT_TRUE(differences(shipped, TeleopConfig{}).empty())
      << "resources/teleop/teleop.yaml vs the defaults in code:" << joined(differences(shipped, TeleopConfig{}));
  EXPECT_NO_THROW(TeleopConfig{}.validate());
}

TEST(TeleopConfig, ShippedFileNamesEveryField) {
  // Not only equal by default: every key is written out, so the file shows
  // (and documents) every setting.
  const std::string text = read_file(kShipped);
  for (const FieldRef& f : all_fields()) {
    const std::string key = f.path.substr(f.path.rfind('.') + 1) + ":";
    EXPECT_NE(text.find(key), std::string::npos) << f.path;
  }
}

TEST(TeleopConfig, FormatAloneGivesTheDefaults) {
  const TeleopConfig c = parse_teleop_config("format: vap-teleop/1\n", "t");
  EXPECT_TRUE(differences(c, TeleopConfig{}).empty()) << joined(differences(c, TeleopConfig{}));
}

TEST(TeleopConfig, ReadsEveryFieldIntoItsOwnMember) {
  for (const FieldRef& f : all_fields()) {
    TeleopConfig expected;
    std::string value;
    if (f.number) {
      f.number(expected) *= 0.5;  // valid for every field with the others at their defaults
      value = text_of(f.number(expected));
    } else {
      f.flag(expected) = !f.flag(expected);
      value = f.flag(expected) ? "true" : "false";
    }
    const std::string text = file_setting(f.path, value);
    TeleopConfig got;
    ASSERT_NO_THROW(got = parse_teleop_config(text, "t")) << text;
    EXPECT_TRUE(differences(got, expected).empty()) << text << joined(differences(got, expected));
  }
}

TEST(TeleopConfig, PartialFileOverridesOnlyWhatItNames) {
  const TeleopConfig c = parse_teleop_config(
      "format: vap-teleop/1\n"
      "control_loop:\n"
      "  rate_hz: 100\n"
      "  safety: {require_deadman: true, v_lim_mps: 0.25}\n"
      "arm_controller:\n"
      "  roll: {inner: 2.0}\n"
      "base_controller:\n"
      "  hold_rad: 0.01\n",
      "t");
  TeleopConfig expected;
  expected.loop.rate_hz = 100.0;
  expected.loop.safety.require_deadman = true;
  expected.loop.safety.v_lim_mps = 0.25;
  expected.arm.roll.inner = 2.0;
  expected.base.hold_rad = 0.01;
  EXPECT_TRUE(differences(c, expected).empty()) << joined(differences(c, expected));
  EXPECT_EQ(differences(c, TeleopConfig{}).size(), 5u);
}

TEST(TeleopConfig, ValidateNamesTheFileKey) {
  auto message = [](const TeleopConfig& c) -> std::string {
    try {
      c.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(accepted)";
  };
  TeleopConfig c;
  c.loop.rate_hz = 0.0;
  EXPECT_EQ(message(c).rfind("control_loop.rate_hz: ", 0), 0u) << message(c);
  c = TeleopConfig{};
  c.loop.safety.centre_tolerance = 1.0;
  EXPECT_EQ(message(c).rfind("control_loop.safety.centre_tolerance: ", 0), 0u) << message(c);
  c = TeleopConfig{};
  c.loop.speeds.yaw_select_radps = -1.0;
  EXPECT_EQ(message(c).rfind("control_loop.manual_speeds.yaw_select_radps: ", 0), 0u) << message(c);
  c = TeleopConfig{};
  c.arm.z.inner = 0.0;
  EXPECT_EQ(message(c).rfind("arm_controller.z.inner: ", 0), 0u) << message(c);
  c = TeleopConfig{};
  c.base.rotate_within_m = c.base.hold_m;
  EXPECT_EQ(message(c).rfind("base_controller.rotate_within_m: ", 0), 0u) << message(c);
}

// A valid file, one key per line so that tests can point at lines.
const char* const kValid =
    "format: vap-teleop/1\n"                                 // 1
    "control_loop:\n"                                        // 2
    "  rate_hz: 50\n"                                        // 3
    "  safety:\n"                                            // 4
    "    v_lim_mps: 0.4\n"                                   // 5
    "    require_deadman: false\n"                           // 6
    "  manual_speeds:\n"                                     // 7
    "    arm_xy_mps: 0.1\n"                                  // 8
    "arm_controller:\n"                                      // 9
    "  x:\n"                                                 // 10
    "    threshold: 0.05\n"                                  // 11
    "    outer: 5.0\n"                                       // 12
    "  tolerance_m: 0.005\n"                                 // 13
    "  hold_m: 0.0025\n"                                     // 14
    "base_controller:\n"                                     // 15
    "  lateral: {threshold: 0.3, outer: 1.5, inner: 1.0}\n"  // 16
    "  rotate_within_m: 0.25\n"                              // 17
    "  hold_m: 0.005\n";                                     // 18

// kValid with line `line` (1-based) replaced by `text` (several lines allowed; "" deletes it).
std::string with_line(int line, const std::string& text, const std::string& base = kValid) {
  std::istringstream in(base);
  std::string out, l;
  for (int n = 1; std::getline(in, l); ++n) {
    if (n == line) {
      if (!text.empty()) out += text + "\n";
    } else {
      out += l + "\n";
    }
  }
  return out;
}

TEST(TeleopConfig, CompactValidFileEqualsTheDefaults) {
  const TeleopConfig c = parse_teleop_config(kValid, "t");
  EXPECT_TRUE(differences(c, TeleopConfig{}).empty()) << joined(differences(c, TeleopConfig{}));
}

struct Malformed {
  const char* what;
  std::string text;
  std::string expected;  // the start of the message
};

TEST(TeleopConfig, RejectsEveryMalformedFileNamingTheKeyAndItsPlace) {
  const std::vector<Malformed> cases = {
      {"unknown top-level key", with_line(15, "colour: red\nbase_controller:"),
       "test.yaml:15:1: error: colour: unknown key (expected one of: format, control_loop, arm_controller, "
       "base_controller)"},
      {"unknown safety key", with_line(5, "    v_lim: 0.4"),
       "test.yaml:5:5: error: control_loop.safety.v_lim: unknown key"},
      {"unknown gain key", with_line(11, "    thresh: 0.05"),
       "test.yaml:11:5: error: arm_controller.x.thresh: unknown key"},
      {"unknown key in a flow mapping", with_line(16, "  lateral: {threshold: 0.3, outter: 1.5}"),
       "test.yaml:16:29: error: base_controller.lateral.outter: unknown key"},
      {"speeds under their C++ member name", with_line(7, "  speeds:"),
       "test.yaml:7:3: error: control_loop.speeds: unknown key"},
      {"duplicate key", with_line(3, "  rate_hz: 50\n  rate_hz: 60"),
       "test.yaml:4:3: error: control_loop.rate_hz: duplicate key"},
      {"duplicate section", with_line(15, "arm_controller: {}\nbase_controller:"),
       "test.yaml:15:1: error: arm_controller: duplicate key"},
      {"number quoted", with_line(3, "  rate_hz: \"50\""),
       "test.yaml:3:12: error: control_loop.rate_hz: must be a number, got a quoted string"},
      {"number a word", with_line(5, "    v_lim_mps: fast"),
       "test.yaml:5:16: error: control_loop.safety.v_lim_mps: must be a number, got 'fast'"},
      {"number nan", with_line(5, "    v_lim_mps: .nan"),
       "test.yaml:5:16: error: control_loop.safety.v_lim_mps: must be a number, got '.nan'"},
      {"number a list", with_line(8, "    arm_xy_mps: [0.1]"),
       "test.yaml:8:17: error: control_loop.manual_speeds.arm_xy_mps: must be a number, got a list"},
      {"bool quoted", with_line(6, "    require_deadman: \"false\""),
       "test.yaml:6:22: error: control_loop.safety.require_deadman: must be true or false, got a quoted string"},
      {"bool a number", with_line(6, "    require_deadman: 0"),
       "test.yaml:6:22: error: control_loop.safety.require_deadman: must be true or false, got '0'"},
      {"section a scalar", with_line(8, "", with_line(7, "  manual_speeds: 0.1")),
       "test.yaml:7:18: error: control_loop.manual_speeds: must be a mapping, got a scalar"},
      {"gain regions a scalar", with_line(11, "", with_line(11, "", with_line(10, "  x: 5.0"))),
       "test.yaml:10:6: error: arm_controller.x: must be a mapping, got a scalar"},
      {"rate zero", with_line(3, "  rate_hz: 0"), "test.yaml:3:12: error: control_loop.rate_hz: must be in (0, 1000]"},
      {"rate too high", with_line(3, "  rate_hz: 2000"),
       "test.yaml:3:12: error: control_loop.rate_hz: must be in (0, 1000]"},
      {"speed limit negative", with_line(5, "    v_lim_mps: -1"),
       "test.yaml:5:16: error: control_loop.safety.v_lim_mps: must be finite and >= 0"},
      {"manual speed zero", with_line(8, "    arm_xy_mps: 0"),
       "test.yaml:8:17: error: control_loop.manual_speeds.arm_xy_mps: must be finite and > 0"},
      {"gain zero", with_line(12, "    outer: 0"),
       "test.yaml:12:12: error: arm_controller.x.outer: must be finite and > 0"},
      {"gain zero in a flow mapping", with_line(16, "  lateral: {threshold: 0.3, outer: 1.5, inner: 0}"),
       "test.yaml:16:48: error: base_controller.lateral.inner: must be finite and > 0"},
      {"threshold infinite", with_line(11, "    threshold: 1e999"),
       "test.yaml:11:16: error: arm_controller.x.threshold: must be"},
      {"hold above tolerance", with_line(14, "  hold_m: 0.01"),
       "test.yaml:14:11: error: arm_controller.hold_m: must be <= tolerance_m"},
      {"tolerance below the default hold", with_line(14, "", with_line(13, "  tolerance_m: 0.001")),
       "test.yaml:10:3: error: arm_controller.hold_m: must be <= tolerance_m"},
      {"base turns only within the hold band", with_line(17, "  rotate_within_m: 0.005"),
       "test.yaml:17:20: error: base_controller.rotate_within_m: must be > hold_m"},
      {"key not a string", with_line(13, "  [a]: 1"), "test.yaml:13:3: error: arm_controller: a key must be a string"},
      {"format missing", with_line(1, ""), "test.yaml:1:1: error: format: missing: the file starts with"},
      {"format not first", with_line(1, "") + "format: vap-teleop/1\n",
       "test.yaml:18:1: error: format: must be the first key"},
      {"format wrong", with_line(1, "format: vap-joystick/1"),
       "test.yaml:1:9: error: format: unsupported 'vap-joystick/1', expected vap-teleop/1"},
      {"not a mapping", "- a\n- b\n", "test.yaml:1:1: error: (file): must be a mapping, got a list"},
      {"empty", "", "test.yaml:1:1: error: (file): empty: expected a mapping starting with `format: vap-teleop/1`"},
      {"comments only", "# nothing\n", "test.yaml:1:1: error: (file): empty"},
      {"invalid YAML", with_line(8, "    arm_xy_mps: [0.1"), "test.yaml:"},
      {"two documents", std::string(kValid) + "---\nformat: vap-teleop/1\n",
       "test.yaml:19:1: error: (file): a second YAML document (a teleop file holds one)"},
      {"stray flow comma", "# c\n, b\nc: 2\n", "test.yaml:"},
      {"huge", std::string(kValid) + "#" + std::string(kMaxTeleopConfigFileBytes, 'x') + "\n",
       "test.yaml:1:1: error: (file): file is"},
  };
  for (const Malformed& c : cases) {
    const std::string message = error_of(c.text);
    EXPECT_EQ(message.rfind(c.expected, 0), 0u)
        << c.what << "\n  got:      " << message << "\n  expected: " << c.expected << "...";
    EXPECT_NE(message.find(": error: "), std::string::npos) << c.what;
  }
}

TEST(TeleopConfig, UnreadableFilesAreRejectedWithThePath) {
  const std::string missing = "/nonexistent/dir/teleop.yaml";
  try {
    load_teleop_config(missing);
    FAIL() << "accepted a missing file";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), missing + ":1:1: error: (file): cannot open the file");
  }
  try {
    load_teleop_config("/tmp");  // a directory opens but does not read
    FAIL() << "accepted a directory";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/tmp:1:1: error: (file): ", 0), 0u) << e.what();
  }
}

TEST(TeleopConfig, OversizedFileIsRejectedWhileReading) {
  const std::string path = testing::TempDir() + "teleop_config_test_huge.yaml";
  {
    std::ofstream out(path, std::ios::binary);
    out << kValid << "#" << std::string(kMaxTeleopConfigFileBytes, 'x') << "\n";
  }
  try {
    load_teleop_config(path);
    FAIL() << "accepted a file over the limit";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), path + ":1:1: error: (file): file is over the limit of 1048576 bytes (1 MiB)");
  }
  std::remove(path.c_str());
}

TEST(TeleopConfigFuzz, OnlyInvalidArgumentEverComesOut) {
  const std::string base = read_file(kShipped);
  ASSERT_FALSE(base.empty());
  std::mt19937 rng(20261215);
  int accepted = 0, rejected = 0;
  for (int iteration = 0; iteration < 2000; ++iteration) {
    const std::string text = test_support::mutate_yaml(base, rng, true);
    try {
      const TeleopConfig c = parse_teleop_config(text, "fuzz.yaml");
      EXPECT_NO_THROW(c.validate()) << "accepted a config that does not validate:\n" << text;
      ++accepted;
    } catch (const std::invalid_argument& e) {
      const std::string message = e.what();
      ASSERT_EQ(message.rfind("fuzz.yaml:", 0), 0u) << message;
      ASSERT_NE(message.find(": error: "), std::string::npos) << message;
      ++rejected;
    } catch (const std::exception& e) {
      FAIL() << "iteration " << iteration << ": " << typeid(e).name() << ": " << e.what() << "\ninput:\n" << text;
    } catch (...) {
      FAIL() << "iteration " << iteration << ": non-std exception\ninput:\n" << text;
    }
  }
  EXPECT_GT(rejected, 500);
  EXPECT_GT(accepted, 10);  // some mutations (e.g. in comments) leave a valid file
}

}  // namespace
}  // namespace vap::teleop
