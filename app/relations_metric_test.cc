// The relations metric and the trajectory file: hand-computed cases, the lookup rules, the
// statistics, malformed input, and the raw odometry of the Intel and ACES logs against the
// figures of ../shared/data/README.md.

#include "app/relations_metric.h"

#include <bzlib.h>
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "app/trajectory_file.h"
#include "core/internal/shared_data_test_support.h"

namespace app {
namespace {

using namespace std::string_literals;
constexpr double kPi = std::numbers::pi;
using Composition = RelationsComposition;

std::string TmpPath(const std::string& name) {
  std::filesystem::create_directories(LIMO_TEST_TMP_DIR);
  return std::string(LIMO_TEST_TMP_DIR) + "/relations_metric_test_" + name;
}

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = TmpPath(name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

RelationsMetricResult Score(const std::vector<Relation>& relations,
                            const std::vector<TrajectoryEntry>& trajectory,
                            Composition composition = Composition::kCartographer,
                            std::optional<int64_t> max_scan_gap = std::nullopt) {
  RelationsMetricOptions options;
  options.composition = composition;
  options.max_scan_gap = max_scan_gap;
  std::string error;
  const auto result = ComputeRelationsMetric(relations, trajectory, options, &error);
  EXPECT_TRUE(result.has_value()) << error;
  return result.value_or(RelationsMetricResult{});
}

// --- The error of one relation, by hand -------------------------------------------------

TEST(RelationsMetric, PureTranslationErrorInTheFrameOfTheFirstPose) {
  // Both poses face +y, so the estimated motion of +1 m in y is 1 m forward (x) in the frame
  // of pose 1; the truth says 1 m forward and 0.2 m to the left.
  const std::vector<TrajectoryEntry> trajectory = {{1.0, 1.0, 2.0, kPi / 2},
                                                   {2.0, 1.0, 3.0, kPi / 2}};
  for (Composition c : {Composition::kCartographer, Composition::kKuemmerle}) {
    const auto r = Score({{1.0, 2.0, 1.0, 0.2, 0.0}}, trajectory, c);
    ASSERT_EQ(r.used, 1u);
    EXPECT_NEAR(r.errors[0].translation_m, 0.2, 1e-12) << ToString(c);
    EXPECT_NEAR(r.errors[0].rotation_rad, 0.0, 1e-12);
    EXPECT_NEAR(r.trans_abs_m.mean, 0.2, 1e-12);
    EXPECT_NEAR(r.trans_sq_m2.mean, 0.04, 1e-12);
    EXPECT_NEAR(r.rot_abs_deg.mean, 0.0, 1e-12);
    EXPECT_TRUE(std::isnan(r.trans_abs_m.std)) << "one value has no sample std";
  }
}

TEST(RelationsMetric, PureRotationError) {
  const std::vector<TrajectoryEntry> trajectory = {{1.0, 0.0, 0.0, 0.0}, {2.0, 0.0, 0.0, 0.3}};
  const auto r = Score({{1.0, 2.0, 0.0, 0.0, 0.1}}, trajectory);
  ASSERT_EQ(r.used, 1u);
  EXPECT_NEAR(r.errors[0].translation_m, 0.0, 1e-12);
  EXPECT_NEAR(r.errors[0].rotation_rad, 0.2, 1e-12);
  EXPECT_NEAR(r.rot_abs_deg.mean, 0.2 * 180.0 / kPi, 1e-9);
  EXPECT_NEAR(r.rot_sq_deg2.mean, std::pow(0.2 * 180.0 / kPi, 2), 1e-7);
}

TEST(RelationsMetric, CompositionOrderChangesTheTranslationOnly) {
  // Estimated motion: 1 m forward and a turn of 0.5 rad; truth: 1 m forward, no turn.
  // T^-1 * E = (0, 0, 0.5): the translations agree. E * T^-1 = (1 - cos 0.5, -sin 0.5, 0.5):
  // the truth's 1 m is undone in the turned frame, |t| = 2 sin(0.25).
  const std::vector<TrajectoryEntry> trajectory = {{1.0, 0.0, 0.0, 0.0}, {2.0, 1.0, 0.0, 0.5}};
  const std::vector<Relation> relations = {{1.0, 2.0, 1.0, 0.0, 0.0}};
  const auto carto = Score(relations, trajectory, Composition::kCartographer);
  const auto kuem = Score(relations, trajectory, Composition::kKuemmerle);
  EXPECT_NEAR(carto.errors[0].translation_m, 2.0 * std::sin(0.25), 1e-12);
  EXPECT_NEAR(kuem.errors[0].translation_m, 0.0, 1e-12);
  EXPECT_NEAR(carto.errors[0].rotation_rad, 0.5, 1e-12);
  EXPECT_NEAR(kuem.errors[0].rotation_rad, 0.5, 1e-12);
}

TEST(RelationsMetric, AngleErrorIsNormalisedAcrossPi) {
  // From 3.1 rad to -3.1 rad is a left turn of 2 pi - 6.2 rad, not -6.2 rad.
  const std::vector<TrajectoryEntry> trajectory = {{1.0, 0.0, 0.0, 3.1}, {2.0, 0.0, 0.0, -3.1}};
  const auto r = Score({{1.0, 2.0, 0.0, 0.0, 0.0}}, trajectory);
  EXPECT_NEAR(r.errors[0].rotation_rad, 2 * kPi - 6.2, 1e-12);
  // A true yaw given beyond pi means the same turn.
  const auto r2 = Score({{1.0, 2.0, 0.0, 0.0, 2 * kPi + (2 * kPi - 6.2)}}, trajectory);
  EXPECT_NEAR(r2.errors[0].rotation_rad, 0.0, 1e-12);
}

// --- Lookup -------------------------------------------------------------------------------

// Times out of order in the file (as Intel's are); x = (t - 10)^2, so linear interpolation
// is distinguishable from the exact values.
const std::vector<TrajectoryEntry> kShuffled = {
    {10.0, 0.0, 0.0, 0.0}, {12.0, 4.0, 0.0, 0.0}, {11.0, 1.0, 0.0, 0.0}, {13.0, 9.0, 0.0, 0.0}};

TEST(RelationsMetric, ExactTimesAreLookedUpNotInterpolated) {
  // 11.0 sits between 10.0 (x 0) and 12.0 (x 4): interpolation would give 2, the entry says 1.
  const auto r = Score({{10.0, 11.0, 1.0, 0.0, 0.0}}, kShuffled);
  EXPECT_EQ(r.interpolated, 0u);
  EXPECT_NEAR(r.errors[0].translation_m, 0.0, 1e-12);
}

TEST(RelationsMetric, TimesAreComparedAsMicroseconds) {
  // 0.1 + 0.2 != 0.3 in binary, yet both print as 0.300000: the same scan.
  const std::vector<TrajectoryEntry> trajectory = {
      {0.0, 0.0, 0.0, 0.0}, {0.3, 1.0, 0.0, 0.0}, {0.6, 5.0, 0.0, 0.0}};
  const auto r = Score({{0.0, 0.1 + 0.2, 1.0, 0.0, 0.0}}, trajectory);
  EXPECT_EQ(r.interpolated, 0u);
  EXPECT_NEAR(r.errors[0].translation_m, 0.0, 1e-12);
  EXPECT_EQ(TimeKeyMicroseconds(976052905.167303), 976052905167303);
}

TEST(RelationsMetric, MissingTimesInterpolateBetweenTheNearestTimesNotFileNeighbours) {
  // 11.5 lies between 11.0 (x 1) and 12.0 (x 4) by time: x 2.5. Its file neighbours would be
  // 12.0 and 11.0 in the other order, or 10.0 and 12.0 for a search by file position.
  const auto r = Score({{10.0, 11.5, 2.5, 0.0, 0.0}, {10.0, 12.0, 4.0, 0.0, 0.0}}, kShuffled);
  ASSERT_EQ(r.used, 2u);
  EXPECT_EQ(r.interpolated, 1u);
  EXPECT_NEAR(r.errors[0].translation_m, 0.0, 1e-12);
  EXPECT_NEAR(r.errors[1].translation_m, 0.0, 1e-12);
}

TEST(RelationsMetric, InterpolatedAngleTakesTheShorterArc) {
  // From 3.0 to -3.0 rad the shorter way is through pi: halfway is 3.0 + (pi - 3.0) = pi.
  const std::vector<TrajectoryEntry> trajectory = {{0.0, 0.0, 0.0, 3.0}, {2.0, 0.0, 0.0, -3.0}};
  const auto r = Score({{0.0, 1.0, 0.0, 0.0, kPi - 3.0}}, trajectory);
  EXPECT_EQ(r.interpolated, 1u);
  EXPECT_NEAR(r.errors[0].rotation_rad, 0.0, 1e-12);
}

TEST(RelationsMetric, DuplicateTimesUseTheFirstAndAreCounted) {
  const std::vector<TrajectoryEntry> trajectory = {
      {4.0, 0.0, 0.0, 0.0}, {5.0, 1.0, 0.0, 0.0}, {5.0, 100.0, 0.0, 0.0}, {6.0, 2.0, 0.0, 0.0}};
  const auto r = Score({{4.0, 5.0, 1.0, 0.0, 0.0}, {5.0, 6.0, 1.0, 0.0, 0.0}}, trajectory);
  EXPECT_EQ(r.duplicate_times, 1u);
  ASSERT_EQ(r.used, 2u);
  EXPECT_NEAR(r.errors[0].translation_m, 0.0, 1e-12);
  EXPECT_NEAR(r.errors[1].translation_m, 0.0, 1e-12);
}

TEST(RelationsMetric, RelationsOutsideTheTimeSpanAreDroppedAndCounted) {
  const auto r = Score({{9.0, 11.0, 0.0, 0.0, 0.0},    // t1 before the first scan
                        {10.0, 13.5, 0.0, 0.0, 0.0},   // t2 after the last
                        {10.0, 13.0, 9.0, 0.0, 0.0}},  // both ends at the edges: kept
                       kShuffled);
  EXPECT_EQ(r.dropped, 2u);
  ASSERT_EQ(r.used, 1u);
  EXPECT_EQ(r.errors[0].relation, 2u);
  EXPECT_EQ(r.relations_in_file, 3u);
}

TEST(RelationsMetric, MaxScanGapCountsFilePositions) {
  // In the file, 12.0 is 1 line after 10.0, 13.0 is 3 after 10.0 and 2 after 12.0. 11.6 is
  // interpolated between 11.0 (line 2) and 12.0 (line 1), nearer to 12.0, so its position is
  // line 1.
  const std::vector<Relation> relations = {{10.0, 12.0, 4.0, 0.0, 0.0},
                                           {10.0, 13.0, 9.0, 0.0, 0.0},
                                           {12.0, 13.0, 5.0, 0.0, 0.0},
                                           {13.0, 11.6, 0.0, 0.0, 0.0}};
  const auto all = Score(relations, kShuffled, Composition::kCartographer);
  EXPECT_EQ(all.used, 4u);
  EXPECT_EQ(all.beyond_max_scan_gap, 0u);
  const auto gap1 = Score(relations, kShuffled, Composition::kCartographer, 1);
  EXPECT_EQ(gap1.used, 1u);
  EXPECT_EQ(gap1.beyond_max_scan_gap, 3u);
  EXPECT_EQ(gap1.errors[0].relation, 0u);
  const auto gap2 = Score(relations, kShuffled, Composition::kCartographer, 2);
  EXPECT_EQ(gap2.used, 3u);
  EXPECT_EQ(gap2.beyond_max_scan_gap, 1u);
  EXPECT_EQ(gap2.errors[2].relation, 3u);
}

// --- Statistics ---------------------------------------------------------------------------

TEST(RelationsMetric, MeanAndSampleStandardDeviation) {
  const std::vector<double> v = {1.0, 2.0, 3.0, 4.0};
  const MeanStd s = ComputeMeanStd(v);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.std, std::sqrt(5.0 / 3.0), 1e-15);  // n - 1, not n (1.118)
  EXPECT_TRUE(std::isnan(ComputeMeanStd(std::vector<double>{}).mean));
}

TEST(RelationsMetric, StatisticsOverRelations) {
  // Errors 0.1 m and 0.3 m, and 1 and 3 degrees.
  const double d = kPi / 180.0;
  const std::vector<TrajectoryEntry> trajectory = {
      {1.0, 0.0, 0.0, 0.0}, {2.0, 1.1, 0.0, 1 * d}, {3.0, 1.4, 0.0, 4 * d}};
  const auto r = Score({{1.0, 2.0, 1.0, 0.0, 0.0}, {2.0, 3.0, 0.0, 0.0, 0.0}}, trajectory,
                       Composition::kKuemmerle);
  ASSERT_EQ(r.used, 2u);
  EXPECT_NEAR(r.trans_abs_m.mean, 0.2, 1e-12);
  EXPECT_NEAR(r.trans_abs_m.std, std::sqrt(0.02), 1e-12);
  EXPECT_NEAR(r.trans_sq_m2.mean, 0.05, 1e-12);
  EXPECT_NEAR(r.trans_sq_m2.std, std::sqrt(2 * 0.04 * 0.04), 1e-12);
  EXPECT_NEAR(r.rot_abs_deg.mean, 2.0, 1e-9);
  EXPECT_NEAR(r.rot_abs_deg.std, std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(r.rot_sq_deg2.mean, 5.0, 1e-8);
  EXPECT_NEAR(r.rot_sq_deg2.std, std::sqrt(32.0), 1e-8);
}

TEST(RelationsMetric, NoMatchedRelationIsAnErrorThatSaysWhy) {
  RelationsMetricOptions options;
  std::string error;
  EXPECT_FALSE(ComputeRelationsMetric(std::vector<Relation>{{20.0, 21.0, 0, 0, 0}}, kShuffled,
                                      options, &error));
  EXPECT_NE(error.find("1 outside"), std::string::npos) << error;
  options.max_scan_gap = 0;
  EXPECT_FALSE(ComputeRelationsMetric(std::vector<Relation>{{10.0, 11.0, 0, 0, 0}}, kShuffled,
                                      options, &error));
  EXPECT_NE(error.find("1 beyond max_scan_gap"), std::string::npos) << error;
  EXPECT_FALSE(ComputeRelationsMetric(std::vector<Relation>{{10.0, 11.0, 0, 0, 0}},
                                      std::vector<TrajectoryEntry>{}, {}, &error));
  EXPECT_NE(error.find("no entries"), std::string::npos) << error;
  options.max_scan_gap = -1;
  EXPECT_FALSE(ComputeRelationsMetric(std::vector<Relation>{{10.0, 11.0, 0, 0, 0}}, kShuffled,
                                      options, &error));
  EXPECT_FALSE(
      ComputeRelationsMetric(std::vector<Relation>{{1e300, 11.0, 0, 0, 0}}, kShuffled, {}, &error));
  EXPECT_NE(error.find("out of range"), std::string::npos) << error;
}

// --- Files --------------------------------------------------------------------------------

TEST(RelationsFile, ReadsLinesCommentsAndBlankLines) {
  const std::string path =
      WriteText("ok.relations",
                "# t1 t2 x y z roll pitch yaw\n"
                "976052905.167303 976052911.885496 -0.056990 -0.128430 0.000000 0.000000 0.000000 "
                "-1.682210\n"
                "\n"
                "  1\t2 3 4 0 0 0 5\r\n");
  std::vector<Relation> relations;
  std::string error;
  ASSERT_TRUE(ReadRelationsFile(path, &relations, &error)) << error;
  ASSERT_EQ(relations.size(), 2u);
  EXPECT_EQ(TimeKeyMicroseconds(relations[0].t1_s), 976052905167303);
  EXPECT_EQ(TimeKeyMicroseconds(relations[0].t2_s), 976052911885496);
  EXPECT_DOUBLE_EQ(relations[0].x_m, -0.05699);
  EXPECT_DOUBLE_EQ(relations[0].y_m, -0.12843);
  EXPECT_DOUBLE_EQ(relations[0].yaw_rad, -1.68221);
  EXPECT_EQ(relations[0].line, 2);
  EXPECT_DOUBLE_EQ(relations[1].yaw_rad, 5.0);
  EXPECT_EQ(relations[1].line, 4);
}

TEST(RelationsFile, MalformedLinesNameTheFileAndLine) {
  struct Case {
    std::string text;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"1 2 3 4 0 0 0 5\n1 2 3 4 0 0 0\n", ":2: expected 8 numbers, found 7"},
      {"1 2 3 4 0 0 0 5 6\n", ":1: expected 8 numbers, found 9"},
      {"# c\n1 2 3 x4 0 0 0 5\n", ":2: 'x4' is not a number"},
      {"1 2 3 4.5.6 0 0 0 5\n", ":1: '4.5.6' is not a number"},
      {"1 2 nan 4 0 0 0 5\n", ":1: 'nan' is not finite"},
      {"1 2 3 4 0.5 0 0 5\n", ":1: z is 0.5"},
      {"1 2 3 4 0 0 0.1 5\n", ":1: pitch is 0.1"},
      {"1 2 3 4 0 0 0 5\n1 2\0 3\n"s, ":2: not a text line"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string path = WriteText("bad" + std::to_string(i) + ".relations", cases[i].text);
    std::vector<Relation> relations;
    std::string error;
    EXPECT_FALSE(ReadRelationsFile(path, &relations, &error)) << cases[i].text;
    EXPECT_NE(error.find(path + cases[i].expected), std::string::npos)
        << "case " << i << ": " << error;
  }
}

TEST(RelationsFile, UnreadableFilesNameThePath) {
  std::vector<Relation> relations;
  std::string error;
  const std::string missing = TmpPath("no_such_file");
  EXPECT_FALSE(ReadRelationsFile(missing, &relations, &error));
  EXPECT_NE(error.find(missing + ": cannot open"), std::string::npos) << error;
  const std::string dir = TmpPath("a_directory");
  std::filesystem::create_directories(dir);
  EXPECT_FALSE(ReadRelationsFile(dir, &relations, &error));
  EXPECT_NE(error.find(dir + ": cannot"), std::string::npos) << error;
}

TEST(TrajectoryFile, RoundTripsTheLogsMicrosecondLabels) {
  const std::vector<TrajectoryEntry> entries = {{976052905.167303, 1.25, -3.5, 3.14159265},
                                                {976052857.33753, -0.0000004, 2e3, -1e-10},
                                                {90.239599, 0.0, 0.0, 0.0}};
  const std::string path = TmpPath("roundtrip.traj");
  std::string error;
  ASSERT_TRUE(WriteTrajectoryFile(path, entries, &error)) << error;
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  std::vector<TrajectoryEntry> back;
  ASSERT_TRUE(ReadTrajectoryFile(path, &back, &error)) << error;
  ASSERT_EQ(back.size(), entries.size());
  for (std::size_t i = 0; i < entries.size(); ++i) {
    EXPECT_EQ(TimeKeyMicroseconds(back[i].time_s), TimeKeyMicroseconds(entries[i].time_s)) << i;
    EXPECT_NEAR(back[i].x_m, entries[i].x_m, 5e-7);
    EXPECT_NEAR(back[i].y_m, entries[i].y_m, 5e-7);
    EXPECT_NEAR(back[i].theta_rad, entries[i].theta_rad, 5e-10);
  }
  std::ifstream in(path);
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header[0], '#');
  EXPECT_EQ(first, "976052905.167303 1.250000 -3.500000 3.141592650");
}

TEST(TrajectoryFile, FailedWritesLeaveTheOldFile) {
  const std::string path = TmpPath("keep.traj");
  std::string error;
  ASSERT_TRUE(
      WriteTrajectoryFile(path, std::vector<TrajectoryEntry>{{1.0, 2.0, 3.0, 0.5}}, &error));
  const std::vector<TrajectoryEntry> bad = {{2.0, 0.0, 0.0, 0.0}, {3.0, std::nan(""), 0.0, 0.0}};
  EXPECT_FALSE(WriteTrajectoryFile(path, bad, &error));
  EXPECT_NE(error.find("entry 1"), std::string::npos) << error;
  std::vector<TrajectoryEntry> back;
  ASSERT_TRUE(ReadTrajectoryFile(path, &back, &error)) << error;
  ASSERT_EQ(back.size(), 1u);
  EXPECT_DOUBLE_EQ(back[0].x_m, 2.0);
  // A folder that cannot be made: its parent is a file.
  const std::string nowhere = path + "/x.traj";
  EXPECT_FALSE(WriteTrajectoryFile(nowhere, back, &error));
  EXPECT_NE(error.find("cannot create directory " + path), std::string::npos) << error;
}

TEST(TrajectoryFile, MalformedLinesNameTheFileAndLine) {
  const std::string path = WriteText("bad.traj", "# t x y theta\n1 0 0 0\n2 0 0\n");
  std::vector<TrajectoryEntry> entries;
  std::string error;
  EXPECT_FALSE(ReadTrajectoryFile(path, &entries, &error));
  EXPECT_NE(error.find(path + ":3: expected 4 numbers, found 3"), std::string::npos) << error;
  const std::string inf = WriteText("inf.traj", "1 0 0 0\n2 inf 0 0\n");
  EXPECT_FALSE(ReadTrajectoryFile(inf, &entries, &error));
  EXPECT_NE(error.find(inf + ":2: 'inf' is not finite"), std::string::npos) << error;
}

// --- The recorded logs --------------------------------------------------------------------

// The raw odometry of a CARMEN log as a trajectory: one entry per FLASER line, labelled by
// its ipc_timestamp, in file order. Read straight from the .bz2 with libbz2.
bool ReadRawOdometry(const std::string& path, std::vector<TrajectoryEntry>* out,
                     std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = path + ": cannot open";
    return false;
  }
  int bz_error = BZ_OK;
  BZFILE* bz = BZ2_bzReadOpen(&bz_error, f, 0, 0, nullptr, 0);
  std::string text;
  char buffer[1 << 16];
  while (bz_error == BZ_OK) {
    const int n = BZ2_bzRead(&bz_error, bz, buffer, sizeof(buffer));
    if (bz_error == BZ_OK || bz_error == BZ_STREAM_END) text.append(buffer, n);
  }
  const bool ok = bz_error == BZ_STREAM_END;
  BZ2_bzReadClose(&bz_error, bz);
  std::fclose(f);
  if (!ok) {
    *error = path + ": bzip2 error";
    return false;
  }
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (line.rfind("FLASER ", 0) != 0) continue;
    std::vector<std::string> words;
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      std::size_t j = i;
      while (j < line.size() && !std::isspace(static_cast<unsigned char>(line[j]))) ++j;
      if (j > i) words.push_back(line.substr(i, j - i));
      i = j;
    }
    const std::size_t n = std::strtoul(words[1].c_str(), nullptr, 10);
    if (words.size() != n + 11) {
      *error = path + ": FLASER line with " + std::to_string(words.size()) + " fields";
      return false;
    }
    out->push_back(
        {std::strtod(words[n + 8].c_str(), nullptr), std::strtod(words[n + 5].c_str(), nullptr),
         std::strtod(words[n + 6].c_str(), nullptr), std::strtod(words[n + 7].c_str(), nullptr)});
  }
  return true;
}

