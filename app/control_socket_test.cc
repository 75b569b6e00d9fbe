// The control server and client over real UNIX sockets, with a fake handler.

#include "app/control_socket.h"
#include "tests/support/socket_path.h"

#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace app {
namespace {

using namespace std::chrono_literals;
constexpr int64_t kTimeoutNs = 2'000'000'000;

// Answers every request with its name and numbers; status replies can be made long.
class FakeHandler : public ControlHandler {
 public:
  std::string Handle(const ControlRequest& request) override {
    if (request.kind == ControlRequest::Kind::kSaveMap && save_delay_ms_ > 0) {
      std::this_thread::sleep_for(std::chrono::milliseconds(save_delay_ms_.load()));
    }
    std::lock_guard<std::mutex> lock(mutex_);
    requests_.push_back(request);
    std::string reply =
        "{\"ok\":true,\"request\":\"" + std::string(ControlRequestName(request.kind)) + "\"";
    if (request.kind == ControlRequest::Kind::kVelocity) {
      reply += ",\"v\":" + std::to_string(request.linear_mps) +
               ",\"w\":" + std::to_string(request.angular_radps);
    }
    if (request.kind == ControlRequest::Kind::kStatus && status_padding_ > 0) {
      reply += ",\"pad\":\"" + std::string(status_padding_, 'p') + "\"";
    }
    return reply + "}";
  }
  std::vector<ControlRequest> requests() {
    std::lock_guard<std::mutex> lock(mutex_);
    return requests_;
  }
  void set_status_padding(std::size_t n) { status_padding_ = n; }
  void set_save_delay_ms(int ms) { save_delay_ms_ = ms; }

 private:
  std::atomic<int> save_delay_ms_{0};
  std::mutex mutex_;
  std::vector<ControlRequest> requests_;
  std::atomic<std::size_t> status_padding_{0};
};

std::string TestSocketPath(const std::string& tag) { return tests::ShortSocketPath(tag); }

// A plain blocking client socket (tests send exactly the bytes they want).
int RawConnect(const std::string& path) {
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, path.c_str(), sizeof(address.sun_path) - 1);
  if (connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0) {
    close(fd);
    return -1;
  }
  timeval tv{2, 0};  // no test waits forever
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
  return fd;
}

void SendRaw(int fd, std::string_view bytes) {
  ASSERT_EQ(send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL), static_cast<ssize_t>(bytes.size()));
}

// Reads until `lines` newlines arrived (or EOF/timeout); returns the lines.
std::vector<std::string> ReadLines(int fd, std::size_t lines) {
  std::vector<std::string> out;
  std::string buffer;
  while (out.size() < lines) {
    char chunk[4096];
    const ssize_t n = recv(fd, chunk, sizeof(chunk), 0);
    if (n <= 0) break;
    buffer.append(chunk, static_cast<std::size_t>(n));
    std::size_t newline;
    while ((newline = buffer.find('\n')) != std::string::npos) {
      out.push_back(buffer.substr(0, newline));
      buffer.erase(0, newline + 1);
    }
  }
  return out;
}

// True when the peer closed the connection (recv gives 0) within the socket's timeout.
bool SeesEof(int fd) {
  char chunk[4096];
  while (true) {
    const ssize_t n = recv(fd, chunk, sizeof(chunk), 0);
    if (n == 0) return true;
    if (n < 0) return errno == ECONNRESET;
  }
}

template <typename Predicate>
bool WaitFor(Predicate predicate, std::chrono::milliseconds limit = 3000ms) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (predicate()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return predicate();
}

class ControlServerTest : public ::testing::Test {
 protected:
  void StartServer(ControlServerOptions options = {}) {
    if (options.socket_path.empty()) options.socket_path = path_;
    server_ = std::make_unique<ControlServer>(options, &handler_);
    std::string error;
    ASSERT_TRUE(server_->Start(&error)) << error;
  }
  std::string Call(ControlClient& client, std::string_view line) {
    std::string reply, error;
    EXPECT_TRUE(client.Call(line, &reply, kTimeoutNs, &error)) << error;
    return reply;
  }
  void TearDown() override {
    if (server_) server_->Stop();
  }

