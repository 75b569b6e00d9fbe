#ifndef LIMO_APP_PREFLIGHT_H_
#define LIMO_APP_PREFLIGHT_H_

// Checks that a valid DaemonConfig can also run on this machine, for `limo-mapper run
// --check` and before the daemon is built (a config can be valid key by key and still ask
// for more memory than there is, or name an output folder that cannot be written).
//
// Memory: the daemon reserves its storage at start-up from the capacities (DESIGN.md: no
// allocation in the loop), so what it reserves is known before it starts; a capacity too large
// for the machine used to end in std::bad_alloc there. EstimateDaemonMemory adds up what the
// constructors reserve:
//   * pose graph (when pose_graph.enabled): node points (max_num_nodes x max_points_per_node
//     x 8 bytes), node slots, constraints (max_num_constraints + 4 x max_num_nodes, with the
//     optimizer's copy) and the hand-over slots (one full submap grid of cells each);
//   * local SLAM: the three full submap grids (10 bytes a cell: cells, float mirror, update
//     list) and the pool of finished submaps (max_num_finished_submaps full grids of 2-byte
//     cells);
//   * the trajectory (output.max_trajectory_poses entries with their times and, with a
//     simulated device, the ground truth; twice, for the map snapshot's copy) and the lidar
//     queue.
// Not counted: what grows while mapping, bounded by the area mapped rather than by a key (the
// pose graph's loop-closure grids of finished submaps, the map snapshot's copy of the held
// submaps, the map image), and what is small (threads' stacks, the control socket).
// CheckDaemonCanRun refuses a total over realtime.memory_budget_mib or over the machine's
// physical memory, naming the three largest consumers and their keys.
//
// Output folder: created if missing (as the daemon does), then a probe file
// ".limo-mapper-probe-<pid>" is created (O_CREAT | O_EXCL | O_NOFOLLOW) and removed.
//
// Errors: one line each, "output.directory: /x is not writable: Permission denied", "needs
// 17.2 GiB: pose_graph.max_num_nodes x max_points_per_node = 2097152 x 1024 points = 16 GiB;
// ...; over realtime.memory_budget_mib = 4096". No exception escapes.
//
// Threads: any. Allocates: freely (configure phase only).

#include <cstdint>
#include <string>
#include <vector>

#include "app/daemon_config.h"

namespace app {

struct MemoryItem {
  std::string what;  // the keys and their values: "output.max_trajectory_poses = 1000000 poses"
  uint64_t bytes = 0;
};

struct MemoryEstimate {
  uint64_t total_bytes = 0;
  std::vector<MemoryItem> items;  // largest first
};

// The storage the config's capacities reserve or may grow to (see above).
[[nodiscard]] MemoryEstimate EstimateDaemonMemory(const DaemonConfig& config);

// "512 bytes", "1.5 KiB", "16 GiB", "17.2 GiB" (binary units, one decimal at most).
[[nodiscard]] std::string FormatBytes(uint64_t bytes);

// The machine's physical memory (sysconf), 0 when unknown.
[[nodiscard]] uint64_t PhysicalMemoryBytes();

// The memory rule alone, against `physical_bytes` (0: not checked).
[[nodiscard]] bool CheckDaemonMemory(const DaemonConfig& config, uint64_t physical_bytes,
                                     std::string* error);

// For the offline tools (replay): the memory the SLAM options' capacities reserve, against the
// machine's physical memory only (a recording's header is untrusted text: a capacity in it must
// give this message, not std::bad_alloc).
[[nodiscard]] bool CheckSlamMemory(const core::LocalSlamOptions2D& slam,
                                   const core::PoseGraphOptions2D& pose_graph, std::string* error);

// The output folder rule alone: `directory` exists or is created, and a file can be created in
// it.
[[nodiscard]] bool CheckOutputDirectory(const std::string& directory, std::string* error);

// Every rule above (memory against PhysicalMemoryBytes(), then the output folder). False with
// *error (one problem per line).
[[nodiscard]] bool CheckDaemonCanRun(const DaemonConfig& config, std::string* error);

}  // namespace app

#endif  // LIMO_APP_PREFLIGHT_H_
