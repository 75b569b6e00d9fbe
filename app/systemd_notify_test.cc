#include "app/systemd_notify.h"

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace app {
namespace {

// A datagram socket standing in for systemd's notification socket: an abstract name (no
// file) or a path in the test folder.
class FakeSystemd {
 public:
  // abstract_name: bound as "\0name", reachable as NOTIFY_SOCKET=@name.
  static FakeSystemd Abstract(const std::string& name) { return FakeSystemd(name, true); }
  static FakeSystemd AtPath(const std::string& path) { return FakeSystemd(path, false); }

  FakeSystemd(FakeSystemd&& other) noexcept : fd_(other.fd_), address_(other.address_) {
    other.fd_ = -1;
  }
  ~FakeSystemd() {
    if (fd_ >= 0) close(fd_);
    if (!address_.empty() && address_[0] != '@') unlink(address_.c_str());
  }

  bool ok() const { return fd_ >= 0; }
  const std::string& notify_socket() const { return address_; }

  // The next datagram, or nothing within timeout_ms.
  std::optional<std::string> Receive(int timeout_ms = 1000) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) != 1) return std::nullopt;
    char buffer[4096];
    const ssize_t n = recv(fd_, buffer, sizeof(buffer), MSG_DONTWAIT);
    if (n < 0) return std::nullopt;
    return std::string(buffer, static_cast<std::size_t>(n));
  }

 private:
  FakeSystemd(const std::string& name, bool abstract) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return;
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::size_t offset = abstract ? 1 : 0;
    if (name.size() + offset >= sizeof(address.sun_path)) {
      close(fd_);
      fd_ = -1;
      return;
    }
    std::memcpy(address.sun_path + offset, name.data(), name.size());
    const socklen_t length =
        static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + offset + name.size());
    if (!abstract) unlink(name.c_str());
    if (bind(fd_, reinterpret_cast<const sockaddr*>(&address), length) != 0) {
      close(fd_);
      fd_ = -1;
      return;
    }
    address_ = abstract ? "@" : "";
    address_ += name;
  }

  int fd_ = -1;
  std::string address_;
};

// Saves and restores the variables sd_notify() and sd_watchdog_enabled() read.
class SystemdNotifyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* name : kVariables) {
      const char* value = std::getenv(name);
      saved_.push_back(value ? std::optional<std::string>(value) : std::nullopt);
      unsetenv(name);
    }
  }
  void TearDown() override {
    for (std::size_t i = 0; i < saved_.size(); ++i) {
      if (saved_[i]) {
        setenv(kVariables[i], saved_[i]->c_str(), 1);
      } else {
        unsetenv(kVariables[i]);
      }
    }
  }

  static std::string UniqueName(const char* what) {
    static int counter = 0;
    return "limo-mapper-test-" + std::string(what) + "-" + std::to_string(getpid()) + "-" +
           std::to_string(++counter);
  }

  static constexpr const char* kVariables[] = {"NOTIFY_SOCKET", "WATCHDOG_USEC", "WATCHDOG_PID"};
  std::vector<std::optional<std::string>> saved_;
};

