#ifndef LIMO_APP_TELEOP_H_
#define LIMO_APP_TELEOP_H_

// The pure part of `limo-mapper teleop`: terminal bytes to keys (escape sequences may arrive
// split across reads), keys to a velocity command, the command to its request line.
//
// Keys: w or up: forward (straight); s or down: backward (straight); a or left: turn left;
// d or right: turn right (a turn keeps the linear speed, so w then a drives an arc and a
// alone turns on the spot); space or x: stop; q, Ctrl-C or Ctrl-D: quit. Letters in either
// case. Arrows as CSI (ESC [ A, with or without parameters such as ESC [ 1 ; 5 A) or SS3
// (ESC O A) sequences.
//
// Threads: any (no shared state). Allocates: TeleopVelocityLine() returns a string.

#include <cstdint>
#include <string>

namespace app {

enum class TeleopKey : uint8_t { kNone, kForward, kBack, kLeft, kRight, kStop, kQuit };

// TeleopKeyDecoder: a byte-at-a-time decoder with its escape-sequence state. A lone ESC (no
// byte after it within a short time) is dropped by calling Flush(). Allocates: never.
class TeleopKeyDecoder {
 public:
  static constexpr int kMaxSequenceParameterBytes = 16;  // longer CSI sequences are dropped

  // The key that `byte` completes, or kNone (inside a sequence, or a byte without meaning).
  TeleopKey Feed(char byte);
  // Forgets a sequence that was started and not finished.
  void Flush() { state_ = State::kGround; }
  // True inside an unfinished escape sequence.
  bool pending() const { return state_ != State::kGround; }

 private:
  enum class State : uint8_t { kGround, kEscape, kCsi, kSs3 };
  TeleopKey Plain(char byte) const;
  State state_ = State::kGround;
  int parameter_bytes_ = 0;
};

struct TeleopSpeeds {
  double linear_mps = 0.3;     // forward and backward speed
  double angular_radps = 1.0;  // turn rate
};

struct TeleopCommand {
  double linear_mps = 0.0;
  double angular_radps = 0.0;  // counter-clockwise (left) positive
};

// The command after `key`; kNone and kQuit leave it unchanged.
TeleopCommand ApplyTeleopKey(const TeleopCommand& command, TeleopKey key,
                             const TeleopSpeeds& speeds);

// The request line for the command: "velocity <V> <W>".
std::string TeleopVelocityLine(const TeleopCommand& command);

}  // namespace app

#endif  // LIMO_APP_TELEOP_H_
