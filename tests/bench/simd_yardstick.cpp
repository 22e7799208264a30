// The flat SIMD yardstick (simd_yardstick.h): compiled with -mavx2 -mfma -ffp-contract=off.
//
// Each function repeats, batch by batch of lanes, the operations of its scalar flat loop in
// closed_loop_bench.cpp (flat_pd_closed_loop<FlatLaw::kPd>, flat_smc_closed_loop<true,
// ExactPower>, flat_plant_interval, flat_rate) in the same order, with xsimd's batch
// operators for + - * / (IEEE, so bit-equal to the scalar ones lane by lane) and xsimd's
// vector maths in place of the C library's: xsimd::tanh for std::tanh, xsimd::pow (exp(y log
// x)) for std::pow, xsimd::copysign, abs, max, sign. Only those functions differ from the
// scalar loop (by ulps); closed_loop_bench.cpp checks the consequence before timing.
//
// Loop order: per control sample the shared reference (path and disturbance) is evaluated
// once, in scalar code, and broadcast; then every group of kGroup batches (16 lanes) runs its
// law and its plant interval, loading and storing its state in structure-of-arrays form.
//
// Measured choices (closed_loop_bench, 2 s, flat_simd/pd): one batch at a time 107 ns per
// axis-step, 2 batches 89, 4 batches 78, 8 batches 93 (spills); without the saturated-tanh
// shortcut (tanh_of) 221 ns at one batch. Multiplying by 1 / v_s and 1 / mass instead of
// dividing gained nothing measurable, so the divisions stay and PD stays bit for bit.

#include "simd_yardstick.h"

#include <xsimd/xsimd.hpp>

namespace feedtune_bench {
namespace {

using Simd = xsimd::batch<double>;
constexpr std::size_t kSimdWidth = Simd::size;
// With -mavx2 -mfma xsimd picks 4-wide AVX2 batches. The lanes' axis pattern x, y, x, y ...
// repeats within every batch, so a batch of the shared reference is the same for all.
static_assert(kSimdWidth == 4, "simd_yardstick.cpp must be compiled with -mavx2 -mfma");

// The loops advance kGroup xsimd batches side by side: each RK4 stage is a chain of dependent
// operations (v / v_s, tanh, the acceleration, the next stage's v), so one batch at a time
// waits on latencies; independent batches interleaved fill the pipelines.
constexpr std::size_t kGroup = 4;
constexpr std::size_t kWidth = kGroup * kSimdWidth;  // lanes per group
static_assert(kSimdLanes % kWidth == 0 && kSimdWidth % kSimdAxes == 0);

/// kGroup xsimd batches under one name, operated on element-wise.
struct Batch {
  std::array<Simd, kGroup> b;
  Batch() = default;
  explicit Batch(double x) { b.fill(Simd(x)); }
  explicit Batch(const Simd& x) { b.fill(x); }
};

template <class F>
inline Batch map(const Batch& x, F f) {
  Batch r;
  for (std::size_t i = 0; i < kGroup; ++i) r.b[i] = f(x.b[i]);
  return r;
}
template <class F>
inline Batch map(const Batch& x, const Batch& y, F f) {
  Batch r;
  for (std::size_t i = 0; i < kGroup; ++i) r.b[i] = f(x.b[i], y.b[i]);
  return r;
}
inline Batch operator+(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return a + c; });
}
inline Batch operator-(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return a - c; });
}
inline Batch operator*(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return a * c; });
}
inline Batch operator/(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return a / c; });
}
inline Batch operator-(const Batch& x) {
  return map(x, [](const Simd& a) { return -a; });
}
inline Batch& operator+=(Batch& x, const Batch& y) { return x = x + y; }
inline Batch vabs(const Batch& x) {
  return map(x, [](const Simd& a) { return xsimd::abs(a); });
}
inline Batch vmax(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return xsimd::max(a, c); });
}
inline Batch vcopysign(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return xsimd::copysign(a, c); });
}
inline Batch vpow(const Batch& x, const Batch& y) {
  return map(x, y, [](const Simd& a, const Simd& c) { return xsimd::pow(a, c); });
}
inline Batch vsign(const Batch& x) {
  return map(x, [](const Simd& a) { return xsimd::sign(a); });
}

Batch load(const SimdLanes& x, std::size_t lane) {
  Batch r;
  for (std::size_t i = 0; i < kGroup; ++i) {
    r.b[i] = Simd::load_aligned(x.v.data() + lane + i * kSimdWidth);
  }
  return r;
}
void store(SimdLanes& x, std::size_t lane, const Batch& r) {
  for (std::size_t i = 0; i < kGroup; ++i) {
    r.b[i].store_aligned(x.v.data() + lane + i * kSimdWidth);
  }
}

