// System identification (issue 6): recovery of known parameters from synthetic logs of the
// simulator, interval coverage, robustness to outlier bursts, the round trip through the
// scenario plant block and the simulator, joint logs, and `feedtune identify` end to end.
//
// Synthetic logs: the simulator runs PD on the butterfly at 20 kHz with a realistic encoder of
// 0.5 um (optionally with white position noise before quantisation); the true plant is paper
// 000's nominal plant with a mismatch (the PD only knows the nominal one) plus constant bias
// forces. The simulator's log holds the true position, so the encoder is replayed
// (SensorState with the run's seed) to get exactly what the controller measured: the logs
// carry the measured position and the applied force, as a real machine's would.

#include "plant/feed_drive_plant.h"
#include "controller/controller.h"
#include "core/input_error.h"
#include "identification/axis_model.h"
#include "identification/identify.h"
#include "io/identification_json.h"
#include "io/log_csv.h"
#include "io/results_json.h"
#include "io/scenario_json.h"
#include "test_support.h"

#include <fmt/format.h>
#include "cli_support.h"
#include "sanitizer.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <span>
#include <string>
#include <vector>

namespace feedtune {
namespace {

namespace fs = std::filesystem;

// Under AddressSanitizer and UBSan (CI runs the suite there too) Jet arithmetic is some 30x
// slower: the tests then run shorter logs and fewer seeds, to check memory and undefined
// behaviour; the statistical assertions (10 s recovery, 20-log coverage) run in the Release
// suite.
using testing::kSanitized;

// Issue 6: on the 10 s log both estimators recover m and c within 1% and L within 3%.
constexpr double kMassTolerance = 0.01;
constexpr double kViscousTolerance = 0.01;
constexpr double kCoulombTolerance = 0.03;
// Not in the issue: the bias too, within 2% of its 25 N / 15 N.
constexpr double kBiasTolerance = 0.02;
// Issue 6: 95% intervals contain the truth for at least 17 of 20 seeded logs.
constexpr int kCoverageLogs = 20;
constexpr int kCoverageRequired = 17;

struct SyntheticLog {
  double duration_s = 10.0;
  double period_s = 10.0;        // butterfly period (the whole path in period_s)
  double sample_time_s = 5e-5;   // 20 kHz
  double resolution_m = 0.5e-6;  // encoder count
  double noise_std_m = 0.0;      // white position noise before quantisation
  std::uint64_t seed = 1;
};

struct Truth {
  FeedDrive drive;
  std::vector<double> bias;  // [N] per axis
  double value(std::size_t axis, int parameter) const {
    const AxisParameters& a = drive.axes[axis];
    switch (parameter) {
      case kMassIndex:
        return a.mass;
      case kViscousIndex:
        return a.viscous;
      case kCoulombIndex:
        return a.coulomb;
      default:
        return bias[axis];
    }
  }
};

Truth synthetic_truth() {
  Truth t;
  t.drive = apply_mismatch(paper000_feed_drive(), ParameterMismatch{0.1, -0.1, 0.2}, {});
  t.bias = {25.0, -15.0};
  return t;
}

struct SimulatedLog {
  MotionLog log;              // measured positions, applied forces
  SimulationSummary summary;  // the simulator's own log (true positions)
  SimulationOptions options;
};

SimulatedLog make_run(const Truth& truth, const SyntheticLog& s) {
  const FeedDrive nominal = paper000_feed_drive();
  DisturbanceSet dist;
  for (int i = 0; i < 2; ++i)
    dist.add(std::make_shared<ConstantDisturbance>(truth.bias[static_cast<std::size_t>(i)]), {i});
  const TrajectoryPtr traj = make_butterfly(ButterflyOptions{s.period_s, 0.010});
  const ControllerPtr pd = testing::controller("pd", nominal, s.sample_time_s);
  SimulatedLog run;
  SimulationOptions& o = run.options;
  o.duration_s = s.duration_s;
  o.sample_time_s = s.sample_time_s;
  o.sensor.kind = SensorKind::kRealistic;
  o.sensor.encoder_resolution_m = s.resolution_m;
  o.sensor.noise_std_m = s.noise_std_m;
  o.seed = s.seed;
  o.log_every = 1;
  run.summary = simulate(truth.drive, dist, *traj, *pd, o);
  EXPECT_EQ(run.summary.status, RunStatus::kCompleted) << run.summary.reason;
  const TimeSeries& log = run.summary.log;
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(log.columns.begin(), log.columns.end(), name) -
                                    log.columns.begin());
  };
  const std::size_t width = log.columns.size();
  MotionLog& m = run.log;
  m.file = fmt::format("synthetic seed {}", s.seed);
  m.sample_time_s = s.sample_time_s;
  SensorState sensor(o.sensor, s.sample_time_s, s.seed, nominal);
  const double q0[2] = {log.values[col("pos_x")], log.values[col("pos_y")]};
  sensor.reset(2, q0);
  m.axes.resize(2);
  m.axes[0].axis = "x";
  m.axes[1].axis = "y";
  for (std::size_t r = 0; r < static_cast<std::size_t>(log.rows()); ++r) {
    const double* row = log.values.data() + r * width;
    m.time_s.push_back(row[col("t")]);
    for (int i = 0; i < 2; ++i) {
      const std::string a = i == 0 ? "x" : "y";
      const auto ui = static_cast<std::size_t>(i);
      m.axes[ui].position_m.push_back(sensor.measure(i, row[col("pos_" + a)], 0.0, 0.0).position);
      m.axes[ui].force_n.push_back(row[col("force_" + a)]);
    }
  }
  return run;
}

