#include "teleop/mapping.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>
#include "yaml_mutation.hpp"

namespace vap::teleop {
namespace {

const std::string kShipped = std::string(VAP_RESOURCES_DIR) + "/teleop/joystick.yaml";

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

// A valid file, one key per line so that tests can point at lines.
const char* const kValid =
    "format: vap-joystick/1\n"  // 1
    "device:\n"                 // 2
    "  index: 0\n"              // 3
    "axes:\n"                   // 4
    "  x:\n"                    // 5
    "    index: 0\n"            // 6
    "    deadzone: 0.1\n"       // 7
    "  y:\n"                    // 8
    "    index: 1\n"            // 9
    "    invert: true\n"        // 10
    "  twist:\n"                // 11
    "    index: 2\n"            // 12
    "    deadzone: 0.15\n"      // 13
    "buttons:\n"                // 14
    "  trigger: 0\n"            // 15
    "  mode_cycle: 1\n"         // 16
    "  gripper_toggle: 2\n"     // 17
    "  estop: 3\n";             // 18

// kValid with line `line` (1-based) replaced by `text` (several lines allowed; "" deletes it).
std::string with_line(int line, const std::string& text) {
  std::istringstream in(kValid);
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

std::string error_of(const std::string& text) {
  try {
    parse_mapping(text, "test.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(Mapping, ShippedFileEqualsTheDefaultsInCode) {
  const JoystickMapping shipped = load_mapping(kShipped);
  EXPECT_TRUE(shipped == JoystickMapping{});
  EXPECT_NO_THROW(JoystickMapping{}.validate());
}

TEST(Mapping, CompactValidFileEqualsTheDefaultsToo) {
  EXPECT_TRUE(parse_mapping(kValid, "test.yaml") == JoystickMapping{});
}

TEST(Mapping, ReadsEveryField) {
  const JoystickMapping m = parse_mapping(
      "format: vap-joystick/1\n"
      "device: {name: Extreme 3D}\n"
      "axes:\n"
      "  x: {index: 3, deadzone: 0, scale: 0.5, invert: true, expo: 1}\n"
      "  y: {index: 4}\n"
      "  twist: {index: 5, expo: 0.25}\n"
      "buttons: {trigger: 7, mode_cycle: 6, gripper_toggle: 5, estop: 4, deadman: 9}\n",
      "t");
  ASSERT_TRUE(std::holds_alternative<DeviceByName>(m.device));
  EXPECT_EQ(std::get<DeviceByName>(m.device).substring, "Extreme 3D");
  EXPECT_EQ(m.x.index, 3);
  EXPECT_EQ(m.x.shaping.deadzone, 0.0);
  EXPECT_EQ(m.x.shaping.scale, 0.5);
  EXPECT_TRUE(m.x.shaping.invert);
  EXPECT_EQ(m.x.shaping.expo, 1.0);
  EXPECT_EQ(m.y.index, 4);
  EXPECT_TRUE(m.y.shaping == AxisShaping{});  // omitted shaping keys take AxisShaping's defaults
  EXPECT_EQ(m.twist.shaping.expo, 0.25);
  EXPECT_EQ(m.buttons.trigger, 7);
  EXPECT_EQ(m.buttons.mode_cycle, 6);
  EXPECT_EQ(m.buttons.gripper_toggle, 5);
  EXPECT_EQ(m.buttons.estop, 4);
  EXPECT_EQ(m.buttons.deadman, 9);

  const JoystickMapping g = parse_mapping(with_line(3, "  guid: 030000006D04000015C2000000000000"), "t");
  ASSERT_TRUE(std::holds_alternative<DeviceByGuid>(g.device));
  EXPECT_EQ(std::get<DeviceByGuid>(g.device).guid, "030000006D04000015C2000000000000");

  EXPECT_FALSE(parse_mapping(with_line(18, "  estop: 3\n  deadman: ~"), "t").buttons.deadman.has_value());
  // No device section: index 0.
  std::string no_device = with_line(2, "");
  no_device = no_device.substr(0, no_device.find("  index: 0\n")) + no_device.substr(no_device.find("axes:"));
  EXPECT_TRUE(parse_mapping(no_device, "t").device == DeviceSelector{DeviceByIndex{0}});
}

struct Malformed {
  const char* what;
  std::string text;
  std::string expected;  // the start of the message
};

TEST(Mapping, RejectsEveryMalformedFileNamingTheKeyAndItsPlace) {
  const std::vector<Malformed> cases = {
      {"unknown top-level key", with_line(14, "colour: red\nbuttons:"), "test.yaml:14:1: error: colour: unknown key"},
      {"unknown axis key", with_line(7, "    deadzon: 0.1"), "test.yaml:7:5: error: axes.x.deadzon: unknown key"},
      {"unknown button", with_line(18, "  estop: 3\n  fire: 5"), "test.yaml:19:3: error: buttons.fire: unknown key"},
      {"missing axis",
       with_line(11, "").replace(with_line(11, "").find("    index: 2\n    deadzone: 0.15\n"),
                                 std::string("    index: 2\n    deadzone: 0.15\n").size(), ""),
       "test.yaml:5:3: error: axes.twist: missing"},
      {"missing axis index", with_line(9, ""), "test.yaml:9:5: error: axes.y.index: missing"},
      {"missing required button", with_line(18, ""), "test.yaml:15:3: error: buttons.estop: missing"},
      {"missing axes", "format: vap-joystick/1\nbuttons: {trigger: 0, mode_cycle: 1, gripper_toggle: 2, estop: 3}\n",
       "test.yaml:1:1: error: axes: missing"},
      {"deadzone too big", with_line(7, "    deadzone: 1.0"),
       "test.yaml:7:15: error: axes.x.deadzone: must be in [0, 1)"},
      {"deadzone negative", with_line(13, "    deadzone: -0.1"),
       "test.yaml:13:15: error: axes.twist.deadzone: must be in"},
      {"deadzone nan", with_line(7, "    deadzone: .nan"), "test.yaml:7:15: error: axes.x.deadzone: must be a number"},
      {"scale zero", with_line(7, "    scale: 0"), "test.yaml:7:12: error: axes.x.scale: must be in (0, 1]"},
      {"scale too big", with_line(10, "    scale: 1.5"), "test.yaml:10:12: error: axes.y.scale: must be in (0, 1]"},
      {"expo too big", with_line(7, "    expo: 2"), "test.yaml:7:11: error: axes.x.expo: must be in [0, 1]"},
      {"negative axis index", with_line(6, "    index: -1"),
       "test.yaml:6:12: error: axes.x.index: must be an integer in"},
      {"negative button index", with_line(16, "  mode_cycle: -2"),
       "test.yaml:16:15: error: buttons.mode_cycle: must be an integer in"},
      {"huge index", with_line(6, "    index: 99999999999"), "test.yaml:6:12: error: axes.x.index: must be an integer"},
      {"duplicate button index", with_line(17, "  gripper_toggle: 0"),
       "test.yaml:17:19: error: buttons.gripper_toggle: button 0 is already used by buttons.trigger"},
      {"deadman on a used button", with_line(18, "  estop: 3\n  deadman: 1"),
       "test.yaml:19:12: error: buttons.deadman: button 1 is already used by buttons.mode_cycle"},
      {"duplicate axis index", with_line(12, "    index: 0"),
       "test.yaml:12:12: error: axes.twist.index: axis 0 is already used by axes.x.index"},
      {"duplicate key", with_line(7, "    deadzone: 0.1\n    deadzone: 0.2"),
       "test.yaml:8:5: error: axes.x.deadzone: duplicate key"},
      {"index not an integer", with_line(6, "    index: 1.5"),
       "test.yaml:6:12: error: axes.x.index: must be an integer"},
      {"index a string", with_line(6, "    index: \"1\""),
       "test.yaml:6:12: error: axes.x.index: must be an integer, got a quoted"},
      {"index a list", with_line(6, "    index: [1]"),
       "test.yaml:6:12: error: axes.x.index: must be an integer, got a list"},
      {"deadzone a word", with_line(7, "    deadzone: small"),
       "test.yaml:7:15: error: axes.x.deadzone: must be a number"},
      {"invert not a bool", with_line(10, "    invert: 1"),
       "test.yaml:10:13: error: axes.y.invert: must be true or false"},
      {"axis not a map",
       with_line(5, "  x: 0")
           .replace(with_line(5, "  x: 0").find("    index: 0\n    deadzone: 0.1\n"),
                    std::string("    index: 0\n    deadzone: 0.1\n").size(), ""),
       "test.yaml:5:6: error: axes.x: must be a mapping, got a scalar"},
      {"buttons a list",
       with_line(14, "buttons: [0, 1, 2, 3]\nignored:").substr(0, with_line(14, "x").find("x\n")) +
           "buttons: [0, 1, 2, 3]\n",
       "test.yaml:14:10: error: buttons: must be a mapping, got a list"},
      {"two device selectors", with_line(3, "  index: 0\n  name: Logitech"),
       "test.yaml:4:3: error: device.name: only one of index, name, guid may be given"},
      {"no device selector", with_line(3, "  {}").replace(0, 0, ""), "test.yaml:3:3: error: device: needs one of"},
      {"empty device name", with_line(3, "  name: \"\""), "test.yaml:3:9: error: device.name: must not be empty"},
      {"bad guid", with_line(3, "  guid: 1234"), "test.yaml:3:9: error: device.guid: must be 32 hex digits"},
      {"format missing", with_line(1, ""), "test.yaml:1:1: error: format: missing"},
      {"format not first", with_line(1, "") + "format: vap-joystick/1\n",
       "test.yaml:18:1: error: format: must be the first key"},
      {"format wrong", with_line(1, "format: vap-joystick/2"),
       "test.yaml:1:9: error: format: unsupported 'vap-joystick/2'"},
      {"not a map", "- a\n- b\n", "test.yaml:1:1: error: (file): must be a mapping, got a list"},
      {"a scalar", "hello\n", "test.yaml:1:1: error: (file): must be a mapping, got a scalar"},
      {"empty", "", "test.yaml:1:1: error: (file): empty"},
      {"comments only", "# nothing\n", "test.yaml:1:1: error: (file): empty"},
      {"invalid YAML", with_line(7, "    deadzone: [0.1"), "test.yaml:"},
      {"tab indentation", with_line(7, "\tdeadzone: 0.1"), "test.yaml:"},
      {"two documents", std::string(kValid) + "---\nformat: vap-joystick/1\n",
       "test.yaml:19:1: error: (file): a second"},
      // Regression (found by MappingFuzz): yaml-cpp 0.7's LoadAll never returns on this.
      {"stray flow comma", "# c\n, b\nc: 2\n", "test.yaml:"},
      {"huge", std::string(kValid) + "#" + std::string(kMaxMappingFileBytes, 'x') + "\n",
       "test.yaml:1:1: error: (file): file is"},
  };
  for (const Malformed& c : cases) {
    const std::string message = error_of(c.text);
    EXPECT_EQ(message.rfind(c.expected, 0), 0u)
        << c.what << "\n  got:      " << message << "\n  expected: " << c.expected << "...";
    EXPECT_NE(message.find(": error: "), std::string::npos) << c.what;
  }
}

TEST(Mapping, InvalidYamlPointsAtTheProblem) {
  const std::string message = error_of(with_line(7, "    deadzone: [0.1"));
  EXPECT_NE(message.find("error: (file): invalid YAML"), std::string::npos) << message;
}

TEST(Mapping, UnreadableFilesAreRejectedWithThePath) {
  const std::string missing = "/nonexistent/dir/joystick.yaml";
  try {
    load_mapping(missing);
    FAIL() << "accepted a missing file";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), missing + ":1:1: error: (file): cannot open the file");
  }
  try {
    load_mapping("/tmp");  // a directory opens but does not read
    FAIL() << "accepted a directory";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("/tmp:1:1: error: (file): ", 0), 0u) << e.what();
  }
}

TEST(Mapping, ValidateNamesTheKey) {
  auto message = [](const JoystickMapping& m) -> std::string {
    try {
      m.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(accepted)";
  };
  JoystickMapping m;
  m.y.shaping.scale = 0.0;
  EXPECT_EQ(message(m).rfind("axes.y.scale: ", 0), 0u) << message(m);
  m = JoystickMapping{};
  m.buttons.deadman = 3;
  EXPECT_EQ(message(m).rfind("buttons.deadman: button 3 is already used by buttons.estop", 0), 0u) << message(m);
  m = JoystickMapping{};
  m.buttons.trigger = -1;
  EXPECT_EQ(message(m).rfind("buttons.trigger: ", 0), 0u) << message(m);
  m = JoystickMapping{};
  m.twist.index = 1;
  EXPECT_EQ(message(m).rfind("axes.twist.index: axis 1", 0), 0u) << message(m);
  m = JoystickMapping{};
  m.device = DeviceByName{""};
  EXPECT_EQ(message(m).rfind("device.name: ", 0), 0u) << message(m);
  m.device = DeviceByGuid{"xyz"};
  EXPECT_EQ(message(m).rfind("device.guid: ", 0), 0u) << message(m);
  m.device = DeviceByIndex{-3};
  EXPECT_EQ(message(m).rfind("device.index: ", 0), 0u) << message(m);
}

// The parser's fuzz target: a few thousand seeded mutations of the shipped
// file (and garbage) must each be accepted as a valid mapping or rejected
// with std::invalid_argument in the promised format; nothing else may escape.
TEST(MappingFuzz, OnlyInvalidArgumentEverComesOut) {
  const std::string base = read_file(kShipped);
  ASSERT_FALSE(base.empty());
  std::mt19937 rng(20261214);
  int accepted = 0, rejected = 0;
  for (int iteration = 0; iteration < 3000; ++iteration) {
    const std::string text = test_support::mutate_yaml(base, rng, false);
    try {
      const JoystickMapping m = parse_mapping(text, "fuzz.yaml");
      EXPECT_NO_THROW(m.validate()) << "accepted a mapping that does not validate:\n" << text;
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
  EXPECT_GT(rejected, 1000);
  EXPECT_GT(accepted, 10);  // some mutations (e.g. in comments) leave a valid file
}

}  // namespace
}  // namespace vap::teleop
