#include "plant/gantry_plant.h"

#include <Eigen/LU>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feedtune {

namespace {

using Vector3 = Eigen::Vector3d;

// (q, q') with the energy quadratures integrated alongside, per carriage, and the flexure
// damping's dissipation.
struct GantryAugmentedState {
  Vector3 q, qd, mechanical, no_regen, viscous, coulomb, disturbance;
  double flexure_damping;

  friend GantryAugmentedState operator+(const GantryAugmentedState& a,
                                        const GantryAugmentedState& b) {
    return {a.q + b.q,
            a.qd + b.qd,
            a.mechanical + b.mechanical,
            a.no_regen + b.no_regen,
            a.viscous + b.viscous,
            a.coulomb + b.coulomb,
            a.disturbance + b.disturbance,
            a.flexure_damping + b.flexure_damping};
  }
  friend GantryAugmentedState operator*(double h, const GantryAugmentedState& k) {
    return {h * k.q,        h * k.qd,      h * k.mechanical,  h * k.no_regen,
            h * k.viscous,  h * k.coulomb, h * k.disturbance, h * k.flexure_damping};
  }
};

// RK4's stability interval on the negative real axis is about [-2.785, 0]. The carriages'
// smooth Coulomb friction has slope L / v_s on the carriage's mass; the bound is the
// interval itself (not the feed drive's 2.5 margin): the identification logs of paper 001's
// loop run the y carriage at 2.67 with one sub-step, stably.
constexpr double kRk4StiffnessMargin = 2.78;

Vector3 to_vector(const double* v) { return Vector3(v[0], v[1], v[2]); }

}  // namespace

std::string validate(const GantryParameters& p) {
  const std::pair<const char*, double> positive[] = {
      {"m1_kg", p.m1},     {"m2_kg", p.m2}, {"m_ca_kg", p.m_ca}, {"l_ca_m", p.l_ca},
      {"w_ca_m", p.w_ca},  {"m_e_kg", p.m_e}, {"l_e_m", p.l_e},
      {"friction_velocity_scale_m_per_s", p.friction_velocity_scale}};
  for (const auto& [name, value] : positive) {
    if (!(value > 0.0) || !std::isfinite(value)) return fmt::format("{} {} must be > 0", name, value);
  }
  const std::pair<const char*, double> non_negative[] = {
      {"k_tau1_n_m_per_rad", p.k_tau1},     {"k_tau2_n_m_per_rad", p.k_tau2},
      {"mu_tau1_n_m_s_per_rad", p.mu_tau1}, {"mu_tau2_n_m_s_per_rad", p.mu_tau2},
      {"mu_k1_n_s_per_m", p.mu_k1},         {"mu_k2_n_s_per_m", p.mu_k2},
      {"mu_ky_n_s_per_m", p.mu_ky},         {"coulomb1_n", p.coulomb1},
      {"coulomb2_n", p.coulomb2},           {"coulomb_y_n", p.coulomb_y}};
  for (const auto& [name, value] : non_negative) {
    if (!(value >= 0.0) || !std::isfinite(value)) return fmt::format("{} {} must be >= 0", name, value);
  }
  return {};
}

FeedDrive gantry_channel_models(const GantryParameters& p, const GantryMotor& motor) {
  FeedDrive d;
  const double carried = 0.5 * (p.m_ca + p.m_e);
  d.axes = {AxisParameters{p.m1 + carried, p.mu_k1, p.coulomb1},
            AxisParameters{p.m2 + carried, p.mu_k2, p.coulomb2},
            AxisParameters{p.m_e, p.mu_ky, p.coulomb_y}};
  d.motors.assign(3, MotorConstants{motor.force_constant, motor.resistance});
  d.friction = FrictionModel{FrictionShape::kSmooth, p.friction_velocity_scale};
  return d;
}