MotionLog make_log(const Truth& truth, const SyntheticLog& s) { return make_run(truth, s).log; }

/// A short log (2 s, the whole butterfly at 5x speed; its first half under the sanitizers) for
/// the tests that need many fits.
SyntheticLog short_log(std::uint64_t seed, double noise_std_m) {
  SyntheticLog s;
  s.duration_s = kSanitized ? 1.0 : 2.0;
  s.period_s = 2.0;
  s.noise_std_m = noise_std_m;
  s.seed = seed;
  return s;
}

IdentificationOptions test_options() {
  IdentificationOptions o;
  o.threads = 2;
  return o;
}

double relative_error(const AxisIdentification& a, const Truth& t, std::size_t axis,
                      int parameter) {
  const double truth = t.value(axis, parameter);
  return (a.parameter(parameter).value - truth) / std::abs(truth);
}

// The identification model's acceleration is the plant's (axis_acceleration, feed_drive.h) with
// the bias as its disturbance, bit for bit, on values and on Jet derivatives: its shorter form
// (no state feedback) must not change a single RK4 step against the simulator.
TEST(IdentificationTest, ModelAccelerationIsThePlantsBitForBit) {
  using Jet = ceres::Jet<double, 4>;
  AxisModelOptions o;
  std::uint64_t state = 12345;
  const auto uniform = [&](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  for (int trial = 0; trial < 1000; ++trial) {
    Jet theta[kMaxModelParameters];
    const double values[4] = {uniform(1.0, 100.0), uniform(0.0, 50.0), uniform(0.0, 30.0),
                              uniform(-20.0, 20.0)};
    for (int i = 0; i < 4; ++i) theta[i] = Jet(values[i], i);
    theta[kStribeckIndex] = Jet(0.0);
    const Jet q(uniform(-0.1, 0.1)), v(uniform(-1e-4, 1e-4) * (trial % 2 ? 1.0 : 1e4));
    const double force = uniform(-500.0, 500.0);
    AxisParametersT<Jet> p;
    p.mass = theta[kMassIndex];
    p.viscous = theta[kViscousIndex];
    p.coulomb = theta[kCoulombIndex];
    AxisDisturbanceT<Jet> d;
    d.exogenous = theta[kBiasIndex];
    const Jet plant = axis_acceleration(p, o.friction, d, q, v, Jet(force));
    const Jet model = model_acceleration(o, theta, q, v, Jet(force));
    ASSERT_EQ(model.a, plant.a) << trial;
    for (int i = 0; i < 4; ++i) ASSERT_EQ(model.v[i], plant.v[i]) << trial << " derivative " << i;
  }
}

TEST(IdentificationTest, BothEstimatorsRecoverThePlantFromA10SecondLog) {
  const Truth truth = synthetic_truth();
  MotionLog log = make_log(truth, kSanitized ? short_log(1, 0.0) : SyntheticLog{});
  if (kSanitized) log.axes.resize(1);
  const IdentificationSummary s = identify({log}, {}, test_options());
  ASSERT_EQ(s.estimators.size(), 2u);
  for (const EstimatorResult& e : s.estimators) {
    fmt::print("{}: {:.3g} s for {} axes\n", to_string(e.estimator), e.wall_time_s, e.axes.size());
    for (std::size_t a = 0; a < e.axes.size(); ++a) {
      const AxisIdentification& ax = e.axes[a];
      SCOPED_TRACE(fmt::format("{} axis {}", to_string(e.estimator), ax.axis));
      fmt::print(
          "  axis {} ({:.3g} s): mass {:+.4f}%, viscous {:+.4f}%, coulomb {:+.4f}%, bias {:+.4f}%, "
          "fit {:.4f}%\n",
          ax.axis, ax.wall_time_s, 100 * relative_error(ax, truth, a, kMassIndex),
          100 * relative_error(ax, truth, a, kViscousIndex),
          100 * relative_error(ax, truth, a, kCoulombIndex),
          100 * relative_error(ax, truth, a, kBiasIndex), ax.fits[0].fit_percent);
      EXPECT_LT(std::abs(relative_error(ax, truth, a, kMassIndex)), kMassTolerance);
      EXPECT_LT(std::abs(relative_error(ax, truth, a, kViscousIndex)), kViscousTolerance);
      EXPECT_LT(std::abs(relative_error(ax, truth, a, kCoulombIndex)), kCoulombTolerance);
      EXPECT_LT(std::abs(relative_error(ax, truth, a, kBiasIndex)), kBiasTolerance);
      EXPECT_TRUE(ax.solver.usable) << ax.solver.brief_report;
      EXPECT_TRUE(ax.covariance.available) << ax.covariance.message;
      EXPECT_FALSE(ax.solver.brief_report.empty());
    }
  }
}

// Coverage on 2 s logs rather than 10 s ones to keep the suite quick (20 logs, both
// estimators); 1 um of white position noise before the 0.5 um quantisation, which the
// controller sees too (closed-loop noise, as on a machine). Axis x.
TEST(IdentificationTest, NinetyFivePercentIntervalsCoverTheTruth) {
  const Truth truth = synthetic_truth();
  int inside[2][4] = {};
  const int logs = kSanitized ? 3 : kCoverageLogs;
  for (int seed = 1; seed <= logs; ++seed) {
    MotionLog log = make_log(truth, short_log(static_cast<std::uint64_t>(seed), 1e-6));
    log.axes.resize(1);
    const IdentificationSummary s = identify({log}, {}, test_options());
    for (std::size_t e = 0; e < 2; ++e) {
      const AxisIdentification& ax = s.estimators[e].axes[0];
      ASSERT_TRUE(ax.covariance.available) << ax.covariance.message;
      for (int i = 0; i < 4; ++i) {
        const ParameterEstimate& p = ax.parameter(i);
        const double t = truth.value(0, i);
        if (p.lower <= t && t <= p.upper) ++inside[e][i];
      }
    }
  }
  for (std::size_t e = 0; e < 2; ++e) {
    fmt::print(
        "{}: truth inside the 95% interval in {}/{} (mass) {}/{} (viscous) {}/{} (coulomb) {}/{} "
        "(bias)\n",
        e == 0 ? "equation_error" : "simulation_error", inside[e][0], logs, inside[e][1], logs,
        inside[e][2], logs, inside[e][3], logs);
    if (kSanitized) continue;
    for (int i = 0; i < 4; ++i) {
      EXPECT_GE(inside[e][i], kCoverageRequired)
          << (e == 0 ? "equation error, " : "simulation error, ") << parameter_name(i);
    }
  }
}

// An encoder glitch: 10 ms of positions 0.2 mm off, then 2.5 ms 0.1 mm off the other way.
TEST(IdentificationTest, AnOutlierBurstBiasesLeastSquaresButNotTheRobustFit) {
  // Least squares is visibly biased: at least this much on some parameter (its intervals
  // are a thousand times narrower) ...
  constexpr double kLeastSquaresBiasEquation = 0.01;
  constexpr double kLeastSquaresBiasSimulation = 5e-4;
  // ... and the robust fits stay where the clean log puts them (below 1e-4 on this log).
  constexpr double kRobustTolerance = 5e-4;
  const Truth truth = synthetic_truth();
  SyntheticLog spec = short_log(1, 0.0);
  spec.duration_s = 2.0;  // the whole path, also under the sanitizers
  MotionLog log = make_log(truth, spec);
  log.axes.resize(1);
  std::vector<double>& q = log.axes[0].position_m;
  const std::size_t n = q.size();
  for (std::size_t k = 3 * n / 8; k < 3 * n / 8 + 200; ++k) q[k] += 2e-4;
  for (std::size_t k = 3 * n / 4; k < 3 * n / 4 + 50; ++k) q[k] -= 1e-4;

  const auto worst = [&](const AxisIdentification& a) {
    double w = 0.0;
    for (int i = 0; i < 4; ++i) w = std::max(w, std::abs(relative_error(a, truth, 0, i)));
    return w;
  };
  IdentificationOptions o = test_options();
  const IdentificationSummary ls = identify({log}, {}, o);
  EXPECT_GT(worst(ls.estimators[0].axes[0]), kLeastSquaresBiasEquation);
  EXPECT_GT(worst(ls.estimators[1].axes[0]), kLeastSquaresBiasSimulation);
  for (RobustLoss loss : {RobustLoss::kHuber, RobustLoss::kCauchy}) {
    if (kSanitized && loss == RobustLoss::kCauchy) continue;  // the same code path as Huber's
    o.loss = loss;
    const IdentificationSummary robust = identify({log}, {}, o);
    for (const EstimatorResult& e : robust.estimators) {
      EXPECT_LT(worst(e.axes[0]), kRobustTolerance)
          << to_string(loss) << " " << to_string(e.estimator);
    }
  }
}

/// Replays recorded forces open loop: the controller that makes the simulator a free-running
/// model of the log.
class ForceReplay final : public Controller {
 public:
  ForceReplay(const FeedDrive& nominal, double ts, std::vector<std::vector<double>> forces)
      : Controller("replay", GainVector({}), nominal, ts), forces_(std::move(forces)) {}
  std::vector<std::string> state_names() const override { return {}; }
  std::vector<std::string> signal_names() const override { return {}; }
  void initialize(ControllerState&, const ControllerInput&) const override {}
  void compute(ControllerState&, const ControllerInput& in,
               std::span<double> force) const override {
    const auto k = static_cast<std::size_t>(std::llround(in.time / sample_time()));
    for (std::size_t i = 0; i < force.size(); ++i)
      force[i] = k < forces_[i].size() ? forces_[i][k] : 0.0;
  }

 private:
  std::vector<std::vector<double>> forces_;
};

std::vector<double> column(const TimeSeries& series, const std::string& name) {
  const auto c = static_cast<std::size_t>(
      std::find(series.columns.begin(), series.columns.end(), name) - series.columns.begin());
  std::vector<double> out;
  for (std::size_t r = 0; r < static_cast<std::size_t>(series.rows()); ++r) {
    out.push_back(series.values[r * series.columns.size() + c]);
  }
  return out;
}

// Identify, write the plant block, read it back as a scenario, simulate with it: with the
// recorded forces the simulated positions match the log to the fit percentage reported, and
// closed loop (the log's PD, encoder and seed) at least as well.
TEST(IdentificationTest, RoundTripThroughThePlantBlockAndTheSimulator) {
  // The replay starts at rest while the reported fit starts from the fitted state: a
  // fraction of a percentage point apart at most.
  constexpr double kFitAgreement = 0.1;
  const Truth truth = synthetic_truth();
  const SyntheticLog spec = short_log(3, 1e-6);
  const SimulatedLog run = make_run(truth, spec);
  const IdentificationOptions o = test_options();
  const IdentificationSummary s = identify({run.log}, {}, o);
  const nlohmann::ordered_json doc =
      identification_results_json(s, {run.log}, {}, LogFormat{}, o, make_context());

  nlohmann::json scenario = {{"name", "identified"},
                             {"sample_time_s", spec.sample_time_s},
                             {"duration_s", spec.duration_s},
                             {"trajectory", {{"kind", "butterfly"}, {"period_s", spec.period_s}}},
                             {"controllers", {{{"type", "pd"}}}}};
  scenario["plant"] = nlohmann::json::parse(doc["plant"].dump());
  scenario["disturbances"] = nlohmann::json::parse(doc["disturbances"].dump());
  const Scenario identified = parse_scenario(scenario, "identified.json", ".");
  const EstimatorResult& result = s.result();
  for (int i = 0; i < 2; ++i) {
    EXPECT_DOUBLE_EQ(as_feed_drive(*identified.truth).axes[static_cast<std::size_t>(i)].mass,
                     result.axes[static_cast<std::size_t>(i)].parameter(kMassIndex).value);
  }

  // Open loop: the recorded forces into the identified plant.
  std::vector<std::vector<double>> forces = {run.log.axes[0].force_n, run.log.axes[1].force_n};
  const auto replay = std::make_shared<ForceReplay>(as_feed_drive(*identified.nominal), spec.sample_time_s, forces);
  SimulationOptions replay_options = identified.options;
  replay_options.log_every = 1;
  const PathSample start = identified.trajectory->evaluate(0.0);
  replay_options.initial_offset_m = {run.log.axes[0].position_m[0] - start.position[0],
                                     run.log.axes[1].position_m[0] - start.position[1]};
  const SimulationSummary open = simulate(*identified.truth, identified.disturbances,
                                          *identified.trajectory, *replay, replay_options);
  ASSERT_EQ(open.status, RunStatus::kCompleted) << open.reason;

  // Closed loop: the log's controller (PD on the nominal plant), encoder and seed.
  SimulationOptions closed_options = run.options;
  const ControllerPtr pd = testing::controller("pd", paper000_feed_drive(), spec.sample_time_s);
  const SimulationSummary closed = simulate(*identified.truth, identified.disturbances,
                                            *identified.trajectory, *pd, closed_options);
  ASSERT_EQ(closed.status, RunStatus::kCompleted) << closed.reason;

  for (std::size_t i = 0; i < 2; ++i) {
    const std::string a = i == 0 ? "x" : "y";
    const std::vector<double> open_q = column(open.log, "pos_" + a);
    const std::vector<double> closed_q = column(closed.log, "pos_" + a);
    // The simulator and the identification's own model are the same dynamics, step for step.
    std::array<double, kMaxModelParameters> theta{};
    for (int p = 0; p < 4; ++p)
      theta[static_cast<std::size_t>(p)] = result.axes[i].parameter(p).value;
    const std::vector<double> model_q = simulate_model(o.model, theta.data(), open_q[0], 0.0,
                                                       run.log.axes[i].force_n, spec.sample_time_s);
    double worst = 0.0;
    for (std::size_t k = 0; k < model_q.size(); ++k)
      worst = std::max(worst, std::abs(model_q[k] - open_q[k]));
    EXPECT_LT(worst, 1e-9) << a;

    const double reported = result.axes[i].fits[0].fit_percent;
    const double open_fit = fit_percent(run.log.axes[i].position_m, open_q);
    const double closed_fit = fit_percent(run.log.axes[i].position_m, closed_q);
    fmt::print(
        "axis {}: reported fit {:.4f}%, replay through the plant block {:.4f}%, closed loop "
        "{:.5f}%\n",
        a, reported, open_fit, closed_fit);
    EXPECT_NEAR(open_fit, reported, kFitAgreement) << a;
    EXPECT_GE(closed_fit, reported - kFitAgreement) << a;
  }
}

TEST(IdentificationTest, FitsSeveralLogsJointlyAndScoresHeldOutLogs) {
  const Truth truth = synthetic_truth();
  const MotionLog a = make_log(truth, short_log(11, 1e-6));
  const MotionLog b = make_log(truth, short_log(12, 1e-6));
  const MotionLog held = make_log(truth, short_log(13, 1e-6));
  const IdentificationSummary s = identify({a, b}, {held}, test_options());
  const IdentificationSummary single = identify({a}, {}, test_options());
  for (std::size_t e = 0; e < 2; ++e) {
    for (std::size_t i = 0; i < 2; ++i) {
      const AxisIdentification& ax = s.estimators[e].axes[i];
      ASSERT_EQ(ax.fits.size(), 3u);
      EXPECT_FALSE(ax.fits[0].held_out);
      EXPECT_TRUE(ax.fits[2].held_out);
      EXPECT_GT(ax.fits[2].fit_percent, 90.0) << ax.axis;
      for (int p = 0; p < 4; ++p) {
        EXPECT_LT(std::abs(relative_error(ax, truth, i, p)), 1e-3);
        // Twice the data: intervals about 1/sqrt(2) as wide. Only for the simulation error: the
        // equation error's batch-means standard errors rest on a few dozen blocks and are
        // themselves uncertain by tens of percent.
        if (e == 1) {
          const double ratio = ax.parameter(p).standard_error /
                               single.estimators[e].axes[i].parameter(p).standard_error;
          EXPECT_NEAR(ratio, std::sqrt(0.5), 0.1) << parameter_name(p);
        }
      }
    }
  }
  EXPECT_EQ(s.estimators[1].axes[0].segments, 2 * single.estimators[1].axes[0].segments);
}

TEST(IdentificationTest, AStribeckTermOnAPlantWithoutOneStaysSmall) {
  const Truth truth = synthetic_truth();
  MotionLog log = make_log(truth, short_log(5, 1e-6));
  log.axes.resize(1);
  IdentificationOptions o = test_options();
  o.model.stribeck = true;
  const IdentificationSummary s = identify({log}, {}, o);
  for (const EstimatorResult& e : s.estimators) {
    const AxisIdentification& ax = e.axes[0];
    ASSERT_EQ(ax.parameters.size(), 5u);
    EXPECT_TRUE(ax.covariance.available) << to_string(e.estimator) << ": " << ax.covariance.message;
    EXPECT_LT(ax.parameter(kStribeckIndex).value, 0.01 * truth.value(0, kCoulombIndex))
        << to_string(e.estimator);
    for (int p = 0; p < 4; ++p)
      EXPECT_LT(std::abs(relative_error(ax, truth, 0, p)), 1e-2) << parameter_name(p);
  }
}

// A log where the axis only ever moves one way cannot separate Coulomb friction from the
// bias: that is a result (no covariance, with the reason), not an exception.
TEST(IdentificationTest, AnUnexcitedParameterIsReportedNotThrown) {
  const double ts = 5e-5;
  const AxisModelOptions model;
  const std::array<double, kMaxModelParameters> theta = {90.0, 450.0, 50.0, 10.0, 0.0};
  MotionLog log;
  log.file = "one_way";
  log.sample_time_s = ts;
  log.axes.resize(1);
  log.axes[0].axis = "x";
  for (int k = 0; k < 20000; ++k) {
    log.time_s.push_back(k * ts);
    log.axes[0].force_n.push_back(200.0 + 100.0 * std::sin(2.0 * 3.14159265358979 * 3.0 * k * ts));
  }
  log.axes[0].position_m = simulate_model(model, theta.data(), 0.0, 0.2, log.axes[0].force_n, ts);
  IdentificationSummary s;
  ASSERT_NO_THROW(s = identify({log}, {}, test_options()));
  for (const EstimatorResult& e : s.estimators) {
    EXPECT_FALSE(e.axes[0].covariance.available) << to_string(e.estimator);
    EXPECT_NE(e.axes[0].covariance.message.find("rank deficient"), std::string::npos);
    EXPECT_TRUE(std::isnan(e.axes[0].parameter(kCoulombIndex).standard_error));
  }
  // A failed fit (README, "Failed fits"), naming the two it cannot tell apart; no blocks
  // unless accepted.
  for (const EstimatorResult& e : s.estimators) {
    bool named = false;
    for (const FitProblem& p : e.axes[0].problems) {
      named = named || (p.reason == "rank_deficient" && p.parameters.size() == 2 &&
                        std::count(p.parameters.begin(), p.parameters.end(), "coulomb_n") == 1 &&
                        std::count(p.parameters.begin(), p.parameters.end(), "bias_n") == 1);
    }
    EXPECT_TRUE(named) << to_string(e.estimator);
  }
  EXPECT_TRUE(s.failed());
  const nlohmann::ordered_json doc =
      identification_results_json(s, {log}, {}, LogFormat{}, test_options(), make_context());
  EXPECT_EQ(doc["status"], "failed");
  EXPECT_FALSE(doc.contains("plant"));
  EXPECT_FALSE(doc.contains("uncertainty"));
  const nlohmann::ordered_json accepted =
      identification_results_json(s, {log}, {}, LogFormat{}, test_options(), make_context(), true);
  EXPECT_TRUE(accepted["accepted_failed"].get<bool>());
  EXPECT_FALSE(accepted["uncertainty"]["axes"][0]["covariance_available"].get<bool>());
}

TEST(IdentificationTest, ALogWithoutMotionIsRejected) {
  MotionLog log;
  log.file = "still";
  log.sample_time_s = 1e-3;
  log.axes.resize(1);
  log.axes[0].axis = "x";
  for (int k = 0; k < 1000; ++k) {
    log.time_s.push_back(k * 1e-3);
    log.axes[0].position_m.push_back(0.0);
    log.axes[0].force_n.push_back(0.0);
  }
  try {
    identify({log}, {}, test_options());
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("does not excite the axis"), std::string::npos)
        << e.what();
  }
}

