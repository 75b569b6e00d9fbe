#include "app/daemon.h"

#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <optional>
#include <span>
#include <vector>

#include <boost/lockfree/spsc_queue.hpp>

#include "app/atomic_file.h"
#include "app/control_socket.h"
#include "app/demo_sim.h"
#include "app/gpio_panel.h"
#include "app/map_archive.h"
#include "app/map_writer.h"
#include "app/sim_robot.h"
#include "app/slam_loop.h"
#include "app/systemd_notify.h"
#include "drivers/limo_base_can/chassis.h"
#include "drivers/limo_base_can/uart_can_bridge.h"
#include "drivers/tmini_lidar/driver.h"
#include "hal/clock.h"
#include "hal/linux/gpiod_gpio.h"
#include "hal/linux/socket_can_bus.h"
#include "hal/linux/termios_serial_port.h"
#include "sim_hal/raw_log.h"

namespace app {

void DaemonLog(int level, const char* format, ...) {
  char text[1024];
  va_list args;
  va_start(args, format);
  std::vsnprintf(text, sizeof(text), format, args);
  va_end(args);
  std::fprintf(stderr, "<%d>limo-mapper: %s\n", level, text);
  std::fflush(stderr);
}

namespace {

constexpr int kLogError = 3;
constexpr int kLogWarning = 4;
constexpr int kLogInfo = 6;

constexpr int64_t kLidarPollNs = 50'000'000;
constexpr int64_t kMainTickNs = 20'000'000;
constexpr std::size_t kLidarRecordQueue = 4096;
constexpr std::size_t kCanRecordQueue = 8192;
constexpr std::size_t kMaxLidarChunk = 512;

// Sets SCHED_FIFO `priority` on the calling thread (0: leaves it). Empty on success, else a
// warning naming the thread.
std::string ApplyPriority(int priority, const char* thread_name) {
  if (priority <= 0) return {};
  sched_param param{};
  param.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc == 0) return {};
  return std::string("SCHED_FIFO priority ") + std::to_string(priority) + " for the " +
         thread_name + " thread is not permitted (" + std::strerror(rc) +
         "; needs CAP_SYS_NICE or LimitRTPRIO); it runs at normal priority";
}

std::string JsonNumber(double value) {
  if (!std::isfinite(value)) return "null";
  char text[64];
  std::snprintf(text, sizeof(text), "%.6g", value);
  return text;
}

std::string Hex64(uint64_t value) {
  char text[24];
  std::snprintf(text, sizeof(text), "%016" PRIx64, value);
  return text;
}

// One record for the recorder thread.
struct RecordItem {
  enum class Kind : uint8_t { kLidarBytes, kLidarReset, kCanReceived, kCanSent };
  Kind kind = Kind::kLidarBytes;
  uint16_t length = 0;
  int64_t time_ns = 0;
  hal::CanFrame frame;
  std::array<uint8_t, kMaxLidarChunk> bytes{};
};

using RecordQueue = boost::lockfree::spsc_queue<RecordItem>;

// Sees the lidar driver's bytes (lidar thread) and queues them for the recorder.
class LidarTap final : public tmini::ByteObserver {
 public:
  LidarTap(RecordQueue* queue, std::atomic<uint64_t>* dropped) : queue_(queue), dropped_(dropped) {}
  void OnBytes(std::span<const uint8_t> bytes, int64_t time_ns) override {
    while (!bytes.empty()) {
      const std::size_t n = std::min(bytes.size(), kMaxLidarChunk);
      item_.kind = RecordItem::Kind::kLidarBytes;
      item_.length = static_cast<uint16_t>(n);
      item_.time_ns = time_ns;
      std::memcpy(item_.bytes.data(), bytes.data(), n);
      if (!queue_->push(item_)) dropped_->fetch_add(1, std::memory_order_relaxed);
      bytes = bytes.subspan(n);
    }
  }
  void OnDecoderReset(int64_t time_ns) override {
    item_.kind = RecordItem::Kind::kLidarReset;
    item_.length = 0;
    item_.time_ns = time_ns;
    if (!queue_->push(item_)) dropped_->fetch_add(1, std::memory_order_relaxed);
  }

 private:
  RecordQueue* queue_;
  std::atomic<uint64_t>* dropped_;
  RecordItem item_;
};

// A hal::CanBus that passes everything to `inner` and queues every frame (chassis thread)
// for the recorder when recording.
class RecordingCanBus final : public hal::CanBus {
 public:
  RecordingCanBus(hal::CanBus& inner, RecordQueue* queue, std::atomic<uint64_t>* dropped)
      : inner_(inner), queue_(queue), dropped_(dropped) {}
  hal::CanStatus Send(const hal::CanFrame& frame) override {
    const hal::CanStatus s = inner_.Send(frame);
    if (s == hal::CanStatus::kOk) Queue(frame, RecordItem::Kind::kCanSent, clock_.NowNs());
    return s;
  }
  hal::CanStatus Receive(hal::CanFrame* frame, int64_t timeout_ns) override {
    const hal::CanStatus s = inner_.Receive(frame, timeout_ns);
    if (s == hal::CanStatus::kOk) {
      last_frame_ns_.store(clock_.NowNs(), std::memory_order_relaxed);
      Queue(*frame, RecordItem::Kind::kCanReceived, frame->timestamp_ns);
    }
    return s;
  }
  hal::CanStatus SetFilters(std::span<const hal::CanFilter> filters) override {
    return inner_.SetFilters(filters);
  }
  hal::CanBusState state() const override { return inner_.state(); }
  hal::CanCounters counters() const override { return inner_.counters(); }
  int64_t last_frame_ns() const { return last_frame_ns_.load(std::memory_order_relaxed); }

 private:
  void Queue(const hal::CanFrame& frame, RecordItem::Kind kind, int64_t time_ns) {
    if (queue_ == nullptr) return;
    item_.kind = kind;
    item_.length = 0;
    item_.time_ns = time_ns;
    item_.frame = frame;
    if (!queue_->push(item_)) dropped_->fetch_add(1, std::memory_order_relaxed);
  }
  hal::CanBus& inner_;
  RecordQueue* queue_;
  std::atomic<uint64_t>* dropped_;
  hal::MonotonicClock clock_;
  RecordItem item_;
  std::atomic<int64_t> last_frame_ns_{0};
};

class ChassisOdometry final : public OdometrySource {
 public:
  explicit ChassisOdometry(limo::Chassis* chassis) : chassis_(chassis) {}
  bool Pop(core::OdometrySample* sample) override { return chassis_->PopOdometry(sample); }

