// One contract both plant models pass through the engine's Plant interface (plant/plant.h):
// energy conservation without dissipation, the energy balance with it, the templated
// dynamics' autodiff against finite differences, the inverse dynamics' round trip, and a
// machine at rest that stays at rest.

#include "plant/feed_drive_plant.h"
#include "plant/gantry_plant.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace feedtune {
namespace {

constexpr double kTs = 5e-5;

PlantPtr make_plant(const std::string& model, bool dissipative) {
  if (model == "feed_drive") {
    FeedDrive d = paper000_feed_drive();
    if (!dissipative) {
      for (AxisParameters& a : d.axes) a.viscous = a.coulomb = 0.0;
    }
    return std::make_shared<const FeedDrivePlant>(d);
  }
  GantryParameters p;
  if (!dissipative) {
    p.mu_k1 = p.mu_k2 = p.mu_ky = 0.0;
    p.coulomb1 = p.coulomb2 = p.coulomb_y = 0.0;
    p.mu_tau1 = p.mu_tau2 = 0.0;
  }
  return std::make_shared<const GantryPlant>(p);
}

// A state in motion away from rest: the feed drive's axes moving, the gantry yawed and moving
// in all three coordinates (so Coriolis, flexure and every inertia term act).
PlantState moving_state(const Plant& plant) {
  PlantState x{};
  if (plant.model() == "feed_drive") {
    x[0] = 0.01;
    x[1] = 0.08;
    x[2] = -0.02;
    x[3] = -0.05;
  } else {
    x[0] = 0.02;
    x[1] = 2e-3;
    x[2] = 0.05;
    x[3] = 0.1;
    x[4] = 0.3;
    x[5] = -0.08;
  }
  return x;
}

class PlantContract : public ::testing::TestWithParam<std::string> {};

TEST_P(PlantContract, EnergyIsConservedWithoutDissipationOrInput) {
  // RK4's energy drift over 0.2 s at 2.5e-5 s steps is O(h^4): far below this bound, far above
  // round-off, so a wrong term (a missing Coriolis part, a stray factor) breaks it.
  constexpr double kRelativeDrift = 1e-9;
  const PlantPtr plant = make_plant(GetParam(), false);
  const std::array<double, kMaxAxes> zero{};
  const std::array<AxisDisturbance, kMaxAxes> none{};
  PlantState x = moving_state(*plant);
  const double e0 = plant->stored_energy(x, none.data());
  ASSERT_GT(e0, 0.0);
  std::array<AxisEnergy, kMaxAxes> energy{};
  PlantEnergy machine;
  for (int k = 0; k < 4000; ++k) plant->advance(x, zero.data(), none.data(), kTs, 2, energy.data(), machine);
  EXPECT_NEAR(plant->stored_energy(x, none.data()) / e0 - 1.0, 0.0, kRelativeDrift);
  EXPECT_EQ(machine.internal_dissipation, 0.0);
  for (int c = 0; c < plant->channels(); ++c) EXPECT_EQ(energy[static_cast<std::size_t>(c)].mechanical, 0.0);
}

TEST_P(PlantContract, EnergyBalanceClosesWithFrictionForcesAndDisturbance) {
  // Work in = stored change + dissipation, every term integrated by the same RK4 steps: the
  // balance closes to the integrator's error, a few parts in 1e9 of the work here.
  constexpr double kRelativeResidual = 1e-7;
  const PlantPtr plant = make_plant(GetParam(), true);
  std::array<AxisDisturbance, kMaxAxes> d{};
  for (int c = 0; c < plant->channels(); ++c) {
    d[static_cast<std::size_t>(c)] = AxisDisturbance{2.0 + c, 50.0, 3.0, 0.0};
  }
  PlantState x = moving_state(*plant);
  const double e0 = plant->stored_energy(x, d.data());
  std::array<AxisEnergy, kMaxAxes> energy{};
  PlantEnergy machine;
  double work = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const double t = k * kTs;
    std::array<double, kMaxAxes> force{};
    for (int c = 0; c < plant->channels(); ++c) force[static_cast<std::size_t>(c)] = 20.0 * std::sin(7.0 * t + c);
    plant->advance(x, force.data(), d.data(), kTs, 2, energy.data(), machine);
  }
  double dissipated = machine.internal_dissipation;
  for (int c = 0; c < plant->channels(); ++c) {
    const AxisEnergy& e = energy[static_cast<std::size_t>(c)];
    work += e.mechanical;
    dissipated += e.viscous + e.coulomb + e.disturbance;
  }
  // The disturbance's k_q term is a spring: its stored energy is in `disturbance` work.
  const double stored = plant->stored_energy(x, d.data()) - e0;
  const double scale = std::abs(work) + std::abs(dissipated) + std::abs(stored);
  ASSERT_GT(scale, 1e-3);
  EXPECT_NEAR((work - stored - dissipated) / scale, 0.0, kRelativeResidual)
      << "work " << work << " stored " << stored << " dissipated " << dissipated;
}

