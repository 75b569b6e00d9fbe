// limo-mapper: the command line and the daemon.

#include <CLI/CLI.hpp>
#include <cstdio>

#include "app/commands.h"

#ifndef LIMO_VERSION
#define LIMO_VERSION "unknown"
#endif

int main(int argc, char** argv) {
  CLI::App cli{"limo-mapper: real-time 2D lidar mapping for the AgileX LIMO", "limo-mapper"};
  cli.set_version_flag("--version", LIMO_VERSION);
  cli.require_subcommand(0, 1);
  int exit_code = app::kExitOk;
  app::AddBenchCommand(cli, &exit_code);
  app::AddLidarCommand(cli, &exit_code);
  app::AddChassisCommand(cli, &exit_code);
  app::AddDemoCommand(cli, &exit_code);
  app::AddEvalCommand(cli, &exit_code);
  app::AddReplayCommand(cli, &exit_code);
  app::AddRunCommand(cli, &exit_code);
  app::AddCtlCommand(cli, &exit_code);
  app::AddTeleopCommand(cli, &exit_code);

  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = cli.exit(e);
    return code == 0 ? app::kExitOk : app::kExitUsage;
  }
  if (cli.get_subcommands().empty()) {
    std::fputs(cli.help().c_str(), stdout);
  }
  return exit_code;
}
