// limo-mapper run --config FILE: the daemon (app/daemon.h).

#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <string>
#include <thread>

#include "app/commands.h"
#include "app/daemon.h"
#include "app/daemon_config.h"
#include "app/preflight.h"

namespace app {
namespace {

struct RunArgs {
  std::string config_path = "/etc/limo-mapper/limo-mapper.toml";
  bool check = false;
  bool print_config = false;
};

int RunDaemon(const RunArgs& args) {
  // The stop and save signals are taken by Daemon::Run() with sigtimedwait (and during
  // start-up by the watcher below); every thread inherits the mask. Blocked first, so that a
  // stop signal while the config is read waits for them instead of killing the process
  // midway. A closed control client must not kill the daemon.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  const bool serve = !args.check && !args.print_config;
  if (serve) {
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    signal(SIGPIPE, SIG_IGN);
  }
  DaemonConfig config;
  std::string error;
  if (!LoadDaemonConfig(args.config_path, &config, &error)) {
    std::fprintf(stderr, "limo-mapper run: %s\n", error.c_str());
    return kExitUsage;
  }
  if (args.print_config) {
    std::fputs(FormatDaemonConfig(config).c_str(), stdout);
    return kExitOk;
  }
  // A valid config can still not run here: more memory than allowed or present, an output
  // folder that cannot be written. Refused before the daemon reserves anything.
  if (!CheckDaemonCanRun(config, &error)) {
    std::fprintf(stderr, "limo-mapper run: %s: %s\n", args.config_path.c_str(), error.c_str());
    return kExitUsage;
  }
  if (args.check) {
    std::printf("%s: ok\n", args.config_path.c_str());
    return kExitOk;
  }

  auto daemon = std::make_unique<Daemon>(config);
  // Start-up (device bring-up, the world, every buffer) can take seconds; a stop signal then
  // is honoured within a second: the daemon is asked to stop, and if start-up has not come
  // back by then the process ends at once (every file it writes is renamed into place whole,
  // so nothing is half-written; the previous map is archived or untouched).
  std::atomic<bool> started{false};
  std::thread start_watch([&] {
    while (!started.load()) {
      timespec tick{0, 50'000'000};
      const int sig = sigtimedwait(&signals, nullptr, &tick);
      if (sig != SIGTERM && sig != SIGINT) continue;
      daemon->RequestStop();
      DaemonLog(6, "%s during start-up: stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      for (int i = 0; i < 20 && !started.load(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      if (!started.load()) {
        DaemonLog(4, "start-up did not finish within 1 s of the stop signal: exiting now");
        std::_Exit(kExitOk);
      }
    }
  });
  const bool ok = daemon->Start(&error);
  started.store(true);
  start_watch.join();
  if (!ok) {
    DaemonLog(3, "cannot start: %s", error.c_str());
    return kExitFailure;
  }
  // After a stop signal during start-up, Run() stops at once and writes what was mapped.
  return daemon->Run();
}

}  // namespace

void AddRunCommand(CLI::App& parent, int* exit_code) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = parent.add_subcommand(
      "run",
      "Run the mapper as a service: read the lidar and the chassis (real or simulated, as the "
      "config says), map, and write map.pgm/map.yaml/map.png/trajectory.txt to the output "
      "directory periodically, on request and at SIGTERM. systemd Type=notify.");
  run->add_option("--config,-c", args->config_path, "TOML config (see config/limo-mapper.toml)")
      ->capture_default_str();
  run->add_flag("--check", args->check,
                "only load and check the config (and that it can run here: memory, output "
                "folder), then exit");
  run->add_flag("--print-config", args->print_config,
                "print the config with every value (defaults filled in), then exit");
  run->callback([args, exit_code] { *exit_code = RunDaemon(*args); });
}

}  // namespace app
