#ifndef LIMO_DRIVERS_TMINI_LIDAR_DRIVER_H_
#define LIMO_DRIVERS_TMINI_LIDAR_DRIVER_H_

// tmini::Driver: the T-mini Pro on a hal::SerialPort: the bring-up sequence, then the read
// loop that turns the byte stream into core::LaserScan revolutions (tmini::ScanParser and
// tmini::RevolutionAssembler), with a watchdog and reconnection.
//
// Bring-up (reference section 5.4): stop (A5 00, 5 ms, A5 65, 5 ms), flush; device info
// (A5 90) with retries, each with a timeout; the model code must be 150 (T-mini Pro), and
// another or unknown model, or a device that streams without answering (a one-way lidar
// such as the X2L), is reported as such; health (A5 92), refusing to start on an error
// state and naming its code; optionally the scan frequency (A5 0D, then steps of 1 and
// 0.1 Hz); start (A5 60) and its `A5 5A 05 00 00 40 81` header.
// Run: Poll() reads, parses and assembles. When no valid packet arrives for
// Options::watchdog_ns, scanning is restarted (stop, start). A disconnect leads to Reopen()
// with exponential backoff, then a new bring-up.
// Decode-only (replay of a recording, sim::RawLogPlayer): BeginDecoding() instead of
// BringUp(); Poll() then reads and decodes only: it never sends a command, never restarts
// and never reopens. ResetDecoder() resets the decoder where the recording says the live
// driver did.
//
// Times: the bytes of one read carry the clock's time right after that read, also when
// part of them is decoded at a later Poll() (after a revolution completed in the middle of
// the chunk), so that a replay that serves the same chunks at the same times decodes the
// same scans. A ByteObserver sees every chunk read, with that time, and every decoder reset
// (bring-up, watchdog restart, reconnect, and the start of the scan stream right after the
// start command's reply: the bytes before it in the same read are seen as a chunk of their
// own, then the reset, then the rest), so that the bytes seen after the last reset are
// exactly the bytes the decoder was fed.
//
// Units: nanoseconds of the hal::Clock, hertz. Threads: one (the lidar reader thread);
// counters() may be read by the same thread only. Ownership: borrows the port, the clock and
// the observer. Allocates: never (every buffer is a member sized at compile time).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "core/laser_scan.h"
#include "drivers/tmini_lidar/protocol.h"
#include "drivers/tmini_lidar/revolution_assembler.h"
#include "drivers/tmini_lidar/scan_parser.h"
#include "hal/clock.h"
#include "hal/serial_port.h"

namespace tmini {

inline constexpr uint32_t kBaudRate = 230400;

struct DriverOptions {
  int64_t reply_timeout_ns = 500'000'000;  // per command
  int device_info_attempts = 3;
  bool require_tmini_pro = true;                  // refuse model codes other than 150
  double target_frequency_hz = 0.0;               // 0: leave the device's frequency; else 6..12
  int64_t watchdog_ns = 1'000'000'000;            // no valid packet for this long: restart
  int64_t first_packet_grace_ns = 2'000'000'000;  // after a start, for the motor to spin up
  int64_t reopen_backoff_min_ns = 100'000'000;
  int64_t reopen_backoff_max_ns = 2'000'000'000;
  ScanParser::Options parser;
  RevolutionAssemblerOptions assembler;
};

// Empty when the options are usable, otherwise what is wrong with them.
[[nodiscard]] std::string_view Validate(const DriverOptions& options);

enum class BringUpStatus : uint8_t {
  kOk,
  kSerialError,          // the port failed (see BringUpResult::serial)
  kNoReply,              // nothing answered the device-info command
  kStreamsWithoutReply,  // bytes arrive, but no reply: a one-way lidar (X2L) or wrong baud
  kWrongModel,           // a known YDLIDAR model that is not a T-mini Pro
  kUnknownModel,         // a model code this driver does not know
  kNoHealthReply,
  kHealthError,      // health status 2 (error); BringUpResult::health has the code
  kFrequencyFailed,  // the frequency commands did not reach the target
  kNoScanReply,      // no `A5 5A .. 81` header after the start command
};

[[nodiscard]] std::string_view ToString(BringUpStatus status);

struct BringUpResult {
  BringUpStatus status = BringUpStatus::kOk;
  hal::SerialStatus serial = hal::SerialStatus::kOk;
  bool have_device_info = false;
  DeviceInfo device_info{};
  bool have_health = false;
  Health health{};
  double frequency_hz = 0.0;  // the set frequency read back (0 if not read)
};

// Writes a one-line description of `result` ("model 151 (T-mini Plus) is not a T-mini Pro
// (150)") into `out` with a terminating NUL; returns its length.
std::size_t Describe(const BringUpResult& result, std::span<char> out);

enum class PollStatus : uint8_t {
  kScan,          // a revolution was completed into *scan
  kNoScan,        // bytes or a timeout, but no complete revolution yet
  kRestarted,     // the watchdog restarted scanning
  kDisconnected,  // the device went away; Poll() keeps trying to reopen it
  kReconnected,   // reopened and brought up again
  kFailed,        // the bring-up after a reopen failed for a reason retrying cannot fix
  kNotStarted,    // BringUp() (or BeginDecoding()) has not succeeded
};

struct DriverCounters {
  uint64_t bytes = 0;
  uint64_t packets_ok = 0;
  uint64_t checksum_errors = 0;
  uint64_t resyncs = 0;
  uint64_t bytes_discarded = 0;
  uint64_t revolutions = 0;
  uint64_t short_revolutions = 0;
  uint64_t watchdog_restarts = 0;
  uint64_t disconnects = 0;
  uint64_t reopens = 0;
  uint64_t bring_up_failures = 0;
  uint64_t scans_overwritten = 0;  // a second revolution completed before Poll() returned
};

// Sees every chunk of bytes the driver reads (a capture, a recording), and every reset of
// its decoder state.
class ByteObserver {
 public:
  virtual ~ByteObserver() = default;
  virtual void OnBytes(std::span<const uint8_t> bytes, int64_t time_ns) = 0;
  // The parser and assembler were reset; the bytes seen after this are decoded from scratch.
  virtual void OnDecoderReset(int64_t time_ns) { (void)time_ns; }
};

class Driver final : private PacketSink {
 public:
  // The port must be open (at kBaudRate). The options must pass Validate().
  Driver(hal::SerialPort& port, hal::Clock& clock, const DriverOptions& options);

