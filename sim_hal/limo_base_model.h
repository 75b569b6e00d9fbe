#ifndef LIMO_SIM_HAL_LIMO_BASE_MODEL_H_
#define LIMO_SIM_HAL_LIMO_BASE_MODEL_H_

// sim::LimoBaseModel: a simulated AgileX LIMO base for host tests, speaking its side of
// AgileX protocol v2 (docs/reference/limo_can_protocol.md) on a hal::CanBus (a SimCanBus
// endpoint) or, through the LIMO's UART bridge framing (14-byte frames, §1.3), on a
// hal::SerialPort (a SimSerialLink device endpoint). It encodes and decodes the wire itself
// and shares no code with drivers/.
//
// Behaviour:
// - Powers up in standby; 0x421 with D0 = 0x01 selects command mode, D0 = 0x00 standby.
// - In command mode 0x111 sets the target linear and angular velocity (clamped to the
//   limits); without a 0x111 for options.command_timeout_ns (500 ms) the target drops to
//   zero by itself. Outside command mode 0x111 is ignored (counted).
// - SetRemoteControl(true) hands control to the radio remote: 0x211 reports mode 0x03 and
//   the remote's velocity is the target; releasing it leaves the base in standby.
// - Differential drive: the wheels follow the target with the acceleration limits; the body
//   moves with the wheel motion scaled by (1 - slip) (linear and angular slip apart), so
//   wheel-based feedback over-reports what the body did.
// - Emits 0x211 (100 ms), 0x221 and 0x311 (20 ms), 0x321, 0x322, 0x323 (10 ms); each period
//   is an option, 0 turns that message off. 0x221 and 0x311 report the wheels; the gyro
//   reports the body's true rate plus a bias and Gaussian noise; 0x323 the yaw integrated
//   from that gyro (wrapped to +-180 deg); 0x321 the wheel acceleration, the centripetal
//   term and gravity, plus noise.
// - SetSilent(true) makes it a hung controller: it sends nothing and ignores what it
//   receives (counted in silent_ignored_frames) while its physics runs on (so the command
//   timeout stops it); SetSilent(false) resumes both.
//
// Driving: single-threaded, a test calls Step(now_ns) as its SimClock advances (physics
// runs in options.physics_step_ns steps up to now, then the frames that are due go out,
// stamped by the transport); or StartThread(clock) runs the same Step() on a thread.
//
// Units: SI, nanoseconds. Ownership: borrows the transport (and the thread's clock), which
// must outlive the model. Threads: setters, truth() and counters() from any thread; Step()
// from one thread at a time. Allocates: never (the thread object in StartThread only).

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <random>
#include <string_view>
#include <thread>

#include "hal/can_bus.h"
#include "hal/clock.h"
#include "hal/serial_port.h"

namespace sim {

struct LimoBaseModelOptions {
  double max_linear_mps = 1.0;
  double max_angular_radps = 2.5;
  double linear_accel_mps2 = 1.0;
  double angular_accel_radps2 = 4.0;
  int64_t command_timeout_ns = 500'000'000;
  double track_m = 0.172;  // left-right wheel distance, for the 0x311 wheel distances

  int64_t system_state_period_ns = 100'000'000;
  int64_t motion_state_period_ns = 20'000'000;
  int64_t wheel_odometry_period_ns = 20'000'000;
  int64_t imu_period_ns = 10'000'000;
  int64_t physics_step_ns = 1'000'000;

  double battery_v = 12.3;
  uint8_t motion_mode = 0x00;  // 0x211 D6: four-wheel differential

