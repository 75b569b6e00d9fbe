#ifndef LIMO_APP_SIM_ROBOT_H_
#define LIMO_APP_SIM_ROBOT_H_

// app::SimRobot: the simulated LIMO for `limo-mapper run`, in real time. It runs the device
// models of sim_hal/ (the T-mini Pro and the LIMO base) on a world file, on their own thread
// on hal::MonotonicClock time, and hands the daemon the host ends of their wires: the lidar's
// serial port, and the chassis as UART bridge bytes or as a CAN bus. The daemon's real
// drivers (tmini::Driver, limo::UartCanBridge, limo::Chassis) run on those ports as they do
// on the robot, with blocking reads and timeouts.
//
//   model thread, every step_ns of real time:
//     sim::LimoBaseModel::Step(t)  (commands in, physics, frames out on its wire)
//     truth ring <- start pose o base truth at t
//     sim::TminiProModel::AdvanceTo(t)  (commands in, packets whose last sample is due by t
//                                        out, ray-cast at truth(sample time) o mounting)
//
// Time: the models run on the monotonic clock itself (the time of a sample is the real time
// it was measured), so the drivers' arrival stamps and TruePoseAt() share one clock. The
// thread sleeps until the next step (clock_nanosleep, no spinning); when it wakes late it
// runs every missed step in order and counts them in Counters::late_steps. Bytes reach the
// host end in the step after they are due (at most step_ns plus the wake-up delay late), on
// top of the lidar model's own latency_ns.
//
// When the chassis is not simulated the base model still runs, without commands, so the
// robot stands at the world's start and the lidar sees the world from there.
//
// Faults (SetLidarUnplugged, SetLidarSilent, SetChassisSilent) may be set from any thread;
// the model thread applies them at its next step. An unplug disconnects the link at once;
// the replug waits until the lidar model has seen the disconnect (it loses power).
//
// Units: metres, radians, nanoseconds of the monotonic clock.
// Threads: Create/Start/Stop and the port getters from one owning thread; TruePoseAt,
// TruePose, the fault setters and counters() from any thread; the ports as hal::SerialPort
// and hal::CanBus allow (one reader and one writer each). Ownership: owns the world, the
// models, the links and the thread; the ports stay valid as long as the SimRobot.
// Allocates: Create() (the world, the models, the links and the truth ring) and Start() (the
// thread); the model thread never.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "app/demo_sim.h"
#include "hal/can_bus.h"
#include "hal/clock.h"
#include "hal/serial_port.h"
#include "sim_hal/limo_base_model.h"
#include "sim_hal/sim_can_bus.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/tmini_pro_model.h"
#include "sim_hal/world_2d.h"
#include "sim_hal/world_file.h"

namespace app {

struct SimRobotOptions {
  std::string world_path;  // a world file (start pose required; waypoints ignored)
  bool simulate_lidar = true;
  bool simulate_chassis = true;
  bool chassis_uart = true;  // true: the base behind the UART bridge bytes; false: a CAN bus
  sim::LimoBaseModelOptions base = DefaultDemoBaseOptions();
  sim::TminiProModelOptions lidar = DefaultDemoLidarOptions();  // its mounting too
  int64_t step_ns = 1'000'000;  // model step, real time: 0.1 .. 10 ms
  uint64_t seed = 1;            // mixed into the models' and the links' seeds
};

class SimRobot {
 public:
  // Seconds of truth TruePoseAt() looks back at least.
  static constexpr double kHistorySeconds = 12.0;

  // Loads the world and builds the models; nullptr and *error naming the file and line (or
  // the bad option) when it cannot.
  [[nodiscard]] static std::unique_ptr<SimRobot> Create(const SimRobotOptions& options,
                                                        std::string* error);
  ~SimRobot();  // Stop()
  SimRobot(const SimRobot&) = delete;
  SimRobot& operator=(const SimRobot&) = delete;

  // Starts the model thread on hal::MonotonicClock time; false and *error when it runs already
  // or ran before.
  [[nodiscard]] bool Start(std::string* error);
  void Stop();

