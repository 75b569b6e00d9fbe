#ifndef LIMO_SIM_HAL_TMINI_PRO_MODEL_H_
#define LIMO_SIM_HAL_TMINI_PRO_MODEL_H_

// sim::TminiProModel: a simulated EAI/YDLIDAR T-mini Pro on the device endpoint of a
// SimSerialLink. It answers the commands as the device does (docs/reference/
// tmini_pro_protocol.md, sections 2 and 3: stop, device info, health, scan frequency,
// start with its `A5 5A 05 00 00 40 81` header) and, while scanning, emits exact `AA 55`
// packets with 3-byte samples and their checksums, ray-cast from a World2D at the poses a
// Trajectory2D gives: 4000 samples/s, one zero packet (LSN 1, CT = 10 * f << 1 | 1) at the
// start of each revolution, then packets of `samples_per_packet` samples, Gaussian range
// noise, intensity from the wall's reflectivity and incidence. It implements the device
// side of the wire itself (sim_hal/ does not see the driver).
//
// Wire faults come from the SimSerialLink (split, drop, corrupt, disconnect); the model
// adds device faults: an error health state, another model code, a device that streams
// without answering (a one-way lidar), and a stall (no more packets until the next start).
//
// The model runs in virtual time: AdvanceTo(now) answers what has arrived and writes the
// packets due by `now`. sim::SteppedSerialPort and sim::SteppedClock below run a driver and
// a model in one thread, deterministically, without waiting real time.
//
// Units: metres, degrees on the wire (clockwise seen from above), nanoseconds.
// Threads: one (the thread that calls AdvanceTo()). Ownership: the port, world and
// trajectory are borrowed and must outlive the model. Allocates: never after the constructor.

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <random>

#include "hal/clock.h"
#include "hal/serial_port.h"
#include "sim_hal/sim_clock.h"
#include "sim_hal/sim_serial_port.h"
#include "sim_hal/world_2d.h"

namespace sim {

// A device model run in virtual time.
class SteppedDevice {
 public:
  virtual ~SteppedDevice() = default;
  // Runs the device up to `now_ns` (reads what it was sent, writes what is due).
  virtual void AdvanceTo(int64_t now_ns) = 0;
  // The next time it writes something on its own (INT64_MAX: not before it is sent bytes).
  [[nodiscard]] virtual int64_t NextEventNs() const = 0;
};

struct TminiProModelOptions {
  uint8_t model_code = 150;  // T-mini Pro
  uint8_t firmware_major = 1;
  uint8_t firmware_minor = 0;
  uint8_t hardware = 2;
  std::array<uint8_t, 16> serial_digits = {2, 0, 2, 6, 1, 2, 1, 2, 0, 0, 0, 0, 0, 1, 5, 0};
  uint8_t health_status = 0;  // 0 ok, 1 warning, 2 error
  uint16_t health_error_code = 0;
  // false: a one-way lidar that streams from power-on and never answers.
  bool answers_commands = true;
  double frequency_hz = 10.0;    // set frequency, 6..12 Hz in 0.1 Hz steps
  double range_noise_m = 0.005;  // standard deviation
  double min_range_m = 0.02;
  double max_range_m = 12.0;
  std::size_t samples_per_packet = 40;  // 1..80
  double zero_angle_deg = 0.0;          // device angle of the zero packet's sample
  Pose2D mounting;                      // the lidar in the trajectory's body frame
  int64_t spin_up_ns = 0;               // from the start command to the first sample
  int64_t latency_ns = 0;               // from a packet's last sample to its bytes
  uint64_t seed = 1;
};

struct TminiProModelCounters {
  uint64_t commands = 0;
  uint64_t ignored_commands = 0;  // unknown, or not allowed while scanning
  uint64_t starts = 0;
  uint64_t stops = 0;
  uint64_t packets = 0;
  uint64_t zero_packets = 0;
  uint64_t samples = 0;
  uint64_t disconnects = 0;  // the cable was unplugged (the device lost power)
};

class TminiProModel final : public SteppedDevice {
 public:
  static constexpr double kSampleRateHz = 4000.0;
  static constexpr double kMinFrequencyHz = 6.0;
  static constexpr double kMaxFrequencyHz = 12.0;