 private:
  limo::Chassis* chassis_;
};

class SimTruth final : public TruthSource {
 public:
  explicit SimTruth(SimRobot* robot) : robot_(robot) {}
  bool TruePoseAt(int64_t time_ns, double* x, double* y, double* theta) override {
    // A scan can be matched before the model has stepped past its last beam: wait for the
    // model's next steps (simulation only; a few milliseconds at most).
    sim::Pose2D pose;
    bool found = robot_->TruePoseAt(time_ns, &pose);
    for (int i = 0; i < 20 && !found; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      found = robot_->TruePoseAt(time_ns, &pose);
    }
    if (!found) return false;
    *x = pose.x;
    *y = pose.y;
    *theta = pose.theta;
    return true;
  }

 private:
  SimRobot* robot_;
};

enum class LidarState : uint8_t { kStarting, kScanning, kSilent, kUnplugged, kFailed };

const char* ToString(LidarState s) {
  switch (s) {
    case LidarState::kStarting:
      return "starting";
    case LidarState::kScanning:
      return "scanning";
    case LidarState::kSilent:
      return "silent";
    case LidarState::kUnplugged:
      return "unplugged";
    case LidarState::kFailed:
      return "failed";
  }
  return "unknown";
}

}  // namespace

struct Daemon::Impl {
  explicit Impl(const DaemonConfig& c) : config(c) {}

  const DaemonConfig config;
  hal::MonotonicClock clock;
  std::atomic<bool> stop_requested{false};
  std::atomic<bool> running{false};

  // Devices.
  std::unique_ptr<SimRobot> sim_robot;
  std::unique_ptr<hal::TermiosSerialPort> lidar_tty;
  hal::SerialPort* lidar_port = nullptr;
  std::unique_ptr<tmini::Driver> lidar;
  std::unique_ptr<hal::TermiosSerialPort> chassis_tty;
  std::unique_ptr<limo::UartCanBridge> bridge;
  std::unique_ptr<hal::SocketCanBus> socket_can;
  std::unique_ptr<RecordingCanBus> chassis_bus;
  std::unique_ptr<limo::Chassis> chassis;
  std::unique_ptr<ChassisOdometry> odometry_source;
  std::unique_ptr<SimTruth> truth_source;
  std::unique_ptr<hal::GpiodGpio> gpio;
  std::unique_ptr<GpioPanel> panel;

  // Pipeline and services.
  std::unique_ptr<SlamLoop> slam;
  std::unique_ptr<MapWriter> writer;
  std::unique_ptr<ControlServer> control;
  SystemdNotifier notifier;
  std::mutex map_mutex;  // new-map against the final save
  mutable std::mutex previous_mutex;
  std::string previous_map;     // where the last finished map went (archive folder)
  int64_t last_new_map_ns = 0;  // under map_mutex
  std::atomic<uint64_t> new_maps_refused{0};
  // `stop` latches: velocity requests are refused until `resume` (as a robot's e-stop).
  std::atomic<bool> motion_stopped{false};

  // Lidar thread.
  std::thread lidar_thread;
  std::atomic<LidarState> lidar_state{LidarState::kStarting};
  std::atomic<int64_t> last_scan_ns{0};
  mutable std::mutex lidar_mutex;
  tmini::DriverCounters lidar_counters;
  std::string lidar_warning;

  // Chassis thread.
  std::thread chassis_thread;
  std::atomic<bool> chassis_silent{false};

  // Recorder.
  std::unique_ptr<RecordQueue> lidar_records;
  std::unique_ptr<RecordQueue> can_records;
  std::atomic<uint64_t> records_dropped{0};
  std::unique_ptr<LidarTap> lidar_tap;
  std::thread recorder_thread;
  std::atomic<bool> recorder_stop{false};
  std::atomic<bool> recorder_new_session{false};
  mutable std::mutex recorder_mutex;
  sim::RawLogWriter recorder;
  std::string recorder_error;

  // Main loop state shown in status.
  std::atomic<double> scans_per_second{0.0};
  std::vector<std::string> warnings;  // start-up warnings (main thread; copied under mutex)
  mutable std::mutex warnings_mutex;

  bool StartDevices(std::string* error);
  bool StartRecorder(std::string* error);
  void LidarLoop();
  void ChassisLoop();
  void RecorderLoop();
  // The recorder's state read under one lock, so that the status reply's faults and its
  // recording object describe the same moment (a rotation may succeed between two reads).
  struct RecorderSnapshot {
    sim::RawLogWriterCounters counters;
    uint32_t sequence = 0;
    bool rotation_pending = false;
    std::string last_error;
    std::string recorder_error;
  };
  RecorderSnapshot SnapshotRecorder() const;
  std::string Status();
  std::string Faults(const RecorderSnapshot& rec, bool* lidar_fault, bool* degraded) const;
  std::string Faults(bool* lidar_fault, bool* degraded) const {
    return Faults(SnapshotRecorder(), lidar_fault, degraded);
  }
  std::string StatusLine() const;
  bool NewMap(std::string* error, std::string* archive);
  void Warn(const std::string& text) {
    DaemonLog(kLogWarning, "%s", text.c_str());
    std::lock_guard<std::mutex> lock(warnings_mutex);
    warnings.push_back(text);
  }
  void Shutdown();
};

