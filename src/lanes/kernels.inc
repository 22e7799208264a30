// The lane kernels of kernels.h, compiled once per instruction set: kernels_baseline.cpp and
// kernels_avx2.cpp define FEEDTUNE_LANES_ISA and include this file, which puts everything in
// that namespace. Each kernel repeats its model's scalar formula in the same order, on Lanes.

#include "core/rk4.h"
#include "lanes/kernels.h"
#include "lanes/lanes.h"

// No std::string or other library code here beyond xsimd's arch-named templates: the AVX2
// build of this file must not emit a shared (COMDAT) symbol that a baseline caller could bind.

namespace feedtune::FEEDTUNE_LANES_ISA {

namespace {

// Lanes::gather, not a vector load: the callers fill these arrays one lane at a time just
// before (lanes.h, Lanes::gather, says why).
Lanes load(const LaneValues& v) {
  return Lanes::gather([&](std::size_t l) { return v[l]; });
}
void store(const Lanes& x, LaneValues& v) {
  for (std::size_t i = 0; i < kLaneBatches; ++i) x.b[i].store_unaligned(v.data() + i * LaneBatch::size);
}

/// FrictionLaneValues on Lanes: f(v) and c v + L f(v).
struct Friction {
  std::size_t runs;
  Lanes viscous, coulomb, velocity_scale, sign_shape;
  bool any_sign;
  Friction(std::size_t running, const FrictionLaneValues& f)
      : runs(running), viscous(load(f.viscous)), coulomb(load(f.coulomb)),
        velocity_scale(load(f.velocity_scale)), sign_shape(load(f.sign_shape)), any_sign(f.any_sign) {}
  Lanes shape(const Lanes& velocity) const {
    const Lanes smooth = tanh(runs, velocity / velocity_scale);
    return any_sign ? select_where(sign_shape, sign(velocity), smooth) : smooth;
  }
  Lanes force(const Lanes& velocity) const { return viscous * velocity + coulomb * shape(velocity); }
};

// Axis state of the lanes augmented with the energy quadratures integrated alongside it.
// Plain members, not an Eigen vector: a vector's unaligned fill and aligned reads stalled
// store-to-load forwarding on every RK4 stage (about 50 ns per axis-step, measured by the
// benchmark when the state was scalar).
struct AxisAugmentedLanes {
  Lanes q, v, mechanical, no_regen, viscous, coulomb, disturbance;

