#ifndef LIMO_SOLVERS_STATIC_LM_JET3_H_
#define LIMO_SOLVERS_STATIC_LM_JET3_H_

// solvers::static_lm::Jet3: a dual number with a value and three derivatives, for forward-mode
// automatic differentiation with respect to a 2D pose (x, y, theta). It is the "g2oJet" of the
// seed paper (Qiu and Lau, "g2o vs. Ceres", section on the jet type) and follows the
// arithmetic of ceres::Jet<double, 3> (ceres/jet.h): in particular division by a scalar
// multiplies by the scalar's inverse, so values computed here match Cartographer's
// autodiff cost functors bit for bit where the same operations are used.
//
// Units: whatever the caller's value has; v[k] is d(value)/d(parameter k).
// Plain value type, no ownership, any thread. Allocates: never.

#include <cmath>

namespace solvers::static_lm {

struct Jet3 {
  double a = 0.0;           // the value
  double v[3] = {0, 0, 0};  // the derivatives

  constexpr Jet3() = default;
  constexpr explicit Jet3(double value) : a(value) {}
  // A parameter: value with the unit derivative in slot k (0, 1 or 2).
  constexpr Jet3(double value, int k) : a(value) { v[k] = 1.0; }
  constexpr Jet3(double value, double v0, double v1, double v2) : a(value), v{v0, v1, v2} {}

  constexpr Jet3& operator+=(const Jet3& g) { return *this = *this + g; }
  constexpr Jet3& operator-=(const Jet3& g) { return *this = *this - g; }
  constexpr Jet3& operator*=(const Jet3& g) { return *this = *this * g; }
  constexpr Jet3& operator/=(const Jet3& g) { return *this = *this / g; }
  constexpr Jet3& operator*=(double s) { return *this = *this * s; }

  friend constexpr Jet3 operator+(const Jet3& f) { return f; }
  friend constexpr Jet3 operator-(const Jet3& f) { return Jet3(-f.a, -f.v[0], -f.v[1], -f.v[2]); }

  friend constexpr Jet3 operator+(const Jet3& f, const Jet3& g) {
    return Jet3(f.a + g.a, f.v[0] + g.v[0], f.v[1] + g.v[1], f.v[2] + g.v[2]);
  }
  friend constexpr Jet3 operator-(const Jet3& f, const Jet3& g) {
    return Jet3(f.a - g.a, f.v[0] - g.v[0], f.v[1] - g.v[1], f.v[2] - g.v[2]);
  }
  friend constexpr Jet3 operator*(const Jet3& f, const Jet3& g) {
    return Jet3(f.a * g.a, f.a * g.v[0] + f.v[0] * g.a, f.a * g.v[1] + f.v[1] * g.a,
                f.a * g.v[2] + f.v[2] * g.a);
  }
  // (a + u) / (b + v) = a/b + (u - (a/b) v) / b, as ceres::Jet does it.
  friend constexpr Jet3 operator/(const Jet3& f, const Jet3& g) {
    const double g_a_inverse = 1.0 / g.a;
    const double f_a_by_g_a = f.a * g_a_inverse;
    return Jet3(f_a_by_g_a, (f.v[0] - f_a_by_g_a * g.v[0]) * g_a_inverse,
                (f.v[1] - f_a_by_g_a * g.v[1]) * g_a_inverse,
                (f.v[2] - f_a_by_g_a * g.v[2]) * g_a_inverse);
  }

