#include "app/control_socket.h"

#include <grp.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>

#include "core/check.h"

namespace app {
namespace {

constexpr int kListenBacklog = 16;
constexpr int64_t kAcceptPauseNs = 100'000'000;  // after accept() ran out of descriptors
constexpr int kMaxClientsLimit = 1024;
constexpr std::size_t kMaxReplyBytes = 1 << 20;  // client side: a longer reply is an error
constexpr char kTooManyClients[] = "{\"ok\":false,\"error\":\"too many clients\"}\n";
constexpr char kEvicted[] =
    "{\"ok\":false,\"error\":\"disconnected: idle while every slot was taken\"}\n";
// poll_fds_: the stop eventfd, the worker's done eventfd, the listening socket, the clients.
constexpr std::size_t kFirstClientFd = 3;

std::string ErrnoText(int err) { return std::strerror(err); }

bool Fail(std::string* error, std::string text) {
  if (error != nullptr) *error = std::move(text);
  return false;
}

bool FillAddress(const std::string& path, sockaddr_un* address) {
  if (path.empty() || path.size() >= sizeof(address->sun_path)) return false;
  std::memset(address, 0, sizeof(*address));
  address->sun_family = AF_UNIX;
  std::memcpy(address->sun_path, path.data(), path.size());
  return true;
}

// mkdir -p with mode 0755 for the folders it creates.
bool MakeFolders(const std::string& folder, std::string* error) {
  if (folder.empty()) return true;
  struct stat st {};
  if (stat(folder.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) return true;
    return Fail(error, "cannot create folder " + folder + ": it exists and is not a folder");
  }
  const std::size_t slash = folder.find_last_of('/');
  if (slash != std::string::npos && slash > 0) {
    if (!MakeFolders(folder.substr(0, slash), error)) return false;
  }
  if (mkdir(folder.c_str(), 0755) != 0 && errno != EEXIST) {
    return Fail(error, "cannot create folder " + folder + ": " + ErrnoText(errno));
  }
  // mkdir() applies the umask; the folder is 0755 whatever it is.
  if (chmod(folder.c_str(), 0755) != 0) {
    return Fail(error, "cannot set mode 0755 on " + folder + ": " + ErrnoText(errno));
  }
  return true;
}

bool LookUpGroup(const std::string& name, gid_t* gid, std::string* error) {
  std::vector<char> buffer(16384);
  group entry{};
  group* found = nullptr;
  while (true) {
    const int rc = getgrnam_r(name.c_str(), &entry, buffer.data(), buffer.size(), &found);
    if (rc == ERANGE && buffer.size() < (1u << 22)) {
      buffer.resize(buffer.size() * 2);
      continue;
    }
    if (rc != 0) {
      return Fail(error, "cannot look up group '" + name + "': " + ErrnoText(rc));
    }
    break;
  }
  if (found == nullptr) {
    return Fail(error, "unknown group '" + name + "' for the control socket");
  }
  *gid = found->gr_gid;
  return true;
}

int PollMs(int64_t deadline_ns) {
  if (deadline_ns < 0) return -1;
  const int64_t left = deadline_ns - ControlMonotonicNowNs();
  if (left <= 0) return 0;
  return static_cast<int>(std::min<int64_t>((left + 999'999) / 1'000'000, 60'000));
}

}  // namespace

int64_t ControlMonotonicNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// ---------------------------------------------------------------------------------------
// ControlServer

ControlServer::ControlServer(const ControlServerOptions& options, ControlHandler* handler)
    : options_(options), handler_(handler) {
  LIMO_CHECK(handler_ != nullptr);
}

ControlServer::~ControlServer() { Stop(); }

bool ControlServer::Start(std::string* error) {
  if (running()) return Fail(error, "the control server is already running");
  const std::string& path = options_.socket_path;
  sockaddr_un address{};
  if (!FillAddress(path, &address)) {
    return Fail(error, "control socket path '" + path + "' is empty or longer than " +
                           std::to_string(sizeof(address.sun_path) - 1) + " bytes");
  }
  if (options_.max_clients < 1 || options_.max_clients > kMaxClientsLimit) {
    return Fail(error, "control socket max_clients " + std::to_string(options_.max_clients) +
                           " is not in [1, " + std::to_string(kMaxClientsLimit) + "]");
  }
  if (options_.idle_timeout_ns < 0 || options_.send_timeout_ns <= 0) {
    return Fail(error, "control socket timeouts must be positive (idle 0 means none)");
  }
  gid_t gid = 0;
  if (!options_.group.empty() && !LookUpGroup(options_.group, &gid, error)) return false;
  const std::size_t slash = path.find_last_of('/');
  if (slash != std::string::npos && slash > 0 && !MakeFolders(path.substr(0, slash), error)) {
    return false;
  }

  // Something at the path already: a live daemon, a stale socket file, or not a socket.
  struct stat st {};
  if (lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      return Fail(error, path + " exists and is not a socket (not removed)");
    }
    // Non-blocking: a live server whose backlog is full answers EAGAIN instead of blocking.
    const int probe = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (probe < 0) return Fail(error, "cannot create a socket: " + ErrnoText(errno));
    const int rc = connect(probe, reinterpret_cast<const sockaddr*>(&address), sizeof(address));
    const int err = errno;
    close(probe);
    if (rc == 0 || err == EAGAIN) {
      return Fail(error, "another limo-mapper is running on " + path);
    }
    if (err != ECONNREFUSED) {
      return Fail(error, "cannot check the socket file " + path + ": " + ErrnoText(err));
    }
    if (unlink(path.c_str()) != 0 && errno != ENOENT) {
      return Fail(error, "cannot remove the stale socket file " + path + ": " + ErrnoText(errno));
    }
  }

