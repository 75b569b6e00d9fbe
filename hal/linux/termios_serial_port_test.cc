#include "hal/linux/termios_serial_port.h"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

namespace hal {
namespace {

// A pseudo-terminal pair: our port opens the slave, the test plays the device on the master.
class Pty {
 public:
  Pty() {
    master_ = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) {
      ADD_FAILURE() << "no pseudo-terminal: " << std::strerror(errno);
      return;
    }
    std::array<char, 128> name{};
    if (ptsname_r(master_, name.data(), name.size()) != 0) {
      ADD_FAILURE() << "ptsname_r: " << std::strerror(errno);
      return;
    }
    slave_path_ = name.data();
  }
  ~Pty() { CloseMaster(); }
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;

  void CloseMaster() {
    if (master_ >= 0) {
      ::close(master_);
      master_ = -1;
    }
  }
  [[nodiscard]] int master() const { return master_; }
  [[nodiscard]] const std::string& slave_path() const { return slave_path_; }

  void WriteAll(std::span<const uint8_t> data) const {
    std::size_t done = 0;
    while (done < data.size()) {
      const ssize_t n = ::write(master_, data.data() + done, data.size() - done);
      ASSERT_GT(n, 0) << std::strerror(errno);
      done += static_cast<std::size_t>(n);
    }
  }
  // Reads exactly `count` bytes from the master (within a second).
  std::vector<uint8_t> ReadExactly(std::size_t count) const {
    std::vector<uint8_t> out;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (out.size() < count && std::chrono::steady_clock::now() < deadline) {
      pollfd p{master_, POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) {
        continue;
      }
      std::array<uint8_t, 512> buffer{};
      const ssize_t n = ::read(master_, buffer.data(), std::min(buffer.size(), count - out.size()));
      if (n > 0) {
        out.insert(out.end(), buffer.begin(), buffer.begin() + n);
      }
    }
    return out;
  }

