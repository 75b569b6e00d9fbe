#ifndef LIMO_HAL_SERIAL_PORT_H_
#define LIMO_HAL_SERIAL_PORT_H_

// hal::SerialPort: a raw 8N1 byte stream to one device (the T-mini Pro lidar, the LIMO
// UART bridge). Implementations: hal::TermiosSerialPort (Linux), sim::SimSerialPort.
//
// Units: timeouts in nanoseconds, baud in bit/s. Threads: one reader and one writer may
// call Read() and Write() concurrently; Open/Close/Reopen from the owning thread only.
// Allocates: never (implementations keep the device path in a fixed buffer).

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace hal {

enum class SerialStatus : uint8_t {
  kOk,
  kTimeout,          // nothing arrived within the timeout
  kDisconnected,     // the device went away (USB unplug, the other end closed)
  kNotOpen,          // Open() was not called or failed, or Close() was called
  kInvalidArgument,  // an unsupported baud rate, an empty or too long path
  kBusy,             // another process holds the device (exclusive open)
  kNoDevice,         // the path does not exist (yet)
  kIoError,          // any other failure of the operating system
};

[[nodiscard]] constexpr std::string_view ToString(SerialStatus s) {
  switch (s) {
    case SerialStatus::kOk:
      return "ok";
    case SerialStatus::kTimeout:
      return "timeout";
    case SerialStatus::kDisconnected:
      return "disconnected";
    case SerialStatus::kNotOpen:
      return "not open";
    case SerialStatus::kInvalidArgument:
      return "invalid argument";
    case SerialStatus::kBusy:
      return "device busy";
    case SerialStatus::kNoDevice:
      return "no such device";
    case SerialStatus::kIoError:
      return "I/O error";
  }
  return "unknown";
}

struct SerialResult {
  SerialStatus status = SerialStatus::kOk;
  std::size_t bytes = 0;  // bytes read or written, also on a partial failure
};

struct SerialCounters {
  uint64_t bytes_read = 0;
  uint64_t bytes_written = 0;
  uint64_t read_timeouts = 0;
  uint64_t io_errors = 0;
  uint64_t disconnects = 0;
  uint64_t reopens = 0;  // successful reopens after a disconnect
};

class SerialPort {
 public:
  virtual ~SerialPort() = default;

  // Opens `device` in raw 8N1 mode at `baud` (230400 and 460800 are supported everywhere).
  [[nodiscard]] virtual SerialStatus Open(std::string_view device, uint32_t baud) = 0;
  // Opens the device of the last successful Open() again, after a disconnect.
  [[nodiscard]] virtual SerialStatus Reopen() = 0;
  virtual void Close() = 0;
  [[nodiscard]] virtual bool IsOpen() const = 0;
  // True from the moment a disconnect is seen until a Reopen() succeeds.
  [[nodiscard]] virtual bool Disconnected() const = 0;

  // Waits up to `timeout_ns` for at least one byte, then returns what is available, at
  // most buffer.size() bytes. A timeout returns kTimeout with zero bytes.
  [[nodiscard]] virtual SerialResult Read(std::span<uint8_t> buffer, int64_t timeout_ns) = 0;
  // Writes all of `data` (or fails); returns the bytes written.
  [[nodiscard]] virtual SerialResult Write(std::span<const uint8_t> data) = 0;
  // Discards whatever has been received and not read yet.
  virtual void FlushInput() = 0;

  [[nodiscard]] virtual SerialCounters counters() const = 0;
};

}  // namespace hal

#endif  // LIMO_HAL_SERIAL_PORT_H_
