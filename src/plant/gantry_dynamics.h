#pragma once
// Flexure-linked biaxial gantry (paper 001), generalised coordinates q = [X, Theta, Y]:
// X the cross-arm position, Theta its yaw, Y the end-effector position along the cross-arm.
//
//     M(q) q'' + c(q, q') + D(q) q' + K q + f_c(q, q') = J(q)^T F
//
// M is paper 001's Appendix A inertia matrix. The Coriolis/centripetal vector c is derived
// from M (c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) q'_j q'_k), not copied from Appendix A,
// whose P is not consistent with M. Dissipation and actuation go through the carriage
// kinematics x = [x1, x2, xy] with x1,2 = X +- (L_ca/2) sin Theta and xy = Y cos Theta
// (Y = xy sec Theta, paper eq. (2)); J = dx/dq. So carriage viscous friction gives
// D = J^T diag(mu_k) J + diag(0, mu_tau1 + mu_tau2, 0), carriage Coulomb friction
// J^T [L_i tanh(x_i' / v_s)], and motor forces F = [F1, F2, Fy] the generalised forces J^T F
// (virtual work; the paper's T_f in eq. (5) differs from J^T in its Theta-Y terms and is not
// used). K = diag(0, k_tau1 + k_tau2, 0).
//
// Parameters: paper 001 publishes none; the defaults below are assumptions of a desktop-sized
// gantry (results/paper001_reproduction.md, "Setup"). Templated on the scalar type like the
// feed drive. identification/gantry_sensitivity.h differentiates this model by hand for the
// simulation error's Jacobian: a change here must go there too (GantrySegmentSensitivity fails
// until it does).

#include "core/rk4.h"

#include <Eigen/Core>

#include <cmath>