  listen_fd_ = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) return Fail(error, "cannot create a socket: " + ErrnoText(errno));
  const auto fail = [&](std::string text) {
    Stop();
    return Fail(error, std::move(text));
  };
  if (bind(listen_fd_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) != 0) {
    return fail("cannot bind the control socket " + path + ": " + ErrnoText(errno));
  }
  bound_ = true;
  if (lstat(path.c_str(), &st) == 0) bound_inode_ = st.st_ino;
  if (chmod(path.c_str(), 0660) != 0) {
    return fail("cannot set mode 0660 on " + path + ": " + ErrnoText(errno));
  }
  if (!options_.group.empty() && chown(path.c_str(), static_cast<uid_t>(-1), gid) != 0) {
    return fail("cannot give " + path + " to group '" + options_.group + "': " + ErrnoText(errno));
  }
  if (listen(listen_fd_, kListenBacklog) != 0) {
    return fail("cannot listen on " + path + ": " + ErrnoText(errno));
  }
  wake_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) return fail("cannot create an eventfd: " + ErrnoText(errno));
  done_fd_ = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (done_fd_ < 0) return fail("cannot create an eventfd: " + ErrnoText(errno));

  // max_clients slots, then the one-shot slot.
  clients_.assign(static_cast<std::size_t>(options_.max_clients) + 1, Client{});
  for (Client& client : clients_) {
    client.input.resize(kReadChunkBytes);
    client.line.reserve(kMaxControlLineBytes);
    client.output.reserve(1024);
  }
  clients_.back().one_shot = true;
  poll_fds_.assign(clients_.size() + kFirstClientFd, pollfd{});
  poll_clients_.assign(clients_.size(), -1);
  {
    std::lock_guard<std::mutex> lock(jobs_mutex_);
    worker_stop_ = false;
    jobs_.clear();
    finished_.clear();
  }
  worker_ = std::thread([this] { WorkerLoop(); });
  thread_ = std::thread([this] { Run(); });
  return true;
}

void ControlServer::Stop() {
  if (thread_.joinable()) {
    const uint64_t one = 1;
    while (write(wake_fd_, &one, sizeof(one)) < 0 && errno == EINTR) {
    }
    thread_.join();
  }
  if (worker_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      worker_stop_ = true;
      jobs_.clear();  // queued slow requests go unanswered: their clients are closed below
    }
    jobs_cv_.notify_all();
    worker_.join();  // a slow request in progress finishes first
  }
  CloseAll();
  if (listen_fd_ >= 0) {
    close(listen_fd_);
    listen_fd_ = -1;
  }
  if (wake_fd_ >= 0) {
    close(wake_fd_);
    wake_fd_ = -1;
  }
  if (done_fd_ >= 0) {
    close(done_fd_);
    done_fd_ = -1;
  }
  if (bound_) {
    // Only our own socket file: not one that a later server put at the same path.
    struct stat st {};
    if (lstat(options_.socket_path.c_str(), &st) == 0 && st.st_ino == bound_inode_) {
      unlink(options_.socket_path.c_str());
    }
    bound_ = false;
  }
}

