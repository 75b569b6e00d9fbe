// limo-mapper ctl COMMAND [ARGS]: one request to the running daemon over its control socket
// (app/control_socket.h), its reply printed.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/control_protocol.h"
#include "app/control_socket.h"

namespace app {
namespace {

struct CtlArgs {
  std::string socket = kDefaultControlSocketPath;
  std::vector<std::string> command;
  bool json = false;
  double timeout_s = 5.0;
};

int RunCtlCommand(const CtlArgs& args) {
  std::string line;
  for (const std::string& word : args.command) {
    if (!line.empty()) line += ' ';
    line += word;
  }
  // The daemon would refuse a malformed request the same way; saying so here is a usage error.
  ControlRequest request;
  std::string error;
  if (!ParseControlRequest(line, &request, &error)) {
    std::fprintf(stderr, "limo-mapper ctl: %s\n", error.c_str());
    return kExitUsage;
  }
  if (!(args.timeout_s > 0.0 && args.timeout_s <= 3600.0)) {
    std::fprintf(stderr, "limo-mapper ctl: --timeout %g is not in (0, 3600] seconds\n",
                 args.timeout_s);
    return kExitUsage;
  }
  const auto timeout_ns = static_cast<int64_t>(args.timeout_s * 1e9);
  ControlClient client;
  if (!client.Connect(args.socket, timeout_ns, &error)) {
    std::fprintf(stderr, "limo-mapper ctl: %s; %s\n", error.c_str(), ControlConnectHint(error));
    return kExitFailure;
  }
  std::string reply;
  if (!client.Call(line, &reply, timeout_ns, &error)) {
    std::fprintf(stderr, "limo-mapper ctl: %s\n", error.c_str());
    return kExitFailure;
  }
  const std::optional<bool> ok = FindJsonBool(reply, "ok");
  if (args.json) {
    std::printf("%s\n", reply.c_str());
  } else if (ok == std::optional<bool>(true)) {
    std::printf("%s\n", PrettyJson(reply).c_str());
  }
  if (!ok.has_value()) {
    std::fprintf(stderr,
                 "limo-mapper ctl: the daemon's reply is not a JSON object with \"ok\": %s\n",
                 reply.c_str());
    return kExitFailure;
  }
  if (!*ok) {
    const std::optional<std::string> what = FindJsonString(reply, "error");
    std::fprintf(stderr, "limo-mapper ctl: the daemon refused '%s': %s\n", line.c_str(),
                 what.has_value() ? what->c_str() : "(no error text)");
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace

void AddCtlCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<CtlArgs>();
  CLI::App* ctl = parent.add_subcommand(
      "ctl", "Send one request to the running daemon over its control socket and print the reply");
  ctl->footer(
      "Commands:\n"
      "  status          the daemon's state, pose, rates, counters, battery, faults\n"
      "  save-map        write the map now\n"
      "  new-map         start a new map\n"
      "  velocity V W    drive at V m/s and W rad/s (the chassis deadman stops it 250 ms\n"
      "                  after the last one; use `limo-mapper teleop` to keep driving)\n"
      "  stop            stop the robot and hold it: velocity is refused until resume\n"
      "  resume          allow velocity again after stop (teleop sends it when it starts)\n"
      "Prints the reply indented (the raw JSON line with --json); an error reply goes to\n"
      "stderr. Exit status: 0 ok, 1 the daemon refused or cannot be reached, 2 bad usage.");
  ctl->add_option("--socket", args->socket, "the daemon's control socket")->capture_default_str();
  ctl->add_option("--timeout", args->timeout_s, "seconds to wait to connect and for the reply")
      ->capture_default_str();
  ctl->add_flag("--json", args->json, "print the reply as the daemon sent it (one JSON line)");
  ctl->add_option("COMMAND", args->command,
                  "status | save-map | new-map | velocity V W | stop | resume")
      ->required();
  ctl->callback([args, exit_code] { *exit_code = RunCtlCommand(*args); });
}

}  // namespace app
