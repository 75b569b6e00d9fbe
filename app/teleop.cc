#include "app/teleop.h"

#include <cstdio>

namespace app {

TeleopKey TeleopKeyDecoder::Plain(char byte) const {
  switch (byte) {
    case 'w':
    case 'W':
      return TeleopKey::kForward;
    case 's':
    case 'S':
      return TeleopKey::kBack;
    case 'a':
    case 'A':
      return TeleopKey::kLeft;
    case 'd':
    case 'D':
      return TeleopKey::kRight;
    case ' ':
    case 'x':
    case 'X':
      return TeleopKey::kStop;
    case 'q':
    case 'Q':
    case 0x03:  // Ctrl-C (raw mode delivers it as a byte)
    case 0x04:  // Ctrl-D
      return TeleopKey::kQuit;
    default:
      return TeleopKey::kNone;
  }
}

namespace {

TeleopKey Arrow(char final_byte) {
  switch (final_byte) {
    case 'A':
      return TeleopKey::kForward;
    case 'B':
      return TeleopKey::kBack;
    case 'C':
      return TeleopKey::kRight;
    case 'D':
      return TeleopKey::kLeft;
    default:
      return TeleopKey::kNone;
  }
}

}  // namespace

TeleopKey TeleopKeyDecoder::Feed(char byte) {
  const auto b = static_cast<unsigned char>(byte);
  switch (state_) {
    case State::kGround:
      if (b == 0x1B) {
        state_ = State::kEscape;
        return TeleopKey::kNone;
      }
      return Plain(byte);
    case State::kEscape:
      if (b == '[') {
        state_ = State::kCsi;
        parameter_bytes_ = 0;
        return TeleopKey::kNone;
      }
      if (b == 'O') {
        state_ = State::kSs3;
        return TeleopKey::kNone;
      }
      if (b == 0x1B) return TeleopKey::kNone;  // ESC ESC: the first one was alone
      state_ = State::kGround;                 // ESC x (Alt-x): the key itself
      return Plain(byte);
    case State::kSs3:
      state_ = State::kGround;
      return Arrow(byte);
    case State::kCsi:
      if (b >= 0x40 && b <= 0x7E) {  // the final byte ends every CSI sequence
        state_ = State::kGround;
        return Arrow(byte);
      }
      if (b == 0x1B) {  // a new sequence starts inside the broken one
        state_ = State::kEscape;
        return TeleopKey::kNone;
      }
      if (b < 0x20 || b > 0x3F || ++parameter_bytes_ > kMaxSequenceParameterBytes) {
        state_ = State::kGround;  // not a sequence after all: the byte counts on its own
        return Plain(byte);
      }
      return TeleopKey::kNone;
  }
  return TeleopKey::kNone;
}

TeleopCommand ApplyTeleopKey(const TeleopCommand& command, TeleopKey key,
                             const TeleopSpeeds& speeds) {
  TeleopCommand next = command;
  switch (key) {
    case TeleopKey::kForward:
      next = {speeds.linear_mps, 0.0};
      break;
    case TeleopKey::kBack:
      next = {-speeds.linear_mps, 0.0};
      break;
    case TeleopKey::kLeft:
      next.angular_radps = speeds.angular_radps;
      break;
    case TeleopKey::kRight:
      next.angular_radps = -speeds.angular_radps;
      break;
    case TeleopKey::kStop:
      next = {0.0, 0.0};
      break;
    case TeleopKey::kNone:
    case TeleopKey::kQuit:
      break;
  }
  return next;
}

std::string TeleopVelocityLine(const TeleopCommand& command) {
  char buf[80];
  std::snprintf(buf, sizeof(buf), "velocity %.4f %.4f", command.linear_mps + 0.0,
                command.angular_radps + 0.0);
  return buf;
}

}  // namespace app
