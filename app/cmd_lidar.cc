// limo-mapper lidar decode|capture: inspect and record T-mini Pro serial captures.

#include "app/cmd_lidar.h"

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "app/commands.h"
#include "core/laser_scan.h"
#include "drivers/tmini_lidar/driver.h"
#include "drivers/tmini_lidar/revolution_assembler.h"
#include "drivers/tmini_lidar/scan_parser.h"
#include "hal/clock.h"
#include "hal/linux/termios_serial_port.h"

namespace app {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f != nullptr) std::fclose(f);
  }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

struct DecodeCounters {
  uint64_t bytes = 0;
  uint64_t packets = 0;
  uint64_t zero_packets = 0;
  uint64_t checksum_errors = 0;
  uint64_t bad_check_bits = 0;
  uint64_t bad_sample_counts = 0;
  uint64_t resyncs = 0;
  uint64_t bytes_discarded = 0;
  uint64_t revolutions = 0;
  uint64_t short_revolutions = 0;
};

void PrintCounters(const DecodeCounters& c, std::FILE* err) {
  std::fprintf(err,
               "{\"packets\": %llu, \"checksum_errors\": %llu, \"resyncs\": %llu, "
               "\"bytes_discarded\": %llu, \"revolutions\": %llu, \"bytes\": %llu, "
               "\"zero_packets\": %llu, \"bad_check_bits\": %llu, \"bad_sample_counts\": %llu, "
               "\"short_revolutions\": %llu}\n",
               static_cast<unsigned long long>(c.packets),
               static_cast<unsigned long long>(c.checksum_errors),
               static_cast<unsigned long long>(c.resyncs),
               static_cast<unsigned long long>(c.bytes_discarded),
               static_cast<unsigned long long>(c.revolutions),
               static_cast<unsigned long long>(c.bytes),
               static_cast<unsigned long long>(c.zero_packets),
               static_cast<unsigned long long>(c.bad_check_bits),
               static_cast<unsigned long long>(c.bad_sample_counts),
               static_cast<unsigned long long>(c.short_revolutions));
}

// Prints every point of every valid packet and assembles revolutions for the counters.
class PointPrinter : public tmini::PacketSink {
 public:
  PointPrinter(std::FILE* out, bool jsonl, const tmini::RevolutionAssemblerOptions& options)
      : out_(out), jsonl_(jsonl), assembler_(options) {}

  void OnPacket(const tmini::ScanPacket& packet) override {
    if (packet.zero_packet) ++revolution_;
    for (const tmini::ScanSample& s : packet.Samples()) {
      const double range_m = s.distance_mm / 1000.0;
      if (jsonl_) {
        std::fprintf(out_,
                     "{\"revolution\": %lld, \"angle_deg\": %.6f, \"range_m\": %.3f, "
                     "\"intensity\": %u, \"flag\": %u}\n",
                     static_cast<long long>(revolution_), s.angle_deg, range_m, s.intensity,
                     s.flag);
      } else {
        std::fprintf(out_, "%lld,%.6f,%.3f,%u,%u\n", static_cast<long long>(revolution_),
                     s.angle_deg, range_m, s.intensity, s.flag);
      }
    }
    (void)assembler_.Add(packet, &scan_);
  }

  [[nodiscard]] const tmini::RevolutionAssembler& assembler() const { return assembler_; }

 private:
  std::FILE* out_;
  bool jsonl_;
  int64_t revolution_ = -1;
  tmini::RevolutionAssembler assembler_;
  core::LaserScan scan_;
};

DecodeCounters Collect(const tmini::ScanParserCounters& p, const tmini::RevolutionCounters& a) {
  DecodeCounters c;
  c.bytes = p.bytes;
  c.packets = p.packets_ok;
  c.zero_packets = p.zero_packets;
  c.checksum_errors = p.checksum_errors;
  c.bad_check_bits = p.bad_check_bits;
  c.bad_sample_counts = p.bad_sample_counts;
  c.resyncs = p.resyncs;
  c.bytes_discarded = p.bytes_discarded;
  c.revolutions = a.revolutions;
  c.short_revolutions = a.short_revolutions;
  return c;
}

