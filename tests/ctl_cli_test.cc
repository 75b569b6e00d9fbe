// `limo-mapper ctl` and `limo-mapper teleop` end to end, against a control server run in the
// test process with a fake handler.

#include <fcntl.h>
#include <pty.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/control_socket.h"
#include "tests/support/run_limo_mapper.h"
#include "tests/support/socket_path.h"

extern char** environ;

namespace {

using namespace std::chrono_literals;
using app::ControlRequest;
using Clock = std::chrono::steady_clock;

struct Received {
  Clock::time_point time;
  ControlRequest request;
};

// Replies like a daemon would; save-map is refused; records what came and when.
class FakeDaemon : public app::ControlHandler {
 public:
  std::string Handle(const ControlRequest& request) override {
    std::lock_guard<std::mutex> lock(mutex_);
    received_.push_back({Clock::now(), request});
    switch (request.kind) {
      case ControlRequest::Kind::kStatus:
        return raw_status_.empty()
                   ? R"({"ok":true,"state":"mapping","pose":{"x":1.5,"y":-2,"yaw":0.25},"scans_per_second":11.9})"
                   : raw_status_;
      case ControlRequest::Kind::kSaveMap:
        return R"({"ok":false,"error":"no map yet: \"out\" is empty"})";
      default:
        return R"({"ok":true,"state":"mapping"})";
    }
  }
  std::vector<Received> received() {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  void set_raw_status(std::string text) {
    std::lock_guard<std::mutex> lock(mutex_);
    raw_status_ = std::move(text);
  }

 private:
  std::mutex mutex_;
  std::vector<Received> received_;
  std::string raw_status_;
};

std::string TmpPath(const std::string& name) {
  const std::string folder = std::string(LIMO_TEST_TMP_DIR) + "/ctl";
  std::filesystem::create_directories(folder);
  return folder + "/" + name + "_" + std::to_string(getpid());
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class CtlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = tests::ShortSocketPath(::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove(path_);
    app::ControlServerOptions options;
    options.socket_path = path_;
    server_ = std::make_unique<app::ControlServer>(options, &daemon_);
    std::string error;
    ASSERT_TRUE(server_->Start(&error)) << error;
  }
  void TearDown() override { server_->Stop(); }
  tests::CommandOutcome Ctl(const std::string& arguments) {
    return tests::RunLimoMapper("ctl --socket " + path_ + " " + arguments);
  }

  std::string path_;
  FakeDaemon daemon_;
  std::unique_ptr<app::ControlServer> server_;
};

TEST_F(CtlTest, StatusPrintsTheReplyIndentedAndExitsZero) {
  const tests::CommandOutcome o = Ctl("status");
  EXPECT_EQ(o.exit_code, 0) << o.output;
  EXPECT_NE(o.output.find("\"state\": \"mapping\""), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("\n    \"x\": 1.5,"), std::string::npos) << o.output;
  ASSERT_EQ(daemon_.received().size(), 1u);
  EXPECT_EQ(daemon_.received()[0].request.kind, ControlRequest::Kind::kStatus);
}

TEST_F(CtlTest, JsonPrintsTheReplyAsSent) {
  const tests::CommandOutcome o = Ctl("--json status");
  EXPECT_EQ(o.exit_code, 0) << o.output;
  EXPECT_EQ(
      o.output,
      R"({"ok":true,"state":"mapping","pose":{"x":1.5,"y":-2,"yaw":0.25},"scans_per_second":11.9})"
      "\n");
}

TEST_F(CtlTest, EveryCommandReachesTheDaemon) {
  EXPECT_EQ(Ctl("new-map").exit_code, 0);
  EXPECT_EQ(Ctl("stop").exit_code, 0);
  const tests::CommandOutcome v = Ctl("velocity -0.2 0.75");
  EXPECT_EQ(v.exit_code, 0) << v.output;
  const std::vector<Received> r = daemon_.received();
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].request.kind, ControlRequest::Kind::kNewMap);
  EXPECT_EQ(r[1].request.kind, ControlRequest::Kind::kStop);
  EXPECT_EQ(r[2].request.kind, ControlRequest::Kind::kVelocity);
  EXPECT_DOUBLE_EQ(r[2].request.linear_mps, -0.2);
  EXPECT_DOUBLE_EQ(r[2].request.angular_radps, 0.75);
}

