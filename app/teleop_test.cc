// Teleop's key decoding (escape sequences split anywhere) and its commands.

#include "app/teleop.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace app {
namespace {

using Key = TeleopKey;

std::vector<Key> Decode(TeleopKeyDecoder& decoder, std::string_view bytes) {
  std::vector<Key> keys;
  for (char c : bytes) {
    const Key k = decoder.Feed(c);
    if (k != Key::kNone) keys.push_back(k);
  }
  return keys;
}

std::vector<Key> Decode(std::string_view bytes) {
  TeleopKeyDecoder decoder;
  return Decode(decoder, bytes);
}

TEST(TeleopKeys, Letters) {
  EXPECT_EQ(Decode("wsadWSAD"),
            (std::vector<Key>{Key::kForward, Key::kBack, Key::kLeft, Key::kRight, Key::kForward,
                              Key::kBack, Key::kLeft, Key::kRight}));
  EXPECT_EQ(Decode(" xX"), (std::vector<Key>{Key::kStop, Key::kStop, Key::kStop}));
  EXPECT_EQ(Decode("qQ\x03\x04"),
            (std::vector<Key>{Key::kQuit, Key::kQuit, Key::kQuit, Key::kQuit}));
  EXPECT_TRUE(Decode("zj1\n\r\t\x7f").empty());
}

TEST(TeleopKeys, ArrowsInBothForms) {
  EXPECT_EQ(Decode("\x1b[A\x1b[B\x1b[C\x1b[D"),
            (std::vector<Key>{Key::kForward, Key::kBack, Key::kRight, Key::kLeft}));
  EXPECT_EQ(Decode("\x1bOA\x1bOB\x1bOC\x1bOD"),
            (std::vector<Key>{Key::kForward, Key::kBack, Key::kRight, Key::kLeft}));
  // With modifiers (Ctrl-up is ESC [ 1 ; 5 A).
  EXPECT_EQ(Decode("\x1b[1;5A\x1b[1;2D"), (std::vector<Key>{Key::kForward, Key::kLeft}));
  // Other sequences (Home, F5, Delete) mean nothing and do not swallow what follows.
  EXPECT_EQ(Decode("\x1b[H\x1b[15~\x1b[3~w"), (std::vector<Key>{Key::kForward}));
  // The letters inside a sequence are not keys: ESC [ D is left, not "d".
  EXPECT_EQ(Decode("\x1b[D"), (std::vector<Key>{Key::kLeft}));
}

TEST(TeleopKeys, SequencesSplitAtEveryByteBoundary) {
  const std::string stream = "w\x1b[Aa\x1bOB \x1b[1;5Cq";
  const std::vector<Key> whole = Decode(stream);
  ASSERT_EQ(whole, (std::vector<Key>{Key::kForward, Key::kForward, Key::kLeft, Key::kBack,
                                     Key::kStop, Key::kRight, Key::kQuit}));
  for (std::size_t cut = 0; cut <= stream.size(); ++cut) {
    TeleopKeyDecoder decoder;
    std::vector<Key> keys = Decode(decoder, std::string_view(stream).substr(0, cut));
    const std::vector<Key> rest = Decode(decoder, std::string_view(stream).substr(cut));
    keys.insert(keys.end(), rest.begin(), rest.end());
    EXPECT_EQ(keys, whole) << "cut at " << cut;
  }
}

TEST(TeleopKeys, LoneEscapeAndBrokenSequences) {
  TeleopKeyDecoder decoder;
  EXPECT_EQ(decoder.Feed('\x1b'), Key::kNone);
  EXPECT_TRUE(decoder.pending());
  decoder.Flush();  // nothing came after it in time
  EXPECT_FALSE(decoder.pending());
  EXPECT_EQ(decoder.Feed('A'), Key::kLeft);  // a plain 'A' again, not an arrow
  // ESC then a letter (Alt-w): the letter.
  EXPECT_EQ(Decode("\x1bw"), (std::vector<Key>{Key::kForward}));
  // ESC ESC [ A: the first ESC was alone.
  EXPECT_EQ(Decode("\x1b\x1b[A"), (std::vector<Key>{Key::kForward}));
  // A control byte breaks a CSI sequence and counts as itself.
  EXPECT_EQ(Decode("\x1b[1\x03"), (std::vector<Key>{Key::kQuit}));
  // An endless parameter run is dropped after its bound; what follows decodes.
  TeleopKeyDecoder bounded;
  Decode(bounded, "\x1b[" + std::string(TeleopKeyDecoder::kMaxSequenceParameterBytes, '1'));
  EXPECT_TRUE(bounded.pending());
  EXPECT_EQ(bounded.Feed('1'), Key::kNone);
  EXPECT_FALSE(bounded.pending());
  EXPECT_EQ(bounded.Feed('s'), Key::kBack);
}

TEST(TeleopCommands, KeysSetTheCommand) {
  const TeleopSpeeds speeds{0.4, 1.5};
  TeleopCommand c;
  c = ApplyTeleopKey(c, Key::kForward, speeds);
  EXPECT_DOUBLE_EQ(c.linear_mps, 0.4);
  EXPECT_DOUBLE_EQ(c.angular_radps, 0.0);
  c = ApplyTeleopKey(c, Key::kLeft, speeds);  // an arc to the left
  EXPECT_DOUBLE_EQ(c.linear_mps, 0.4);
  EXPECT_DOUBLE_EQ(c.angular_radps, 1.5);
  c = ApplyTeleopKey(c, Key::kRight, speeds);
  EXPECT_DOUBLE_EQ(c.angular_radps, -1.5);
  c = ApplyTeleopKey(c, Key::kForward, speeds);  // straight again
  EXPECT_DOUBLE_EQ(c.angular_radps, 0.0);
  c = ApplyTeleopKey(c, Key::kBack, speeds);
  EXPECT_DOUBLE_EQ(c.linear_mps, -0.4);
  c = ApplyTeleopKey(c, Key::kNone, speeds);
  c = ApplyTeleopKey(c, Key::kQuit, speeds);
  EXPECT_DOUBLE_EQ(c.linear_mps, -0.4);
  c = ApplyTeleopKey(c, Key::kStop, speeds);
  EXPECT_DOUBLE_EQ(c.linear_mps, 0.0);
  EXPECT_DOUBLE_EQ(c.angular_radps, 0.0);
  c = ApplyTeleopKey(c, Key::kRight, speeds);  // on the spot
  EXPECT_DOUBLE_EQ(c.linear_mps, 0.0);
  EXPECT_DOUBLE_EQ(c.angular_radps, -1.5);
}

TEST(TeleopCommands, VelocityLine) {
  EXPECT_EQ(TeleopVelocityLine({0.3, -1.0}), "velocity 0.3000 -1.0000");
  EXPECT_EQ(TeleopVelocityLine({-0.0, 0.0}), "velocity 0.0000 0.0000");
}

}  // namespace
}  // namespace app
