// Paper 000 controllers: the sliding identity, SO-RTSM as the proposed law with zero
// proportional gains, and anti-windup under a tight force limit.

#include "controller/recursive_terminal_smc.h"

#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace feedtune {
namespace {

using testing::butterfly;
using testing::controller;

std::size_t column(const TimeSeries& log, const std::string& name) {
  const auto it = std::find(log.columns.begin(), log.columns.end(), name);
  EXPECT_NE(it, log.columns.end()) << name;
  return static_cast<std::size_t>(it - log.columns.begin());
}

DisturbanceSet paper_disturbance() {
  DisturbanceSet d;
  d.add(std::make_shared<Paper000Disturbance>(Paper000Disturbance::Form::kReference,
                                              Paper000Disturbance::Coefficients{}), {});
  return d;
}

TEST(RecursiveTerminalSmc, SlidingVariableEqualsDisturbanceMinusSwitchingForce) {
  // On the nominal plant with ideal sensors, substituting tau_eq into the plant gives
  // m0 s = d - tau_sw (notes section 1, with the notes' rho = -d). Sampled, s_k sees the
  // acceleration at t_k- produced by the force and disturbance d(t_k - Ts/2) of the previous
  // interval, so exactly
  //   m0 s_k = d(t_k - Ts/2) - tau_sw[k-1]
  //            + m0 (dq_ref'' + dX + lam dsigmaI) + c0 dq' + L0 df      (d: one-sample increments)
  // with X = lam2 sig(e')^g2 + lam1 sig(e)^g1. The exact form must hold to round-off; the
  // continuous identity itself to 1% of the 300 N disturbance in RMS.
  constexpr double kTs = 5e-5;
  constexpr double kExactToleranceN = 1e-6;   // round-off on terms of ~1e3 N
  constexpr double kRmsToleranceN = 3.0;      // 1% of the disturbance
  constexpr double kSettleS = 0.05;           // the identity needs tau_eq applied before t_k
  const FeedDrive drive = paper000_feed_drive();
  const auto c = controller("artsm", drive, kTs);
  const GainVector& g = c->gains();
  const double lam1 = g["lam1"], lam2 = g["lam2"], g1 = g["g1"], g2 = 2 * g1 / (1 + g1), lam = g["lam"],
               v = g["v1_over_v2"];
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.substeps = 2;
  o.duration_s = 3.0;
  o.log_every = 1;
  const TrajectoryPtr traj = butterfly();
  const SimulationSummary run = simulate(drive, paper_disturbance(), *traj, *c, o);
  ASSERT_EQ(run.status, RunStatus::kCompleted);
  const TimeSeries& log = run.log;
  const Paper000Disturbance::Coefficients k;
  for (int axis = 0; axis < 2; ++axis) {
    const std::string n = axis == 0 ? "x" : "y";
    const std::size_t cs = column(log, "s_" + n), csw = column(log, "switching_force_" + n),
                      csig = column(log, "sigma_" + n), cpos = column(log, "pos_" + n),
                      cvel = column(log, "vel_" + n);
    const AxisParameters& p = drive.axes[static_cast<std::size_t>(axis)];
    const auto surface = [&](const PathSample& r, const double* row) {
      return lam2 * signed_power(r.velocity[axis] - row[cvel], g2) +
             lam1 * signed_power(r.position[axis] - row[cpos], g1);
    };
    double sum_sq = 0.0, worst_exact = 0.0;
    int count = 0;
    for (int r = 1; r + 1 < log.rows(); ++r) {
      const double* row = log.values.data() + static_cast<std::size_t>(r) * log.columns.size();
      const double* prev = row - log.columns.size();
      const PathSample ref = traj->evaluate(row[0]), ref_prev = traj->evaluate(prev[0]);
      const PathSample mid = traj->evaluate(row[0] - 0.5 * kTs);
      const double d = k.constant_n + k.position_n_per_m * mid.position[axis] +
                       k.velocity_n_s_per_m * mid.velocity[axis] + k.acceleration_kg * mid.acceleration[axis];
      const double increments =
          p.mass * ((ref.acceleration[axis] - ref_prev.acceleration[axis]) + surface(ref, row) -
                    surface(ref_prev, prev) + lam * kTs * signed_power(prev[csig], v)) +
          friction_force(p, drive.friction, row[cvel]) - friction_force(p, drive.friction, prev[cvel]);
      worst_exact = std::max(worst_exact, std::abs(p.mass * row[cs] - (d - prev[csw] + increments)));
      if (row[0] >= kSettleS) {
        const double residual = p.mass * row[cs] - (d - prev[csw]);
        sum_sq += residual * residual;
        ++count;
      }
    }
    EXPECT_LT(worst_exact, kExactToleranceN) << n;
    EXPECT_LT(std::sqrt(sum_sq / count), kRmsToleranceN) << n;
  }
}

TEST(RecursiveTerminalSmc, StartsOnTheSlidingSurface) {
  // sigmaI(0) = -sigma(0)/lam makes s(0) = 0 even with an initial error.
  const FeedDrive drive = paper000_feed_drive();
  const auto c = controller("so_rtsm", drive, 1e-4);
  ControllerState state = c->make_state();
  const AxisReference ref[2] = {{0.001, 0.01, 0.1, 0.0}, {-0.002, 0.0, 0.0, 0.0}};
  const AxisMeasurement meas[2] = {{0.0011, 0.0, 0.0}, {-0.0015, 0.02, 0.3}};
  const AxisActuatorFeedback act[2] = {};
  const ControllerInput in{0.0, ref, meas, act};
  c->initialize(state, in);
  double force[2];
  c->compute(state, in, force);
  EXPECT_NEAR(state.axis_signals(0)[RecursiveTerminalSmc::kSignalS], 0.0, 1e-9);
  EXPECT_NEAR(state.axis_signals(1)[RecursiveTerminalSmc::kSignalS], 0.0, 1e-9);
}

TEST(RecursiveTerminalSmc, ZeroProportionalGainsGiveSoRtsmExactly) {
  const FeedDrive drive = paper000_feed_drive();
  constexpr double kTs = 1e-4;
  const auto baseline = controller("so_rtsm", drive, kTs);
  const auto proposed = controller("artsm", drive, kTs,
                                   {{"eta_p_inv_0", 0.0}, {"eta_p_inv_1", 0.0}, {"eta_p_inv_2", 0.0}, {"eta_p_inv_3", 0.0}});
  SimulationOptions o;
  o.sample_time_s = kTs;
  o.duration_s = 2.0;
  o.log_every = 1;
  const SimulationSummary a = simulate(drive, paper_disturbance(), *butterfly(), *baseline, o);
  const SimulationSummary b = simulate(drive, paper_disturbance(), *butterfly(), *proposed, o);
  ASSERT_EQ(a.log.values.size(), b.log.values.size());
  EXPECT_TRUE(a.log.values == b.log.values) << "time series differ";
  EXPECT_EQ(a.metrics.axes[0].energy.net(), b.metrics.axes[0].energy.net());
  // And the proportional gains do change the run.
  const auto full = controller("artsm", drive, kTs);
  const SimulationSummary c = simulate(drive, paper_disturbance(), *butterfly(), *full, o);
  EXPECT_FALSE(a.log.values == c.log.values);
}

TEST(RecursiveTerminalSmc, AntiWindupKeepsIntegratorsBoundedAndRecovers) {
  // A 1200 N push for 50 ms against a 700 N actuator. While saturated, tau_sw, sigmaI and
  // the adaptive gains must not wind up; after the push the loop returns to sub-micrometre
  // tracking. (Under saturation the high-gain surface drives a bang-bang recovery of a few
  // millimetres that settles by about 0.6 s after the push: recovery is checked after that.)
  const FeedDrive drive = paper000_feed_drive();
  constexpr double kTs = 5e-5;
  for (const std::string type : {"so_rtsm", "artsm"}) {
    const auto c = controller(type, drive, kTs);
    DisturbanceSet d = paper_disturbance();
    d.add(std::make_shared<StepDisturbance>(1200.0, 1.0), {0});
    d.add(std::make_shared<StepDisturbance>(-1200.0, 1.05), {0});
    SimulationOptions o;
    o.sample_time_s = kTs;
    o.substeps = 2;
    o.duration_s = 2.5;
    o.actuator.force_limit_n = 700.0;
    o.abort.max_tracking_error_m = 1.0;
    o.log_every = 1;
    const SimulationSummary s = simulate(drive, d, *butterfly(), *c, o);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << type;
    EXPECT_GT(s.metrics.axes[0].saturation_time_s, 0.02) << type;
    const TimeSeries& log = s.log;
    const std::size_t csw = column(log, "switching_force_x"), ca0 = column(log, "a_0_x");
    const std::size_t cref = column(log, "ref_x"), cpos = column(log, "pos_x");
    double max_switching = 0.0, late_error = 0.0, gain_before = 0.0, gain_after_push = 0.0;
    for (int r = 0; r < log.rows(); ++r) {
      const double* row = log.values.data() + static_cast<std::size_t>(r) * log.columns.size();
      max_switching = std::max(max_switching, std::abs(row[csw]));
      if (row[0] <= 1.0) gain_before = row[ca0];
      if (row[0] <= 1.05) gain_after_push = row[ca0];
      if (row[0] > 2.0) late_error = std::max(late_error, std::abs(row[cref] - row[cpos]));
    }
    // The switching force estimates the disturbance: bounded by the limit plus the
    // feedforward it offsets, never the unbounded ramp of a wound-up integrator.
    constexpr double kSwitchingBoundN = 700.0 + 500.0;
    EXPECT_LT(max_switching, kSwitchingBoundN) << type;
    if (type == "so_rtsm") {
      // The integral gain grew at most by what the unsaturated samples of the push add.
      constexpr double kMaxGainGrowth = 1.0;
      EXPECT_LT(gain_after_push - gain_before, kMaxGainGrowth) << type;
    }
    constexpr double kRecoveredErrorM = 1e-6;
    EXPECT_LT(late_error, kRecoveredErrorM) << type;
  }
}

}  // namespace
}  // namespace feedtune