TEST_P(PlantContract, InverseDynamicsRoundTrip) {
  // The forces of ideal_forces, applied at the reference state, give the reference's
  // acceleration on every channel.
  constexpr double kAccelerationTolerance = 1e-9;  // [m/s^2], round-off of 3x3 solves
  const PlantPtr plant = make_plant(GetParam(), true);
  PathSample s;
  s.position = Eigen::Vector2d(0.02, 0.05);
  s.velocity = Eigen::Vector2d(0.1, -0.06);
  s.acceleration = Eigen::Vector2d(1.5, -2.0);
  std::array<AxisReference, kMaxAxes> r{};
  plant->channel_references(s, r.data());
  std::array<AxisDisturbance, kMaxAxes> d{};
  for (int c = 0; c < plant->channels(); ++c) d[static_cast<std::size_t>(c)] = AxisDisturbance{3.0, 20.0, 1.0, 0.0};
  std::array<double, kMaxAxes> force{}, positions{};
  plant->ideal_forces(r.data(), d.data(), force.data());
  // The state that is exactly at the reference: at rest at its positions, then moving.
  for (int c = 0; c < plant->channels(); ++c) positions[static_cast<std::size_t>(c)] = r[static_cast<std::size_t>(c)].position;
  PlantState x = plant->rest_state(positions.data());
  if (plant->model() == "feed_drive") {
    for (int c = 0; c < plant->channels(); ++c) x[static_cast<std::size_t>(2 * c + 1)] = r[static_cast<std::size_t>(c)].velocity;
  } else {
    x[3] = r[0].velocity;
    x[5] = r[2].velocity;
  }
  std::array<AxisMeasurement, kMaxAxes> k{};
  plant->channel_kinematics(x, force.data(), d.data(), k.data());
  for (int c = 0; c < plant->channels(); ++c) {
    const auto i = static_cast<std::size_t>(c);
    EXPECT_NEAR(k[i].position, r[i].position, 1e-15) << plant->channel_name(c);
    EXPECT_NEAR(k[i].velocity, r[i].velocity, 1e-15) << plant->channel_name(c);
    EXPECT_NEAR(k[i].acceleration, r[i].acceleration, kAccelerationTolerance) << plant->channel_name(c);
  }
}

TEST_P(PlantContract, ZeroInputKeepsTheRestStateExactly) {
  const PlantPtr plant = make_plant(GetParam(), true);
  // The gantry rests only with its cross-arm square (x1 = x2): else the flexures are loaded.
  const std::array<double, kMaxAxes> positions =
      plant->model() == "gantry" ? std::array<double, kMaxAxes>{0.013, 0.013, 0.034, 0.0}
                                 : std::array<double, kMaxAxes>{0.013, -0.021, 0.0, 0.0};
  PlantState x = plant->rest_state(positions.data());
  const PlantState start = x;
  const std::array<double, kMaxAxes> zero{};
  const std::array<AxisDisturbance, kMaxAxes> none{};
  std::array<AxisEnergy, kMaxAxes> energy{};
  PlantEnergy machine;
  for (int k = 0; k < 1000; ++k) plant->advance(x, zero.data(), none.data(), kTs, 2, energy.data(), machine);
  EXPECT_EQ(x, start);
  std::array<AxisMeasurement, kMaxAxes> m{};
  plant->channel_kinematics(x, zero.data(), none.data(), m.data());
  for (int c = 0; c < plant->channels(); ++c) {
    EXPECT_EQ(m[static_cast<std::size_t>(c)].position, positions[static_cast<std::size_t>(c)]) << c;
    EXPECT_EQ(m[static_cast<std::size_t>(c)].velocity, 0.0);
    EXPECT_EQ(m[static_cast<std::size_t>(c)].acceleration, 0.0);
  }
}

