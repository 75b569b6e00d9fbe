#ifndef LIMO_SIM_HAL_SIM_SERIAL_PORT_H_
#define LIMO_SIM_HAL_SIM_SERIAL_PORT_H_

// sim::SimSerialLink: an in-memory serial cable between a driver and a device model, with
// fault injection. It owns two endpoints, each a hal::SerialPort: host() for the driver
// (it starts closed; the driver calls Open()) and device() for the device model (it starts
// open at 230400 baud).
//
// Each direction is a fixed-capacity byte ring. Overflow policy: the bytes that do not fit
// are refused (discarded, as a UART receiver overrun loses them) and counted in
// SimSerialFaultCounters::overflow_bytes; the writer is not told, like on a real wire.
// Bytes written while the receiving endpoint is closed are discarded and counted too.
//
// Faults are set per direction and applied, byte by byte, in this order when a Write()
// puts bytes on the wire: split (a chunk boundary the reader cannot read across), drop,
// corrupt (XOR), then the ring. Byte offsets of faults count the bytes writers hand to
// Write() in that direction, from the next byte written on.
// Disconnect() unplugs the cable: both endpoints get kDisconnected, queued bytes are lost,
// the host's Reopen() gives kNoDevice until Reconnect(); the device endpoint is usable again
// right after Reconnect(), the host after a successful Reopen().
//
// Units: timeouts in nanoseconds of real time (Read with timeout 0 polls: it returns what
// is queued or kTimeout at once, so single-threaded tests with a SimClock never block).
// Threads: every member is thread-safe (one mutex per link, a condition variable per
// direction); one reader and one writer per endpoint as hal::SerialPort says.
// Ownership: the link owns its endpoints; it must outlive their users.
// Allocates: constructor only.

#include <array>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <random>
#include <span>
#include <string_view>
#include <vector>

#include "hal/serial_port.h"

namespace sim {

enum class Direction : uint8_t { kHostToDevice, kDeviceToHost };

// Faults injected on one direction of a link.
struct SimSerialFaultCounters {
  uint64_t split_boundaries = 0;  // chunk boundaries inserted
  uint64_t dropped_bytes = 0;     // bytes removed by DropNext() or the drop probability
  uint64_t corrupted_bytes = 0;   // bytes XORed by CorruptAt() or the corrupt probability
  uint64_t overflow_bytes = 0;    // bytes refused because the ring was full
  uint64_t discarded_closed = 0;  // bytes written while the receiver was closed or unplugged
};

class SimSerialLink;

// One end of a SimSerialLink. Open() accepts any non-empty path up to kMaxPathLength bytes
// and only 230400 and 460800 baud, like hal::TermiosSerialPort.
class SimSerialPort final : public hal::SerialPort {
 public:
  static constexpr std::size_t kMaxPathLength = 127;

  SimSerialPort(const SimSerialPort&) = delete;
  SimSerialPort& operator=(const SimSerialPort&) = delete;

  [[nodiscard]] hal::SerialStatus Open(std::string_view device, uint32_t baud) override;
  [[nodiscard]] hal::SerialStatus Reopen() override;
  void Close() override;
  [[nodiscard]] bool IsOpen() const override;
  [[nodiscard]] bool Disconnected() const override;
  [[nodiscard]] hal::SerialResult Read(std::span<uint8_t> buffer, int64_t timeout_ns) override;
  [[nodiscard]] hal::SerialResult Write(std::span<const uint8_t> data) override;
  void FlushInput() override;
  [[nodiscard]] hal::SerialCounters counters() const override;

  // The baud rate of the last successful Open() (0 before), and its path.
  [[nodiscard]] uint32_t baud() const;
  [[nodiscard]] std::string_view path() const;

 private:
  friend class SimSerialLink;
  SimSerialPort(SimSerialLink* link, int side) : link_(link), side_(side) {}

  SimSerialLink* const link_;
  const int side_;  // 0: host, 1: device
  // Guarded by link_->mutex_.
  bool open_ = false;
  bool disconnected_ = false;
  uint32_t baud_ = 0;
  std::array<char, kMaxPathLength + 1> path_{};
  std::size_t path_length_ = 0;
  bool ever_opened_ = false;
  hal::SerialCounters counters_;
};

class SimSerialLink {
 public:
  static constexpr std::size_t kMaxPendingCorruptions = 16;

