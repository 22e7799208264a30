// Step and S-curve trajectories (src/trajectory/builtin.h) and the step metrics of the
// recorder (src/metrics/metrics.h) against a textbook second-order response.

#include "cli_support.h"
#include "metrics/metrics.h"
#include "trajectory/builtin.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

namespace feedtune {
namespace {

// The S-curve's limits hold to rounding (the brief's bound).
constexpr double kLimitRelTol = 1e-9;
// Central differences with h = 1e-6 s: truncation h^2 |d3| / 6 is below 1e-10 of the
// derivatives here, rounding eps |p| / h about 1e-12 m/s.
constexpr double kFdStep = 1e-6;
constexpr double kFdRelTol = 1e-6;

std::vector<SCurveOptions> s_curves() {
  std::vector<SCurveOptions> cases;
  SCurveOptions o;
  o.to_m = {0.05, 0.02};  // long: reaches V and A on x, x limits the time
  cases.push_back(o);
  o.to_m = {0.0005, 0.0};  // short: neither V nor A reached
  cases.push_back(o);
  o.to_m = {0.003, -0.004};  // A reached, V not; y limits
  o.max_jerk_m_per_s3 = {500.0, 50.0};
  cases.push_back(o);
  o.from_m = {0.01, 0.01};
  o.to_m = {-0.02, 0.03};
  o.max_velocity_m_per_s = {0.02, 0.5};  // different limits per axis
  o.max_acceleration_m_per_s2 = {5.0, 0.5};
  o.max_jerk_m_per_s3 = {200.0, 30.0};
  cases.push_back(o);
  return cases;
}

TEST(SCurve, NeverExceedsItsLimitsAndReachesTheBindingOne) {
  for (const SCurveOptions& o : s_curves()) {
    const TrajectoryPtr path = make_s_curve(o);
    const double t_end = path->move()->t_end;
    double worst_v = 0.0, worst_a = 0.0, worst_j = 0.0;
    for (int i = 0; i <= 200000; ++i) {
      const double t = path->duration() * i / 200000.0;
      const PathSample s = path->evaluate(t);
      for (int c = 0; c < 2; ++c) {
        const double v = std::abs(s.velocity[c]) / o.max_velocity_m_per_s[c];
        const double a = std::abs(s.acceleration[c]) / o.max_acceleration_m_per_s2[c];
        const double j = std::abs(s.jerk[c]) / o.max_jerk_m_per_s3[c];
        EXPECT_LE(v, 1.0 + kLimitRelTol) << t;
        EXPECT_LE(a, 1.0 + kLimitRelTol) << t;
        EXPECT_LE(j, 1.0 + kLimitRelTol) << t;
        worst_v = std::max(worst_v, v);
        worst_a = std::max(worst_a, a);
        worst_j = std::max(worst_j, j);
      }
    }
    // The jerk limit always binds on the limiting axis (seven segments: the jerk phases exist).
    EXPECT_NEAR(worst_j, 1.0, kLimitRelTol);
    const PathSample end = path->evaluate(t_end);
    EXPECT_LT((end.position - o.to_m).norm(), 1e-12 * (o.to_m - o.from_m).norm());
    EXPECT_EQ(path->evaluate(path->duration()).position, o.to_m);
    EXPECT_EQ(path->evaluate(0.0).position, o.from_m);
    EXPECT_LT(end.velocity.norm(), 1e-12);
    EXPECT_LT(end.acceleration.norm(), 1e-9);
  }
}

TEST(SCurve, DerivativesMatchFiniteDifferences) {
  for (const SCurveOptions& o : s_curves()) {
    const TrajectoryPtr path = make_s_curve(o);
    for (int i = 1; i < 2000; ++i) {
      const double t = path->duration() * i / 2000.0;
      const PathSample m = path->evaluate(t - kFdStep), c = path->evaluate(t),
                       p = path->evaluate(t + kFdStep);
      // Across a segment boundary the jerk jumps: compare inside segments only.
      if (m.jerk != p.jerk) continue;
      const auto check = [&](const Eigen::Vector2d& lo, const Eigen::Vector2d& hi,
                             const Eigen::Vector2d& derivative, double scale, const char* what) {
        const Eigen::Vector2d fd = (hi - lo) / (2.0 * kFdStep);
        EXPECT_LE((fd - derivative).norm(), kFdRelTol * scale + 1e-12) << what << " t = " << t;
      };
      check(m.position, p.position, c.velocity, o.max_velocity_m_per_s.norm(), "velocity");
      check(m.velocity, p.velocity, c.acceleration, o.max_acceleration_m_per_s2.norm(),
            "acceleration");
      check(m.acceleration, p.acceleration, c.jerk, o.max_jerk_m_per_s3.norm(), "jerk");
    }
  }
}

// Both axes start and end together; the move lasts as long as the slower axis needs alone.
TEST(SCurve, AxesAreSynchronisedAndTheSlowerAxisSetsTheTime) {
  for (const SCurveOptions& o : s_curves()) {
    const TrajectoryPtr path = make_s_curve(o);
    const PointToPointMove move = *path->move();
    double alone = 0.0;
    for (int c = 0; c < 2; ++c) {
      if (o.to_m[c] == o.from_m[c]) continue;
      SCurveOptions single = o;
      single.to_m = o.from_m;
      single.to_m[c] = o.to_m[c];
      const PointToPointMove m = *make_s_curve(single)->move();
      alone = std::max(alone, m.t_end - m.t_start);
      // Every moving axis is still short of its end just before t_end and moves just after
      // t_start.
      const Eigen::Vector2d late = path->evaluate(move.t_end - 1e-4).position;
      EXPECT_GT(std::abs(late[c] - o.to_m[c]), 0.0) << c;
      EXPECT_NE(path->evaluate(move.t_start + 1e-4).position[c], o.from_m[c]) << c;
    }
    // One axis binds every limit in the first three cases (equal or jerk-only different
    // limits); the fourth mixes them, so the straight line takes longer than either axis.
    const bool one_axis_binds = o.max_velocity_m_per_s[0] == o.max_velocity_m_per_s[1];
    if (one_axis_binds) {
      EXPECT_NEAR(move.t_end - move.t_start, alone, 1e-9 * alone);
    } else {
      EXPECT_GT(move.t_end - move.t_start, alone);
    }
    EXPECT_DOUBLE_EQ(move.t_start, o.start_time_s);
    EXPECT_DOUBLE_EQ(path->duration(), move.t_end + o.hold_s);
  }
}

// Bad options are refused with the field named.
TEST(SCurve, RefusesImpossibleOptions) {
  SCurveOptions same;
  same.to_m = same.from_m;
  EXPECT_THROW(make_s_curve(same), std::invalid_argument);
  SCurveOptions negative;
  negative.max_jerk_m_per_s3 = {-1.0, 1.0};
  EXPECT_THROW(make_s_curve(negative), std::invalid_argument);
  StepOptions late;
  late.time_s = 1.0;
  late.duration_s = 0.5;
  EXPECT_THROW(make_step(late), std::invalid_argument);
}

// The unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2).
double second_order(double zeta, double wn, double t) {
  if (t <= 0.0) return 0.0;
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  return 1.0 - std::exp(-zeta * wn * t) *
                   (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t));
}

// The first t in (lo, hi) where f crosses level upwards (bisection on a bracket found by scan).
double first_crossing(const std::function<double(double)>& f, double level, double hi) {
  double a = 0.0;
  const double dt = 1e-5;
  while (f(a + dt) < level) a += dt;
  double b = a + dt;
  for (int i = 0; i < 100 && b < hi; ++i) {
    const double m = 0.5 * (a + b);
    (f(m) < level ? a : b) = m;
  }
  return 0.5 * (a + b);
}

// The last time |f - 1| exceeds `band`, scanned finely and refined by bisection.
double last_exit(const std::function<double(double)>& f, double band, double t_max) {
  const double dt = 1e-5;
  double t = t_max;
  while (t > 0.0 && std::abs(f(t) - 1.0) <= band) t -= dt;
  double a = t, b = t + dt;
  for (int i = 0; i < 100; ++i) {
    const double m = 0.5 * (a + b);
    (std::abs(f(m) - 1.0) > band ? a : b) = m;
  }
  return 0.5 * (a + b);
}

TEST(StepMetrics, ASecondOrderResponseGivesTheTextbookFigures) {
  constexpr double kTs = 1e-4;
  constexpr double kStep = 1e-3;  // [m]
  constexpr double kT0 = 0.01;    // step time [s]
  constexpr double kRun = 1.0;    // [s]
  for (const double zeta : {0.2, 0.45, 0.7}) {
    const double wn = 2.0 * std::numbers::pi * 15.0;
    StepOptions so;
    so.size_m = {kStep, 0.0};
    so.time_s = kT0;
    so.duration_s = kRun;
    const TrajectoryPtr path = make_step(so);
    MetricsOptions options;
    options.settle_band_m = 5e-6;
    const auto n = static_cast<std::int64_t>(std::llround(kRun / kTs));
    MetricsRecorder recorder(options, *path, 2, n + 1, kTs, {}, false);
    const double start[2] = {0.0, 0.0}, end[2] = {kStep, 0.0};
    recorder.set_move(start, end);
    const auto y = [&](double t) { return second_order(zeta, wn, t - kT0); };
    double last_e = 0.0;
    for (std::int64_t k = 0; k <= n; ++k) {
      const double t = static_cast<double>(k) * kTs;
      const PathSample r = path->evaluate(t);
      const AxisReference ref[2] = {{r.position.x(), 0.0, 0.0, 0.0}, {0.0, 0.0, 0.0, 0.0}};
      const double q[2] = {kStep * y(t), 0.0};
      last_e = ref[0].position - q[0];
      recorder.record_position(t, r, ref, q, Eigen::Vector2d::Zero());
    }
    const RunMetrics m = recorder.finish(kRun);
    ASSERT_TRUE(m.axes[0].has_step);
    const StepMetrics& s = m.axes[0].step;
    const double root = std::sqrt(1.0 - zeta * zeta);
    const double overshoot = 100.0 * std::exp(-zeta * std::numbers::pi / root);
    // The peak between samples: the sampled peak is lower by at most (wd Ts)^2 / 2 relative.
    EXPECT_NEAR(s.overshoot_percent, overshoot, 1e-3 * overshoot) << zeta;
    const auto unit = [&](double t) { return second_order(zeta, wn, t); };
    const double rise = first_crossing(unit, 0.9, 1.0) - first_crossing(unit, 0.1, 1.0);
    // Linear interpolation within a sample: a small fraction of Ts.
    EXPECT_NEAR(s.rise_time_s, rise, 0.05 * kTs) << zeta;
    // The 2% settling time: the last exit of the band, to one sample, and within the envelope
    // estimate -ln(0.02 sqrt(1 - zeta^2)) / (zeta wn).
    const double settle = last_exit(unit, 0.02, 0.9);
    EXPECT_NEAR(s.settling_time_2pct_s, settle, kTs) << zeta;
    EXPECT_TRUE(s.settled_2pct && s.settled_band) << zeta;
    EXPECT_LE(s.settling_time_2pct_s, -std::log(0.02 * root) / (zeta * wn) + kTs) << zeta;
    const double settle_band = last_exit(unit, options.settle_band_m / kStep, 0.9);
    EXPECT_NEAR(s.settling_time_band_s, settle_band, kTs) << zeta;
    EXPECT_EQ(s.steady_state_error_m, last_e);
    EXPECT_DOUBLE_EQ(s.move_m, kStep);
    RecordProperty("overshoot_" + std::to_string(zeta), std::to_string(s.overshoot_percent));
    // The axis that does not move has no relative figures.
    EXPECT_TRUE(std::isnan(m.axes[1].step.rise_time_s));
    EXPECT_TRUE(std::isnan(m.axes[1].step.overshoot_percent));
    EXPECT_EQ(m.axes[1].step.settling_time_band_s, 0.0);
  }
}

// Not settled by the end of the run: the settling time is the time observed after the move (a
// lower bound, so it never reads better than a run that settles late) and settled is false.
TEST(StepMetrics, AnUnsettledRunHasNoSettlingTime) {
  StepOptions so;
  so.size_m = {1e-3, 0.0};
  const TrajectoryPtr path = make_step(so);
  MetricsRecorder recorder(MetricsOptions{}, *path, 1, 101, 1e-3, {}, false);
  const double start[1] = {0.0}, end[1] = {1e-3};
  recorder.set_move(start, end);
  for (int k = 0; k <= 100; ++k) {
    const double t = k * 1e-3;
    const AxisReference ref[1] = {{path->evaluate(t).position.x(), 0.0, 0.0, 0.0}};
    const double q[1] = {0.5e-3 * (t > so.time_s ? 1.0 : 0.0)};  // stuck at half way
    recorder.record_position(t, path->evaluate(t), ref, q, Eigen::Vector2d::Zero());
  }
  const RunMetrics m = recorder.finish(0.1);
  EXPECT_DOUBLE_EQ(m.axes[0].step.settling_time_2pct_s, 0.1 - so.time_s);
  EXPECT_DOUBLE_EQ(m.axes[0].step.settling_time_band_s, 0.1 - so.time_s);
  EXPECT_FALSE(m.axes[0].step.settled_2pct);
  EXPECT_FALSE(m.axes[0].step.settled_band);
  EXPECT_TRUE(std::isnan(m.axes[0].step.rise_time_s));  // never reaches 90%
  EXPECT_DOUBLE_EQ(m.axes[0].step.steady_state_error_m, 0.5e-3);
}

// ---- through the binary ----

class MotionCli : public testing::ScratchDirTest {
 protected:
  MotionCli() : ScratchDirTest("feedtune_motion_") {}
  testing::CommandResult run_here(const std::string& args) const {
    return testing::run_feedtune(
        "-c 'cd \"" + dir_.string() + "\" && exec " FEEDTUNE_BINARY " " + args + "'", "sh");
  }
  /// Exit 2, a message naming every part, and no file created or changed.
  void expect_refused(const std::string& args, const std::vector<std::string>& parts) const {
    const auto before = testing::snapshot(dir_);
    const testing::CommandResult r = run_here(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    for (const std::string& p : parts)
      EXPECT_NE(r.output.find(p), std::string::npos) << p << " in\n" << r.output;
    EXPECT_EQ(testing::snapshot(dir_), before) << args;
  }
  static std::string scenario(const std::string& trajectory, const std::string& metrics = "{}") {
    return R"({"sample_time_s": 1e-4, "trajectory": )" + trajectory + R"(, "metrics": )" + metrics +
           R"(, "controllers": [{"type": "pd"}]})";
  }
};

// Each new key's rule, with the file, the pointer, the value and the rule in the message.
TEST_F(MotionCli, BadMotionAndMetricOptionsAreRefusedNamingTheField) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {scenario(R"({"kind": "step", "size_m": [0.001, 0, 2]})"),
       {"/trajectory/size_m", "expected two numbers"}},
      {scenario(R"({"kind": "step", "time_s": 0.6})"),
       {"/trajectory", "duration_s", "exceed time_s"}},
      {scenario(R"({"kind": "s_curve", "to_m": [0, 0]})"), {"/trajectory", "must differ"}},
      {scenario(R"({"kind": "s_curve", "max_jerk_m_per_s3": [100, -1]})"),
       {"/trajectory/max_jerk_m_per_s3", "expected numbers > 0"}},
      {scenario(R"({"kind": "circle", "direction": "up"})"),
       {"/trajectory/direction", "\"up\"", "cw", "ccw"}},
      {scenario(R"({"kind": "circle"})", R"({"ballbar_window_deg": 60})"),
       {"/metrics/ballbar_window_deg", "60", "must be <= 45"}},
      {scenario(R"({"kind": "circle"})", R"({"settle_band_um": -1})"),
       {"/metrics/settle_band_um", "-1"}},
  };
  for (const auto& [text, parts] : cases) {
    write("m.json", text);
    std::vector<std::string> all = parts;
    all.push_back("m.json");
    expect_refused("simulate m.json -o out.json", all);
  }
}