  // Errors: the body does (1 - slip) of the wheel motion.
  double linear_slip = 0.0;
  double angular_slip = 0.0;
  double gyro_bias_radps = 0.0;   // added to the z rate the gyro reports
  double gyro_noise_radps = 0.0;  // standard deviation per gyro sample
  double accel_noise_mps2 = 0.0;  // standard deviation per accelerometer axis and sample
  uint64_t seed = 1;
};

// Empty when usable, else a message naming the bad option.
[[nodiscard]] std::string_view Validate(const LimoBaseModelOptions& options);

// The model's ground truth.
struct LimoBaseTruth {
  int64_t time_ns = 0;
  double x_m = 0.0;
  double y_m = 0.0;
  double heading_rad = 0.0;  // unwrapped
  double linear_mps = 0.0;   // body
  double angular_radps = 0.0;
  double wheel_linear_mps = 0.0;  // what the wheels do (and 0x221 reports)
  double wheel_angular_radps = 0.0;
  double left_m = 0.0;  // accumulated wheel distances (0x311)
  double right_m = 0.0;
  double path_length_m = 0.0;  // distance the body travelled
  double turned_rad = 0.0;     // total absolute rotation of the body
};

struct LimoBaseModelCounters {
  uint64_t frames_received = 0;
  uint64_t motion_commands = 0;
  uint64_t ignored_commands = 0;  // 0x111 outside command mode
  uint64_t mode_requests = 0;     // 0x421
  uint64_t unknown_frames = 0;    // other ids, wrong length, error frames
  uint64_t command_timeouts = 0;  // the 500 ms stop engaged
  uint64_t frames_sent = 0;
  uint64_t send_failures = 0;
  uint64_t uart_bad_headers = 0;
  uint64_t uart_checksum_errors = 0;
  uint64_t silent_ignored_frames = 0;  // received while SetSilent(true)
};

class LimoBaseModel {
 public:
  LimoBaseModel(hal::CanBus& bus, const LimoBaseModelOptions& options);
  LimoBaseModel(hal::SerialPort& port, const LimoBaseModelOptions& options);
  ~LimoBaseModel();
  LimoBaseModel(const LimoBaseModel&) = delete;
  LimoBaseModel& operator=(const LimoBaseModel&) = delete;

  // Takes the received commands, runs the physics up to now_ns and sends what is due.
  void Step(int64_t now_ns);

  // The radio remote takes control (true) or hands it back (false: standby).
  void SetRemoteControl(bool remote);
  void SetRemoteVelocity(double linear_mps, double angular_radps);
  void SetErrorCode(uint16_t code);
  void SetBatteryVoltage(double volts);
  void SetVehicleState(uint8_t state);  // 0 normal, 1 emergency stop, 2 exception
  // A hung controller (true): no frames out, received frames ignored; physics runs on.
  void SetSilent(bool silent);

  [[nodiscard]] uint8_t control_mode() const;  // the 0x211 D1 value
  [[nodiscard]] LimoBaseTruth truth() const;
  [[nodiscard]] LimoBaseModelCounters counters() const;
  [[nodiscard]] const LimoBaseModelOptions& options() const { return options_; }

  // Runs Step() every options.physics_step_ns of `clock` on a thread until StopThread().
  [[nodiscard]] bool StartThread(hal::Clock& clock);
  void StopThread();

 private:
  using Payload = std::array<uint8_t, 8>;

  void ReceiveAll(int64_t now_ns);
  void Handle(uint32_t id, uint8_t dlc, const Payload& data, int64_t now_ns);
  void Physics(double dt_s);
  void EmitDue(int64_t now_ns);
  void SendFrame(uint32_t id, const Payload& data);
  bool PushUartByte(uint8_t byte, uint32_t* id, Payload* data);
  double Gaussian(double stddev);

  hal::CanBus* const bus_ = nullptr;
  hal::SerialPort* const port_ = nullptr;
  const LimoBaseModelOptions options_;

  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  LimoBaseTruth truth_;
  LimoBaseModelCounters counters_;
  bool started_ = false;
  int64_t physics_time_ns_ = 0;

  uint8_t control_mode_ = 0x00;  // standby at power-up
  bool remote_ = false;
  double remote_linear_ = 0.0;
  double remote_angular_ = 0.0;
  double target_linear_ = 0.0;
  double target_angular_ = 0.0;
  int64_t last_command_ns_ = 0;
  bool command_live_ = false;
  uint16_t error_code_ = 0;
  double battery_v_ = 0.0;
  uint8_t vehicle_state_ = 0;
  bool silent_ = false;
  double wheel_accel_mps2_ = 0.0;

  // IMU as the sensor sees it.
  double gyro_z_radps_ = 0.0;
  double imu_yaw_rad_ = 0.0;  // integrated measured rate
  int64_t last_imu_ns_ = 0;

  int64_t next_system_ns_ = 0;
  int64_t next_motion_ns_ = 0;
  int64_t next_wheel_ns_ = 0;
  int64_t next_imu_ns_ = 0;
  uint8_t system_count_ = 0;
  uint8_t imu_count_ = 0;
  uint8_t uart_count_ = 0;

  // UART receive state (serial transport only).
  std::array<uint8_t, 14> uart_window_{};
  std::size_t uart_size_ = 0;

  std::thread thread_;
  std::atomic<bool> running_{false};
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_LIMO_BASE_MODEL_H_
