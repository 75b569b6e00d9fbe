#include "app/bench_workloads.h"

#include <bzlib.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>

#include "core/probability_grid_2d.h"
#include "core/range_data_2d.h"
#include "core/range_data_inserter_2d.h"

namespace app {
namespace {

constexpr double kPi = std::numbers::pi;
// Cartographer's kMaxProbability and the cost of a cell set to it.
constexpr float kOccupiedCost = 1.f - 0.9f;

struct Segment {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
};

void AddBox(double x0, double y0, double x1, double y1, std::vector<Segment>* segments) {
  segments->push_back({{x0, y0}, {x1, y0}});
  segments->push_back({{x1, y0}, {x1, y1}});
  segments->push_back({{x1, y1}, {x0, y1}});
  segments->push_back({{x0, y1}, {x0, y0}});
}

// Distance along the ray (origin, direction) to the nearest segment; +inf if none.
double CastRay(const std::vector<Segment>& segments, const Eigen::Vector2d& origin,
               const Eigen::Vector2d& direction) {
  double best = std::numeric_limits<double>::infinity();
  for (const Segment& s : segments) {
    const Eigen::Vector2d e = s.b - s.a;
    const double denom = direction.x() * e.y() - direction.y() * e.x();
    if (std::abs(denom) < 1e-12) continue;
    const Eigen::Vector2d w = s.a - origin;
    const double t = (w.x() * e.y() - w.y() * e.x()) / denom;
    const double u = (w.x() * direction.y() - w.y() * direction.x()) / denom;
    if (t > 1e-9 && u >= 0.0 && u <= 1.0 && t < best) best = t;
  }
  return best;
}

bool InsideAnyBox(const std::vector<Eigen::AlignedBox2d>& boxes, const Eigen::Vector2d& p,
                  double margin) {
  for (const Eigen::AlignedBox2d& box : boxes) {
    Eigen::AlignedBox2d grown = box;
    grown.min().array() -= margin;
    grown.max().array() += margin;
    if (grown.contains(p)) return true;
  }
  return false;
}

// A random initial offset: uniform in a disc of `radius` metres and +-`angle` radians.
solvers::Pose2D Perturb(const solvers::Pose2D& truth, double radius, double angle,
                        std::mt19937* rng) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  double dx = 0.0;
  double dy = 0.0;
  do {
    dx = unit(*rng);
    dy = unit(*rng);
  } while (dx * dx + dy * dy > 1.0);
  return {truth.x + radius * dx, truth.y + radius * dy, truth.theta + angle * unit(*rng)};
}

Eigen::Vector2f ToSensorFrame(const solvers::Pose2D& pose, const Eigen::Vector2d& world) {
  const Eigen::Vector2d local =
      Eigen::Rotation2Dd(-pose.theta) * (world - Eigen::Vector2d(pose.x, pose.y));
  return local.cast<float>();
}

// Marks every cell a segment passes through as occupied (cost 1 - 0.9f).
void RasteriseSegment(const Segment& s, BenchWorkload* w) {
  const double length = (s.b - s.a).norm();
  const int steps = static_cast<int>(std::ceil(length / (0.2 * w->resolution))) + 1;
  for (int k = 0; k <= steps; ++k) {
    const Eigen::Vector2d p = s.a + (s.b - s.a) * (static_cast<double>(k) / steps);
    const long i = std::lround((w->max_y - p.y()) / w->resolution - 0.5);
    const long j = std::lround((w->max_x - p.x()) / w->resolution - 0.5);
    if (i >= 0 && i < w->num_x_cells && j >= 0 && j < w->num_y_cells) {
      w->correspondence_cost[j * w->num_x_cells + i] = kOccupiedCost;
    }
  }
}

}  // namespace

solvers::GridView2D BenchWorkload::GridView() const {
  return solvers::GridView2D{
      correspondence_cost.data(), num_x_cells, num_y_cells, resolution, max_x, max_y};
}

solvers::ScanMatchProblem BenchWorkload::Problem(std::size_t k) const {
  const BenchCase& c = cases[k];
  solvers::ScanMatchProblem problem;
  problem.points = c.points;
  problem.grid = GridView();
  problem.target_translation = Eigen::Vector2d(c.init.x, c.init.y);
  problem.initial_pose = c.init;
  problem.weights = solvers::ScanMatchWeights{1.0, 10.0, 40.0};
  return problem;
}