  // Runs the bring-up sequence and starts scanning.
  [[nodiscard]] BringUpResult BringUp();
  // Reads for up to `timeout_ns` (once), handles the watchdog and reconnection.
  [[nodiscard]] PollStatus Poll(core::LaserScan* scan, int64_t timeout_ns);
  // Stops scanning (A5 00, A5 65) and flushes (in decode-only mode: only stops decoding).
  void Stop();

  // Decode-only mode (replaying recorded bytes): from now on Poll() reads and decodes, and
  // never sends a command, restarts or reconnects. Resets the decoder.
  void BeginDecoding();
  // Forgets the parser's and assembler's state and the bytes not fed yet (and tells the
  // observer, with the clock's time or `time_ns`).
  void ResetDecoder();
  void ResetDecoder(int64_t time_ns);

  void set_observer(ByteObserver* observer) { observer_ = observer; }
  [[nodiscard]] DriverCounters counters() const;
  [[nodiscard]] const BringUpResult& last_bring_up() const { return last_bring_up_; }
  [[nodiscard]] bool scanning() const { return state_ == State::kScanning; }
  [[nodiscard]] bool decoding() const { return state_ == State::kDecoding; }

 private:
  enum class State : uint8_t { kIdle, kScanning, kDecoding, kReconnecting, kFailed };

  void OnPacket(const ScanPacket& packet) override;
  // Sends a command; false (and *status set) on a port failure.
  [[nodiscard]] bool Send(std::span<const uint8_t> bytes, hal::SerialStatus* status);
  void SendStop();
  // Waits for a reply of `type`; the bytes after it go to the scan parser when
  // `feed_rest` is set. Returns kOk, kTimeout or the port's failure.
  [[nodiscard]] hal::SerialStatus AwaitReply(uint8_t type, bool feed_rest, uint64_t* bytes_seen);
  [[nodiscard]] bool StartScan(BringUpResult* result);
  [[nodiscard]] bool SetFrequency(BringUpResult* result);
  // Feeds the pending bytes (read at pending_time_ns_) to the parser, stopping after a
  // revolution.
  void FeedPending();
  void EnterReconnecting(int64_t now_ns);

  hal::SerialPort& port_;
  hal::Clock& clock_;
  const DriverOptions options_;
  ScanParser parser_;
  RevolutionAssembler assembler_;
  ReplyParser reply_;
  ByteObserver* observer_ = nullptr;
  State state_ = State::kIdle;
  BringUpResult last_bring_up_{};
  std::array<uint8_t, 512> read_buffer_{};
  std::size_t pending_begin_ = 0;  // bytes read_buffer_[begin, end) not fed yet
  std::size_t pending_end_ = 0;
  int64_t pending_time_ns_ = 0;  // the clock's time after the read that got them
  int64_t last_packet_ns_ = 0;
  int64_t next_reopen_ns_ = 0;
  int64_t backoff_ns_ = 0;
  core::LaserScan* scan_out_ = nullptr;  // set while Poll() feeds the parser
  bool scan_ready_ = false;
  core::LaserScan discard_scan_;  // where revolutions go outside Poll()
  DriverCounters counters_{};
};

}  // namespace tmini

#endif  // LIMO_DRIVERS_TMINI_LIDAR_DRIVER_H_
