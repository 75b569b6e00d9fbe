#ifndef LIMO_APP_DAEMON_H_
#define LIMO_APP_DAEMON_H_

// app::Daemon: `limo-mapper run`, the mapper as a service on the LIMO's NUC (or on the
// simulated robot, app/sim_robot.h, device by device).
//
//   lidar thread:   tmini::Driver::Poll -> SlamLoop::PushScan        (queue: lidar.queue_capacity)
//   chassis thread: limo::Chassis (50 Hz commands, deadman) -> its odometry queue
//   SLAM thread:    app::SlamLoop (LocalSlam2D in the order of app/slam_stream.h)
//   writer thread:  app::MapWriter (map files every output.map_save_period_s and on request)
//   recorder thread: raw lidar bytes and CAN frames (output.record) to sim::RawLogWriter
//   control thread: app::ControlServer (status, save-map, new-map, velocity, stop)
//   main thread:    signals (SIGTERM/SIGINT stop, SIGHUP saves), systemd notify (READY,
//                   WATCHDOG from the SLAM loop's heartbeat, STATUS), GPIO panel, faults.
//
// Faults: a lidar that goes silent or is unplugged is reported (status, log, LED) while the
// driver restarts or reopens it; mapping resumes when scans return. A silent chassis leaves
// mapping on the lidar alone, with a warning. Nothing in the loops blocks on another.
// Stop (SIGTERM): the control socket closes, the lidar stops, the chassis sends zero
// velocity, the SLAM loop finishes what is queued, the final map is written, the recording
// is flushed, then Run() returns.
//
// Memory: Start() allocates every buffer; the loops then run without allocation (the SLAM
// loop is proven so by tests/alloc_guard/daemon_alloc_test). Threads: Start() and Run()
// from the main thread; Handle() from the control thread.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "app/control_protocol.h"
#include "app/daemon_config.h"

namespace app {

class SimRobot;

class Daemon final : public ControlHandler {
 public:
  explicit Daemon(const DaemonConfig& config);
  ~Daemon() override;
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Opens and brings up the devices, starts the threads and the control socket. False with
  // *error naming the device, the path or the option that failed.
  [[nodiscard]] bool Start(std::string* error);
  // Runs until a stop signal or RequestStop(), then stops everything and writes the final
  // map. Returns the process exit code.
  int Run();
  // From any thread (and from a signal-safe context: it only stores a flag).
  void RequestStop();

  // The control socket's requests.
  std::string Handle(const ControlRequest& request) override;

  // The simulated robot when a device is simulated (tests inject faults through it), else null.
  [[nodiscard]] SimRobot* sim_robot();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Writes the message with the daemon's prefix to stderr (journald takes it from there);
// `level` is a syslog-style priority (3 error, 4 warning, 6 info), shown as "<N>" so that
// journald keeps it (SyslogLevelPrefix).
void DaemonLog(int level, const char* format, ...) __attribute__((format(printf, 2, 3)));

}  // namespace app

#endif  // LIMO_APP_DAEMON_H_