BenchWorkload MakePaperWorkload(const int runs, const uint32_t seed) {
  BenchWorkload w;
  w.name = "paper";
  w.source = "synthetic (paper set-up, seed " + std::to_string(seed) + ")";
  w.resolution = 0.05;
  w.num_x_cells = 201;
  w.num_y_cells = 201;
  w.max_x = 0.5 * w.num_y_cells * w.resolution;  // grid centred on the origin
  w.max_y = 0.5 * w.num_x_cells * w.resolution;
  w.correspondence_cost.assign(static_cast<std::size_t>(w.num_x_cells) * w.num_y_cells,
                               solvers::kMaxCorrespondenceCost);
  std::vector<Segment> segments;
  AddBox(-4.0, -4.0, 4.0, 4.0, &segments);          // the room
  segments.push_back({{-2.0, -1.0}, {-2.0, 4.0}});  // an inner wall
  segments.push_back({{-2.0, 0.0}, {1.0, 0.0}});    // and a second one
  AddBox(1.5, -2.5, 2.5, -1.5, &segments);          // a box
  for (const Segment& s : segments) RasteriseSegment(s, &w);

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> position(-0.5, 0.5);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  for (int run = 0; run < runs; ++run) {
    BenchCase c;
    c.truth = {position(rng), position(rng), angle(rng)};
    c.init = Perturb(c.truth, 0.1, 3.0 * kPi / 180.0, &rng);
    while (c.points.size() < 5) {
      const double beam = angle(rng) + c.truth.theta;
      const Eigen::Vector2d origin(c.truth.x, c.truth.y);
      const double range = CastRay(segments, origin, {std::cos(beam), std::sin(beam)});
      if (!std::isfinite(range)) continue;
      c.points.push_back(
          ToSensorFrame(c.truth, origin + range * Eigen::Vector2d(std::cos(beam), std::sin(beam))));
    }
    w.cases.push_back(std::move(c));
  }
  return w;
}

BenchWorkload MakeRealisticWorkload(const int num_cases, const uint32_t seed) {
  constexpr int kBeams = 400;
  constexpr int kSubmapScans = 20;
  constexpr double kRangeNoise = 0.01;  // metres, 1 sigma
  std::vector<Segment> segments;
  std::vector<Eigen::AlignedBox2d> boxes;
  const auto furniture = [&](double x0, double y0, double x1, double y1) {
    AddBox(x0, y0, x1, y1, &segments);
    boxes.emplace_back(Eigen::Vector2d(x0, y0), Eigen::Vector2d(x1, y1));
  };
  AddBox(-4.0, -3.0, 4.0, 3.0, &segments);  // the 8 m x 6 m room
  furniture(-3.9, 1.9, -2.3, 2.9);          // a sofa against the wall
  furniture(-0.6, 0.6, 0.6, 1.4);           // a table
  furniture(2.8, -2.9, 3.9, -0.9);          // a cabinet
  furniture(1.6, 1.8, 2.2, 2.4);            // a box
  furniture(-2.4, -2.2, -1.8, -1.6);        // another box
  furniture(-0.1, -1.6, 0.2, -1.3);         // a pillar

  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, kRangeNoise);
  const auto scan = [&](const solvers::Pose2D& pose, std::vector<Eigen::Vector2d>* hits) {
    hits->clear();
    for (int b = 0; b < kBeams; ++b) {
      const double beam = pose.theta + 2.0 * kPi * b / kBeams;
      const Eigen::Vector2d direction(std::cos(beam), std::sin(beam));
      const Eigen::Vector2d origin(pose.x, pose.y);
      const double range = CastRay(segments, origin, direction);
      if (!std::isfinite(range) || range > 12.0) continue;
      hits->push_back(origin + (range + noise(rng)) * direction);
    }
  };

  // The submap: 20 scans along an ellipse around the table, inserted as Cartographer does.
  core::ProbabilityGrid2DOptions grid_options;
  grid_options.resolution = 0.05;
  grid_options.num_x_cells = 200;
  grid_options.num_y_cells = 200;
  core::ProbabilityGrid2D grid(core::CenteredMapLimits(Eigen::Vector2f::Zero(), grid_options));
  core::RangeDataInserter2D inserter(core::RangeDataInserter2DOptions{});
  auto range_data = std::make_unique<core::RangeData2D>();
  std::vector<Eigen::Vector2d> hits;
  for (int k = 0; k < kSubmapScans; ++k) {
    const double phase = 2.0 * kPi * k / kSubmapScans;
    const solvers::Pose2D pose{2.0 * std::cos(phase), -1.2 * std::sin(phase) - 0.6,
                               phase + 0.5 * kPi};
    scan(pose, &hits);
    range_data->origin = Eigen::Vector2f(static_cast<float>(pose.x), static_cast<float>(pose.y));
    range_data->returns.clear();
    range_data->misses.clear();
    for (const Eigen::Vector2d& h : hits) range_data->returns.push_back(h.cast<float>());
    (void)inserter.Insert(*range_data, &grid);
  }
  const solvers::GridView2D view = grid.view();

  BenchWorkload w;
  w.name = "realistic";
  w.source = "synthetic (furnished room, 20-scan submap, seed " + std::to_string(seed) + ")";
  w.resolution = view.resolution;
  w.max_x = view.max_x;
  w.max_y = view.max_y;
  w.num_x_cells = view.num_x_cells;
  w.num_y_cells = view.num_y_cells;
  w.correspondence_cost.assign(
      view.correspondence_cost,
      view.correspondence_cost + static_cast<std::size_t>(view.num_x_cells) * view.num_y_cells);

  std::uniform_real_distribution<double> px(-3.0, 3.0);
  std::uniform_real_distribution<double> py(-2.2, 2.2);
  std::uniform_real_distribution<double> heading(-kPi, kPi);
  while (static_cast<int>(w.cases.size()) < num_cases) {
    BenchCase c;
    c.truth = {px(rng), py(rng), heading(rng)};
    if (InsideAnyBox(boxes, {c.truth.x, c.truth.y}, 0.3)) continue;
    c.init = Perturb(c.truth, 0.1, 3.0 * kPi / 180.0, &rng);
    scan(c.truth, &hits);
    for (const Eigen::Vector2d& h : hits) c.points.push_back(ToSensorFrame(c.truth, h));
    w.cases.push_back(std::move(c));
  }
  return w;
}