GantryLinearisation linearise_gantry(const GantryParameters& p, const Vector3& q0,
                                     const Vector3& qd0) {
  if (qd0[1] != 0.0 || !(std::cos(q0[1]) > 0.0))
    throw std::invalid_argument(fmt::format(
        "gantry linearisation: the operating point needs Theta' = 0 (got {}) and |Theta| < pi/2 "
        "(got {})",
        qd0[1], q0[1]));
  const double half = 0.5 * p.l_ca, c = std::cos(q0[1]), s = std::sin(q0[1]);
  const GantryInertia<double> g = gantry_inertia(p, q0);
  const Eigen::Matrix3d jac = gantry_jacobian(p, q0);
  const Vector3 xd0 = jac * qd0;
  const Vector3 f0 = gantry_motor_forces<double>(p, q0, qd0, Vector3::Zero(), Vector3::Zero());
  const Vector3 w0 = f0 - gantry_carriage_friction(p, xd0);
  // d(J^T w0)/dq: J^T w = [w0 + w1, half c (w0 - w1) - Y s w2, c w2].
  Eigen::Matrix3d djtw = Eigen::Matrix3d::Zero();
  djtw(1, 1) = -half * s * (w0[0] - w0[1]) - q0[2] * c * w0[2];
  djtw(2, 1) = -s * w0[2];
  djtw(1, 2) = -s * w0[2];
  // d(J q0')/dq: J q' = [X' + half c Theta', X' - half c Theta', -Y s Theta' + c Y'].
  Eigen::Matrix3d djqd = Eigen::Matrix3d::Zero();
  djqd(0, 1) = -half * s * qd0[1];
  djqd(1, 1) = half * s * qd0[1];
  djqd(2, 1) = -q0[2] * c * qd0[1] - s * qd0[2];
  djqd(2, 2) = -s * qd0[1];
  // dc/dq'(i, l) = Mdot(i, l) + (dM_l q')_i - (dM_i q')_l.
  Eigen::Matrix3d mdot = Eigen::Matrix3d::Zero(), columns, rows;
  for (int k = 0; k < 3; ++k) {
    mdot += g.dm[k] * qd0[k];
    columns.col(k) = g.dm[k] * qd0;
    rows.row(k) = (g.dm[k] * qd0).transpose();
  }
  const Eigen::Matrix3d dcdqd = mdot + columns - rows;
  // Carriage friction's slope: viscous plus the tanh Coulomb term's.
  const double vs = p.friction_velocity_scale;
  const Vector3 coulomb(p.coulomb1, p.coulomb2, p.coulomb_y), viscous(p.mu_k1, p.mu_k2, p.mu_ky);
  Vector3 slope;
  for (int k = 0; k < 3; ++k) {
    const double th = std::tanh(xd0[k] / vs);
    slope[k] = viscous[k] + coulomb[k] * (1.0 - th * th) / vs;
  }
  const Eigen::Matrix3d phi = slope.asDiagonal();
  Eigen::Matrix3d damping_tau = Eigen::Matrix3d::Zero(), stiffness = Eigen::Matrix3d::Zero();
  damping_tau(1, 1) = p.mu_tau1 + p.mu_tau2;
  stiffness(1, 1) = p.k_tau1 + p.k_tau2;
  const Eigen::Matrix3d dr_dq = djtw - jac.transpose() * phi * djqd - stiffness;
  const Eigen::Matrix3d dr_dqd = -jac.transpose() * phi * jac - dcdqd - damping_tau;
  const Eigen::Matrix3d m_inv = g.m.inverse();
  GantryLinearisation out;
  out.a.setZero();
  out.a.topRightCorner<3, 3>().setIdentity();
  out.a.bottomLeftCorner<3, 3>() = m_inv * dr_dq;
  out.a.bottomRightCorner<3, 3>() = m_inv * dr_dqd;
  out.b.setZero();
  out.b.bottomRows<3>() = m_inv * jac.transpose();
  out.position << jac, Eigen::Matrix3d::Zero();
  out.velocity << djqd, jac;
  out.force = f0;
  return out;
}

GantryPlant::GantryPlant(GantryParameters parameters, GantryMotor motor)
    : parameters_(parameters), motor_(motor), channel_models_(gantry_channel_models(parameters, motor)) {
  if (const std::string err = feedtune::validate(parameters_); !err.empty()) {
    throw std::invalid_argument("gantry: " + err);
  }
  if (!(motor_.force_constant > 0.0) || !(motor_.resistance >= 0.0)) {
    throw std::invalid_argument(fmt::format(
        "gantry: motor force constant {} must be > 0 and resistance {} >= 0",
        motor_.force_constant, motor_.resistance));
  }
}

std::string GantryPlant::channel_name(int channel) const {
  static const char* names[3] = {"x1", "x2", "y"};
  return names[channel];
}

