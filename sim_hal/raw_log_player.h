#ifndef LIMO_SIM_HAL_RAW_LOG_PLAYER_H_
#define LIMO_SIM_HAL_RAW_LOG_PLAYER_H_

// sim::RawLogPlayer: serves a raw recording (sim_hal/raw_log.h) to the real drivers, so they
// decode its bytes as they did live. Advance() takes the next record from the reader and
// stages it: a lidar chunk for lidar_port().Read(), a received CAN frame for
// can_bus().Receive(). Each port moves its sim::SimClock (manual mode) to the record's time
// before it hands the record out, so the driver that reads the clock after a read (the
// lidar driver) sees the recorded time. The lidar and the CAN frames each get their own
// clock because the two streams interleave in a recording in the recorder's order, not in
// time order; a CAN frame carries its time in timestamp_ns anyway (limo::Chassis uses that).
//
// A port with nothing staged times out at once (Read with any timeout gives kTimeout, the
// clock unmoved). Writes and sends are accepted and counted (a decode-only driver makes
// none). A record whose time is behind its clock (a recording that went back in time) is
// served at the clock's time and counted in time_backsteps.
//
// Units: nanoseconds. Threads: one (the replay's). Ownership: borrows the reader and the
// clocks, which must outlive the player. Allocates: never.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "hal/can_bus.h"
#include "hal/serial_port.h"
#include "sim_hal/raw_log.h"
#include "sim_hal/sim_clock.h"

namespace sim {

struct RawLogPlayerCounters {
  uint64_t lidar_chunks = 0;  // staged
  uint64_t lidar_bytes = 0;
  uint64_t can_received = 0;  // staged
  uint64_t can_sent = 0;      // records of frames the chassis sent (not served)
  uint64_t lidar_resets = 0;
  uint64_t writes = 0;  // bytes or frames a driver wrote or sent to the player
  uint64_t time_backsteps = 0;
};

class RawLogPlayer {
 public:
  enum class Event : uint8_t {
    kLidarBytes,   // a chunk is staged on lidar_port()
    kLidarReset,   // the live driver reset its decoder here (tmini::Driver::ResetDecoder)
    kCanReceived,  // a frame is staged on can_bus()
    kCanSent,      // a frame the chassis sent (record()->frame); nothing is staged
    kEnd,          // the recording ended (status() says kEndOfLog, or the reader's error)
  };

  // `can_clock` may be null (the CAN side then moves no clock).
  RawLogPlayer(RawLogReader& reader, SimClock& lidar_clock, SimClock* can_clock = nullptr);
  RawLogPlayer(const RawLogPlayer&) = delete;
  RawLogPlayer& operator=(const RawLogPlayer&) = delete;

  // Reads the next record and stages it. What was staged before and not read is dropped.
  [[nodiscard]] Event Advance();
  // The record Advance() read last.
  [[nodiscard]] const RawLogRecord& record() const { return record_; }
  [[nodiscard]] RawLogStatus status() const { return status_; }

  [[nodiscard]] hal::SerialPort& lidar_port() { return lidar_port_; }
  [[nodiscard]] hal::CanBus& can_bus() { return can_bus_; }
  [[nodiscard]] bool lidar_staged() const { return lidar_size_ > lidar_begin_; }
  [[nodiscard]] bool can_staged() const { return can_staged_; }
  [[nodiscard]] const RawLogPlayerCounters& counters() const { return counters_; }

 private:
  class LidarPort final : public hal::SerialPort {
   public:
    explicit LidarPort(RawLogPlayer& player) : player_(player) {}
    [[nodiscard]] hal::SerialStatus Open(std::string_view, uint32_t) override;
    [[nodiscard]] hal::SerialStatus Reopen() override { return hal::SerialStatus::kOk; }
    void Close() override {}
    [[nodiscard]] bool IsOpen() const override { return true; }
    [[nodiscard]] bool Disconnected() const override { return false; }
    [[nodiscard]] hal::SerialResult Read(std::span<uint8_t> buffer, int64_t timeout_ns) override;
    [[nodiscard]] hal::SerialResult Write(std::span<const uint8_t> data) override;
    void FlushInput() override {}
    [[nodiscard]] hal::SerialCounters counters() const override { return counters_; }

   private:
    RawLogPlayer& player_;
    hal::SerialCounters counters_;
  };

  class PlayerCanBus final : public hal::CanBus {
   public:
    explicit PlayerCanBus(RawLogPlayer& player) : player_(player) {}
    [[nodiscard]] hal::CanStatus Send(const hal::CanFrame& frame) override;
    [[nodiscard]] hal::CanStatus Receive(hal::CanFrame* frame, int64_t timeout_ns) override;
    [[nodiscard]] hal::CanStatus SetFilters(std::span<const hal::CanFilter>) override {
      return hal::CanStatus::kOk;
    }
    [[nodiscard]] hal::CanBusState state() const override { return hal::CanBusState::kActive; }
    [[nodiscard]] hal::CanCounters counters() const override { return counters_; }

   private:
    RawLogPlayer& player_;
    hal::CanCounters counters_;
  };

  // Moves `clock` to `time_ns` (or counts a step back); returns the time served.
  int64_t MoveClock(SimClock* clock, int64_t time_ns);

  RawLogReader& reader_;
  SimClock& lidar_clock_;
  SimClock* const can_clock_;
  RawLogRecord record_;
  RawLogStatus status_ = RawLogStatus::kOk;
  std::array<uint8_t, kMaxLidarChunkBytes> lidar_bytes_{};
  std::size_t lidar_begin_ = 0;
  std::size_t lidar_size_ = 0;
  int64_t lidar_time_ns_ = 0;
  bool can_staged_ = false;
  hal::CanFrame can_frame_;
  RawLogPlayerCounters counters_;
  LidarPort lidar_port_{*this};
  PlayerCanBus can_bus_{*this};
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_RAW_LOG_PLAYER_H_
