#ifndef LIMO_SIM_HAL_LASER_LOG_SIMULATOR_H_
#define LIMO_SIM_HAL_LASER_LOG_SIMULATOR_H_

// sim::SimulateLaserLog: a robot with a 180-degree laser driven along a world file's path,
// written as a CARMEN log like the Freiburg benchmark's (FLASER lines, sim_hal/carmen_log.h
// reads them), with the true pose of every scan. `limo-mapper bench slam --sensor laser180`
// replays such logs with config/freiburg.toml exactly as it replays the real ones, so the
// one configuration for those lasers is measured on buildings no value was chosen on.
//
// The robot turns on the spot towards the next waypoint, then drives to it (speed and turn
// rate limited, accelerations bounded), integrated every 10 ms. The laser: `beams` readings
// over 180 degrees from -90 degrees (the FLASER convention for an even count: 180 / beams
// apart), `rate_hz` scans a second, each taken at one pose (no motion during a sweep, as the
// FLASER format assumes), Gaussian range noise, no return (written as 81.91 m, read as free
// space) beyond max_range_m, from glass (reflectivity 0) or at grazing incidence.
//
// The wheel odometry: each 10 ms step's true motion, with a translation scale error fixed
// per run, a heading drift per metre fixed per run and random noise growing with the square
// root of the distance and of the turn. The defaults are the Freiburg logs' odometry as
// measured against their SLAM trajectories over 1 s steps (Intel: translation +3.5 % with
// 5 % noise, heading -3.5 deg/m on straights with 1.2 deg rms per 0.27 m step, 1.8 deg rms
// per 15 deg turned; ACES: +0.4 %, +0.3 deg/m, 0.46 deg rms per 0.38 m, 2.1 deg rms per
// 15 deg): the run's scale and drift are drawn from the seed within the defaults' bounds.
//
// What the Freiburg logs have and a world file does not, on request (both off by default):
// people walking (`people`: circles of 0.25 m radius going back and forth along the path's
// legs at 0.5 to 1.3 m/s, each from its own point and direction; the laser sees them, the
// map must not keep them), and spurious returns (`spurious_return_share` of the readings
// replaced by a range uniform between 0 and the true one: dust, a cable, a reflection).
//
// Units: metres, radians, seconds (the log's ipc_timestamp starts at start_time_s).
// Threads: any. Allocates: freely (an offline tool).

#include <cstdint>
#include <string>
#include <vector>

#include "sim_hal/world_file.h"

namespace sim {

struct LaserLogOptions {
  uint64_t seed = 1;
  // The laser.
  int beams = 180;
  double rate_hz = 5.0;
  double max_range_m = 50.0;
  double range_noise_m = 0.01;       // standard deviation
  double min_incidence_cos = 0.1;    // steeper than this: no return
  double no_return_range_m = 81.91;  // what a no-return reading says (>= 80: free space)
  // The robot.
  double linear_mps = 0.4;
  double angular_radps = 0.5;
  double linear_accel_mps2 = 0.5;
  double angular_accel_radps2 = 1.0;
  double waypoint_tolerance_m = 0.1;
  // The odometry: per run, scale in [-max, max] and drift in [-max, max], from the seed.
  double max_translation_scale_error = 0.035;
  double max_heading_drift_rad_per_m = 0.061;  // 3.5 deg/m
  double translation_noise_per_sqrt_m = 0.04;  // m per sqrt(m), along the motion
  double lateral_noise_per_sqrt_m = 0.02;      // m per sqrt(m), across it
  double heading_noise_per_sqrt_m = 0.0128;    // rad per sqrt(m): 0.73 deg per sqrt(m)
  double heading_noise_per_sqrt_rad = 0.068;   // rad per sqrt(rad): 1.8 deg per 15 deg
  // What the world file does not have (see above); 0 and 0: the world alone.
  int people = 0;
  double spurious_return_share = 0.0;
  double start_time_s = 1000.0;
  double settle_seconds = 1.0;  // standing still before and after the path
  // Give up on the path after this much simulated time (0: three times what the path needs
  // at full speed, plus a minute).
  double max_seconds = 0.0;
};

struct LaserLogScan {
  double time_s = 0.0;  // the FLASER line's ipc_timestamp
  Pose2D truth;         // the robot's (and laser's) true pose, world frame
  Pose2D odometry;      // the odometry pose the line carries
};

struct SimulatedLaserLog {
  std::string clf;  // the CARMEN log
  std::vector<LaserLogScan> scans;
  double path_m = 0.0;
  double seconds = 0.0;
  bool path_completed = false;
  double translation_scale_error = 0.0;  // the run's
  double heading_drift_rad_per_m = 0.0;
  int no_returns = 0;        // readings written as no return
  int people_returns = 0;    // readings that ended on a person
  int spurious_returns = 0;  // readings replaced by a spurious range
};

// False with *error when the options are out of range or the world has no waypoints.
[[nodiscard]] bool SimulateLaserLog(const WorldFile& world, const LaserLogOptions& options,
                                    SimulatedLaserLog* log, std::string* error);

}  // namespace sim

#endif  // LIMO_SIM_HAL_LASER_LOG_SIMULATOR_H_