/// The lanes (x, y, x, y ...) of a per-axis shared quantity.
Batch per_axis(const double (&axes)[kSimdAxes]) {
  alignas(64) double lanes[kSimdWidth];
  for (std::size_t i = 0; i < kSimdWidth; ++i) lanes[i] = axes[i % kSimdAxes];
  return Batch(Simd::load_aligned(lanes));
}

/// sig(x)^y = copysign(|x|^y, x), as feedtune::signed_power computes it.
Batch signed_power(const Batch& x, const Batch& y) { return vcopysign(vpow(vabs(x), y), x); }

// From |x| = 20 on, tanh(x) is +-1 in double precision (1 - tanh(20) = 8.5e-18, below half an
// ulp of 1), and xsimd::tanh rounds to exactly that.
constexpr double kTanhSaturation = 20.0;

/// xsimd::tanh, without its exp and divisions when every lane of the group is saturated: the
/// friction's tanh(v / v_s) with v_s = 1e-5 m/s is, except within 0.2 mm/s of a velocity
/// reversal. The scalar loops get the same shortcut from the C library (glibc's tanh returns
/// +-1 from |x| = 22 on), so this keeps the comparison fair rather than favouring the lanes.
[[gnu::always_inline]] inline Batch tanh_of(const Batch& x) {
  const Simd limit(kTanhSaturation);
  bool saturated = true;
  for (std::size_t i = 0; i < kGroup; ++i)
    saturated = saturated && xsimd::all(xsimd::abs(x.b[i]) >= limit);
  if (saturated) return vcopysign(Batch(1.0), x);
  return map(x, [](const Simd& a) { return xsimd::tanh(a); });
}

/// Time derivative of [q, q', W_mech, W_mech_no_regen, W_viscous, W_coulomb, W_disturbance]
/// (flat_rate()).
struct Rate {
  Batch q, v, mechanical, no_regen, viscous, coulomb, disturbance;
};

struct PlantLanes {
  Batch mass, viscous, coulomb, force_constant, resistance;
};

[[gnu::always_inline]] inline Rate rate(const PlantLanes& p, const Batch& vs, const Batch& d,
                                        const Batch& tau, const Batch& v) {
  const Batch f = tanh_of(v / vs);
  const Batch acc = (tau - (p.viscous * v + p.coulomb * f) - d) / p.mass;
  const Batch power = tau * v;
  return {v, acc, power, vmax(power, Batch(0.0)), p.viscous * v * v, p.coulomb * f * v, d * v};
}

/// sum += weight k, component by component.
[[gnu::always_inline]] inline void add_rate(Rate& sum, const Batch& weight, const Rate& k) {
  sum.q = sum.q + weight * k.q;
  sum.v = sum.v + weight * k.v;
  sum.mechanical = sum.mechanical + weight * k.mechanical;
  sum.no_regen = sum.no_regen + weight * k.no_regen;
  sum.viscous = sum.viscous + weight * k.viscous;
  sum.coulomb = sum.coulomb + weight * k.coulomb;
  sum.disturbance = sum.disturbance + weight * k.disturbance;
}
/// sum += k, component by component.
[[gnu::always_inline]] inline void add_rate(Rate& sum, const Rate& k) {
  sum.q = sum.q + k.q;
  sum.v = sum.v + k.v;
  sum.mechanical = sum.mechanical + k.mechanical;
  sum.no_regen = sum.no_regen + k.no_regen;
  sum.viscous = sum.viscous + k.viscous;
  sum.coulomb = sum.coulomb + k.coulomb;
  sum.disturbance = sum.disturbance + k.disturbance;
}

/// Energy books and tracking-error sums of one batch of lanes, held in registers for a sample.
struct Books {
  Batch ideal, copper, mechanical, no_regen, viscous, coulomb, disturbance;
};

Books load_books(const SimdRunResult& r, std::size_t l) {
  return {
      load(r.ideal, l),   load(r.copper, l),  load(r.mechanical, l), load(r.no_regen_mechanical, l),
      load(r.viscous, l), load(r.coulomb, l), load(r.disturbance, l)};
}

void store_books(SimdRunResult& r, std::size_t l, const Books& b) {
  store(r.ideal, l, b.ideal);
  store(r.copper, l, b.copper);
  store(r.mechanical, l, b.mechanical);
  store(r.no_regen_mechanical, l, b.no_regen);
  store(r.viscous, l, b.viscous);
  store(r.coulomb, l, b.coulomb);
  store(r.disturbance, l, b.disturbance);
}

