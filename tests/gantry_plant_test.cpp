// Gantry plant physics: energy conservation, inertia SPD, dM/dq, yaw mode, actuation symmetry;
// the written-out Coriolis vector and inertia solve, inverse dynamics, autodiff of the RK4 step.

#include "plant/gantry_dynamics.h"

#include <ceres/jet.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace feedtune {
namespace {

using Vec3 = Eigen::Vector3d;

struct State {
  Vec3 q, qd;
};

State step(const GantryParameters& p, const State& x, const Vec3& force, double h, const GantryTerms& terms) {
  const auto f = [&](const State& s) {
    return State{s.qd, gantry_acceleration<double>(p, s.q, s.qd, force, Vec3::Zero(), terms)};
  };
  const auto add = [](const State& a, double k, const State& b) { return State{a.q + k * b.q, a.qd + k * b.qd}; };
  const State k1 = f(x), k2 = f(add(x, 0.5 * h, k1)), k3 = f(add(x, 0.5 * h, k2)), k4 = f(add(x, h, k3));
  return State{x.q + h / 6.0 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q), x.qd + h / 6.0 * (k1.qd + 2 * k2.qd + 2 * k3.qd + k4.qd)};
}

TEST(GantryPlant, EnergyIsConservedWithoutDampingFrictionOrInput) {
  // Coriolis terms derived from M make the undamped, unforced gantry conservative; RK4 at
  // 20 us conserves the kinetic + flexure energy to its truncation error.
  constexpr double kRelativeDrift = 1e-9;
  const GantryParameters p;
  const GantryTerms conservative{false, false, true};
  State x{Vec3(0.05, 0.002, 0.1), Vec3(0.2, 0.05, -0.3)};
  const double e0 = gantry_energy<double>(p, x.q, x.qd);
  double worst = 0.0;
  for (int k = 0; k < 25000; ++k) {  // 0.5 s
    x = step(p, x, Vec3::Zero(), 2e-5, conservative);
    worst = std::max(worst, std::abs(gantry_energy<double>(p, x.q, x.qd) - e0));
  }
  EXPECT_LT(worst / e0, kRelativeDrift);
  // Damping does dissipate.
  State y{Vec3(0.05, 0.002, 0.1), Vec3(0.2, 0.05, -0.3)};
  for (int k = 0; k < 25000; ++k) y = step(p, y, Vec3::Zero(), 2e-5, GantryTerms{});
  EXPECT_LT(gantry_energy<double>(p, y.q, y.qd), 0.9 * e0);
}

TEST(GantryPlant, InertiaIsSymmetricPositiveDefiniteOverTheWorkspace) {
  const GantryParameters p;
  for (double x = -0.15; x <= 0.15; x += 0.05) {
    for (double th = -0.02; th <= 0.02; th += 0.01) {
      for (double y = -0.25; y <= 0.25; y += 0.05) {
        const Eigen::Matrix3d m = gantry_inertia<double>(p, Vec3(x, th, y)).m;
        EXPECT_LT((m - m.transpose()).norm(), 1e-15);
        const double min_eig = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m).eigenvalues().minCoeff();
        EXPECT_GT(min_eig, 0.0) << x << " " << th << " " << y;
      }
    }
  }
}

TEST(GantryPlant, InertiaDerivativesMatchFiniteDifferences) {
  const GantryParameters p;
  const Vec3 q(0.03, 0.004, -0.12);
  const GantryInertia<double> g = gantry_inertia<double>(p, q);
  for (int k = 0; k < 3; ++k) {
    Vec3 dq = Vec3::Zero();
    dq[k] = 1e-7;
    const Eigen::Matrix3d fd = (gantry_inertia<double>(p, q + dq).m - gantry_inertia<double>(p, q - dq).m) / 2e-7;
    EXPECT_LT((fd - g.dm[k]).norm(), 1e-6) << "dM/dq" << k;
  }
}