// The shipped motion scenarios run and write their blocks: step figures on the moving axis,
// spectra of every run, the ballbar on the circle.
TEST_F(MotionCli, ShippedMotionScenariosWriteTheirFigures) {
  const std::string root = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/";
  for (const char* name : {"step_pd", "s_curve_artsm", "ballbar_circle"}) {
    const testing::CommandResult r =
        run_here(std::string("simulate ") + root + name + ".json -q -o " + name + ".out.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const nlohmann::json j = testing::read_json(path(std::string(name) + ".out.json"));
    for (const auto& run : j.at("runs")) {
      EXPECT_EQ(run.at("status"), "completed") << name;
      const auto& x = run.at("metrics").at("axes").at(0);
      EXPECT_GE(x.at("chatter_band_power_n2").get<double>(), 0.0);
      ASSERT_FALSE(run.at("spectra").empty());
      for (const auto& s : run.at("spectra")) {
        EXPECT_LE(s.at("frequency_hz").size(), kSpectrumBins);
        EXPECT_EQ(s.at("frequency_hz").size(), s.at("density").size());
      }
      const bool circle = std::string(name) == "ballbar_circle";
      EXPECT_EQ(run.at("metrics").contains("ballbar"), circle) << name;
      EXPECT_EQ(run.contains("ballbar_polar"), circle) << name;
      EXPECT_EQ(x.contains("overshoot_percent"), !circle) << name;
      if (circle) {
        EXPECT_EQ(run.at("metrics").at("ballbar").at("reversal_spikes").size(), 4u);
      } else {
        EXPECT_GT(x.at("rise_time_s").get<double>(), 0.0) << name;
      }
    }
  }
}

}  // namespace
}  // namespace feedtune