  // `options` must be valid (frequency 6..12 Hz, 1..80 samples per packet).
  TminiProModel(hal::SerialPort& device_port, const World2D& world, const Trajectory2D& trajectory,
                const TminiProModelOptions& options);

  void AdvanceTo(int64_t now_ns) override;
  [[nodiscard]] int64_t NextEventNs() const override;

  // Device faults on demand.
  void SetHealth(uint8_t status, uint16_t error_code);
  void StallScan();  // stops the packets; the next start command resumes them
  // Ends a stall without a command: a new revolution starts at now_ns (no reply header, no
  // spin-up). Nothing happens when the scan is not stalled.
  void ResumeScan(int64_t now_ns);

  [[nodiscard]] bool scanning() const { return scanning_; }
  [[nodiscard]] double frequency_hz() const { return centi_hz_ / 100.0; }
  [[nodiscard]] const TminiProModelCounters& counters() const { return counters_; }

 private:
  void HandleCommand(uint8_t command, int64_t now_ns);
  void StartScan(int64_t now_ns);
  void BeginRevolutions(int64_t first_sample_ns);
  void Reply(uint8_t type, const uint8_t* payload, std::size_t length);
  void EmitPacket();
  void ScheduleNextPacket();
  [[nodiscard]] uint16_t SampleDistanceMm(double device_angle_deg, int64_t time_ns,
                                          uint8_t* intensity);

  hal::SerialPort& port_;
  const World2D& world_;
  const Trajectory2D& trajectory_;
  const TminiProModelOptions options_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  uint8_t health_status_;
  uint16_t health_error_code_;
  uint32_t centi_hz_;
  bool have_sync_byte_ = false;  // an 0xA5 was received; the next byte is a command
  bool scanning_ = false;
  bool stalled_ = false;
  // The scan in progress: sample k (counted from the start) is measured at
  // scan_start_ns_ + k / 4000 s.
  int64_t scan_start_ns_ = 0;
  uint64_t next_sample_ = 0;       // global index of the next sample to send
  uint64_t revolution_start_ = 0;  // global index of the current revolution's sample 0
  uint32_t revolution_samples_ = 400;
  uint32_t packet_in_revolution_ = 0;
  std::size_t next_packet_samples_ = 1;
  int64_t next_packet_ns_ = std::numeric_limits<int64_t>::max();
  std::array<uint8_t, 10 + 3 * 80> packet_{};
  TminiProModelCounters counters_{};
};

// A clock for single-threaded simulations: SleepUntilNs() moves the SimClock forward
// instead of waiting. Threads: one. Allocates: never.
class SteppedClock final : public hal::Clock {
 public:
  explicit SteppedClock(SimClock& clock) : clock_(clock) {}
  [[nodiscard]] int64_t NowNs() const override { return clock_.NowNs(); }
  void SleepUntilNs(int64_t time_ns) override;

 private:
  SimClock& clock_;
};

// The host endpoint of a SimSerialLink with a SteppedDevice on its other end, run in
// virtual time: Write() and FlushInput() first let the device catch up; Read() moves the
// SimClock to the device's next event (or the timeout) while nothing is queued. So a driver
// and a device model run deterministically in one thread. The SimClock must be in manual
// mode. Threads: one. Ownership: borrows the link, the device and the clock.
// Allocates: never.
class SteppedSerialPort final : public hal::SerialPort {
 public:
  SteppedSerialPort(SimSerialLink& link, SteppedDevice& device, SimClock& clock)
      : link_(link), device_(device), clock_(clock) {}

  [[nodiscard]] hal::SerialStatus Open(std::string_view device, uint32_t baud) override;
  [[nodiscard]] hal::SerialStatus Reopen() override;
  void Close() override { link_.host().Close(); }
  [[nodiscard]] bool IsOpen() const override { return link_.host().IsOpen(); }
  [[nodiscard]] bool Disconnected() const override { return link_.host().Disconnected(); }
  [[nodiscard]] hal::SerialResult Read(std::span<uint8_t> buffer, int64_t timeout_ns) override;
  [[nodiscard]] hal::SerialResult Write(std::span<const uint8_t> data) override;
  void FlushInput() override;
  [[nodiscard]] hal::SerialCounters counters() const override { return link_.host().counters(); }

 private:
  SimSerialLink& link_;
  SteppedDevice& device_;
  SimClock& clock_;
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_TMINI_PRO_MODEL_H_
