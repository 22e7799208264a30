#pragma once
// Forward sensitivities of the gantry's RK4 simulation for the simulation error's Jacobian.
//
// Autodiff through gantry_rk4_step with Jets of the segment state and the parameters carries
// every derivative through every operation of the dynamics (and copies Jet temporaries all the
// way). The same derivatives follow from the variational equations: with the acceleration's
// partials A = d q'' / d(q, q') and B = d q'' / d theta at a stage, the sensitivity to
// z = (start state, theta) moves as d/dt [dq; dq'] = [dq'; A [dq; dq'] + B dtheta/dz]. RK4 applied
// to the state together with its sensitivity is exactly the derivative of RK4 applied to the state
// (the same stages, differentiated), so this is autodiff's Jacobian to round-off; the state
// itself comes from the shared dynamics (gantry_dynamics.h) through the one RK4 (core/rk4.h),
// the same operations as gantry_rk4_step<double>. A and B are written out by hand below in
// plain doubles from the model of gantry_dynamics.h (gantry_identification_test checks them
// against autodiff of gantry_rk4_step and against central differences).

#include "core/rk4.h"
#include "identification/gantry_identify.h"
#include "plant/gantry_dynamics.h"

#include <ceres/jet.h>
#include <Eigen/Core>

#include <cmath>