  friend AxisAugmentedLanes operator+(const AxisAugmentedLanes& a, const AxisAugmentedLanes& b) {
    return {a.q + b.q,           a.v + b.v,         a.mechanical + b.mechanical,
            a.no_regen + b.no_regen, a.viscous + b.viscous, a.coulomb + b.coulomb,
            a.disturbance + b.disturbance};
  }
  friend AxisAugmentedLanes operator*(double h, const AxisAugmentedLanes& k) {
    return {h * k.q,       h * k.v,       h * k.mechanical, h * k.no_regen,
            h * k.viscous, h * k.coulomb, h * k.disturbance};
  }
};

}  // namespace

void advance_feed_drive_axis(std::size_t runs, FeedDriveAxisLanes& axis, double h, int substeps) {
  const Lanes mass = load(axis.mass), exogenous = load(axis.exogenous), k_q = load(axis.k_q),
              k_v = load(axis.k_v), k_a = load(axis.k_a), tau = load(axis.force);
  const Friction friction(runs, axis.friction);
  const Lanes& viscous = friction.viscous;
  const Lanes zero(0.0);
  // Stage rate; the friction shape is evaluated once and shared by the acceleration and the
  // Coulomb power (tanh is the costliest operation of the loop).
  const auto rate = [&](double, const AxisAugmentedLanes& x) {
    const Lanes coulomb = friction.coulomb * friction.shape(x.v);
    const Lanes acc =
        (tau - (viscous * x.v + coulomb) - exogenous - k_q * x.q - k_v * x.v) / (mass + k_a);
    const Lanes power = tau * x.v;
    return AxisAugmentedLanes{x.v,
                              acc,
                              power,
                              max(power, zero),
                              viscous * x.v * x.v,
                              coulomb * x.v,
                              (exogenous + k_q * x.q + k_v * x.v + k_a * acc) * x.v};
  };
  AxisAugmentedLanes x{load(axis.q), load(axis.v), zero, zero, zero, zero, zero};
  for (int s = 0; s < substeps; ++s) x = rk4_step(rate, 0.0, x, h);
  store(x.q, axis.q);
  store(x.v, axis.v);
  store(x.mechanical, axis.mechanical);
  store(x.no_regen, axis.no_regen);
  store(x.viscous, axis.viscous_work);
  store(x.coulomb, axis.coulomb_work);
  store(x.disturbance, axis.disturbance_work);
}

namespace {

/// e, e' and the model feedforward m0 q_ref'' + c0 q_ref' + L0 f(q_ref') of PD and PID.
struct Feedforward {
  Lanes e, de, force;
  Feedforward(std::size_t runs, const ChannelLanes& c)
      : e(load(c.rp) - load(c.yp)), de(load(c.rv) - load(c.yv)),
        force(load(c.mass) * load(c.ra) + Friction(runs, c.friction).force(load(c.rv))) {}
};

}  // namespace

void pd_law(std::size_t runs, const ChannelLanes& c, const LaneValues& kp, const LaneValues& kd,
            LaneValues& force) {
  const Feedforward f(runs, c);
  store(f.force + load(kp) * f.e + load(kd) * f.de, force);
}

void pid_law(std::size_t runs, const ChannelLanes& c, PidLanes& pid, double ts) {
  const Feedforward f(runs, c);
  const Lanes commanded = load(c.commanded), applied = load(c.applied), integral = load(pid.integral);
  // The integrator holds while the error would wind it further into a saturated actuator.
  const Lanes one(1.0);
  const Lanes winding_up =
      (one - equal_as_one(commanded, applied)) * equal_as_one(sign(f.e), sign(commanded - applied));
  const Lanes next = select_where(winding_up, integral, integral + ts * f.e);
  const Lanes integral_force = load(pid.ki) * next;
  store(next, pid.integral);
  store(integral_force, pid.integral_force);
  store(f.force + load(pid.kp) * f.e + load(pid.kd) * f.de + integral_force, pid.force);
}

void rtsm_law(std::size_t runs, const ChannelLanes& c, RtsmLanes& law, double ts) {
  const Lanes zero(0.0), one(1.0);
  const Lanes lam1 = load(law.lam1), lam2 = load(law.lam2), g1 = load(law.g1), g2 = load(law.g2),
              lam = load(law.lam), v_ratio = load(law.v_ratio), beta = load(law.beta);
  const Lanes yp = load(c.yp), yv = load(c.yv), ya = load(c.ya), ra = load(c.ra);
  const Lanes commanded = load(c.commanded), applied = load(c.applied), mass = load(c.mass);
  const Lanes sigma_integral = load(law.sigma_integral), switching_force = load(law.switching_force);

  const Lanes e = load(c.rp) - yp;
  const Lanes de = load(c.rv) - yv;
  const Lanes dde = ra - ya;
  const Lanes surface_terms = lam2 * signed_power(runs, de, g2) + lam1 * signed_power(runs, e, g1);
  const Lanes sigma = dde + surface_terms;
  const Lanes s = sigma + lam * sigma_integral;
  const Lanes abs_s = abs(s);
  // The baseline has no proportional gains: its lanes skip their power.
  const Lanes abs_s_beta =
      law.any_proposed ? select_where(load(law.proposed), pow(runs, abs_s, beta), zero) : zero;

  // |q^(j)| for j = 0..3 with |q^(0)| := 1.
  const std::array<Lanes, 4> magnitude = {one, abs(yp), abs(yv), abs(ya)};
  Lanes gain_sum = zero;  // sum_j a_j |q^(j)|
  std::array<Lanes, 4> integral_gain;
  for (std::size_t j = 0; j < 4; ++j) {
    integral_gain[j] = load(law.integral_gain[j]);
    const Lanes a_j = integral_gain[j] + load(law.eta_p_inv[j]) * magnitude[j] * abs_s_beta;
    store(a_j, law.adaptive_gain[j]);
    gain_sum = gain_sum + a_j * magnitude[j];
  }
  store(mass * (ra + surface_terms + lam * sigma_integral) + Friction(runs, c.friction).force(yv) +
            switching_force,
        law.force);
  store(s, law.s);
  store(sigma, law.sigma);
  store(switching_force, law.switching_signal);

  // Integrator steps, each skipped while it would wind further into a saturated actuator.
  const Lanes clipped_side = sign(commanded - applied);
  const Lanes saturated = one - equal_as_one(commanded, applied);
  const Lanes sigma_rate = signed_power(runs, sigma, v_ratio);
  const Lanes switching_rate = mass * gain_sum * sign(s);
  const Lanes keep_sigma = one - saturated * equal_as_one(sign(sigma_rate), clipped_side);
  const Lanes keep_switching = one - saturated * equal_as_one(sign(switching_rate), clipped_side);
  store(sigma_integral + keep_sigma * ts * sigma_rate, law.sigma_integral);
  store(switching_force + keep_switching * ts * switching_rate, law.switching_force);
  for (std::size_t j = 0; j < 4; ++j) {
    store(integral_gain[j] + (one - saturated) * ts * load(law.eta_i_inv[j]) * magnitude[j] * abs_s,
          law.integral_gain[j]);
  }
}

void lane_maths(LaneFunction function, const LaneValues& x, const LaneValues& y, LaneValues& out) {
  const Lanes a = load(x), b = load(y);
  switch (function) {
    case LaneFunction::kPow: return store(pow(kMaxLanes, a, b), out);
    case LaneFunction::kTanh: return store(tanh(kMaxLanes, a), out);
    case LaneFunction::kSignedPower: return store(signed_power(kMaxLanes, a, b), out);
    case LaneFunction::kSign: return store(sign(a), out);
  }
}

}  // namespace feedtune::FEEDTUNE_LANES_ISA