ControlServer::Counters ControlServer::counters() const {
  Counters c;
  c.connections = connections_.load(std::memory_order_relaxed);
  c.requests = requests_.load(std::memory_order_relaxed);
  c.malformed = malformed_.load(std::memory_order_relaxed);
  c.rejected_clients = rejected_clients_.load(std::memory_order_relaxed);
  c.oversized_lines = oversized_lines_.load(std::memory_order_relaxed);
  c.disconnections = disconnections_.load(std::memory_order_relaxed);
  c.slow_clients = slow_clients_.load(std::memory_order_relaxed);
  c.idle_timeouts = idle_timeouts_.load(std::memory_order_relaxed);
  c.evicted_clients = evicted_clients_.load(std::memory_order_relaxed);
  c.one_shot_clients = one_shot_clients_.load(std::memory_order_relaxed);
  c.slow_requests = slow_requests_.load(std::memory_order_relaxed);
  return c;
}

int64_t ControlServer::IdleLimitNs(const Client& client) const {
  if (client.pending) return 0;  // waiting for its own slow reply: not idle
  if (client.one_shot) {
    return options_.idle_timeout_ns > 0 ? std::min(options_.idle_timeout_ns, kOneShotIdleNs)
                                        : kOneShotIdleNs;
  }
  return options_.idle_timeout_ns;
}

int64_t ControlServer::NextDeadlineNs() const {
  int64_t next = -1;
  const auto consider = [&next](int64_t t) { next = next < 0 ? t : std::min(next, t); };
  for (const Client& client : clients_) {
    if (client.fd < 0) continue;
    if (client.blocked_since_ns != 0) {
      consider(client.blocked_since_ns + options_.send_timeout_ns);
    } else if (IdleLimitNs(client) > 0) {
      consider(client.last_activity_ns + IdleLimitNs(client));
    }
  }
  return next;
}