struct Dataset {
  std::vector<Relation> relations;
  std::vector<TrajectoryEntry> odometry;
};

// Loads ../shared/data/<name>/ once per process; skips when it is absent, fails when it is
// there but unreadable.
const Dataset* LoadDataset(const std::string& name) {
  static std::map<std::string, Dataset> cache;
  const auto it = cache.find(name);
  if (it != cache.end()) return &it->second;
  const std::string dir = std::string(LIMO_SHARED_DATA_DIR) + "/" + name + "/";
  const std::string log = dir + name + ".clf.bz2";
  const std::string relations = dir + name + ".relations";
  if (!std::filesystem::exists(log) || !std::filesystem::exists(relations)) return nullptr;
  Dataset d;
  std::string error;
  if (!ReadRelationsFile(relations, &d.relations, &error) ||
      !ReadRawOdometry(log, &d.odometry, &error)) {
    ADD_FAILURE() << error;
    return nullptr;
  }
  return &cache.emplace(name, std::move(d)).first->second;
}

#define LOAD_OR_SKIP(var, name)                                                                  \
  const Dataset* var = LoadDataset(name);                                                        \
  if (var == nullptr) {                                                                          \
    if (HasFailure()) return;                                                                    \
    /* The recorded logs are not part of the repository (../shared/data). */                     \
    LIMO_SKIP_WITHOUT_SHARED_DATA(name                                                           \
                                  << " log or relations not found under " LIMO_SHARED_DATA_DIR); \
  }