bool Daemon::Impl::StartDevices(std::string* error) {
  const bool any_sim =
      config.lidar.source == DeviceSource::kSimulated ||
      (config.chassis.enabled && config.chassis.source == DeviceSource::kSimulated);
  if (any_sim) {
    SimRobotOptions sim_options;
    sim_options.world_path = config.sim.world;
    sim_options.simulate_lidar = config.lidar.source == DeviceSource::kSimulated;
    sim_options.simulate_chassis =
        config.chassis.enabled && config.chassis.source == DeviceSource::kSimulated;
    sim_options.chassis_uart = config.chassis.transport == ChassisTransport::kUart;
    sim_options.base = DefaultDemoBaseOptions();
    sim_options.lidar = DefaultDemoLidarOptions();
    sim_options.lidar.mounting = {config.slam.laser_mounting.x, config.slam.laser_mounting.y,
                                  config.slam.laser_mounting.yaw};
    sim_options.lidar.range_noise_m = config.sim.lidar_range_noise_m;
    sim_options.base.linear_slip = config.sim.wheel_slip;
    sim_options.base.angular_slip = config.sim.angular_slip;
    sim_options.seed = config.sim.seed;
    sim_robot = SimRobot::Create(sim_options, error);
    if (sim_robot == nullptr) return false;
    if (!sim_robot->Start(error)) return false;
    truth_source = std::make_unique<SimTruth>(sim_robot.get());
  }

  // Lidar.
  if (config.lidar.source == DeviceSource::kSimulated) {
    lidar_port = sim_robot->lidar_port();
  } else {
    lidar_tty = std::make_unique<hal::TermiosSerialPort>();
    lidar_port = lidar_tty.get();
  }
  const hal::SerialStatus open = lidar_port->Open(config.lidar.device, config.lidar.baud);
  if (open != hal::SerialStatus::kOk) {
    *error = "lidar: cannot open " + config.lidar.device + ": " + std::string(hal::ToString(open));
    return false;
  }
  tmini::DriverOptions lidar_options;
  lidar_options.target_frequency_hz = config.lidar.frequency_hz;
  lidar_options.watchdog_ns = static_cast<int64_t>(config.lidar.watchdog_s * 1e9);
  lidar = std::make_unique<tmini::Driver>(*lidar_port, clock, lidar_options);
  if (config.output.record) {
    lidar_records = std::make_unique<RecordQueue>(kLidarRecordQueue);
    can_records = std::make_unique<RecordQueue>(kCanRecordQueue);
    lidar_tap = std::make_unique<LidarTap>(lidar_records.get(), &records_dropped);
    lidar->set_observer(lidar_tap.get());
  }
  const tmini::BringUpResult bring_up = lidar->BringUp();
  if (bring_up.status != tmini::BringUpStatus::kOk) {
    std::array<char, 256> why{};
    tmini::Describe(bring_up, why);
    *error = "lidar on " + config.lidar.device + " does not answer: " + why.data();
    return false;
  }
  DaemonLog(kLogInfo, "lidar on %s: T-mini Pro scanning", config.lidar.device.c_str());

  // Chassis.
  if (config.chassis.enabled) {
    hal::CanBus* bus = nullptr;
    if (config.chassis.transport == ChassisTransport::kUart) {
      hal::SerialPort* port = nullptr;
      if (config.chassis.source == DeviceSource::kSimulated) {
        port = sim_robot->chassis_uart_port();
      } else {
        chassis_tty = std::make_unique<hal::TermiosSerialPort>();
        port = chassis_tty.get();
      }
      const hal::SerialStatus s = port->Open(config.chassis.device, config.chassis.baud);
      if (s != hal::SerialStatus::kOk) {
        *error =
            "chassis: cannot open " + config.chassis.device + ": " + std::string(hal::ToString(s));
        return false;
      }
      bridge = std::make_unique<limo::UartCanBridge>(*port, clock);
      bus = bridge.get();
    } else if (config.chassis.source == DeviceSource::kSimulated) {
      bus = sim_robot->chassis_can_bus();
    } else {
      socket_can = std::make_unique<hal::SocketCanBus>();
      const hal::CanStatus s = socket_can->Open(config.chassis.interface);
      if (s != hal::CanStatus::kOk) {
        *error = "chassis: cannot open CAN interface " + config.chassis.interface + ": " +
                 std::string(hal::ToString(s));
        return false;
      }
      bus = socket_can.get();
    }
    chassis_bus = std::make_unique<RecordingCanBus>(*bus, can_records.get(), &records_dropped);
    limo::ChassisOptions chassis_options;
    chassis_options.deadman_timeout_ns = static_cast<int64_t>(config.chassis.deadman_s * 1e9);
    chassis_options.max_linear_mps = config.chassis.max_linear_mps;
    chassis_options.max_angular_radps = config.chassis.max_angular_radps;
    const std::string_view invalid = limo::Validate(chassis_options);
    if (!invalid.empty()) {
      *error = "chassis options: " + std::string(invalid);
      return false;
    }
    chassis = std::make_unique<limo::Chassis>(*chassis_bus, chassis_options);
    odometry_source = std::make_unique<ChassisOdometry>(chassis.get());
  }
  return true;
}

bool Daemon::Impl::StartRecorder(std::string* error) {
  if (!config.output.record) return true;
  sim::RawLogWriterOptions options;
  options.directory = config.output.directory;
  options.prefix = "recording";
  options.config_text = config.source_text;
  options.max_file_bytes = static_cast<uint64_t>(config.output.record_max_file_mib * 1048576.0);
  if (!recorder.Open(options, error)) {
    *error = "recording: " + *error;
    return false;
  }
  recorder_thread = std::thread([this] { RecorderLoop(); });
  return true;
}

void Daemon::Impl::RecorderLoop() {
  int64_t next_flush = clock.NowNs() + 1'000'000'000;
  RecordItem item;
  auto drain = [&](RecordQueue* queue) {
    int n = 0;
    while (queue->pop(item)) {
      std::lock_guard<std::mutex> lock(recorder_mutex);
      switch (item.kind) {
        case RecordItem::Kind::kLidarBytes:
          (void)recorder.AppendLidarBytes(std::span<const uint8_t>(item.bytes.data(), item.length),
                                          item.time_ns);
          break;
        case RecordItem::Kind::kLidarReset:
          (void)recorder.AppendLidarReset(item.time_ns);
          break;
        case RecordItem::Kind::kCanReceived:
          (void)recorder.AppendCanFrame(item.frame, false);
          break;
        case RecordItem::Kind::kCanSent:
          (void)recorder.AppendCanFrame(item.frame, true, item.time_ns);
          break;
      }
      ++n;
    }
    return n;
  };
  for (;;) {
    const bool stopping = recorder_stop.load();
    const int n = drain(lidar_records.get()) + drain(can_records.get());
    const int64_t now = clock.NowNs();
    if (now >= next_flush || stopping) {
      std::lock_guard<std::mutex> lock(recorder_mutex);
      (void)recorder.Flush();
      next_flush = now + 1'000'000'000;
    }
    if (recorder_new_session.exchange(false)) {
      std::lock_guard<std::mutex> lock(recorder_mutex);
      recorder.Close();
      sim::RawLogWriterOptions options;
      options.directory = config.output.directory;
      options.prefix = "recording";
      options.config_text = config.source_text;
      options.max_file_bytes = static_cast<uint64_t>(config.output.record_max_file_mib * 1048576.0);
      std::string why;
      if (!recorder.Open(options, &why)) {
        recorder_error = why;
        DaemonLog(kLogError, "recording: cannot start a new file: %s", why.c_str());
      }
    }
    if (stopping) {
      std::lock_guard<std::mutex> lock(recorder_mutex);
      recorder.Close();
      return;
    }
    if (n == 0) clock.SleepUntilNs(clock.NowNs() + 10'000'000);
  }
}