namespace feedtune {

/// N for ceres::Jet<double, N>, 0 for any other scalar.
template <typename T>
inline constexpr int kJetDimension = 0;
template <int N>
inline constexpr int kJetDimension<ceres::Jet<double, N>> = N;

/// gantry_acceleration (motor force held, no disturbance, every term) and its partials.
template <int P>
struct GantryAccelerationPartials {
  Eigen::Vector3d qdd;                     ///< q''
  Eigen::Matrix<double, 3, 6> state;       ///< d q'' / d(q, q')
  Eigen::Matrix<double, 3, P> parameters;  ///< d q'' / d theta, the first P parameters
};

/// q'' at (q, q') for motor forces `force` [N] on the plant p, with its partials with respect to
/// the state and to the first P parameters of theta (GantryParameterIndex order, the flexure
/// entries the sums k_tau1 + k_tau2 and mu_tau1 + mu_tau2 that gantry_parameters_with splits in
/// halves; P = 0: none, 8: friction and flexure, 12: with the masses). q'' is computed by the
/// shared dynamics, bit for bit as gantry_acceleration<double>(p, q, qd, force, 0).
template <int P>
GantryAccelerationPartials<P> gantry_acceleration_partials(const GantryParameters& p,
                                                           const Eigen::Vector3d& q,
                                                           const Eigen::Vector3d& qd,
                                                           const Eigen::Vector3d& force) {
  static_assert(P == 0 || P == kGantryFrictionParameters || P == kGantryMaxParameters);
  using Eigen::Matrix3d;
  using Eigen::Vector3d;
  GantryAccelerationPartials<P> out;
  // The same steps as the five-argument gantry_acceleration, keeping what the partials reuse.
  const double c = std::cos(q[1]), s = std::sin(q[1]);
  const GantryInertia<double> g = gantry_inertia<double>(p, q, c, s);
  const Matrix3d jac = gantry_jacobian<double>(p, q, c, s);
  const Vector3d xd = jac * qd;
  const Vector3d cf = force - gantry_carriage_friction<double>(p, xd);
  out.qdd = gantry_acceleration<double>(p, q, qd, g, jac, cf, Vector3d::Zero());
  const Vector3d& a = out.qdd;

  const double x = q[0], th = q[1], y = q[2];
  const double u0 = qd[0], u1 = qd[1], u2 = qd[2];
  const double half = p.l_ca / 2.0;
  const double vs = p.friction_velocity_scale;
  const Vector3d t(std::tanh(xd[0] / vs), std::tanh(xd[1] / vs), std::tanh(xd[2] / vs));
  // d friction_i / d x'_i: viscous plus the tanh's slope.
  const Vector3d slope(p.mu_k1 + p.coulomb1 * (1.0 - t[0] * t[0]) / vs,
                       p.mu_k2 + p.coulomb2 * (1.0 - t[1] * t[1]) / vs,
                       p.mu_ky + p.coulomb_y * (1.0 - t[2] * t[2]) / vs);

  // M q'' = r(q, q', theta), so d q'' = M^-1 (d r - (d M) q''): R holds d r - (d M) q'' per
  // column (q, q', theta).
  Eigen::Matrix<double, 3, 6 + P> r;

  // Actuation J^T cf with cf = F - f(J q'): d/dq' = -J^T G J (G the friction slopes),
  // d/dq_k = (dJ/dq_k)^T cf - J^T G (dJ/dq_k) q'. J depends on Theta and Y only.
  const Matrix3d jtg = jac.transpose() * slope.asDiagonal();
  r.template middleCols<3>(3) = -jtg * jac;
  const Vector3d djth_qd(-half * s * u1, half * s * u1, -y * c * u1 - s * u2);
  const Vector3d djth_cf(0.0, -half * s * cf[0] + half * s * cf[1] - y * c * cf[2], -s * cf[2]);
  r.col(0).setZero();
  r.col(1) = djth_cf - jtg * djth_qd;
  r.col(2) = Vector3d(0.0, -s * cf[2], 0.0) - jtg.col(2) * (-s * u1);

  // Coriolis c(q, q') of gantry_coriolis is linear in the six entries kappa of dM/dq it uses
  // (a = dM/dX(1,1), b1 = dM/dTheta(0,1), e1 = dM/dTheta(0,2), d1 = dM/dTheta(1,1),
  // b2 = dM/dY(0,1), d2 = dM/dY(1,1)) and quadratic in q': c = sum kappa k_kappa(q').
  const double ka = g.dm[0](1, 1), b1 = g.dm[1](0, 1), e1 = g.dm[1](0, 2), d1 = g.dm[1](1, 1);
  const double b2 = g.dm[2](0, 1), d2 = g.dm[2](1, 1);
  const double u11 = u1 * u1, u01 = u0 * u1, u02 = u0 * u2, u12 = u1 * u2;
  const Vector3d k_a(-0.5 * u11, u01, 0.0);
  const Vector3d k_b1(u11, 0.0, 0.0);
  const Vector3d k_e1(u12, -u02, u01);
  const Vector3d k_d1(0.0, 0.5 * u11, 0.0);
  const Vector3d k_b2(u12, u02, -u01);
  const Vector3d k_d2(0.0, u12, -0.5 * u11);
  // d c / d q'.
  Matrix3d dc_dqd;
  dc_dqd.col(0) << 0.0, ka * u1 + (b2 - e1) * u2, (e1 - b2) * u1;
  dc_dqd.col(1) << 2.0 * b1 * u1 + (b2 + e1) * u2 - ka * u1, ka * u0 + d1 * u1 + d2 * u2,
      (e1 - b2) * u0 - d2 * u1;
  dc_dqd.col(2) << (b2 + e1) * u1, (b2 - e1) * u0 + d2 * u1, 0.0;
  // d c / d q through d kappa / d q (the second derivatives of M). gantry_inertia's
  // a = m_e / 6 (|X| + L_e / 2) sgn X has slope m_e / 6 except at X = 0, where autodiff
  // differentiates |X| alone and sgn X = 0 makes it 0.
  const double da_dx = x != 0.0 ? p.m_e / 6.0 : 0.0;
  const double db1_dth = -half * (p.m1 - p.m2) * c + p.m_e * y * c;
  const double db1_dy = p.m_e * s;
  const double de1_dth = p.m_e * s;
  const double dd1_dth = -2.0 * half * half * (p.m1 + p.m2) * (c * c - s * s);
  const double db2_dth = p.m_e * s;
  const double dd2_dy = 4.0 * p.m_e;
  r.col(0) -= k_a * da_dx;
  r.col(1) -= k_b1 * db1_dth + k_e1 * de1_dth + k_d1 * dd1_dth + k_b2 * db2_dth;
  r.col(2) -= k_b1 * db1_dy + k_d2 * dd2_dy;
  r.template middleCols<3>(3) -= dc_dqd;
  for (int k = 0; k < 3; ++k) r.col(k) -= g.dm[k] * a;
  // Flexure: r_1 -= (mu_tau1 + mu_tau2) Theta' + (k_tau1 + k_tau2) Theta.
  const double k_tau = p.k_tau1 + p.k_tau2, mu_tau = p.mu_tau1 + p.mu_tau2;
  r(1, 1) -= k_tau;
  r(1, 4) -= mu_tau;

  if constexpr (P > 0) {
    // Friction: r = J^T (F - f), f_i = mu_i x'_i + L_i tanh(x'_i / v_s).
    for (int i = 0; i < 3; ++i) {
      r.col(6 + kGantryViscous1 + i) = -xd[i] * jac.row(i).transpose();
      r.col(6 + kGantryCoulomb1 + i) = -t[i] * jac.row(i).transpose();
    }
    r.col(6 + kGantryFlexureStiffness) = Vector3d(0.0, -th, 0.0);
    r.col(6 + kGantryFlexureDamping) = Vector3d(0.0, -u1, 0.0);
  }
  if constexpr (P > kGantryMass1) {
    // M and kappa are linear in each mass: d r / d m = -(dM/dm q'' + d c / d m).
    const double hc = half * c, hs = half * s, h2c2 = half * half * c * c;
    const double dd1_dm = -2.0 * half * half * c * s;  // d1 per unit of m1 + m2
    const double ex = std::abs(x) + p.l_e / 2.0;
    const double sgn_x = x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
    const double m22_e = (ex * ex + p.l_e * p.l_e) / 12.0 + 2.0 * y * y;
    r.col(6 + kGantryMass1) =
        -(Vector3d(a[0] + hc * a[1], hc * a[0] + h2c2 * a[1], 0.0) + k_b1 * -hs + k_d1 * dd1_dm);
    r.col(6 + kGantryMass2) =
        -(Vector3d(a[0] - hc * a[1], -hc * a[0] + h2c2 * a[1], 0.0) + k_b1 * hs + k_d1 * dd1_dm);
    r.col(6 + kGantryMassCrossArm) =
        -Vector3d(a[0], (p.l_ca * p.l_ca + p.w_ca * p.w_ca) / 12.0 * a[1], 0.0);
    r.col(6 + kGantryMassEndEffector) =
        -(Vector3d(a[0] - y * c * a[1] - s * a[2], -y * c * a[0] + m22_e * a[1], -s * a[0] + a[2]) +
          k_a * (ex * sgn_x / 6.0) + k_b1 * (y * s) + (k_e1 + k_b2) * -c + k_d2 * (4.0 * y));
  }

  // M^-1 once, then every column: gantry_inertia_solve's elimination (M(1,2) = 0, Schur
  // complement on the first row) applied to the unit vectors.
  const double u = g.m(0, 1) / g.m(1, 1), v = g.m(0, 2) / g.m(2, 2);
  const double schur = 1.0 / (g.m(0, 0) - u * g.m(0, 1) - v * g.m(0, 2));
  Matrix3d inverse;
  inverse << schur, -u * schur, -v * schur,                        //
      -u * schur, 1.0 / g.m(1, 1) + u * u * schur, u * v * schur,  //
      -v * schur, u * v * schur, 1.0 / g.m(2, 2) + v * v * schur;
  out.state = inverse.lazyProduct(r.template leftCols<6>());
  if constexpr (P > 0) out.parameters = inverse.lazyProduct(r.template rightCols<P>());
  return out;
}

/// The gantry's motion state with its sensitivity to the directions z = (q, q' at the start of
/// the simulation, the first P parameters of theta).
template <int P>
struct GantrySensitiveMotion {
  GantryMotion<double> x;
  Eigen::Matrix<double, 6, 6 + P> dx;  ///< d(q, q')/dz, rows q then q'
  friend GantrySensitiveMotion operator+(const GantrySensitiveMotion& a,
                                         const GantrySensitiveMotion& b) {
    return {a.x + b.x, a.dx + b.dx};
  }
  friend GantrySensitiveMotion operator*(double h, const GantrySensitiveMotion& k) {
    return {h * k.x, h * k.dx};
  }
};

/// One RK4 step of length h of gantry_rk4_step<double> (the same state, bit for bit) carrying
/// the sensitivity m.dx (start it at [I 0]).
template <int P>
void gantry_rk4_step_sensitivity(const GantryParameters& p, GantrySensitiveMotion<P>& m,
                                 const Eigen::Vector3d& force, double h) {
  const auto rate = [&](double, const GantrySensitiveMotion<P>& z) {
    const GantryAccelerationPartials<P> d =
        gantry_acceleration_partials<P>(p, z.x.q, z.x.qd, force);
    GantrySensitiveMotion<P> k{{z.x.qd, d.qdd}, {}};
    k.dx.template topRows<3>() = z.dx.template bottomRows<3>();
    k.dx.template bottomRows<3>() = d.state.lazyProduct(z.dx);
    if constexpr (P > 0) k.dx.template bottomRightCorner<3, P>() += d.parameters;
    return k;
  };
  m = rk4_step(rate, 0.0, m, h);
}

}  // namespace feedtune