  // Host ends for the daemon's drivers (nullptr for a device that is not simulated). The
  // serial ports open with any path at 230400 (lidar) or 460800 (UART bridge) baud.
  hal::SerialPort* lidar_port();
  hal::SerialPort* chassis_uart_port();
  hal::CanBus* chassis_can_bus();

  // The true pose of the base (tracking frame) in the world at `time_ns` of the monotonic
  // clock, interpolated between steps, from the last >= kHistorySeconds; false outside.
  [[nodiscard]] bool TruePoseAt(int64_t time_ns, sim::Pose2D* pose) const;
  [[nodiscard]] sim::Pose2D TruePose() const;  // the latest (the start pose before Start())
  [[nodiscard]] const sim::WorldFile& world() const { return world_; }

  // Faults. Unplug (true) pulls the lidar's USB cable: the host end reports kDisconnected and
  // the lidar loses power; false plugs it back in (the driver reopens and brings it up).
  void SetLidarUnplugged(bool unplugged);
  // true: the lidar stops sending packets but stays connected; the driver's restart (a start
  // command) or false resumes them.
  void SetLidarSilent(bool silent);
  // true: the base sends no frames and ignores commands (its physics runs on); false resumes.
  void SetChassisSilent(bool silent);

  struct Counters {
    uint64_t steps;           // model steps run
    uint64_t late_steps;      // steps run more than one step after their time
    uint64_t lidar_bytes;     // bytes the lidar wrote towards the host
    uint64_t chassis_frames;  // frames the base sent
  };
  [[nodiscard]] Counters counters() const;

 private:
  // The base truth over time: a ring of (time, pose) filled by the model thread.
  class TruthRing final : public sim::Trajectory2D {
   public:
    explicit TruthRing(std::size_t capacity) : times_(capacity), poses_(capacity) {}
    // Model thread only.
    void Add(int64_t time_ns, const sim::Pose2D& pose);
    // The model's trajectory (model thread only, no lock): clamped outside the ring.
    [[nodiscard]] sim::Pose2D PoseAt(int64_t time_ns) const override;
    // Any thread.
    [[nodiscard]] bool Lookup(int64_t time_ns, sim::Pose2D* pose) const;
    [[nodiscard]] bool Latest(sim::Pose2D* pose) const;

   private:
    // With the entries stable (the lock held, or on the model thread).
    [[nodiscard]] bool Interpolate(int64_t time_ns, bool clamp, sim::Pose2D* pose) const;

    mutable std::mutex mutex_;  // guards writes against other threads' reads
    std::vector<int64_t> times_;
    std::vector<sim::Pose2D> poses_;
    std::size_t head_ = 0;  // index of the oldest entry
    std::size_t size_ = 0;
  };

  SimRobot(const SimRobotOptions& options, sim::WorldFile world);
  void Run();
  void StepOnce(int64_t now_ns);
  void ApplyLidarFaults(int64_t now_ns);

  const SimRobotOptions options_;
  const sim::WorldFile world_;
  hal::MonotonicClock clock_;
  TruthRing truth_;

  // mutable: the link's endpoint getters are not const (every member is thread-safe).
  mutable sim::SimSerialLink lidar_link_;
  std::unique_ptr<sim::TminiProModel> lidar_;
  sim::SimSerialLink chassis_link_;
  sim::SimCanBus bus_;
  sim::SimCanEndpoint* base_end_ = nullptr;
  sim::SimCanEndpoint* host_end_ = nullptr;
  std::unique_ptr<sim::LimoBaseModel> base_;

  std::thread thread_;
  std::atomic<bool> running_{false};
  bool started_ = false;
  std::atomic<uint64_t> steps_{0};
  std::atomic<uint64_t> late_steps_{0};

  // Fault requests (any thread) and their state on the model thread.
  std::atomic<bool> lidar_unplug_wanted_{false};
  std::atomic<bool> lidar_silent_wanted_{false};
  bool lidar_silent_applied_ = false;
  int lidar_unplugged_steps_ = 0;  // steps that saw the link unplugged after the model ran
};

}  // namespace app

#endif  // LIMO_APP_SIM_ROBOT_H_