void Daemon::Impl::LidarLoop() {
  const std::string warning = ApplyPriority(config.realtime.lidar_priority, "lidar");
  if (!warning.empty()) Warn(warning);
  core::LaserScan scan;
  LidarState reported = LidarState::kScanning;
  lidar_state.store(LidarState::kScanning);
  last_scan_ns.store(clock.NowNs());
  // A T-mini Pro sends a revolution every 83 to 167 ms: half a second without one is a fault
  // (the driver's watchdog restarts scanning after lidar.watchdog_s).
  constexpr int64_t silent_ns = 500'000'000;
  while (!stop_requested.load()) {
    const tmini::PollStatus status = lidar->Poll(&scan, kLidarPollNs);
    const int64_t now = clock.NowNs();
    LidarState state = lidar_state.load();
    switch (status) {
      case tmini::PollStatus::kScan:
        if (!slam->PushScan(scan)) {
          // Counted by the loop (scans_dropped).
        }
        slam->Wake();
        last_scan_ns.store(now);
        state = LidarState::kScanning;
        break;
      case tmini::PollStatus::kDisconnected:
        state = LidarState::kUnplugged;
        break;
      case tmini::PollStatus::kFailed:
        state = LidarState::kFailed;
        break;
      case tmini::PollStatus::kReconnected:
      case tmini::PollStatus::kRestarted:
      case tmini::PollStatus::kNoScan:
      case tmini::PollStatus::kNotStarted:
        if (state == LidarState::kScanning && now - last_scan_ns.load() > silent_ns) {
          state = LidarState::kSilent;
        }
        if (state == LidarState::kUnplugged && status == tmini::PollStatus::kReconnected) {
          state = LidarState::kSilent;  // until the first scan
        }
        break;
    }
    lidar_state.store(state);
    if (state != reported) {
      if (state == LidarState::kScanning) {
        DaemonLog(kLogInfo, "lidar: scanning again; mapping resumes");
      } else {
        DaemonLog(kLogWarning, "lidar: %s (%s)", ToString(state), config.lidar.device.c_str());
      }
      reported = state;
    }
    {
      std::lock_guard<std::mutex> lock(lidar_mutex);
      lidar_counters = lidar->counters();
    }
    if (state == LidarState::kFailed) clock.SleepUntilNs(now + 200'000'000);
  }
  lidar->Stop();
}

void Daemon::Impl::ChassisLoop() {
  const std::string warning = ApplyPriority(config.realtime.chassis_priority, "chassis");
  if (!warning.empty()) Warn(warning);
  if (chassis->Start(clock.NowNs()) != hal::CanStatus::kOk) {
    DaemonLog(kLogWarning, "chassis: the enable request could not be sent; retrying");
  }
  while (!stop_requested.load()) {
    const int64_t now = clock.NowNs();
    const int64_t wait = chassis->next_tick_ns() - now;
    if (wait > 0) {
      hal::CanFrame frame;
      if (chassis_bus->Receive(&frame, std::min<int64_t>(wait, 5'000'000)) == hal::CanStatus::kOk) {
        chassis->HandleFrame(frame);
      }
    } else {
      chassis->Step(now);
    }
  }
  chassis->Shutdown(clock.NowNs());
}

Daemon::Impl::RecorderSnapshot Daemon::Impl::SnapshotRecorder() const {
  RecorderSnapshot rec;
  std::lock_guard<std::mutex> lock(recorder_mutex);
  rec.counters = recorder.counters();
  rec.sequence = recorder.sequence();
  rec.rotation_pending = recorder.rotation_pending();
  rec.last_error = std::string(recorder.last_error());
  rec.recorder_error = recorder_error;
  return rec;
}

std::string Daemon::Impl::Faults(const RecorderSnapshot& rec, bool* lidar_fault,
                                 bool* degraded) const {
  std::string faults;
  auto add = [&](const std::string& text) {
    if (!faults.empty()) faults += ",";
    faults += '"';  // (appends: GCC 12's -Wrestrict misfires on + chains)
    faults += JsonEscape(text);
    faults += '"';
  };
  *lidar_fault = false;
  *degraded = false;
  const LidarState ls = lidar_state.load();
  if (ls == LidarState::kSilent || ls == LidarState::kUnplugged || ls == LidarState::kFailed) {
    add(std::string("lidar ") + ToString(ls));
    *lidar_fault = true;
  }
  if (chassis != nullptr && chassis_silent.load()) {
    add("chassis silent: mapping on the lidar alone");
    *degraded = true;
  }
  const MapWriterStatus ws = writer->status();
  if (!ws.last_error.empty()) add("map write failed: " + ws.last_error);
  if (records_dropped.load() > 0) add("recording dropped records");
  if (!rec.recorder_error.empty()) add("recording: " + rec.recorder_error);
  if (rec.rotation_pending) {
    add("recording: " + rec.last_error + " (retrying; " +
        std::to_string(rec.counters.rotation_failures) + " failed attempts, " +
        std::to_string(rec.counters.records_dropped) + " records lost)");
  }
  return faults;
}

std::string Daemon::Impl::StatusLine() const {
  const SlamLoopStatus s = slam->status();
  char text[256];
  bool lidar_fault = false;
  bool degraded = false;
  (void)Faults(&lidar_fault, &degraded);
  const char* state = lidar_fault ? "lidar fault" : degraded ? "mapping (no chassis)" : "mapping";
  if (chassis != nullptr && !chassis_silent.load()) {
    const core::ChassisState cs = chassis->state(clock.NowNs());
    std::snprintf(text, sizeof(text), "%s: %" PRIu64 " scans, %d submaps, %.1f V", state, s.scans,
                  s.submaps, cs.battery_v);
  } else {
    std::snprintf(text, sizeof(text), "%s: %" PRIu64 " scans, %d submaps", state, s.scans,
                  s.submaps);
  }
  return text;
}