TEST_P(PlantContract, ChannelVelocityIsTheRateOfChannelPosition) {
  // The sensors' view is consistent: d/dt position = velocity, d/dt velocity = acceleration,
  // by central differences over one short free-motion step either side.
  constexpr double kStep = 1e-6;  // [s]
  const PlantPtr plant = make_plant(GetParam(), true);
  const std::array<double, kMaxAxes> force{10.0, -5.0, 3.0, 0.0};
  const std::array<AxisDisturbance, kMaxAxes> none{};
  const PlantState x = moving_state(*plant);
  std::array<AxisEnergy, kMaxAxes> energy{};
  PlantEnergy machine;
  PlantState ahead = x;
  plant->advance(ahead, force.data(), none.data(), kStep, 1, energy.data(), machine);
  PlantState behind = x;
  // Backward in time: the same RK4 step with a negative step length.
  plant->advance(behind, force.data(), none.data(), -kStep, 1, energy.data(), machine);
  std::array<AxisMeasurement, kMaxAxes> now{}, plus{}, minus{};
  plant->channel_kinematics(x, force.data(), none.data(), now.data());
  plant->channel_kinematics(ahead, force.data(), none.data(), plus.data());
  plant->channel_kinematics(behind, force.data(), none.data(), minus.data());
  for (int c = 0; c < plant->channels(); ++c) {
    const auto i = static_cast<std::size_t>(c);
    const double v = (plus[i].position - minus[i].position) / (2 * kStep);
    const double a = (plus[i].velocity - minus[i].velocity) / (2 * kStep);
    EXPECT_NEAR(v, now[i].velocity, 1e-8 * std::max(1.0, std::abs(now[i].velocity))) << plant->channel_name(c);
    EXPECT_NEAR(a, now[i].acceleration, 1e-4 * std::max(1.0, std::abs(now[i].acceleration))) << plant->channel_name(c);
  }
}

INSTANTIATE_TEST_SUITE_P(BothModels, PlantContract, ::testing::Values("feed_drive", "gantry"),
                         [](const auto& param_info) { return param_info.param; });

TEST(PlantContractAutodiff, GantryAccelerationJetMatchesFiniteDifferences) {
  // d q'' / d(q, q', F) of the templated gantry dynamics through ceres::Jet against central
  // differences (the feed drive's: controller_contract_test).
  using Jet = ceres::Jet<double, 9>;
  const GantryParameters p;
  const GantryParametersT<Jet> pj{Jet(p.m1), Jet(p.m2), Jet(p.m_ca), Jet(p.l_ca), Jet(p.w_ca),
                                  Jet(p.m_e), Jet(p.l_e), Jet(p.k_tau1), Jet(p.k_tau2), Jet(p.mu_tau1),
                                  Jet(p.mu_tau2), Jet(p.mu_k1), Jet(p.mu_k2), Jet(p.mu_ky),
                                  Jet(p.coulomb1), Jet(p.coulomb2), Jet(p.coulomb_y),
                                  p.friction_velocity_scale};
  // Carriage speeds well above v_s, so the tanh friction is smooth on the difference scale.
  const double x0[9] = {0.02, 2e-3, 0.05, 0.1, 0.3, -0.08, 10.0, -5.0, 3.0};
  Vector3T<Jet> q, qd, f;
  for (int i = 0; i < 3; ++i) {
    q[i] = Jet(x0[i], i);
    qd[i] = Jet(x0[3 + i], 3 + i);
    f[i] = Jet(x0[6 + i], 6 + i);
  }
  const Vector3T<Jet> acc = gantry_acceleration<Jet>(pj, q, qd, f, Vector3T<Jet>::Zero());
  const auto value = [&](const double* x) {
    return gantry_acceleration<double>(p, Eigen::Vector3d(x[0], x[1], x[2]), Eigen::Vector3d(x[3], x[4], x[5]),
                                       Eigen::Vector3d(x[6], x[7], x[8]), Eigen::Vector3d::Zero());
  };
  const double h[9] = {1e-7, 1e-8, 1e-7, 1e-8, 1e-8, 1e-8, 1e-5, 1e-5, 1e-5};
  for (int i = 0; i < 9; ++i) {
    double plus[9], minus[9];
    for (int j = 0; j < 9; ++j) plus[j] = minus[j] = x0[j];
    plus[i] += h[i];
    minus[i] -= h[i];
    const Eigen::Vector3d fd = (value(plus) - value(minus)) / (2 * h[i]);
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(acc[r].v[i], fd[r], 1e-5 * std::max(1.0, std::abs(fd[r]))) << "d acc" << r << "/dx" << i;
    }
  }
}

}  // namespace
}  // namespace feedtune
