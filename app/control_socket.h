#ifndef LIMO_APP_CONTROL_SOCKET_H_
#define LIMO_APP_CONTROL_SOCKET_H_

// The daemon's control socket (a UNIX stream socket speaking app/control_protocol.h) and the
// client that `limo-mapper ctl`, `teleop` and the tests use.

#include <poll.h>

#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstdint>
#include <cstring>
#include <deque>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "app/control_protocol.h"

namespace app {

inline constexpr char kDefaultControlSocketPath[] = "/run/limo-mapper/control.sock";

struct ControlServerOptions {
  std::string socket_path;  // at most 107 bytes (sun_path)
  std::string group;        // the socket file's group, by name; empty: keep the process's
  int max_clients = 8;      // connections served at once, plus the one-shot slot (see below)
  int64_t idle_timeout_ns = 60'000'000'000;  // a client silent this long is closed; 0: never
  // A client whose replies the socket has not taken for this long (it does not read them)
  // is disconnected.
  int64_t send_timeout_ns = 1'000'000'000;
};

// ControlServer: listens on options.socket_path and serves clients on its own thread.
//
// The thread poll()s the listening socket, the clients and an eventfd that Stop() signals.
// Every socket is non-blocking: a client that sends half a line and stalls never holds up the
// others; a client that does not read its replies is disconnected once its socket buffer is
// full and has taken nothing for send_timeout_ns (requests are answered in order, and a
// client's further requests wait while a reply of its own waits, so its backlog stays in the
// kernel's buffers and never grows the server's).
//
// Nobody is locked out: when the max_clients slots are full, a new connection takes the slot
// of the client that has been silent longest, if it has been silent for kEvictIdleNs (that
// client gets {"ok":false,"error":"disconnected: ..."}); else it takes the one-shot slot,
// kept free for one-shot commands such as `ctl status` or `ctl stop`: it is served one
// request, closed after its reply, and closed after kOneShotIdleNs of silence. Only when that
// slot is taken too is a connection refused with {"ok":false,"error":"too many clients"}.
// Requests the handler calls Slow() (they wait on disk) run on a worker thread, one at a time
// in arrival order: the server keeps serving everyone else meanwhile, and the asking
// client's further requests wait for its reply. Each request line is parsed here;
// a malformed one (or one longer than kMaxControlLineBytes, which is then discarded up to
// its newline) gets an error reply and never reaches the handler. Blank lines get no reply.
// Replies are sent with MSG_NOSIGNAL (a vanished client never raises SIGPIPE).
//
// Ownership: the handler is borrowed and must outlive Stop(); it is called on the server's
// thread only. Threads: Start/Stop/destructor from one owner thread; counters() from any.
// Allocates: Start() (client slots, buffers, the threads); per request, the handler's reply
// string and its copy into the client's output buffer, on the server's or the worker's thread.
class ControlServer {
 public:
  static constexpr std::size_t kReadChunkBytes = 4096;
  static constexpr int64_t kEvictIdleNs = 1'000'000'000;
  static constexpr int64_t kOneShotIdleNs = 2'000'000'000;