std::string Daemon::Impl::Status() {
  const SlamLoopStatus s = slam->status();
  bool lidar_fault = false;
  bool degraded = false;
  const RecorderSnapshot rec = SnapshotRecorder();
  const std::string faults = Faults(rec, &lidar_fault, &degraded);
  std::string j = "{\"ok\":true,\"state\":\"";
  j += stop_requested.load() ? "stopping"
       : lidar_fault         ? "lidar-fault"
       : degraded            ? "degraded"
                             : "mapping";
  j += "\",\"map_generation\":" + std::to_string(s.map_generation);
  j += ",\"pose\":{\"x\":" + JsonNumber(s.x) + ",\"y\":" + JsonNumber(s.y) +
       ",\"theta\":" + JsonNumber(s.theta) + "}";
  j += ",\"scans\":" + std::to_string(s.scans);
  j += ",\"scans_with_pose\":" + std::to_string(s.scans_with_pose);
  j += ",\"scans_per_second\":" + JsonNumber(scans_per_second.load());
  j += ",\"submaps\":" + std::to_string(s.submaps);
  j += std::string(",\"slam_realtime\":") + (s.realtime ? "true" : "false");
  j += ",\"pose_digest\":\"" + Hex64(s.pose_digest) + "\"";
  j += ",\"slam_ms\":{\"p50\":" + JsonNumber(s.slam_ms_p50) +
       ",\"p99\":" + JsonNumber(s.slam_ms_p99) + ",\"max\":" + JsonNumber(s.slam_ms_max) + "}";
  j += ",\"latency_ms\":{\"p50\":" + JsonNumber(s.latency_ms_p50) +
       ",\"p99\":" + JsonNumber(s.latency_ms_p99) + ",\"max\":" + JsonNumber(s.latency_ms_max) +
       "}";
  j += ",\"slam\":{\"scans_dropped\":" + std::to_string(s.scans_dropped) +
       ",\"odometry\":" + std::to_string(s.odometry) +
       ",\"odometry_late\":" + std::to_string(s.odometry_late) +
       ",\"odometry_forced\":" + std::to_string(s.odometry_forced) +
       ",\"scans_not_held\":" + std::to_string(s.scans_not_held) +
       ",\"trajectory_full\":" + std::to_string(s.trajectory_full) +
       ",\"matched\":" + std::to_string(s.counters.matched) +
       ",\"inserted\":" + std::to_string(s.counters.inserted) +
       ",\"match_failures\":" + std::to_string(s.counters.match_failures) +
       ",\"dropped_empty\":" + std::to_string(s.counters.dropped_empty) +
       ",\"dropped_early\":" + std::to_string(s.counters.dropped_early) +
       ",\"invalid_beams\":" + std::to_string(s.counters.invalid_beams) +
       ",\"odometry_scale\":" + JsonNumber(s.odometry_scale) +
       ",\"odometry_scale_metres\":" + JsonNumber(s.odometry_scale_metres) + "}";
  if (s.global_slam) {
    // Appended piece by piece (GCC 12's -Wrestrict misfires on long + chains of temporaries).
    const core::PoseGraph2D::Counters& g = s.global;
    const std::pair<const char*, uint64_t> counts[] = {
        {"nodes", g.nodes},
        {"nodes_processed", g.nodes_processed},
        {"nodes_dropped", g.nodes_dropped},
        {"submaps", g.submaps},
        {"submaps_unmatchable", g.submaps_unmatchable},
        {"loop_searches", g.loop_searches},
        {"loop_closures", g.loop_constraints},
        {"loop_closures_dropped", g.loop_constraints_dropped},
        {"loop_closures_ambiguous", g.loop_ambiguous},
        {"loop_closures_downweighted", g.loop_downweighted},
        {"loop_closures_rejected", g.loop_rejected},
        {"loop_closures_held", g.loop_held},
        {"loop_closures_confirmed", g.loop_confirmed},
        {"loop_closures_unconfirmed", g.loop_unconfirmed},
        {"optimizations", g.optimizations},
        {"optimization_failures", g.optimization_failures}};
    j += ",\"global_slam\":{";
    for (const auto& [name, value] : counts) {
      j += '"';
      j += name;
      j += "\":";
      j += std::to_string(value);
      j += ',';
    }
    j += "\"max_optimization_ms\":";
    j += JsonNumber(g.max_optimization_seconds * 1e3);
    j += ",\"warnings\":\"";
    j += JsonEscape(s.global_warnings);
    j += "\"}";
  } else {
    j += ",\"global_slam\":null";
  }
  tmini::DriverCounters lc;
  {
    std::lock_guard<std::mutex> lock(lidar_mutex);
    lc = lidar_counters;
  }
  j += ",\"lidar\":{\"state\":\"" + std::string(ToString(lidar_state.load())) + "\",\"device\":\"" +
       JsonEscape(config.lidar.device) +
       "\",\"simulated\":" + (config.lidar.source == DeviceSource::kSimulated ? "true" : "false") +
       ",\"bytes\":" + std::to_string(lc.bytes) +
       ",\"packets_ok\":" + std::to_string(lc.packets_ok) +
       ",\"checksum_errors\":" + std::to_string(lc.checksum_errors) +
       ",\"resyncs\":" + std::to_string(lc.resyncs) +
       ",\"bytes_discarded\":" + std::to_string(lc.bytes_discarded) +
       ",\"revolutions\":" + std::to_string(lc.revolutions) +
       ",\"short_revolutions\":" + std::to_string(lc.short_revolutions) +
       ",\"watchdog_restarts\":" + std::to_string(lc.watchdog_restarts) +
       ",\"disconnects\":" + std::to_string(lc.disconnects) +
       ",\"reopens\":" + std::to_string(lc.reopens) +
       ",\"bring_up_failures\":" + std::to_string(lc.bring_up_failures) +
       ",\"scans_overwritten\":" + std::to_string(lc.scans_overwritten) + "}";
  if (chassis != nullptr) {
    const core::ChassisState cs = chassis->state(clock.NowNs());
    const limo::ChassisCounters cc = chassis->counters();
    j += ",\"chassis\":{\"enabled\":true,\"silent\":" +
         std::string(chassis_silent.load() ? "true" : "false") +
         ",\"link_ok\":" + (cs.link_ok ? "true" : "false") +
         ",\"battery_v\":" + JsonNumber(cs.battery_v) +
         ",\"control_mode\":" + std::to_string(cs.control_mode_code) +
         ",\"vehicle_state\":" + std::to_string(cs.vehicle_state_code) +
         ",\"error_bits\":" + std::to_string(cs.error_bits) +
         ",\"deadman_active\":" + (cs.deadman_active ? "true" : "false") +
         ",\"commanded_linear_mps\":" + JsonNumber(cs.commanded_linear_mps) +
         ",\"commanded_angular_radps\":" + JsonNumber(cs.commanded_angular_radps) +
         ",\"rx_frames\":" + std::to_string(cc.rx_frames) +
         ",\"decoded\":" + std::to_string(cc.decoded) +
         ",\"unknown_ids\":" + std::to_string(cc.unknown_ids) +
         ",\"wrong_length\":" + std::to_string(cc.wrong_length) +
         ",\"error_frames\":" + std::to_string(cc.error_frames) +
         ",\"commands_sent\":" + std::to_string(cc.commands_sent) +
         ",\"command_send_errors\":" + std::to_string(cc.command_send_errors) +
         ",\"deadman_trips\":" + std::to_string(cc.deadman_trips) +
         ",\"refused_requests\":" + std::to_string(cc.refused_requests) +
         ",\"odometry_overflows\":" + std::to_string(cc.odometry_overflows) +
         ",\"implausible\":" + std::to_string(cc.implausible) +
         ",\"late_ticks\":" + std::to_string(cc.late_ticks) + "}";
  } else {
    j += ",\"chassis\":{\"enabled\":false}";
  }
  const MapWriterStatus ws = writer->status();
  j += ",\"map\":{\"directory\":\"" + JsonEscape(config.output.directory) +
       "\",\"saves\":" + std::to_string(ws.saves) + ",\"failures\":" + std::to_string(ws.failures) +
       ",\"last_save_ms\":" + JsonNumber(ws.last_save_ms) +
       ",\"width\":" + std::to_string(ws.last_width) +
       ",\"height\":" + std::to_string(ws.last_height) + ",\"verdict\":" + ws.last_verdict_json;
  {
    std::lock_guard<std::mutex> lock(previous_mutex);
    j += ",\"previous\":";
    if (previous_map.empty()) {
      j += "null";
    } else {
      j += '"';
      j += JsonEscape(previous_map);
      j += '"';
    }
  }
  j += ",\"new_maps_refused\":" + std::to_string(new_maps_refused.load()) + "}";
  if (config.output.record) {
    const sim::RawLogWriterCounters& rc = rec.counters;
    j += ",\"recording\":{\"enabled\":true,\"records\":" + std::to_string(rc.records) +
         ",\"bytes\":" + std::to_string(rc.bytes) + ",\"files\":" + std::to_string(rc.files) +
         ",\"write_errors\":" + std::to_string(rc.write_errors) +
         ",\"dropped\":" + std::to_string(records_dropped.load()) +
         ",\"lost\":" + std::to_string(rc.records_dropped) +
         ",\"rotation_failures\":" + std::to_string(rc.rotation_failures) +
         ",\"sequence\":" + std::to_string(rec.sequence) +
         ",\"failing\":" + (rec.rotation_pending ? "true" : "false") + "}";
  } else {
    j += ",\"recording\":{\"enabled\":false}";
  }
  j += ",\"faults\":[" + faults + "]";
  {
    std::lock_guard<std::mutex> lock(warnings_mutex);
    std::vector<std::string> all = warnings;
    const std::string slam_warning = slam->priority_warning();
    if (!slam_warning.empty()) all.push_back(slam_warning);
    j += ",\"warnings\":[";
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (i > 0) j += ",";
      j += '"';
      j += JsonEscape(all[i]);
      j += '"';
    }
    j += "]";
  }
  j += "}";
  return j;
}