void ControlServer::WorkerLoop() {
  while (true) {
    Job job;
    {
      std::unique_lock<std::mutex> lock(jobs_mutex_);
      jobs_cv_.wait(lock, [&] { return worker_stop_ || !jobs_.empty(); });
      if (worker_stop_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    try {
      job.reply = handler_->Handle(job.request);
    } catch (const std::exception& e) {
      job.reply = ControlErrorReply(std::string("internal error: ") + e.what());
    }
    {
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      finished_.push_back(std::move(job));
    }
    const uint64_t one = 1;
    while (write(done_fd_, &one, sizeof(one)) < 0 && errno == EINTR) {
    }
  }
}

void ControlServer::TakeFinishedJobs() {
  uint64_t count = 0;
  while (read(done_fd_, &count, sizeof(count)) < 0 && errno == EINTR) {
  }
  std::vector<Job> finished;
  {
    std::lock_guard<std::mutex> lock(jobs_mutex_);
    finished.swap(finished_);
  }
  for (Job& job : finished) {
    Client& client = clients_[job.slot];
    // The asker may have gone (and another connection taken its slot) meanwhile.
    if (client.fd < 0 || client.serial != job.serial || !client.pending) continue;
    client.pending = false;
    client.last_activity_ns = ControlMonotonicNowNs();
    client.output += job.reply;
    client.output += '\n';
    if (client.one_shot) client.answered = true;
    if (!Flush(client) || !Process(client)) Close(client);
  }
}

void ControlServer::Run() {
  while (true) {
    poll_fds_[0] = pollfd{wake_fd_, POLLIN, 0};
    poll_fds_[1] = pollfd{done_fd_, POLLIN, 0};
    // Out of descriptors: the backlog waits (polling it would spin) until the pause ends.
    const bool accepting = ControlMonotonicNowNs() >= accept_paused_until_ns_;
    poll_fds_[2] = pollfd{listen_fd_, static_cast<short>(accepting ? POLLIN : 0), 0};
    std::size_t n = kFirstClientFd;
    for (std::size_t i = 0; i < clients_.size(); ++i) {
      const Client& client = clients_[i];
      if (client.fd < 0) continue;
      // Waiting output first: the client's next requests wait until its reply is taken. A
      // client whose slow request is on the worker is only watched for hanging up.
      const short events = client.pending                              ? short{0}
                           : client.output_sent < client.output.size() ? short{POLLOUT}
                                                                       : short{POLLIN};
      poll_clients_[n - kFirstClientFd] = static_cast<int>(i);
      poll_fds_[n++] = pollfd{client.fd, events, 0};
    }
    int64_t deadline = NextDeadlineNs();
    if (!accepting && (deadline < 0 || accept_paused_until_ns_ < deadline)) {
      deadline = accept_paused_until_ns_;
    }
    const int rc = poll(poll_fds_.data(), n, PollMs(deadline));
    if (rc < 0 && errno != EINTR) return;  // cannot happen with valid descriptors
    if (rc > 0 && poll_fds_[0].revents != 0) return;
    if (rc > 0) {
      if (poll_fds_[1].revents != 0) TakeFinishedJobs();
      for (std::size_t k = kFirstClientFd; k < n; ++k) {
        const short revents = poll_fds_[k].revents;
        if (revents == 0) continue;
        Client& client = clients_[static_cast<std::size_t>(poll_clients_[k - kFirstClientFd])];
        if (client.fd < 0) continue;  // closed by TakeFinishedJobs() above
        bool keep = true;
        if ((revents & POLLOUT) != 0) {
          keep = Flush(client) && Process(client);
        } else if ((revents & POLLIN) != 0) {
          const ssize_t got = recv(client.fd, client.input.data(), client.input.size(), 0);
          if (got > 0) {
            client.input_begin = 0;
            client.input_end = static_cast<std::size_t>(got);
            client.last_activity_ns = ControlMonotonicNowNs();
            keep = Process(client);
          } else if (got == 0) {
            keep = false;  // the client is gone; a partial line goes with it
          } else {
            keep = errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
          }
        } else {
          keep = false;  // POLLHUP, POLLERR or POLLNVAL without data
        }
        if (!keep) Close(client);
      }
      if ((poll_fds_[2].revents & POLLIN) != 0) Accept();
    }
    const int64_t now = ControlMonotonicNowNs();
    for (Client& client : clients_) {
      if (client.fd < 0) continue;
      if (client.blocked_since_ns != 0) {
        if (now - client.blocked_since_ns >= options_.send_timeout_ns) {
          slow_clients_.fetch_add(1, std::memory_order_relaxed);
          Close(client);
        }
      } else if (client.one_shot && client.answered && client.output.empty()) {
        Close(client);  // its one reply is out
      } else if (IdleLimitNs(client) > 0 && now - client.last_activity_ns >= IdleLimitNs(client)) {
        idle_timeouts_.fetch_add(1, std::memory_order_relaxed);
        Close(client);
      }
    }
  }
}

void ControlServer::Accept() {
  while (true) {
    const int fd = accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR || errno == ECONNABORTED) continue;
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
        accept_paused_until_ns_ = ControlMonotonicNowNs() + kAcceptPauseNs;
      }
      return;  // EAGAIN: nobody else is waiting
    }
    Client* slot = nullptr;
    for (std::size_t i = 0; i + 1 < clients_.size(); ++i) {
      if (clients_[i].fd < 0) {
        slot = &clients_[i];
        break;
      }
    }
    if (slot == nullptr) {
      // Every slot is taken: the longest-silent client makes room, if it has been silent long.
      const int64_t now = ControlMonotonicNowNs();
      Client* idlest = nullptr;
      for (std::size_t i = 0; i + 1 < clients_.size(); ++i) {
        Client& c = clients_[i];
        if (c.pending || c.output_sent < c.output.size()) continue;
        if (idlest == nullptr || c.last_activity_ns < idlest->last_activity_ns) idlest = &c;
      }
      if (idlest != nullptr && now - idlest->last_activity_ns >= kEvictIdleNs) {
        evicted_clients_.fetch_add(1, std::memory_order_relaxed);
        (void)send(idlest->fd, kEvicted, sizeof(kEvicted) - 1, MSG_NOSIGNAL | MSG_DONTWAIT);
        Close(*idlest);
        slot = idlest;
      }
    }
    if (slot == nullptr && clients_.back().fd < 0) {
      slot = &clients_.back();
      one_shot_clients_.fetch_add(1, std::memory_order_relaxed);
    }
    if (slot == nullptr) {
      rejected_clients_.fetch_add(1, std::memory_order_relaxed);
      (void)send(fd, kTooManyClients, sizeof(kTooManyClients) - 1, MSG_NOSIGNAL | MSG_DONTWAIT);
      close(fd);
      continue;
    }
    connections_.fetch_add(1, std::memory_order_relaxed);
    slot->fd = fd;
    slot->input_begin = slot->input_end = 0;
    slot->line.clear();
    slot->discarding = false;
    slot->output.clear();
    slot->output_sent = 0;
    slot->last_activity_ns = ControlMonotonicNowNs();
    slot->blocked_since_ns = 0;
    slot->serial = ++next_serial_;
    slot->answered = false;
    slot->pending = false;
  }
}

