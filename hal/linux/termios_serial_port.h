#ifndef LIMO_HAL_LINUX_TERMIOS_SERIAL_PORT_H_
#define LIMO_HAL_LINUX_TERMIOS_SERIAL_PORT_H_

// hal::TermiosSerialPort: a hal::SerialPort on a Linux tty (a USB serial adapter, the
// board's UART, or a pseudo-terminal in tests).
//
// Open() opens the path O_RDWR|O_NOCTTY|O_NONBLOCK|O_CLOEXEC, takes it exclusively
// (TIOCEXCL and a non-blocking flock, so a second open by any process of ours gets kBusy,
// also as root, who passes TIOCEXCL), and sets raw 8N1: cfmakeraw, CS8, CLOCAL|CREAD, no
// hardware or software flow control, VMIN=0/VTIME=0; waits use ppoll() with nanosecond
// timeouts. Only 230400 and 460800 baud (others: kInvalidArgument).
// A read that returns 0, the errors EIO/ENXIO/ENODEV, or POLLHUP/POLLERR mean the device
// went away: Disconnected() turns true (counted in counters().disconnects) and Read/Write
// give kDisconnected until Reopen() succeeds. Reopen() opens the same path with the same
// settings: kNoDevice while the path is absent, kOk once it is back.
//
// Units: timeouts in nanoseconds, baud in bit/s.
// Threads: one reader and one writer may call Read() and Write() concurrently;
// Open/Reopen/Close/FlushInput from the owning thread only.
// Ownership: owns the file descriptor; the destructor closes it.
// Allocates: never (the path lives in a fixed array).

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "hal/serial_port.h"

namespace hal {

class TermiosSerialPort final : public SerialPort {
 public:
  static constexpr std::size_t kMaxPathLength = 255;
  // How long Write() waits for room in the kernel's output buffer before it gives up.
  static constexpr int64_t kWriteTimeoutNs = 1'000'000'000;

  TermiosSerialPort() = default;
  ~TermiosSerialPort() override;
  TermiosSerialPort(const TermiosSerialPort&) = delete;
  TermiosSerialPort& operator=(const TermiosSerialPort&) = delete;

  [[nodiscard]] SerialStatus Open(std::string_view device, uint32_t baud) override;
  [[nodiscard]] SerialStatus Reopen() override;
  void Close() override;
  [[nodiscard]] bool IsOpen() const override;
  [[nodiscard]] bool Disconnected() const override;
  [[nodiscard]] SerialResult Read(std::span<uint8_t> buffer, int64_t timeout_ns) override;
  [[nodiscard]] SerialResult Write(std::span<const uint8_t> data) override;
  void FlushInput() override;
  [[nodiscard]] SerialCounters counters() const override;

  // The errno of the last failure (0 when there was none), for messages.
  [[nodiscard]] int last_errno() const { return last_errno_.load(); }
  // The path of the last successful Open(), and the descriptor (-1 when closed; for tests
  // and diagnostics, not for I/O behind the port's back).
  [[nodiscard]] std::string_view path() const { return {path_.data(), path_length_}; }
  [[nodiscard]] int fd() const { return fd_.load(); }

 private:
  [[nodiscard]] SerialStatus OpenPath();
  void CloseFd();
  void MarkDisconnected();
  [[nodiscard]] SerialStatus Fail(int error);

  std::array<char, kMaxPathLength + 1> path_{};
  std::size_t path_length_ = 0;
  uint32_t baud_ = 0;
  bool opened_ = false;  // Open() succeeded and Close() was not called
  std::atomic<int> fd_{-1};
  std::atomic<bool> disconnected_{false};
  std::atomic<int> last_errno_{0};
  std::atomic<uint64_t> bytes_read_{0};
  std::atomic<uint64_t> bytes_written_{0};
  std::atomic<uint64_t> read_timeouts_{0};
  std::atomic<uint64_t> io_errors_{0};
  std::atomic<uint64_t> disconnects_{0};
  std::atomic<uint64_t> reopens_{0};
};

}  // namespace hal

#endif  // LIMO_HAL_LINUX_TERMIOS_SERIAL_PORT_H_