namespace {

bool ReadBzip2(const std::string& path, std::string* text, std::string* error) {
  FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    *error = "cannot open " + path;
    return false;
  }
  int status = BZ_OK;
  BZFILE* bz = BZ2_bzReadOpen(&status, file, 0, 0, nullptr, 0);
  text->clear();
  char buffer[1 << 16];
  while (status == BZ_OK) {
    const int n = BZ2_bzRead(&status, bz, buffer, sizeof(buffer));
    if (status == BZ_OK || status == BZ_STREAM_END) text->append(buffer, n);
  }
  BZ2_bzReadClose(nullptr, bz);
  std::fclose(file);
  if (status != BZ_STREAM_END) {
    *error = path + " is not a complete bzip2 file (bzlib status " + std::to_string(status) + ")";
    return false;
  }
  return true;
}

}  // namespace

std::optional<BenchWorkload> LoadCartographerDump(const std::string& dir, const std::string& letter,
                                                  const std::string& name, std::string* error) {
  const std::string grid_path = dir + "/workload_" + letter + "_grid.txt.bz2";
  const std::string cases_path = dir + "/workload_" + letter + "_cases.txt.bz2";
  std::string text;
  if (!ReadBzip2(grid_path, &text, error)) return std::nullopt;
  BenchWorkload w;
  w.name = name;
  w.source = "Cartographer dump " + cases_path;
  {
    std::istringstream in(text);
    std::string comment;
    std::getline(in, comment);
    if (!(in >> w.resolution >> w.max_x >> w.max_y >> w.num_x_cells >> w.num_y_cells) ||
        !(w.resolution > 0.0) || w.num_x_cells <= 0 || w.num_y_cells <= 0 ||
        w.num_x_cells > 100000 || w.num_y_cells > 100000) {
      *error = grid_path + ": line 2 is not 'resolution max_x max_y num_x_cells num_y_cells'";
      return std::nullopt;
    }
    w.correspondence_cost.resize(static_cast<std::size_t>(w.num_x_cells) * w.num_y_cells);
    for (float& v : w.correspondence_cost) {
      if (!(in >> v) || !(v >= 0.0f && v <= 1.0f)) {
        *error = grid_path + ": missing or bad cell value";
        return std::nullopt;
      }
    }
  }
  if (!ReadBzip2(cases_path, &text, error)) return std::nullopt;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  const auto fail = [&](const std::string& what) {
    *error = cases_path + ":" + std::to_string(line_number) + ": " + what;
    return std::nullopt;
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream head(line);
    std::string word;
    int id = 0;
    int n = 0;
    if (!(head >> word >> id >> n) || word != "case" || n <= 0 || n > 100000) {
      return fail("expected 'case <id> <n_points>'");
    }
    BenchCase c;
    const auto pose_line = [&](const char* key, solvers::Pose2D* pose) {
      if (!std::getline(in, line)) return false;
      ++line_number;
      std::istringstream s(line);
      return static_cast<bool>(s >> word >> pose->x >> pose->y >> pose->theta) && word == key;
    };
    if (!pose_line("truth", &c.truth)) return fail("expected 'truth x y theta'");
    if (!pose_line("init", &c.init)) return fail("expected 'init x y theta'");
    for (int k = 0; k < n; ++k) {
      if (!std::getline(in, line)) return fail("missing points");
      ++line_number;
      std::istringstream s(line);
      Eigen::Vector2f p;
      if (!(s >> p.x() >> p.y())) return fail("expected 'px py'");
      c.points.push_back(p);
    }
    if (!std::getline(in, line)) return fail("missing result line");
    ++line_number;
    std::istringstream s(line);
    BenchReference ref;
    int successful = 0;
    int unsuccessful = 0;
    double initial_cost = 0.0;
    int termination = 0;
    if (!(s >> word >> ref.pose.x >> ref.pose.y >> ref.pose.theta >> ref.iterations >> successful >>
          unsuccessful >> initial_cost >> ref.final_cost >> termination) ||
        word != "result") {
      return fail("expected 'result x y theta iterations successful unsuccessful ...'");
    }
    c.reference = ref;
    w.cases.push_back(std::move(c));
  }
  if (w.cases.empty()) {
    *error = cases_path + ": no cases";
    return std::nullopt;
  }
  return w;
}

}  // namespace app
