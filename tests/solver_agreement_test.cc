// The static LM against Ceres on 1000 random scan-matching problems: grids made by inserting
// random scans of random furnished rooms with core's inserter, clouds of 5 to 700 points,
// initial offsets up to 0.3 m and 10 degrees. Counts the cases whose final poses agree
// within 1e-6 m and 1e-6 rad; in every other case the static LM's final cost must not exceed
// Ceres' by more than 1e-9 relative. Every other problem reads the grid's unknown cells as its
// freest free space (GridView2D::unknown_cost = ProbabilityGrid2D::UnknownCostFromFreeSpace(),
// as local SLAM does in a young submap; these grids of 3 to 20 scans have no cell at the
// bound), the others as Cartographer's 0.9. Iteration counts are printed side by side (a histogram
// on stdout and, per disagreeing case, one line) and recorded as test properties.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "core/probability_grid_2d.h"
#include "core/range_data_2d.h"
#include "core/range_data_inserter_2d.h"
#include "solvers/ceres/ceres_scan_matcher_2d.h"
#include "solvers/static_lm/static_lm_scan_matcher_2d.h"

namespace {

// Under the Debug + ASan/UBSan preset (LIMO_SANITIZE, which defines LIMO_SANITIZED_BUILD for
// this test) the autodiff functors run unoptimised and instrumented, about 250 ms per
// problem on the 2-core build machine, so the sanitizer build checks 40 problems instead of
// 1000.
#ifdef LIMO_SANITIZED_BUILD
constexpr int kNumProblems = 40;
#else
constexpr int kNumProblems = 1000;
#endif
constexpr int kProblemsPerRoom = kNumProblems >= 500 ? 50 : 10;
constexpr double kPi = std::numbers::pi;

struct Segment {
  Eigen::Vector2d a, b;
};

class Room {
 public:
  explicit Room(std::mt19937* rng) {
    std::uniform_real_distribution<double> width(4.0, 12.0), height(3.0, 10.0);
    half_ = Eigen::Vector2d(0.5 * width(*rng), 0.5 * height(*rng));
    AddBox(-half_, half_, false);
    std::uniform_int_distribution<int> num_boxes(0, 6);
    std::uniform_real_distribution<double> size(0.2, 1.5), unit(-1.0, 1.0);
    for (int k = num_boxes(*rng); k > 0; --k) {
      const Eigen::Vector2d centre(unit(*rng) * (half_.x() - 0.8), unit(*rng) * (half_.y() - 0.8));
      const Eigen::Vector2d extent(0.5 * size(*rng), 0.5 * size(*rng));
      AddBox(centre - extent, centre + extent, true);
    }
  }

  const Eigen::Vector2d& half() const { return half_; }

  // A pose in free space at least 0.3 m from every box.
  Eigen::Vector2d FreePosition(std::mt19937* rng) const {
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    for (;;) {
      const Eigen::Vector2d p(unit(*rng) * (half_.x() - 0.4), unit(*rng) * (half_.y() - 0.4));
      bool free = true;
      for (const Eigen::AlignedBox2d& box : boxes_) {
        if (box.exteriorDistance(p) < 0.3) free = false;
      }
      if (free) return p;
    }
  }

  double Cast(const Eigen::Vector2d& origin, const Eigen::Vector2d& direction) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Segment& s : segments_) {
      const Eigen::Vector2d e = s.b - s.a;
      const double denom = direction.x() * e.y() - direction.y() * e.x();
      if (std::abs(denom) < 1e-12) continue;
      const Eigen::Vector2d w = s.a - origin;
      const double t = (w.x() * e.y() - w.y() * e.x()) / denom;
      const double u = (w.x() * direction.y() - w.y() * direction.x()) / denom;
      if (t > 1e-9 && u >= 0.0 && u <= 1.0) best = std::min(best, t);
    }
    return best;
  }

 private:
  void AddBox(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi, bool obstacle) {
    segments_.push_back({{lo.x(), lo.y()}, {hi.x(), lo.y()}});
    segments_.push_back({{hi.x(), lo.y()}, {hi.x(), hi.y()}});
    segments_.push_back({{hi.x(), hi.y()}, {lo.x(), hi.y()}});
    segments_.push_back({{lo.x(), hi.y()}, {lo.x(), lo.y()}});
    if (obstacle) boxes_.emplace_back(lo, hi);
  }

  Eigen::Vector2d half_;
  std::vector<Segment> segments_;
  std::vector<Eigen::AlignedBox2d> boxes_;
};

// World points of `beams` rays from `pose`, at random angles (sorted) with 1 cm range noise.
std::vector<Eigen::Vector2d> Scan(const Room& room, const Eigen::Vector2d& origin, int beams,
                                  std::mt19937* rng) {
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<Eigen::Vector2d> hits;
  while (static_cast<int>(hits.size()) < beams) {
    const double a = angle(*rng);
    const Eigen::Vector2d d(std::cos(a), std::sin(a));
    const double range = room.Cast(origin, d);
    if (std::isfinite(range)) hits.push_back(origin + (range + noise(*rng)) * d);
  }
  return hits;
}