bool ControlServer::Process(Client& client) {
  while (client.input_begin < client.input_end) {
    if (client.output_sent < client.output.size()) return true;  // wait for POLLOUT
    if (client.pending) return true;                             // wait for the worker
    if (client.answered) break;                                  // one-shot: done
    const char c = client.input[client.input_begin++];
    if (client.discarding) {
      if (c == '\n') client.discarding = false;
      continue;
    }
    if (c == '\n') {
      HandleLine(client);
      client.line.clear();
      if (!Flush(client)) return false;
      continue;
    }
    if (client.line.size() == kMaxControlLineBytes) {
      requests_.fetch_add(1, std::memory_order_relaxed);
      malformed_.fetch_add(1, std::memory_order_relaxed);
      oversized_lines_.fetch_add(1, std::memory_order_relaxed);
      client.output +=
          ControlErrorReply("request is longer than " + std::to_string(kMaxControlLineBytes) +
                            " bytes (discarded up to its newline)");
      client.output += '\n';
      client.line.clear();
      client.discarding = true;
      if (!Flush(client)) return false;
      continue;
    }
    client.line += c;
  }
  // The one-shot slot closes once its one reply is out.
  return !(client.answered && client.output.empty());
}

void ControlServer::HandleLine(Client& client) {
  if (IsBlankControlLine(client.line)) return;
  requests_.fetch_add(1, std::memory_order_relaxed);
  ControlRequest request;
  std::string error;
  if (!ParseControlRequest(client.line, &request, &error)) {
    malformed_.fetch_add(1, std::memory_order_relaxed);
    client.output += ControlErrorReply(error);
  } else if (handler_->Slow(request)) {
    slow_requests_.fetch_add(1, std::memory_order_relaxed);
    Job job;
    job.slot = static_cast<std::size_t>(&client - clients_.data());
    job.serial = client.serial;
    job.request = request;
    client.pending = true;
    {
      std::lock_guard<std::mutex> lock(jobs_mutex_);
      jobs_.push_back(std::move(job));
    }
    jobs_cv_.notify_one();
    return;  // the reply comes from the worker
  } else {
    try {
      client.output += handler_->Handle(request);
    } catch (const std::exception& e) {
      client.output += ControlErrorReply(std::string("internal error: ") + e.what());
    }
  }
  client.output += '\n';
  if (client.one_shot) client.answered = true;
}

bool ControlServer::Flush(Client& client) {
  while (client.output_sent < client.output.size()) {
    const ssize_t n = send(client.fd, client.output.data() + client.output_sent,
                           client.output.size() - client.output_sent, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      client.output_sent += static_cast<std::size_t>(n);
      client.blocked_since_ns = 0;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (client.blocked_since_ns == 0) client.blocked_since_ns = ControlMonotonicNowNs();
      return true;
    }
    return false;  // EPIPE, ECONNRESET: the client is gone
  }
  client.output.clear();
  client.output_sent = 0;
  client.blocked_since_ns = 0;
  return true;
}

void ControlServer::Close(Client& client) {
  if (client.fd < 0) return;
  close(client.fd);
  client.fd = -1;
  client.output.clear();
  client.output_sent = 0;
  client.blocked_since_ns = 0;
  client.line.clear();
  client.input_begin = client.input_end = 0;
  client.pending = false;
  client.answered = false;
  disconnections_.fetch_add(1, std::memory_order_relaxed);
}

