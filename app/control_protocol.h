#ifndef LIMO_APP_CONTROL_PROTOCOL_H_
#define LIMO_APP_CONTROL_PROTOCOL_H_

// The control socket's protocol: one text line per request, one JSON object per reply line.
//
// Requests (case-sensitive; blanks around and between the words are fine):
//   status | save-map | new-map | stop | resume | velocity V W   (V m/s, W rad/s, finite)
// `stop` latches: the robot holds still and velocity requests are refused until `resume`
// (teleop sends it when it starts), as a robot's e-stop does.
// Replies: {"ok":true, ...} or {"ok":false,"error":"<what, naming the bad value>"}.
// A request line is at most kMaxControlLineBytes bytes before its newline and is UTF-8
// text without control characters (a tab counts as a blank).
//
// ParseControlRequest, JsonEscape and the reply readers are pure functions, safe on any
// thread. Allocates: the error and escaped strings they return.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace app {

inline constexpr std::size_t kMaxControlLineBytes = 256;

struct ControlRequest {
  enum class Kind : uint8_t { kStatus, kSaveMap, kNewMap, kVelocity, kStop, kResume };
  Kind kind = Kind::kStatus;
  double linear_mps = 0.0;     // kVelocity only
  double angular_radps = 0.0;  // kVelocity only, counter-clockwise positive
};

// The request's word as it is written on the wire ("save-map", ...).
std::string_view ControlRequestName(ControlRequest::Kind kind);

// True when the line holds only blanks (space, tab, carriage return): the server ignores it.
bool IsBlankControlLine(std::string_view line);

// Parses one request line (without its newline). False and *error (the reply's error text,
// naming the bad value) for a malformed line: empty, not UTF-8, control bytes, longer than
// kMaxControlLineBytes, an unknown command, wrong arguments.
[[nodiscard]] bool ParseControlRequest(std::string_view line, ControlRequest* request,
                                       std::string* error);

// The bytes of `text` as the inside of a JSON string: quotes, backslashes and control
// characters escaped; bytes that are not UTF-8 become U+FFFD, so the result is always valid.
std::string JsonEscape(std::string_view text);

// {"ok":false,"error":"<escaped error>"}
std::string ControlErrorReply(std::string_view error);

// Readers for reply objects (clients: ctl, teleop, tests). They look at the top-level members
// of one JSON object only and return nullopt when the text is not an object, the key is
// absent or its value has another type.
std::optional<bool> FindJsonBool(std::string_view json, std::string_view key);
std::optional<std::string> FindJsonString(std::string_view json, std::string_view key);

// The object re-indented two spaces a level, one member a line (for people to read). Text
// that is not well-formed JSON comes back unchanged.
std::string PrettyJson(std::string_view json);

// The interface the daemon implements. Handle() returns the whole reply object without the
// newline, e.g. {"ok":true,"state":"mapping",...}. Requests for which Slow() is true (those
// that wait on disk: save-map, new-map) are handled on the control server's worker thread,
// one at a time, so that they never hold up other clients; every other request on the
// server's thread. Handle() must therefore be safe from both threads.
class ControlHandler {
 public:
  virtual ~ControlHandler() = default;
  virtual std::string Handle(const ControlRequest& request) = 0;
  virtual bool Slow(const ControlRequest& request) const {
    return request.kind == ControlRequest::Kind::kSaveMap ||
           request.kind == ControlRequest::Kind::kNewMap;
  }
};

}  // namespace app

#endif  // LIMO_APP_CONTROL_PROTOCOL_H_
