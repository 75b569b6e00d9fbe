#include "tests/support/cartographer_workload.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/internal/shared_data_test_support.h"

namespace tests {
namespace {

// The dumped workloads live in ../shared/data beside the checkout, not in the repository;
// the loader tests skip, saying so, where they are absent.
bool HaveData() {
  return std::filesystem::exists(std::string(LIMO_SHARED_DATA_DIR) +
                                 "/cartographer-scan-matcher/workload_a_grid.txt.bz2");
}

TEST(CartographerWorkloadTest, LoadsWorkloadA) {
  if (!HaveData())
    LIMO_SKIP_WITHOUT_SHARED_DATA("no " LIMO_SHARED_DATA_DIR "/cartographer-scan-matcher");
  std::string error;
  const auto workload = LoadCartographerWorkload(LIMO_SHARED_DATA_DIR, "a", &error);
  ASSERT_TRUE(workload.has_value()) << error;
  EXPECT_EQ(workload->grid.num_x_cells, 201);
  EXPECT_EQ(workload->grid.num_y_cells, 201);
  EXPECT_DOUBLE_EQ(workload->grid.resolution, 0.05);
  EXPECT_EQ(workload->grid.correspondence_cost.size(), 201u * 201u);
  ASSERT_EQ(workload->cases.size(), 20u);
  const CartographerCase& first = workload->cases.front();
  EXPECT_EQ(first.id, 0);
  ASSERT_EQ(first.points.size(), 5u);
  // The first line of case 0 in the file, read as float32 exactly.
  EXPECT_EQ(first.points[0].x(), 4.76425457f);
  EXPECT_EQ(first.points[0].y(), -1.08510244f);
  EXPECT_EQ(first.init.x, 0.42331869057616206);
  for (const auto& c : workload->cases) {
    EXPECT_GE(c.result.iterations, 1);
    EXPECT_LE(c.result.final_cost, c.result.initial_cost);
  }
  const solvers::ScanMatchProblem problem = workload->Problem(0);
  EXPECT_EQ(problem.points.size(), 5u);
  EXPECT_EQ(problem.target_translation.x(), first.init.x);
  EXPECT_EQ(problem.grid.correspondence_cost, workload->grid.correspondence_cost.data());
}

TEST(CartographerWorkloadTest, MissingFolderNamesTheFile) {
  std::string error;
  const auto workload = LoadCartographerWorkload("/nonexistent-limo-dir", "a", &error);
  EXPECT_FALSE(workload.has_value());
  EXPECT_NE(error.find("/nonexistent-limo-dir/cartographer-scan-matcher/workload_a_grid.txt.bz2"),
            std::string::npos)
      << error;
}

TEST(CartographerWorkloadTest, RejectsAFileThatIsNotBzip2) {
  const std::string path = std::string(LIMO_TEST_TMP_DIR) + "/not_bzip2.txt.bz2";
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  std::ofstream(path) << "plain text\n";
  std::string text;
  std::string error;
  EXPECT_FALSE(ReadBzip2File(path, &text, &error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
}

}  // namespace
}  // namespace tests