std::string GantryPlant::validate(double substep_s) const {
  // Each carriage as its decoupled channel model sees it: the slope L / v_s of the smooth
  // friction on the mass the carriage moves.
  for (int c = 0; c < 3; ++c) {
    const AxisParameters& a = channel_models_.axes[static_cast<std::size_t>(c)];
    const double slope = (a.viscous + a.coulomb / parameters_.friction_velocity_scale) / a.mass;
    if (slope * substep_s > kRk4StiffnessMargin) {
      return fmt::format(
          "carriage {}: smooth Coulomb friction is too stiff for the sub-step {} s (slope {:.3g} "
          "1/s x step = {:.3g} > {}): raise substeps or friction_velocity_scale_m_per_s",
          channel_name(c), substep_s, slope, slope * substep_s, kRk4StiffnessMargin);
    }
  }
  return {};
}

void GantryPlant::channel_references(const PathSample& s, AxisReference* out) const {
  out[0] = out[1] = AxisReference{s.position[0], s.velocity[0], s.acceleration[0], s.jerk[0]};
  out[2] = AxisReference{s.position[1], s.velocity[1], s.acceleration[1], s.jerk[1]};
}

PlantState GantryPlant::rest_state(const double* positions) const {
  const Vector3 q = gantry_coordinates<double>(parameters_, to_vector(positions));
  PlantState x{};
  for (int i = 0; i < 3; ++i) x[static_cast<std::size_t>(i)] = q[i];
  return x;
}

void GantryPlant::channel_kinematics(const PlantState& x, const double* force,
                                     const AxisDisturbance* d, AxisMeasurement* out,
                                     bool acceleration) const {
  const GantryParameters& p = parameters_;
  const Vector3 q(x[0], x[1], x[2]), qd(x[3], x[4], x[5]);
  const Eigen::Matrix3d jac = gantry_jacobian(p, q);
  const Vector3 xd = jac * qd;
  const Vector3 pos = gantry_carriages(p, q);
  if (!acceleration) {
    for (int i = 0; i < 3; ++i) out[i] = AxisMeasurement{pos[i], xd[i], 0.0};
    return;
  }
  const GantryInertia<double> g = gantry_inertia(p, q);
  Vector3 disturbance;
  for (int c = 0; c < 3; ++c) disturbance[c] = d[c].exogenous + d[c].k_q * pos[c] + d[c].k_v * xd[c];
  const Vector3 qdd = gantry_acceleration<double>(
      p, q, qd, g, jac, Vector3(to_vector(force) - (gantry_carriage_friction(p, xd) + disturbance)),
      Vector3::Zero());
  // x'' = J q'' + J' q' with J' the time derivative of the carriage Jacobian.
  const double half = 0.5 * p.l_ca, c = std::cos(q[1]), s = std::sin(q[1]);
  const Vector3 jd_qd(-half * s * qd[1] * qd[1], half * s * qd[1] * qd[1],
                      -(qd[2] * s + q[2] * c * qd[1]) * qd[1] - s * qd[1] * qd[2]);
  const Vector3 xdd = jac * qdd + jd_qd;
  for (int i = 0; i < 3; ++i) out[i] = AxisMeasurement{pos[i], xd[i], xdd[i]};
}

Eigen::Vector2d GantryPlant::contour_point(const PlantState& x) const {
  return gantry_end_effector<double>(Vector3(x[0], x[1], x[2]));
}

