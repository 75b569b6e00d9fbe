#ifndef LIMO_APP_COMMANDS_H_
#define LIMO_APP_COMMANDS_H_

// The subcommands of limo-mapper. Each Add*Command() adds one subcommand (with its own
// subcommands and options) to `parent`; its callback stores the process exit code in
// *exit_code. Only subcommands that work are added, so --help lists exactly those.

namespace CLI {
class App;
}  // namespace CLI

namespace app {

// Exit codes shared by every subcommand.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // the work failed (bad input file, device error)
inline constexpr int kExitUsage = 2;    // bad command line or config

// limo-mapper bench solvers (app/cmd_bench.cc).
void AddBenchCommand(CLI::App& parent, int* exit_code);

// limo-mapper lidar decode|capture (app/cmd_lidar.cc).
void AddLidarCommand(CLI::App& parent, int* exit_code);

// limo-mapper chassis decode (app/cmd_chassis.cc).
void AddChassisCommand(CLI::App& parent, int* exit_code);

// limo-mapper demo (app/cmd_demo.cc).
void AddDemoCommand(CLI::App& parent, int* exit_code);

// limo-mapper eval (app/cmd_eval.cc).
void AddEvalCommand(CLI::App& parent, int* exit_code);

// limo-mapper replay LOG (app/cmd_replay.cc).
void AddReplayCommand(CLI::App& parent, int* exit_code);

// limo-mapper run --config FILE: the daemon (app/cmd_run.cc).
void AddRunCommand(CLI::App& parent, int* exit_code);

// limo-mapper ctl COMMAND [ARGS] (app/cmd_ctl.cc).
void AddCtlCommand(CLI::App& parent, int* exit_code);

// limo-mapper teleop (app/cmd_teleop.cc).
void AddTeleopCommand(CLI::App& parent, int* exit_code);

}  // namespace app

#endif  // LIMO_APP_COMMANDS_H_
