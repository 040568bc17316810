#include "teleop/axis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace vap::teleop {
namespace {

AxisShaping shaping(double deadzone, double scale, bool invert, double expo) {
  AxisShaping s;
  s.deadzone = deadzone;
  s.scale = scale;
  s.invert = invert;
  s.expo = expo;
  return s;
}

struct Case {
  const char* what;
  std::int16_t raw;
  AxisShaping s;
  double expected;
};

TEST(AxisShape, TableOfCases) {
  const double half = 32767.0 / 2.0;  // raw 16384 is just over half deflection
  const double v16384 = 16384.0 / 32767.0;
  const std::vector<Case> cases = {
      {"centre is zero", 0, AxisShaping{}, 0.0},
      {"full positive", 32767, AxisShaping{}, 1.0},
      {"full negative", -32767, AxisShaping{}, -1.0},
      {"-32768 clamps to -1", -32768, AxisShaping{}, -1.0},
      {"-32768 clamps, no deadzone", -32768, shaping(0.0, 1.0, false, 0.0), -1.0},
      {"no deadzone is linear", 16384, shaping(0.0, 1.0, false, 0.0), v16384},
      {"inside deadzone", 3000, shaping(0.1, 1.0, false, 0.0), 0.0},
      {"at the deadzone edge", 3277, shaping(0.1000, 1.0, false, 0.0), (3277.0 / 32767.0 - 0.1) / 0.9},
      {"negative inside deadzone", -3000, shaping(0.1, 1.0, false, 0.0), 0.0},
      {"rescaled after deadzone", 16384, shaping(0.2, 1.0, false, 0.0), (v16384 - 0.2) / 0.8},
      {"rescaled negative", -16384, shaping(0.2, 1.0, false, 0.0), -(v16384 - 0.2) / 0.8},
      {"scale at full deflection", 32767, shaping(0.1, 0.5, false, 0.0), 0.5},
      {"scale at full negative", -32768, shaping(0.1, 0.5, false, 0.0), -0.5},
      {"invert full", 32767, shaping(0.1, 1.0, true, 0.0), -1.0},
      {"invert -32768", -32768, shaping(0.1, 1.0, true, 0.0), 1.0},
      {"invert mid", -16384, shaping(0.0, 1.0, true, 0.0), v16384},
      {"expo 1 is cubic", 16384, shaping(0.0, 1.0, false, 1.0), v16384 * v16384 * v16384},
      {"expo 0.5 mixes", 16384, shaping(0.0, 1.0, false, 0.5), 0.5 * v16384 + 0.5 * v16384 * v16384 * v16384},
      {"expo keeps full deflection", 32767, shaping(0.3, 0.7, false, 0.37), 0.7},
      {"expo keeps full negative", -32768, shaping(0.3, 0.7, false, 0.37), -0.7},
      {"everything", -16384, shaping(0.2, 0.8, true, 0.5),
       0.8 * (0.5 * ((v16384 - 0.2) / 0.8) + 0.5 * std::pow((v16384 - 0.2) / 0.8, 3))},
      {"half", static_cast<std::int16_t>(half), shaping(0.0, 1.0, false, 0.0), 16383.0 / 32767.0},
  };
  for (const Case& c : cases) {
    EXPECT_NEAR(shape_axis(c.raw, c.s), c.expected, 1e-12) << c.what;
  }
}

TEST(AxisShape, ExactValuesAtCentreDeadzoneAndFullDeflection) {
  for (double dz : {0.0, 0.05, 0.1, 0.5, 0.99}) {
    for (double scale : {0.1, 0.33, 0.5, 1.0}) {
      for (double expo : {0.0, 0.1, 0.3, 0.77, 1.0}) {
        for (bool invert : {false, true}) {
          const AxisShaping s = shaping(dz, scale, invert, expo);
          const double sign = invert ? -1.0 : 1.0;
          EXPECT_EQ(shape_axis(0, s), 0.0);
          EXPECT_FALSE(std::signbit(shape_axis(0, s))) << "no -0 at centre";
          EXPECT_EQ(shape_axis(32767, s), sign * scale);
          EXPECT_EQ(shape_axis(-32767, s), -sign * scale);
          EXPECT_EQ(shape_axis(-32768, s), -sign * scale);
          // Everything at or below the deadzone is exactly 0.
          const auto inside = static_cast<std::int16_t>(std::floor(dz * 32767.0));
          EXPECT_EQ(shape_axis(inside, s), 0.0);
          EXPECT_EQ(shape_axis(static_cast<std::int16_t>(-inside), s), 0.0);
        }
      }
    }
  }
}

TEST(AxisShape, MonotoneOddAndBoundedOverEveryRawValue) {
  for (double dz : {0.0, 0.1, 0.25}) {
    for (double expo : {0.0, 0.5, 1.0}) {
      for (bool invert : {false, true}) {
        const AxisShaping s = shaping(dz, 0.8, invert, expo);
        double previous = shape_axis(-32768, s);
        for (int raw = -32767; raw <= 32767; ++raw) {
          const double out = shape_axis(static_cast<std::int16_t>(raw), s);
          ASSERT_TRUE(std::isfinite(out));
          ASSERT_LE(std::fabs(out), 0.8);
          if (invert) {
            ASSERT_LE(out, previous) << "raw " << raw;
          } else {
            ASSERT_GE(out, previous) << "raw " << raw;
          }
          ASSERT_EQ(out, -shape_axis(static_cast<std::int16_t>(-raw), s)) << "raw " << raw;
          previous = out;
        }
      }
    }
  }
}

TEST(AxisShape, ContinuousAtTheDeadzoneEdge) {
  // Just past the deadzone the output is small, not a jump.
  const AxisShaping s = shaping(0.1, 1.0, false, 0.0);
  for (int raw = 0; raw <= 32767; ++raw) {
    const double out = shape_axis(static_cast<std::int16_t>(raw), s);
    if (out > 0.0) {
      EXPECT_LT(out, 1e-4) << "first non-zero output at raw " << raw;
      break;
    }
  }
}

TEST(AxisShapingValidate, AcceptsTheRangesAndRejectsEverythingElseNamingTheField) {
  EXPECT_NO_THROW(AxisShaping{}.validate());
  EXPECT_NO_THROW(shaping(0.0, 1.0, true, 0.0).validate());
  EXPECT_NO_THROW(shaping(0.999, 1e-6, false, 1.0).validate());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Bad {
    AxisShaping s;
    const char* field;
  };
  const std::vector<Bad> bad = {
      {shaping(-0.01, 1, false, 0), "deadzone: "}, {shaping(1.0, 1, false, 0), "deadzone: "},
      {shaping(nan, 1, false, 0), "deadzone: "},   {shaping(0.1, 0.0, false, 0), "scale: "},
      {shaping(0.1, -1, false, 0), "scale: "},     {shaping(0.1, 1.01, false, 0), "scale: "},
      {shaping(0.1, inf, false, 0), "scale: "},    {shaping(0.1, nan, false, 0), "scale: "},
      {shaping(0.1, 1, false, -0.1), "expo: "},    {shaping(0.1, 1, false, 1.5), "expo: "},
      {shaping(0.1, 1, false, nan), "expo: "},
  };
  for (const Bad& b : bad) {
    try {
      b.s.validate();
      ADD_FAILURE() << "accepted a bad " << b.field;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind(b.field, 0), 0u) << e.what();
    }
  }
}

}  // namespace
}  // namespace vap::teleop