// README: raw odometry on Intel scores 7.370 +- 14.349 m, 39.17 deg.
TEST(RelationsMetricData, IntelRawOdometry) {
  LOAD_OR_SKIP(intel, "intel");
  ASSERT_EQ(intel->odometry.size(), 13631u);
  ASSERT_EQ(intel->relations.size(), 2984u);
  for (Composition c : {Composition::kCartographer, Composition::kKuemmerle}) {
    SCOPED_TRACE(std::string(ToString(c)));
    const auto r = Score(intel->relations, intel->odometry, c);
    EXPECT_EQ(r.used, 2984u);
    EXPECT_EQ(r.interpolated, 0u) << "every relation time is a FLASER label";
    EXPECT_EQ(r.dropped, 0u);
    EXPECT_NEAR(r.trans_abs_m.mean, 7.370, 0.005);
    EXPECT_NEAR(r.rot_abs_deg.mean, 39.17, 0.005);
    printf("intel raw odometry, %s: %.5f +- %.5f m, %.4f +- %.4f deg\n",
           std::string(ToString(c)).c_str(), r.trans_abs_m.mean, r.trans_abs_m.std,
           r.rot_abs_deg.mean, r.rot_abs_deg.std);
  }
  // The README's figures follow the paper's order, T^-1 * E (7.3702); Cartographer's
  // E * T^-1 gives 7.3730. Its std, 14.349, is the population one (n): 14.3491 here, the
  // sample std (n - 1) is 14.3515.
  const auto k = Score(intel->relations, intel->odometry, Composition::kKuemmerle);
  EXPECT_NEAR(k.trans_abs_m.mean, 7.370, 0.0005);
  const double n = static_cast<double>(k.used);
  EXPECT_NEAR(k.trans_abs_m.std * std::sqrt((n - 1) / n), 14.349, 0.0005);
}

