#pragma once
// Lanes: kMaxLanes doubles operated on together, one per closed loop advanced in lockstep
// (sim/simulator.h simulate_lanes), for the lane kernels (kernels.inc) alone.
//
// Built on xsimd batches of the instruction set the including file is compiled for, inside
// the namespace FEEDTUNE_LANES_ISA names (kernels_baseline.cpp: SSE2, two batches of two;
// kernels_avx2.cpp: one batch of four), so the two builds never share a symbol. Every
// operation is element-wise and IEEE (+ - * / correctly rounded; never a fused multiply-add,
// and no contraction), so a lane's result never depends on its neighbours, and both builds
// give the same bits (LanesTest.BothInstructionSetsGiveTheSameBits).

#ifndef FEEDTUNE_LANES_ISA
#error "lanes.h is for the lane kernels: define FEEDTUNE_LANES_ISA (kernels_*.cpp do)"
#endif

#include "core/signals.h"

#include <immintrin.h>
#include <xsimd/xsimd.hpp>

#include <array>
#include <cmath>
#include <cstddef>
#include <type_traits>

namespace feedtune::FEEDTUNE_LANES_ISA {

using LaneBatch = xsimd::batch<double>;
inline constexpr std::size_t kLaneBatches = kMaxLanes / LaneBatch::size;
static_assert(kMaxLanes % LaneBatch::size == 0, "kMaxLanes must be a whole number of batches");

/// kMaxLanes doubles, element-wise.
struct Lanes {
  std::array<LaneBatch, kLaneBatches> b;

  Lanes() = default;
  explicit Lanes(double x) { b.fill(LaneBatch(x)); }

  /// Lane l of the result is f(l), for l < kMaxLanes. Built in registers, not through memory:
  /// a vector load of values just stored one by one waits for the stores to retire (a
  /// store-forwarding stall of about a dozen cycles), which made the kernels' loads cost more
  /// than their arithmetic.
  template <class F>
  static Lanes gather(F&& f) {
    Lanes r;
    for (std::size_t i = 0; i < kLaneBatches; ++i) {
      const std::size_t l = i * LaneBatch::size;
      if constexpr (std::is_same_v<typename LaneBatch::arch_type, xsimd::avx2>) {
        const double a = f(l), b = f(l + 1), c = f(l + 2), d = f(l + 3);
        r.b[i] = LaneBatch(_mm256_set_pd(d, c, b, a));
      } else if constexpr (std::is_same_v<typename LaneBatch::arch_type, xsimd::sse2>) {
        const double a = f(l), b = f(l + 1);
        r.b[i] = LaneBatch(_mm_set_pd(b, a));
      } else {
        alignas(64) double v[LaneBatch::size];
        for (std::size_t k = 0; k < LaneBatch::size; ++k) v[k] = f(l + k);
        r.b[i] = LaneBatch::load_aligned(v);
      }
    }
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
/// std::max(x, y) lane by lane: x unless x < y (so max(-0, 0) is -0, and a NaN x stays).
inline Lanes max(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return xsimd::select(a < c, c, a); });
}
/// |x| with the sign of y.
inline Lanes copysign(const Lanes& x, const Lanes& y) {
  return lanes_map(x, y, [](const LaneBatch& a, const LaneBatch& c) { return xsimd::copysign(a, c); });
}
/// sgn(x) in {-1, 0, 1}, as feedtune::sign (core/signals.h) for every finite x.
inline Lanes sign(const Lanes& x) {
  return lanes_map(x, [](const LaneBatch& a) { return xsimd::sign(a); });
}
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

// The transcendental functions are the C library's, lane by lane, over the first `runs` lanes
// (0 beyond): on this project's machines xsimd's vector tanh and pow cost about as much per
// element as glibc's (4.2 and 7.0 ns against 3.9 and 9.2 with AVX2; README "Lockstep lanes"),
// so the lanes vectorise the arithmetic around them and keep the scalar engine's bits.

/// f(x) lane by lane over the first `runs` lanes, 0 beyond.
template <class F>
inline Lanes each_lane(std::size_t runs, const Lanes& x, F f) {
  const std::array<double, kMaxLanes> v = x.values();
  return Lanes::gather([&](std::size_t l) { return l < runs ? f(v[l]) : 0.0; });
}
/// f(x, y) lane by lane over the first `runs` lanes, 0 beyond.
template <class F>
inline Lanes each_lane(std::size_t runs, const Lanes& x, const Lanes& y, F f) {
  const std::array<double, kMaxLanes> v = x.values(), w = y.values();
  return Lanes::gather([&](std::size_t l) { return l < runs ? f(v[l], w[l]) : 0.0; });
}

/// x^y (std::pow).
inline Lanes pow(std::size_t runs, const Lanes& x, const Lanes& y) {
  return each_lane(runs, x, y, [](double a, double c) { return std::pow(a, c); });
}
/// sig(x)^y = |x|^y sgn(x) (feedtune::signed_power).
inline Lanes signed_power(std::size_t runs, const Lanes& x, const Lanes& y) {
  return each_lane(runs, x, y, [](double a, double c) { return feedtune::signed_power(a, c); });
}

// From |x| = 20 on, tanh(x) is +-1 in double precision (1 - tanh(20) = 8.5e-18, below half an
// ulp of 1), and the C library rounds to exactly that (LanesTest.TanhIsExactlyOneFromTwenty).
inline constexpr double kTanhSaturation = 20.0;

/// tanh (std::tanh), without its call when every running lane is saturated: the smooth
/// friction's tanh(v / v_s) with v_s = 1e-5 m/s is, except within 0.2 mm/s of a velocity
/// reversal. The value is the same either way, so no lane depends on its neighbours.
inline Lanes tanh(std::size_t runs, const Lanes& x) {
  const std::array<double, kMaxLanes> v = x.values();
  bool saturated = true;
  for (std::size_t l = 0; l < runs; ++l) saturated = saturated && std::abs(v[l]) >= kTanhSaturation;
  if (saturated) return copysign(Lanes(1.0), x);
  return each_lane(runs, x, [](double a) { return std::tanh(a); });
}

}  // namespace feedtune::FEEDTUNE_LANES_ISA