TEST_F(CtlTest, ARefusalExitsOneWithTheDaemonsError) {
  const tests::CommandOutcome o = Ctl("save-map");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("limo-mapper ctl: the daemon refused 'save-map': no map yet: \"out\" "
                          "is empty"),
            std::string::npos)
      << o.output;
}

TEST_F(CtlTest, AReplyThatIsNotJsonExitsOne) {
  daemon_.set_raw_status("this is not json");
  const tests::CommandOutcome o = Ctl("status");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("not a JSON object with \"ok\": this is not json"), std::string::npos)
      << o.output;
}

TEST_F(CtlTest, UsageErrorsExitTwoAndNameTheProblem) {
  struct Case {
    const char* arguments;
    const char* message;
  };
  for (const Case& c :
       {Case{"velocity 0.2", "velocity needs 2 numbers (V m/s, W rad/s), got 1"},
        Case{"velocity 0.2 fast", "velocity W 'fast' is not a number"},
        Case{"velocity nan 0", "velocity V 'nan' is not a finite number"},
        Case{"frobnicate", "unknown command 'frobnicate'"},
        Case{"status now", "status takes no arguments, got 1"}, Case{"", "COMMAND is required"},
        Case{"--timeout 0 status", "--timeout 0 is not in (0, 3600] seconds"}}) {
    const tests::CommandOutcome o = Ctl(c.arguments);
    EXPECT_EQ(o.exit_code, 2) << c.arguments << ": " << o.output;
    EXPECT_NE(o.output.find(c.message), std::string::npos) << c.arguments << ": " << o.output;
  }
  EXPECT_TRUE(daemon_.received().empty());  // nothing malformed was sent
}

TEST(Ctl, NoDaemonExitsOneWithTheMessage) {
  const std::string path = tests::ShortSocketPath("nobody");
  std::filesystem::remove(path);
  const tests::CommandOutcome o = tests::RunLimoMapper("ctl --socket " + path + " status");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("limo-mapper ctl: cannot connect to " + path +
                          ": No such file or directory; is limo-mapper running?"),
            std::string::npos)
      << o.output;
}

TEST(Ctl, HelpListsTheCommandsAndTheDefaultSocket) {
  const tests::CommandOutcome o = tests::RunLimoMapper("ctl --help");
  EXPECT_EQ(o.exit_code, 0) << o.output;
  for (const char* word : {"status", "save-map", "new-map", "velocity V W", "stop", "--json",
                           "/run/limo-mapper/control.sock"}) {
    EXPECT_NE(o.output.find(word), std::string::npos) << word << "\n" << o.output;
  }
}

// --- teleop ----------------------------------------------------------------------------