 private:
  int master_ = -1;
  std::string slave_path_;
};

std::vector<uint8_t> AllByteValues() {
  std::vector<uint8_t> v(256);
  std::iota(v.begin(), v.end(), 0);
  return v;
}

// Reads from the port until `count` bytes came or a second passed.
std::vector<uint8_t> ReadFromPort(TermiosSerialPort& port, std::size_t count) {
  std::vector<uint8_t> out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  std::array<uint8_t, 64> buffer{};
  while (out.size() < count && std::chrono::steady_clock::now() < deadline) {
    const SerialResult r = port.Read(buffer, 100'000'000);
    if (r.status == SerialStatus::kTimeout) {
      continue;
    }
    EXPECT_EQ(r.status, SerialStatus::kOk);
    if (r.status != SerialStatus::kOk) {
      break;
    }
    out.insert(out.end(), buffer.begin(), buffer.begin() + r.bytes);
  }
  return out;
}

speed_t OutputSpeed(int fd) {
  termios tio{};
  EXPECT_EQ(tcgetattr(fd, &tio), 0);
  return cfgetospeed(&tio);
}

TEST(TermiosSerialPortTest, EveryByteValuePassesBothWays) {
  Pty pty;
  TermiosSerialPort port;
  ASSERT_EQ(port.Open(pty.slave_path(), 230400), SerialStatus::kOk);
  EXPECT_TRUE(port.IsOpen());
  EXPECT_EQ(port.path(), pty.slave_path());
  const std::vector<uint8_t> all = AllByteValues();

  pty.WriteAll(all);
  EXPECT_EQ(ReadFromPort(port, all.size()), all);

  const SerialResult w = port.Write(all);
  ASSERT_EQ(w.status, SerialStatus::kOk);
  EXPECT_EQ(w.bytes, all.size());
  EXPECT_EQ(pty.ReadExactly(all.size()), all);

  EXPECT_EQ(port.counters().bytes_read, 256u);
  EXPECT_EQ(port.counters().bytes_written, 256u);
}

TEST(TermiosSerialPortTest, RawModeSettings) {
  Pty pty;
  TermiosSerialPort port;
  ASSERT_EQ(port.Open(pty.slave_path(), 460800), SerialStatus::kOk);
  termios tio{};
  ASSERT_EQ(tcgetattr(port.fd(), &tio), 0);
  EXPECT_EQ(tio.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_NE(tio.c_cflag & CLOCAL, 0u);
  EXPECT_NE(tio.c_cflag & CREAD, 0u);
  EXPECT_EQ(tio.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0u);
  EXPECT_EQ(tio.c_iflag & (IXON | IXOFF | ICRNL | ISTRIP), 0u);
  EXPECT_EQ(tio.c_lflag & (ICANON | ECHO | ISIG), 0u);
  EXPECT_EQ(tio.c_oflag & OPOST, 0u);
  EXPECT_EQ(tio.c_cc[VMIN], 0);
  EXPECT_EQ(tio.c_cc[VTIME], 0);
  const int flags = fcntl(port.fd(), F_GETFL);
  EXPECT_NE(flags & O_NONBLOCK, 0);
  EXPECT_NE(fcntl(port.fd(), F_GETFD) & FD_CLOEXEC, 0);
}

TEST(TermiosSerialPortTest, BothBaudRatesAreSet) {
  Pty pty;
  TermiosSerialPort port;
  ASSERT_EQ(port.Open(pty.slave_path(), 230400), SerialStatus::kOk);
  EXPECT_EQ(OutputSpeed(port.fd()), static_cast<speed_t>(B230400));
  ASSERT_EQ(port.Open(pty.slave_path(), 460800), SerialStatus::kOk);
  EXPECT_EQ(OutputSpeed(port.fd()), static_cast<speed_t>(B460800));
  termios tio{};
  ASSERT_EQ(tcgetattr(port.fd(), &tio), 0);
  EXPECT_EQ(cfgetispeed(&tio), static_cast<speed_t>(B460800));
}

TEST(TermiosSerialPortTest, UnsupportedBaudAndBadPathsAreRejected) {
  Pty pty;
  TermiosSerialPort port;
  EXPECT_EQ(port.Open(pty.slave_path(), 115200), SerialStatus::kInvalidArgument);
  EXPECT_EQ(port.Open(pty.slave_path(), 921600), SerialStatus::kInvalidArgument);
  EXPECT_EQ(port.Open("", 230400), SerialStatus::kInvalidArgument);
  EXPECT_EQ(port.Open(std::string(300, 'x'), 230400), SerialStatus::kInvalidArgument);
  EXPECT_FALSE(port.IsOpen());
  EXPECT_EQ(port.fd(), -1);
  std::array<uint8_t, 4> buffer{};
  EXPECT_EQ(port.Read(buffer, 0).status, SerialStatus::kNotOpen);
  EXPECT_EQ(port.Write(buffer).status, SerialStatus::kNotOpen);
  EXPECT_EQ(port.Reopen(), SerialStatus::kNotOpen);
}

TEST(TermiosSerialPortTest, MissingPathIsNoDevice) {
  TermiosSerialPort port;
  EXPECT_EQ(port.Open("/dev/ttyLIMO_does_not_exist", 230400), SerialStatus::kNoDevice);
  EXPECT_EQ(port.last_errno(), ENOENT);
  EXPECT_FALSE(port.IsOpen());
}

TEST(TermiosSerialPortTest, NotATerminalIsIoError) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  const std::string file =
      std::string(LIMO_TEST_TMP_DIR) + "/not_a_tty_" + std::to_string(getpid());
  std::FILE* f = std::fopen(file.c_str(), "w");
  ASSERT_NE(f, nullptr);
  std::fclose(f);
  TermiosSerialPort port;
  EXPECT_EQ(port.Open(file, 230400), SerialStatus::kIoError);
  EXPECT_EQ(port.last_errno(), ENOTTY);
  std::filesystem::remove(file);
}

TEST(TermiosSerialPortTest, ExclusiveOpen) {
  Pty pty;
  TermiosSerialPort first;
  TermiosSerialPort second;
  ASSERT_EQ(first.Open(pty.slave_path(), 230400), SerialStatus::kOk);
  EXPECT_EQ(second.Open(pty.slave_path(), 230400), SerialStatus::kBusy);
  first.Close();
  EXPECT_FALSE(first.IsOpen());
  EXPECT_EQ(second.Open(pty.slave_path(), 230400), SerialStatus::kOk);
}

TEST(TermiosSerialPortTest, ReadTimeoutIsHonoured) {
  Pty pty;
  TermiosSerialPort port;
  ASSERT_EQ(port.Open(pty.slave_path(), 230400), SerialStatus::kOk);
  std::array<uint8_t, 16> buffer{};
  const auto start = std::chrono::steady_clock::now();
  const SerialResult r = port.Read(buffer, 50'000'000);
  const auto elapsed = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(r.status, SerialStatus::kTimeout);
  EXPECT_EQ(r.bytes, 0u);
  EXPECT_GE(elapsed, std::chrono::milliseconds(50));
  EXPECT_LT(elapsed, std::chrono::seconds(1));
  EXPECT_EQ(port.counters().read_timeouts, 1u);
  // Timeout 0 polls.
  const auto start0 = std::chrono::steady_clock::now();
  EXPECT_EQ(port.Read(buffer, 0).status, SerialStatus::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - start0, std::chrono::milliseconds(200));
}

TEST(TermiosSerialPortTest, FlushInputDiscardsPendingBytes) {
  Pty pty;
  TermiosSerialPort port;
  ASSERT_EQ(port.Open(pty.slave_path(), 230400), SerialStatus::kOk);
  const std::array<uint8_t, 3> junk{1, 2, 3};
  pty.WriteAll(junk);
  // Let the pty deliver them, then flush.
  pollfd p{port.fd(), POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 1000), 1);
  port.FlushInput();
  std::array<uint8_t, 16> buffer{};
  EXPECT_EQ(port.Read(buffer, 20'000'000).status, SerialStatus::kTimeout);
}