/// flat_plant_interval() for one batch: the ideal and copper energies at the midpoint
/// reference (rp, rv, ra) with the disturbance d, then `substeps` RK4 steps from (q, v) with
/// tau held, with the quadratures of the mechanical energy terms.
inline void plant_interval(const SimdProblem& pb, const PlantLanes& p, const Batch& vs,
                           const Batch& rv, const Batch& ra, const Batch& d, const Batch& tau,
                           Batch& q, Batch& v, Books& energy) {
  const double h = pb.sample_time / pb.substeps;
  const Batch ts(pb.sample_time);
  const Batch tau_ideal = p.mass * ra + (p.viscous * rv + p.coulomb * tanh_of(rv / vs)) + d;
  const Batch i_ideal = tau_ideal / p.force_constant;
  energy.ideal += (p.resistance * i_ideal * i_ideal + tau_ideal * rv) * ts;
  const Batch current = tau / p.force_constant;
  energy.copper += p.resistance * current * current * ts;

  Batch qq = q, vv = v;
  const Batch zero(0.0), two(2.0), half_h(0.5 * h), hh(h), h6(h / 6.0);
  Rate w{zero, zero, zero, zero, zero, zero, zero};
  for (int s = 0; s < pb.substeps; ++s) {
    // The weighted sum k1 + 2 k2 + 2 k3 + k4 of each component, added in the scalar loop's
    // order, as one running sum so that only it and the last stage stay live.
    const Rate k1 = rate(p, vs, d, tau, vv);
    Rate sum = k1;
    const Rate k2 = rate(p, vs, d, tau, vv + half_h * k1.v);
    add_rate(sum, two, k2);
    const Rate k3 = rate(p, vs, d, tau, vv + half_h * k2.v);
    add_rate(sum, two, k3);
    add_rate(sum, rate(p, vs, d, tau, vv + hh * k3.v));
    qq = qq + h6 * sum.q;
    vv = vv + h6 * sum.v;
    w.mechanical += h6 * sum.mechanical;
    w.no_regen += h6 * sum.no_regen;
    w.viscous += h6 * sum.viscous;
    w.coulomb += h6 * sum.coulomb;
    w.disturbance += h6 * sum.disturbance;
  }
  q = qq;
  v = vv;
  energy.mechanical += w.mechanical;
  energy.no_regen += w.no_regen;
  energy.viscous += w.viscous;
  energy.coulomb += w.coulomb;
  energy.disturbance += w.disturbance;
}

PlantLanes load_plant(const SimdProblem& pb, std::size_t l) {
  return {load(pb.mass, l), load(pb.viscous, l), load(pb.coulomb, l), load(pb.force_constant, l),
          load(pb.resistance, l)};
}

/// The paper 000 reference-form disturbance of each axis at `ref`, broadcast.
Batch disturbance(const SimdProblem& pb, const SimdReference& ref) {
  double d[kSimdAxes];
  for (int i = 0; i < kSimdAxes; ++i) {
    d[i] = pb.disturbance_constant + pb.disturbance_position * ref.position[i] +
           pb.disturbance_velocity * ref.velocity[i] +
           pb.disturbance_acceleration * ref.acceleration[i];
  }
  return per_axis(d);
}

/// The tracking-error sums at one sample instant.
void record_errors(SimdRunResult& out, std::size_t l, const Batch& r, const Batch& q) {
  const Batch e = vabs(r - q);
  store(out.sum_abs_error, l, load(out.sum_abs_error, l) + e);
  store(out.sum_sq_error, l, load(out.sum_sq_error, l) + e * e);
  store(out.max_abs_error, l, vmax(load(out.max_abs_error, l), e));
}

/// The shared reference of one sample: at t_k (law, errors) and at the interval's midpoint
/// (plant, energies), each axis broadcast over the batch.
struct SampleReference {
  Batch r, rv, ra;            // at t_k
  Batch mid_v, mid_a, mid_d;  // at t_k + Ts / 2, with the disturbance there
};

