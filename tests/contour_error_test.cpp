// Tests of the contour error (notes section 4): the exact local search and its approximations.

#include "metrics/contour_error.h"
#include "trajectory/builtin.h"

#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string_view>
#include <utility>
#include <vector>

namespace feedtune {
namespace {

using Eigen::Vector2d;


/// Unit vector from the centre (0, -R) of paper 001's circle to the path point.
Vector2d outward(const Vector2d& position, double radius) {
  return (position - Vector2d(0.0, -radius)).normalized();
}

// The exact contour error is |p - r(t*)| with t* found to ~1e-12 s; since the distance is
// stationary in t* at the optimum, the only first-order error is the rounding of p - r, a few
// eps of the 2 cm radius (~1e-17 m). 1e-13 m leaves room for points where the search ends on
// the flat bottom of phi near a standstill, and is still 1e-8 of the smallest offset tested.
constexpr double kDistanceTolerance = 1e-13;  // [m]
// The nearest point is r(t) itself; where the path moves, t* is found to the Newton tolerance
// and the foot lies within |v| * 1e-12 s of r(t). Near a standstill t* is less determined, but
// the foot position still is: phi grows like |v|^2 dt^2 there too.
constexpr double kFootTolerance = 1e-10;  // [m]

// ---------------------------------------------------------------------------------------
// Circle at a constant radial offset

struct CircleCase {
  const char* label;
  CircleOptions options;
};

TEST(ContourErrorCircle, ConstantRadialOffsetIsRecoveredWithItsSignEverywhere) {
  const CircleCase cases[] = {
      {"no ramp", CircleOptions{}},
      {"ramp 0.2 s",
       CircleOptions{.radius_m = 0.02, .frequency_hz = 1.0, .duration_s = 1.2, .ramp_in_s = 0.2}},
  };
  // The circle runs clockwise (x = R sin, y = R cos - R), so its left is the outside: an
  // outward offset is positive, an inward one negative.
  const double offsets[] = {5e-6, -5e-6, 1e-4, -2e-3};
  std::vector<double> times = {0.0, 1e-9, 1e-6, 1e-4, 1e-3, 0.01, 0.1};
  for (int i = 1; i < 200; ++i) times.push_back(static_cast<double>(i) / 200.0);

  for (const CircleCase& c : cases) {
    const TrajectoryPtr path = make_circle(c.options);
    std::vector<double> sample_times = times;
    sample_times.push_back(path->duration() - 1e-6);
    sample_times.push_back(path->duration());
    for (const double t : sample_times) {
      const Vector2d on_path = path->evaluate(t).position;
      for (const double offset : offsets) {
        const Vector2d p = on_path + offset * outward(on_path, c.options.radius_m);
        // The guess is the reference time itself, or a little off either way as in tracking.
        for (const double guess : {t, t + 0.01, t - 0.01}) {
          const ContourPoint found = contour_error(*path, p, guess);
          EXPECT_NEAR(found.signed_distance, offset, kDistanceTolerance)
              << c.label << ", t = " << t << ", guess " << guess;
          EXPECT_LE((path->evaluate(found.path_time).position - on_path).norm(), kFootTolerance)
              << c.label << ", t = " << t << ", guess " << guess
              << ", found t* = " << found.path_time;
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------
// Butterfly: standstills at both ends and self-intersections

TEST(ContourErrorButterfly, TracksAConstantNormalOffsetAlongTheWholePath) {
  const TrajectoryPtr path = make_butterfly({});
  // 5 um is far below the tightest turn radius (0.18 mm, at the origin), so the foot of the
  // normal is the nearest point of the local branch.
  constexpr double kOffset = 5e-6;         // [m]
  constexpr double kReferenceLead = 2e-3;  // [s] the reference runs a little ahead, as in tracking
  constexpr int kSamples = 4000;
  for (const double side : {1.0, -1.0}) {
    for (int i = 0; i <= kSamples; ++i) {
      const double t = path->duration() * static_cast<double>(i) / kSamples;
      const PathSample s = path->evaluate(t);
      const Vector2d p = s.position + side * kOffset * testing::left_normal(s);
      const ContourPoint found = contour_error(*path, p, t + kReferenceLead);
      EXPECT_NEAR(found.signed_distance, side * kOffset, kDistanceTolerance) << "t = " << t;
      EXPECT_LE((path->evaluate(found.path_time).position - s.position).norm(), kFootTolerance)
          << "t = " << t << ", found t* = " << found.path_time;
    }
  }
}

TEST(ContourErrorButterfly, StartAndEndAtTheOriginAreNotConfused) {
  // The butterfly is closed: r(0) = r(T) = 0. A point near the origin belongs to the start
  // when the reference is at the start, and to the end when it is at the end.
  const TrajectoryPtr path = make_butterfly({});
  const double end = path->duration();
  constexpr double kNearOrigin = 3e-6;  // [m]
  for (const Vector2d& p :
       {Vector2d(kNearOrigin, kNearOrigin), Vector2d(-kNearOrigin, -kNearOrigin),
        Vector2d(0.0, kNearOrigin), Vector2d(kNearOrigin, 0.0)}) {
    for (const double guess : {0.0, 0.05, 0.2}) {
      const ContourPoint found = contour_error(*path, p, guess);
      EXPECT_LE(found.path_time, guess + ContourErrorOptions{}.window_s) << p.transpose();
      EXPECT_LE(std::abs(found.signed_distance), p.norm() + kDistanceTolerance);
    }
    for (const double guess : {end, end - 0.05, end - 0.2}) {
      const ContourPoint found = contour_error(*path, p, guess);
      EXPECT_GE(found.path_time, guess - ContourErrorOptions{}.window_s) << p.transpose();
      EXPECT_LE(std::abs(found.signed_distance), p.norm() + kDistanceTolerance);
    }
  }
  // At both ends the path leaves/arrives along +x, so the point above the origin is on the
  // left at both ends.
  EXPECT_NEAR(contour_error(*path, Vector2d(0.0, kNearOrigin), 0.0).signed_distance, kNearOrigin,
              kDistanceTolerance);
  EXPECT_NEAR(contour_error(*path, Vector2d(0.0, kNearOrigin), end).signed_distance, kNearOrigin,
              kDistanceTolerance);
  EXPECT_NEAR(contour_error(*path, Vector2d(0.0, -kNearOrigin), end).signed_distance, -kNearOrigin,
              kDistanceTolerance);
}


TEST(ContourErrorButterfly, PointNearASelfIntersectionStaysOnItsOwnBranch) {
  const TrajectoryPtr path = make_butterfly({});
  const double amplitude = ButterflyOptions{}.amplitude_m;
  const Vector2d pole(0.0, -amplitude * (std::numbers::e - 2.0));
  const std::vector<double> passes = testing::pole_passes(*path, pole);
  // Six branches cross at the pole (measured t = 3.363, 3.882, 4.708, 5.292, 6.118, 6.637 s).
  ASSERT_EQ(passes.size(), 6u);

  const double window = ContourErrorOptions{}.window_s;
  for (std::size_t k = 0; k + 1 < passes.size(); ++k) {
    // The passes are further apart in time than the window, so each search window holds one
    // branch through the pole: the premise of "local".
    ASSERT_GT(passes[k + 1] - passes[k], 2.0 * window);
  }

  constexpr double kOffset = 2e-6;  // [m] off the pole, along the normal of one branch
  for (const double pass : passes) {
    const PathSample own = path->evaluate(pass);
    const Vector2d p = pole + kOffset * testing::left_normal(own);

    // A global search over the whole path finds another branch nearer than ours: a point off
    // a crossing is nearer the crossing branch, by the factor |cos| of the crossing angle.
    double global_distance = std::numeric_limits<double>::infinity();
    double global_time = 0.0;
    constexpr int kGlobalSamples = 400000;  // 25 us apart: < 3 nm of path at the pole
    for (int i = 0; i <= kGlobalSamples; ++i) {
      const double t = path->duration() * static_cast<double>(i) / kGlobalSamples;
      const double d = (path->evaluate(t).position - p).norm();
      if (d < global_distance) {
        global_distance = d;
        global_time = t;
      }
    }
    EXPECT_LT(global_distance, 0.999 * kOffset) << "pass at " << pass;
    EXPECT_GT(std::abs(global_time - pass), window) << "pass at " << pass;

    // The local search, started from guesses on our branch, keeps our branch.
    for (const double lead : {0.0, 0.02, -0.05, 0.15, -0.2}) {
      const ContourPoint found = contour_error(*path, p, pass + lead);
      EXPECT_NEAR(found.path_time, pass, 1e-9) << "pass at " << pass << ", lead " << lead;
      EXPECT_NEAR(found.signed_distance, kOffset, kDistanceTolerance)
          << "pass at " << pass << ", lead " << lead;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Cardioid: r = a (1 - cos th), with its cusp at the origin where the motion starts and ends
// at rest

/// The cardioid's point at polar angle th, from its formula (not from the trajectory).
Vector2d cardioid_point(double size, double th) {
  return size * (1.0 - std::cos(th)) * Vector2d(std::cos(th), std::sin(th));
}

struct ArcPoint {
  double distance = std::numeric_limits<double>::infinity();  ///< [m]
  double th = 0.0;                                            ///< [rad]
};

/// The point of the cardioid's arc th in [lo, hi] nearest to p, found without the contour
/// error's code: a scan of the arc at 1e5 angles, then golden-section search on the squared
/// distance between the neighbours of the best sample (the distance is unimodal there, the
/// samples being far closer than the scales of the curve away from the cusp).
ArcPoint nearest_on_arc(double size, const Vector2d& p, double lo, double hi) {
  const auto distance2 = [&](double th) { return (cardioid_point(size, th) - p).squaredNorm(); };
  constexpr int kScan = 100000;
  const double step = (hi - lo) / kScan;
  int best = 0;
  for (int i = 1; i <= kScan; ++i) {
    if (distance2(lo + step * i) < distance2(lo + step * best)) best = i;
  }
  double left = std::max(lo, lo + step * (best - 1));
  double right = std::min(hi, lo + step * (best + 1));
  const double ratio = 0.5 * (std::sqrt(5.0) - 1.0);
  for (int k = 0; k < 200 && right - left > 1e-16; ++k) {
    const double m1 = right - ratio * (right - left);
    const double m2 = left + ratio * (right - left);
    if (distance2(m1) < distance2(m2)) {
      right = m2;
    } else {
      left = m1;
    }
  }
  const double th = 0.5 * (left + right);
  return {std::sqrt(distance2(th)), th};
}

/// The time at which the cardioid with these options reaches polar angle th (inverting its
/// time law th = 2 pi (D / T) S(t / D) by bisection; S increases on [0, 1]).
double cardioid_time_at(const CardioidOptions& options, double th) {
  const double duration = options.duration_s.value_or(options.period_s);
  const auto law = [&](double t) {
    const double s = t / duration;
    const double smoothstep = s * s * s * s * (35.0 + s * (-84.0 + s * (70.0 - 20.0 * s)));
    return 2.0 * std::numbers::pi * duration / options.period_s * smoothstep;
  };
  double left = 0.0;
  double right = duration;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (left + right);
    (law(mid) < th ? left : right) = mid;
  }
  return 0.5 * (left + right);
}

TEST(ContourErrorCardioid, NormalOffsetIsTheSignedDistanceAwayFromTheCusp) {
  // Within 0.2 rad of the cusp the two branches come closer than 40 um * (a / 10 mm) and the
  // radius of curvature (4a/3) sin(th/2) falls below 1.3 mm * (a / 10 mm); outside, a 5 um
  // offset along the normal has the foot of that normal as its nearest point.
  constexpr double kOffset = 5e-6;         // [m]
  constexpr double kReferenceLead = 2e-3;  // [s] the reference runs a little ahead
  constexpr double kCuspAngle = 0.2;       // [rad]
  constexpr int kSamples = 4000;
  for (const CardioidOptions& options :
       {CardioidOptions{}, CardioidOptions{.size_m = 0.02, .period_s = 2.0, .duration_s = 4.0}}) {
    const TrajectoryPtr path = make_cardioid(options);
    const double cusp_radius = options.size_m * (1.0 - std::cos(kCuspAngle));
    int tested = 0;
    for (int i = 0; i <= kSamples; ++i) {
      const double t = path->duration() * static_cast<double>(i) / kSamples;
      const PathSample s = path->evaluate(t);
      if (s.position.norm() < cusp_radius) continue;
      ++tested;
      for (const double side : {1.0, -1.0}) {
        const Vector2d p = s.position + side * kOffset * testing::left_normal(s);
        const ContourPoint found = contour_error(*path, p, t + kReferenceLead);
        EXPECT_NEAR(found.signed_distance, side * kOffset, kDistanceTolerance)
            << "D = " << path->duration() << ", t = " << t << ", side " << side;
        EXPECT_LE((path->evaluate(found.path_time).position - s.position).norm(), kFootTolerance)
            << "D = " << path->duration() << ", t = " << t << ", found t* = " << found.path_time;
      }
    }
    EXPECT_GT(tested, kSamples / 2);
  }
}

TEST(ContourErrorCardioid, PointNearTheCuspTakesTheBranchOfItsTimeGuess) {
  // Near the cusp the branch leaving it (th just above 0, y > 0) and the branch arriving at
  // it (th just below 2 pi, y < 0) run side by side, mirror images in the x axis, and they
  // are far apart in time: the motion leaves the cusp at t = 0 and comes back at t = D. A
  // point between them (on the axis) or beyond the axis (nearer the arriving branch) belongs
  // to the branch of the time guess: its foot is on that branch, near the guess, and the
  // distance is the distance to that branch, even where the other one is nearer.
  const CardioidOptions options;
  const TrajectoryPtr path = make_cardioid(options);
  const double a = options.size_m;
  const double pi = std::numbers::pi;
  for (const double th : {0.1, 0.2, 0.3, 0.5}) {  // 50 um to 1.1 mm from the cusp
    const Vector2d on_leaving = cardioid_point(a, th);
    for (const double fraction : {0.0, -0.5}) {
      const Vector2d p(on_leaving.x(), fraction * on_leaving.y());
      const ArcPoint leaving = nearest_on_arc(a, p, 0.0, pi);
      const ArcPoint arriving = nearest_on_arc(a, p, pi, 2.0 * pi);
      if (fraction < 0.0) {
        // The premise: the other branch is the nearer one, so a global search would jump.
        ASSERT_LT(arriving.distance, 0.9 * leaving.distance) << "th = " << th;
      }
      const double t_leaving = cardioid_time_at(options, th);
      const double t_arriving = path->duration() - t_leaving;  // S(1 - s) = 1 - S(s)
      // Guesses at the branch's time and a tracking lag or lead either way.
      for (const double lead : {0.0, 0.02, -0.02, 0.1}) {
        const ContourPoint from_leaving = contour_error(*path, p, t_leaving + lead);
        // Between the branches is outside the cardioid, on the right of both.
        EXPECT_NEAR(from_leaving.signed_distance, -leaving.distance, kDistanceTolerance)
            << "th = " << th << ", fraction " << fraction << ", lead " << lead;
        EXPECT_LE((path->evaluate(from_leaving.path_time).position - cardioid_point(a, leaving.th))
                      .norm(),
                  kFootTolerance)
            << "th = " << th << ", fraction " << fraction << ", lead " << lead;

        const ContourPoint from_arriving = contour_error(*path, p, t_arriving - lead);
        EXPECT_NEAR(from_arriving.signed_distance, -arriving.distance, kDistanceTolerance)
            << "th = " << th << ", fraction " << fraction << ", lead " << lead;
        EXPECT_LE(
            (path->evaluate(from_arriving.path_time).position - cardioid_point(a, arriving.th))
                .norm(),
            kFootTolerance)
            << "th = " << th << ", fraction " << fraction << ", lead " << lead;
      }
    }
  }
}

TEST(ContourErrorCardioid, CuspPassedMidMotionKeepsTheBranchOfAGuessFartherFromTheCusp) {
  // Two traversals: the motion passes the cusp at t = D / 2 = 2 s at zero speed, and within
  // 0.3 rad of it both branches lie inside one search window (th' = 6.9 rad/s there: 44 ms
  // each side). A guess at the foot's time or farther from the cusp (a tracking lag on the
  // leaving branch, a lead on the arriving one) keeps the branch: Newton converges on it.
  // A guess between the foot and the cusp, where the path nearly stops, may not: Newton
  // fails there and the scan returns the nearest point of the window (contour_error.h), as
  // at the heart's cusps.
  const CardioidOptions options{.size_m = 0.01, .period_s = 2.0, .duration_s = 4.0};
  const TrajectoryPtr path = make_cardioid(options);
  const double a = options.size_m;
  const double pi = std::numbers::pi;
  for (const double th : {0.05, 0.1, 0.2, 0.3, 0.5}) {  // 12 um to 1.1 mm from the cusp
    const Vector2d on_leaving = cardioid_point(a, th);
    for (const double fraction : {0.0, -0.5}) {
      const Vector2d p(on_leaving.x(), fraction * on_leaving.y());
      const ArcPoint leaving = nearest_on_arc(a, p, 0.0, pi);
      const ArcPoint arriving = nearest_on_arc(a, p, pi, 2.0 * pi);
      const double t_leaving = cardioid_time_at(options, 2.0 * pi + th);
      const double t_arriving = cardioid_time_at(options, 2.0 * pi - th);
      ASSERT_LT(t_leaving - t_arriving, ContourErrorOptions{}.window_s);  // the premise
      for (const double away : {0.0, 0.005, 0.02, 0.05}) {
        const ContourPoint from_leaving = contour_error(*path, p, t_leaving + away);
        EXPECT_NEAR(from_leaving.signed_distance, -leaving.distance, kDistanceTolerance)
            << "th = " << th << ", fraction " << fraction << ", away " << away;
        EXPECT_LE((path->evaluate(from_leaving.path_time).position - cardioid_point(a, leaving.th))
                      .norm(),
                  kFootTolerance)
            << "th = " << th << ", fraction " << fraction << ", away " << away;
        const ContourPoint from_arriving = contour_error(*path, p, t_arriving - away);
        EXPECT_NEAR(from_arriving.signed_distance, -arriving.distance, kDistanceTolerance)
            << "th = " << th << ", fraction " << fraction << ", away " << away;
        EXPECT_LE(
            (path->evaluate(from_arriving.path_time).position - cardioid_point(a, arriving.th))
                .norm(),
            kFootTolerance)
            << "th = " << th << ", fraction " << fraction << ", away " << away;
      }
    }
  }
}

TEST(ContourErrorCardioid, StartAndEndAtTheCuspAreNotConfused) {
  // At the cusp itself the motion is at rest (v = a = j = 0) at t = 0 and at t = D. A point
  // 1 um above or below the cusp is 1 um from the path (to 3.4 delta^3 / a^2 = 4e-14 m: the
  // leaving branch rises towards a point above), and its side follows the direction of
  // travel at the end the guess is at: leaving along +x at the start, arriving along -x at
  // the end.
  const TrajectoryPtr path = make_cardioid({});
  const double end = path->duration();
  const double window = ContourErrorOptions{}.window_s;
  constexpr double kNearCusp = 1e-6;  // [m]
  for (const double side : {1.0, -1.0}) {
    const Vector2d p(0.0, side * kNearCusp);
    for (const double guess : {0.0, 0.05, 0.2}) {
      const ContourPoint found = contour_error(*path, p, guess);
      EXPECT_LE(found.path_time, guess + window) << "side " << side << ", guess " << guess;
      EXPECT_NEAR(found.signed_distance, side * kNearCusp, kDistanceTolerance)
          << "side " << side << ", guess " << guess;
    }
    for (const double guess : {end, end - 0.05, end - 0.2}) {
      const ContourPoint found = contour_error(*path, p, guess);
      EXPECT_GE(found.path_time, guess - window) << "side " << side << ", guess " << guess;
      EXPECT_NEAR(found.signed_distance, -side * kNearCusp, kDistanceTolerance)
          << "side " << side << ", guess " << guess;
    }
  }
}

// ---------------------------------------------------------------------------------------
// Window, points on the path, misuse

TEST(ContourErrorWindow, SearchStaysInsideTheWindow) {
  const TrajectoryPtr path = make_circle({});
  const ContourErrorOptions options{.window_s = 0.1};
  // A point beside r(0.5) with the reference at 0.2: the nearest point inside the window is
  // its end, r(0.3), and it is not the foot of a normal.
  const Vector2d on_path = path->evaluate(0.5).position;
  const Vector2d p = on_path + 1e-5 * outward(on_path, 0.02);
  const ContourPoint found = contour_error(*path, p, 0.2, options);
  EXPECT_NEAR(found.path_time, 0.3, 1e-12);
  EXPECT_NEAR(std::abs(found.signed_distance), (p - path->evaluate(0.3).position).norm(), 1e-15);
}

TEST(ContourErrorWindow, PointsOnThePathAreAtZeroDistance) {
  const TrajectoryPtr paths[] = {
      make_butterfly({}), make_circle({}),   make_circle({.duration_s = 1.0, .ramp_in_s = 0.3}),
      make_heart({}),     make_cardioid({}), make_cardioid({.period_s = 2.0, .duration_s = 4.0})};
  for (const TrajectoryPtr& path : paths) {
    for (int i = 0; i <= 400; ++i) {
      const double t = path->duration() * static_cast<double>(i) / 400.0;
      const ContourPoint found = contour_error(*path, path->evaluate(t).position, t);
      EXPECT_LE(std::abs(found.signed_distance), kDistanceTolerance)
          << path->name() << " t = " << t;
    }
  }
}

TEST(ContourErrorWindow, RejectsMisuseAndPropagatesNonFinitePoints) {
  const TrajectoryPtr path = make_circle({});
  const Vector2d p(0.001, 0.0);
  EXPECT_THROW(contour_error(*path, p, 0.0, {.window_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(contour_error(*path, p, 0.0, {.max_iterations = -1}), std::invalid_argument);
  EXPECT_THROW(contour_error(*path, p, 0.0, {.tolerance_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(contour_error(*path, p, std::numeric_limits<double>::quiet_NaN()),
               std::invalid_argument);
  const ContourPoint diverged =
      contour_error(*path, Vector2d(std::numeric_limits<double>::quiet_NaN(), 0.0), 0.5);
  EXPECT_TRUE(std::isnan(diverged.signed_distance));
  // Without Newton iterations the scan alone still finds the exact point.
  const Vector2d on_path = path->evaluate(0.4).position;
  const Vector2d beside = on_path - 1e-5 * outward(on_path, 0.02);
  EXPECT_NEAR(contour_error(*path, beside, 0.45, {.max_iterations = 0}).path_time,
              contour_error(*path, beside, 0.45).path_time, 1e-10);
}

// ---------------------------------------------------------------------------------------
// Approximations

TEST(ContourErrorApproximation, AgreesWithTheExactValueForSmallOffsetsOnACircle) {
  constexpr double kRadius = 0.02;
  const TrajectoryPtr path = make_circle({.radius_m = kRadius});
  for (int i = 0; i <= 100; ++i) {
    const double t = 0.05 + 0.9 * static_cast<double>(i) / 100.0;
    const PathSample reference = path->evaluate(t);
    for (const double offset : {1e-6, -1e-6, 1e-5, -1e-5}) {
      // The actual point lags the reference by `lag` along the circle and sits `offset` off it.
      for (const double lag : {0.0, 1e-4, 1e-3}) {
        const Vector2d behind = path->evaluate(t - lag).position;
        const Vector2d p = behind + offset * outward(behind, kRadius);
        const double exact = contour_error(*path, p, t).signed_distance;
        ASSERT_NEAR(exact, offset, kDistanceTolerance);
        // The osculating circle of a circle is the circle: the circular approximation is
        // exact up to rounding of the tracking error, whatever the lag.
        EXPECT_NEAR(contour_error_circular(reference, p), exact, 1e-15) << "lag " << lag;
        // The tangent line departs from the circle by |e|^2 / 2R over a tracking error e.
        const double tracking_error = (p - reference.position).norm();
        const double tangent_bound = tracking_error * tracking_error / kRadius + 1e-16;
        EXPECT_NEAR(contour_error_tangential(reference, p), exact, tangent_bound) << "lag " << lag;
      }
    }
  }
}

TEST(ContourErrorApproximation, AgreesWithTheExactValueOnTheButterflyToSecondOrder) {
  // Away from the standstills, for an offset of 1 um and a lag of 1 ms (<= 95 nm along the
  // path), both approximations err by O(kappa |e|^2) <= |e|^2 / 0.18 mm ~ 6e-9 m.
  const TrajectoryPtr path = make_butterfly({});
  constexpr double kOffset = 1e-6;
  constexpr double kLag = 1e-3;
  for (int i = 1; i < 1000; ++i) {
    const double t = path->duration() * static_cast<double>(i) / 1000.0;
    const PathSample behind = path->evaluate(t - kLag);
    const Vector2d p = behind.position + kOffset * testing::left_normal(behind);
    const PathSample reference = path->evaluate(t);
    const double exact = contour_error(*path, p, t).signed_distance;
    ASSERT_NEAR(exact, kOffset, 1e-12) << "t = " << t;
    const double e = (p - reference.position).norm();
    const double bound = e * e / 0.18e-3 + 1e-15;
    EXPECT_NEAR(contour_error_tangential(reference, p), exact, bound) << "t = " << t;
    EXPECT_NEAR(contour_error_circular(reference, p), exact, bound) << "t = " << t;
  }
}

TEST(ContourErrorApproximation, CircularBecomesTangentialOnStraightPieces) {
  PathSample straight;
  straight.position = Vector2d(0.1, 0.2);
  straight.velocity = Vector2d(0.05, 0.0);
  const Vector2d p(0.1003, 0.2 - 4e-6);  // 0.3 mm along, 4 um to the right
  constexpr double kRounding = 1e-16;    // [m] representing p and 0.2 - 4e-6
  EXPECT_NEAR(contour_error_tangential(straight, p), -4e-6, kRounding);
  EXPECT_NEAR(contour_error_circular(straight, p), -4e-6, kRounding);
  // Bent to a radius of 1 km to the left, the circle's distance grows by the sagitta of the
  // along-track offset, s^2 / 2R = 4.5e-11 m: computed without cancellation at that radius.
  constexpr double kRadius = 1000.0;
  straight.acceleration = Vector2d(0.0, 0.05 * 0.05 / kRadius);
  EXPECT_NEAR(contour_error_circular(straight, p), -4e-6 - 0.5 * 3e-4 * 3e-4 / kRadius, kRounding);
}

TEST(ContourErrorApproximation, UseTheDirectionOfTravelWhereTheReferenceIsAtRest) {
  PathSample rest;  // at the origin, about to move along +x through its acceleration
  rest.acceleration = Vector2d(1.0, 0.0);
  EXPECT_DOUBLE_EQ(contour_error_tangential(rest, Vector2d(0.0, 3e-6)), 3e-6);
  EXPECT_DOUBLE_EQ(contour_error_circular(rest, Vector2d(0.0, -3e-6)), -3e-6);
  rest.acceleration = Vector2d::Zero();
  rest.jerk = Vector2d(0.0, 2.0);  // about to move along +y: +x is on its right
  EXPECT_DOUBLE_EQ(contour_error_tangential(rest, Vector2d(3e-6, 0.0)), -3e-6);
  rest.jerk = Vector2d::Zero();  // no direction at all: the distance to the point remains
  EXPECT_DOUBLE_EQ(contour_error_tangential(rest, Vector2d(3e-6, 4e-6)), 5e-6);
  // The butterfly at t = 0 is such a point (v = a = 0): the tangential value agrees with the
  // exact one in sign and size.
  const TrajectoryPtr butterfly = make_butterfly({});
  const PathSample start = butterfly->evaluate(0.0);
  EXPECT_DOUBLE_EQ(contour_error_tangential(start, Vector2d(0.0, 3e-6)), 3e-6);
}


// ---------------------------------------------------------------------------------------
// The scan's samples kept between calls (ContourScanSamples)

/// A path that counts its evaluations.
class CountedPath final : public Trajectory {
 public:
  explicit CountedPath(TrajectoryPtr path) : path_(std::move(path)) {}
  std::string_view name() const override { return path_->name(); }
  double duration() const override { return path_->duration(); }
  PathSample evaluate(double t) const override {
    ++evaluations;
    return path_->evaluate(t);
  }
  mutable long evaluations = 0;

 private:
  TrajectoryPtr path_;
};

TEST(ContourErrorScanSamples, KeptSamplesGiveTheSameAnswersBitForBitAtAFractionOfTheEvaluations) {
  // Points inside the cardioid's cusp (t = 2 s, where the path stands still) and within
  // 20 ms of it, where Newton fails for most of them and the call scans its window: kept
  // samples must change no answer and spare most of the scan's evaluations.
  const CountedPath path(
      make_cardioid(CardioidOptions{.size_m = 0.01, .period_s = 2.0, .duration_s = 4.0}));
  ContourScanSamples kept;
  long plain_evaluations = 0, kept_evaluations = 0;
  int calls = 0;
  for (double t = 1.98; t <= 2.02; t += 5e-5, ++calls) {
    const PathSample s = path.evaluate(t - 2e-4);
    for (const double offset : {1e-3, 3e-4}) {
      const Vector2d p = s.position + offset * testing::left_normal(s);
      path.evaluations = 0;
      const ContourPoint plain = contour_error(path, p, t);
      plain_evaluations += path.evaluations;
      path.evaluations = 0;
      const ContourPoint with_kept = contour_error(path, p, t, {}, &kept);
      kept_evaluations += path.evaluations;
      ASSERT_EQ(plain.signed_distance, with_kept.signed_distance) << "t " << t;
      ASSERT_EQ(plain.path_time, with_kept.path_time) << "t " << t;
    }
  }
  std::printf("[ scan     ] %d calls of 2 points: %ld path evaluations, %ld with kept samples\n",
              calls, plain_evaluations, kept_evaluations);
  ASSERT_GT(calls, 700);
  // The scans dominate: over 100 evaluations per call (of two points) without kept samples.
  EXPECT_GT(plain_evaluations, 100L * calls);
  EXPECT_LT(kept_evaluations, plain_evaluations / 4)
      << kept_evaluations << " against " << plain_evaluations;
}

}  // namespace
}  // namespace feedtune