TEST(GantryPlant, YawModeMatchesLinearisedModel) {
  // Small free yaw oscillation about rest at Y = 0.1 m (X-Theta coupled through m12):
  // frequency from the generalised eigenproblem K v = w^2 M(q0) v against the period
  // measured from zero crossings of the simulated, undamped motion.
  constexpr double kRelativeTolerance = 2e-3;
  const GantryParameters p;
  const Vec3 q0(0.02, 0.0, 0.1);
  const Eigen::Matrix3d m = gantry_inertia<double>(p, q0).m;
  Eigen::Matrix3d k = Eigen::Matrix3d::Zero();
  k(1, 1) = p.k_tau1 + p.k_tau2;
  const Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix3d> es(k, m);
  const double omega = std::sqrt(es.eigenvalues().maxCoeff());
  State x{q0 + Vec3(0.0, 1e-5, 0.0), Vec3::Zero()};
  const double h = 1e-6;
  std::vector<double> crossings;
  double previous = x.q[1];
  for (int i = 0; i < 200000 && crossings.size() < 9; ++i) {
    x = step(p, x, Vec3::Zero(), h, GantryTerms{false, false, true});
    if ((previous > 0) != (x.q[1] > 0)) crossings.push_back((i + 1) * h);
    previous = x.q[1];
  }
  ASSERT_GE(crossings.size(), 9u);
  const double period = (crossings[8] - crossings[0]) / 4.0;
  EXPECT_NEAR(2.0 * std::numbers::pi / period, omega, kRelativeTolerance * omega);
  // About 28 Hz with the assumed parameters: 3e4 N m/rad against ~0.95 kg m^2 of yaw inertia.
  EXPECT_NEAR(omega / (2 * std::numbers::pi), 28.1, 0.5);
}

TEST(GantryPlant, OppositeCommandsExciteYawOnlyEqualCommandsMoveXOnly) {
  const GantryParameters p;  // m1 = m2, so at Theta = 0, Y = 0 X and Theta decouple
  const Vec3 rest = Vec3::Zero();
  const Vec3 yaw = gantry_acceleration<double>(p, rest, rest, Vec3(10.0, -10.0, 0.0), rest, GantryTerms{});
  EXPECT_EQ(yaw[0], 0.0);
  EXPECT_GT(std::abs(yaw[1]), 0.0);
  EXPECT_EQ(yaw[2], 0.0);
  const Vec3 surge = gantry_acceleration<double>(p, rest, rest, Vec3(10.0, 10.0, 0.0), rest, GantryTerms{});
  EXPECT_GT(surge[0], 0.0);
  EXPECT_EQ(surge[1], 0.0);
  EXPECT_EQ(surge[2], 0.0);
  EXPECT_NEAR(surge[0], 20.0 / (p.m1 + p.m2 + p.m_ca + p.m_e), 1e-12);
}

TEST(GantryPlant, CarriageCoordinatesRoundTrip) {
  const GantryParameters p;
  const Vec3 q(0.031, -0.0042, 0.17);
  const Vec3 back = gantry_coordinates<double>(p, gantry_carriages<double>(p, q));
  EXPECT_LT((back - q).norm(), 1e-15);
  // J = dx/dq by central differences.
  const Eigen::Matrix3d j = gantry_jacobian<double>(p, q);
  for (int k = 0; k < 3; ++k) {
    Vec3 dq = Vec3::Zero();
    dq[k] = 1e-7;
    const Vec3 fd = (gantry_carriages<double>(p, q + dq) - gantry_carriages<double>(p, q - dq)) / 2e-7;
    EXPECT_LT((fd - j.col(k)).norm(), 1e-8);
  }
}


// The written-out Coriolis vector and the Schur-complement solve against their definitions (the
// triple sum over dM/dq and a pivoting LDLT), over the workspace and fast motions.
TEST(GantryPlant, CoriolisAndInertiaSolveMatchTheirDefinitions) {
  GantryParameters p;
  p.m2 = 4.5;  // m1 != m2: every entry of dM/dTheta in play
  for (double x : {-0.1, 0.0, 0.07}) {
    for (double th : {-0.01, 0.003}) {
      for (double y : {-0.2, 0.15}) {
        const Vec3 q(x, th, y), qd(0.3, -0.8, 0.25), r(3.0, -0.4, 1.5);
        const GantryInertia<double> g = gantry_inertia<double>(p, q);
        Vec3 sum = Vec3::Zero();
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) {
            for (int k = 0; k < 3; ++k) sum[i] += (g.dm[k](i, j) - 0.5 * g.dm[i](j, k)) * qd[j] * qd[k];
          }
        }
        EXPECT_LT((gantry_coriolis<double>(g, qd) - sum).norm(), 1e-14 * (1.0 + sum.norm()));
        const Vec3 ldlt = g.m.ldlt().solve(r);
        EXPECT_LT((gantry_inertia_solve<double>(g.m, r) - ldlt).norm(), 1e-13 * ldlt.norm());
      }
    }
  }
}

