// Closed-loop physics: energy balance, PD/PID tracking, anti-windup, determinism, divergence.

#include "sim/simulator.h"

#include "test_support.h"
#include "sim/run_size.h"
#include "trajectory/builtin.h"
#include "trajectory/sampled_trajectory.h"

#include <gtest/gtest.h>

#include <cmath>

namespace feedtune {
namespace {

using testing::butterfly;
using testing::controller;

constexpr double kTs = 1e-4;

SimulationSummary run(const FeedDrive& truth, const DisturbanceSet& d, const Trajectory& traj,
                      const Controller& c, SimulationOptions o = {}) {
  o.sample_time_s = kTs;
  return simulate(truth, d, traj, c, o);
}

TEST(Simulator, EnergyBalanceCloses) {
  // Work of the applied force = kinetic energy change + viscous + Coulomb + disturbance work.
  // The terms are RK4 quadratures of the same steps, so the balance closes to integrator
  // accuracy; 1e-7 of the gross work leaves room for round-off over 4e5 sub-steps.
  constexpr double kRelativeTolerance = 1e-7;
  const FeedDrive drive = paper000_feed_drive();
  DisturbanceSet d;
  d.add(std::make_shared<Paper000Disturbance>(Paper000Disturbance::Form::kReference,
                                              Paper000Disturbance::Coefficients{}), {});
  d.add(std::make_shared<SinusoidalDisturbance>(50.0, 7.0, 0.3), {0});
  const auto c = controller("pid", drive, kTs);
  SimulationOptions o;
  o.initial_offset_m = {1e-4, -2e-4};  // a transient, so kinetic energy matters
  const SimulationSummary s = run(drive, d, *butterfly(), *c, o);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  for (const AxisMetrics& a : s.metrics.axes) {
    const AxisEnergy& e = a.energy;
    const double balance = e.mechanical - (e.kinetic_change + e.viscous + e.coulomb + e.disturbance);
    const double scale = std::abs(e.viscous) + std::abs(e.coulomb) + std::abs(e.disturbance);
    EXPECT_LT(std::abs(balance), kRelativeTolerance * scale) << "balance " << balance;
    EXPECT_GT(e.copper, 0.0);
    EXPECT_GE(e.no_regen(), e.net());
  }
}

TEST(Simulator, EnergyBalanceClosesWithLiteralStateDisturbance) {
  constexpr double kRelativeTolerance = 1e-7;
  const FeedDrive drive = paper000_feed_drive();
  DisturbanceSet d;
  d.add(std::make_shared<Paper000Disturbance>(Paper000Disturbance::Form::kState,
                                              Paper000Disturbance::Coefficients{}), {});
  const auto c = controller("pid", drive, kTs);
  const SimulationSummary s = run(drive, d, *butterfly(), *c);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  for (const AxisMetrics& a : s.metrics.axes) {
    const AxisEnergy& e = a.energy;
    const double balance = e.mechanical - (e.kinetic_change + e.viscous + e.coulomb + e.disturbance);
    EXPECT_LT(std::abs(balance), kRelativeTolerance * (e.viscous + e.coulomb + std::abs(e.disturbance)));
  }
}

TEST(Simulator, PdWithFeedforwardTracksNominalPlantClosely) {
  // Exact nominal plant, no disturbance: only the zero-order hold of the feedforward
  // separates plant and model, so the error stays far below a micrometre.
  constexpr double kMaxErrorM = 0.2e-6;
  const FeedDrive drive = paper000_feed_drive();
  const auto c = controller("pd", drive, kTs);
  const DisturbanceSet none;
  for (const TrajectoryPtr& traj :
       {butterfly(), make_circle(CircleOptions{0.02, 1.0, 2.0, 0.5}), make_heart(HeartOptions{})}) {
    const SimulationSummary s = run(drive, none, *traj, *c);
    ASSERT_EQ(s.status, RunStatus::kCompleted) << traj->name();
    for (const AxisMetrics& a : s.metrics.axes) {
      EXPECT_LT(a.tracking.max_abs, kMaxErrorM) << traj->name();
    }
    EXPECT_LT(s.metrics.contour.exact.max_abs, kMaxErrorM) << traj->name();
  }
}

TEST(Simulator, PdSteadyErrorIsDisturbanceOverStiffness) {
  // A constant force d against a PD loop of stiffness kp leaves e = d / kp. The butterfly's
  // own dynamic error is below 0.1 um, so 1% of the 250 um offset is a fair tolerance.
  constexpr double kRelativeTolerance = 0.01;
  const FeedDrive drive = paper000_feed_drive();
  const double force = 1000.0, kp = 4.0e6;
  const auto c = controller("pd", drive, kTs, {{"kp", kp}});
  DisturbanceSet d;
  d.add(std::make_shared<ConstantDisturbance>(force), {});
  SimulationOptions o;
  o.log_every = 1;
  const SimulationSummary s = run(drive, d, *butterfly(), *c, o);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  // Signed error over the second half of the run, from the log: e = ref - pos.
  const auto& cols = s.log.columns;
  const auto col = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
  };
  for (const std::string axis : {"x", "y"}) {
    double sum = 0.0;
    int count = 0;
    for (std::int64_t r = s.log.rows() / 2; r < s.log.rows(); ++r) {
      const double* row = s.log.values.data() + static_cast<std::size_t>(r) * cols.size();
      sum += row[col("ref_" + axis)] - row[col("pos_" + axis)];
      ++count;
    }
    const double mean_error = sum / count;
    // d opposes positive motion, so the axis lags below the reference: e = +d/kp.
    EXPECT_NEAR(mean_error, force / kp, kRelativeTolerance * force / kp) << axis;
  }
}

TEST(Simulator, PidRemovesConstantDisturbanceError) {
  constexpr double kResidualFraction = 0.01;  // of d/kp, after the integrator has settled
  const FeedDrive drive = paper000_feed_drive();
  const double force = 1000.0, kp = 4.0e6;
  const auto c = controller("pid", drive, kTs, {{"kp", kp}});
  DisturbanceSet d;
  d.add(std::make_shared<ConstantDisturbance>(force), {});
  const SimulationSummary s = run(drive, d, *butterfly(), *c);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  for (const AxisMetrics& a : s.metrics.axes) {
    EXPECT_LT(a.convergence_band_m / 2.0, kResidualFraction * force / kp);
    EXPECT_LT(a.convergence_time_s, 1.0);
  }
}

TEST(Simulator, PidAntiWindupKeepsIntegratorBoundedAndRecovers) {
  // A 1700 N push for 0.1 s against a 1500 N actuator: the loop saturates. With the integrator
  // frozen while it winds up, its force stays near what it held when saturation began, and
  // once the push ends the error returns within the recovery time.
  const FeedDrive drive = paper000_feed_drive();
  const auto c = controller("pid", drive, kTs);
  DisturbanceSet d;
  d.add(std::make_shared<StepDisturbance>(1700.0, 1.0), {0});
  d.add(std::make_shared<StepDisturbance>(-1700.0, 1.1), {0});
  SimulationOptions o;
  o.actuator.force_limit_n = 1500.0;
  o.abort.max_tracking_error_m = 1.0;
  o.log_every = 1;
  const SimulationSummary s = run(drive, d, *butterfly(), *c, o);
  ASSERT_EQ(s.status, RunStatus::kCompleted);
  EXPECT_GT(s.metrics.axes[0].saturation_time_s, 0.09);
  const auto& cols = s.log.columns;
  const auto col = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), n) - cols.begin());
  };
  double max_integral = 0.0, late_error = 0.0;
  for (int r = 0; r < s.log.rows(); ++r) {
    const double* row = s.log.values.data() + static_cast<std::size_t>(r) * cols.size();
    max_integral = std::max(max_integral, std::abs(row[col("integral_force_x")]));
    if (row[0] > 2.1) late_error = std::max(late_error, std::abs(row[col("ref_x")] - row[col("pos_x")]));
  }
  // Bounded: no more than the actuator limit plus the largest feedforward on the butterfly.
  constexpr double kIntegralBoundN = 1500.0 + 500.0;
  EXPECT_LT(max_integral, kIntegralBoundN);
  constexpr double kRecoveredErrorM = 1e-6;  // 1 s after the push ended
  EXPECT_LT(late_error, kRecoveredErrorM);
}

