// Tests of the incremental contour error (ContourTracker): it must answer what the exact
// windowed search contour_error() answers, on every sample of real closed-loop runs of the
// shipped scenarios, and fall back to that search where tracking is in doubt.

#include "io/scenario_json.h"
#include "metrics/contour_error.h"
#include "sim/simulator.h"
#include "trajectory/builtin.h"

#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace feedtune {
namespace {

using Eigen::Vector2d;

// The agreement the tracker promises with contour_error() [m]: it accepts a foot only where
// its model of the path is good to 1e-12 m, so 1e-9 m leaves a factor 1000 for rounding.
constexpr double kAgreement = 1e-9;

/// Tracks p[k] at reference times t[k] and compares every sample with contour_error();
/// returns the largest |difference| of the signed distance [m].
double worst_difference(const Trajectory& path, const std::vector<double>& times,
                        const std::vector<Vector2d>& points, ContourTracker& tracker,
                        const ContourErrorOptions& options = {}) {
  double worst = 0.0;
  for (std::size_t k = 0; k < times.size(); ++k) {
    const double t = times[k];
    const ContourPoint tracked = tracker.next(points[k], t, path.evaluate(t));
    const ContourPoint exact =
        contour_error(path, points[k], std::clamp(t, 0.0, path.duration()), options);
    const double diff = std::abs(tracked.signed_distance - exact.signed_distance);
    worst = std::max(worst, std::isnan(diff) ? std::numeric_limits<double>::infinity() : diff);
  }
  return worst;
}


/// A tracking-like motion: the point lags the reference by `lag` [s] and sits `offset` [m]
/// off the path along the normal there, sampled every `ts` over the whole path.
void lagging_motion(const Trajectory& path, double ts, double lag, double offset,
                    std::vector<double>& times, std::vector<Vector2d>& points) {
  times.clear();
  points.clear();
  const auto n = static_cast<int>(std::llround(path.duration() / ts));
  for (int k = 0; k <= n; ++k) {
    const double t = ts * k;
    const PathSample s = path.evaluate(t - lag);
    times.push_back(t);
    points.push_back(s.position + offset * testing::left_normal(s));
  }
}

// ---------------------------------------------------------------------------------------
// Every shipped scenario, every sample of a real closed-loop run

std::vector<std::string> shipped_scenarios() {
  std::vector<std::string> files;
  for (const char* folder : {"/scenarios", "/scenarios/gantry"}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(FEEDTUNE_SOURCE_DIR) + folder)) {
      if (entry.path().extension() == ".json") files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(ContourTrackerScenarios, EqualsTheExactSearchOnEverySampleOfEveryShippedScenario) {
  int runs = 0;
  std::int64_t tracked = 0, certified = 0;  // over all runs
  for (const std::string& file : shipped_scenarios()) {
    const Scenario scenario = load_scenario(file);
    if (!scenario.truth->planar()) continue;
    const Trajectory& path = *scenario.trajectory;
    for (const ScenarioController& controller : scenario.controllers) {
      SimulationOptions options = scenario.options;
      options.metrics.contour = true;
      options.log_every = 1;
      const SimulationSummary run =
          simulate(*scenario.truth, scenario.disturbances, path, *controller.controller, options);
      const TimeSeries& log = run.log;
      const auto column = [&](const std::string& name) {
        const auto it = std::find(log.columns.begin(), log.columns.end(), name);
        return it == log.columns.end() ? -1 : static_cast<int>(it - log.columns.begin());
      };
      const int time_column = column("t");
      const int contour_column = column("contour_error");
      ASSERT_GE(time_column, 0) << file;
      ASSERT_GE(contour_column, 0) << file;
      // The contour point: the plant's, from its state (the gantry logs it), else the
      // feed drive's axis positions.
      const std::vector<std::string> state_names = scenario.truth->state_names();
      const int first_state = state_names.empty() ? -1 : column(state_names.front());
      const int x_column = column("pos_" + scenario.truth->channel_name(0));
      const int y_column = column("pos_" + scenario.truth->channel_name(1));
      const std::size_t width = log.columns.size();
      std::vector<double> times;
      std::vector<Vector2d> points;
      std::vector<double> logged;
      for (std::int64_t row = 0; row < log.rows(); ++row) {
        const double* v = log.values.data() + static_cast<std::size_t>(row) * width;
        times.push_back(v[time_column]);
        logged.push_back(v[contour_column]);
        if (first_state >= 0) {
          PlantState x{};
          for (std::size_t i = 0; i < state_names.size(); ++i)
            x[i] = v[first_state + static_cast<int>(i)];
          points.push_back(scenario.truth->contour_point(x));
        } else {
          points.push_back(Vector2d(v[x_column], v[y_column]));
        }
      }
      ASSERT_GT(times.size(), 100u) << file;
      // What the run itself recorded (the tracker inside the metrics) against the exact search.
      double worst_logged = 0.0;
      for (std::size_t k = 0; k < times.size(); ++k) {
        const ContourPoint exact =
            contour_error(path, points[k], std::clamp(times[k], 0.0, path.duration()),
                          options.metrics.contour_search);
        worst_logged = std::max(worst_logged, std::abs(logged[k] - exact.signed_distance));
      }
      ContourTracker tracker(path, options.metrics.contour_search);
      const double worst =
          worst_difference(path, times, points, tracker, options.metrics.contour_search);
      const ContourTrackerStats& st = tracker.stats();
      const auto percent = [&](std::int64_t count) {
        return 100.0 * static_cast<double>(count) / static_cast<double>(st.samples);
      };
      std::printf(
          "[ contour  ] %-40s %-22s %7lld samples: max |tracked - exact| %.3g m (logged %.3g m);"
          " modelled %.1f%%, refined %.1f%%, exact %.2f%% (certified %.1f%%), %.3f"
          " evaluations/sample\n",
          std::filesystem::path(file).filename().c_str(), controller.name.c_str(),
          static_cast<long long>(st.samples), worst, worst_logged, percent(st.modelled),
          percent(st.refined), percent(st.exact), percent(st.certified),
          static_cast<double>(st.evaluations) / static_cast<double>(st.samples));
      EXPECT_LE(worst, kAgreement) << file << ", " << controller.name;
      EXPECT_LE(worst_logged, kAgreement) << file << ", " << controller.name;
      // The tracking is in use, not every sample a fallback, on every path that moves (a
      // point-to-point move rests most of its run, a step all of it).
      if (!path.move()) {
        EXPECT_GT(st.modelled + st.refined, st.samples / 2) << file << ", " << controller.name;
      }
      tracked += st.modelled + st.refined;
      certified += st.certified;
      ++runs;
    }
  }
  EXPECT_GE(runs, 10);
  // The constant-work proof that the exact search's Newton reaches the tracked foot carries
  // most of the tracked samples; the step-by-step replay is the exception (large lags).
  EXPECT_GE(static_cast<double>(certified), 0.75 * static_cast<double>(tracked))
      << certified << " of " << tracked << " tracked samples certified";
  // ... and the replay is exercised too (paper 001's gantry lags by many samples).
  EXPECT_LT(certified, tracked);
}

// ---------------------------------------------------------------------------------------
// Self-intersections, cusps, standstills, jumps


TEST(ContourTracker, KeepsTheBranchAtTheButterflysSelfIntersections) {
  const TrajectoryPtr path = make_butterfly({});
  const Vector2d pole(0.0, -ButterflyOptions{}.amplitude_m * (std::numbers::e - 2.0));
  const std::vector<double> passes = testing::pole_passes(*path, pole);
  ASSERT_EQ(passes.size(), 6u);
  constexpr double kTs = 1e-4;  // [s]
  for (const double lag : {0.0, 2e-4, -1e-4, 3e-3}) {
    for (const double offset : {2e-6, -2e-6, 5e-5}) {
      std::vector<double> times;
      std::vector<Vector2d> points;
      lagging_motion(*path, kTs, lag, offset, times, points);
      ContourTracker tracker(*path);
      EXPECT_LE(worst_difference(*path, times, points, tracker), kAgreement)
          << "lag " << lag << ", offset " << offset;
      // The foot at each pass stays on the pass's own branch.
      for (const double pass : passes) {
        ContourTracker local(*path);
        for (double t = pass - 0.05; t < pass + lag; t += kTs) {
          const PathSample s = path->evaluate(t - lag);
          local.next(s.position + offset * testing::left_normal(s), t, path->evaluate(t));
        }
        const double t = pass + lag;
        const PathSample own = path->evaluate(pass);
        const ContourPoint found =
            local.next(own.position + offset * testing::left_normal(own), t, path->evaluate(t));
        EXPECT_NEAR(found.path_time, pass, 1e-6) << "pass " << pass << ", lag " << lag;
        EXPECT_NEAR(found.signed_distance, offset, 1e-12) << "pass " << pass << ", lag " << lag;
      }
      EXPECT_GT(tracker.stats().modelled, tracker.stats().samples / 2);
    }
  }
}

TEST(ContourTracker, FallsBackAtTheCardioidsCuspAndTheButterflysStandstills) {
  // Two traversals of the cardioid pass its cusp at t = 2 s at rest; the butterfly stands
  // still at t = 0 and t = T. Near them |p - r|^2 is not strongly convex (or the path does
  // not move): the tracker must hand those samples to the exact search.
  struct Case {
    const char* label;
    TrajectoryPtr path;
    std::vector<double> standstills;
  };
  const Case cases[] = {
      {"cardioid",
       make_cardioid(CardioidOptions{.size_m = 0.01, .period_s = 2.0, .duration_s = 4.0}),
       {0.0, 2.0, 4.0}},
      {"butterfly", make_butterfly({}), {0.0, 10.0}},
  };
  constexpr double kTs = 1e-4;    // [s]
  constexpr double kNear = 2e-4;  // [s] the samples next to a standstill
  for (const Case& c : cases) {
    for (const double offset : {5e-6, -5e-6}) {
      ContourTracker tracker(*c.path);
      const auto n = static_cast<int>(std::llround(c.path->duration() / kTs));
      double worst = 0.0;
      int near_standstill = 0, fell_back_near = 0, at_rest = 0, fell_back_at_rest = 0;
      for (int k = 0; k <= n; ++k) {
        const double t = kTs * k;
        const PathSample s = c.path->evaluate(t - 1e-4);
        const Vector2d p = s.position + offset * testing::left_normal(s);
        const ContourPoint tracked = tracker.next(p, t, c.path->evaluate(t));
        const ContourPoint exact = contour_error(*c.path, p, t);
        worst = std::max(worst, std::abs(tracked.signed_distance - exact.signed_distance));
        const bool near = std::any_of(c.standstills.begin(), c.standstills.end(),
                                      [&](double at) { return std::abs(t - at) <= kNear; });
        const bool fell_back = tracker.last_fallback() != ContourFallback::kNone;
        if (near && k > 0) {
          ++near_standstill;
          if (fell_back) ++fell_back_near;
        }
        // At rest on the scale of a sample: the speed below what the acceleration adds
        // over one sample interval.
        const PathSample r = c.path->evaluate(t);
        if (k > 0 && r.velocity.norm() <= r.acceleration.norm() * kTs) {
          ++at_rest;
          if (fell_back) ++fell_back_at_rest;
        }
      }
      EXPECT_LE(worst, kAgreement) << c.label << ", offset " << offset;
      // With the reference at rest the exact search is the only one trusted; next to it, on
      // the side where the point is nearer than half the (vanishing) radius of curvature,
      // some samples are: those must and do agree (worst above).
      EXPECT_GE(at_rest, static_cast<int>(c.standstills.size())) << c.label;
      EXPECT_EQ(fell_back_at_rest, at_rest) << c.label << ", offset " << offset;
      EXPECT_GT(fell_back_near, 0) << c.label << ", offset " << offset;
      EXPECT_GT(near_standstill, fell_back_near / 2) << c.label;
    }
  }
}

TEST(ContourTracker, FirstSampleNonFiniteInputAndResetFallBack) {
  const TrajectoryPtr path = make_circle({});
  ContourTracker tracker(*path);
  const Vector2d on = path->evaluate(0.5).position;
  tracker.next(on, 0.5);
  EXPECT_EQ(tracker.last_fallback(), ContourFallback::kFirstSample);
  tracker.next(path->evaluate(0.5001).position, 0.5001);
  EXPECT_EQ(tracker.last_fallback(), ContourFallback::kNone);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const ContourPoint diverged = tracker.next(Vector2d(nan, 0.0), 0.5002);
  EXPECT_TRUE(std::isnan(diverged.signed_distance));
  EXPECT_EQ(tracker.last_fallback(), ContourFallback::kNonFinite);
  EXPECT_THROW(tracker.next(on, nan, path->evaluate(0.5)), std::invalid_argument);
  tracker.reset();
  tracker.next(on, 0.5003);
  EXPECT_EQ(tracker.last_fallback(), ContourFallback::kFirstSample);
  EXPECT_EQ(tracker.stats().samples, 5);
  EXPECT_EQ(tracker.stats().exact, 4);
}

TEST(ContourTracker, AJumpOfThePointGivesTheExactAnswerNotATrackedBranch) {
  // Tracking along the butterfly, the point jumps (a diverging or teleported point) at each
  // self-intersection pass: onto another branch through the pole, far off the path, or to
  // the other end of the window. The tracker must answer what the exact search answers
  // there, and on the samples after it.
  const TrajectoryPtr path = make_butterfly({});
  const Vector2d pole(0.0, -ButterflyOptions{}.amplitude_m * (std::numbers::e - 2.0));
  const std::vector<double> passes = testing::pole_passes(*path, pole);
  ASSERT_EQ(passes.size(), 6u);
  constexpr double kTs = 1e-4;
  int fell_back = 0, jumps = 0;
  for (std::size_t i = 0; i < passes.size(); ++i) {
    const double other = passes[(i + 1) % passes.size()];
    const PathSample other_branch = path->evaluate(other);
    const std::vector<Vector2d> targets = {
        pole + 2e-6 * testing::left_normal(other_branch),                   // another branch's side
        path->evaluate(passes[i] + 0.2).position,                  // far along the window
        path->evaluate(passes[i]).position + Vector2d(0.01, 0.0),  // 1 cm off
        Vector2d(0.05, 0.05),                                      // nowhere near
    };
    for (const Vector2d& target : targets) {
      ContourTracker tracker(*path);
      std::vector<double> times;
      std::vector<Vector2d> points;
      for (double t = passes[i] - 0.02; t < passes[i] + 0.02; t += kTs) {
        const PathSample s = path->evaluate(t - 1e-4);
        times.push_back(t);
        points.push_back(s.position + 1e-6 * testing::left_normal(s));
      }
      const std::size_t jump = times.size() / 2;
      points[jump] = target;
      double worst = 0.0;
      for (std::size_t k = 0; k < times.size(); ++k) {
        const ContourPoint tracked = tracker.next(points[k], times[k], path->evaluate(times[k]));
        const ContourPoint exact = contour_error(*path, points[k], times[k]);
        worst = std::max(worst, std::abs(tracked.signed_distance - exact.signed_distance));
        if (k == jump) {
          ++jumps;
          if (tracker.last_fallback() != ContourFallback::kNone) ++fell_back;
          EXPECT_NEAR(tracked.path_time, exact.path_time, 1e-6) << "pass " << passes[i];
        }
      }
      EXPECT_LE(worst, kAgreement) << "pass " << passes[i] << ", target " << target.transpose();
    }
  }
  // Most jumps cannot be certified from the previous foot and go to the exact search (the
  // others land where Newton from the reference time provably goes too).
  EXPECT_GE(fell_back, jumps / 2);
}

TEST(ContourTracker, EqualsTheExactSearchOnEveryBuiltinPathAtLagsAndOffsets) {
  const std::vector<TrajectoryPtr> paths = {
      make_butterfly({}),
      make_circle({}),
      make_circle(CircleOptions{
          .radius_m = 0.02, .frequency_hz = 1.0, .duration_s = 1.2, .ramp_in_s = 0.2}),
      make_cardioid({}),
      make_heart({}),
  };
  for (const TrajectoryPtr& path : paths) {
    for (const double ts : {1e-4, 2.5e-5}) {
      for (const double lag : {0.0, 5e-5, 1e-3, -3e-4}) {
        for (const double offset : {0.0, 1e-6, -3e-5}) {
          std::vector<double> times;
          std::vector<Vector2d> points;
          lagging_motion(*path, ts, lag, offset, times, points);
          ContourTracker tracker(*path);
          EXPECT_LE(worst_difference(*path, times, points, tracker), kAgreement)
              << path->name() << ", Ts " << ts << ", lag " << lag << ", offset " << offset;
        }
      }
    }
  }
}

}  // namespace
}  // namespace feedtune