// Inverse dynamics undoes the forward dynamics: F -> q'' -> F, with every term in.
TEST(GantryPlant, MotorForcesInvertTheAcceleration) {
  GantryParameters p;
  p.mu_k2 = 14.0;
  p.coulomb_y = 2.1;
  const Vec3 q(0.02, 0.0015, -0.03), qd(0.11, 0.02, -0.07), force(12.0, -7.0, 3.5);
  const Vec3 qdd = gantry_acceleration<double>(p, q, qd, force, Vec3::Zero());
  EXPECT_LT((gantry_motor_forces<double>(p, q, qd, qdd, Vec3::Zero()) - force).norm(), 1e-12);
}

// Autodiff through gantry_rk4_step (what identification does) against central differences, in
// the state and in a friction and a flexure parameter.
TEST(GantryPlant, RungeKuttaStepAutodiffMatchesFiniteDifferences) {
  using Jet = ceres::Jet<double, 8>;
  const GantryParameters p;
  const Vec3 q0(0.02, 2e-6, -0.03), qd0(0.11, 1e-4, -0.07), force(3.0, 2.5, -1.0);
  constexpr double kH = 2.5e-5;
  const auto advance = [&](const Vec3& q, const Vec3& qd, double mu_k1, double k_tau1) {
    GantryParameters x = p;
    x.mu_k1 = mu_k1;
    x.k_tau1 = k_tau1;
    Vec3 a = q, b = qd;
    for (int s = 0; s < 4; ++s) gantry_rk4_step<double>(x, a, b, force, kH);
    return Eigen::Matrix<double, 6, 1>((Eigen::Matrix<double, 6, 1>() << a, b).finished());
  };
  GantryParametersT<Jet> pj;
  pj.friction_velocity_scale = p.friction_velocity_scale;
  pj.mu_k1 = Jet(p.mu_k1, 6);
  pj.k_tau1 = Jet(p.k_tau1, 7);
  Vector3T<Jet> q, qd, f;
  for (int i = 0; i < 3; ++i) {
    q[i] = Jet(q0[i], i);
    qd[i] = Jet(qd0[i], 3 + i);
    f[i] = Jet(force[i]);
  }
  for (int s = 0; s < 4; ++s) gantry_rk4_step<Jet>(pj, q, qd, f, kH);
  const Eigen::Matrix<double, 6, 1> base = advance(q0, qd0, p.mu_k1, p.k_tau1);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(i < 3 ? q[i].a : qd[i - 3].a, base[i], 1e-15 * (1.0 + std::abs(base[i])));
  for (int d = 0; d < 8; ++d) {
    const double step = d < 3 ? 1e-9 : (d < 6 ? 1e-8 : (d == 6 ? 1e-5 : 1e-1));
    Vec3 dq = Vec3::Zero(), dv = Vec3::Zero();
    if (d < 3) dq[d] = step;
    if (d >= 3 && d < 6) dv[d - 3] = step;
    const double dmu = d == 6 ? step : 0.0, dk = d == 7 ? step : 0.0;
    const Eigen::Matrix<double, 6, 1> fd =
        (advance(q0 + dq, qd0 + dv, p.mu_k1 + dmu, p.k_tau1 + dk) - advance(q0 - dq, qd0 - dv, p.mu_k1 - dmu, p.k_tau1 - dk)) /
        (2.0 * step);
    for (int i = 0; i < 6; ++i) {
      const Jet& out = i < 3 ? q[i] : qd[i - 3];
      EXPECT_NEAR(out.v[d], fd[i], 1e-6 * (1.0 + std::abs(fd[i]))) << "output " << i << ", derivative " << d;
    }
  }
}

}  // namespace
}  // namespace feedtune
