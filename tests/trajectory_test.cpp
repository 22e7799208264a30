// Tests of the built-in reference trajectories (notes section 3) and of user paths.

#include "core/input_error.h"
#include "io/json_reader.h"
#include "io/scenario_json.h"
#include "io/user_path_csv.h"
#include "trajectory/builtin.h"
#include "trajectory/user_path.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace feedtune {
namespace {

using Eigen::Vector2d;

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();

/// Largest norm of a sample quantity over `count` + 1 evenly spaced times of [0, duration].
double peak(const Trajectory& path, const std::function<Vector2d(const PathSample&)>& quantity,
            int count = 20000) {
  double largest = 0.0;
  for (int i = 0; i <= count; ++i) {
    const double t = path.duration() * static_cast<double>(i) / count;
    largest = std::max(largest, quantity(path.evaluate(t)).norm());
  }
  return largest;
}

// ---------------------------------------------------------------------------------------
// Analytic derivatives against central finite differences, one property suite run over every
// built-in trajectory (with default and non-default options).

struct DerivativeCase {
  std::string label;
  std::function<TrajectoryPtr()> make;
  /// Times where the fourth derivative jumps (the end of a circle's ramp, where the snap
  /// 60 / Tr^3 of the smoothstep stops). A stencil straddling one errs in the jerk check by
  /// ~h |jump| / 4, so stencils are kept off them; the join itself is tested separately.
  std::vector<double> snap_jumps = {};
};

std::ostream& operator<<(std::ostream& out, const DerivativeCase& c) { return out << c.label; }

// The central difference (f(t+h) - f(t-h)) / 2h of a smooth f errs by h^2/6 |f'''| (truncation)
// plus about eps |f| / h (rounding). With h = 1e-5 of the duration, and the fastest harmonic
// of these paths at most ~14 rad/s (the 2 th term of the cardioid on 2 s traversals) over a
// duration of a few seconds, truncation is ~1e-8 to 1e-7 of the derivative's peak (measured:
// at most 7e-8, the jerk of that cardioid; 5e-8, the jerk of the ramped circle) and rounding
// ~1e-11. The tolerance, 1e-6 of the peak of the derivative checked, sits over ten times above
// that and orders below the error a wrong factor or sign in any chain-rule term would make
// (a factor 1.0001 on the cardioid's third derivative of th fails the jerk check fivefold).
constexpr double kFiniteDifferenceStepFraction = 1e-5;
constexpr double kFiniteDifferenceRelativeTolerance = 1e-6;
constexpr int kDerivativeSampleTimes = 997;  // prime, so samples do not line up with the period

class TrajectoryDerivatives : public ::testing::TestWithParam<DerivativeCase> {
 protected:
  /// Checks that derivative(sample) is the central difference of level(sample) at many times.
  void expect_derivative(const std::function<Vector2d(const PathSample&)>& level,
                         const std::function<Vector2d(const PathSample&)>& derivative,
                         const char* what) const {
    const TrajectoryPtr path = GetParam().make();
    const double duration = path->duration();
    const double h = kFiniteDifferenceStepFraction * duration;
    const double tolerance = kFiniteDifferenceRelativeTolerance * peak(*path, derivative);
    double worst = 0.0;
    double worst_time = 0.0;
    for (int i = 0; i <= kDerivativeSampleTimes; ++i) {
      // Keep the stencil inside [0, duration]: evaluate() clamps outside it.
      const double t = h + (duration - 2.0 * h) * static_cast<double>(i) / kDerivativeSampleTimes;
      const auto straddles = [&](double jump) { return std::abs(t - jump) < h; };
      if (std::any_of(GetParam().snap_jumps.begin(), GetParam().snap_jumps.end(), straddles)) {
        continue;
      }
      const Vector2d central =
          (level(path->evaluate(t + h)) - level(path->evaluate(t - h))) / (2.0 * h);
      const double error = (central - derivative(path->evaluate(t))).norm();
      if (error > worst) {
        worst = error;
        worst_time = t;
      }
    }
    EXPECT_LE(worst, tolerance) << what << " of " << GetParam().label << " at t = " << worst_time;
  }
};

TEST_P(TrajectoryDerivatives, VelocityIsTheDerivativeOfPosition) {
  expect_derivative([](const PathSample& s) { return s.position; },
                    [](const PathSample& s) { return s.velocity; }, "velocity");
}

TEST_P(TrajectoryDerivatives, AccelerationIsTheDerivativeOfVelocity) {
  expect_derivative([](const PathSample& s) { return s.velocity; },
                    [](const PathSample& s) { return s.acceleration; }, "acceleration");
}

TEST_P(TrajectoryDerivatives, JerkIsTheDerivativeOfAcceleration) {
  expect_derivative([](const PathSample& s) { return s.acceleration; },
                    [](const PathSample& s) { return s.jerk; }, "jerk");
}

TEST_P(TrajectoryDerivatives, EvaluateClampsTimeToTheMotion) {
  const TrajectoryPtr path = GetParam().make();
  const PathSample start = path->evaluate(0.0);
  const PathSample before = path->evaluate(-1.0);
  const PathSample end = path->evaluate(path->duration());
  const PathSample after = path->evaluate(path->duration() + 1.0);
  EXPECT_EQ(before.position, start.position);
  EXPECT_EQ(before.velocity, start.velocity);
  EXPECT_EQ(before.acceleration, start.acceleration);
  EXPECT_EQ(before.jerk, start.jerk);
  EXPECT_EQ(after.position, end.position);
  EXPECT_EQ(after.velocity, end.velocity);
  EXPECT_EQ(after.acceleration, end.acceleration);
  EXPECT_EQ(after.jerk, end.jerk);
}

INSTANTIATE_TEST_SUITE_P(
    TrajectoryBuiltin, TrajectoryDerivatives,
    ::testing::Values(
        DerivativeCase{"butterfly", [] { return make_butterfly({}); }},
        DerivativeCase{"butterfly_4s_20mm",
                       [] { return make_butterfly({.period_s = 4.0, .amplitude_m = 0.02}); }},
        DerivativeCase{"circle", [] { return make_circle({}); }},
        DerivativeCase{
            "circle_with_ramp",
            [] {
              return make_circle(
                  {.radius_m = 0.03, .frequency_hz = 1.5, .duration_s = 2.0, .ramp_in_s = 0.3});
            },
            {0.3}},
        DerivativeCase{"heart", [] { return make_heart({}); }},
        DerivativeCase{
            "heart_half_size_two_turns",
            [] { return make_heart({.period_s = 2.0, .duration_s = 4.0, .scale = 0.5}); }},
        DerivativeCase{"cardioid", [] { return make_cardioid({}); }},
        DerivativeCase{
            "cardioid_20mm_two_and_a_half_turns",
            [] { return make_cardioid({.size_m = 0.02, .period_s = 2.0, .duration_s = 5.0}); }}),
    [](const ::testing::TestParamInfo<DerivativeCase>& case_info) {
      return case_info.param.label;
    });

// ---------------------------------------------------------------------------------------
// Butterfly

TEST(TrajectoryButterfly, StartsAndEndsAtRestAtTheOrigin) {
  const TrajectoryPtr path = make_butterfly({});
  EXPECT_EQ(path->name(), "butterfly");
  EXPECT_DOUBLE_EQ(path->duration(), 10.0);
  for (const double t : {0.0, path->duration()}) {
    const PathSample s = path->evaluate(t);
    // y(0) = A ((e - 2) - (e - 2)) rounds to a few ulps of A, x(T) = A sin(2 pi) r to a few
    // ulps of A too.
    EXPECT_NEAR(s.position.x(), 0.0, 8.0 * kEpsilon * 0.010) << "t = " << t;
    EXPECT_NEAR(s.position.y(), 0.0, 8.0 * kEpsilon * 0.010) << "t = " << t;
    // The quintic time law has S' = S'' = 0 at both ends, so speed and acceleration vanish
    // exactly; the jerk does not (S''' = 60), and it points along the curve's tangent +x.
    EXPECT_EQ(s.velocity.norm(), 0.0) << "t = " << t;
    EXPECT_EQ(s.acceleration.norm(), 0.0) << "t = " << t;
    EXPECT_GT(s.jerk.x(), 0.0) << "t = " << t;
    EXPECT_NEAR(s.jerk.y(), 0.0, 1e-12 * s.jerk.x()) << "t = " << t;
  }
}

TEST(TrajectoryButterfly, ExtentsAndPeaksMatchTheNotes) {
  const TrajectoryPtr path = make_butterfly({});
  constexpr int kSamples = 200000;  // 50 us apart: extents and peaks resolved to ~1e-6
  Vector2d low = Vector2d::Constant(1.0);
  Vector2d high = Vector2d::Constant(-1.0);
  double peak_speed = 0.0;
  double peak_axis_speed = 0.0;
  double peak_acceleration = 0.0;
  for (int i = 0; i <= kSamples; ++i) {
    const PathSample s = path->evaluate(path->duration() * static_cast<double>(i) / kSamples);
    low = low.cwiseMin(s.position);
    high = high.cwiseMax(s.position);
    peak_speed = std::max(peak_speed, s.velocity.norm());
    peak_axis_speed = std::max(peak_axis_speed, s.velocity.cwiseAbs().maxCoeff());
    peak_acceleration = std::max(peak_acceleration, s.acceleration.norm());
  }
  // Measured: x in [-29.063, 29.063] mm, y in [-25.260, 24.113] mm.
  constexpr double kExtentTolerance = 0.1e-3;  // [m] the values above, rounded
  EXPECT_NEAR(low.x(), -29.063e-3, kExtentTolerance);
  EXPECT_NEAR(high.x(), 29.063e-3, kExtentTolerance);
  EXPECT_NEAR(low.y(), -25.260e-3, kExtentTolerance);
  EXPECT_NEAR(high.y(), 24.113e-3, kExtentTolerance);
  // The notes' "88 mm/s" is the peak of one axis, |y'| = 87.90 mm/s; the path speed |v|
  // peaks higher, at 95.30 mm/s (t = 4.66 s). The 0.47 m/s^2 is |a| = |y''| at t = T/2.
  constexpr double kSpeedTolerance = 0.05e-3;        // [m/s]
  constexpr double kAccelerationTolerance = 0.5e-3;  // [m/s^2]
  EXPECT_NEAR(peak_axis_speed, 87.90e-3, kSpeedTolerance);
  EXPECT_NEAR(peak_speed, 95.30e-3, kSpeedTolerance);
  EXPECT_NEAR(peak_acceleration, 0.4719, kAccelerationTolerance);
}

// The butterfly's formula written out with direct sines and cosines of u and 4u (the path
// derives sin 4u and cos 4u by doubling): the same point to a few roundings of u times
// |dq/du| (about 0.1 m; measured at most 1.7e-16 m).
TEST(TrajectoryButterfly, IsTheFormulaWithDirectTrigonometry) {
  const TrajectoryPtr path = make_butterfly({});
  for (int i = 0; i <= 400; ++i) {
    const double t = 10.0 * static_cast<double>(i) / 400.0;
    const double tau = t / 10.0;
    const double u = 2.0 * std::numbers::pi * tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    const double r = std::exp(std::cos(u)) - 2.0 * std::cos(4.0 * u);
    const Vector2d expected(0.01 * std::sin(u) * r, 0.01 * (std::cos(u) * r - (std::numbers::e - 2.0)));
    EXPECT_LE((path->evaluate(t).position - expected).norm(), 64.0 * kEpsilon * 0.03) << "t = " << t;
  }
}

TEST(TrajectoryButterfly, ScalesWithAmplitudeAndPeriod) {
  const TrajectoryPtr reference = make_butterfly({});
  const TrajectoryPtr scaled = make_butterfly({.period_s = 5.0, .amplitude_m = 0.03});
  // r(t) = A q(u(t / T)): position scales with A, each time derivative by a further 1/T.
  constexpr double kRelative = 1e-13;  // a handful of roundings per term
  for (int i = 0; i <= 50; ++i) {
    const double tau = static_cast<double>(i) / 50.0;
    const PathSample a = reference->evaluate(10.0 * tau);
    const PathSample b = scaled->evaluate(5.0 * tau);
    EXPECT_LE((b.position - 3.0 * a.position).norm(), kRelative * 0.03);
    EXPECT_LE((b.velocity - 6.0 * a.velocity).norm(), kRelative * 0.6);
    EXPECT_LE((b.acceleration - 12.0 * a.acceleration).norm(), kRelative * 6.0);
    EXPECT_LE((b.jerk - 24.0 * a.jerk).norm(), kRelative * 60.0);
  }
}

TEST(TrajectoryButterfly, RejectsInvalidOptions) {
  EXPECT_THROW(make_butterfly({.period_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_butterfly({.period_s = -1.0}), std::invalid_argument);
  EXPECT_THROW(make_butterfly({.period_s = std::numeric_limits<double>::infinity()}),
               std::invalid_argument);
  EXPECT_THROW(make_butterfly({.amplitude_m = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_butterfly({.amplitude_m = std::numeric_limits<double>::quiet_NaN()}),
               std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Circle

TEST(TrajectoryCircle, WithoutRampStartsWithAVelocityStep) {
  const TrajectoryPtr path = make_circle({});
  EXPECT_EQ(path->name(), "circle");
  const PathSample start = path->evaluate(0.0);
  EXPECT_EQ(start.position, Vector2d::Zero());
  // 2 pi f R = 0.1257 m/s along +x from the first instant (the circle runs clockwise).
  EXPECT_DOUBLE_EQ(start.velocity.x(), 2.0 * std::numbers::pi * 0.02);
  EXPECT_EQ(start.velocity.y(), 0.0);
  // Centripetal acceleration (2 pi f)^2 R towards the centre (0, -R).
  EXPECT_DOUBLE_EQ(start.acceleration.y(), -std::pow(2.0 * std::numbers::pi, 2) * 0.02);
}

TEST(TrajectoryCircle, IsTheCircleOfPaper001) {
  const TrajectoryPtr path = make_circle({});
  for (int i = 0; i <= 40; ++i) {
    const double t = static_cast<double>(i) / 40.0;
    const Vector2d expected(0.02 * std::sin(2.0 * std::numbers::pi * t),
                            0.02 * std::cos(2.0 * std::numbers::pi * t) - 0.02);
    EXPECT_LE((path->evaluate(t).position - expected).norm(), 4.0 * kEpsilon * 0.02);
  }
}

TEST(TrajectoryCircle, RampStartsAtRestAndJoinsContinuously) {
  constexpr double kRamp = 0.25;
  const CircleOptions options{
      .radius_m = 0.02, .frequency_hz = 1.0, .duration_s = 2.0, .ramp_in_s = kRamp};
  const TrajectoryPtr ramped = make_circle(options);
  const PathSample start = ramped->evaluate(0.0);
  EXPECT_EQ(start.position, Vector2d::Zero());
  EXPECT_EQ(start.velocity.norm(), 0.0);
  EXPECT_EQ(start.acceleration.norm(), 0.0);
  EXPECT_EQ(start.jerk.norm(), 0.0);

  // Across the end of the ramp the time law is C2 (in fact C3: phi''' = S''(1) / Tr^2 = 0 too).
  // A level that is continuous at Tr changes across [Tr - gap, Tr + gap] in proportion to the
  // gap; one with a jump changes by the jump whatever the gap. Shrinking the gap tenfold must
  // therefore shrink every change about tenfold (0.15 leaves room for the curvature of each
  // level over the gap).
  constexpr double kWideGap = 1e-4;    // [s]
  constexpr double kNarrowGap = 1e-5;  // [s]
  constexpr double kShrinkRatio = 0.15;
  const auto change = [&](double gap, auto level) {
    return (level(ramped->evaluate(kRamp + gap)) - level(ramped->evaluate(kRamp - gap))).norm();
  };
  const auto position = [](const PathSample& s) { return s.position; };
  const auto velocity = [](const PathSample& s) { return s.velocity; };
  const auto acceleration = [](const PathSample& s) { return s.acceleration; };
  const auto jerk = [](const PathSample& s) { return s.jerk; };
  EXPECT_LT(change(kNarrowGap, position), kShrinkRatio * change(kWideGap, position));
  EXPECT_LT(change(kNarrowGap, velocity), kShrinkRatio * change(kWideGap, velocity));
  EXPECT_LT(change(kNarrowGap, acceleration), kShrinkRatio * change(kWideGap, acceleration));
  EXPECT_LT(change(kNarrowGap, jerk), kShrinkRatio * change(kWideGap, jerk));

  // After the ramp the motion is the unramped circle delayed by Tr/2.
  const double omega = 2.0 * std::numbers::pi;
  const TrajectoryPtr plain = make_circle({.duration_s = 2.0});
  constexpr double kDelayTolerance = 1e-15;  // [m] a few roundings of 0.02 m
  for (const double t : {kRamp, 0.5, 1.0, 1.9}) {
    const PathSample a = ramped->evaluate(t);
    const PathSample b = plain->evaluate(t - 0.5 * kRamp);
    EXPECT_NEAR((a.position - b.position).norm(), 0.0, kDelayTolerance) << "t = " << t;
    EXPECT_NEAR((a.velocity - b.velocity).norm(), 0.0, kDelayTolerance * omega) << "t = " << t;
  }

  // Speed rises monotonically during the ramp (phi' = S(t/Tr) is increasing).
  double previous_speed = 0.0;
  for (int i = 1; i <= 100; ++i) {
    const double speed = ramped->evaluate(kRamp * static_cast<double>(i) / 100.0).velocity.norm();
    EXPECT_GT(speed, previous_speed);
    previous_speed = speed;
  }
  EXPECT_DOUBLE_EQ(previous_speed, omega * 0.02);
}

TEST(TrajectoryCircle, RejectsInvalidOptions) {
  EXPECT_THROW(make_circle({.radius_m = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_circle({.frequency_hz = -1.0}), std::invalid_argument);
  EXPECT_THROW(make_circle({.duration_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_circle({.ramp_in_s = -0.1}), std::invalid_argument);
  EXPECT_THROW(make_circle({.duration_s = 1.0, .ramp_in_s = 1.5}), std::invalid_argument);
  EXPECT_THROW(make_circle({.ramp_in_s = std::numeric_limits<double>::quiet_NaN()}),
               std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Heart

TEST(TrajectoryHeart, ImplicitFunctionVanishesOnTheCurve) {
  const TrajectoryPtr path = make_heart({});
  EXPECT_EQ(path->name(), "heart");
  // f = Om^2 - Xi^2 (1 - nu) is a difference of terms up to (a + 3c)^2 ~ 9e-3 m^2; on the
  // curve it is zero up to a few roundings of that size.
  constexpr double kTermScale = (0.065 + 0.03) * (0.065 + 0.03);
  constexpr double kRoundOff = 32.0 * kEpsilon * kTermScale;
  for (int i = 0; i <= 4001; ++i) {
    const Vector2d q = path->evaluate(path->duration() * static_cast<double>(i) / 4001.0).position;
    EXPECT_LE(std::abs(heart_implicit_function(q.x(), q.y())), kRoundOff) << "at " << q.transpose();
  }
  // ...and it is not zero everywhere: 1 mm off the curve it is many orders above round-off.
  const Vector2d q = path->evaluate(1.0).position;
  EXPECT_GT(std::abs(heart_implicit_function(q.x(), q.y() + 1e-3)), 1e6 * kRoundOff);
}

TEST(TrajectoryHeart, IsTheHeartCurveOfPaper001) {
  const TrajectoryPtr path = make_heart({});
  for (int i = 0; i <= 40; ++i) {
    const double t = 4.0 * static_cast<double>(i) / 40.0;
    const double th = 0.5 * std::numbers::pi * t;
    const Vector2d expected(0.06 * std::pow(std::sin(th), 3),
                            0.065 * std::cos(th) - 0.025 * std::cos(2.0 * th) -
                                0.01 * std::cos(3.0 * th) - 0.005 * std::cos(4.0 * th) - 0.025);
    EXPECT_LE((path->evaluate(t).position - expected).norm(), 8.0 * kEpsilon * 0.065);
  }
  // It starts at the origin, its cusp, at rest.
  EXPECT_LE(path->evaluate(0.0).position.norm(), 8.0 * kEpsilon * 0.065);
  EXPECT_EQ(path->evaluate(0.0).velocity.norm(), 0.0);
}

TEST(TrajectoryHeart, RejectsInvalidOptions) {
  EXPECT_THROW(make_heart({.period_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_heart({.duration_s = -4.0}), std::invalid_argument);
  EXPECT_THROW(make_heart({.scale = 0.0}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// Cardioid (the true one, r = a (1 - cos th); paper 001's "cardioid" is the heart above)

/// The septic smoothstep written out in monomials, independently of the trajectory's
/// factored form.
double septic(double s) {
  return 35.0 * std::pow(s, 4) - 84.0 * std::pow(s, 5) + 70.0 * std::pow(s, 6) -
         20.0 * std::pow(s, 7);
}

/// The cardioid options these tests run over: the defaults (one traversal), two traversals
/// (a cusp pass in the middle) and two and a half (ending opposite the cusp, at (-2a, 0)).
std::vector<CardioidOptions> cardioid_cases() {
  return {CardioidOptions{}, CardioidOptions{.size_m = 0.02, .period_s = 2.0, .duration_s = 4.0},
          CardioidOptions{.size_m = 0.005, .period_s = 2.0, .duration_s = 5.0}};
}

TEST(TrajectoryCardioid, StartsAndEndsAtRest) {
  for (const CardioidOptions& options : cardioid_cases()) {
    const TrajectoryPtr path = make_cardioid(options);
    EXPECT_EQ(path->name(), "cardioid");
    const double duration = options.duration_s.value_or(options.period_s);
    EXPECT_EQ(path->duration(), duration);
    for (const double t : {0.0, duration}) {
      // S', S'' and S''' of the septic time law are exactly zero at both ends, and every term
      // of v, a, j carries one of them.
      const PathSample s = path->evaluate(t);
      EXPECT_EQ(s.velocity.norm(), 0.0) << "D = " << duration << ", t = " << t;
      EXPECT_EQ(s.acceleration.norm(), 0.0) << "D = " << duration << ", t = " << t;
      EXPECT_EQ(s.jerk.norm(), 0.0) << "D = " << duration << ", t = " << t;
    }
    // It starts at the cusp, the origin, exactly, and ends there after whole traversals or at
    // th = 5 pi, (-2a, 0), after two and a half (a few ulps of th = 4 pi or 5 pi move it by
    // that much times a).
    EXPECT_EQ(path->evaluate(0.0).position, Vector2d::Zero());
    const double turns = duration / options.period_s;
    const Vector2d end =
        turns == std::floor(turns) ? Vector2d::Zero() : Vector2d(-2.0 * options.size_m, 0.0);
    EXPECT_LE((path->evaluate(duration).position - end).norm(), 16.0 * kEpsilon * options.size_m)
        << "D = " << duration;
    // ...and moves in between: th' = (2 pi / T) S'(t / D) > 0 inside.
    EXPECT_GT(path->evaluate(1e-3 * duration).velocity.norm(), 0.0);
    EXPECT_GT(path->evaluate((1.0 - 1e-3) * duration).velocity.norm(), 0.0);
  }
}

TEST(TrajectoryCardioid, PointsHaveRadiusAOneMinusCosThAtTheTimeLawsAngle) {
  // r = |q| and the polar angle phi = atan2(y, x) of each point satisfy r = a (1 - cos phi),
  // and phi, unwrapped, is th(t) = 2 pi (D / T) S(t / D). The radii are a few roundings of
  // numbers up to 2a. The test's monomial S sums terms up to 84 to a value up to 1, so it
  // rounds to ~1e-13, times th up to 5 pi: 1e-11 rad, orders below any error of the time law.
  for (const CardioidOptions& options : cardioid_cases()) {
    const TrajectoryPtr path = make_cardioid(options);
    const double a = options.size_m;
    const double duration = path->duration();
    const double radius_tolerance = 16.0 * kEpsilon * a;
    constexpr double kAngleTolerance = 1e-11;  // [rad]
    double previous_angle = 0.0;
    double unwrapped = 0.0;
    for (int i = 1; i <= 4001; ++i) {
      const double t = duration * static_cast<double>(i) / 4001.0;
      const Vector2d q = path->evaluate(t).position;
      const double angle = std::atan2(q.y(), q.x());
      if (q.norm() > 0.0) {
        EXPECT_NEAR(q.norm(), a * (1.0 - std::cos(angle)), radius_tolerance) << "t = " << t;
        // Samples are far less than pi of th apart; a jump of ~2 pi is the wrap of atan2.
        double step = angle - previous_angle;
        if (step < -std::numbers::pi) step += 2.0 * std::numbers::pi;
        if (step > std::numbers::pi) step -= 2.0 * std::numbers::pi;
        unwrapped += step;
        previous_angle = angle;
        // At the end of whole traversals q is ~1e-34 m, and its angle is that of rounding.
        if (i < 4001) {
          const double th =
              2.0 * std::numbers::pi * duration / options.period_s * septic(t / duration);
          EXPECT_NEAR(unwrapped, th, kAngleTolerance) << "t = " << t;
        }
      }
    }
  }
}

TEST(TrajectoryCardioid, ExtentsLengthAndPeakSpeedAreTheCardioids) {
  const CardioidOptions options;
  const TrajectoryPtr path = make_cardioid(options);
  const double a = options.size_m;
  constexpr int kSamples = 200000;  // 20 us apart, < 1.4 um of path
  Vector2d low = Vector2d::Constant(1.0);
  Vector2d high = Vector2d::Constant(-1.0);
  double length = 0.0;
  double peak_speed = 0.0;
  Vector2d previous = path->evaluate(0.0).position;
  for (int i = 0; i <= kSamples; ++i) {
    const PathSample s = path->evaluate(path->duration() * static_cast<double>(i) / kSamples);
    low = low.cwiseMin(s.position);
    high = high.cwiseMax(s.position);
    length += (s.position - previous).norm();
    previous = s.position;
    peak_speed = std::max(peak_speed, s.velocity.norm());
  }
  // A sampled extremum misses the true one by ~|r''| dt^2 / 8 < 1e-10 m; chords fall short
  // of the arc by ~kappa^2 h^2 / 24 of it, below 1e-9 even where the curve is tightest.
  constexpr double kExtentTolerance = 1e-9;  // [m]
  constexpr double kLengthRelativeTolerance = 1e-8;
  const double y_extent = 0.75 * std::sqrt(3.0) * a;
  EXPECT_NEAR(low.x(), -2.0 * a, kExtentTolerance);
  EXPECT_NEAR(high.x(), 0.25 * a, kExtentTolerance);
  EXPECT_NEAR(low.y(), -y_extent, kExtentTolerance);
  EXPECT_NEAR(high.y(), y_extent, kExtentTolerance);
  EXPECT_NEAR(length, 8.0 * a, kLengthRelativeTolerance * 8.0 * a);
  // |q'(th)| = 2a |sin(th / 2)| and th' = (2 pi / T) S'(t / D) both peak at t = D / 2, th = pi:
  // 2a (2 pi / T) 35/16 = 68.72 mm/s, which the sampling hits exactly (i = kSamples / 2).
  const double expected_peak = 2.0 * a * (2.0 * std::numbers::pi / options.period_s) * 35.0 / 16.0;
  EXPECT_NEAR(peak_speed, expected_peak, 1e-14);
  EXPECT_NEAR(expected_peak, 68.72e-3, 0.01e-3);  // the value builtin.h states
  // It lingers at the cusp (th ~ 70 pi (t / D)^4): 7.68 um from it after 0.5 s of 4.
  EXPECT_NEAR(path->evaluate(0.5).position.norm(), 7.68e-6, 0.01e-6);
  EXPECT_NEAR(path->evaluate(0.5 * path->duration()).position.x(), -2.0 * a, 4.0 * kEpsilon * a);
}

TEST(TrajectoryCardioid, ScalesWithSizeAndPeriod) {
  const TrajectoryPtr reference = make_cardioid({});
  const TrajectoryPtr scaled = make_cardioid({.size_m = 0.03, .period_s = 2.0});
  // r(t) = a q(th(t / T)) for D = T: position scales with a, each time derivative by a
  // further 1/T (here x3, then x2 per derivative).
  constexpr double kRelative = 1e-13;  // a handful of roundings per term
  const double peaks[4] = {peak(*scaled, [](const PathSample& s) { return s.position; }),
                           peak(*scaled, [](const PathSample& s) { return s.velocity; }),
                           peak(*scaled, [](const PathSample& s) { return s.acceleration; }),
                           peak(*scaled, [](const PathSample& s) { return s.jerk; })};
  for (int i = 0; i <= 50; ++i) {
    const double tau = static_cast<double>(i) / 50.0;
    const PathSample a = reference->evaluate(4.0 * tau);
    const PathSample b = scaled->evaluate(2.0 * tau);
    EXPECT_LE((b.position - 3.0 * a.position).norm(), kRelative * peaks[0]) << "tau = " << tau;
    EXPECT_LE((b.velocity - 6.0 * a.velocity).norm(), kRelative * peaks[1]) << "tau = " << tau;
    EXPECT_LE((b.acceleration - 12.0 * a.acceleration).norm(), kRelative * peaks[2])
        << "tau = " << tau;
    EXPECT_LE((b.jerk - 24.0 * a.jerk).norm(), kRelative * peaks[3]) << "tau = " << tau;
  }
}

TEST(TrajectoryCardioid, PassesTheCuspBetweenTraversalsAtZeroVelocity) {
  // Two traversals: at t = D / 2, th = 2 pi with th' = (2 pi / T) 35/16 and th'' = 0
  // (S''(1/2) = 0), so v = q'(2 pi) th' = 0 and a = q''(2 pi) th'^2 = (a th'^2, 0): the path
  // stops for an instant at the cusp and leaves it along +x, as it left at t = 0.
  const CardioidOptions options{.size_m = 0.01, .period_s = 2.0, .duration_s = 4.0};
  const TrajectoryPtr path = make_cardioid(options);
  const double rate = 2.0 * std::numbers::pi / options.period_s * 35.0 / 16.0;
  const PathSample s = path->evaluate(2.0);
  // th = 2 pi is represented to an ulp (9e-16 rad): q, q' are that times a or less.
  const double rounding = 4.0 * kEpsilon * 2.0 * std::numbers::pi;
  EXPECT_LE(s.position.norm(), rounding * options.size_m);
  EXPECT_LE(s.velocity.norm(), rounding * options.size_m * rate);
  EXPECT_NEAR(s.acceleration.x(), options.size_m * rate * rate, 1e-14);
  EXPECT_NEAR(s.acceleration.y(), 0.0, 1e-14);
}

TEST(TrajectoryCardioid, RejectsInvalidOptions) {
  EXPECT_THROW(make_cardioid({.size_m = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_cardioid({.size_m = -0.01}), std::invalid_argument);
  EXPECT_THROW(make_cardioid({.period_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_cardioid({.period_s = std::numeric_limits<double>::infinity()}),
               std::invalid_argument);
  EXPECT_THROW(make_cardioid({.duration_s = 0.0}), std::invalid_argument);
  EXPECT_THROW(make_cardioid({.duration_s = std::numeric_limits<double>::quiet_NaN()}),
               std::invalid_argument);
}

TEST(TrajectoryCardioid, IsReadFromAScenarioWithDurationDefaultingToOnePeriod) {
  const auto read = [](const std::string& text) {
    return read_trajectory(JsonReader(nlohmann::json::parse(text), "/trajectory", "s.json"), ".");
  };
  const TrajectoryPtr plain = read(R"({"kind": "cardioid"})");
  EXPECT_EQ(plain->name(), "cardioid");
  EXPECT_EQ(plain->duration(), 4.0);
  const TrajectoryPtr reference = make_cardioid({});
  for (const double t : {0.3, 1.7, 2.0, 3.9}) {
    EXPECT_EQ(plain->evaluate(t).position, reference->evaluate(t).position) << "t = " << t;
  }
  EXPECT_EQ(read(R"({"kind": "cardioid", "period_s": 2.5})")->duration(), 2.5);
  const TrajectoryPtr set =
      read(R"({"kind": "cardioid", "size_m": 0.02, "period_s": 2.0, "duration_s": 5.0})");
  EXPECT_EQ(set->duration(), 5.0);
  EXPECT_EQ(
      set->evaluate(1.3).position,
      make_cardioid({.size_m = 0.02, .period_s = 2.0, .duration_s = 5.0})->evaluate(1.3).position);
  // Bad values and unknown keys are input errors naming the file and the pointer.
  for (const auto& [text, field] :
       {std::pair{R"({"kind": "cardioid", "size_m": 0})", "/trajectory/size_m"},
        {R"({"kind": "cardioid", "period_s": -1})", "/trajectory/period_s"},
        {R"({"kind": "cardioid", "duration_s": 0})", "/trajectory/duration_s"},
        {R"({"kind": "cardioid", "radius_m": 0.01})", "/trajectory/radius_m"}}) {
    try {
      read(text);
      ADD_FAILURE() << "no InputError for " << text;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "s.json") << text;
      EXPECT_EQ(e.field(), field) << text;
    }
  }
}

// ---------------------------------------------------------------------------------------
// User paths: spline

/// A cubic polynomial per axis, which the not-a-knot spline must reproduce exactly.
struct CubicAxes {
  PathSample at(double t) const {
    PathSample s;
    s.position = Vector2d(0.01 + t * (0.02 + t * (-0.03 + t * 0.004)),
                          -0.02 + t * (0.005 + t * (0.01 + t * -0.002)));
    s.velocity = Vector2d(0.02 + t * (-0.06 + t * 0.012), 0.005 + t * (0.02 + t * -0.006));
    s.acceleration = Vector2d(-0.06 + t * 0.024, 0.02 - t * 0.012);
    s.jerk = Vector2d(0.024, -0.012);
    return s;
  }
  std::vector<Vector2d> positions(const std::vector<double>& times) const {
    std::vector<Vector2d> points;
    points.reserve(times.size());
    for (const double t : times) points.push_back(at(t).position);
    return points;
  }
};

TEST(UserPathSpline, ReproducesACubicExactlyOnUnevenKnots) {
  const CubicAxes cubic;
  const std::vector<double> times = {0.0, 0.3, 0.35, 1.1, 1.6, 2.9, 3.0};
  const std::vector<Vector2d> points = cubic.positions(times);
  const TrajectoryPtr path = make_user_path(times, points, "cubic");
  EXPECT_EQ(path->name(), "user_path");
  EXPECT_DOUBLE_EQ(path->duration(), 3.0);
  // Solving the slope system rounds; the knot spacing ratio (15:1) amplifies that a little.
  constexpr double kTolerance = 1e-14;
  for (int i = 0; i <= 300; ++i) {
    const double t = 3.0 * static_cast<double>(i) / 300.0;
    const PathSample got = path->evaluate(t);
    const PathSample want = cubic.at(t);
    EXPECT_LE((got.position - want.position).norm(), kTolerance) << "t = " << t;
    EXPECT_LE((got.velocity - want.velocity).norm(), kTolerance) << "t = " << t;
    EXPECT_LE((got.acceleration - want.acceleration).norm(), kTolerance) << "t = " << t;
    EXPECT_LE((got.jerk - want.jerk).norm(), 10.0 * kTolerance) << "t = " << t;
  }
}

TEST(UserPathSpline, FourPointsGiveTheInterpolatingCubic) {
  const CubicAxes cubic;
  const std::vector<double> times = {0.0, 0.5, 1.7, 2.0};
  const std::vector<Vector2d> points = cubic.positions(times);
  const TrajectoryPtr path = make_user_path(times, points, "four points");
  for (const double t : {0.1, 0.9, 1.95}) {
    EXPECT_LE((path->evaluate(t).position - cubic.at(t).position).norm(), 1e-15);
    EXPECT_LE((path->evaluate(t).jerk - cubic.at(t).jerk).norm(), 1e-13);
  }
}

/// Samples of a smooth, non-polynomial path at uneven times.
void wavy_samples(std::vector<double>& times, std::vector<Vector2d>& points) {
  times.clear();
  points.clear();
  for (int k = 0; k <= 40; ++k) {
    const double t = 2.0 + 0.05 * k + 0.01 * std::sin(1.3 * k);  // starts at 2 s on purpose
    times.push_back(t);
    points.emplace_back(0.01 * std::sin(3.0 * t), 0.02 * std::cos(2.0 * t) + 0.001 * t);
  }
}

TEST(UserPathSpline, PassesThroughThePointsWithTimeShiftedToZero) {
  std::vector<double> times;
  std::vector<Vector2d> points;
  wavy_samples(times, points);
  const TrajectoryPtr path = make_user_path(times, points, "wavy");
  EXPECT_DOUBLE_EQ(path->duration(), times.back() - times.front());
  constexpr double kTolerance = 4.0 * kEpsilon * 0.03;  // a few roundings of the coordinates
  for (std::size_t k = 0; k < times.size(); ++k) {
    EXPECT_LE((path->evaluate(times[k] - times.front()).position - points[k]).norm(), kTolerance)
        << "point " << k;
  }
  EXPECT_EQ(path->evaluate(-1.0).position, path->evaluate(0.0).position);
  EXPECT_EQ(path->evaluate(1e3).position, path->evaluate(path->duration()).position);
}

TEST(UserPathSpline, IsTwiceContinuouslyDifferentiableAtTheKnots) {
  std::vector<double> times;
  std::vector<Vector2d> points;
  wavy_samples(times, points);
  const TrajectoryPtr path = make_user_path(times, points, "wavy");
  const double jerk_bound = peak(*path, [](const PathSample& s) { return s.jerk; });
  const double acceleration_bound = peak(*path, [](const PathSample& s) { return s.acceleration; });
  constexpr double kGap = 1e-9;  // [s] each side of the knot
  for (std::size_t k = 1; k + 1 < times.size(); ++k) {
    const double knot = times[k] - times.front();
    const PathSample left = path->evaluate(knot - kGap);
    const PathSample right = path->evaluate(knot + kGap);
    // Each level moves by at most (bound of its derivative) * 2 gap, plus rounding.
    EXPECT_LE((right.velocity - left.velocity).norm(),
              2.0 * kGap * acceleration_bound * 1.01 + 1e-15);
    EXPECT_LE((right.acceleration - left.acceleration).norm(),
              2.0 * kGap * jerk_bound * 1.01 + 1e-13);
  }
}

TEST(UserPathSpline, DerivativesMatchFiniteDifferencesInsideEachPiece) {
  std::vector<double> times;
  std::vector<Vector2d> points;
  wavy_samples(times, points);
  const TrajectoryPtr path = make_user_path(times, points, "wavy");
  // Inside a piece the spline is a cubic, for which the central difference is known exactly:
  // (f(t+h) - f(t-h)) / 2h = f' + h^2 f''' / 6, with f''' = 0 for the velocity and the
  // acceleration (quadratic and linear). What remains is rounding, eps |f| / h with h = 1e-4 s
  // and |f| below 0.05 (m, m/s or m/s^2 here): ~1e-13.
  constexpr double kStep = 1e-4;
  constexpr double kTolerance = 1e-11;
  for (std::size_t k = 0; k + 1 < times.size(); ++k) {
    const double begin = times[k] - times.front();
    const double end = times[k + 1] - times.front();
    for (int j = 0; j <= 4; ++j) {
      const double t = begin + 2.0 * kStep + (end - begin - 4.0 * kStep) * j / 4.0;
      const PathSample plus = path->evaluate(t + kStep);
      const PathSample minus = path->evaluate(t - kStep);
      const PathSample here = path->evaluate(t);
      const Vector2d cubic_term = here.jerk * (kStep * kStep / 6.0);
      EXPECT_LE(
          ((plus.position - minus.position) / (2 * kStep) - here.velocity - cubic_term).norm(),
          kTolerance);
      EXPECT_LE(((plus.velocity - minus.velocity) / (2 * kStep) - here.acceleration).norm(),
                kTolerance);
      EXPECT_LE(((plus.acceleration - minus.acceleration) / (2 * kStep) - here.jerk).norm(),
                kTolerance);
    }
  }
}

TEST(UserPathSpline, PositionErrorFallsWithTheFourthPowerOfTheSpacing) {
  const TrajectoryPtr circle = make_circle({});
  const auto worst_error = [&](int intervals) {
    std::vector<double> times;
    std::vector<Vector2d> points;
    for (int k = 0; k <= intervals; ++k) {
      times.push_back(static_cast<double>(k) / intervals);
      points.push_back(circle->evaluate(times.back()).position);
    }
    const TrajectoryPtr path = make_user_path(times, points, "sampled circle");
    double worst = 0.0;
    for (int i = 0; i <= 20000; ++i) {
      const double t = static_cast<double>(i) / 20000.0;
      worst = std::max(worst, (path->evaluate(t).position - circle->evaluate(t).position).norm());
    }
    return worst;
  };
  // Halving h divides an O(h^4) error by 16 (measured 16.0); an O(h^2) end effect, such as a
  // natural spline's, would only divide it by 4.
  const double ratio = worst_error(100) / worst_error(200);
  EXPECT_GT(ratio, 12.0);
  EXPECT_LT(ratio, 20.0);
}

TEST(UserPathSpline, RejectsBadPoints) {
  const std::vector<Vector2d> four(4, Vector2d(0.0, 0.0));
  EXPECT_THROW(make_user_path({0.0, 1.0, 2.0}, {four.begin(), four.end() - 1}, "three"),
               InputError);
  EXPECT_THROW(make_user_path({0.0, 1.0, 1.0, 2.0}, four, "repeated time"), InputError);
  EXPECT_THROW(make_user_path({0.0, 1.0, 0.5, 2.0}, four, "decreasing time"), InputError);
  EXPECT_THROW(make_user_path({0.0, 1.0, std::nan(""), 2.0}, four, "nan time"), InputError);
  std::vector<Vector2d> bad = four;
  bad[2].y() = std::numeric_limits<double>::infinity();
  try {
    make_user_path({0.0, 1.0, 2.0, 3.0}, bad, "source.csv");
    ADD_FAILURE() << "no InputError for an infinite y";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "source.csv");
    EXPECT_EQ(e.field(), "point 3, y");
  }
  EXPECT_THROW(make_user_path({0.0, 1.0, 2.0, 3.0}, {four.begin(), four.end() - 1}, "sizes"),
               std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// User paths: CSV loader

class UserPathLoader : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    directory_ = std::filesystem::temp_directory_path() /
                 ("feedtune_" + std::string(info->name()) + "_" + std::to_string(stamp));
    std::filesystem::create_directories(directory_);
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(directory_, ignored);
  }

  std::string write(const std::string& name, const std::string& contents) const {
    const std::filesystem::path file = directory_ / name;
    std::ofstream(file, std::ios::binary) << contents;
    return file.string();
  }

  /// Loads `contents` and expects an InputError whose field is `field`.
  void expect_error(const std::string& contents, const std::string& field,
                    const std::string& rule_fragment) const {
    const std::string file = write("bad.csv", contents);
    try {
      load_user_path(file);
      ADD_FAILURE() << "no InputError for:\n" << contents;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), file);
      EXPECT_EQ(e.field(), field) << e.what();
      EXPECT_NE(e.rule().find(rule_fragment), std::string::npos) << e.what();
    }
  }

  std::filesystem::path directory_;
};

constexpr const char* kFourRows = "0,0,0\n0.1,0.001,0\n0.2,0.002,0.001\n0.3,0.003,0.002\n";

TEST_F(UserPathLoader, ReadsColumnsInAnyOrderWithCommentsAndExtraColumns) {
  const std::string file = write("ok.csv",
                                 "# exported by a test\r\n"
                                 "\r\n"
                                 " y , note, T ,x\r\n"
                                 "0.5, a, 1.0, +0.25\r\n"
                                 "# a comment between rows\r\n"
                                 "0.6, b, 1.5, 0.3\r\n"
                                 "0.7, c, 2.0, 3.5e-1\r\n"
                                 "   \r\n"
                                 "0.8, d, 2.5, 0.4\r\n");
  const TrajectoryPtr path = load_user_path(file);
  EXPECT_DOUBLE_EQ(path->duration(), 1.5);
  EXPECT_LE((path->evaluate(0.0).position - Vector2d(0.25, 0.5)).norm(), 1e-15);
  EXPECT_LE((path->evaluate(1.0).position - Vector2d(0.35, 0.7)).norm(), 1e-15);
}

TEST_F(UserPathLoader, ReportsAMissingFile) {
  const std::string file = (directory_ / "does_not_exist.csv").string();
  try {
    load_user_path(file);
    ADD_FAILURE() << "no InputError for a missing file";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), file);
    EXPECT_NE(e.rule().find("cannot open"), std::string::npos);
  }
}

TEST_F(UserPathLoader, ReportsEachBadCaseWithLineAndColumn) {
  expect_error("", "", "no header");
  expect_error("# only a comment\n\n", "", "no header");
  expect_error("# comment\nt,x,z\n0,0,0\n", "line 2", "column y is missing");
  expect_error("t,x,x,y\n", "line 1, column x", "column named twice");
  expect_error("t,x,X,y\n", "line 1", "more than once");
  expect_error(std::string("t,x,y\n") + kFourRows + "0.4,abc,0\n", "line 6, column x",
               "not a number");
  expect_error("t,x,y\n0,0,\n", "line 2, column y", "missing value");
  expect_error("t,x,y\n0,0,0\n0.1,1e999,0\n", "line 3, column x", "out of range");
  expect_error("t,x,y\n0,0,0\n0.1,0,nan\n", "line 3, column y", "finite");
  expect_error("t,x,y\n0,0,0\ninf,0,0\n", "line 3, column t", "finite");
  expect_error("t,x,y\n0,0,0\n0.1,0\n", "line 3", "as many fields as the header (3, line 1)");
  expect_error("x,y,t\n0,0,0\n0,0\n", "line 3", "as many fields as the header");
  expect_error("t,x,y\n", "line 1", "a header but no data rows");
  expect_error("t,x,y\n# c\n0,0,0\n0.1,0,0\n0.1,0,0\n", "line 5, column t", "increase strictly");
  expect_error("t,x,y\n0,0,0\n0.2,0,0\n0.1,0,0\n", "line 4, column t", "increase strictly");
  expect_error("t,x,y\n0,0,0\n0.1,0,0\n0.2,0,0\n", "", "at least 4");
  expect_error("t,x,y\n0 0,0,0\n", "line 2, column t", "not a number");
}

TEST_F(UserPathLoader, RoundTripsASampledCircle) {
  const TrajectoryPtr circle = make_circle({});
  constexpr int kIntervals = 200;  // h = 5 ms
  std::string csv = "t,x,y\n";
  char row[128];
  for (int k = 0; k <= kIntervals; ++k) {
    const double t = circle->duration() * k / kIntervals;
    const Vector2d p = circle->evaluate(t).position;
    std::snprintf(row, sizeof row, "%.17g,%.17g,%.17g\n", t, p.x(), p.y());
    csv += row;
  }
  const TrajectoryPtr path = load_user_path(write("circle.csv", csv));
  EXPECT_DOUBLE_EQ(path->duration(), circle->duration());
  // In the interior a cubic spline errs by about (5/384) h^4 max|r''''| in position, with
  // |r''''| = (2 pi f)^4 R = 31 m/s^4 and h = 5 ms: 2.5e-10 m (measured 6e-11). In the first
  // and last two intervals the not-a-knot conditions leave about ten times more (measured
  // 5.5e-10 m, 7e-7 m/s, 5.5e-4 m/s^2); the tolerances sit about twice above those.
  constexpr double kPositionTolerance = 1e-9;      // [m]
  constexpr double kVelocityTolerance = 2e-6;      // [m/s], of 0.126 m/s
  constexpr double kAccelerationTolerance = 1e-3;  // [m/s^2], of 0.79 m/s^2
  for (int i = 0; i <= 1999; ++i) {
    const double t = circle->duration() * i / 1999.0;
    const PathSample got = path->evaluate(t);
    const PathSample want = circle->evaluate(t);
    EXPECT_LE((got.position - want.position).norm(), kPositionTolerance) << "t = " << t;
    EXPECT_LE((got.velocity - want.velocity).norm(), kVelocityTolerance) << "t = " << t;
    EXPECT_LE((got.acceleration - want.acceleration).norm(), kAccelerationTolerance) << "t = " << t;
  }
}

}  // namespace
}  // namespace feedtune