TEST(Simulator, RerunIsBitIdentical) {
  const FeedDrive drive = paper000_feed_drive();
  const auto c = controller("pid", drive, kTs);
  DisturbanceSet d;
  d.add(std::make_shared<RandomDisturbance>(20.0, 1.0, 200.0, 32, 7), {});
  SimulationOptions o;
  o.sensor.kind = SensorKind::kRealistic;
  o.sensor.noise_std_m = 0.2e-6;
  o.seed = 42;
  o.duration_s = 2.0;
  const SimulationSummary a = run(drive, d, *butterfly(), *c, o);
  const SimulationSummary b = run(drive, d, *butterfly(), *c, o);
  EXPECT_EQ(a.metrics.axes[0].tracking.rms, b.metrics.axes[0].tracking.rms);
  EXPECT_EQ(a.metrics.axes[1].energy.net(), b.metrics.axes[1].energy.net());
  EXPECT_EQ(a.metrics.contour.exact.max_abs, b.metrics.contour.exact.max_abs);
  o.seed = 43;
  const SimulationSummary other = run(drive, d, *butterfly(), *c, o);
  EXPECT_NE(a.metrics.axes[0].tracking.rms, other.metrics.axes[0].tracking.rms);
}

// A run on a SampledTrajectory (the tuner's precomputed references) is the run on the path
// itself, bit for bit: the table answers the simulator's grid and midpoint times with the
// path's own values, the contour search's other times go to the path. Checked on paths with
// dear evaluations (butterfly, cardioid) and a cusp, with the realistic sensor, a random
// disturbance, the exact contour error, and a duration past the path's end (the clamped tail).
TEST(Simulator, RunOnSampledReferencesIsBitIdentical) {
  const FeedDrive drive = paper000_feed_drive();
  DisturbanceSet d;
  d.add(std::make_shared<RandomDisturbance>(20.0, 1.0, 200.0, 32, 7), {});
  const std::vector<TrajectoryPtr> paths = {butterfly(), make_cardioid(CardioidOptions{})};
  for (const std::string type : {"pd", "pid"}) {
    for (const TrajectoryPtr& path : paths) {
      const auto c = controller(type, drive, kTs);
      SimulationOptions o;
      o.sensor.kind = SensorKind::kRealistic;
      o.sensor.noise_std_m = 0.2e-6;
      o.metrics.contour = true;
      o.duration_s = path->duration() + 0.05;
      o.log_every = 7;
      o.sample_time_s = kTs;
      const std::int64_t samples = sample_count(o.duration_s, kTs);
      const SampledTrajectory sampled(path, kTs, samples);
      // The table's own answers: the grid and midpoints from it, another time from the path.
      EXPECT_EQ(sampled.evaluate(0.0).velocity, path->evaluate(0.0).velocity);
      EXPECT_EQ(sampled.evaluate(17.0 * kTs + 0.5 * kTs).jerk, path->evaluate(17.0 * kTs + 0.5 * kTs).jerk);
      EXPECT_EQ(sampled.evaluate(0.123456789).position, path->evaluate(0.123456789).position);
      const SimulationSummary a = run(drive, d, *path, *c, o);
      const SimulationSummary b = run(drive, d, sampled, *c, o);
      const std::string label = type + " on " + std::string(path->name());
      ASSERT_EQ(a.status, RunStatus::kCompleted) << label << ": " << a.reason;
      EXPECT_EQ(a.log.values, b.log.values) << label;
      EXPECT_EQ(a.metrics.contour.exact.rms, b.metrics.contour.exact.rms) << label;
      EXPECT_EQ(a.metrics.contour.exact.max_abs, b.metrics.contour.exact.max_abs) << label;
      for (std::size_t axis = 0; axis < 2; ++axis) {
        EXPECT_EQ(a.metrics.axes[axis].tracking.rms, b.metrics.axes[axis].tracking.rms) << label;
        EXPECT_EQ(a.metrics.axes[axis].energy.ideal, b.metrics.axes[axis].energy.ideal) << label;
        EXPECT_EQ(a.metrics.axes[axis].energy.net(), b.metrics.axes[axis].energy.net()) << label;
      }
    }
  }
}