bool Daemon::Impl::NewMap(std::string* error, std::string* archive) {
  std::lock_guard<std::mutex> lock(map_mutex);
  archive->clear();
  const int64_t now = clock.NowNs();
  const int64_t min_interval = static_cast<int64_t>(config.output.new_map_min_interval_s * 1e9);
  if (last_new_map_ns != 0 && now - last_new_map_ns < min_interval) {
    new_maps_refused.fetch_add(1, std::memory_order_relaxed);
    char text[160];
    std::snprintf(text, sizeof(text),
                  "the last new map was %.1f s ago; wait %.1f s more "
                  "(output.new_map_min_interval_s = %g)",
                  static_cast<double>(now - last_new_map_ns) * 1e-9,
                  static_cast<double>(min_interval - (now - last_new_map_ns)) * 1e-9,
                  config.output.new_map_min_interval_s);
    *error = text;
    return false;
  }
  last_new_map_ns = now;
  const SlamLoopStatus s = slam->status();
  const bool empty = s.scans_with_pose == 0;
  // The save, the archive and the fresh start happen while no other save can: the periodic
  // save never writes the old generation after its files were archived.
  MapArchiveResult result;
  const bool ok = writer->SaveThen(
      [&](std::string* why) {
        if (!empty) {
          if (!ArchiveMapGeneration(config.output.directory, config.output.keep_maps, &result,
                                    why)) {
            return false;
          }
        }
        slam->NewMap();
        return true;
      },
      error);
  if (!ok) return false;
  if (config.output.record) recorder_new_session.store(true);
  if (result.folder.empty()) {
    DaemonLog(kLogInfo, "new map: the previous one was empty; nothing archived");
    return true;
  }
  *archive = result.folder;
  {
    std::lock_guard<std::mutex> previous_lock(previous_mutex);
    previous_map = result.folder;
  }
  DaemonLog(kLogInfo, "new map: the previous one is kept in %s%s", archive->c_str(),
            result.pruned > 0 ? " (the oldest archives beyond output.keep_maps removed)" : "");
  return true;
}

void Daemon::Impl::Shutdown() {
  stop_requested.store(true);
  notifier.Stopping();
  if (control != nullptr) control->Stop();
  if (lidar_thread.joinable()) lidar_thread.join();
  if (chassis_thread.joinable()) chassis_thread.join();
  if (slam != nullptr) slam->Stop();
  if (writer != nullptr) writer->Stop();
  if (recorder_thread.joinable()) {
    recorder_stop.store(true);
    recorder_thread.join();
  }
  if (panel != nullptr) panel->Stop();
  if (sim_robot != nullptr) sim_robot->Stop();
}

Daemon::Daemon(const DaemonConfig& config) : impl_(std::make_unique<Impl>(config)) {}