// The document's plant, disturbances and uncertainty blocks are scenario syntax: they parse.
TEST(IdentificationTest, ResultsDocumentBlocksDropIntoAScenario) {
  const Truth truth = synthetic_truth();
  const MotionLog log = make_log(truth, short_log(7, 1e-6));
  const IdentificationOptions o = test_options();
  const IdentificationSummary s = identify({log}, {}, o);
  const nlohmann::json doc = nlohmann::json::parse(
      identification_results_json(s, {log}, {}, LogFormat{}, o, make_context({{"cli11", "test"}}))
          .dump());
  EXPECT_EQ(doc["schema_version"], kIdentificationSchemaVersion);
  EXPECT_EQ(doc["kind"], "identify");
  EXPECT_TRUE(doc["context"].contains("git_revision"));
  EXPECT_TRUE(doc["context"]["libraries"].contains("ceres"));
  EXPECT_EQ(doc["selected_estimator"], "simulation_error");
  ASSERT_EQ(doc["estimators"].size(), 2u);
  const nlohmann::json& x = doc["estimators"][1]["axes"][0];
  EXPECT_NE(x["solver"]["brief_report"].get<std::string>().find("Ceres Solver Report"),
            std::string::npos);
  EXPECT_EQ(x["correlation"]["matrix"].size(), 4u);
  EXPECT_DOUBLE_EQ(x["correlation"]["matrix"][1][1].get<double>(), 1.0);
  EXPECT_TRUE(x["whiteness"].contains("p_value"));
  EXPECT_GT(x["fit"][0]["fit_percent"].get<double>(), 90.0);

  for (const char* end : {"lower", "upper"}) {
    nlohmann::json scenario = {{"trajectory", {{"kind", "butterfly"}}},
                               {"controllers", {{{"type", "pd"}}}}};
    scenario["plant"] = doc["plant"];
    scenario["disturbances"] = doc["disturbances"];
    for (const auto& m : doc["uncertainty"]["parameter_mismatch"][end])
      scenario["disturbances"].push_back(m);
    const Scenario parsed = parse_scenario(scenario, "u.json", ".");
    for (std::size_t i = 0; i < 2; ++i) {
      const ParameterEstimate& mass = s.result().axes[i].parameter(kMassIndex);
      EXPECT_NEAR(as_feed_drive(*parsed.truth).axes[i].mass, std::string(end) == "lower" ? mass.lower : mass.upper,
                  1e-9 * mass.value);
      EXPECT_DOUBLE_EQ(as_feed_drive(*parsed.nominal).axes[i].mass, mass.value);
    }
  }
  // Study plants entries carry the same blocks.
  EXPECT_EQ(doc["uncertainty"]["plants"].size(), 3u);
  EXPECT_EQ(doc["uncertainty"]["plants"][1]["name"], "identified_lower");
}