// About 0.0235 m over the relations at most 50 scans apart (in the paper's order).
TEST(RelationsMetricData, IntelRawOdometryWithin50Scans) {
  LOAD_OR_SKIP(intel, "intel");
  const auto k = Score(intel->relations, intel->odometry, Composition::kKuemmerle, 50);
  EXPECT_EQ(k.used, 1770u);
  EXPECT_NEAR(k.trans_abs_m.mean, 0.0235, 0.0002);
  // Cartographer's order adds the truth's translation turned by the angle error: 0.0253 m,
  // 8 % more at these short ranges (the angle is the same, 1.504 deg).
  const auto c = Score(intel->relations, intel->odometry, Composition::kCartographer, 50);
  EXPECT_EQ(c.used, 1770u);
  EXPECT_NEAR(c.trans_abs_m.mean, 0.02525, 0.0002);
  EXPECT_NEAR(c.rot_abs_deg.mean, k.rot_abs_deg.mean, 1e-12);
  printf(
      "intel raw odometry, <= 50 scans: kuemmerle %.5f +- %.5f m, cartographer %.5f +- %.5f "
      "m, %.4f deg\n",
      k.trans_abs_m.mean, k.trans_abs_m.std, c.trans_abs_m.mean, c.trans_abs_m.std,
      k.rot_abs_deg.mean);
}