namespace feedtune {

template <typename T>
struct GantryParametersT {
  T m1{4.0};            ///< carriage x1 mass [kg]
  T m2{4.0};            ///< carriage x2 mass [kg]
  T m_ca{6.0};          ///< cross-arm mass [kg]
  T l_ca{0.60};         ///< cross-arm length L_ca [m]
  T w_ca{0.08};         ///< cross-arm width W_ca [m]
  T m_e{3.0};           ///< end-effector mass [kg]
  T l_e{0.12};          ///< end-effector side L_e [m]
  T k_tau1{1.5e4};      ///< flexure 1 stiffness [N m/rad]
  T k_tau2{1.5e4};      ///< flexure 2 stiffness [N m/rad]
  T mu_tau1{5.0};       ///< flexure 1 damping [N m s/rad]
  T mu_tau2{5.0};       ///< flexure 2 damping [N m s/rad]
  T mu_k1{10.0};        ///< carriage x1 viscous friction [N s/m]
  T mu_k2{10.0};        ///< carriage x2 viscous friction [N s/m]
  T mu_ky{10.0};        ///< carriage y viscous friction [N s/m]
  T coulomb1{1.5};      ///< carriage x1 Coulomb friction [N]
  T coulomb2{1.5};      ///< carriage x2 Coulomb friction [N]
  T coulomb_y{1.5};     ///< carriage y Coulomb friction [N]
  double friction_velocity_scale = 1e-5;  ///< v_s of tanh friction [m/s]
};
using GantryParameters = GantryParametersT<double>;

template <typename T>
using Vector3T = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Matrix3T = Eigen::Matrix<T, 3, 3>;

/// Appendix A's inertia matrix M(q) and its partial derivatives dM/dq_k.
template <typename T>
struct GantryInertia {
  Matrix3T<T> m;
  Matrix3T<T> dm[3];
};

/// With c = cos Theta and s = sin Theta given by a caller that has them.
template <typename T>
GantryInertia<T> gantry_inertia(const GantryParametersT<T>& p, const Vector3T<T>& q, const T& c,
                                const T& s) {
  using std::abs;
  const T x = q[0], y = q[2];
  const T half = p.l_ca / T(2);
  const T abs_x = abs(x);
  const T sgn_x = T(x > T(0) ? 1.0 : (x < T(0) ? -1.0 : 0.0));
  // J_e and J_ca as printed in Appendix A (J_e's |X| dependence included, literally).
  const T je = p.m_e / T(12) * ((abs_x + p.l_e / T(2)) * (abs_x + p.l_e / T(2)) + p.l_e * p.l_e) + p.m_e * y * y;
  const T jca = p.m_ca / T(12) * (p.l_ca * p.l_ca + p.w_ca * p.w_ca);
  GantryInertia<T> g;
  const T m11 = p.m_e + p.m_ca + p.m1 + p.m2;
  const T m12 = half * (p.m1 - p.m2) * c - p.m_e * y * c;
  const T m13 = -p.m_e * s;
  const T m22 = je + jca + p.m_e * y * y + half * half * (p.m1 + p.m2) * c * c;
  g.m << m11, m12, m13, m12, m22, T(0), m13, T(0), p.m_e;
  // d/dX: only J_e.
  g.dm[0].setZero();
  g.dm[0](1, 1) = p.m_e / T(6) * (abs_x + p.l_e / T(2)) * sgn_x;
  // d/dTheta.
  g.dm[1].setZero();
  const T dm12_dth = -half * (p.m1 - p.m2) * s + p.m_e * y * s;
  g.dm[1](0, 1) = g.dm[1](1, 0) = dm12_dth;
  g.dm[1](0, 2) = g.dm[1](2, 0) = -p.m_e * c;
  g.dm[1](1, 1) = -T(2) * half * half * (p.m1 + p.m2) * c * s;
  // d/dY.
  g.dm[2].setZero();
  g.dm[2](0, 1) = g.dm[2](1, 0) = -p.m_e * c;
  g.dm[2](1, 1) = T(4) * p.m_e * y;
  return g;
}

template <typename T>
GantryInertia<T> gantry_inertia(const GantryParametersT<T>& p, const Vector3T<T>& q) {
  using std::cos;
  using std::sin;
  return gantry_inertia(p, q, T(cos(q[1])), T(sin(q[1])));
}

/// Carriage positions x = [x1, x2, xy] of q.
template <typename T>
Vector3T<T> gantry_carriages(const GantryParametersT<T>& p, const Vector3T<T>& q) {
  using std::cos;
  using std::sin;
  const T half = p.l_ca / T(2);
  return Vector3T<T>(q[0] + half * sin(q[1]), q[0] - half * sin(q[1]), q[2] * cos(q[1]));
}

/// q of carriage positions x (inverse of gantry_carriages, paper eq. (2) without the
/// small-angle step: Theta = asin((x1 - x2) / L_ca)).
template <typename T>
Vector3T<T> gantry_coordinates(const GantryParametersT<T>& p, const Vector3T<T>& x) {
  using std::asin;
  using std::cos;
  const T th = asin((x[0] - x[1]) / p.l_ca);
  return Vector3T<T>((x[0] + x[1]) / T(2), th, x[2] / cos(th));
}

/// J = dx/dq, with c = cos Theta and s = sin Theta given by a caller that has them.
template <typename T>
Matrix3T<T> gantry_jacobian(const GantryParametersT<T>& p, const Vector3T<T>& q, const T& c,
                            const T& s) {
  const T half = p.l_ca / T(2);
  Matrix3T<T> j;
  j << T(1), half * c, T(0), T(1), -half * c, T(0), T(0), -q[2] * s, c;
  return j;
}

/// J = dx/dq.
template <typename T>
Matrix3T<T> gantry_jacobian(const GantryParametersT<T>& p, const Vector3T<T>& q) {
  using std::cos;
  using std::sin;
  return gantry_jacobian(p, q, T(cos(q[1])), T(sin(q[1])));
}

/// Switches for the energy-conservation test: each term can be dropped.
struct GantryTerms {
  bool damping = true;
  bool friction = true;
  bool stiffness = true;
};

/// Coriolis and centripetal vector c(q, q') of an inertia g = gantry_inertia(p, q):
/// c_i = sum_jk (dM_ij/dq_k - 1/2 dM_jk/dq_i) q'_j q'_k, written out over the entries of dM/dq
/// that gantry_inertia sets (dM/dX: (1,1); dM/dTheta: (0,1), (0,2), (1,1); dM/dY: (0,1), (1,1);
/// symmetric): c = Mdot q' - 1/2 [q'^T dM/dq_i q']_i with Mdot = sum_k dM/dq_k q'_k. A fifth of
/// the operations of the triple sum, which matters for autodiff through the simulation
/// (gantry_plant_test checks it against the sum).
template <typename T>
Vector3T<T> gantry_coriolis(const GantryInertia<T>& g, const Vector3T<T>& qd) {
  const T& a = g.dm[0](1, 1);
  const T& b1 = g.dm[1](0, 1);
  const T& e1 = g.dm[1](0, 2);
  const T& d1 = g.dm[1](1, 1);
  const T& b2 = g.dm[2](0, 1);
  const T& d2 = g.dm[2](1, 1);
  const T mdot01 = b1 * qd[1] + b2 * qd[2];
  const T mdot02 = e1 * qd[1];
  const T mdot11 = a * qd[0] + d1 * qd[1] + d2 * qd[2];
  const T half_qd1_squared = T(0.5) * qd[1] * qd[1];
  return Vector3T<T>(mdot01 * qd[1] + mdot02 * qd[2] - a * half_qd1_squared,
                     mdot01 * qd[0] + mdot11 * qd[1] - ((b1 * qd[1] + e1 * qd[2]) * qd[0] + d1 * half_qd1_squared),
                     mdot02 * qd[0] - (b2 * qd[0] * qd[1] + d2 * half_qd1_squared));
}

/// Solves M(q) a = r for Appendix A's inertia, whose (1,2) entry is zero: the two lower rows give
/// a_1, a_2 in terms of a_0, the first row then a_0 (a Schur complement; M is positive definite,
/// so every pivot is > 0). Cheaper than a pivoting LDLT, and free of its comparisons for Jets.
template <typename T>
Vector3T<T> gantry_inertia_solve(const Matrix3T<T>& m, const Vector3T<T>& r) {
  const T u = m(0, 1) / m(1, 1), v = m(0, 2) / m(2, 2);
  const T a0 = (r[0] - u * r[1] - v * r[2]) / (m(0, 0) - u * m(0, 1) - v * m(0, 2));
  return Vector3T<T>(a0, (r[1] - m(0, 1) * a0) / m(1, 1), (r[2] - m(0, 2) * a0) / m(2, 2));
}

/// Carriage viscous friction forces mu_k xd [N] at carriage velocities xd.
template <typename T>
Vector3T<T> gantry_carriage_viscous(const GantryParametersT<T>& p, const Vector3T<T>& xd) {
  return Vector3T<T>(p.mu_k1 * xd[0], p.mu_k2 * xd[1], p.mu_ky * xd[2]);
}

/// Carriage Coulomb friction forces L tanh(xd / v_s) [N] at carriage velocities xd.
template <typename T>
Vector3T<T> gantry_carriage_coulomb(const GantryParametersT<T>& p, const Vector3T<T>& xd) {
  using std::tanh;
  const T vs = T(p.friction_velocity_scale);
  return Vector3T<T>(p.coulomb1 * tanh(xd[0] / vs), p.coulomb2 * tanh(xd[1] / vs),
                     p.coulomb_y * tanh(xd[2] / vs));
}

/// Carriage friction forces [N] at carriage velocities xd: viscous plus Coulomb, each as
/// `terms` selects.
template <typename T>
Vector3T<T> gantry_carriage_friction(const GantryParametersT<T>& p, const Vector3T<T>& xd,
                                     const GantryTerms& terms = {}) {
  Vector3T<T> f = Vector3T<T>::Zero();
  if (terms.damping) f += gantry_carriage_viscous(p, xd);
  if (terms.friction) f += gantry_carriage_coulomb(p, xd);
  return f;
}

/// q'' of the gantry at (q, qd) with inertia g = gantry_inertia(p, q) and Jacobian
/// jac = gantry_jacobian(p, q), for the net carriage forces `carriage_force` (motor minus
/// friction minus disturbance) [N] and generalised forces h [N, N m, N] added on the left.
template <typename T>
Vector3T<T> gantry_acceleration(const GantryParametersT<T>& p, const Vector3T<T>& q,
                                const Vector3T<T>& qd, const GantryInertia<T>& g,
                                const Matrix3T<T>& jac, const Vector3T<T>& carriage_force,
                                const Vector3T<T>& h, const GantryTerms& terms = {}) {
  Vector3T<T> rhs = jac.transpose() * carriage_force - gantry_coriolis(g, qd) - h;
  if (terms.damping) rhs[1] -= (p.mu_tau1 + p.mu_tau2) * qd[1];
  if (terms.stiffness) rhs[1] -= (p.k_tau1 + p.k_tau2) * q[1];
  return gantry_inertia_solve(g.m, rhs);
}

/// q'' of the gantry for carriage motor forces F = [F1, F2, Fy] [N] and generalised
/// disturbance forces h [N, N m, N] (added on the left like the paper's h).
template <typename T>
Vector3T<T> gantry_acceleration(const GantryParametersT<T>& p, const Vector3T<T>& q, const Vector3T<T>& qd,
                                const Vector3T<T>& force, const Vector3T<T>& h, const GantryTerms& terms = {}) {
  using std::cos;
  using std::sin;
  const T c = cos(q[1]), s = sin(q[1]);  // once for both (the simulation's hot path)
  const GantryInertia<T> g = gantry_inertia(p, q, c, s);
  const Matrix3T<T> jac = gantry_jacobian(p, q, c, s);
  const Vector3T<T> xd = jac * qd;
  return gantry_acceleration(p, q, qd, g, jac, Vector3T<T>(force - gantry_carriage_friction(p, xd, terms)), h,
                             terms);
}

/// Inverse dynamics: the motor forces F = [F1, F2, Fy] [N] that give the acceleration qdd at
/// (q, qd) with generalised disturbance h, from J^T F = M q'' + c + D_tau q' + K q + h +
/// J^T f(x'):  F = J^-T (M q'' + c + D_tau q' + K q + h) + f(x'), where D_tau q' and K q act on
/// Theta only and f is the carriage friction. J^T is inverted in closed form (it is
/// invertible while cos Theta != 0): a torque tau on Theta is +-tau / (L_ca cos Theta) on the
/// two X carriages. Linear in every friction, flexure and mass parameter (identification's
/// equation error).
template <typename T>
Vector3T<T> gantry_motor_forces(const GantryParametersT<T>& p, const Vector3T<T>& q, const Vector3T<T>& qd,
                                const Vector3T<T>& qdd, const Vector3T<T>& h, const GantryTerms& terms = {}) {
  using std::cos;
  using std::sin;
  const GantryInertia<T> g = gantry_inertia(p, q);
  Vector3T<T> generalised = g.m * qdd + gantry_coriolis(g, qd) + h;
  if (terms.damping) generalised[1] += (p.mu_tau1 + p.mu_tau2) * qd[1];
  if (terms.stiffness) generalised[1] += (p.k_tau1 + p.k_tau2) * q[1];
  // Solve J^T w = generalised: rows [1 1 0], [L/2 c, -L/2 c, -Y s], [0 0 c].
  const T c = cos(q[1]), s = sin(q[1]);
  const T wy = generalised[2] / c;
  const T difference = (generalised[1] + q[2] * s * wy) / (p.l_ca / T(2) * c);
  const Vector3T<T> w((generalised[0] + difference) / T(2), (generalised[0] - difference) / T(2), wy);
  return w + gantry_carriage_friction(p, Vector3T<T>(gantry_jacobian(p, q) * qd), terms);
}

/// The gantry's motion state (q, q'), a vector space for the one RK4 step (core/rk4.h).
template <typename T>
struct GantryMotion {
  Vector3T<T> q, qd;
  friend GantryMotion operator+(const GantryMotion& a, const GantryMotion& b) {
    return {a.q + b.q, a.qd + b.qd};
  }
  friend GantryMotion operator*(double h, const GantryMotion& k) { return {h * k.q, h * k.qd}; }
};

/// One RK4 step of length h of the state (q, q') with the motor force held and no
/// disturbance, shared with identification so that both integrate the same dynamics.
template <typename T>
void gantry_rk4_step(const GantryParametersT<T>& p, Vector3T<T>& q, Vector3T<T>& qd, const Vector3T<T>& force,
                     double h, const GantryTerms& terms = {}) {
  const Vector3T<T> zero = Vector3T<T>::Zero();
  const auto rate = [&](double, const GantryMotion<T>& x) {
    return GantryMotion<T>{x.qd, gantry_acceleration<T>(p, x.q, x.qd, force, zero, terms)};
  };
  const GantryMotion<T> next = rk4_step(rate, 0.0, GantryMotion<T>{q, qd}, h);
  q = next.q;
  qd = next.qd;
}

/// Kinetic plus flexure potential energy [J].
template <typename T>
T gantry_energy(const GantryParametersT<T>& p, const Vector3T<T>& q, const Vector3T<T>& qd) {
  const GantryInertia<T> g = gantry_inertia(p, q);
  return T(0.5) * qd.dot(g.m * qd) + T(0.5) * (p.k_tau1 + p.k_tau2) * q[1] * q[1];
}

/// End-effector position in the plane [m]: along the yawed cross-arm from its centre.
template <typename T>
Eigen::Matrix<T, 2, 1> gantry_end_effector(const Vector3T<T>& q) {
  using std::cos;
  using std::sin;
  return Eigen::Matrix<T, 2, 1>(q[0] - q[2] * sin(q[1]), q[2] * cos(q[1]));
}

}  // namespace feedtune