  struct Options {
    std::size_t capacity = 4096;  // bytes per direction; must be > 0
    uint64_t seed = 1;            // for the random faults
  };

  SimSerialLink() : SimSerialLink(Options{}) {}
  explicit SimSerialLink(const Options& options);
  SimSerialLink(const SimSerialLink&) = delete;
  SimSerialLink& operator=(const SimSerialLink&) = delete;

  [[nodiscard]] SimSerialPort& host() { return host_; }
  [[nodiscard]] SimSerialPort& device() { return device_; }

  // Chunk boundaries: every `chunk_bytes` bytes of each write, starting a chunk at every
  // write (0 turns this off); once, before byte `offset` (> 0) of the next write; or before
  // each byte with probability p (0 turns this off).
  void SplitEvery(Direction direction, std::size_t chunk_bytes);
  void SplitNextWriteAt(Direction direction, std::size_t offset);
  void SplitRandomly(Direction direction, double probability);
  // Drops the next `count` bytes written; or each byte with probability p.
  void DropNext(Direction direction, uint64_t count);
  void SetDropProbability(Direction direction, double probability);
  // XORs the byte `offset` bytes after the next byte written with `mask` (non-zero).
  // Returns false (and injects nothing) when kMaxPendingCorruptions are pending already.
  [[nodiscard]] bool CorruptAt(Direction direction, uint64_t offset, uint8_t mask);
  // XORs each byte with probability p, with a random non-zero mask.
  void SetCorruptProbability(Direction direction, double probability);
  // Removes every fault of one direction (the counters stay).
  void ClearFaults(Direction direction);

  // Unplugs and plugs the cable back in.
  void Disconnect();
  void Reconnect();
  [[nodiscard]] bool connected() const;

  // Bytes waiting to be read in one direction.
  [[nodiscard]] std::size_t queued(Direction direction) const;
  [[nodiscard]] SimSerialFaultCounters fault_counters(Direction direction) const;

 private:
  friend class SimSerialPort;

  struct PendingCorruption {
    uint64_t position = 0;  // writer's byte position in this direction
    uint8_t mask = 0;
  };

  // One direction: the byte ring, its chunk boundaries and its faults.
  struct Pipe {
    std::vector<uint8_t> bytes;        // ring, sized in the constructor
    std::vector<uint64_t> boundaries;  // ring of stream positions, sized in the constructor
    std::size_t head = 0;              // index of the oldest unread byte
    std::size_t size = 0;              // unread bytes
    std::size_t boundary_head = 0;
    std::size_t boundary_count = 0;
    uint64_t read_position = 0;  // stream position of the oldest unread byte
    uint64_t written = 0;        // bytes handed to Write(), for fault offsets
    std::size_t split_every = 0;
    std::size_t split_next_at = 0;  // 0: none
    double split_probability = 0.0;
    uint64_t drop_next = 0;
    double drop_probability = 0.0;
    std::array<PendingCorruption, kMaxPendingCorruptions> corruptions{};
    std::size_t corruption_count = 0;
    double corrupt_probability = 0.0;
    SimSerialFaultCounters faults;
    std::condition_variable readable;  // bytes arrived, or a disconnect or close
  };

  [[nodiscard]] Pipe& PipeTo(int side) { return pipes_[side == 0 ? 1 : 0]; }
  [[nodiscard]] Pipe& PipeFrom(int side) { return pipes_[side == 0 ? 0 : 1]; }
  [[nodiscard]] Pipe& PipeOf(Direction d) { return pipes_[d == Direction::kHostToDevice ? 0 : 1]; }
  [[nodiscard]] SimSerialPort& Endpoint(int side) { return side == 0 ? host_ : device_; }
  [[nodiscard]] bool Chance(double probability);
  static void ClearPipe(Pipe& pipe);
  void PushBoundary(Pipe& pipe, uint64_t position);

  mutable std::mutex mutex_;
  std::mt19937_64 rng_;
  std::array<Pipe, 2> pipes_;  // [0]: host to device, [1]: device to host
  bool connected_ = true;
  SimSerialPort host_{this, 0};
  SimSerialPort device_{this, 1};
};

}  // namespace sim

#endif  // LIMO_SIM_HAL_SIM_SERIAL_PORT_H_