Daemon::~Daemon() {
  if (impl_->running.load()) impl_->Shutdown();
}

void Daemon::RequestStop() { impl_->stop_requested.store(true); }

SimRobot* Daemon::sim_robot() { return impl_->sim_robot.get(); }

bool Daemon::Start(std::string* error) {
  Impl& d = *impl_;
  const DaemonConfig& c = d.config;
  if (c.realtime.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    d.Warn(std::string("mlockall is not permitted (") + std::strerror(errno) +
           "; needs CAP_IPC_LOCK or LimitMEMLOCK); memory may be paged out");
  }
  std::error_code ec;
  std::filesystem::create_directories(c.output.directory, ec);
  if (ec) {
    *error = "output.directory: cannot create " + c.output.directory + ": " + ec.message();
    return false;
  }
  // Leftovers of an interrupted write: only names this program makes (the previous map
  // itself is whole). Then the previous run's map is archived, never overwritten.
  const int leftovers = RemoveOwnTemporaries(c.output.directory);
  if (leftovers > 0) {
    DaemonLog(kLogInfo, "removed %d temporary file(s) of an interrupted save in %s", leftovers,
              c.output.directory.c_str());
  }
  MapArchiveResult archived;
  if (!ArchiveMapGeneration(c.output.directory, c.output.keep_maps, &archived, error)) {
    *error =
        "output.directory: the previous map cannot be archived (it is left as it is): " + *error;
    return false;
  }
  if (!archived.folder.empty()) {
    d.previous_map = archived.folder;
    DaemonLog(kLogInfo, "the previous run's map is kept in %s", archived.folder.c_str());
  }

  if (c.gpio.enabled) {
    d.gpio = std::make_unique<hal::GpiodGpio>();
    GpioPanelOptions po;
    po.chip = c.gpio.chip;
    po.status_led_line = c.gpio.status_led_line;
    po.status_led_active_low = c.gpio.status_led_active_low;
    po.save_button_line = c.gpio.save_button_line;
    po.save_button_active_low = c.gpio.save_button_active_low;
    po.lidar_power_line = c.gpio.lidar_power_line;
    po.lidar_power_active_low = c.gpio.lidar_power_active_low;
    d.panel = std::make_unique<GpioPanel>(*d.gpio, po);
    if (!d.panel->Start(error)) {
      *error = "gpio: " + *error;
      return false;
    }
    d.panel->SetState(PanelState::kStarting);
  }

  if (!d.StartDevices(error)) return false;

  SlamLoopOptions so;
  so.slam = c.slam;
  so.pose_graph = c.pose_graph;
  so.scan_queue_capacity = c.lidar.queue_capacity;
  so.max_trajectory_poses = c.output.max_trajectory_poses;
  so.odometry_silence_ns = static_cast<int64_t>(c.chassis.silence_s * 1e9);
  so.expect_odometry = d.chassis != nullptr;
  so.realtime_priority = c.realtime.slam_priority;
  d.slam = std::make_unique<SlamLoop>(so, d.clock);
  if (!d.slam->Start(d.odometry_source.get(), d.truth_source.get(), error)) return false;
  MapWriterOptions wo;
  wo.directory = c.output.directory;
  wo.period_ns = static_cast<int64_t>(c.output.map_save_period_s * 1e9);
  wo.png = c.output.png;
  d.writer = std::make_unique<MapWriter>(wo, *d.slam, d.clock);
  d.writer->Start();
  if (!d.StartRecorder(error)) return false;

  d.running.store(true);
  d.lidar_thread = std::thread([&d] { d.LidarLoop(); });
  if (d.chassis != nullptr) d.chassis_thread = std::thread([&d] { d.ChassisLoop(); });

  ControlServerOptions co;
  co.socket_path = c.control.socket_path;
  co.group = c.control.group;
  co.max_clients = c.control.max_clients;
  co.idle_timeout_ns = static_cast<int64_t>(c.control.idle_timeout_s * 1e9);
  d.control = std::make_unique<ControlServer>(co, this);
  if (!d.control->Start(error)) {
    *error = "control socket: " + *error;
    d.Shutdown();
    d.running.store(false);
    return false;
  }

  // The chassis has a moment to answer; a silent one is a warning, not a failure.
  if (d.chassis != nullptr) {
    const int64_t deadline = d.clock.NowNs() + 1'000'000'000;
    while (d.clock.NowNs() < deadline && !d.chassis->state(d.clock.NowNs()).link_ok) {
      d.clock.SleepUntilNs(d.clock.NowNs() + 20'000'000);
    }
    if (!d.chassis->state(d.clock.NowNs()).link_ok) {
      d.chassis_silent.store(true);
      d.Warn("chassis: no state from the base on " +
             (c.chassis.transport == ChassisTransport::kUart ? c.chassis.device
                                                             : c.chassis.interface) +
             "; mapping on the lidar alone");
    }
  }
  const std::string slam_warning = d.slam->priority_warning();
  if (!slam_warning.empty()) DaemonLog(kLogWarning, "%s", slam_warning.c_str());
  d.notifier.Ready();
  DaemonLog(kLogInfo, "mapping; control socket %s, maps in %s", c.control.socket_path.c_str(),
            c.output.directory.c_str());
  if (d.panel != nullptr) d.panel->SetState(PanelState::kMapping);
  return true;
}

