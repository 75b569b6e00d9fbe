#ifndef LIMO_APP_MAP_WRITER_H_
#define LIMO_APP_MAP_WRITER_H_

// app::MapWriter: the daemon's map-writer thread. Every `period_ns` (0: never on its own),
// on RequestSave() (the control socket's save-map, the button) and on SaveNow() (the final
// map at SIGTERM, before new-map) it takes a snapshot from the SLAM loop, renders the
// submaps into one occupancy grid and writes, in the output directory:
//   map.pgm + map.yaml (ROS map_server), map.png (when `png`), trajectory.txt, and
//   truth.txt (the simulated robot's true poses, world frame) when there are any.
// With global SLAM it also judges the map against the graph's nodes (the map verdict,
// core/map_verdict_2d.h), for `ctl status` and the save-map reply.
// Every file goes to a temporary name, is flushed and renamed (app/map_files.h), so a reader
// sees the previous file or the new one, and a SIGKILL or a power cut during a write leaves
// the previous map whole. Failures (a full disk) are counted, logged and reported in
// status(); the next save tries again.
//
// Threads: its own; RequestSave(), WaitForSave(), status() from any thread; SaveNow() from
// one thread while the writer thread is stopped or running (saves are serialised).
// Allocates: freely, on its own thread (snapshots, images): never in the SLAM loop.

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "app/slam_loop.h"
#include "hal/clock.h"

namespace app {

struct MapWriterOptions {
  std::string directory;
  int64_t period_ns = 30'000'000'000;
  bool png = true;
};

struct MapWriterStatus {
  uint64_t saves = 0;
  uint64_t failures = 0;
  int64_t last_save_ns = 0;  // clock time of the last successful save, 0 if none
  double last_save_ms = 0.0;
  uint64_t last_pose_count = 0;
  int last_width = 0;
  int last_height = 0;
  std::string last_error;  // of the last failed save, empty after a success
  // The map verdict of the last successful save (app/map_verdict.h) as a JSON object, or
  // "null" when it could not be judged (no global SLAM keeps the scans' points, or no map).
  std::string last_verdict_json = "null";
};

class MapWriter {
 public:
  MapWriter(const MapWriterOptions& options, SlamLoop& loop, hal::Clock& clock);
  ~MapWriter();
  MapWriter(const MapWriter&) = delete;
  MapWriter& operator=(const MapWriter&) = delete;

  void Start();
  void Stop();
  // Asks the thread for a save; returns a ticket for WaitForSave().
  uint64_t RequestSave();
  // Waits until the save of `ticket` is done; true when it succeeded (false on failure or
  // timeout, with *error).
  bool WaitForSave(uint64_t ticket, int64_t timeout_ns, std::string* error);
  // Saves on the calling thread.
  bool SaveNow(std::string* error);
  // Saves on the calling thread, then runs `then` while no other save can start, and forgets
  // the snapshot (new-map: the files saved are archived and the SLAM loop starts afresh before
  // the next save). `then` is not run when the save fails; its result is returned otherwise.
  bool SaveThen(const std::function<bool(std::string*)>& then, std::string* error);
  [[nodiscard]] MapWriterStatus status() const;
  // Forgets the snapshot (after SlamLoop::NewMap(), the next save starts from nothing).
  void Reset();

 private:
  void Run();
  bool SaveLocked(std::string* error);

  const MapWriterOptions options_;
  SlamLoop& loop_;
  hal::Clock& clock_;

  std::mutex save_mutex_;  // one save at a time; guards snapshot_
  SlamSnapshot snapshot_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  uint64_t requested_ = 0;  // tickets handed out
  uint64_t done_ = 0;       // tickets served
  bool last_ok_ = false;
  bool stop_ = false;
  MapWriterStatus status_;
  std::thread thread_;
};

}  // namespace app

#endif  // LIMO_APP_MAP_WRITER_H_
