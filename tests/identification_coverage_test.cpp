// Interval coverage of `identify` on logs like a machine writes: a PD loop on the butterfly at
// 20 kHz, an encoder that quantises (0.1-1 um) with little or no noise, a friction law that is
// not exactly the model's, closed-loop forces and a small seeded command dither (the only thing
// that differs between the logs of one condition). For each condition and estimator, the number
// of seeded logs whose 95% intervals contain the true value, per parameter.

#include "identification/estimation_support.h"
#include "identification/gantry_identify.h"
#include "identification/identify.h"
#include "io/log_csv.h"
#include "io/results_json.h"
#include "io/scenario_json.h"
#include "plant/feed_drive_plant.h"
#include "plant/gantry_plant.h"
#include "sim/scenario.h"
#include "test_support.h"

#include "sanitizer.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace feedtune {
namespace {

using testing::kSanitized;

/// One condition of the coverage table.
struct Condition {
  std::string name;
  FrictionModel truth_friction;  ///< the machine's friction law (the model's is tanh, 1e-5 m/s)
  double resolution_m = 0.5e-6;  ///< encoder count
  double noise_std_m = 0.0;      ///< white position noise before quantisation
};

std::vector<Condition> conditions() {
  FrictionModel sign;
  sign.shape = FrictionShape::kSign;
  FrictionModel wide;
  wide.velocity_scale = 1e-4;  // ten times the model's tanh scale
  return {
      {"sign friction, 0.5 um encoder", sign, 0.5e-6, 0.0},
      {"tanh at 10x the model's scale, 0.1 um encoder", wide, 0.1e-6, 0.0},
      {"model's friction, 1 um encoder", FrictionModel{}, 1e-6, 0.0},
      {"sign friction, 0.5 um encoder, 0.2 um noise", sign, 0.5e-6, 0.2e-6},
  };
}

constexpr double kSampleTime = 5e-5;  // 20 kHz
constexpr double kDuration = 2.0;     // the whole butterfly at 5x speed
constexpr double kDitherRms = 2.0;    // [N], 20-400 Hz, logged with the command

struct Truth {
  FeedDrive drive;
  std::array<double, 2> bias{25.0, -15.0};
  double value(std::size_t axis, int parameter) const {
    const AxisParameters& a = drive.axes[axis];
    if (parameter == kMassIndex) return a.mass;
    if (parameter == kViscousIndex) return a.viscous;
    if (parameter == kCoulombIndex) return a.coulomb;
    return bias[axis];
  }
};

/// The log of one seeded run: the encoder's reading and the force the drive was commanded
/// (the controller's plus the dither), as a machine records them.
MotionLog machine_log(const Truth& truth, const Condition& c, std::uint64_t seed) {
  const FeedDrive nominal = paper000_feed_drive();
  DisturbanceSet dist;
  std::vector<std::shared_ptr<const RandomDisturbance>> dither;
  for (int i = 0; i < 2; ++i) {
    const auto ui = static_cast<std::size_t>(i);
    dist.add(std::make_shared<ConstantDisturbance>(truth.bias[ui]), {i});
    // The plant's disturbance opposes the force, so a dither u_d on the command is -u_d here.
    dither.push_back(std::make_shared<RandomDisturbance>(kDitherRms, 20.0, 400.0, 40,
                                                         seed * 2 + static_cast<std::uint64_t>(i)));
    dist.add(dither.back(), {i});
  }
  const TrajectoryPtr traj = make_butterfly(ButterflyOptions{kDuration, 0.010});
  const ControllerPtr pd = testing::controller("pd", nominal, kSampleTime);
  SimulationOptions o;
  o.duration_s = kDuration;
  o.sample_time_s = kSampleTime;
  o.sensor.kind = SensorKind::kRealistic;
  o.sensor.encoder_resolution_m = c.resolution_m;
  o.sensor.noise_std_m = c.noise_std_m;
  o.seed = seed;
  o.log_every = 1;
  const SimulationSummary run = simulate(truth.drive, dist, *traj, *pd, o);
  EXPECT_EQ(run.status, RunStatus::kCompleted) << run.reason;
  const TimeSeries& log = run.log;
  const auto col = [&](const std::string& name) {
    const auto it = std::find(log.columns.begin(), log.columns.end(), name);
    EXPECT_NE(it, log.columns.end()) << name;
    return static_cast<std::size_t>(it - log.columns.begin());
  };
  const std::size_t width = log.columns.size();
  const std::size_t t_column = col("t");
  const std::array<std::size_t, 2> measured{col("meas_x"), col("meas_y")};
  const std::array<std::size_t, 2> force{col("force_x"), col("force_y")};
  MotionLog m;
  m.file = fmt::format("{} seed {}", c.name, seed);
  m.sample_time_s = kSampleTime;
  m.axes.resize(2);
  m.axes[0].axis.assign(1, 'x');  // (operator= of a literal trips GCC 12's -Wrestrict here)
  m.axes[1].axis.assign(1, 'y');
  for (std::size_t r = 0; r < static_cast<std::size_t>(log.rows()); ++r) {
    const double* row = log.values.data() + r * width;
    const double t = row[t_column];
    m.time_s.push_back(t);
    for (std::size_t i = 0; i < 2; ++i) {
      m.axes[i].position_m.push_back(row[measured[i]]);
      // The simulator holds a disturbance at its value at the middle of the sample interval.
      const double d = dither[i]->evaluate(t + 0.5 * kSampleTime, AxisReference{}).exogenous;
      m.axes[i].force_n.push_back(row[force[i]] - d);
    }
  }
  return m;
}

Truth truth() {
  Truth t;
  t.drive = apply_mismatch(paper000_feed_drive(), ParameterMismatch{0.1, -0.1, 0.2}, {});
  return t;
}

/// Whether v lies in the interval the sandwich alone gives (no systematic component): what the
/// intervals were before it, printed beside for comparison.
bool inside_sandwich(ParameterEstimate p, double v, double t, IntervalScale scale) {
  p.standard_error = p.standard_error_sandwich;
  set_interval(p, t, scale);
  return p.lower <= v && v <= p.upper;
}

constexpr int kLogs = 20;
// At 95% true coverage, 14 or fewer of 20 independent logs inside has probability 3e-4 per
// parameter; over a condition's 160 intervals (eight parameters, correlated within a log) the
// share inside stays above 88% with a margin of about three binomial standard deviations.
constexpr int kRequiredPerParameter = 14;
constexpr double kRequiredShare = 0.88;

// The accuracy a misspecified friction law still allows, per parameter (m, c, L, d): 1%, 1%,
// 3%, 3% of the truth on every log (measured: at most 0.11%, the README's table).
constexpr std::array<double, 4> kAccuracy = {0.01, 0.01, 0.03, 0.03};

class IdentificationCoverage : public ::testing::TestWithParam<int> {};

// One condition per test, so that CTest runs conditions side by side (each fit on one thread).
TEST_P(IdentificationCoverage, NinetyFivePercentIntervalsOnMachineLikeLogs) {
  if (kSanitized) GTEST_SKIP() << "a statistic over 40 fits: the Release suite runs it";
  const Condition c = conditions()[static_cast<std::size_t>(GetParam())];
  Truth t = truth();
  t.drive.friction = c.truth_friction;
  IdentificationOptions options;
  options.threads = 1;
  int inside[2][2][4] = {};
  double worst_error[2] = {};
  int systematic = 0;
  int sandwich_inside = 0;
  for (int seed = 1; seed <= kLogs; ++seed) {
    const MotionLog log = machine_log(t, c, static_cast<std::uint64_t>(seed));
    const IdentificationSummary s = identify({log}, {}, options);
    for (std::size_t e = 0; e < 2; ++e) {
      for (std::size_t a = 0; a < 2; ++a) {
        const AxisIdentification& ax = s.estimators[e].axes[a];
        ASSERT_TRUE(ax.covariance.available) << ax.covariance.message;
        if (e == 1 && ax.covariance.systematic_component) ++systematic;
        for (int i = 0; i < 4; ++i) {
          const ParameterEstimate& p = ax.parameter(i);
          const double v = t.value(a, i);
          if (p.lower <= v && v <= p.upper) ++inside[e][a][i];
          const IntervalScale scale =
              i == kBiasIndex ? IntervalScale::kLinear : IntervalScale::kLog;
          if (e == 1 && inside_sandwich(p, v, ax.covariance.quantile, scale)) ++sandwich_inside;
          const double error = std::abs(p.value - v) / std::abs(v);
          worst_error[e] = std::max(worst_error[e], error);
          EXPECT_LE(error, kAccuracy[static_cast<std::size_t>(i)])
              << c.name << ", seed " << seed << ", axis " << a << ", " << parameter_name(i);
        }
      }
    }
  }
  for (std::size_t e = 0; e < 2; ++e) {
    const char* estimator = e == 0 ? "equation_error" : "simulation_error";
    std::string row;
    int total = 0;
    for (std::size_t a = 0; a < 2; ++a) {
      for (int i = 0; i < 4; ++i) {
        row += fmt::format(" {:2d}", inside[e][a][i]);
        total += inside[e][a][i];
        EXPECT_GE(inside[e][a][i], kRequiredPerParameter)
            << c.name << ", " << estimator << ", axis " << a << ", " << parameter_name(i);
      }
    }
    const double share = static_cast<double>(total) / (8 * kLogs);
    EXPECT_GE(share, kRequiredShare) << c.name << ", " << estimator;
    fmt::print("| {} | {} |{} | {:.0f}% | {:.3g}% |\n", c.name, estimator, row, 100.0 * share,
               100 * worst_error[e]);
  }
  fmt::print(
      "simulation error with a systematic component: {} of {} axis fits; the sandwich alone "
      "would cover {:.0f}%\n",
      systematic, 2 * kLogs, 100.0 * sandwich_inside / (8 * kLogs));
}

std::string condition_name(const ::testing::TestParamInfo<int>& param) {
  static const char* const names[] = {"SignFriction", "WideTanh", "CoarseEncoder", "SignWithNoise"};
  return names[param.param];
}

INSTANTIATE_TEST_SUITE_P(Conditions, IdentificationCoverage,
                         ::testing::Range(0, static_cast<int>(conditions().size())),
                         condition_name);

// The gantry: scenarios/identification/gantry_circle_c1.json (C1 on paper 001's circle at 20 kHz,
// 0.5 um encoders, a gantry whose friction and flexure differ from the identification's start),
// with a trace of position noise (0.05 um, a tenth of a count, the seeded part) before the
// quantisation, which the controller sees too. 0.65 s logs simulated and identified with one
// RK4 step per sample, as the gantry's own coverage test does, to keep 20 fits affordable.
TEST(GantryIdentificationCoverage, NinetyFivePercentIntervalsOnQuantisedLogs) {
  if (kSanitized) GTEST_SKIP() << "a statistic over 20 gantry fits: the Release suite runs it";
  constexpr int kGantryLogs = 20;
  const Scenario base = load_scenario(std::string(FEEDTUNE_SOURCE_DIR) +
                                      "/scenarios/identification/gantry_circle_c1.json");
  const auto truth_vector =
      gantry_parameter_vector(dynamic_cast<const GantryPlant&>(*base.truth).parameters());
  GantryIdentificationOptions options;
  options.threads = 2;
  options.substeps = 1;
  int inside[2][kGantryFrictionParameters] = {};
  int systematic = 0;
  int sandwich_inside = 0;
  for (int seed = 1; seed <= kGantryLogs; ++seed) {
    Scenario s = base;
    s.options.duration_s = 0.65;
    s.options.sensor.noise_std_m = 0.05e-6;
    s.options.seed = static_cast<std::uint64_t>(seed);
    s.options.log_every = 1;
    s.trials.trials = 1;
    s.trials.log_trial = 0;
    s.options.substeps = 1;
    const ScenarioRun run = run_controller(s, s.controllers.front());
    const MotionLog log =
        parse_motion_log(time_series_csv(run.summary.log), "quantised.csv", gantry_log_format());
    const GantryIdentificationSummary r = identify_gantry({log}, {}, options);
    for (std::size_t e = 0; e < 2; ++e) {
      const GantryEstimatorResult& est = r.estimators[e];
      ASSERT_TRUE(est.covariance.available) << est.covariance.message;
      if (e == 1 && est.covariance.systematic_component) ++systematic;
      for (int i = 0; i < kGantryFrictionParameters; ++i) {
        const ParameterEstimate& p = est.parameter(i);
        const double v = truth_vector[static_cast<std::size_t>(i)];
        if (p.lower <= v && v <= p.upper) ++inside[e][i];
        const IntervalScale scale = p.fixed ? IntervalScale::kFromZero : IntervalScale::kLog;
        if (e == 1 && inside_sandwich(p, v, est.covariance.quantile, scale)) ++sandwich_inside;
      }
    }
  }
  for (std::size_t e = 0; e < 2; ++e) {
    const char* estimator = e == 0 ? "equation_error" : "simulation_error";
    std::string row;
    int total = 0;
    for (int i = 0; i < kGantryFrictionParameters; ++i) {
      row += fmt::format(" {:2d}", inside[e][i]);
      total += inside[e][i];
      EXPECT_GE(inside[e][i], kRequiredPerParameter)
          << estimator << ", " << gantry_parameter_name(i);
    }
    const double share = static_cast<double>(total) / (kGantryFrictionParameters * kGantryLogs);
    EXPECT_GE(share, kRequiredShare) << estimator;
    fmt::print("| gantry, 0.5 um encoder, 0.05 um noise | {} |{} | {:.0f}% |\n", estimator, row,
               100.0 * share);
  }
  fmt::print(
      "simulation error with a systematic component: {} of {} fits; the sandwich alone would "
      "cover {:.0f}%\n",
      systematic, kGantryLogs, 100.0 * sandwich_inside / (kGantryFrictionParameters * kGantryLogs));
}

}  // namespace
}  // namespace feedtune