TEST(SolverAgreementTest, StaticLmMatchesCeresOnRandomProblems) {
  std::mt19937 rng(7);
  const solvers::CeresScanMatcher2D ceres(solvers::CeresScanMatcher2D::Options{});
  auto static_lm = std::make_unique<solvers::static_lm::StaticLmScanMatcher2D>();
  core::RangeDataInserter2D inserter(core::RangeDataInserter2DOptions{});
  auto range_data = std::make_unique<core::RangeData2D>();
  std::uniform_int_distribution<int> num_points(5, 700);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);

  int agree = 0;
  int checked = 0;
  std::map<std::pair<int, int>, int> iteration_pairs;  // (ceres, static_lm) -> count
  for (int room_index = 0; checked < kNumProblems; ++room_index) {
    const Room room(&rng);
    core::ProbabilityGrid2DOptions grid_options;
    grid_options.resolution = 0.05;
    grid_options.num_x_cells = 2 * static_cast<int>(std::ceil(room.half().y() / 0.05)) + 40;
    grid_options.num_y_cells = 2 * static_cast<int>(std::ceil(room.half().x() / 0.05)) + 40;
    core::ProbabilityGrid2D grid(core::CenteredMapLimits(Eigen::Vector2f::Zero(), grid_options));
    std::uniform_int_distribution<int> num_scans(3, 20);
    for (int s = num_scans(rng); s > 0; --s) {
      const Eigen::Vector2d origin = room.FreePosition(&rng);
      range_data->origin = origin.cast<float>();
      range_data->returns.clear();
      range_data->misses.clear();
      for (const Eigen::Vector2d& h : Scan(room, origin, 360, &rng)) {
        range_data->returns.push_back(h.cast<float>());
      }
      (void)inserter.Insert(*range_data, &grid);
    }
    for (int k = 0; k < kProblemsPerRoom && checked < kNumProblems; ++k, ++checked) {
      const Eigen::Vector2d origin = room.FreePosition(&rng);
      const double theta = kPi * unit(rng);
      const Eigen::Rotation2Dd to_sensor(-theta);
      std::vector<Eigen::Vector2f> points;
      for (const Eigen::Vector2d& h : Scan(room, origin, num_points(rng), &rng)) {
        points.push_back((to_sensor * (h - origin)).cast<float>());
      }
      double dx, dy;
      do {
        dx = unit(rng);
        dy = unit(rng);
      } while (dx * dx + dy * dy > 1.0);
      solvers::ScanMatchProblem problem;
      problem.points = points;
      problem.grid = grid.view();
      if (checked % 2 == 1) {
        problem.grid.unknown_cost = grid.UnknownCostFromFreeSpace();
        ASSERT_LT(problem.grid.unknown_cost, solvers::kMaxCorrespondenceCost);
      }
      problem.initial_pose = {origin.x() + 0.3 * dx, origin.y() + 0.3 * dy,
                              theta + 10.0 * kPi / 180.0 * unit(rng)};
      problem.target_translation = Eigen::Vector2d(problem.initial_pose.x, problem.initial_pose.y);

      solvers::Pose2D ceres_pose;
      solvers::CeresScanMatcher2D::Summary ceres_summary;
      ASSERT_EQ(ceres.Solve(problem, &ceres_pose, &ceres_summary),
                solvers::CeresScanMatcher2D::Status::kOk);
      const solvers::static_lm::StaticLmScanMatchResult lm = static_lm->Solve(problem);
      ASSERT_TRUE(lm.summary.IsSolutionUsable()) << "problem " << checked;
      ++iteration_pairs[{ceres_summary.iterations, lm.summary.iterations}];
      const bool same = std::abs(lm.pose.x - ceres_pose.x) <= 1e-6 &&
                        std::abs(lm.pose.y - ceres_pose.y) <= 1e-6 &&
                        std::abs(lm.pose.theta - ceres_pose.theta) <= 1e-6;
      if (same) {
        ++agree;
        continue;
      }
      std::printf(
          "problem %d (room %d, %zu points): poses differ: ceres (%.9f, %.9f, %.9f) cost %.12g "
          "in %d iterations, static_lm (%.9f, %.9f, %.9f) cost %.12g in %d iterations\n",
          checked, room_index, points.size(), ceres_pose.x, ceres_pose.y, ceres_pose.theta,
          ceres_summary.final_cost, ceres_summary.iterations, lm.pose.x, lm.pose.y, lm.pose.theta,
          lm.summary.final_cost, lm.summary.iterations);
      EXPECT_LE(lm.summary.final_cost, ceres_summary.final_cost * (1.0 + 1e-9))
          << "problem " << checked;
    }
  }
  std::printf("%d of %d problems agree within 1e-6 m and 1e-6 rad\n", agree, checked);
  std::printf("iterations (ceres, static_lm): count\n");
  int same_iterations = 0;
  for (const auto& [pair, count] : iteration_pairs) {
    std::printf("  (%2d, %2d): %d\n", pair.first, pair.second, count);
    if (pair.first == pair.second) same_iterations += count;
  }
  RecordProperty("problems", checked);
  RecordProperty("poses_agree_1e6", agree);
  RecordProperty("same_iteration_count", same_iterations);
  // The two solvers run the same LM loop; a disagreement beyond last-bit divergence in a
  // few ill-conditioned cases means the static LM has drifted from Ceres.
  EXPECT_GE(agree, checked * 95 / 100);
}

}  // namespace
