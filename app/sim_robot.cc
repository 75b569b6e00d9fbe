#include "app/sim_robot.h"

#include <cmath>
#include <optional>
#include <string_view>
#include <utility>

namespace app {
namespace {

constexpr int64_t kMinStepNs = 100'000;
constexpr int64_t kMaxStepNs = 10'000'000;
constexpr std::size_t kLinkCapacityBytes = 16384;  // per direction, a USB-serial buffer
constexpr std::size_t kCanQueueFrames = 1024;

sim::Pose2D Compose(const sim::Pose2D& a, const sim::Pose2D& b) {
  const double c = std::cos(a.theta);
  const double s = std::sin(a.theta);
  return {a.x + c * b.x - s * b.y, a.y + s * b.x + c * b.y, a.theta + b.theta};
}

// splitmix64 of the pair, so that every seed of SimRobotOptions gives other noise.
uint64_t MixSeed(uint64_t a, uint64_t b) {
  uint64_t z = a + 0x9E3779B97F4A7C15ull * (b + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

bool Finite(const sim::Pose2D& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

// Empty when the lidar model takes the options (its constructor checks the same).
std::string_view ValidateLidar(const sim::TminiProModelOptions& o) {
  if (!(o.frequency_hz >= sim::TminiProModel::kMinFrequencyHz &&
        o.frequency_hz <= sim::TminiProModel::kMaxFrequencyHz)) {
    return "lidar frequency_hz must be in 6..12";
  }
  if (o.samples_per_packet < 1 || o.samples_per_packet > 80) {
    return "lidar samples_per_packet must be in 1..80";
  }
  if (!(o.min_range_m >= 0.0 && o.max_range_m > o.min_range_m && std::isfinite(o.max_range_m))) {
    return "lidar ranges must satisfy 0 <= min_range_m < max_range_m (finite)";
  }
  if (!(o.range_noise_m >= 0.0 && std::isfinite(o.range_noise_m))) {
    return "lidar range_noise_m must be finite and >= 0";
  }
  if (!Finite(o.mounting) || !std::isfinite(o.zero_angle_deg)) {
    return "lidar mounting and zero_angle_deg must be finite";
  }
  if (o.spin_up_ns < 0 || o.latency_ns < 0) {
    return "lidar spin_up_ns and latency_ns must be >= 0";
  }
  return {};
}

}  // namespace

// ---------------------------------------------------------------------------------------
// TruthRing

void SimRobot::TruthRing::Add(int64_t time_ns, const sim::Pose2D& pose) {
  std::lock_guard lock(mutex_);
  if (size_ > 0) {
    const std::size_t last = (head_ + size_ - 1) % times_.size();
    if (time_ns <= times_[last]) {
      poses_[last] = pose;  // the same instant again: keep the newest
      return;
    }
  }
  if (size_ == times_.size()) {  // full: overwrite the oldest
    head_ = (head_ + 1) % times_.size();
    --size_;
  }
  const std::size_t at = (head_ + size_) % times_.size();
  times_[at] = time_ns;
  poses_[at] = pose;
  ++size_;
}

bool SimRobot::TruthRing::Interpolate(int64_t time_ns, bool clamp, sim::Pose2D* pose) const {
  if (size_ == 0) {
    return false;
  }
  const std::size_t n = times_.size();
  const auto time_of = [&](std::size_t k) { return times_[(head_ + k) % n]; };
  const auto pose_of = [&](std::size_t k) { return poses_[(head_ + k) % n]; };
  if (time_ns <= time_of(0)) {
    if (!clamp && time_ns < time_of(0)) return false;
    *pose = pose_of(0);
    return true;
  }
  if (time_ns >= time_of(size_ - 1)) {
    if (!clamp && time_ns > time_of(size_ - 1)) return false;
    *pose = pose_of(size_ - 1);
    return true;
  }
  // The first entry later than time_ns: in (0, size_ - 1].
  std::size_t lo = 0;
  std::size_t hi = size_ - 1;
  while (hi - lo > 1) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (time_of(mid) <= time_ns) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const double f =
      static_cast<double>(time_ns - time_of(lo)) / static_cast<double>(time_of(hi) - time_of(lo));
  const sim::Pose2D a = pose_of(lo);
  const sim::Pose2D b = pose_of(hi);
  *pose = {a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), a.theta + f * (b.theta - a.theta)};
  return true;
}

sim::Pose2D SimRobot::TruthRing::PoseAt(int64_t time_ns) const {
  // The model thread is the only writer, so it reads without the lock.
  sim::Pose2D pose;
  (void)Interpolate(time_ns, /*clamp=*/true, &pose);
  return pose;
}

bool SimRobot::TruthRing::Lookup(int64_t time_ns, sim::Pose2D* pose) const {
  std::lock_guard lock(mutex_);
  return Interpolate(time_ns, /*clamp=*/false, pose);
}

bool SimRobot::TruthRing::Latest(sim::Pose2D* pose) const {
  std::lock_guard lock(mutex_);
  if (size_ == 0) {
    return false;
  }
  *pose = poses_[(head_ + size_ - 1) % times_.size()];
  return true;
}

// ---------------------------------------------------------------------------------------
// SimRobot

std::unique_ptr<SimRobot> SimRobot::Create(const SimRobotOptions& options, std::string* error) {
  std::optional<sim::WorldFile> world = sim::LoadWorldFile(options.world_path, error);
  if (!world) {
    return nullptr;
  }
  if (!world->has_start) {
    *error = options.world_path +
             ": no 'start x y yaw_deg' line (the simulated robot needs a start pose)";
    return nullptr;
  }
  if (options.step_ns < kMinStepNs || options.step_ns > kMaxStepNs) {
    *error = "simulated robot: step_ns " + std::to_string(options.step_ns) +
             " is outside 100000..10000000 (0.1 .. 10 ms)";
    return nullptr;
  }
  if (const std::string_view why = sim::Validate(options.base); !why.empty()) {
    *error = "simulated robot: invalid base model options: " + std::string(why);
    return nullptr;
  }
  if (const std::string_view why = ValidateLidar(options.lidar); !why.empty()) {
    *error = "simulated robot: invalid lidar model options: " + std::string(why);
    return nullptr;
  }
  return std::unique_ptr<SimRobot>(new SimRobot(options, std::move(*world)));
}

SimRobot::SimRobot(const SimRobotOptions& options, sim::WorldFile world)
    : options_(options),
      world_(std::move(world)),
      truth_(static_cast<std::size_t>(
                 std::ceil(kHistorySeconds * 1e9 / static_cast<double>(options.step_ns))) +
             2),
      lidar_link_(sim::SimSerialLink::Options{kLinkCapacityBytes, MixSeed(options.seed, 1)}),
      chassis_link_(sim::SimSerialLink::Options{kLinkCapacityBytes, MixSeed(options.seed, 2)}),
      bus_(clock_, sim::SimCanBus::Options{2, kCanQueueFrames}) {
  sim::LimoBaseModelOptions base = options_.base;
  base.seed = MixSeed(base.seed, options_.seed);
  // The base runs on the wire the daemon uses; when the chassis is not simulated it runs on
  // the UART link, whose host end nobody opens (its frames are discarded).
  if (options_.simulate_chassis && !options_.chassis_uart) {
    base_end_ = &bus_.AddEndpoint();
    host_end_ = &bus_.AddEndpoint();
    base_ = std::make_unique<sim::LimoBaseModel>(*base_end_, base);
  } else {
    base_ = std::make_unique<sim::LimoBaseModel>(chassis_link_.device(), base);
  }
  if (options_.simulate_lidar) {
    sim::TminiProModelOptions lidar = options_.lidar;
    lidar.seed = MixSeed(lidar.seed, options_.seed);
    lidar_ =
        std::make_unique<sim::TminiProModel>(lidar_link_.device(), world_.world, truth_, lidar);
  }
  truth_.Add(clock_.NowNs(), world_.start);
}

SimRobot::~SimRobot() { Stop(); }

bool SimRobot::Start(std::string* error) {
  if (started_) {
    *error = "simulated robot: Start() was called before";
    return false;
  }
  started_ = true;
  running_.store(true);
  thread_ = std::thread([this] { Run(); });
  return true;
}

void SimRobot::Stop() {
  if (!running_.exchange(false)) {
    return;
  }
  if (thread_.joinable()) {
    thread_.join();
  }
}

hal::SerialPort* SimRobot::lidar_port() {
  return options_.simulate_lidar ? &lidar_link_.host() : nullptr;
}

hal::SerialPort* SimRobot::chassis_uart_port() {
  return options_.simulate_chassis && options_.chassis_uart ? &chassis_link_.host() : nullptr;
}

hal::CanBus* SimRobot::chassis_can_bus() { return host_end_; }

bool SimRobot::TruePoseAt(int64_t time_ns, sim::Pose2D* pose) const {
  return truth_.Lookup(time_ns, pose);
}

sim::Pose2D SimRobot::TruePose() const {
  sim::Pose2D pose = world_.start;
  (void)truth_.Latest(&pose);
  return pose;
}

void SimRobot::SetLidarUnplugged(bool unplugged) {
  if (!lidar_) {
    return;
  }
  lidar_unplug_wanted_.store(unplugged);
  if (unplugged) {
    lidar_link_.Disconnect();  // the host sees it at once; the replug waits for the model
  }
}

void SimRobot::SetLidarSilent(bool silent) { lidar_silent_wanted_.store(silent); }

void SimRobot::SetChassisSilent(bool silent) { base_->SetSilent(silent); }

SimRobot::Counters SimRobot::counters() const {
  Counters c{};
  c.steps = steps_.load(std::memory_order_relaxed);
  c.late_steps = late_steps_.load(std::memory_order_relaxed);
  c.lidar_bytes = lidar_ ? lidar_link_.device().counters().bytes_written : 0;
  c.chassis_frames = base_->counters().frames_sent;
  return c;
}

void SimRobot::Run() {
  const int64_t step = options_.step_ns;
  int64_t t = clock_.NowNs();
  StepOnce(t);
  while (running_.load(std::memory_order_relaxed)) {
    clock_.SleepUntilNs(t + step);
    const int64_t now = clock_.NowNs();
    // Every step due by now, in order; those more than a step behind are late.
    while (t + step <= now) {
      t += step;
      if (now - t > step) {
        late_steps_.fetch_add(1, std::memory_order_relaxed);
      }
      StepOnce(t);
    }
  }
}

void SimRobot::StepOnce(int64_t now_ns) {
  base_->Step(now_ns);
  const sim::LimoBaseTruth t = base_->truth();
  truth_.Add(now_ns, Compose(world_.start, {t.x_m, t.y_m, t.heading_rad}));
  if (lidar_) {
    ApplyLidarFaults(now_ns);
  }
  steps_.fetch_add(1, std::memory_order_relaxed);
}

void SimRobot::ApplyLidarFaults(int64_t now_ns) {
  const bool silent = lidar_silent_wanted_.load();
  if (silent != lidar_silent_applied_) {
    lidar_silent_applied_ = silent;
    if (silent) {
      lidar_->StallScan();
    } else {
      lidar_->ResumeScan(now_ns);
    }
  }
  lidar_->AdvanceTo(now_ns);
  // Only this thread plugs the cable back in, and only once the model has run through a
  // whole step unplugged (so it lost power, as the real lidar does).
  if (lidar_link_.connected()) {
    lidar_unplugged_steps_ = 0;
  } else if (++lidar_unplugged_steps_ >= 2 && !lidar_unplug_wanted_.load()) {
    lidar_link_.Reconnect();
    lidar_unplugged_steps_ = 0;
  }
}

}  // namespace app
