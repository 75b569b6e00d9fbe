#include "solvers/static_lm/jet3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

namespace solvers::static_lm {
namespace {

// Arithmetic is constexpr: these are checked by the compiler.
constexpr Jet3 kX(3.0, 0);
constexpr Jet3 kY(2.0, 1);
static_assert((kX * kY).a == 6.0 && (kX * kY).v[0] == 2.0 && (kX * kY).v[1] == 3.0);
static_assert((kX + kY).v[0] == 1.0 && (kX - kY).v[1] == -1.0 && (-kX).v[0] == -1.0);
static_assert((kX / 2.0).a == 1.5 && (kX / 2.0).v[0] == 0.5);
static_assert((1.0 - kX).a == -2.0 && (1.0 - kX).v[0] == -1.0);
static_assert(kY < kX && kX > 2.5 && !(kX == kY));

// d/dx_k of f at (x0, x1, x2), by central differences.
double CentralDifference(const std::function<double(double, double, double)>& f, const double x[3],
                         int k) {
  constexpr double kH = 1e-6;
  double lo[3] = {x[0], x[1], x[2]};
  double hi[3] = {x[0], x[1], x[2]};
  lo[k] -= kH;
  hi[k] += kH;
  return (f(hi[0], hi[1], hi[2]) - f(lo[0], lo[1], lo[2])) / (2.0 * kH);
}

void ExpectMatchesFiniteDifferences(const std::function<Jet3(Jet3, Jet3, Jet3)>& jet_f,
                                    const std::function<double(double, double, double)>& f,
                                    const double x[3]) {
  const Jet3 result = jet_f(Jet3(x[0], 0), Jet3(x[1], 1), Jet3(x[2], 2));
  EXPECT_DOUBLE_EQ(result.a, f(x[0], x[1], x[2]));
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(result.v[k], CentralDifference(f, x, k), 1e-7) << "derivative " << k;
  }
}

TEST(Jet3Test, ArithmeticMatchesFiniteDifferences) {
  const double x[3] = {0.7, -1.3, 2.1};
  ExpectMatchesFiniteDifferences(
      [](Jet3 a, Jet3 b, Jet3 c) { return a * b + c / a - 3.0 * b; },
      [](double a, double b, double c) { return a * b + c / a - 3.0 * b; }, x);
  ExpectMatchesFiniteDifferences([](Jet3 a, Jet3 b, Jet3 c) { return 2.0 / (a - b) + c * c; },
                                 [](double a, double b, double c) { return 2.0 / (a - b) + c * c; },
                                 x);
}

TEST(Jet3Test, FunctionsMatchFiniteDifferences) {
  const double x[3] = {0.4, 1.9, -0.6};
  ExpectMatchesFiniteDifferences(
      [](Jet3 a, Jet3 b, Jet3 c) { return sin(a) * cos(c) + tan(b / 4.0); },
      [](double a, double b, double c) { return std::sin(a) * std::cos(c) + std::tan(b / 4.0); },
      x);
  ExpectMatchesFiniteDifferences(
      [](Jet3 a, Jet3 b, Jet3 c) { return exp(a) + log(b) * sqrt(b) + abs(c); },
      [](double a, double b, double c) {
        return std::exp(a) + std::log(b) * std::sqrt(b) + std::abs(c);
      },
      x);
  ExpectMatchesFiniteDifferences([](Jet3 a, Jet3 b, Jet3 c) { return atan2(a + c, b); },
                                 [](double a, double b, double c) { return std::atan2(a + c, b); },
                                 x);
}

TEST(Jet3Test, FloorHasZeroDerivative) {
  const Jet3 f = floor(Jet3(2.75, 1) * 2.0);
  EXPECT_EQ(f.a, 5.0);
  EXPECT_EQ(f.v[0], 0.0);
  EXPECT_EQ(f.v[1], 0.0);
  EXPECT_EQ(f.v[2], 0.0);
}

TEST(Jet3Test, DivisionByScalarMultipliesByTheInverse) {
  // ceres::Jet computes f / s as f * (1 / s); the value must match that, not f.a / s.
  const double value = 0.3;
  const double s = 0.7;
  EXPECT_EQ((Jet3(value, 0) / s).a, value * (1.0 / s));
}

TEST(Jet3Test, IsFiniteLooksAtEveryPart) {
  EXPECT_TRUE(isfinite(Jet3(1.0, 0)));
  EXPECT_FALSE(isfinite(Jet3(1.0, NAN, 0.0, 0.0)));
  EXPECT_FALSE(isfinite(Jet3(INFINITY)));
}

}  // namespace
}  // namespace solvers::static_lm