  std::string path_ =
      TestSocketPath(::testing::UnitTest::GetInstance()->current_test_info()->name());
  FakeHandler handler_;
  std::unique_ptr<ControlServer> server_;
};

TEST_F(ControlServerTest, RequestAndReply) {
  StartServer();
  ControlClient client;
  std::string error;
  ASSERT_TRUE(client.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(client, "status"), "{\"ok\":true,\"request\":\"status\"}");
  EXPECT_EQ(Call(client, "  velocity 0.5 -0.25 "),
            "{\"ok\":true,\"request\":\"velocity\",\"v\":0.500000,\"w\":-0.250000}");
  EXPECT_EQ(Call(client, "velocity 0.2"),
            "{\"ok\":false,\"error\":\"velocity needs 2 numbers (V m/s, W rad/s), got 1\"}");
  ASSERT_EQ(handler_.requests().size(), 2u);  // the malformed one never reached it
  const ControlServer::Counters c = server_->counters();
  EXPECT_EQ(c.connections, 1u);
  EXPECT_EQ(c.requests, 3u);
  EXPECT_EQ(c.malformed, 1u);
}

TEST_F(ControlServerTest, SequentialCallsRoundTrip) {
  StartServer();
  ControlClient client;
  std::string error;
  ASSERT_TRUE(client.Connect(path_, kTimeoutNs, &error)) << error;
  constexpr int kCalls = 2000;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < kCalls; ++i) {
    std::string reply;
    ASSERT_TRUE(client.Call("velocity " + std::to_string(i) + " 0", &reply, kTimeoutNs, &error))
        << error;
    ASSERT_NE(reply.find("\"v\":" + std::to_string(i) + ".0"), std::string::npos) << reply;
  }
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() /
      kCalls;
  std::printf("round trip (velocity, fake handler): %.1f us mean over %d calls\n", us, kCalls);
  EXPECT_LT(us, 20000.0);  // far below teleop's 50 ms period even on a loaded machine
}

TEST_F(ControlServerTest, PipelinedRequestsInOneWriteAreAnsweredInOrder) {
  StartServer();
  const int fd = RawConnect(path_);
  ASSERT_GE(fd, 0);
  SendRaw(fd, "status\nstop\n\n   \nvelocity 1 2\r\nbogus\nsave-map\nnew-map\n");
  const std::vector<std::string> lines = ReadLines(fd, 6);
  ASSERT_EQ(lines.size(), 6u);
  EXPECT_EQ(lines[0], "{\"ok\":true,\"request\":\"status\"}");
  EXPECT_EQ(lines[1], "{\"ok\":true,\"request\":\"stop\"}");
  EXPECT_NE(lines[2].find("\"velocity\""), std::string::npos);
  EXPECT_NE(lines[3].find("unknown command 'bogus'"), std::string::npos) << lines[3];
  EXPECT_EQ(lines[4], "{\"ok\":true,\"request\":\"save-map\"}");
  EXPECT_EQ(lines[5], "{\"ok\":true,\"request\":\"new-map\"}");
  // Many more in one write than fit one read of the server's.
  std::string many;
  for (int i = 0; i < 1000; ++i) many += "velocity " + std::to_string(i) + " 0\n";
  SendRaw(fd, many);
  const std::vector<std::string> replies = ReadLines(fd, 1000);
  ASSERT_EQ(replies.size(), 1000u);
  EXPECT_NE(replies[999].find("\"v\":999.0"), std::string::npos) << replies[999];
  EXPECT_EQ(handler_.requests().size(), 1005u);
  close(fd);
}

