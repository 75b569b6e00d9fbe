// The control protocol: every request, every kind of malformed line, the JSON helpers.

#include "app/control_protocol.h"

#include <gtest/gtest.h>

#include <string>

namespace app {
namespace {

using Kind = ControlRequest::Kind;

ControlRequest ParseOk(std::string_view line) {
  ControlRequest request;
  std::string error;
  EXPECT_TRUE(ParseControlRequest(line, &request, &error)) << "'" << line << "': " << error;
  return request;
}

std::string ParseError(std::string_view line) {
  ControlRequest request;
  std::string error;
  EXPECT_FALSE(ParseControlRequest(line, &request, &error)) << "'" << line << "' parsed";
  return error;
}

TEST(ControlProtocol, EveryCommandWithoutArguments) {
  EXPECT_EQ(ParseOk("status").kind, Kind::kStatus);
  EXPECT_EQ(ParseOk("save-map").kind, Kind::kSaveMap);
  EXPECT_EQ(ParseOk("new-map").kind, Kind::kNewMap);
  EXPECT_EQ(ParseOk("stop").kind, Kind::kStop);
  EXPECT_EQ(ParseOk("resume").kind, Kind::kResume);
  for (Kind k : {Kind::kStatus, Kind::kSaveMap, Kind::kNewMap, Kind::kVelocity, Kind::kStop,
                 Kind::kResume}) {
    ControlRequest r;
    std::string error;
    const std::string name(ControlRequestName(k));
    if (k == Kind::kVelocity) {
      ASSERT_TRUE(ParseControlRequest(name + " 1 2", &r, &error)) << error;
    } else {
      ASSERT_TRUE(ParseControlRequest(name, &r, &error)) << error;
    }
    EXPECT_EQ(r.kind, k) << name;
  }
}

TEST(ControlProtocol, VelocityTakesTwoFiniteNumbers) {
  const ControlRequest r = ParseOk("velocity 0.25 -1.5");
  EXPECT_EQ(r.kind, Kind::kVelocity);
  EXPECT_DOUBLE_EQ(r.linear_mps, 0.25);
  EXPECT_DOUBLE_EQ(r.angular_radps, -1.5);
  const ControlRequest e = ParseOk("velocity +2e-1 -0");
  EXPECT_DOUBLE_EQ(e.linear_mps, 0.2);
  EXPECT_DOUBLE_EQ(e.angular_radps, 0.0);
  const ControlRequest i = ParseOk("velocity 1 .5");
  EXPECT_DOUBLE_EQ(i.linear_mps, 1.0);
  EXPECT_DOUBLE_EQ(i.angular_radps, 0.5);
}

TEST(ControlProtocol, BlanksAroundAndBetweenWordsAreFine) {
  EXPECT_EQ(ParseOk("  status \t").kind, Kind::kStatus);
  EXPECT_EQ(ParseOk("stop\r").kind, Kind::kStop);  // a CRLF line end
  const ControlRequest r = ParseOk("\tvelocity   0.1\t\t0.2  ");
  EXPECT_DOUBLE_EQ(r.linear_mps, 0.1);
  EXPECT_DOUBLE_EQ(r.angular_radps, 0.2);
}

TEST(ControlProtocol, BlankLines) {
  EXPECT_TRUE(IsBlankControlLine(""));
  EXPECT_TRUE(IsBlankControlLine(" \t\r "));
  EXPECT_FALSE(IsBlankControlLine(" x "));
  EXPECT_FALSE(IsBlankControlLine(std::string_view("\0", 1)));
  EXPECT_EQ(ParseError("   "), "empty request");
}

TEST(ControlProtocol, WrongArgumentCountsNameTheCount) {
  EXPECT_EQ(ParseError("velocity 0.2"), "velocity needs 2 numbers (V m/s, W rad/s), got 1");
  EXPECT_EQ(ParseError("velocity"), "velocity needs 2 numbers (V m/s, W rad/s), got 0");
  EXPECT_EQ(ParseError("velocity 1 2 3 4 5"), "velocity needs 2 numbers (V m/s, W rad/s), got 5");
  EXPECT_EQ(ParseError("status now"), "status takes no arguments, got 1");
  EXPECT_EQ(ParseError("save-map a b"), "save-map takes no arguments, got 2");
  EXPECT_EQ(ParseError("new-map x"), "new-map takes no arguments, got 1");
  EXPECT_EQ(ParseError("stop 0"), "stop takes no arguments, got 1");
}

TEST(ControlProtocol, BadNumbersAreNamed) {
  EXPECT_EQ(ParseError("velocity fast 0"), "velocity V 'fast' is not a number");
  EXPECT_EQ(ParseError("velocity 0 1x"), "velocity W '1x' is not a number");
  EXPECT_EQ(ParseError("velocity 0x1 0"), "velocity V '0x1' is not a number");
  EXPECT_EQ(ParseError("velocity 0 ++1"), "velocity W '++1' is not a number");
  EXPECT_EQ(ParseError("velocity 0,5 0"), "velocity V '0,5' is not a number");
  EXPECT_EQ(ParseError("velocity nan 0"), "velocity V 'nan' is not a finite number");
  EXPECT_EQ(ParseError("velocity 0 -inf"), "velocity W '-inf' is not a finite number");
  EXPECT_EQ(ParseError("velocity 1e999 0"), "velocity V '1e999' is not a finite number");
  EXPECT_EQ(ParseError("velocity infinity 0"), "velocity V 'infinity' is not a finite number");
}

TEST(ControlProtocol, UnknownCommandsAndCaseAreNamed) {
  EXPECT_EQ(ParseError("STATUS"),
            "unknown command 'STATUS' (commands: status, save-map, new-map, velocity V W, stop, "
            "resume)");
  EXPECT_NE(ParseError("savemap").find("'savemap'"), std::string::npos);
  EXPECT_NE(ParseError("Velocity 1 2").find("'Velocity'"), std::string::npos);
  // A long bad word is quoted shortened.
  const std::string error = ParseError(std::string(200, 'z'));
  EXPECT_NE(error.find("'" + std::string(40, 'z') + "...'"), std::string::npos) << error;
  EXPECT_LT(error.size(), 140u);
}

TEST(ControlProtocol, BinaryAndNonUtf8AreRefusedWithTheByte) {
  EXPECT_EQ(ParseError(std::string_view("sta\0tus", 7)),
            "request holds a control character (byte 0x00 at offset 3)");
  EXPECT_EQ(ParseError("status\x7f"), "request holds a control character (byte 0x7F at offset 6)");
  EXPECT_EQ(ParseError("\x1b[Astatus"),
            "request holds a control character (byte 0x1B at offset 0)");
  EXPECT_EQ(ParseError("stop \xff"), "request is not UTF-8 text (byte 0xFF at offset 5)");
  EXPECT_EQ(ParseError("\xc3("), "request is not UTF-8 text (byte 0xC3 at offset 0)");
  EXPECT_EQ(ParseError("\xc0\xaf"),
            "request is not UTF-8 text (byte 0xC0 at offset 0)");  // overlong
  EXPECT_EQ(ParseError("\xed\xa0\x80"), "request is not UTF-8 text (byte 0xED at offset 0)");
  EXPECT_EQ(ParseError("\xe2\x82"), "request is not UTF-8 text (byte 0xE2 at offset 0)");
  // Well-formed UTF-8 is text: an unknown command, named.
  EXPECT_NE(ParseError("stäтus").find("'stäтus'"), std::string::npos);
}

TEST(ControlProtocol, LongLinesAreRefused) {
  std::string line = "status" + std::string(kMaxControlLineBytes - 6, ' ');
  ASSERT_EQ(line.size(), kMaxControlLineBytes);
  EXPECT_EQ(ParseOk(line).kind, Kind::kStatus);
  line += ' ';
  EXPECT_EQ(ParseError(line), "request is longer than 256 bytes (257)");
}

TEST(ControlProtocol, JsonEscapeKeepsJsonValid) {
  EXPECT_EQ(JsonEscape("plain"), "plain");
  EXPECT_EQ(JsonEscape("a\"b\\c"), "a\\\"b\\\\c");
  EXPECT_EQ(JsonEscape("l1\nl2\tx\r"), "l1\\nl2\\tx\\r");
  EXPECT_EQ(JsonEscape(std::string_view("\0\x01\x7f", 3)), "\\u0000\\u0001\\u007f");
  EXPECT_EQ(JsonEscape("ä€"), "ä€");
  EXPECT_EQ(JsonEscape("x\xff y"), "x\\ufffd y");
  EXPECT_EQ(ControlErrorReply("bad \"v\""), "{\"ok\":false,\"error\":\"bad \\\"v\\\"\"}");
}

TEST(ControlProtocol, ReplyReaders) {
  const std::string reply =
      R"({"ok":false, "nested":{"error":"inner","ok":true}, "list":[1,{"a":"b"},"]"],)"
      R"( "error":"velocity \"x\" \u00e4\n", "n":-1.5e3, "state":"mapping"})";
  EXPECT_EQ(FindJsonBool(reply, "ok"), std::optional<bool>(false));
  EXPECT_EQ(FindJsonString(reply, "error"), std::optional<std::string>("velocity \"x\" ä\n"));
  EXPECT_EQ(FindJsonString(reply, "state"), std::optional<std::string>("mapping"));
  EXPECT_EQ(FindJsonString(reply, "a"), std::nullopt);  // not top level
  EXPECT_EQ(FindJsonString(reply, "n"), std::nullopt);  // not a string
  EXPECT_EQ(FindJsonBool(reply, "state"), std::nullopt);
  EXPECT_EQ(FindJsonBool("{\"ok\":true}", "ok"), std::optional<bool>(true));
  EXPECT_EQ(FindJsonBool("not json", "ok"), std::nullopt);
  EXPECT_EQ(FindJsonBool("{\"ok\" true}", "ok"), std::nullopt);
  EXPECT_EQ(FindJsonBool("{}", "ok"), std::nullopt);
  EXPECT_EQ(FindJsonString("{\"error\":\"unterminated}", "error"), std::nullopt);
  // What the server writes reads back.
  EXPECT_EQ(FindJsonString(ControlErrorReply("a\"\\\x01z"), "error"),
            std::optional<std::string>("a\"\\\x01z"));
}

TEST(ControlProtocol, PrettyJson) {
  EXPECT_EQ(PrettyJson(R"({"ok":true,"pose":{"x":1,"y":[]},"s":"a,{b}"})"),
            "{\n  \"ok\": true,\n  \"pose\": {\n    \"x\": 1,\n    \"y\": []\n  },\n"
            "  \"s\": \"a,{b}\"\n}");
  EXPECT_EQ(PrettyJson("{\"ok\":tru"), "{\"ok\":tru");  // not JSON: unchanged
  EXPECT_EQ(PrettyJson("{} x"), "{} x");
}

}  // namespace
}  // namespace app