// Writes every byte the driver reads to a file.
class FileRecorder : public tmini::ByteObserver {
 public:
  explicit FileRecorder(std::FILE* file) : file_(file) {}
  void OnBytes(std::span<const uint8_t> bytes, int64_t /*time_ns*/) override {
    if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) failed_ = true;
    written_ += bytes.size();
  }
  [[nodiscard]] bool failed() const { return failed_; }
  [[nodiscard]] uint64_t written() const { return written_; }

 private:
  std::FILE* file_;
  bool failed_ = false;
  uint64_t written_ = 0;
};

}  // namespace

int RunLidarDecode(const LidarDecodeArgs& args, std::FILE* out, std::FILE* err) {
  if (args.format != "csv" && args.format != "jsonl") {
    std::fprintf(err, "lidar decode: --format must be csv or jsonl, not '%s'\n",
                 args.format.c_str());
    return kExitUsage;
  }
  File in(std::fopen(args.file.c_str(), "rb"));
  if (!in) {
    std::fprintf(err, "lidar decode: cannot open %s: %s\n", args.file.c_str(),
                 std::strerror(errno));
    return kExitFailure;
  }
  tmini::RevolutionAssemblerOptions options;
  options.min_beams = args.min_beams;
  options.min_range_m = 0.0;
  options.max_range_m = 16.384;
  tmini::ScanParser parser;
  PointPrinter printer(out, args.format == "jsonl", options);
  if (args.format == "csv") {
    std::fputs("revolution,angle_deg,range_m,intensity,flag\n", out);
  }
  std::vector<uint8_t> buffer(1 << 16);
  int64_t t = 0;
  for (;;) {
    const std::size_t n = std::fread(buffer.data(), 1, buffer.size(), in.get());
    if (n > 0) {
      // Time is not recorded in a raw capture; the byte position stands in for it (one
      // byte of 230400 8N1 takes 43.4 us), so that revolutions are not split by gaps.
      parser.Feed(std::span<const uint8_t>(buffer.data(), n), t, printer);
      t += static_cast<int64_t>(n) * 43'403;
    }
    if (n < buffer.size()) break;
  }
  const bool read_error = std::ferror(in.get()) != 0;
  std::fflush(out);
  PrintCounters(Collect(parser.counters(), printer.assembler().counters()), err);
  if (read_error) {
    std::fprintf(err, "lidar decode: error reading %s\n", args.file.c_str());
    return kExitFailure;
  }
  if (parser.counters().packets_ok == 0) {
    std::fprintf(err, "lidar decode: %s: no valid T-mini Pro packet in %llu bytes\n",
                 args.file.c_str(), static_cast<unsigned long long>(parser.counters().bytes));
    return kExitFailure;
  }
  return kExitOk;
}