template <bool kArtsm>
void closed_loop(const SimdProblem& pb, SimdRunResult& out) {
  const int n = pb.samples;
  const double ts = pb.sample_time;
  const Batch vs(pb.velocity_scale), ts_b(ts);

  out = SimdRunResult{};
  // Per-lane state: position, velocity; for ARTSM the true acceleration after the previous
  // interval (what ideal sensors pass on), sigmaI, tau_sw and the adaptive integrals aI_j.
  SimdLanes q, v, acc, sigma_integral, switching;
  std::array<SimdLanes, 4> a_integral;

  SimdReference start{};
  pb.reference(pb.reference_context, 0.0, start);
  const Batch start_q = per_axis(start.position);
  const Batch start_d = disturbance(pb, start);
  for (std::size_t l = 0; l < kSimdLanes; l += kWidth) {
    store(q, l, start_q);
    if constexpr (kArtsm) {
      const PlantLanes p = load_plant(pb, l);
      const Batch zero(0.0);
      // The true acceleration at rest with no force, under the disturbance at t = 0.
      store(acc, l,
            (zero - (p.viscous * zero + p.coulomb * tanh_of(zero / vs)) - start_d) / p.mass);
      for (std::size_t j = 0; j < 4; ++j) store(a_integral[j], l, load(pb.a_initial[j], l));
    }
  }

  SimdReference ref{}, mid{};
  for (int k = 0; k <= n; ++k) {
    const double t = k * ts;
    pb.reference(pb.reference_context, t, ref);
    const Batch r = per_axis(ref.position);
    ++out.samples;
    if (k == n) {
      for (std::size_t l = 0; l < kSimdLanes; l += kWidth) record_errors(out, l, r, load(q, l));
      break;
    }
    pb.reference(pb.reference_context, t + 0.5 * ts, mid);
    const SampleReference s{r,
                            per_axis(ref.velocity),
                            per_axis(ref.acceleration),
                            per_axis(mid.velocity),
                            per_axis(mid.acceleration),
                            disturbance(pb, mid)};

    for (std::size_t l = 0; l < kSimdLanes; l += kWidth) {
      Batch ql = load(q, l), vl = load(v, l);
      record_errors(out, l, s.r, ql);
      const Batch m0 = load(pb.nominal_mass, l), c0 = load(pb.nominal_viscous, l),
                  l0 = load(pb.nominal_coulomb, l);
      Batch force;
      if constexpr (!kArtsm) {
        const Batch e = s.r - ql, de = s.rv - vl;
        const Batch feedforward = m0 * s.ra + (c0 * s.rv + l0 * tanh_of(s.rv / vs));
        force = feedforward + load(pb.kp, l) * e + load(pb.kd, l) * de;
      } else {
        const Batch accl = load(acc, l);
        const Batch lam = load(pb.lam, l);
        const Batch e = s.r - ql, de = s.rv - vl, dde = s.ra - accl;
        const Batch velocity_term = load(pb.lam2, l) * signed_power(de, load(pb.g2, l));
        const Batch position_term = load(pb.lam1, l) * signed_power(e, load(pb.g1, l));
        const Batch surface = velocity_term + position_term;
        Batch sigma_i = load(sigma_integral, l);
        if (k == 0) sigma_i = -((dde + velocity_term) + position_term) / lam;
        const Batch sigma = dde + surface;
        const Batch sl = sigma + lam * sigma_i;
        const Batch abs_s = vabs(sl);
        const Batch magnitude[4] = {Batch(1.0), vabs(ql), vabs(vl), vabs(accl)};
        const Batch abs_s_beta = vpow(abs_s, load(pb.beta, l));
        Batch gain_sum(0.0);  // sum_j a_j |q^(j)|
        Batch a_i[4];
        for (std::size_t j = 0; j < 4; ++j) {
          a_i[j] = load(a_integral[j], l);
          gain_sum +=
              (a_i[j] + load(pb.eta_p_inv[j], l) * magnitude[j] * abs_s_beta) * magnitude[j];
        }
        const Batch sw = load(switching, l);
        force = m0 * (s.ra + surface + lam * sigma_i) + (c0 * vl + l0 * tanh_of(vl / vs)) + sw;
        const Batch sigma_rate = signed_power(sigma, load(pb.v_ratio, l));
        const Batch switching_rate = m0 * gain_sum * vsign(sl);
        store(sigma_integral, l, sigma_i + ts_b * sigma_rate);
        store(switching, l, sw + ts_b * switching_rate);
        for (std::size_t j = 0; j < 4; ++j) {
          store(a_integral[j], l, a_i[j] + ts_b * load(pb.eta_i_inv[j], l) * magnitude[j] * abs_s);
        }
      }

      const PlantLanes p = load_plant(pb, l);
      Books energy = load_books(out, l);
      plant_interval(pb, p, vs, s.mid_v, s.mid_a, s.mid_d, force, ql, vl, energy);
      store_books(out, l, energy);
      store(q, l, ql);
      store(v, l, vl);
      if constexpr (kArtsm) {
        // The true acceleration at t_(k+1)-, with the force and disturbance of this interval.
        store(acc, l, (force - (p.viscous * vl + p.coulomb * tanh_of(vl / vs)) - s.mid_d) / p.mass);
      }
    }
  }
}

}  // namespace

void simd_pd_closed_loop(const SimdProblem& problem, SimdRunResult& out) {
  closed_loop<false>(problem, out);
}

void simd_artsm_closed_loop(const SimdProblem& problem, SimdRunResult& out) {
  closed_loop<true>(problem, out);
}

void simd_maths(SimdMaths function, const double* x, double y, double* out, std::size_t count) {
  const Simd exponent(y);
  for (std::size_t i = 0; i < count; i += kSimdWidth) {
    const Simd a = Simd::load_unaligned(x + i);
    const Simd r = function == SimdMaths::kPow ? xsimd::pow(a, exponent) : xsimd::tanh(a);
    r.store_unaligned(out + i);
  }
}

}  // namespace feedtune_bench