// limo-mapper teleop with stdin a pipe the test writes keys into; stdout and stderr to a file.
class Teleop {
 public:
  // With terminal >= 0, stdin is that terminal instead of a pipe.
  Teleop(const std::string& socket, const std::string& log, std::vector<std::string> extra = {},
         int terminal = -1)
      : log_(log) {
    int fds[2] = {-1, -1};
    if (terminal < 0) {
      EXPECT_EQ(pipe2(fds, O_CLOEXEC), 0);
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, terminal >= 0 ? terminal : fds[0], 0);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    std::vector<std::string> args = {"limo-mapper", "teleop", "--socket", socket};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    EXPECT_EQ(posix_spawn(&pid_, LIMO_MAPPER_BIN, &actions, nullptr, argv.data(), environ), 0);
    posix_spawn_file_actions_destroy(&actions);
    if (fds[0] >= 0) close(fds[0]);
    stdin_ = fds[1];
  }
  ~Teleop() {
    CloseStdin();
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  void Keys(std::string_view bytes) {
    ASSERT_EQ(write(stdin_, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  void CloseStdin() {
    if (stdin_ >= 0) close(stdin_);
    stdin_ = -1;
  }
  // The exit code, -1 for a signal, -2 when it did not end in time.
  int Wait(std::chrono::milliseconds limit = 3000ms) {
    const auto end = Clock::now() + limit;
    while (Clock::now() < end) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(5ms);
    }
    return -2;
  }
  pid_t pid() const { return pid_; }
  std::string log() const { return ReadFile(log_); }

 private:
  std::string log_;
  pid_t pid_ = -1;
  int stdin_ = -1;
};

class TeleopTest : public CtlTest {
 protected:
  std::string Log() {
    return TmpPath(::testing::UnitTest::GetInstance()->current_test_info()->name()) + ".log";
  }
  // Waits until the fake daemon has `n` requests.
  bool WaitForRequests(std::size_t n, std::chrono::milliseconds limit = 3000ms) {
    const auto end = Clock::now() + limit;
    while (Clock::now() < end) {
      if (daemon_.received().size() >= n) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }
  ControlRequest Last() { return daemon_.received().back().request; }
};

TEST_F(TeleopTest, SendsAt20HzFollowsTheKeysAndStopsAtEndOfInput) {
  Teleop teleop(path_, Log(), {"--linear", "0.5", "--angular", "2"});
  ASSERT_TRUE(WaitForRequests(1)) << teleop.log();
  // A `stop` latches in the daemon: teleop releases it before it drives.
  EXPECT_EQ(daemon_.received().front().request.kind, ControlRequest::Kind::kResume);
  // ~20 Hz: count over one second (a wide band: the machine is shared).
  const auto start = Clock::now();
  std::this_thread::sleep_for(1000ms);
  const auto end = Clock::now();
  std::size_t in_window = 0;
  for (const Received& r : daemon_.received()) {
    if (r.time >= start && r.time < end) {
      EXPECT_EQ(r.request.kind, ControlRequest::Kind::kVelocity);
      EXPECT_EQ(r.request.linear_mps, 0.0);
      EXPECT_EQ(r.request.angular_radps, 0.0);
      ++in_window;
    }
  }
  std::printf("teleop sent %zu velocity requests in %.3f s\n", in_window,
              std::chrono::duration<double>(end - start).count());
  EXPECT_GE(in_window, 12u);
  EXPECT_LE(in_window, 28u);

  struct Step {
    std::vector<std::string_view> writes;  // written 20 ms apart
    double v, w;
  };
  for (const Step& step : {Step{{"w"}, 0.5, 0.0}, Step{{"a"}, 0.5, 2.0}, Step{{"d"}, 0.5, -2.0},
                           Step{{"\x1b[", "B"}, -0.5, 0.0}, Step{{"\x1b", "[", "D"}, -0.5, 2.0},
                           Step{{" "}, 0.0, 0.0}, Step{{"\x1bOA"}, 0.5, 0.0}}) {
    for (std::string_view bytes : step.writes) {
      teleop.Keys(bytes);
      std::this_thread::sleep_for(20ms);
    }
    std::this_thread::sleep_for(150ms);
    const ControlRequest last = Last();
    EXPECT_EQ(last.kind, ControlRequest::Kind::kVelocity);
    EXPECT_DOUBLE_EQ(last.linear_mps, step.v) << step.writes[0];
    EXPECT_DOUBLE_EQ(last.angular_radps, step.w) << step.writes[0];
  }
  teleop.CloseStdin();
  EXPECT_EQ(teleop.Wait(), 0) << teleop.log();
  EXPECT_EQ(Last().kind, ControlRequest::Kind::kStop);
  EXPECT_NE(teleop.log().find("daemon: mapping"), std::string::npos) << teleop.log();
}

TEST_F(TeleopTest, QuitKeySendsStop) {
  Teleop teleop(path_, Log());
  ASSERT_TRUE(WaitForRequests(1)) << teleop.log();
  teleop.Keys("w");
  std::this_thread::sleep_for(150ms);
  EXPECT_DOUBLE_EQ(Last().linear_mps, 0.3);  // the default --linear
  teleop.Keys("q");
  EXPECT_EQ(teleop.Wait(), 0) << teleop.log();
  EXPECT_EQ(Last().kind, ControlRequest::Kind::kStop);
}

TEST_F(TeleopTest, SigtermSendsStopAndExitsOne) {
  Teleop teleop(path_, Log());
  ASSERT_TRUE(WaitForRequests(3)) << teleop.log();
  kill(teleop.pid(), SIGTERM);
  EXPECT_EQ(teleop.Wait(), 1) << teleop.log();
  EXPECT_EQ(Last().kind, ControlRequest::Kind::kStop);
  EXPECT_NE(teleop.log().find("stopped by SIGTERM"), std::string::npos) << teleop.log();
}

TEST_F(TeleopTest, SigkillClosesTheConnection) {
  Teleop teleop(path_, Log());
  ASSERT_TRUE(WaitForRequests(3)) << teleop.log();
  EXPECT_EQ(server_->counters().disconnections, 0u);
  kill(teleop.pid(), SIGKILL);
  EXPECT_EQ(teleop.Wait(), -1);
  const auto end = Clock::now() + 1000ms;
  while (server_->counters().disconnections == 0 && Clock::now() < end) {
    std::this_thread::sleep_for(2ms);
  }
  EXPECT_EQ(server_->counters().disconnections, 1u);  // the server saw the end of the stream
  const std::size_t n = daemon_.received().size();
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(daemon_.received().size(), n);                  // and nothing more comes
  EXPECT_EQ(Last().kind, ControlRequest::Kind::kVelocity);  // no stop: the deadman's job
}

TEST_F(TeleopTest, TheDaemonGoingAwayEndsItWithExitOne) {
  Teleop teleop(path_, Log());
  ASSERT_TRUE(WaitForRequests(3)) << teleop.log();
  server_->Stop();
  EXPECT_EQ(teleop.Wait(), 1) << teleop.log();
  EXPECT_NE(teleop.log().find("limo-mapper teleop: lost the daemon: " + path_ +
                              ": the daemon closed the connection"),
            std::string::npos)
      << teleop.log();
}

// On a terminal: raw mode while it runs, the settings as they were on every way out.
TEST_F(TeleopTest, TheTerminalIsRawWhileItRunsAndRestoredOnEveryWayOut) {
  struct WayOut {
    const char* name;
    int signal_number;  // 0: a key
    const char* key;
    int exit_code;
  };
  for (const WayOut& way :
       {WayOut{"q", 0, "q", 0}, WayOut{"Ctrl-C", 0, "\x03", 0}, WayOut{"SIGTERM", SIGTERM, "", 1},
        WayOut{"SIGHUP", SIGHUP, "", 1}, WayOut{"SIGINT", SIGINT, "", 0}}) {
    int master = -1;
    int slave = -1;
    ASSERT_EQ(openpty(&master, &slave, nullptr, nullptr, nullptr), 0);
    termios before{};
    ASSERT_EQ(tcgetattr(slave, &before), 0);
    const std::size_t sent = daemon_.received().size();
    Teleop teleop(path_, Log(), {}, slave);
    ASSERT_TRUE(WaitForRequests(sent + 2)) << way.name << ": " << teleop.log();
    termios during{};
    ASSERT_EQ(tcgetattr(slave, &during), 0);
    EXPECT_EQ(during.c_lflag & (ICANON | ECHO | ISIG), 0u) << way.name;
    if (way.signal_number != 0) {
      kill(teleop.pid(), way.signal_number);
    } else {
      ASSERT_EQ(write(master, way.key, 1), 1);
    }
    EXPECT_EQ(teleop.Wait(), way.exit_code) << way.name << ": " << teleop.log();
    EXPECT_EQ(Last().kind, ControlRequest::Kind::kStop) << way.name;
    termios after{};
    ASSERT_EQ(tcgetattr(slave, &after), 0);
    EXPECT_EQ(after.c_lflag, before.c_lflag) << way.name;
    EXPECT_EQ(after.c_iflag, before.c_iflag) << way.name;
    EXPECT_EQ(after.c_oflag, before.c_oflag) << way.name;
    EXPECT_EQ(after.c_cc[VMIN], before.c_cc[VMIN]) << way.name;
    close(master);
    close(slave);
  }
}

TEST(TeleopCli, NoDaemonAndBadSpeeds) {
  const std::string path = tests::ShortSocketPath("teleop_nobody");
  std::filesystem::remove(path);
  tests::CommandOutcome o = tests::RunLimoMapper("teleop --socket " + path + " < /dev/null");
  EXPECT_EQ(o.exit_code, 1) << o.output;
  EXPECT_NE(o.output.find("cannot connect to " + path +
                          ": No such file or directory; is "
                          "limo-mapper running?"),
            std::string::npos)
      << o.output;
  o = tests::RunLimoMapper("teleop --socket " + path + " --linear -1 < /dev/null");
  EXPECT_EQ(o.exit_code, 2) << o.output;
  EXPECT_NE(o.output.find("--linear -1 is not in (0, 5] m/s"), std::string::npos) << o.output;
  o = tests::RunLimoMapper("teleop --socket " + path + " --angular nan < /dev/null");
  EXPECT_EQ(o.exit_code, 2) << o.output;
}

}  // namespace
