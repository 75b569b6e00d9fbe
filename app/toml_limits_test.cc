// app::CheckTomlLimits: each limit with its exact message, strings and comments that must not
// count, and the two config loaders refusing deep text before toml++ parses it (which would
// overflow the stack).

#include "app/toml_limits.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <string>

#include "app/daemon_config.h"
#include "app/slam_config.h"

namespace {

using ::testing::HasSubstr;

std::string Repeat(std::string_view piece, int n) {
  std::string out;
  for (int i = 0; i < n; ++i) out += piece;
  return out;
}

// "a.a.a... = 1" with `parts` parts.
std::string DeepKey(int parts) {
  std::string key = "a";  // appended piece by piece: "a" + std::string trips GCC 12's -Wrestrict
  key += Repeat(".a", parts - 1);
  return key += " = 1\n";
}

std::string ErrorOf(const std::string& text) {
  std::string error;
  EXPECT_FALSE(app::CheckTomlLimits(text, "t.toml", &error)) << text.substr(0, 200);
  return error;
}

bool Passes(const std::string& text) {
  std::string error = "untouched";
  const bool ok = app::CheckTomlLimits(text, "t.toml", &error);
  EXPECT_TRUE(ok) << error;
  EXPECT_EQ(error, "untouched");  // left alone on success
  return ok;
}

TEST(TomlLimitsTest, ShippedConfigsPass) {
  for (const char* name :
       {"limo-mapper.toml", "sim-robot.toml", "freiburg.toml", "revo_lds.toml"}) {
    std::ifstream in(std::string(LIMO_SOURCE_DIR) + "/config/" + name);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_FALSE(text.empty()) << name;
    EXPECT_TRUE(Passes(text)) << name;
  }
}

TEST(TomlLimitsTest, DottedKeyDepth) {
  EXPECT_TRUE(Passes(DeepKey(16)));
  EXPECT_EQ(ErrorOf(DeepKey(17)), "t.toml:1: key has 17 dotted parts, more than 16");
  EXPECT_EQ(ErrorOf("x = 1\n\n" + DeepKey(40001)),
            "t.toml:3: key has 40001 dotted parts, more than 16");
  // Blanks around the dots are allowed in TOML and still separate parts; quoted parts count.
  EXPECT_EQ(ErrorOf("a" + Repeat(" . \"q\"", 20) + " = 1\n"),
            "t.toml:1: key has 21 dotted parts, more than 16");
  // Keys of an inline table.
  EXPECT_EQ(ErrorOf("t = {" + DeepKey(18).substr(0, DeepKey(18).size() - 1) + "}\n"),
            "t.toml:1: key has 18 dotted parts, more than 16");
}

TEST(TomlLimitsTest, TableHeaderDepth) {
  EXPECT_TRUE(Passes("[a" + Repeat(".b", 15) + "]\nx = 1\n"));
  EXPECT_EQ(ErrorOf("[a" + Repeat(".b", 16) + "]\n"),
            "t.toml:1: table header has 17 dotted parts, more than 16");
  EXPECT_EQ(ErrorOf("[[a" + Repeat(".b", 19) + "]]\n"),
            "t.toml:1: table header has 20 dotted parts, more than 16");
}

TEST(TomlLimitsTest, NestingOfArraysAndInlineTables) {
  EXPECT_TRUE(Passes("x = " + Repeat("[", 16) + "1" + Repeat("]", 16) + "\n"));
  EXPECT_EQ(ErrorOf("x = " + Repeat("[", 17) + "1" + Repeat("]", 17) + "\n"),
            "t.toml:1: arrays and inline tables nested 17 deep, more than 16");
  EXPECT_EQ(ErrorOf("x = " + Repeat("{a = ", 17) + "1" + Repeat("}", 17) + "\n"),
            "t.toml:1: arrays and inline tables nested 17 deep, more than 16");
  EXPECT_EQ(ErrorOf("x = [\n" + Repeat("[\n", 20)),
            "t.toml:17: arrays and inline tables nested 17 deep, more than 16");
  // Closed brackets give their depth back: many shallow arrays pass.
  EXPECT_TRUE(Passes(Repeat("x = [[1], [2], {a = [3]}]\n", 100)));
}

TEST(TomlLimitsTest, LineLengthAndTotalSize) {
  EXPECT_TRUE(Passes("# " + std::string(4094, 'x') + "\n"));
  EXPECT_EQ(ErrorOf("x = 1\n# " + std::string(4095, 'x') + "\ny = 2\n"),
            "t.toml:2: line has 4097 bytes, more than 4096");
  EXPECT_EQ(ErrorOf("x = \"" + std::string(5000, 'x') + "\""),  // the last line, no '\n'
            "t.toml:1: line has 5006 bytes, more than 4096");
  // Several long lines: one message each, in order, at most max_errors.
  const std::string long_line = "#" + std::string(5000, 'x') + "\n";
  EXPECT_EQ(ErrorOf(long_line + "\n" + long_line),
            "t.toml:1: line has 5001 bytes, more than 4096\n"
            "t.toml:3: line has 5001 bytes, more than 4096");
  const std::string many = ErrorOf(Repeat(long_line, 100));
  EXPECT_EQ(std::count(many.begin(), many.end(), '\n'), 7);  // 8 messages
  EXPECT_EQ(ErrorOf(std::string((1 << 20) + 1, '\n')),
            "t.toml: 1048577 bytes, more than 1048576 (a config is a few kilobytes)");
  EXPECT_TRUE(Passes(std::string(1 << 20, '\n')));
}

TEST(TomlLimitsTest, StringsAndCommentsDoNotCount) {
  const std::string dots = Repeat(".[{", 40);
  EXPECT_TRUE(Passes("x = \"" + dots + "\"\n"));
  EXPECT_TRUE(Passes("x = '" + dots + "'\n"));
  EXPECT_TRUE(Passes("x = \"\"\"\n" + dots + "\n\"" + dots + "\"\n\"\"\"\n"));
  EXPECT_TRUE(Passes("x = '''\n" + dots + "\n'" + dots + "'\n'''\n"));
  EXPECT_TRUE(Passes("# " + dots + "\n"));
  EXPECT_TRUE(Passes("x = 1 # " + dots + "\n"));
  EXPECT_TRUE(Passes("\"" + dots + "\" = 1\n"));         // a quoted key with dots in it: one part
  EXPECT_TRUE(Passes("x = \"a \\\" " + dots + "\"\n"));  // an escaped quote does not close
  // A multi-line basic string ending in extra quotes ("""a"""""): the scan stays in step.
  EXPECT_TRUE(Passes("x = \"\"\"a\"\"\"\"\"\ny = \"" + dots + "\"\n"));
  // But text after a string is scanned again.
  EXPECT_EQ(ErrorOf("x = \"s\" # c\n" + DeepKey(17)),
            "t.toml:2: key has 17 dotted parts, more than 16");
  // Lines inside a multi-line string are counted for the line numbers and lengths.
  EXPECT_EQ(ErrorOf("x = '''\n\n" + std::string(4097, 'y') + "\n'''\n"),
            "t.toml:3: line has 4097 bytes, more than 4096");
  // Values keep their one dot: floats, times, dates.
  EXPECT_TRUE(Passes("x = 1.5\ny = 07:32:00.999\nz = 1979-05-27T07:32:00.5Z\nw = [1.5, 2.5]\n"));
}

TEST(TomlLimitsTest, TheConfigLoadersRefuseDeepTextBeforeParsing) {
  std::string error;
  app::SlamOptions slam;
  EXPECT_FALSE(app::ParseSlamOptions(DeepKey(40001), "deep.toml", &slam, &error));
  EXPECT_EQ(error, "deep.toml:1: key has 40001 dotted parts, more than 16");
  app::DaemonConfig config;
  EXPECT_FALSE(app::ParseDaemonConfig(DeepKey(40001), "deep.toml", "", &config, &error));
  EXPECT_EQ(error, "deep.toml:1: key has 40001 dotted parts, more than 16");
  const std::string arrays = "x = " + Repeat("[", 100000) + Repeat("]", 100000) + "\n";
  EXPECT_FALSE(app::ParseDaemonConfig(arrays, "deep.toml", "", &config, &error));
  EXPECT_EQ(error, "deep.toml:1: arrays and inline tables nested 17 deep, more than 16");
  const std::string tables = "x = " + Repeat("{a=", 100000) + "\n";
  EXPECT_FALSE(app::ParseSlamOptions(tables, "deep.toml", &slam, &error));
  EXPECT_EQ(error, "deep.toml:1: arrays and inline tables nested 17 deep, more than 16");
}

}  // namespace
