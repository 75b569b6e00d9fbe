#ifndef LIMO_CORE_PROBABILITY_VALUES_H_
#define LIMO_CORE_PROBABILITY_VALUES_H_

// Cartographer's probability values (reference cartographer_2d.md sections 2.1 to 2.3):
// the bounds, the odds conversions, the uint16 cell encoding (0 = unknown, 1..32767 a
// linear map of a bounded float, bit 15 the update marker) and the hit/miss update tables.
//
// All arithmetic is in float, as in Cartographer (mapping/probability_values.{h,cc}), so
// that every stored value matches bit for bit.
//
// The value-to-float tables are static (65 536 floats each, built once on first use, thread
// safe). Allocates: never (the update table is written into a caller's buffer).

#include <cmath>
#include <cstdint>
#include <span>

namespace core {

inline constexpr float kMinProbability = 0.1f;
inline constexpr float kMaxProbability = 1.f - kMinProbability;
inline constexpr float kMinCorrespondenceCost = 1.f - kMaxProbability;  // 0.100000024f
inline constexpr float kMaxCorrespondenceCost = 1.f - kMinProbability;  // 0.899999976f

inline constexpr uint16_t kUnknownProbabilityValue = 0;
inline constexpr uint16_t kUnknownCorrespondenceValue = kUnknownProbabilityValue;
inline constexpr uint16_t kUpdateMarker = 1u << 15;
// Entries of an update table (indexed by a cell value without the marker).
inline constexpr int kUpdateTableSize = kUpdateMarker;
// Entries of a value-to-float table (every uint16, with or without the marker).
inline constexpr int kValueTableSize = 1 << 16;

inline float Odds(float probability) { return probability / (1.f - probability); }
inline float ProbabilityFromOdds(float odds) { return odds / (odds + 1.f); }
inline float ProbabilityToCorrespondenceCost(float probability) { return 1.f - probability; }
inline float CorrespondenceCostToProbability(float correspondence_cost) {
  return 1.f - correspondence_cost;
}

inline float ClampFloat(float value, float lower, float upper) {
  if (value > upper) return upper;
  if (value < lower) return lower;
  return value;
}
inline float ClampProbability(float probability) {
  return ClampFloat(probability, kMinProbability, kMaxProbability);
}
inline float ClampCorrespondenceCost(float correspondence_cost) {
  return ClampFloat(correspondence_cost, kMinCorrespondenceCost, kMaxCorrespondenceCost);
}

// Maps [lower, upper] linearly onto [1, 32767], after clamping; rounds halves away from zero.
inline uint16_t BoundedFloatToValue(float value, float lower, float upper) {
  return static_cast<uint16_t>(
      std::lround((ClampFloat(value, lower, upper) - lower) * (32766.f / (upper - lower))) + 1);
}

inline uint16_t ProbabilityToValue(float probability) {
  return BoundedFloatToValue(probability, kMinProbability, kMaxProbability);
}
inline uint16_t CorrespondenceCostToValue(float correspondence_cost) {
  return BoundedFloatToValue(correspondence_cost, kMinCorrespondenceCost, kMaxCorrespondenceCost);
}

// Tables of kValueTableSize floats: the marker is ignored, value 0 gives the unknown result
// (kMinProbability, respectively kMaxCorrespondenceCost).
std::span<const float, kValueTableSize> ValueToProbabilityTable();
std::span<const float, kValueTableSize> ValueToCorrespondenceCostTable();

inline float ValueToProbability(uint16_t value) { return ValueToProbabilityTable()[value]; }
inline float ValueToCorrespondenceCost(uint16_t value) {
  return ValueToCorrespondenceCostTable()[value];
}

// Between the two encodings; keeps 0 (unknown) and the update marker.
uint16_t ProbabilityValueToCorrespondenceCostValue(uint16_t probability_value);
uint16_t CorrespondenceCostValueToProbabilityValue(uint16_t correspondence_cost_value);

// Cartographer's ComputeLookupTableToApplyCorrespondenceCostOdds: entry v is the value a
// cell of (unmarked) value v takes when its odds are multiplied by `odds`, plus the update
// marker; entry 0 (unknown) jumps straight to probability ProbabilityFromOdds(odds).
void ComputeLookupTableToApplyCorrespondenceCostOdds(float odds,
                                                     std::span<uint16_t, kUpdateTableSize> table);

}  // namespace core

#endif  // LIMO_CORE_PROBABILITY_VALUES_H_