void GantryPlant::advance(PlantState& state, const double* force, const AxisDisturbance* d,
                          double ts, int substeps, AxisEnergy* energy, PlantEnergy& plant) const {
  const GantryParameters& p = parameters_;
  const Vector3 f = to_vector(force);
  const Vector3 exogenous(d[0].exogenous, d[1].exogenous, d[2].exogenous);
  const Vector3 k_q(d[0].k_q, d[1].k_q, d[2].k_q), k_v(d[0].k_v, d[1].k_v, d[2].k_v);
  const double flexure_damping = p.mu_tau1 + p.mu_tau2;
  const bool disturbed = (exogenous.array() != 0.0).any() || (k_q.array() != 0.0).any() ||
                         (k_v.array() != 0.0).any();
  const auto rate = [&](double, const GantryAugmentedState& x) {
    const GantryInertia<double> g = gantry_inertia(p, x.q);
    const Eigen::Matrix3d jac = gantry_jacobian(p, x.q);
    const Vector3 xd = jac * x.qd;
    const Vector3 viscous = gantry_carriage_viscous(p, xd), coulomb = gantry_carriage_coulomb(p, xd);
    // Summed as gantry_carriage_friction sums them (zero, viscous, Coulomb), so that without a
    // disturbance the motion is bit for bit gantry_rk4_step's.
    Vector3 friction = Vector3::Zero();
    friction += viscous;
    friction += coulomb;
    // Without a disturbance its terms are skipped (the benchmark's largest avoidable cost of a
    // stage); with a zero one the result is the same, f - (friction + 0) = f - friction.
    Vector3 disturbance = Vector3::Zero();
    if (disturbed) {
      disturbance = exogenous + k_q.cwiseProduct(gantry_carriages(p, x.q)) + k_v.cwiseProduct(xd);
    }
    const Vector3 net = disturbed ? Vector3(f - (friction + disturbance)) : Vector3(f - friction);
    const Vector3 acc = gantry_acceleration<double>(p, x.q, x.qd, g, jac, net, Vector3::Zero());
    const Vector3 power = f.cwiseProduct(xd);
    return GantryAugmentedState{x.qd,
                                acc,
                                power,
                                power.cwiseMax(0.0),
                                viscous.cwiseProduct(xd),
                                coulomb.cwiseProduct(xd),
                                disturbance.cwiseProduct(xd),
                                flexure_damping * x.qd[1] * x.qd[1]};
  };
  const double h = ts / substeps;
  GantryAugmentedState x{Vector3(state[0], state[1], state[2]),
                         Vector3(state[3], state[4], state[5]),
                         Vector3::Zero(),
                         Vector3::Zero(),
                         Vector3::Zero(),
                         Vector3::Zero(),
                         Vector3::Zero(),
                         0.0};
  for (int s = 0; s < substeps; ++s) x = rk4_step(rate, 0.0, x, h);
  for (int i = 0; i < 3; ++i) {
    state[static_cast<std::size_t>(i)] = x.q[i];
    state[static_cast<std::size_t>(i + 3)] = x.qd[i];
    AxisEnergy& e = energy[i];
    e.mechanical += x.mechanical[i];
    e.no_regen_mechanical += x.no_regen[i];
    e.viscous += x.viscous[i];
    e.coulomb += x.coulomb[i];
    e.disturbance += x.disturbance[i];
  }
  plant.internal_dissipation += x.flexure_damping;
}

void GantryPlant::ideal_forces(const AxisReference* r, const AxisDisturbance* d,
                               double* force) const {
  // Following the path exactly: zero yaw, X = x_ref, Y = y_ref.
  const Vector3 q(r[0].position, 0.0, r[2].position), qd(r[0].velocity, 0.0, r[2].velocity),
      qdd(r[0].acceleration, 0.0, r[2].acceleration);
  Vector3 disturbance;
  for (int c = 0; c < 3; ++c) {
    disturbance[c] = d[c].exogenous + d[c].k_q * r[c].position + d[c].k_v * r[c].velocity;
  }
  const Eigen::Matrix3d jac = gantry_jacobian(parameters_, q);
  const Vector3 motor = gantry_motor_forces<double>(parameters_, q, qd, qdd, Vector3(jac.transpose() * disturbance));
  for (int i = 0; i < 3; ++i) force[i] = motor[i];
}

double GantryPlant::stored_energy(const PlantState& x, const AxisDisturbance*) const {
  return gantry_energy<double>(parameters_, Vector3(x[0], x[1], x[2]), Vector3(x[3], x[4], x[5]));
}

std::vector<std::string> GantryPlant::state_names() const {
  return {"q_X", "q_Theta", "q_Y", "qd_X", "qd_Theta", "qd_Y"};
}

void GantryPlant::state_values(const PlantState& x, double* out) const {
  std::copy(x.begin(), x.begin() + 6, out);
}

PlantPtr GantryPlant::with_mismatch(const ParameterMismatch& m,
                                    const std::vector<int>& channels) const {
  GantryParameters p = parameters_;
  const auto on = [&](int c) {
    return channels.empty() || std::find(channels.begin(), channels.end(), c) != channels.end();
  };
  // A carriage's mass is its own; y's is the end effector's.
  if (on(0)) {
    p.m1 *= 1.0 + m.mass;
    p.mu_k1 *= 1.0 + m.viscous;
    p.coulomb1 *= 1.0 + m.coulomb;
  }
  if (on(1)) {
    p.m2 *= 1.0 + m.mass;
    p.mu_k2 *= 1.0 + m.viscous;
    p.coulomb2 *= 1.0 + m.coulomb;
  }
  if (on(2)) {
    p.m_e *= 1.0 + m.mass;
    p.mu_ky *= 1.0 + m.viscous;
    p.coulomb_y *= 1.0 + m.coulomb;
  }
  return std::make_shared<const GantryPlant>(p, motor_);
}

}  // namespace feedtune