TEST_F(ControlServerTest, ALineSplitAcrossWrites) {
  StartServer();
  const int fd = RawConnect(path_);
  ASSERT_GE(fd, 0);
  for (std::string_view piece : {"vel", "ocity 0.", "5", " 1", "\n"}) {
    SendRaw(fd, piece);
    std::this_thread::sleep_for(20ms);
  }
  const std::vector<std::string> lines = ReadLines(fd, 1);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].find("\"v\":0.5"), std::string::npos) << lines[0];
  ASSERT_EQ(handler_.requests().size(), 1u);
  EXPECT_DOUBLE_EQ(handler_.requests()[0].angular_radps, 1.0);
  close(fd);
}

TEST_F(ControlServerTest, AStalledPartialLineDoesNotHoldUpOthers) {
  StartServer();
  const int stalled = RawConnect(path_);
  ASSERT_GE(stalled, 0);
  SendRaw(stalled, "sta");
  ControlClient other;
  std::string error;
  ASSERT_TRUE(other.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(other, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
  SendRaw(stalled, "tus\n");
  EXPECT_EQ(ReadLines(stalled, 1),
            std::vector<std::string>{"{\"ok\":true,\"request\":\"status\"}"});
  close(stalled);
}

TEST_F(ControlServerTest, AnOversizedLineGetsAnErrorAndIsDiscardedToItsNewline) {
  StartServer();
  const int fd = RawConnect(path_);
  ASSERT_GE(fd, 0);
  // 300 bytes in three writes, then a good request on the same connection.
  SendRaw(fd, "status" + std::string(194, ' '));
  SendRaw(fd, std::string(100, 'x'));
  SendRaw(fd, "still the same line\nstatus\n");
  const std::vector<std::string> lines = ReadLines(fd, 2);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0],
            "{\"ok\":false,\"error\":\"request is longer than 256 bytes (discarded up to its "
            "newline)\"}");
  EXPECT_EQ(lines[1], "{\"ok\":true,\"request\":\"status\"}");
  // Exactly 256 bytes is not too long.
  SendRaw(fd, "stop" + std::string(252, ' ') + "\n");
  EXPECT_EQ(ReadLines(fd, 1), std::vector<std::string>{"{\"ok\":true,\"request\":\"stop\"}"});
  EXPECT_EQ(server_->counters().oversized_lines, 1u);
  EXPECT_EQ(handler_.requests().size(), 2u);
  close(fd);
}

TEST_F(ControlServerTest, BinaryGarbageGetsAnErrorAndTheConnectionStaysUsable) {
  StartServer();
  const int fd = RawConnect(path_);
  ASSERT_GE(fd, 0);
  const char garbage[] = "\x00\xff\xfe\x80\n\x1b[A\nstop\xc3\n\xde\xad\xbe\xef\n";
  SendRaw(fd, std::string_view(garbage, sizeof(garbage) - 1));
  SendRaw(fd, "status\n");
  const std::vector<std::string> lines = ReadLines(fd, 5);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(
      lines[0],
      "{\"ok\":false,\"error\":\"request holds a control character (byte 0x00 at offset 0)\"}");
  EXPECT_NE(lines[1].find("byte 0x1B"), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find("not UTF-8 text (byte 0xC3 at offset 4)"), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find("not UTF-8"), std::string::npos) << lines[3];
  EXPECT_EQ(lines[4], "{\"ok\":true,\"request\":\"status\"}");
  EXPECT_EQ(server_->counters().malformed, 4u);
  EXPECT_EQ(handler_.requests().size(), 1u);
  close(fd);
}

