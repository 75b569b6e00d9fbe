// limo-mapper teleop: drive the robot from a terminal through the daemon's control socket.
// Keys (app/teleop.h) set the command; `velocity V W` goes out at 20 Hz for as long as it
// runs, so the chassis deadman stops the robot whenever it stops sending, for any reason.
// The terminal is in raw mode while it runs and restored on every way out (q, Ctrl-C,
// SIGTERM, SIGHUP, errors); when stdin is not a terminal it reads the same key bytes from
// stdin as they are and quits at end of input. Every way out sends `stop` first.

#include <poll.h>
#include <signal.h>
#include <termios.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "app/commands.h"
#include "app/control_protocol.h"
#include "app/control_socket.h"
#include "app/teleop.h"

namespace app {
namespace {

constexpr int64_t kSendPeriodNs = 50'000'000;       // 20 Hz
constexpr int64_t kReplyTimeoutNs = 1'000'000'000;  // longer: the daemon is gone
constexpr int64_t kLoneEscapeNs = 50'000'000;       // an ESC with nothing after it
constexpr int64_t kConnectTimeoutNs = 2'000'000'000;

volatile sig_atomic_t g_signal = 0;
void OnSignal(int signal_number) { g_signal = signal_number; }

struct TeleopArgs {
  std::string socket = kDefaultControlSocketPath;
  double linear_mps = 0.3;
  double angular_radps = 1.0;
};

// Raw mode on the terminal for as long as it lives.
class RawTerminal {
 public:
  ~RawTerminal() { Restore(); }
  bool Enter(int fd, std::string* error) {
    if (tcgetattr(fd, &saved_) != 0) {
      *error = std::string("cannot read the terminal settings: ") + std::strerror(errno);
      return false;
    }
    termios raw = saved_;
    cfmakeraw(&raw);
    raw.c_oflag |= OPOST;  // keep "\n" -> "\r\n" for anything printed
    raw.c_cc[VMIN] = 1;
    raw.c_cc[VTIME] = 0;
    if (tcsetattr(fd, TCSAFLUSH, &raw) != 0) {
      *error = std::string("cannot set raw mode: ") + std::strerror(errno);
      return false;
    }
    fd_ = fd;
    return true;
  }
  void Restore() {
    if (fd_ >= 0) tcsetattr(fd_, TCSAFLUSH, &saved_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
  termios saved_{};
};

// The one status line on stderr: rewritten in place on a terminal, printed when it changes
// otherwise.
class StatusLine {
 public:
  StatusLine() : tty_(isatty(STDERR_FILENO) != 0) {}
  void Show(const std::string& text) {
    if (text == last_) return;
    last_ = text;
    if (tty_) {
      std::fprintf(stderr, "\r%s\033[K", text.c_str());
    } else {
      std::fprintf(stderr, "%s\n", text.c_str());
    }
    std::fflush(stderr);
  }
  void End() {
    if (tty_ && !last_.empty()) std::fputs("\r\n", stderr);
    last_.clear();
  }

 private:
  bool tty_;
  std::string last_;
};

std::string StatusText(const TeleopCommand& command, const std::string& daemon) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "teleop: v %+.2f m/s  w %+.2f rad/s  daemon: %s",
                command.linear_mps + 0.0, command.angular_radps + 0.0, daemon.c_str());
  return buf;
}

// What the status line says about a reply.
std::string DaemonText(const std::string& reply) {
  if (FindJsonBool(reply, "ok") == std::optional<bool>(true)) {
    return FindJsonString(reply, "state").value_or("ok");
  }
  return "refused: " + FindJsonString(reply, "error").value_or(reply);
}

void InstallSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;  // no SA_RESTART: poll() returns EINTR and the loop sees the signal
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGHUP, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

int RunTeleopCommand(const TeleopArgs& args) {
  if (!(std::isfinite(args.linear_mps) && args.linear_mps > 0.0 && args.linear_mps <= 5.0)) {
    std::fprintf(stderr, "limo-mapper teleop: --linear %g is not in (0, 5] m/s\n", args.linear_mps);
    return kExitUsage;
  }
  if (!(std::isfinite(args.angular_radps) && args.angular_radps > 0.0 &&
        args.angular_radps <= 10.0)) {
    std::fprintf(stderr, "limo-mapper teleop: --angular %g is not in (0, 10] rad/s\n",
                 args.angular_radps);
    return kExitUsage;
  }
  const TeleopSpeeds speeds{args.linear_mps, args.angular_radps};
  InstallSignalHandlers();
  ControlClient client;
  std::string error;
  if (!client.Connect(args.socket, kConnectTimeoutNs, &error)) {
    std::fprintf(stderr, "limo-mapper teleop: %s; %s\n", error.c_str(), ControlConnectHint(error));
    return kExitFailure;
  }
  RawTerminal terminal;
  if (isatty(STDIN_FILENO) != 0 && !terminal.Enter(STDIN_FILENO, &error)) {
    std::fprintf(stderr, "limo-mapper teleop: %s\n", error.c_str());
    return kExitFailure;
  }
  std::fprintf(stderr,
               "teleop on %s: w/up forward, s/down back, a/left and d/right turn, space stop, "
               "q quit\n",
               args.socket.c_str());

  StatusLine status;
  TeleopCommand command;
  TeleopKeyDecoder decoder;
  std::string daemon = "-";
  std::string reply;
  int exit_code = kExitOk;
  std::string reason;  // why it quits, when not a plain quit
  int64_t next_send_ns = ControlMonotonicNowNs();
  int64_t last_input_ns = next_send_ns;
  const auto send = [&](const std::string& line) {
    if (!client.Call(line, &reply, kReplyTimeoutNs, &error)) return false;
    daemon = DaemonText(reply);
    status.Show(StatusText(command, daemon));
    return true;
  };

  // A `stop` (ours at the last quit, or anyone's) holds the robot until `resume`.
  if (!send("resume")) {
    status.End();
    terminal.Restore();
    std::fprintf(stderr, "limo-mapper teleop: lost the daemon: %s\n", error.c_str());
    return kExitFailure;
  }
  while (true) {
    if (g_signal != 0) {
      if (g_signal != SIGINT) {
        reason = std::string("stopped by ") + (g_signal == SIGTERM ? "SIGTERM" : "SIGHUP");
        exit_code = kExitFailure;
      }
      break;
    }
    int64_t now = ControlMonotonicNowNs();
    if (now >= next_send_ns) {
      if (!send(TeleopVelocityLine(command))) {
        status.End();
        terminal.Restore();
        std::fprintf(stderr, "limo-mapper teleop: lost the daemon: %s\n", error.c_str());
        return kExitFailure;
      }
      next_send_ns += kSendPeriodNs;
      now = ControlMonotonicNowNs();
      // A late tick is made up by the next one (20 a second on average); more than a period
      // late, the schedule starts again from now instead of sending a burst.
      if (next_send_ns <= now - kSendPeriodNs) next_send_ns = now + kSendPeriodNs;
    }
    int64_t wake_ns = next_send_ns;
    if (decoder.pending()) wake_ns = std::min(wake_ns, last_input_ns + kLoneEscapeNs);
    const int timeout_ms =
        static_cast<int>(std::max<int64_t>(0, (wake_ns - now + 999'999) / 1'000'000));
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int rc = poll(&p, 1, timeout_ms);
    if (rc < 0) {
      if (errno == EINTR) continue;
      reason = std::string("poll: ") + std::strerror(errno);
      exit_code = kExitFailure;
      break;
    }
    now = ControlMonotonicNowNs();
    if (rc == 0) {
      if (decoder.pending() && now - last_input_ns >= kLoneEscapeNs) decoder.Flush();
      continue;
    }
    char bytes[64];
    const ssize_t n = read(STDIN_FILENO, bytes, sizeof(bytes));
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      reason = std::string("cannot read the keys: ") + std::strerror(errno);
      exit_code = kExitFailure;
      break;
    }
    if (n == 0) break;  // end of input: stop and quit
    last_input_ns = now;
    bool quit = false;
    const TeleopCommand before = command;
    for (ssize_t i = 0; i < n && !quit; ++i) {
      const TeleopKey key = decoder.Feed(bytes[i]);
      if (key == TeleopKey::kQuit) quit = true;
      command = ApplyTeleopKey(command, key, speeds);
    }
    if (quit) break;
    if (command.linear_mps != before.linear_mps || command.angular_radps != before.angular_radps) {
      next_send_ns = now;  // a new command goes out at once
    }
  }

  // Every way out stops the robot first (the deadman would, 250 ms later).
  command = TeleopCommand{};
  const bool stopped = send("stop");
  status.End();
  terminal.Restore();
  if (!stopped) {
    std::fprintf(stderr, "limo-mapper teleop: could not send stop: %s\n", error.c_str());
    exit_code = kExitFailure;
  }
  if (!reason.empty()) std::fprintf(stderr, "limo-mapper teleop: %s\n", reason.c_str());
  return exit_code;
}

}  // namespace

void AddTeleopCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<TeleopArgs>();
  CLI::App* teleop = parent.add_subcommand(
      "teleop", "Drive the robot from the terminal through the running daemon (20 Hz velocity)");
  teleop->footer(
      "Keys: w or up forward, s or down backward (both straight), a or left turn left, d or\n"
      "right turn right (a turn keeps the speed: w then a drives an arc), space or x stop,\n"
      "q or Ctrl-C quit. Sends `velocity V W` 20 times a second; the chassis deadman stops\n"
      "the robot 250 ms after sending stops. With stdin not a terminal, the key bytes are\n"
      "read from stdin and end of input quits. `stop` is sent on every way out. Exit status:\n"
      "0 quit, 1 the daemon went away or cannot be reached (or SIGTERM/SIGHUP), 2 bad usage.");
  teleop->add_option("--socket", args->socket, "the daemon's control socket")
      ->capture_default_str();
  teleop->add_option("--linear", args->linear_mps, "forward/backward speed, m/s")
      ->capture_default_str();
  teleop->add_option("--angular", args->angular_radps, "turn rate, rad/s")->capture_default_str();
  teleop->callback([args, exit_code] { *exit_code = RunTeleopCommand(*args); });
}

}  // namespace app