TEST(Simulator, UnstableLoopIsAResultNotACrash) {
  const FeedDrive drive = paper000_feed_drive();
  // kd Ts / m = 11 >> 2: the sampled derivative loop is violently unstable.
  const auto c = controller("pd", drive, kTs, {{"kp", 1e9}, {"kd", 1e7}});
  const DisturbanceSet none;
  SimulationOptions o;
  o.initial_offset_m = {1e-6, 0.0};
  SimulationSummary s;
  ASSERT_NO_THROW(s = run(drive, none, *butterfly(), *c, o));
  EXPECT_NE(s.status, RunStatus::kCompleted);
  EXPECT_FALSE(s.reason.empty());
  EXPECT_LT(s.end_time_s, 1.0);
}

TEST(Simulator, RealisticSensorQuantisesPositions) {
  const FeedDrive drive = paper000_feed_drive();
  SensorModel m;
  m.kind = SensorKind::kRealistic;
  m.encoder_resolution_m = 0.5e-6;
  SensorState sensor(m, kTs, 1, paper000_feed_drive());
  const double q0[2] = {0.0, 0.0};
  sensor.reset(2, q0);
  for (int k = 1; k < 100; ++k) {
    const double q = 1e-3 * std::sin(0.01 * k);
    const AxisMeasurement y = sensor.measure(0, q, 0.0, 0.0);
    const double counts = y.position / m.encoder_resolution_m;
    EXPECT_NEAR(counts, std::round(counts), 1e-9);
    EXPECT_LE(std::abs(y.position - q), 0.5 * m.encoder_resolution_m + 1e-15);
  }
}

