// The ballbar view of circle runs (src/metrics/metrics.h, BallbarMetrics): radial deviation,
// circularity and reversal spikes from true points placed around the reference circle.

#include "metrics/metrics.h"
#include "trajectory/builtin.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

namespace feedtune {
namespace {

constexpr double kTs = 1e-4;
constexpr double kR = 0.02;
// Sub-nanometre deviations are rounding of |p - c| - R on a 20 mm circle (a few ulps of R).
constexpr double kRoundingM = 1e-13;

CircleOptions circle_options(bool clockwise) {
  CircleOptions o;
  o.radius_m = kR;
  o.frequency_hz = 1.0;
  o.ramp_in_s = 0.25;
  o.duration_s = 2.25;
  o.clockwise = clockwise;
  return o;
}

// Runs the recorder over the circle with the true point at polar angle th (that of the
// reference) and radius R + dr(t, th).
RunMetrics ballbar_of(const TrajectoryPtr& path,
                      const std::function<double(double, double)>& radial_deviation) {
  MetricsOptions options;
  options.contour = false;
  const auto n = static_cast<std::int64_t>(std::llround(path->duration() / kTs));
  MetricsRecorder recorder(options, *path, 2, n + 1, kTs, {}, true);
  const Eigen::Vector2d centre = path->circle()->centre;
  for (std::int64_t k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * kTs;
    const PathSample r = path->evaluate(t);
    const Eigen::Vector2d rel = r.position - centre;
    const double th = std::atan2(rel.y(), rel.x());
    const Eigen::Vector2d p =
        centre + (kR + radial_deviation(t, th)) * Eigen::Vector2d(std::cos(th), std::sin(th));
    const AxisReference ref[2] = {{r.position.x(), 0, 0, 0}, {r.position.y(), 0, 0, 0}};
    const double q[2] = {p.x(), p.y()};
    recorder.record_position(t, r, ref, q, p);
  }
  return recorder.finish(path->duration());
}

TEST(Ballbar, ACircleAtAKnownRadialOffsetGivesThatOffsetAndNoCircularity) {
  for (const bool clockwise : {true, false}) {
    const TrajectoryPtr path = make_circle(circle_options(clockwise));
    for (const double offset : {3e-6, -7.5e-6}) {
      const RunMetrics m = ballbar_of(path, [&](double, double) { return offset; });
      ASSERT_TRUE(m.has_ballbar);
      EXPECT_NEAR(m.ballbar.mean_radial_m, offset, kRoundingM);
      EXPECT_NEAR(m.ballbar.min_radial_m, offset, kRoundingM);
      EXPECT_NEAR(m.ballbar.max_radial_m, offset, kRoundingM);
      EXPECT_LT(m.ballbar.circularity_m, 2 * kRoundingM);
      // No spike on a perfect circle: every crossing's peak is rounding.
      EXPECT_FALSE(m.ballbar.spikes.empty());
      for (const ReversalSpike& s : m.ballbar.spikes) EXPECT_LT(std::abs(s.peak_m), kRoundingM);
      EXPECT_LE(m.ballbar.angle_deg.size(), 1100u);
      EXPECT_EQ(m.ballbar.angle_deg.size(), m.ballbar.radial_m.size());
    }
  }
}

// An ellipse with semi-axes R + a (x) and R - a (y): circularity 2a, whatever the direction.
TEST(Ballbar, AnEllipseGivesCircularityTwiceItsSemiAxisDifference) {
  for (const bool clockwise : {true, false}) {
    const TrajectoryPtr path = make_circle(circle_options(clockwise));
    for (const double a : {1e-6, 20e-6}) {
      const RunMetrics m = ballbar_of(path, [&](double, double th) {
        const double x = (kR + a) * std::cos(th), y = (kR - a) * std::sin(th);
        return std::hypot(x, y) - kR;
      });
      // The samples pass within 0.02 degrees of the axes: the extremes are met to 1e-4 relative.
      EXPECT_NEAR(m.ballbar.circularity_m, 2.0 * a, 1e-4 * 2.0 * a) << a;
      EXPECT_NEAR(m.ballbar.max_radial_m, a, 1e-4 * a);
      EXPECT_NEAR(m.ballbar.min_radial_m, -a, 1e-4 * a);
    }
  }
}

// A Gaussian bump of height h and full width at half height w just after a quadrant crossing
// is found there with its size and duration; the other crossings show none.
TEST(Ballbar, ASpikeAtAQuadrantIsFoundWithItsSizeAndDuration) {
  // Clockwise the first crossing after the ramp-in (u = pi/2, t = 0.375 s) is the right side,
  // where x reverses; counter-clockwise the left.
  constexpr double kCrossing = 0.375;
  constexpr double kLag = 0.002;  // [s] the spike follows the reversal
  for (const bool clockwise : {true, false}) {
    const TrajectoryPtr path = make_circle(circle_options(clockwise));
    for (const auto& spike : {std::pair{4e-6, 0.004}, std::pair{-2e-6, 0.008}}) {
      const double height = spike.first, width = spike.second;  // clang 14 cannot capture bindings
      const RunMetrics m = ballbar_of(path, [&](double t, double) {
        const double d = t - kCrossing - kLag;
        return height * std::exp(-4.0 * std::log(2.0) * d * d / (width * width));
      });
      ASSERT_FALSE(m.ballbar.spikes.empty());
      const ReversalSpike& s = m.ballbar.spikes.front();
      // The first sample past the line (the reference is on it at 0.375 s to rounding).
      EXPECT_NEAR(s.time_s, kCrossing, 1.5 * kTs);
      EXPECT_EQ(s.axis, "x");
      EXPECT_EQ(s.angle_deg, clockwise ? 0.0 : 180.0);
      // The window's median is the floor (0): the peak is the bump's height to sampling.
      EXPECT_NEAR(s.peak_m, height, 1e-3 * std::abs(height));
      // Samples beyond half height span the width to within a sample on each side.
      EXPECT_NEAR(s.duration_s, width, 2.0 * kTs);
      for (std::size_t i = 1; i < m.ballbar.spikes.size(); ++i)
        EXPECT_LT(std::abs(m.ballbar.spikes[i].peak_m), 1e-3 * std::abs(height));
      EXPECT_NEAR(m.ballbar.circularity_m, std::abs(height), 1e-3 * std::abs(height));
      RecordProperty("spike_" + std::to_string(height),
                     std::to_string(s.peak_m) + " m, " + std::to_string(s.duration_s) + " s");
    }
  }
}

}  // namespace
}  // namespace feedtune