/// The rows of the validation log's CSV text, split into fields (the header first).
std::vector<std::vector<std::string>> csv_rows(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    const std::string line = text.substr(start, end - start);
    std::vector<std::string> fields;
    std::size_t from = 0;
    while (true) {
      const std::size_t comma = line.find(',', from);
      fields.push_back(line.substr(from, comma - from));
      if (comma == std::string::npos) break;
      from = comma + 1;
    }
    rows.push_back(fields);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return rows;
}

// The validation log beside the results (what reports plot): the selected estimator's free run
// on the held-out log, sample for sample, whose residual is exactly what the reported fit scores.
TEST(IdentificationTest, ValidationLogCarriesTheHeldOutFreeRun) {
  // The CSV keeps 12 significant digits of positions near 10 mm, 1e-14 m: the fit recomputed
  // from it agrees with the reported one far below this.
  constexpr double kFitPoints = 1e-6;
  constexpr double kPositionTolerance = 1e-13;  // [m], the CSV's printing precision
  const Truth truth = synthetic_truth();
  const MotionLog est = make_log(truth, short_log(21, 1e-6));
  const MotionLog held = make_log(truth, short_log(22, 1e-6));
  const IdentificationSummary s = identify({est}, {held}, test_options());
  const int n = held.samples();

  // Every sample.
  const ValidationLog full = validation_log(s, {est}, {held}, n);
  const auto rows = csv_rows(full.csv);
  ASSERT_EQ(rows.size(), 1u + 2u * static_cast<std::size_t>(n));
  EXPECT_EQ(rows[0], (std::vector<std::string>{"log", "axis", "t", "measured_m", "simulated_m",
                                               "residual_m"}));
  EXPECT_EQ(full.description["estimator"], "simulation_error");
  EXPECT_TRUE(full.description["held_out"].get<bool>());
  ASSERT_EQ(full.description["logs"].size(), 1u);
  EXPECT_EQ(full.description["logs"][0]["log"], 1);  // logs[1] of the results: the held-out one
  EXPECT_EQ(full.description["logs"][0]["every"], 1);
  EXPECT_EQ(full.description["logs"][0]["rows"], n);
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string axis = i == 0 ? "x" : "y";
    std::vector<double> measured, simulated;
    double sum_squares = 0.0;
    for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) {
      const std::vector<std::string>& r = rows[1 + i * static_cast<std::size_t>(n) + k];
      ASSERT_EQ(r.size(), 6u);
      ASSERT_EQ(r[0], "1");
      ASSERT_EQ(r[1], axis);
      ASSERT_NEAR(std::stod(r[2]), held.time_s[k], 1e-9);
      measured.push_back(std::stod(r[3]));
      simulated.push_back(std::stod(r[4]));
      const double residual = std::stod(r[5]);
      ASSERT_NEAR(measured.back(), held.axes[i].position_m[k], kPositionTolerance);
      ASSERT_NEAR(residual, measured.back() - simulated.back(), 2 * kPositionTolerance);
      sum_squares += residual * residual;
    }
    const LogFit& fit = s.result().axes[i].fits[1];
    ASSERT_TRUE(fit.held_out);
    EXPECT_GT(fit.fit_percent, 90.0) << axis;
    EXPECT_NEAR(fit_percent(measured, simulated), fit.fit_percent, kFitPoints) << axis;
    EXPECT_NEAR(std::sqrt(sum_squares / n), fit.rms_error_m, 1e-6 * fit.rms_error_m) << axis;
  }

  // Decimated: every k-th sample and the last, at most max_rows + 1 rows per axis.
  constexpr int kMaxRows = 1000;
  const ValidationLog small = validation_log(s, {est}, {held}, kMaxRows);
  const auto every = static_cast<std::size_t>((n + kMaxRows - 1) / kMaxRows);
  const auto kept = static_cast<std::size_t>(small.description["logs"][0]["rows"].get<int>());
  EXPECT_EQ(small.description["logs"][0]["every"], every);
  EXPECT_LE(kept, static_cast<std::size_t>(kMaxRows) + 1);
  const auto small_rows = csv_rows(small.csv);
  ASSERT_EQ(small_rows.size(), 1 + 2 * kept);
  EXPECT_NEAR(std::stod(small_rows[2][2]), held.time_s[every], 1e-9);
  EXPECT_NEAR(std::stod(small_rows[kept][2]), held.time_s.back(), 1e-9);
  EXPECT_EQ(small_rows[kept + 1][1], "y");

  // Nothing held out: the estimation logs, said so.
  const ValidationLog own = validation_log(s, {est}, {}, kMaxRows);
  EXPECT_FALSE(own.description["held_out"].get<bool>());
  EXPECT_EQ(own.description["logs"][0]["log"], 0);
  EXPECT_EQ(csv_rows(own.csv)[1][0], "0");
}

