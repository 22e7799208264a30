#pragma once
// Lanes: kMaxLanes doubles operated on together, one per closed loop advanced in lockstep
// (sim/simulator.h simulate_lanes). The plant and control-law kernels are written once on
// this type; a single run is the one-lane case of the same kernels, so a run gives the same
// bits alone or beside others.
//
// Built on xsimd batches of the build's baseline instruction set (SSE2 on x86-64: two
// batches of two). Every operation is element-wise and IEEE (+ - * / sqrt are correctly
// rounded; no fused multiply-add, which the baseline has not), so a lane's result never
// depends on what its neighbours hold, and the same kernels compiled for AVX2 without FMA give
// the same bits (checked when this was written: xsimd's pow and tanh on a million arguments).
// The vector maths (pow = exp(y log x), tanh) differ from the C library's by a few ulps
// (LanesTest.VectorMathsIsWithinUlpsOfTheCLibrary).
//
// Include only from .cpp files: it brings in xsimd.

#include "core/signals.h"

#include <xsimd/xsimd.hpp>

#include <array>
#include <cstddef>

namespace feedtune {

using LaneBatch = xsimd::batch<double>;
inline constexpr std::size_t kLaneBatches = kMaxLanes / LaneBatch::size;
static_assert(kMaxLanes % LaneBatch::size == 0, "kMaxLanes must be a whole number of batches");

/// kMaxLanes doubles, element-wise.
struct Lanes {
  std::array<LaneBatch, kLaneBatches> b;

  Lanes() = default;
  explicit Lanes(double x) { b.fill(LaneBatch(x)); }

  /// Lane l of the result is f(l), for l < kMaxLanes.
  template <class F>
  static Lanes gather(F&& f) {
    alignas(64) double v[kMaxLanes];
    for (std::size_t l = 0; l < kMaxLanes; ++l) v[l] = f(l);
    Lanes r;
    for (std::size_t i = 0; i < kLaneBatches; ++i) r.b[i] = LaneBatch::load_aligned(v + i * LaneBatch::size);
    return r;
  }
  /// The values, lane by lane.
  std::array<double, kMaxLanes> values() const {
    alignas(64) std::array<double, kMaxLanes> v;
    for (std::size_t i = 0; i < kLaneBatches; ++i) b[i].store_aligned(v.data() + i * LaneBatch::size);
    return v;
  }
};

template <class F>
inline Lanes lanes_map(const Lanes& x, F f) {
  Lanes r;
  for (std::size_t i = 0; i < kLaneBatches; ++i) r.b[i] = f(x.b[i]);
  return r;
}
template <class F>
inline Lanes lanes_map(const Lanes& x, const Lanes& y, F f) {
  Lanes r;
  for (std::size_t i = 0; i < kLaneBatches; ++i) r.b[i] = f(x.b[i], y.b[i]);
  return r;
}

inline Lanes operator+(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return a + c; });
}
inline Lanes operator-(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return a - c; });
}
inline Lanes operator*(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return a * c; });
}
inline Lanes operator/(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return a / c; });
}
inline Lanes operator-(const Lanes& x) {
  return lanes_map(x, [](const LaneBatch& a) { return -a; });
}
inline Lanes& operator+=(Lanes& x, const Lanes& y) { return x = x + y; }
inline Lanes operator*(double h, const Lanes& x) { return Lanes(h) * x; }
inline Lanes operator*(const Lanes& x, double h) { return x * Lanes(h); }

inline Lanes abs(const Lanes& x) {
  return lanes_map(x, [](const LaneBatch& a) { return xsimd::abs(a); });
}
inline Lanes max(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return xsimd::max(a, c); });
}
/// |x| with the sign of y.
inline Lanes copysign(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return xsimd::copysign(a, c); });
}
/// x^y for x >= 0 (exp(y log x); 0^y = 0 for y > 0).
inline Lanes pow(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return xsimd::pow(a, c); });
}
/// sgn(x) in {-1, 0, 1}, as feedtune::sign (core/signals.h) for every finite x.
inline Lanes sign(const Lanes& x) {
  return lanes_map(x, [](const LaneBatch& a) { return xsimd::sign(a); });
}
/// sig(x)^y = |x|^y sgn(x), as feedtune::signed_power.
inline Lanes signed_power(const Lanes& x, const Lanes& y) { return copysign(pow(abs(x), y), x); }
/// 1 where a == b, else 0, lane by lane.
inline Lanes equal_as_one(const Lanes& a, const Lanes& c) {
  return lanes_map(a, c, [](const LaneBatch& x, const LaneBatch& y) {
    return xsimd::select(x == y, LaneBatch(1.0), LaneBatch(0.0));
  });
}

/// Lane by lane: a where `mask` is non-zero, else b.
inline Lanes select_where(const Lanes& mask, const Lanes& a, const Lanes& c) {
  Lanes r;
  for (std::size_t i = 0; i < kLaneBatches; ++i) {
    r.b[i] = xsimd::select(mask.b[i] != LaneBatch(0.0), a.b[i], c.b[i]);
  }
  return r;
}

// From |x| = 20 on, tanh(x) is +-1 in double precision (1 - tanh(20) = 8.5e-18, below half an
// ulp of 1), and xsimd::tanh rounds to exactly that (LanesTest.TanhIsExactlyOneFromTwenty).
inline constexpr double kTanhSaturation = 20.0;

/// tanh, skipping its exp and divisions when every lane is saturated: the smooth friction's
/// tanh(v / v_s) with v_s = 1e-5 m/s is, except within 0.2 mm/s of a velocity reversal. The
/// value is the same either way, so no lane depends on its neighbours.
inline Lanes tanh(const Lanes& x) {
  bool saturated = true;
  for (std::size_t i = 0; i < kLaneBatches; ++i) {
    saturated = saturated && xsimd::all(xsimd::abs(x.b[i]) >= LaneBatch(kTanhSaturation));
  }
  if (saturated) return copysign(Lanes(1.0), x);
  return lanes_map(x, [](const LaneBatch& a) { return xsimd::tanh(a); });
}

}  // namespace feedtune
