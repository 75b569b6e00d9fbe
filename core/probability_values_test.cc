#include "core/probability_values.h"

#include <gtest/gtest.h>

#include <vector>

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

}  // namespace
}  // namespace core