TEST(Simulator, RealisticSensorEstimatesVelocityOfRamp) {
  // A constant-velocity ramp: after the filters settle, velocity estimate equals the slope
  // to within one count per sample (quantisation) and the acceleration estimate is near 0.
  SensorModel m;
  m.kind = SensorKind::kRealistic;
  SensorState sensor(m, kTs, 1, paper000_feed_drive());
  const double q0[1] = {0.0};
  sensor.reset(1, q0);
  const double speed = 0.05;
  AxisMeasurement y;
  for (int k = 1; k <= 2000; ++k) y = sensor.measure(0, speed * k * kTs, speed, 0.0);
  EXPECT_NEAR(y.velocity, speed, 0.5e-6 / kTs);
  EXPECT_NEAR(y.acceleration, 0.0, 0.5);
}

TEST(Simulator, ComputationDelayDegradesTracking) {
  const FeedDrive drive = paper000_feed_drive();
  const auto c = controller("pd", drive, kTs);
  DisturbanceSet d;
  d.add(std::make_shared<SinusoidalDisturbance>(200.0, 20.0, 0.0), {});
  SimulationOptions o;
  const SimulationSummary fast = run(drive, d, *butterfly(), *c, o);
  o.actuator.computation_delay = true;
  const SimulationSummary slow = run(drive, d, *butterfly(), *c, o);
  EXPECT_GT(slow.metrics.axes[0].tracking.rms, fast.metrics.axes[0].tracking.rms);
}