int Daemon::Run() {
  Impl& d = *impl_;
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGHUP);
  const int64_t watchdog_ns = d.notifier.watchdog_interval_ns();
  // A loop that has not beaten for half the watchdog interval counts as stuck.
  Heartbeat heartbeat(watchdog_ns > 0 ? watchdog_ns / 2 : 5'000'000'000);
  uint64_t last_beat = d.slam->heartbeat();
  int64_t next_watchdog = d.clock.NowNs();
  int64_t next_status = d.clock.NowNs();
  int64_t rate_time = d.clock.NowNs();
  uint64_t rate_scans = 0;
  bool chassis_warned = d.chassis_silent.load();
  std::string last_status_line;
  while (!d.stop_requested.load()) {
    timespec timeout{0, kMainTickNs};
    const int sig = sigtimedwait(&signals, nullptr, &timeout);
    const int64_t now = d.clock.NowNs();
    if (sig == SIGTERM || sig == SIGINT) {
      DaemonLog(kLogInfo, "%s: stopping", sig == SIGTERM ? "SIGTERM" : "SIGINT");
      break;
    }
    if (sig == SIGHUP) (void)d.writer->RequestSave();
    // Heartbeat of the SLAM loop.
    const uint64_t beat = d.slam->heartbeat();
    if (beat != last_beat) {
      heartbeat.Beat(now);
      last_beat = beat;
    }
    if (watchdog_ns > 0 && now >= next_watchdog) {
      if (heartbeat.Alive(now)) d.notifier.Watchdog();
      next_watchdog = now + watchdog_ns / 2;
    }
    // Chassis silence.
    if (d.chassis != nullptr) {
      const int64_t last = d.chassis_bus->last_frame_ns();
      const bool silent =
          last == 0 || now - last > static_cast<int64_t>(d.config.chassis.silence_s * 1e9);
      d.chassis_silent.store(silent);
      if (silent != chassis_warned) {
        if (silent) {
          DaemonLog(kLogWarning, "chassis: silent; mapping on the lidar alone");
        } else {
          DaemonLog(kLogInfo, "chassis: frames again");
        }
        chassis_warned = silent;
      }
    }
    // GPIO.
    if (d.panel != nullptr) {
      bool lidar_fault = false;
      bool degraded = false;
      (void)d.Faults(&lidar_fault, &degraded);
      d.panel->SetState(lidar_fault ? PanelState::kLidarFault
                        : degraded  ? PanelState::kDegraded
                                    : PanelState::kMapping);
      const GpioPanel::Events events = d.panel->Poll(now);
      if (events.save_map) {
        DaemonLog(kLogInfo, "button: saving the map");
        d.panel->SetState(PanelState::kSaving);
        (void)d.writer->RequestSave();
      }
      if (events.new_map) {
        std::string error;
        std::string archive;
        if (!d.NewMap(&error, &archive)) DaemonLog(kLogError, "new map: %s", error.c_str());
      }
    }
    if (now >= next_status) {
      const SlamLoopStatus s = d.slam->status();
      const double dt = static_cast<double>(now - rate_time) * 1e-9;
      if (dt > 0.0) {
        d.scans_per_second.store(static_cast<double>(s.scans - std::min(rate_scans, s.scans)) / dt);
      }
      rate_time = now;
      rate_scans = s.scans;
      const std::string line = d.StatusLine();
      if (line != last_status_line) {
        d.notifier.Status(line);
        last_status_line = line;
      }
      next_status = now + 1'000'000'000;
    }
  }
  // Stop: the devices first, then the pipeline drains, then the final map.
  d.notifier.Stopping();
  if (d.panel != nullptr) d.panel->SetState(PanelState::kSaving);
  d.stop_requested.store(true);
  if (d.control != nullptr) d.control->Stop();
  if (d.lidar_thread.joinable()) d.lidar_thread.join();
  if (d.chassis_thread.joinable()) d.chassis_thread.join();
  d.slam->Stop();
  d.writer->Stop();
  int code = 0;
  {
    std::lock_guard<std::mutex> lock(d.map_mutex);
    std::string error;
    d.notifier.ExtendTimeout(30'000'000'000);
    // Global SLAM takes the last nodes and optimizes once more, so the final map is the
    // optimized one.
    d.slam->FinishGlobalSlam();
    if (!d.writer->SaveNow(&error)) {
      DaemonLog(kLogError, "the final map could not be written: %s", error.c_str());
      code = 1;
    } else {
      const SlamLoopStatus s = d.slam->status();
      DaemonLog(kLogInfo, "final map written to %s: %" PRIu64 " scans, pose digest %s",
                d.config.output.directory.c_str(), s.scans, Hex64(s.pose_digest).c_str());
    }
  }
  d.Shutdown();
  d.running.store(false);
  return code;
}

std::string Daemon::Handle(const ControlRequest& request) {
  Impl& d = *impl_;
  switch (request.kind) {
    case ControlRequest::Kind::kStatus:
      return d.Status();
    case ControlRequest::Kind::kSaveMap: {
      const uint64_t ticket = d.writer->RequestSave();
      std::string error;
      if (!d.writer->WaitForSave(ticket, 20'000'000'000, &error)) {
        return "{\"ok\":false,\"error\":\"" + JsonEscape("saving the map failed: " + error) + "\"}";
      }
      const MapWriterStatus ws = d.writer->status();
      return "{\"ok\":true,\"directory\":\"" + JsonEscape(d.config.output.directory) +
             "\",\"poses\":" + std::to_string(ws.last_pose_count) +
             ",\"ms\":" + JsonNumber(ws.last_save_ms) + ",\"verdict\":" + ws.last_verdict_json +
             "}";
    }
    case ControlRequest::Kind::kNewMap: {
      std::string error;
      std::string archive;
      if (!d.NewMap(&error, &archive)) {
        return "{\"ok\":false,\"error\":\"" + JsonEscape("new map refused: " + error) + "\"}";
      }
      return "{\"ok\":true,\"previous\":" +
             (archive.empty() ? std::string("null") : "\"" + JsonEscape(archive) + "\"") + "}";
    }
    case ControlRequest::Kind::kResume:
      d.motion_stopped.store(false);
      return "{\"ok\":true,\"stopped\":false}";
    case ControlRequest::Kind::kVelocity:
    case ControlRequest::Kind::kStop: {
      const bool stop = request.kind == ControlRequest::Kind::kStop;
      // The latch holds even without a chassis, so `stop` always answers what it did.
      if (stop) d.motion_stopped.store(true);
      if (d.chassis == nullptr) {
        return "{\"ok\":false,\"error\":\"no chassis: chassis.enabled is false\"}";
      }
      if (!stop && d.motion_stopped.load()) {
        return "{\"ok\":false,\"error\":\"stopped: velocity is refused until `resume` (sent "
               "by teleop when it starts)\"}";
      }
      const limo::RequestStatus r =
          d.chassis->RequestVelocity(stop ? 0.0 : request.linear_mps,
                                     stop ? 0.0 : request.angular_radps, 0.0, d.clock.NowNs());
      if (!limo::Accepted(r)) {
        return "{\"ok\":false,\"error\":\"" +
               JsonEscape("the chassis refused: " + std::string(limo::ToString(r))) + "\"}";
      }
      return std::string("{\"ok\":true,\"limited\":") +
             (r == limo::RequestStatus::kAcceptedLimited ? "true" : "false") +
             (stop ? ",\"stopped\":true}" : "}");
    }
  }
  return "{\"ok\":false,\"error\":\"unknown request\"}";
}

}  // namespace app