// README: raw odometry on ACES scores 0.549 +- 2.674 m, 2.33 deg.
TEST(RelationsMetricData, AcesRawOdometry) {
  LOAD_OR_SKIP(aces, "aces");
  ASSERT_EQ(aces->relations.size(), 1279u);
  const auto k = Score(aces->relations, aces->odometry, Composition::kKuemmerle);
  EXPECT_EQ(k.used, 1279u);
  EXPECT_EQ(k.interpolated, 0u);
  EXPECT_NEAR(k.trans_abs_m.mean, 0.549, 0.0005);
  const double n = static_cast<double>(k.used);
  EXPECT_NEAR(k.trans_abs_m.std * std::sqrt((n - 1) / n), 2.674, 0.0005);
  EXPECT_NEAR(k.rot_abs_deg.mean, 2.33, 0.005);
  const auto c = Score(aces->relations, aces->odometry, Composition::kCartographer);
  EXPECT_NEAR(c.trans_abs_m.mean, 0.5636, 0.0005);
  printf(
      "aces raw odometry: kuemmerle %.5f +- %.5f m, cartographer %.5f +- %.5f m, %.4f +- "
      "%.4f deg\n",
      k.trans_abs_m.mean, k.trans_abs_m.std, c.trans_abs_m.mean, c.trans_abs_m.std,
      k.rot_abs_deg.mean, k.rot_abs_deg.std);
}

// Through the file that replay writes: every one of Intel's 13631 labels survives the round
// trip (no relation needs interpolation) and the score is unchanged.
TEST(RelationsMetricData, IntelOdometryThroughATrajectoryFile) {
  LOAD_OR_SKIP(intel, "intel");
  const std::string path = TmpPath("intel_odometry.traj");
  std::string error;
  ASSERT_TRUE(WriteTrajectoryFile(path, intel->odometry, &error)) << error;
  std::vector<TrajectoryEntry> back;
  ASSERT_TRUE(ReadTrajectoryFile(path, &back, &error)) << error;
  ASSERT_EQ(back.size(), intel->odometry.size());
  const auto direct = Score(intel->relations, intel->odometry);
  const auto via_file = Score(intel->relations, back);
  EXPECT_EQ(via_file.interpolated, 0u);
  EXPECT_EQ(via_file.used, direct.used);
  EXPECT_NEAR(via_file.trans_abs_m.mean, direct.trans_abs_m.mean, 1e-6);
  EXPECT_NEAR(via_file.rot_abs_deg.mean, direct.rot_abs_deg.mean, 1e-6);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace app