  ControlServer(const ControlServerOptions& options, ControlHandler* handler);
  ~ControlServer();  // Stop()
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Creates the parent folder (0755) when missing, removes a stale socket file (nobody
  // listening), binds, sets mode 0660 and the group, listens and starts the thread. False
  // and *error (naming the path, the group or the errno text) otherwise; a live socket at the
  // path is "another limo-mapper is running on <path>".
  [[nodiscard]] bool Start(std::string* error);
  // Closes every connection and the listening socket and removes the socket file. Idempotent.
  void Stop();
  bool running() const { return thread_.joinable(); }

  struct Counters {
    uint64_t connections = 0;       // accepted and served
    uint64_t requests = 0;          // non-blank lines received (malformed ones included)
    uint64_t malformed = 0;         // lines that got a parse error (oversized ones included)
    uint64_t rejected_clients = 0;  // turned away: too many clients
    uint64_t oversized_lines = 0;   // lines longer than kMaxControlLineBytes
    uint64_t disconnections = 0;    // served connections that ended (either side)
    uint64_t slow_clients = 0;      // disconnected because they did not read their replies
    uint64_t idle_timeouts = 0;     // disconnected after idle_timeout_ns of silence
    uint64_t evicted_clients = 0;   // disconnected to make room, after kEvictIdleNs of silence
    uint64_t one_shot_clients = 0;  // served in the one-shot slot
    uint64_t slow_requests = 0;     // handled on the worker thread
  };
  Counters counters() const;

 private:
  struct Client {
    int fd = -1;
    std::vector<char> input;  // received, not yet parsed: [input_begin, input_end)
    std::size_t input_begin = 0;
    std::size_t input_end = 0;
    std::string line;         // the partial request line (capacity kMaxControlLineBytes)
    bool discarding = false;  // inside an oversized line, skipping to its newline
    std::string output;       // reply bytes the socket has not taken yet
    std::size_t output_sent = 0;
    int64_t last_activity_ns = 0;
    int64_t blocked_since_ns = 0;  // when the socket last refused output; 0: not blocked
    uint64_t serial = 0;           // tells the connections of one slot apart
    bool one_shot = false;         // the one-shot slot: closed after one reply
    bool answered = false;         // one-shot: its reply is in `output`
    bool pending = false;          // a slow request of its own is on the worker
  };
  struct Job {
    std::size_t slot = 0;
    uint64_t serial = 0;
    ControlRequest request;
    std::string reply;
  };

  void Run();
  void Accept();
  // Parses received bytes and answers complete lines until the input is used up or a reply
  // waits for the socket; false when the client must be closed.
  bool Process(Client& client);
  void HandleLine(Client& client);
  // Sends pending output; false when the client must be closed.
  bool Flush(Client& client);
  void Close(Client& client);
  void CloseAll();
  int64_t NextDeadlineNs() const;
  int64_t IdleLimitNs(const Client& client) const;
  void WorkerLoop();
  void TakeFinishedJobs();

  const ControlServerOptions options_;
  ControlHandler* const handler_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;
  bool bound_ = false;  // the socket file at the path is ours (Stop() unlinks it)
  uint64_t bound_inode_ = 0;
  int64_t accept_paused_until_ns_ = 0;
  std::vector<Client> clients_;
  std::vector<struct pollfd> poll_fds_;  // wake, listen, then one per polled client
  std::vector<int> poll_clients_;        // the client slot of poll_fds_[kFirstClientFd + k]
  std::thread thread_;
  uint64_t next_serial_ = 0;

  // The worker for slow requests: jobs in, results out (the done eventfd wakes the server).
  int done_fd_ = -1;
  std::thread worker_;
  std::mutex jobs_mutex_;
  std::condition_variable jobs_cv_;
  std::deque<Job> jobs_;
  std::vector<Job> finished_;
  bool worker_stop_ = false;

  std::atomic<uint64_t> connections_{0};
  std::atomic<uint64_t> requests_{0};
  std::atomic<uint64_t> malformed_{0};
  std::atomic<uint64_t> rejected_clients_{0};
  std::atomic<uint64_t> oversized_lines_{0};
  std::atomic<uint64_t> disconnections_{0};
  std::atomic<uint64_t> slow_clients_{0};
  std::atomic<uint64_t> idle_timeouts_{0};
  std::atomic<uint64_t> evicted_clients_{0};
  std::atomic<uint64_t> one_shot_clients_{0};
  std::atomic<uint64_t> slow_requests_{0};
};

// ControlClient: one connection to a control socket; Call() sends a request line and waits
// for its reply line. Every wait has a deadline (timeouts in nanoseconds of CLOCK_MONOTONIC).
// Threads: one at a time. Allocates: the read buffer and the reply strings.
class ControlClient {
 public:
  ControlClient() = default;
  ~ControlClient() { Close(); }
  ControlClient(const ControlClient&) = delete;
  ControlClient& operator=(const ControlClient&) = delete;

  // False and *error ("cannot connect to <path>: <reason>") when nobody answers in time.
  bool Connect(const std::string& path, int64_t timeout_ns, std::string* error);
  // Sends `line` plus a newline and reads one reply line (without its newline) into *reply.
  bool Call(std::string_view line, std::string* reply, int64_t timeout_ns, std::string* error);
  // Sends `line` plus a newline without reading (replies wait in the socket).
  bool SendOnly(std::string_view line, std::string* error);
  // Reads one reply line, waiting up to timeout_ns.
  bool ReadLine(std::string* reply, int64_t timeout_ns, std::string* error);
  void Close();
  int fd() const { return fd_; }

 private:
  bool SendAll(std::string_view bytes, int64_t deadline_ns, std::string* error);
  bool ReadLineBefore(std::string* reply, int64_t deadline_ns, int64_t timeout_ns,
                      std::string* error);

  int fd_ = -1;
  std::string path_;
  std::string buffer_;  // bytes received after the last reply line
};

// CLOCK_MONOTONIC in nanoseconds.
int64_t ControlMonotonicNowNs();

// What to suggest after a failed Connect(): the group when permission was denied, the daemon
// otherwise.
inline const char* ControlConnectHint(const std::string& connect_error) {
  return connect_error.find(std::strerror(EACCES)) != std::string::npos
             ? "is this user in the control socket's group?"
             : "is limo-mapper running?";
}

}  // namespace app

#endif  // LIMO_APP_CONTROL_SOCKET_H_