  friend constexpr Jet3 operator+(const Jet3& f, double s) {
    return Jet3(f.a + s, f.v[0], f.v[1], f.v[2]);
  }
  friend constexpr Jet3 operator+(double s, const Jet3& f) { return f + s; }
  friend constexpr Jet3 operator-(const Jet3& f, double s) {
    return Jet3(f.a - s, f.v[0], f.v[1], f.v[2]);
  }
  friend constexpr Jet3 operator-(double s, const Jet3& f) {
    return Jet3(s - f.a, -f.v[0], -f.v[1], -f.v[2]);
  }
  friend constexpr Jet3 operator*(const Jet3& f, double s) {
    return Jet3(f.a * s, f.v[0] * s, f.v[1] * s, f.v[2] * s);
  }
  friend constexpr Jet3 operator*(double s, const Jet3& f) {
    return Jet3(s * f.a, s * f.v[0], s * f.v[1], s * f.v[2]);
  }
  friend constexpr Jet3 operator/(const Jet3& f, double s) {
    const double s_inverse = 1.0 / s;
    return f * s_inverse;
  }
  friend constexpr Jet3 operator/(double s, const Jet3& g) {
    const double minus_s_g_a_inverse2 = -s / (g.a * g.a);
    return Jet3(s / g.a, g.v[0] * minus_s_g_a_inverse2, g.v[1] * minus_s_g_a_inverse2,
                g.v[2] * minus_s_g_a_inverse2);
  }

  // Comparisons look at the value only, as ceres::Jet does.
  friend constexpr bool operator<(const Jet3& f, const Jet3& g) { return f.a < g.a; }
  friend constexpr bool operator<=(const Jet3& f, const Jet3& g) { return f.a <= g.a; }
  friend constexpr bool operator>(const Jet3& f, const Jet3& g) { return f.a > g.a; }
  friend constexpr bool operator>=(const Jet3& f, const Jet3& g) { return f.a >= g.a; }
  friend constexpr bool operator==(const Jet3& f, const Jet3& g) { return f.a == g.a; }
  friend constexpr bool operator<(const Jet3& f, double s) { return f.a < s; }
  friend constexpr bool operator>(const Jet3& f, double s) { return f.a > s; }
  friend constexpr bool operator<=(const Jet3& f, double s) { return f.a <= s; }
  friend constexpr bool operator>=(const Jet3& f, double s) { return f.a >= s; }
  friend constexpr bool operator==(const Jet3& f, double s) { return f.a == s; }
};

// f(g) with f(g.a) = value and f'(g.a) = derivative.
constexpr Jet3 Chain(const Jet3& g, double value, double derivative) {
  return Jet3(value, derivative * g.v[0], derivative * g.v[1], derivative * g.v[2]);
}

inline Jet3 sin(const Jet3& f) { return Chain(f, std::sin(f.a), std::cos(f.a)); }
inline Jet3 cos(const Jet3& f) { return Chain(f, std::cos(f.a), -std::sin(f.a)); }
inline Jet3 tan(const Jet3& f) {
  const double t = std::tan(f.a);
  return Chain(f, t, 1.0 + t * t);
}
inline Jet3 exp(const Jet3& f) {
  const double e = std::exp(f.a);
  return Chain(f, e, e);
}
inline Jet3 log(const Jet3& f) { return Chain(f, std::log(f.a), 1.0 / f.a); }
inline Jet3 sqrt(const Jet3& f) {
  const double s = std::sqrt(f.a);
  return Chain(f, s, 0.5 / s);
}
inline Jet3 abs(const Jet3& f) { return f.a < 0.0 ? -f : f; }
// Piecewise constant: the derivative is zero (ceres::floor does the same).
inline Jet3 floor(const Jet3& f) { return Jet3(std::floor(f.a)); }
inline Jet3 atan2(const Jet3& y, const Jet3& x) {
  // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
  const double tmp = 1.0 / (x.a * x.a + y.a * y.a);
  return Jet3(std::atan2(y.a, x.a), tmp * (-y.a * x.v[0] + x.a * y.v[0]),
              tmp * (-y.a * x.v[1] + x.a * y.v[1]), tmp * (-y.a * x.v[2] + x.a * y.v[2]));
}
inline bool isfinite(const Jet3& f) {
  return std::isfinite(f.a) && std::isfinite(f.v[0]) && std::isfinite(f.v[1]) &&
         std::isfinite(f.v[2]);
}

}  // namespace solvers::static_lm

#endif  // LIMO_SOLVERS_STATIC_LM_JET3_H_