TEST_F(SystemdNotifyTest, WithoutNotifySocketNothingIsSentAndNothingFails) {
  FakeSystemd systemd = FakeSystemd::Abstract(UniqueName("unset"));
  ASSERT_TRUE(systemd.ok());
  SystemdNotifier notifier;
  EXPECT_FALSE(notifier.enabled());
  EXPECT_EQ(notifier.watchdog_interval_ns(), 0);
  // The environment is read once: a socket that appears later is not used.
  setenv("NOTIFY_SOCKET", systemd.notify_socket().c_str(), 1);
  notifier.Ready();
  notifier.Status("mapping");
  notifier.Watchdog();
  notifier.ExtendTimeout(1'000'000'000);
  notifier.Stopping();
  EXPECT_EQ(systemd.Receive(100), std::nullopt);
  EXPECT_EQ(notifier.errors(), 0u);
}

TEST_F(SystemdNotifyTest, SendsTheExactDatagrams) {
  FakeSystemd systemd = FakeSystemd::Abstract(UniqueName("exact"));
  ASSERT_TRUE(systemd.ok());
  setenv("NOTIFY_SOCKET", systemd.notify_socket().c_str(), 1);
  SystemdNotifier notifier;
  ASSERT_TRUE(notifier.enabled());

  notifier.Ready();
  EXPECT_EQ(systemd.Receive(), "READY=1");
  notifier.Status("mapping: 1234 scans, 3 submaps, 11.8 V");
  EXPECT_EQ(systemd.Receive(), "STATUS=mapping: 1234 scans, 3 submaps, 11.8 V");
  notifier.Watchdog();
  EXPECT_EQ(systemd.Receive(), "WATCHDOG=1");
  notifier.ExtendTimeout(30'000'000'000);
  EXPECT_EQ(systemd.Receive(), "EXTEND_TIMEOUT_USEC=30000000");
  notifier.ExtendTimeout(1'500'000'001);  // rounded up to whole microseconds
  EXPECT_EQ(systemd.Receive(), "EXTEND_TIMEOUT_USEC=1500001");
  notifier.ExtendTimeout(0);  // nothing to ask for
  notifier.ExtendTimeout(-5);
  notifier.Stopping();
  EXPECT_EQ(systemd.Receive(), "STOPPING=1");
  EXPECT_EQ(systemd.Receive(100), std::nullopt);
  EXPECT_EQ(notifier.errors(), 0u);
}

TEST_F(SystemdNotifyTest, SocketPathInTheFileSystem) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  const std::string path = std::string(LIMO_TEST_TMP_DIR) + "/" + UniqueName("path") + ".sock";
  if (path.size() >= sizeof(sockaddr_un{}.sun_path)) {
    // sun_path holds 107 bytes; a deep build folder cannot host the socket (the abstract
    // socket tests cover the same code).
    GTEST_SKIP() << "test folder path too long for a UNIX socket: " << path;
  }
  FakeSystemd systemd = FakeSystemd::AtPath(path);
  ASSERT_TRUE(systemd.ok()) << path;
  setenv("NOTIFY_SOCKET", path.c_str(), 1);
  SystemdNotifier notifier;
  notifier.Ready();
  EXPECT_EQ(systemd.Receive(), "READY=1");
  EXPECT_EQ(notifier.errors(), 0u);
}

TEST_F(SystemdNotifyTest, StatusLineBreaksBecomeSpacesAndLongTextsAreCut) {
  FakeSystemd systemd = FakeSystemd::Abstract(UniqueName("status"));
  ASSERT_TRUE(systemd.ok());
  setenv("NOTIFY_SOCKET", systemd.notify_socket().c_str(), 1);
  SystemdNotifier notifier;
  // A newline must not smuggle in a second assignment such as READY=1.
  notifier.Status("lidar silent\nREADY=1\r\n");
  EXPECT_EQ(systemd.Receive(), "STATUS=lidar silent READY=1  ");
  notifier.Status(std::string(3 * SystemdNotifier::kMaxStatusBytes, 'x'));
  EXPECT_EQ(systemd.Receive(), "STATUS=" + std::string(SystemdNotifier::kMaxStatusBytes, 'x'));
  notifier.Status(std::string_view("ab\0cd", 5));  // stops at a NUL byte
  EXPECT_EQ(systemd.Receive(), "STATUS=ab");
  notifier.Status("");
  EXPECT_EQ(systemd.Receive(), "STATUS=");
  EXPECT_EQ(notifier.errors(), 0u);
}

TEST_F(SystemdNotifyTest, WatchdogIntervalForThisProcess) {
  setenv("WATCHDOG_USEC", "5000000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
  SystemdNotifier notifier;
  EXPECT_EQ(notifier.watchdog_interval_ns(), 5'000'000'000);
  EXPECT_EQ(notifier.errors(), 0u);

  unsetenv("WATCHDOG_PID");  // no PID: the watchdog is ours
  setenv("WATCHDOG_USEC", "250000", 1);
  EXPECT_EQ(SystemdNotifier().watchdog_interval_ns(), 250'000'000);
}

TEST_F(SystemdNotifyTest, WatchdogOfAnotherProcessIsIgnored) {
  setenv("WATCHDOG_USEC", "5000000", 1);
  setenv("WATCHDOG_PID", std::to_string(getpid() + 1).c_str(), 1);
  SystemdNotifier notifier;
  EXPECT_EQ(notifier.watchdog_interval_ns(), 0);
  EXPECT_EQ(notifier.errors(), 0u);
}

TEST_F(SystemdNotifyTest, UnreadableWatchdogIntervalIsCounted) {
  setenv("WATCHDOG_USEC", "five seconds", 1);
  SystemdNotifier notifier;
  EXPECT_EQ(notifier.watchdog_interval_ns(), 0);
  EXPECT_EQ(notifier.errors(), 1u);
}

TEST_F(SystemdNotifyTest, FailedSendsAreCounted) {
  // Nobody listens on this name.
  std::string absent = "@";  // (built in two steps: GCC 12 warns on "@" + string)
  absent += UniqueName("absent");
  setenv("NOTIFY_SOCKET", absent.c_str(), 1);
  SystemdNotifier notifier;
  ASSERT_TRUE(notifier.enabled());
  notifier.Ready();
  notifier.Watchdog();
  EXPECT_EQ(notifier.errors(), 2u);

  // $NOTIFY_SOCKET removed after start-up: nothing can reach systemd any more.
  FakeSystemd systemd = FakeSystemd::Abstract(UniqueName("removed"));
  ASSERT_TRUE(systemd.ok());
  setenv("NOTIFY_SOCKET", systemd.notify_socket().c_str(), 1);
  SystemdNotifier second;
  second.Ready();
  EXPECT_EQ(systemd.Receive(), "READY=1");
  unsetenv("NOTIFY_SOCKET");
  second.Watchdog();
  EXPECT_EQ(second.errors(), 1u);
  EXPECT_EQ(systemd.Receive(100), std::nullopt);
}

TEST_F(SystemdNotifyTest, ConcurrentCallersEachDeliverEveryDatagram) {
  FakeSystemd systemd = FakeSystemd::Abstract(UniqueName("threads"));
  ASSERT_TRUE(systemd.ok());
  setenv("NOTIFY_SOCKET", systemd.notify_socket().c_str(), 1);
  SystemdNotifier notifier;
  constexpr int kThreads = 4;
  constexpr int kEach = 50;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&notifier, t] {
      for (int i = 0; i < kEach; ++i) {
        if (t % 2 == 0) {
          notifier.Watchdog();
        } else {
          notifier.Status("thread " + std::to_string(t));
        }
      }
    });
  }
  int watchdogs = 0;
  int statuses = 0;
  int other = 0;
  // Read while they send: a full receive queue would make the senders wait.
  for (int i = 0; i < kThreads * kEach; ++i) {
    const std::optional<std::string> datagram = systemd.Receive(2000);
    if (!datagram) break;
    if (*datagram == "WATCHDOG=1") {
      ++watchdogs;
    } else if (*datagram == "STATUS=thread 1" || *datagram == "STATUS=thread 3") {
      ++statuses;
    } else {
      ++other;
    }
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(watchdogs, kThreads / 2 * kEach);
  EXPECT_EQ(statuses, kThreads / 2 * kEach);
  EXPECT_EQ(other, 0);
  EXPECT_EQ(notifier.errors(), 0u);
}

TEST(HeartbeatTest, AliveOnlyWithinStallTimeOfTheLastBeat) {
  Heartbeat heartbeat(/*stall_ns=*/100);
  EXPECT_FALSE(heartbeat.Alive(0));  // no beat yet
  EXPECT_FALSE(heartbeat.Alive(1'000));
  heartbeat.Beat(1'000);
  EXPECT_TRUE(heartbeat.Alive(1'000));
  EXPECT_TRUE(heartbeat.Alive(1'050));
  EXPECT_TRUE(heartbeat.Alive(1'100));  // exactly stall_ns later
  EXPECT_FALSE(heartbeat.Alive(1'101));
  EXPECT_FALSE(heartbeat.Alive(5'000));
  heartbeat.Beat(4'950);  // the loop came back
  EXPECT_TRUE(heartbeat.Alive(5'000));
  EXPECT_TRUE(heartbeat.Alive(4'900));  // beat stamped after the checker read its clock
  EXPECT_FALSE(heartbeat.Alive(5'051));
}

TEST(HeartbeatTest, TheWatchdogPatternSkipsPetsWhileTheLoopIsStuck) {
  // The main thread checks every 2.5 s (WatchdogSec=5 s / 2); the SLAM loop beats every
  // 100 ms, then hangs from t = 10 s to t = 20 s.
  constexpr int64_t kMs = 1'000'000;
  Heartbeat heartbeat(/*stall_ns=*/2'000 * kMs);
  std::vector<int64_t> pets;
  int64_t next_beat = 0;
  for (int64_t now = 0; now <= 30'000 * kMs; now += 2'500 * kMs) {
    for (; next_beat <= now; next_beat += 100 * kMs) {
      if (next_beat < 10'000 * kMs || next_beat >= 20'000 * kMs) heartbeat.Beat(next_beat);
    }
    if (heartbeat.Alive(now)) pets.push_back(now / kMs);
  }
  EXPECT_EQ(pets, (std::vector<int64_t>{0, 2'500, 5'000, 7'500, 10'000, 20'000, 22'500, 25'000,
                                        27'500, 30'000}));
}

TEST(HeartbeatTest, ExtremeTimesDoNotOverflow) {
  constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
  Heartbeat heartbeat(/*stall_ns=*/1'000);
  heartbeat.Beat(-kMax);
  EXPECT_FALSE(heartbeat.Alive(kMax));
  EXPECT_TRUE(heartbeat.Alive(-kMax + 1'000));
  heartbeat.Beat(kMax);
  EXPECT_TRUE(heartbeat.Alive(kMax));
  EXPECT_TRUE(heartbeat.Alive(-kMax));
}

TEST(HeartbeatDeathTest, StallTimeMustBePositive) {
  EXPECT_DEATH(Heartbeat(0), "stall_ns > 0");
  EXPECT_DEATH(Heartbeat(-1), "stall_ns > 0");
}

}  // namespace
}  // namespace app