TEST(TermiosSerialPortTest, MasterCloseIsADisconnect) {
  Pty pty;
  TermiosSerialPort port;
  ASSERT_EQ(port.Open(pty.slave_path(), 230400), SerialStatus::kOk);
  pty.CloseMaster();
  std::array<uint8_t, 16> buffer{};
  const SerialResult r = port.Read(buffer, 1'000'000'000);
  EXPECT_EQ(r.status, SerialStatus::kDisconnected);
  EXPECT_TRUE(port.Disconnected());
  EXPECT_EQ(port.counters().disconnects, 1u);
  EXPECT_EQ(port.Read(buffer, 0).status, SerialStatus::kDisconnected);
  EXPECT_EQ(port.Write(buffer).status, SerialStatus::kDisconnected);
  EXPECT_EQ(port.counters().disconnects, 1u);  // counted once
}

TEST(TermiosSerialPortTest, ReopenFollowsTheDeviceAwayAndBack) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  const std::string link = std::string(LIMO_TEST_TMP_DIR) + "/ttyLIMO_" + std::to_string(getpid());
  std::filesystem::remove(link);
  auto first = std::make_unique<Pty>();
  ASSERT_EQ(symlink(first->slave_path().c_str(), link.c_str()), 0);

  TermiosSerialPort port;
  ASSERT_EQ(port.Open(link, 460800), SerialStatus::kOk);
  const std::array<uint8_t, 2> hello{0x5A, 0xA5};
  first->WriteAll(hello);
  EXPECT_EQ(ReadFromPort(port, 2), std::vector<uint8_t>(hello.begin(), hello.end()));

  // Unplug: the device end closes and the device node goes away.
  first->CloseMaster();
  std::array<uint8_t, 16> buffer{};
  EXPECT_EQ(port.Read(buffer, 1'000'000'000).status, SerialStatus::kDisconnected);
  ASSERT_EQ(unlink(link.c_str()), 0);
  EXPECT_EQ(port.Reopen(), SerialStatus::kNoDevice);
  EXPECT_EQ(port.Reopen(), SerialStatus::kNoDevice);
  EXPECT_TRUE(port.Disconnected());
  EXPECT_EQ(port.Read(buffer, 0).status, SerialStatus::kDisconnected);

  // Plug in again: a new device behind the same path.
  Pty second;
  ASSERT_EQ(symlink(second.slave_path().c_str(), link.c_str()), 0);
  first.reset();
  ASSERT_EQ(port.Reopen(), SerialStatus::kOk);
  EXPECT_FALSE(port.Disconnected());
  EXPECT_EQ(port.counters().reopens, 1u);
  EXPECT_EQ(OutputSpeed(port.fd()), static_cast<speed_t>(B460800));  // same settings
  second.WriteAll(hello);
  EXPECT_EQ(ReadFromPort(port, 2), std::vector<uint8_t>(hello.begin(), hello.end()));
  ASSERT_EQ(port.Write(hello).status, SerialStatus::kOk);
  EXPECT_EQ(second.ReadExactly(2), std::vector<uint8_t>(hello.begin(), hello.end()));
  std::filesystem::remove(link);
}

}  // namespace
}  // namespace hal
