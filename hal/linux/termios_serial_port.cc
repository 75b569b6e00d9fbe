#include "hal/linux/termios_serial_port.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace hal {

namespace {

[[nodiscard]] int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

[[nodiscard]] timespec ToTimespec(int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  return ts;
}

[[nodiscard]] bool IsDisconnectErrno(int error) {
  return error == EIO || error == ENXIO || error == ENODEV;
}

// Waits until `events` are ready on fd or `deadline_ns` (monotonic) passes.
// Returns the revents (0 on timeout), or -1 with errno set.
[[nodiscard]] int WaitFor(int fd, short events, int64_t deadline_ns) {
  for (;;) {
    const int64_t left = std::max<int64_t>(deadline_ns - MonotonicNs(), 0);
    pollfd p{fd, events, 0};
    const timespec ts = ToTimespec(left);
    const int r = ppoll(&p, 1, &ts, nullptr);
    if (r > 0) {
      return p.revents;
    }
    if (r == 0) {
      return 0;
    }
    if (errno != EINTR) {
      return -1;
    }
  }
}

}  // namespace

TermiosSerialPort::~TermiosSerialPort() { CloseFd(); }

SerialStatus TermiosSerialPort::Fail(int error) {
  last_errno_ = error;
  return SerialStatus::kIoError;
}

SerialStatus TermiosSerialPort::Open(std::string_view device, uint32_t baud) {
  if (device.empty() || device.size() > kMaxPathLength ||
      device.find('\0') != std::string_view::npos || (baud != 230400 && baud != 460800)) {
    return SerialStatus::kInvalidArgument;
  }
  Close();
  std::memcpy(path_.data(), device.data(), device.size());
  path_[device.size()] = '\0';
  path_length_ = device.size();
  baud_ = baud;
  const SerialStatus status = OpenPath();
  if (status == SerialStatus::kOk) {
    opened_ = true;
    disconnected_ = false;
  } else {
    path_length_ = 0;
    path_[0] = '\0';
  }
  return status;
}

SerialStatus TermiosSerialPort::OpenPath() {
  const int fd = ::open(path_.data(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int error = errno;
    last_errno_ = error;
    switch (error) {
      case ENOENT:
      case ENODEV:
      case ENXIO:
        return SerialStatus::kNoDevice;
      case EBUSY:
        return SerialStatus::kBusy;
      default:
        return SerialStatus::kIoError;
    }
  }
  auto fail = [&](SerialStatus status) {
    last_errno_ = errno;
    ::close(fd);
    return status;
  };
  // TIOCEXCL keeps others out (root excepted); the advisory lock also stops a second
  // open of ours, whoever runs it.
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    return fail(errno == EWOULDBLOCK ? SerialStatus::kBusy : SerialStatus::kIoError);
  }
  if (ioctl(fd, TIOCEXCL) != 0) {
    return fail(SerialStatus::kIoError);
  }
  termios tio{};
  if (tcgetattr(fd, &tio) != 0) {
    return fail(SerialStatus::kIoError);  // ENOTTY: not a terminal
  }
  cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  const speed_t speed = baud_ == 460800 ? B460800 : B230400;
  if (cfsetispeed(&tio, speed) != 0 || cfsetospeed(&tio, speed) != 0 ||
      tcsetattr(fd, TCSANOW, &tio) != 0) {
    return fail(SerialStatus::kIoError);
  }
  tcflush(fd, TCIOFLUSH);
  fd_ = fd;
  last_errno_ = 0;
  return SerialStatus::kOk;
}

SerialStatus TermiosSerialPort::Reopen() {
  if (path_length_ == 0) {
    return SerialStatus::kNotOpen;
  }
  CloseFd();
  const SerialStatus status = OpenPath();
  if (status == SerialStatus::kOk) {
    opened_ = true;
    if (disconnected_.exchange(false)) {
      ++reopens_;
    }
  }
  return status;
}

void TermiosSerialPort::CloseFd() {
  const int fd = fd_.exchange(-1);
  if (fd >= 0) {
    ::close(fd);  // also drops the lock
  }
}