TEST(Simulator, ValidationRejectsStiffFrictionForSubstep) {
  FeedDrive drive = paper000_feed_drive();
  drive.friction.velocity_scale = 1e-8;
  const auto c = controller("pd", paper000_feed_drive(), kTs);
  SimulationOptions o;
  o.sample_time_s = kTs;
  EXPECT_NE(validate(o, drive, *c, *butterfly()).find("too stiff"), std::string::npos);
  EXPECT_THROW(simulate(drive, DisturbanceSet{}, *butterfly(), *c, o), std::invalid_argument);
}

}  // namespace
}  // namespace feedtune

namespace feedtune {
namespace {

TEST(Simulator, ObserverRecoversAccelerationAndDisturbance) {
  // A single axis of the nominal plant pushed by a known force against a 300 N constant
  // disturbance, integrated finely here; the observer sees only an exact (unquantised)
  // position. Its model is exact and the disturbance constant, so after the 500 Hz observer
  // settles (a few ms) its velocity and acceleration match the truth up to its forward-Euler
  // discretisation, a fraction of a percent of the signals' amplitude. Near velocity
  // reversals the smooth friction's slope L / v_s turns a 10 um/s velocity error into tens of
  // newtons, so the acceleration is judged in RMS and away from reversals (|v| > 1 mm/s).
  const FeedDrive drive = paper000_feed_drive();
  const AxisParameters& p = drive.axes[0];
  SensorModel m;
  m.kind = SensorKind::kObserver;
  m.encoder_resolution_m = 0.0;
  m.observer_bandwidth_hz = 500.0;
  constexpr double kObserverTs = 5e-5, kDisturbanceN = 300.0;
  SensorState sensor(m, kObserverTs, 1, drive);
  double q = 0.0, v = 0.0;
  sensor.reset(1, &q);
  const auto force_at = [](double t) { return 600.0 * std::sin(2.0 * 3.141592653589793 * 3.0 * t); };
  const auto accel = [&](double vv, double tau) {
    return (tau - friction_force(p, drive.friction, vv) - kDisturbanceN) / p.mass;
  };
  double worst_v = 0.0, worst_a = 0.0, max_a = 0.0, sum_sq_a = 0.0;
  int count = 0;
  double tau_prev = 0.0;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * kObserverTs;
    const AxisMeasurement y = sensor.measure(0, q, v, 0.0);
    const double a_true = accel(v, tau_prev);  // acceleration at t_k- with the previous force
    if (t > 0.05) {
      worst_v = std::max(worst_v, std::abs(y.velocity - v));
      if (std::abs(v) > 1e-3) worst_a = std::max(worst_a, std::abs(y.acceleration - a_true));
      sum_sq_a += (y.acceleration - a_true) * (y.acceleration - a_true);
      ++count;
      max_a = std::max(max_a, std::abs(a_true));
    }
    const double tau = force_at(t);
    sensor.apply(0, tau);
    tau_prev = tau;
    constexpr int kFine = 10;
    for (int j = 0; j < kFine; ++j) {
      const double h = kObserverTs / kFine;
      const double k1v = accel(v, tau), k1q = v;
      const double k2v = accel(v + 0.5 * h * k1v, tau), k2q = v + 0.5 * h * k1v;
      const double k3v = accel(v + 0.5 * h * k2v, tau), k3q = v + 0.5 * h * k2v;
      const double k4v = accel(v + h * k3v, tau), k4q = v + h * k3v;
      q += h / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q);
      v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    }
  }
  constexpr double kRelativeTolerance = 0.01;
  EXPECT_LT(worst_a, kRelativeTolerance * max_a) << "max |a| " << max_a;
  EXPECT_LT(std::sqrt(sum_sq_a / count), kRelativeTolerance * max_a);
  EXPECT_LT(worst_v, kRelativeTolerance * max_a / (2.0 * 3.141592653589793 * 3.0));
}

}  // namespace
}  // namespace feedtune