TEST_F(ControlServerTest, AClientThatNeverReadsIsDisconnected) {
  ControlServerOptions options;
  options.send_timeout_ns = 200'000'000;
  StartServer(options);
  handler_.set_status_padding(4000);
  const int greedy = RawConnect(path_);
  ASSERT_GE(greedy, 0);
  std::string burst;
  for (int i = 0; i < 3000; ++i) burst += "status\n";  // ~12 MB of replies, none read
  std::size_t sent = 0;
  const auto end = std::chrono::steady_clock::now() + 3s;
  while (sent < burst.size() && std::chrono::steady_clock::now() < end) {
    const ssize_t n =
        send(greedy, burst.data() + sent, burst.size() - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) sent += static_cast<std::size_t>(n);
    if (n < 0 && errno != EAGAIN) break;  // the server closed it
    if (n < 0) std::this_thread::sleep_for(5ms);
  }
  // Others are served while it hangs on.
  ControlClient other;
  std::string error;
  ASSERT_TRUE(other.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(other, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
  EXPECT_TRUE(WaitFor([&] { return server_->counters().slow_clients == 1; }))
      << server_->counters().slow_clients;
  EXPECT_TRUE(SeesEof(greedy));
  EXPECT_EQ(Call(other, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
  close(greedy);
}

TEST_F(ControlServerTest, BeyondTheSlotsOneShotCommandsAreServedThenTooManyClients) {
  ControlServerOptions options;
  options.max_clients = 2;
  StartServer(options);
  ControlClient a, b, c, d, e, f;
  std::string error, reply;
  ASSERT_TRUE(a.Connect(path_, kTimeoutNs, &error)) << error;
  ASSERT_TRUE(b.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(a, "status"), "{\"ok\":true,\"request\":\"status\"}");
  EXPECT_EQ(Call(b, "status"), "{\"ok\":true,\"request\":\"status\"}");
  // Both slots are busy (neither has been silent for a second): c gets the one-shot slot.
  ASSERT_TRUE(c.Connect(path_, kTimeoutNs, &error)) << error;
  ASSERT_TRUE(WaitFor([&] { return server_->counters().one_shot_clients == 1; }));
  // With that slot taken too, d is turned away.
  ASSERT_TRUE(d.Connect(path_, kTimeoutNs, &error)) << error;
  ASSERT_TRUE(d.ReadLine(&reply, kTimeoutNs, &error)) << error;
  EXPECT_EQ(reply, "{\"ok\":false,\"error\":\"too many clients\"}");
  EXPECT_FALSE(d.ReadLine(&reply, kTimeoutNs, &error));
  EXPECT_NE(error.find("closed the connection"), std::string::npos) << error;
  EXPECT_EQ(server_->counters().rejected_clients, 1u);
  // c is served one request, then closed.
  EXPECT_EQ(Call(c, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
  EXPECT_FALSE(c.ReadLine(&reply, kTimeoutNs, &error));
  EXPECT_NE(error.find("closed the connection"), std::string::npos) << error;
  // And the one-shot slot is free again.
  ASSERT_TRUE(e.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(e, "status"), "{\"ok\":true,\"request\":\"status\"}");
  // A free regular slot is taken again, for as many requests as the client likes.
  a.Close();
  ASSERT_TRUE(WaitFor([&] { return server_->counters().disconnections >= 3; }));
  ASSERT_TRUE(f.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(f, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
  EXPECT_EQ(Call(f, "status"), "{\"ok\":true,\"request\":\"status\"}");
  EXPECT_EQ(server_->counters().connections, 5u);
  EXPECT_EQ(server_->counters().one_shot_clients, 2u);
}

TEST_F(ControlServerTest, IdleClientsMakeRoomSoTheOwnerIsNeverLockedOut) {
  ControlServerOptions options;
  options.max_clients = 8;
  StartServer(options);
  // Eight connections that say nothing, and one that holds the one-shot slot.
  std::vector<int> idle;
  for (int i = 0; i < 9; ++i) {
    idle.push_back(RawConnect(path_));
    ASSERT_GE(idle.back(), 0);
  }
  ASSERT_TRUE(WaitFor([&] { return server_->counters().connections == 9; }));
  std::this_thread::sleep_for(std::chrono::nanoseconds(ControlServer::kEvictIdleNs) + 100ms);
  // The owner still gets in, again and again, and `stop` reaches the handler.
  for (int i = 0; i < 3; ++i) {
    ControlClient owner;
    std::string error;
    ASSERT_TRUE(owner.Connect(path_, kTimeoutNs, &error)) << error;
    EXPECT_EQ(Call(owner, "stop"), "{\"ok\":true,\"request\":\"stop\"}") << i;
  }
  // The first owner took the slot of the idlest; the later ones the slot it left.
  EXPECT_EQ(server_->counters().rejected_clients, 0u);
  EXPECT_EQ(server_->counters().evicted_clients, 1u);
  // The evicted ones are told why.
  int told = 0;
  for (const int fd : idle) {
    timeval tv{0, 100'000};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
    const std::vector<std::string> lines = ReadLines(fd, 1);
    if (!lines.empty() && lines[0].find("disconnected: idle") != std::string::npos) ++told;
    close(fd);
  }
  EXPECT_EQ(told, 1);
}

TEST_F(ControlServerTest, ASlowRequestNeverHoldsUpOtherClients) {
  handler_.set_save_delay_ms(1500);
  StartServer();
  ControlClient saver, other;
  std::string error, reply;
  ASSERT_TRUE(saver.Connect(path_, kTimeoutNs, &error)) << error;
  ASSERT_TRUE(other.Connect(path_, kTimeoutNs, &error)) << error;
  ASSERT_TRUE(saver.SendOnly("save-map", &error)) << error;
  ASSERT_TRUE(saver.SendOnly("status", &error)) << error;  // waits behind its own save
  ASSERT_TRUE(WaitFor([&] { return server_->counters().slow_requests == 1; }));
  // Meanwhile the others are answered at once.
  double worst_ms = 0.0;
  for (int i = 0; i < 10; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(Call(other, "velocity 0.1 0"),
              "{\"ok\":true,\"request\":\"velocity\",\"v\":0.100000,\"w\":0.000000}");
    worst_ms = std::max(
        worst_ms,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::printf("round trip beside a 1.5 s save: worst %.2f ms\n", worst_ms);
  EXPECT_LT(worst_ms, 500.0);
  // The saver gets its replies in order.
  ASSERT_TRUE(saver.ReadLine(&reply, 3 * kTimeoutNs, &error)) << error;
  EXPECT_EQ(reply, "{\"ok\":true,\"request\":\"save-map\"}");
  ASSERT_TRUE(saver.ReadLine(&reply, kTimeoutNs, &error)) << error;
  EXPECT_EQ(reply, "{\"ok\":true,\"request\":\"status\"}");
}

TEST_F(ControlServerTest, AClientThatLeavesDuringItsSlowRequestIsForgotten) {
  handler_.set_save_delay_ms(300);
  StartServer();
  {
    ControlClient gone;
    std::string error;
    ASSERT_TRUE(gone.Connect(path_, kTimeoutNs, &error)) << error;
    ASSERT_TRUE(gone.SendOnly("save-map", &error)) << error;
    ASSERT_TRUE(WaitFor([&] { return server_->counters().slow_requests == 1; }));
  }
  // Its slot goes to the next client, which must not get the old reply.
  ControlClient next;
  std::string error;
  ASSERT_TRUE(next.Connect(path_, kTimeoutNs, &error)) << error;
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(Call(next, "status"), "{\"ok\":true,\"request\":\"status\"}");
}

TEST_F(ControlServerTest, AClientClosingMidLineIsForgotten) {
  StartServer();
  for (int i = 0; i < 5; ++i) {
    const int fd = RawConnect(path_);
    ASSERT_GE(fd, 0);
    SendRaw(fd, "velocity 1");
    close(fd);
  }
  ASSERT_TRUE(WaitFor([&] { return server_->counters().disconnections == 5; }));
  EXPECT_TRUE(handler_.requests().empty());
  ControlClient client;
  std::string error;
  ASSERT_TRUE(client.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(client, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
}

TEST_F(ControlServerTest, ClientsThatLeaveBeforeTheirRepliesRaiseNoSigpipe) {
  ControlServerOptions options;
  options.max_clients = 32;
  StartServer(options);
  handler_.set_status_padding(20000);
  for (int i = 0; i < 20; ++i) {
    const int fd = RawConnect(path_);
    ASSERT_GE(fd, 0);
    std::string burst;
    for (int k = 0; k < 50; ++k) burst += "status\n";
    SendRaw(fd, burst);
    close(fd);
  }
  // The process is still alive (SIGPIPE's default would have ended it) and serving.
  ASSERT_TRUE(WaitFor([&] { return server_->counters().disconnections == 20; }))
      << server_->counters().disconnections << " " << server_->counters().connections << " "
      << server_->counters().requests;
  ControlClient client;
  std::string error;
  ASSERT_TRUE(client.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(client, "stop"), "{\"ok\":true,\"request\":\"stop\"}");
}

TEST_F(ControlServerTest, StopClosesConnectedClientsAndRemovesTheSocketFile) {
  StartServer();
  std::vector<int> fds;
  for (int i = 0; i < 3; ++i) {
    fds.push_back(RawConnect(path_));
    ASSERT_GE(fds.back(), 0);
  }
  SendRaw(fds[0], "stat");  // one mid-line
  SendRaw(fds[1], "status\n");
  ASSERT_EQ(ReadLines(fds[1], 1).size(), 1u);
  server_->Stop();
  for (int fd : fds) {
    EXPECT_TRUE(SeesEof(fd));
    close(fd);
  }
  EXPECT_FALSE(std::filesystem::exists(path_));
  EXPECT_FALSE(server_->running());
  server_->Stop();  // again: nothing happens
  ControlClient client;
  std::string error;
  EXPECT_FALSE(client.Connect(path_, kTimeoutNs, &error));
  EXPECT_EQ(error, "cannot connect to " + path_ + ": No such file or directory");
}

TEST_F(ControlServerTest, IdleClientsAreClosedAfterTheTimeout) {
  ControlServerOptions options;
  options.idle_timeout_ns = 100'000'000;
  StartServer(options);
  const int fd = RawConnect(path_);
  ASSERT_GE(fd, 0);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(SeesEof(fd));
  EXPECT_GE(std::chrono::steady_clock::now() - start, 90ms);
  EXPECT_EQ(server_->counters().idle_timeouts, 1u);
  close(fd);
}

// A group the socket can be given that differs from the one it gets by default, where there
// is one: root may use any; others their supplementary groups.
gid_t OtherUsableGroup() {
  if (geteuid() == 0) {
    setgrent();
    while (const group* g = getgrent()) {
      if (g->gr_gid != getegid()) {
        const gid_t gid = g->gr_gid;
        endgrent();
        return gid;
      }
    }
    endgrent();
  }
  const int count = getgroups(0, nullptr);
  std::vector<gid_t> groups(static_cast<std::size_t>(std::max(count, 0)));
  getgroups(count, groups.data());
  for (gid_t g : groups) {
    if (g != getegid()) return g;
  }
  return getegid();
}

TEST_F(ControlServerTest, TheSocketFileIsMode0660WithTheGroup) {
  const gid_t gid = OtherUsableGroup();
  const group* target = getgrgid(gid);
  ASSERT_NE(target, nullptr);
  ControlServerOptions options;
  options.group = target->gr_name;
  StartServer(options);
  struct stat st {};
  ASSERT_EQ(lstat(path_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660u);
  EXPECT_EQ(st.st_gid, gid) << options.group;
  if (gid == getegid()) std::printf("note: no second group to try; checked the own group\n");
  // And without a group the file keeps the process's.
  server_->Stop();
  StartServer();
  ASSERT_EQ(lstat(path_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0660u);
  EXPECT_EQ(st.st_gid, getegid());
}

TEST_F(ControlServerTest, AnUnknownGroupIsAnErrorNamingIt) {
  ControlServerOptions options;
  options.socket_path = path_;
  options.group = "no-such-group-limo";
  ControlServer server(options, &handler_);
  std::string error;
  EXPECT_FALSE(server.Start(&error));
  EXPECT_EQ(error, "unknown group 'no-such-group-limo' for the control socket");
  EXPECT_FALSE(std::filesystem::exists(path_));
}

TEST_F(ControlServerTest, AGroupWeAreNotInIsAnErrorNamingItAndTheReason) {
  const group* root = getgrgid(0);
  ASSERT_NE(root, nullptr);
  const std::string root_group = root->gr_name;
  // A folder anyone may write, so that a process without root can bind there too.
  const std::string folder = "/tmp/limo_ctl_eperm_" + std::to_string(getpid());
  std::filesystem::remove_all(folder);
  ASSERT_EQ(mkdir(folder.c_str(), 0777), 0);
  ASSERT_EQ(chmod(folder.c_str(), 0777), 0);
  const std::string path = folder + "/c.sock";
  ControlServerOptions options;
  options.socket_path = path;
  options.group = root_group;
  std::string error;
  if (geteuid() != 0) {
    const int count = getgroups(0, nullptr);
    std::vector<gid_t> groups(static_cast<std::size_t>(count));
    getgroups(count, groups.data());
    if (getegid() == 0 || std::find(groups.begin(), groups.end(), 0) != groups.end()) {
      std::filesystem::remove_all(folder);
      // A member of the root group may give the socket to it: there is no EPERM to provoke.
      GTEST_SKIP() << "this user is in group " << root_group;
    }
    ControlServer server(options, &handler_);
    EXPECT_FALSE(server.Start(&error));
  } else {
    // Root may give the file to any group: a child that has given up root tries instead.
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(fds[0]);
      if (setgroups(0, nullptr) != 0 || setgid(65534) != 0 || setuid(65534) != 0) _exit(3);
      ControlServer server(options, &handler_);
      std::string child_error;
      const bool started = server.Start(&child_error);
      (void)!write(fds[1], child_error.data(), child_error.size());
      _exit(started ? 1 : 0);
    }
    close(fds[1]);
    char chunk[512];
    ssize_t n = 0;
    while ((n = read(fds[0], chunk, sizeof(chunk))) > 0) error.append(chunk, n);
    close(fds[0]);
    int status = 0;
    ASSERT_EQ(waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFEXITED(status));
    ASSERT_NE(WEXITSTATUS(status), 3) << "could not become nobody";
    EXPECT_EQ(WEXITSTATUS(status), 0) << "the server started";
  }
  EXPECT_EQ(error,
            "cannot give " + path + " to group '" + root_group + "': Operation not permitted");
  EXPECT_FALSE(std::filesystem::exists(path));  // not left behind
  std::filesystem::remove_all(folder);
}

TEST_F(ControlServerTest, AStaleSocketFileIsReplaced) {
  {  // a socket file nobody listens on, as a killed daemon leaves it
    const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, path_.c_str(), sizeof(address.sun_path) - 1);
    ASSERT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
    close(fd);
  }
  ASSERT_TRUE(std::filesystem::is_socket(path_));
  StartServer();
  ControlClient client;
  std::string error;
  ASSERT_TRUE(client.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(client, "status"), "{\"ok\":true,\"request\":\"status\"}");
}

TEST_F(ControlServerTest, ALiveSocketIsRefusedAndKept) {
  StartServer();
  FakeHandler other_handler;
  ControlServerOptions options;
  options.socket_path = path_;
  ControlServer second(options, &other_handler);
  std::string error;
  EXPECT_FALSE(second.Start(&error));
  EXPECT_EQ(error, "another limo-mapper is running on " + path_);
  second.Stop();  // must not remove the first one's socket file
  ControlClient client;
  ASSERT_TRUE(client.Connect(path_, kTimeoutNs, &error)) << error;
  EXPECT_EQ(Call(client, "status"), "{\"ok\":true,\"request\":\"status\"}");
  EXPECT_TRUE(other_handler.requests().empty());
}

TEST_F(ControlServerTest, AFileThatIsNotASocketIsNotTouched) {
  { std::ofstream(path_) << "precious"; }
  ControlServerOptions options;
  options.socket_path = path_;
  ControlServer server(options, &handler_);
  std::string error;
  EXPECT_FALSE(server.Start(&error));
  EXPECT_EQ(error, path_ + " exists and is not a socket (not removed)");
  std::ifstream in(path_);
  std::string text;
  in >> text;
  EXPECT_EQ(text, "precious");
  std::filesystem::remove(path_);
}

TEST_F(ControlServerTest, TheParentFolderIsCreated0755) {
  const std::string folder = tests::ShortSocketDir() + "/made_" + std::to_string(getpid());
  std::filesystem::remove_all(folder);
  ControlServerOptions options;
  options.socket_path = folder + "/run/c.sock";
  StartServer(options);
  struct stat st {};
  ASSERT_EQ(stat((folder + "/run").c_str(), &st), 0);
  EXPECT_TRUE(S_ISDIR(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0755u);
  ControlClient client;
  std::string error;
  ASSERT_TRUE(client.Connect(options.socket_path, kTimeoutNs, &error)) << error;
  server_->Stop();
  std::filesystem::remove_all(folder);
}

TEST_F(ControlServerTest, BadOptionsAreNamed) {
  ControlServerOptions options;
  options.socket_path = "/tmp/" + std::string(120, 'x');
  ControlServer too_long(options, &handler_);
  std::string error;
  EXPECT_FALSE(too_long.Start(&error));
  EXPECT_NE(error.find("longer than 107 bytes"), std::string::npos) << error;
  options.socket_path = path_;
  options.max_clients = 0;
  ControlServer no_clients(options, &handler_);
  EXPECT_FALSE(no_clients.Start(&error));
  EXPECT_NE(error.find("max_clients 0"), std::string::npos) << error;
}

TEST(ControlClient, NoServerNamesThePathAndTheReason) {
  const std::string path = TestSocketPath("absent");
  ControlClient client;
  std::string error;
  EXPECT_FALSE(client.Connect(path, kTimeoutNs, &error));
  EXPECT_EQ(error, "cannot connect to " + path + ": No such file or directory");
  EXPECT_EQ(client.fd(), -1);
  std::string reply;
  EXPECT_FALSE(client.Call("status", &reply, kTimeoutNs, &error));
}

TEST(ControlClient, TheHintNamesTheGroupWhenPermissionIsDenied) {
  const std::string denied = "cannot connect to /x: " + std::string(std::strerror(EACCES));
  EXPECT_STREQ(ControlConnectHint(denied), "is this user in the control socket's group?");
  EXPECT_STREQ(ControlConnectHint("cannot connect to /x: No such file or directory"),
               "is limo-mapper running?");
}

TEST(ControlClient, ASilentServerTimesOut) {
  const std::string path = TestSocketPath("silent");
  const int listener = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, path.c_str(), sizeof(address.sun_path) - 1);
  ASSERT_EQ(bind(listener, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0);
  ASSERT_EQ(listen(listener, 4), 0);
  ControlClient client;
  std::string error, reply;
  ASSERT_TRUE(client.Connect(path, kTimeoutNs, &error)) << error;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(client.Call("status", &reply, 100'000'000, &error));
  EXPECT_EQ(error, path + ": no reply within 100 ms");
  EXPECT_GE(std::chrono::steady_clock::now() - start, 90ms);
  close(listener);
  unlink(path.c_str());
}

}  // namespace
}  // namespace app