void TermiosSerialPort::Close() {
  CloseFd();
  opened_ = false;
  disconnected_ = false;
}

bool TermiosSerialPort::IsOpen() const { return opened_; }

bool TermiosSerialPort::Disconnected() const { return disconnected_.load(); }

void TermiosSerialPort::MarkDisconnected() {
  // The descriptor stays until Reopen() or Close() (the owning thread), so a concurrent
  // reader or writer never uses a closed or reused number.
  if (!disconnected_.exchange(true)) {
    ++disconnects_;
  }
}

SerialResult TermiosSerialPort::Read(std::span<uint8_t> buffer, int64_t timeout_ns) {
  const int fd = fd_.load();
  if (disconnected_.load()) {
    return {SerialStatus::kDisconnected, 0};
  }
  if (fd < 0) {
    return {SerialStatus::kNotOpen, 0};
  }
  if (buffer.empty()) {
    return {SerialStatus::kOk, 0};
  }
  const int64_t deadline = MonotonicNs() + std::max<int64_t>(timeout_ns, 0);
  for (;;) {
    const int revents = WaitFor(fd, POLLIN, deadline);
    if (revents < 0) {
      ++io_errors_;
      return {Fail(errno), 0};
    }
    if (revents == 0) {
      ++read_timeouts_;
      return {SerialStatus::kTimeout, 0};
    }
    if ((revents & POLLIN) == 0 && (revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
      last_errno_ = EIO;
      MarkDisconnected();
      return {SerialStatus::kDisconnected, 0};
    }
    const ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n > 0) {
      bytes_read_ += static_cast<uint64_t>(n);
      return {SerialStatus::kOk, static_cast<std::size_t>(n)};
    }
    if (n == 0) {
      // poll said readable and there is nothing: the other end is gone.
      last_errno_ = 0;
      MarkDisconnected();
      return {SerialStatus::kDisconnected, 0};
    }
    const int error = errno;
    if (error == EAGAIN || error == EINTR) {
      continue;
    }
    if (IsDisconnectErrno(error)) {
      last_errno_ = error;
      MarkDisconnected();
      return {SerialStatus::kDisconnected, 0};
    }
    ++io_errors_;
    return {Fail(error), 0};
  }
}

SerialResult TermiosSerialPort::Write(std::span<const uint8_t> data) {
  const int fd = fd_.load();
  if (disconnected_.load()) {
    return {SerialStatus::kDisconnected, 0};
  }
  if (fd < 0) {
    return {SerialStatus::kNotOpen, 0};
  }
  std::size_t done = 0;
  const int64_t deadline = MonotonicNs() + kWriteTimeoutNs;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      bytes_written_ += static_cast<uint64_t>(n);
      continue;
    }
    const int error = n < 0 ? errno : EAGAIN;
    if (error == EINTR) {
      continue;
    }
    if (error == EAGAIN) {
      const int revents = WaitFor(fd, POLLOUT, deadline);
      if (revents == 0) {
        return {SerialStatus::kTimeout, done};
      }
      if (revents > 0 && (revents & POLLOUT) == 0 &&
          (revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
        last_errno_ = EIO;
        MarkDisconnected();
        return {SerialStatus::kDisconnected, done};
      }
      if (revents < 0) {
        ++io_errors_;
        return {Fail(errno), done};
      }
      continue;
    }
    if (IsDisconnectErrno(error) || error == EPIPE) {
      last_errno_ = error;
      MarkDisconnected();
      return {SerialStatus::kDisconnected, done};
    }
    ++io_errors_;
    return {Fail(error), done};
  }
  return {SerialStatus::kOk, done};
}

void TermiosSerialPort::FlushInput() {
  const int fd = fd_.load();
  if (fd >= 0) {
    tcflush(fd, TCIFLUSH);
  }
}

SerialCounters TermiosSerialPort::counters() const {
  SerialCounters c;
  c.bytes_read = bytes_read_.load();
  c.bytes_written = bytes_written_.load();
  c.read_timeouts = read_timeouts_.load();
  c.io_errors = io_errors_.load();
  c.disconnects = disconnects_.load();
  c.reopens = reopens_.load();
  return c;
}

}  // namespace hal