int RunLidarCapture(const LidarCaptureArgs& args, hal::SerialPort& port, hal::Clock& clock,
                    std::FILE* err) {
  if (!(args.seconds > 0.0) || !(args.seconds <= 86400.0)) {
    std::fprintf(err, "lidar capture: --seconds must be in (0, 86400], not %g\n", args.seconds);
    return kExitUsage;
  }
  if (args.frequency_hz != 0.0 && !(args.frequency_hz >= 6.0 && args.frequency_hz <= 12.0)) {
    std::fprintf(err, "lidar capture: --frequency must be 6..12 Hz, not %g\n", args.frequency_hz);
    return kExitUsage;
  }
  const hal::SerialStatus open = port.Open(args.device, tmini::kBaudRate);
  if (open != hal::SerialStatus::kOk) {
    const auto why = hal::ToString(open);
    std::fprintf(err, "lidar capture: cannot open %s: %.*s\n", args.device.c_str(),
                 static_cast<int>(why.size()), why.data());
    return kExitFailure;
  }
  File file(std::fopen(args.out.c_str(), "wb"));
  if (!file) {
    std::fprintf(err, "lidar capture: cannot write %s: %s\n", args.out.c_str(),
                 std::strerror(errno));
    port.Close();
    return kExitFailure;
  }
  tmini::DriverOptions options;
  options.target_frequency_hz = args.frequency_hz;
  auto driver = std::make_unique<tmini::Driver>(port, clock, options);
  FileRecorder recorder(file.get());
  driver->set_observer(&recorder);
  const tmini::BringUpResult bring_up = driver->BringUp();
  char text[320];
  tmini::Describe(bring_up, text);
  if (bring_up.status != tmini::BringUpStatus::kOk) {
    std::fprintf(err, "lidar capture: %s: %s\n", args.device.c_str(), text);
    driver->Stop();
    port.Close();
    file.reset();
    std::remove(args.out.c_str());
    return kExitFailure;
  }
  std::fprintf(err, "lidar capture: %s: %s\n", args.device.c_str(), text);
  auto scan = std::make_unique<core::LaserScan>();
  const int64_t end = clock.NowNs() + static_cast<int64_t>(std::llround(args.seconds * 1e9));
  bool failed = false;
  while (clock.NowNs() < end && !recorder.failed()) {
    const int64_t left = end - clock.NowNs();
    const tmini::PollStatus s = driver->Poll(scan.get(), std::min<int64_t>(left, 100'000'000));
    if (s == tmini::PollStatus::kFailed) {
      tmini::Describe(driver->last_bring_up(), text);
      std::fprintf(err, "lidar capture: %s: after a reconnect: %s\n", args.device.c_str(), text);
      failed = true;
      break;
    }
  }
  driver->set_observer(nullptr);
  driver->Stop();
  port.Close();
  const tmini::DriverCounters c = driver->counters();
  std::fprintf(
      err,
      "{\"bytes\": %llu, \"packets\": %llu, \"checksum_errors\": %llu, \"resyncs\": %llu, "
      "\"bytes_discarded\": %llu, \"revolutions\": %llu, \"short_revolutions\": %llu, "
      "\"watchdog_restarts\": %llu, \"disconnects\": %llu, \"reopens\": %llu}\n",
      static_cast<unsigned long long>(c.bytes), static_cast<unsigned long long>(c.packets_ok),
      static_cast<unsigned long long>(c.checksum_errors),
      static_cast<unsigned long long>(c.resyncs),
      static_cast<unsigned long long>(c.bytes_discarded),
      static_cast<unsigned long long>(c.revolutions),
      static_cast<unsigned long long>(c.short_revolutions),
      static_cast<unsigned long long>(c.watchdog_restarts),
      static_cast<unsigned long long>(c.disconnects), static_cast<unsigned long long>(c.reopens));
  if (std::fflush(file.get()) != 0 || recorder.failed()) {
    std::fprintf(err, "lidar capture: writing %s failed: %s\n", args.out.c_str(),
                 std::strerror(errno));
    return kExitFailure;
  }
  std::fprintf(err, "lidar capture: wrote %llu bytes to %s\n",
               static_cast<unsigned long long>(recorder.written()), args.out.c_str());
  return failed ? kExitFailure : kExitOk;
}

void AddLidarCommand(CLI::App& parent, int* exit_code) {
  CLI::App* lidar = parent.add_subcommand("lidar", "T-mini Pro lidar tools: decode, capture");
  lidar->require_subcommand(1);

  auto decode_args = std::make_shared<LidarDecodeArgs>();
  CLI::App* decode = lidar->add_subcommand(
      "decode",
      "Decode a raw capture (the serial bytes as received) into one line per point: revolution "
      "(-1 before the first zero packet), angle_deg (device, clockwise), range_m (0: no "
      "return), intensity, flag. The counters go to stderr as one JSON object.");
  decode->add_option("FILE", decode_args->file, "raw capture file")->required();
  decode->add_option("--format", decode_args->format, "csv or jsonl")
      ->check(CLI::IsMember({"csv", "jsonl"}))
      ->capture_default_str();
  decode
      ->add_option("--min-beams", decode_args->min_beams,
                   "revolutions with fewer beams are counted as short")
      ->check(CLI::Range(1, 2048))
      ->capture_default_str();
  decode->callback(
      [decode_args, exit_code] { *exit_code = RunLidarDecode(*decode_args, stdout, stderr); });

  auto capture_args = std::make_shared<LidarCaptureArgs>();
  CLI::App* capture = lidar->add_subcommand(
      "capture", "Run the bring-up on a real T-mini Pro and record the raw serial bytes");
  capture->add_option("--device", capture_args->device, "serial device, e.g. /dev/ttyUSB0")
      ->required();
  capture->add_option("--seconds", capture_args->seconds, "how long to record")
      ->required()
      ->check(CLI::Range(1e-3, 86400.0));
  capture->add_option("--out", capture_args->out, "output file")->required();
  capture->add_option("--frequency", capture_args->frequency_hz,
                      "set the scan frequency first (6..12 Hz; default: leave it)");
  capture->callback([capture_args, exit_code] {
    hal::TermiosSerialPort port;
    hal::MonotonicClock clock;
    *exit_code = RunLidarCapture(*capture_args, port, clock, stderr);
  });
}

}  // namespace app
