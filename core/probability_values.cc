#include "core/probability_values.h"

#include <array>

namespace core {
namespace {

// Value v in [1, 32767] to v * k + (lower - k) with k = (upper - lower) / 32766, as
// Cartographer's SlowValueToBoundedFloat; the marker bit is masked off first.
std::array<float, kValueTableSize> MakeValueTable(float unknown_result, float lower, float upper) {
  std::array<float, kValueTableSize> table{};
  const float scale = (upper - lower) / 32766.f;
  for (int i = 0; i < kValueTableSize; ++i) {
    const uint16_t value = static_cast<uint16_t>(i) & static_cast<uint16_t>(~kUpdateMarker);
    table[i] = value == 0 ? unknown_result : value * scale + (lower - scale);
  }
  return table;
}

}  // namespace

std::span<const float, kValueTableSize> ValueToProbabilityTable() {
  static const std::array<float, kValueTableSize> kTable =
      MakeValueTable(kMinProbability, kMinProbability, kMaxProbability);
  return kTable;
}

std::span<const float, kValueTableSize> ValueToCorrespondenceCostTable() {
  static const std::array<float, kValueTableSize> kTable =
      MakeValueTable(kMaxCorrespondenceCost, kMinCorrespondenceCost, kMaxCorrespondenceCost);
  return kTable;
}

uint16_t ProbabilityValueToCorrespondenceCostValue(uint16_t probability_value) {
  if (probability_value == kUnknownProbabilityValue) return kUnknownCorrespondenceValue;
  const bool marked = probability_value >= kUpdateMarker;
  const uint16_t plain = static_cast<uint16_t>(probability_value & ~kUpdateMarker);
  if (plain == 0) return probability_value;
  uint16_t result =
      CorrespondenceCostToValue(ProbabilityToCorrespondenceCost(ValueToProbability(plain)));
  if (marked) result = static_cast<uint16_t>(result + kUpdateMarker);
  return result;
}

uint16_t CorrespondenceCostValueToProbabilityValue(uint16_t correspondence_cost_value) {
  if (correspondence_cost_value == kUnknownCorrespondenceValue) return kUnknownProbabilityValue;
  const bool marked = correspondence_cost_value >= kUpdateMarker;
  const uint16_t plain = static_cast<uint16_t>(correspondence_cost_value & ~kUpdateMarker);
  if (plain == 0) return correspondence_cost_value;
  uint16_t result =
      ProbabilityToValue(CorrespondenceCostToProbability(ValueToCorrespondenceCost(plain)));
  if (marked) result = static_cast<uint16_t>(result + kUpdateMarker);
  return result;
}

void ComputeLookupTableToApplyCorrespondenceCostOdds(float odds,
                                                     std::span<uint16_t, kUpdateTableSize> table) {
  table[0] = static_cast<uint16_t>(
      CorrespondenceCostToValue(ProbabilityToCorrespondenceCost(ProbabilityFromOdds(odds))) +
      kUpdateMarker);
  for (int cell = 1; cell < kUpdateTableSize; ++cell) {
    const float probability = CorrespondenceCostToProbability(ValueToCorrespondenceCost(cell));
    table[cell] = static_cast<uint16_t>(CorrespondenceCostToValue(ProbabilityToCorrespondenceCost(
                                            ProbabilityFromOdds(odds * Odds(probability)))) +
                                        kUpdateMarker);
  }
}

}  // namespace core
