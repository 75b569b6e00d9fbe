#include "core/probability_values.h"

#include <bzlib.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "core/internal/shared_data_test_support.h"

namespace core {
namespace {

std::vector<uint16_t> Table(float probability) {
  std::vector<uint16_t> table(kUpdateTableSize);
  ComputeLookupTableToApplyCorrespondenceCostOdds(
      Odds(probability), std::span<uint16_t, kUpdateTableSize>(table.data(), kUpdateTableSize));
  return table;
}

TEST(ProbabilityValuesTest, Bounds) {
  EXPECT_EQ(kMinProbability, 0.1f);
  EXPECT_EQ(kMaxProbability, 0.9f);
  EXPECT_FLOAT_EQ(kMinCorrespondenceCost, 0.100000024f);
  EXPECT_GT(kMinCorrespondenceCost, 0.1f);  // 1 - 0.9f is a few ulps above 0.1f
  EXPECT_EQ(kMaxCorrespondenceCost, 0.899999976f);
}

// Unknown cells are told from known ones by their decoded cost alone (solvers::GridView2D):
// only value 0 decodes to kMaxCorrespondenceCost; the freest known value decodes below it.
TEST(ProbabilityValuesTest, OnlyUnknownDecodesToTheMaximumCost) {
  EXPECT_EQ(ValueToCorrespondenceCost(kUnknownCorrespondenceValue), kMaxCorrespondenceCost);
  for (int value = 1; value < kUpdateTableSize; ++value) {
    ASSERT_LT(ValueToCorrespondenceCost(static_cast<uint16_t>(value)), kMaxCorrespondenceCost)
        << value;
  }
  EXPECT_EQ(CorrespondenceCostToValue(kMaxCorrespondenceCost), 32767);
}

TEST(ProbabilityValuesTest, Encoding) {
  EXPECT_EQ(CorrespondenceCostToValue(0.1f), 1);
  EXPECT_EQ(CorrespondenceCostToValue(0.9f), 32767);
  EXPECT_EQ(CorrespondenceCostToValue(0.5f), 16384);
  EXPECT_EQ(CorrespondenceCostToValue(0.0f), 1);  // clamped
  EXPECT_EQ(CorrespondenceCostToValue(1.0f), 32767);
  EXPECT_EQ(ValueToCorrespondenceCost(1), kMinCorrespondenceCost);
  // Cartographer's float formula lands one ulp-scale step below the bound at 32767.
  EXPECT_NEAR(ValueToCorrespondenceCost(32767), kMaxCorrespondenceCost, 1e-7f);
  EXPECT_EQ(ValueToCorrespondenceCost(32767), 0.899999917f);
  EXPECT_EQ(ValueToCorrespondenceCost(0), kMaxCorrespondenceCost);  // unknown
  EXPECT_EQ(ValueToProbability(0), kMinProbability);                // unknown
  const float k = ValueToCorrespondenceCost(2) - ValueToCorrespondenceCost(1);
  EXPECT_NEAR(k, 2.44155508e-5f, 1e-10f);
  // The marker does not change the value read.
  for (int v = 0; v < 32768; v += 97) {
    EXPECT_EQ(ValueToCorrespondenceCost(static_cast<uint16_t>(v + kUpdateMarker)),
              ValueToCorrespondenceCost(static_cast<uint16_t>(v)));
    EXPECT_EQ(ValueToProbability(static_cast<uint16_t>(v + kUpdateMarker)),
              ValueToProbability(static_cast<uint16_t>(v)));
  }
}

TEST(ProbabilityValuesTest, CropRoundTripIsLossless) {
  // value -> probability -> value, as ComputeCroppedGrid re-encodes every known cell.
  for (int v = 1; v <= 32767; ++v) {
    const float p = CorrespondenceCostToProbability(ValueToCorrespondenceCost(v));
    ASSERT_EQ(CorrespondenceCostToValue(ProbabilityToCorrespondenceCost(p)), v) << v;
  }
}

TEST(ProbabilityValuesTest, ConversionBetweenEncodingsKeepsUnknownAndMarker) {
  EXPECT_EQ(ProbabilityValueToCorrespondenceCostValue(0), 0);
  EXPECT_EQ(CorrespondenceCostValueToProbabilityValue(0), 0);
  EXPECT_EQ(ProbabilityValueToCorrespondenceCostValue(1), 32767);  // p = 0.1 -> c = 0.9
  EXPECT_EQ(ProbabilityValueToCorrespondenceCostValue(32767), 1);
  EXPECT_EQ(ProbabilityValueToCorrespondenceCostValue(1 + kUpdateMarker), 32767 + kUpdateMarker);
  for (int v = 1; v <= 32767; v += 13) {
    const uint16_t c = ProbabilityValueToCorrespondenceCostValue(static_cast<uint16_t>(v));
    EXPECT_NEAR(ValueToCorrespondenceCost(c), 1.f - ValueToProbability(v), 3e-5f);
  }
}

TEST(ProbabilityValuesTest, FirstUpdateOfUnknownCell) {
  const std::vector<uint16_t> hit = Table(0.55f);
  const std::vector<uint16_t> miss = Table(0.49f);
  EXPECT_EQ(hit[0], 14336 + kUpdateMarker);
  EXPECT_EQ(miss[0], 16794 + kUpdateMarker);
  EXPECT_FLOAT_EQ(ValueToCorrespondenceCost(14336), 0.449996948f);
  EXPECT_NEAR(CorrespondenceCostToProbability(ValueToCorrespondenceCost(14336)), 0.550003052f,
              1e-7f);
  EXPECT_FLOAT_EQ(ValueToCorrespondenceCost(16794), 0.510010362f);
  EXPECT_NEAR(CorrespondenceCostToProbability(ValueToCorrespondenceCost(16794)), 0.489989638f,
              1e-7f);
  EXPECT_EQ(Table(0.7f)[0], 8193 + kUpdateMarker);
  EXPECT_EQ(Table(0.4f)[0], 20480 + kUpdateMarker);
  EXPECT_NEAR(CorrespondenceCostToProbability(ValueToCorrespondenceCost(8193)), 0.699988f, 1e-6f);
  EXPECT_NEAR(CorrespondenceCostToProbability(ValueToCorrespondenceCost(20480)), 0.399994f, 1e-6f);
}

TEST(ProbabilityValuesTest, EveryEntryCarriesTheMarker) {
  const std::vector<uint16_t> hit = Table(0.55f);
  for (int v = 0; v < kUpdateTableSize; ++v) {
    ASSERT_GE(hit[v], kUpdateMarker);
    ASSERT_GE(hit[v] - kUpdateMarker, 1);
  }
}

TEST(ProbabilityValuesTest, HitThenMissAndSaturation) {
  const std::vector<uint16_t> hit = Table(0.55f);
  const std::vector<uint16_t> miss = Table(0.49f);
  const uint16_t after_hit = hit[0] - kUpdateMarker;
  const uint16_t after_miss = miss[after_hit] - kUpdateMarker;
  EXPECT_NEAR(CorrespondenceCostToProbability(ValueToCorrespondenceCost(after_miss)), 0.540090f,
              1e-6f);

  uint16_t value = 0;
  int hits = 0;
  while (value != 1 && hits < 100) {
    value = hit[value] - kUpdateMarker;
    ++hits;
  }
  EXPECT_EQ(hits, 11);  // p = 0.9 after 11 hits
  value = 0;
  int misses = 0;
  while (value != 32767 && misses < 1000) {
    value = miss[value] - kUpdateMarker;
    ++misses;
  }
  EXPECT_EQ(misses, 55);  // p = 0.1 after 55 misses
}

// The whole text of a .bz2 file, or nullopt when it cannot be read.
std::optional<std::string> ReadBz2(const std::string& path) {
  FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return std::nullopt;
  int error = BZ_OK;
  BZFILE* bz = BZ2_bzReadOpen(&error, file, 0, 0, nullptr, 0);
  std::string text;
  char buffer[1 << 16];
  while (error == BZ_OK) {
    const int n = BZ2_bzRead(&error, bz, buffer, sizeof(buffer));
    if (n > 0) text.append(buffer, static_cast<std::size_t>(n));
  }
  const bool ok = error == BZ_STREAM_END;
  BZ2_bzReadClose(&error, bz);
  std::fclose(file);
  if (!ok) return std::nullopt;
  return text;
}

// Cartographer's own submap (workload B of /work/shared/data/cartographer-scan-matcher: 20
// scans inserted with the default 0.55 / 0.49 inserter) holds exactly the floats our tables
// give: every cell value is one of our 32 768 costs, the k-th miss and the k-th hit on an
// unknown cell reproduce values found there bit for bit (k <= 20 misses, one per scan; a
// 21st miss is nowhere), and the most frequent known value is 20 misses (the free space).
TEST(ProbabilityValuesTest, MatchesCartographerSubmapBitForBit) {
  const std::string path =
      std::string(LIMO_SHARED_DATA_DIR) + "/cartographer-scan-matcher/workload_b_grid.txt.bz2";
  // The dumped workloads live in ../shared/data beside the checkout, not in the repository;
  // without them there is nothing to compare against, so the test says so and skips
  // (or fails, where LIMO_REQUIRE_SHARED_DATA is set, as in CI).
  if (!std::filesystem::exists(path))
    LIMO_SKIP_WITHOUT_SHARED_DATA("Cartographer workload grid not found at " << path);
  const std::optional<std::string> text = ReadBz2(path);
  ASSERT_TRUE(text.has_value()) << "cannot decompress " << path;  // present but unreadable
  std::istringstream in(*text);
  std::string comment;
  std::getline(in, comment);
  double resolution = 0, max_x = 0, max_y = 0;
  int num_x = 0, num_y = 0;
  in >> resolution >> max_x >> max_y >> num_x >> num_y;
  ASSERT_EQ(num_x, 200);
  ASSERT_EQ(num_y, 200);
  std::map<float, int> counts;
  for (int k = 0; k < num_x * num_y; ++k) {
    float value = 0.f;
    ASSERT_TRUE(in >> value) << k;
    ++counts[value];
  }
  std::unordered_set<float> ours;
  for (int v = 0; v <= 32767; ++v) ours.insert(ValueToCorrespondenceCost(v));
  for (const auto& [value, count] : counts) {
    EXPECT_TRUE(ours.count(value)) << value << " (" << count << " cells) is not one of ours";
  }
  const std::vector<uint16_t> hit = Table(0.55f);
  const std::vector<uint16_t> miss = Table(0.49f);
  uint16_t value = 0;
  for (int k = 1; k <= 21; ++k) {
    value = miss[value] - kUpdateMarker;
    EXPECT_EQ(counts.count(ValueToCorrespondenceCost(value)), k <= 20 ? 1u : 0u) << k;
  }
  value = 0;
  for (int k = 1; k <= 11; ++k) {
    value = hit[value] - kUpdateMarker;
    EXPECT_EQ(counts.count(ValueToCorrespondenceCost(value)), 1u) << k;
  }
  EXPECT_EQ(ValueToCorrespondenceCost(value), kMinCorrespondenceCost);  // saturated
  counts.erase(kMaxCorrespondenceCost);                                 // unknown
  const auto most_frequent =
      std::max_element(counts.begin(), counts.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; });
  value = 0;
  for (int k = 1; k <= 20; ++k) value = miss[value] - kUpdateMarker;
  EXPECT_EQ(most_frequent->first, ValueToCorrespondenceCost(value));
}

}  // namespace
}  // namespace core