void ControlServer::CloseAll() {
  for (Client& client : clients_) Close(client);
}

// ---------------------------------------------------------------------------------------
// ControlClient

bool ControlClient::Connect(const std::string& path, int64_t timeout_ns, std::string* error) {
  Close();
  path_ = path;
  sockaddr_un address{};
  if (!FillAddress(path, &address)) {
    return Fail(error, "cannot connect to " + path + ": the path is empty or longer than " +
                           std::to_string(sizeof(address.sun_path) - 1) + " bytes");
  }
  const int64_t deadline = ControlMonotonicNowNs() + timeout_ns;
  while (true) {
    fd_ = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd_ < 0) return Fail(error, "cannot connect to " + path + ": " + ErrnoText(errno));
    if (connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof(address)) == 0) {
      return true;
    }
    const int err = errno;
    Close();
    path_ = path;
    // EAGAIN: the listen backlog is full; the server is busy accepting, so try again.
    if ((err == EAGAIN || err == EINTR) && ControlMonotonicNowNs() < deadline) {
      usleep(5000);
      continue;
    }
    if (err == EAGAIN) {
      return Fail(error, "cannot connect to " + path + ": timed out after " +
                             std::to_string(timeout_ns / 1'000'000) + " ms");
    }
    return Fail(error, "cannot connect to " + path + ": " + ErrnoText(err));
  }
}

bool ControlClient::SendAll(std::string_view bytes, int64_t deadline_ns, std::string* error) {
  if (fd_ < 0) return Fail(error, "not connected");
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd_, POLLOUT, 0};
      const int rc = poll(&p, 1, PollMs(deadline_ns));
      if (rc == 0) return Fail(error, path_ + ": the daemon takes no requests (send timed out)");
      continue;
    }
    if (errno == EPIPE || errno == ECONNRESET) {
      return Fail(error, path_ + ": the daemon closed the connection");
    }
    return Fail(error, path_ + ": " + ErrnoText(errno));
  }
  return true;
}

bool ControlClient::SendOnly(std::string_view line, std::string* error) {
  std::string bytes(line);
  bytes += '\n';
  return SendAll(bytes, ControlMonotonicNowNs() + 1'000'000'000, error);
}

bool ControlClient::ReadLine(std::string* reply, int64_t timeout_ns, std::string* error) {
  return ReadLineBefore(reply, ControlMonotonicNowNs() + timeout_ns, timeout_ns, error);
}

bool ControlClient::ReadLineBefore(std::string* reply, int64_t deadline, int64_t timeout_ns,
                                   std::string* error) {
  if (fd_ < 0) return Fail(error, "not connected");
  while (true) {
    const std::size_t newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      reply->assign(buffer_, 0, newline);
      buffer_.erase(0, newline + 1);
      return true;
    }
    if (buffer_.size() > kMaxReplyBytes) {
      return Fail(error,
                  path_ + ": a reply longer than " + std::to_string(kMaxReplyBytes) + " bytes");
    }
    pollfd p{fd_, POLLIN, 0};
    const int rc = poll(&p, 1, PollMs(deadline));
    if (rc < 0 && errno == EINTR) continue;
    if (rc == 0) {
      return Fail(error,
                  path_ + ": no reply within " + std::to_string(timeout_ns / 1'000'000) + " ms");
    }
    char chunk[4096];
    const ssize_t n = recv(fd_, chunk, sizeof(chunk), 0);
    if (n > 0) {
      buffer_.append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) return Fail(error, path_ + ": the daemon closed the connection");
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
    return Fail(error, path_ + ": " + ErrnoText(errno));
  }
}

bool ControlClient::Call(std::string_view line, std::string* reply, int64_t timeout_ns,
                         std::string* error) {
  const int64_t deadline = ControlMonotonicNowNs() + timeout_ns;
  std::string bytes(line);
  bytes += '\n';
  if (!SendAll(bytes, deadline, error)) return false;
  return ReadLineBefore(reply, deadline, timeout_ns, error);
}

void ControlClient::Close() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  buffer_.clear();
}

}  // namespace app