// ---------------------------------------------------------------------------------------
// `feedtune identify` end to end. FEEDTUNE_IDENTIFY_BINARY may point at another build of the
// program (the subcommand's development driver); by default it is the feedtune under test.

using feedtune::testing::CommandResult;

std::string binary() {
  const char* override_path = std::getenv("FEEDTUNE_IDENTIFY_BINARY");
  return override_path ? override_path : FEEDTUNE_BINARY;
}

CommandResult run_feedtune(const std::string& args) {
  return feedtune::testing::run_feedtune(args, binary());
}

class IdentifyCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("feedtune_identify_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const CommandResult help = run_feedtune("identify --help");
    ASSERT_EQ(help.exit_code, 0)
        << "`feedtune identify` is not available: wire register_identify and run_identify "
           "(src/cli/identify_command.h) into src/cli/main.cpp\n"
        << help.output;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(IdentifyCliTest, IdentifiesASimulatorLogAndWritesTheResults) {
  // Exactly what `feedtune simulate --log` writes (true positions).
  const Truth truth = synthetic_truth();
  const std::string log =
      write("run.csv", time_series_csv(make_run(truth, short_log(1, 0.0)).summary.log));
  const std::string held =
      write("held.csv", time_series_csv(make_run(truth, short_log(2, 0.0)).summary.log));
  const std::string out = path("id.json");
  const CommandResult r =
      run_feedtune("identify " + log + " --validate " + held + " -o " + out + " --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("95% interval"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("vel_x not used"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("axis y, simulation error: iteration 1, cost"), std::string::npos)
      << r.output;
  std::ifstream in(out);
  const nlohmann::json doc = nlohmann::json::parse(in);
  EXPECT_EQ(doc["kind"], "identify");
  EXPECT_EQ(doc["logs"].size(), 2u);
  EXPECT_EQ(doc["logs"][1]["role"], "validation");
  const double mass = doc["plant"]["axes"][0]["mass_kg"].get<double>();
  EXPECT_NEAR(mass, truth.value(0, kMassIndex), kMassTolerance * truth.value(0, kMassIndex));
  EXPECT_TRUE(doc["estimators"][1]["axes"][1]["fit"][1]["held_out"].get<bool>());
  // The validation log beside the results, named relative to their folder.
  ASSERT_EQ(doc["validation_log_file"], "id_validation.csv");
  EXPECT_TRUE(doc["validation_log"]["held_out"].get<bool>());
  EXPECT_EQ(doc["validation_log"]["logs"][0]["log"], 1);
  std::ifstream csv(path("id_validation.csv"));
  std::string line;
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(line, "log,axis,t,measured_m,simulated_m,residual_m");
  int lines = 0;
  while (std::getline(csv, line)) ++lines;
  EXPECT_EQ(lines, doc["validation_log"]["logs"][0]["rows"].get<int>() * 2);
}

TEST_F(IdentifyCliTest, MapsARealMachineLayout) {
  // Time in ms, positions in 0.1 um counts, currents with a force constant, other names.
  const Truth truth = synthetic_truth();
  const MotionLog m = make_log(truth, short_log(4, 0.0));
  const double ku = 124.76;
  std::string text = "time_ms,enc_x,iq_x\n";
  for (std::size_t k = 0; k < m.time_s.size(); ++k) {
    text += fmt::format("{:.6f},{},{:.9g}\n", 1e3 * m.time_s[k],
                        std::llround(m.axes[0].position_m[k] / 1e-7), m.axes[0].force_n[k] / ku);
  }
  const std::string log = write("machine.csv", text);
  const std::string out = path("machine.json");
  const CommandResult r =
      run_feedtune("identify " + log + " -o " + out +
                   " --time-column time_ms --time-unit ms --position-unit counts "
                   "--encoder-resolution 1e-7 --position-column x=enc_x --current-column x=iq_x "
                   "--force-constant x=124.76 --estimator equation -q");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(r.output.empty()) << r.output;
  std::ifstream in(out);
  const nlohmann::json doc = nlohmann::json::parse(in);
  EXPECT_EQ(doc["selected_estimator"], "equation_error");
  EXPECT_EQ(doc["plant"]["axes"].size(), 1u);
  EXPECT_DOUBLE_EQ(doc["plant"]["axes"][0]["force_constant_n_per_a"].get<double>(), ku);
  EXPECT_NEAR(doc["plant"]["axes"][0]["viscous_n_s_per_m"].get<double>(),
              truth.value(0, kViscousIndex), kViscousTolerance * truth.value(0, kViscousIndex));
}

// The shipped identification scenario: simulate it with --log, identify the log, get the truth
// its README tabulates (the one of these tests).
TEST_F(IdentifyCliTest, TheShippedScenarioLogIdentifies) {
  const std::string scenario =
      std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/identification/pd_butterfly_20khz.json";
  const CommandResult sim = feedtune::testing::run_feedtune(
      "simulate " + scenario + " -q -o " + path("run.json") + " --log " + path("run.csv"));
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const CommandResult r = run_feedtune("identify " + path("run.csv") +
                                       " -q --estimator equation -o " + path("id.json"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream in(path("id.json"));
  const nlohmann::json doc = nlohmann::json::parse(in);
  const Truth truth = synthetic_truth();
  for (std::size_t i = 0; i < 2; ++i) {
    const nlohmann::json& a = doc["plant"]["axes"][i];
    EXPECT_NEAR(a["mass_kg"].get<double>(), truth.value(i, kMassIndex),
                1e-3 * truth.value(i, kMassIndex));
    EXPECT_NEAR(a["viscous_n_s_per_m"].get<double>(), truth.value(i, kViscousIndex),
                1e-3 * truth.value(i, kViscousIndex));
    EXPECT_NEAR(a["coulomb_n"].get<double>(), truth.value(i, kCoulombIndex),
                1e-3 * truth.value(i, kCoulombIndex));
    EXPECT_NEAR(doc["disturbances"][i]["force_n"].get<double>(), truth.bias[i],
                1e-3 * std::abs(truth.bias[i]));
  }
}

TEST_F(IdentifyCliTest, BadInputExitsTwoWithOneMessageAndWritesNothing) {
  std::string irregular = "t,pos_x,force_x\n";
  for (int k = 0; k < 300; ++k)
    irregular += fmt::format("{},{},1\n", k < 150 ? k * 1e-3 : k * 1e-3 + 0.01, 1e-4 * k);
  const std::string bad = write("irregular.csv", irregular);
  const std::string out = path("never.json");
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"identify " + path("missing.csv"), "cannot open the log"},
      {"identify " + bad, "irregular.csv: line 152, column t"},
      {"identify " + bad + " --position-unit counts", "--encoder-resolution"},
      {"identify " + bad + " --current-column x=iq", "force constant"},
      {"identify " + bad + " --position-column x", "expected AXIS=COLUMN"},
      {"identify " + bad + " --loss fancy", "fancy"},
  };
  for (const Case& c : cases) {
    const CommandResult r = run_feedtune(c.args + " -o " + out);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  // The validation log (<stem>_validation.csv beside -o) would overwrite an input log.
  const std::string clash = write("clash_validation.csv", irregular);
  const CommandResult r = run_feedtune("identify " + clash + " -o " + path("clash.json"));
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("is an input of this command"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(path("clash.json")));
  std::ifstream in(clash);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), irregular);
}

}  // namespace
}  // namespace feedtune
