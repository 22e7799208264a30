#include "metrics/contour_error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>

namespace feedtune {

namespace {

using Eigen::Vector2d;

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();

/// Scan intervals per whole window (2 window_s wide) when Newton fails. 128 intervals of the
/// default 0.5 s window are 4 ms apart: 0.38 mm of the butterfly at its 95 mm/s peak speed,
/// about the radius of its tightest turns away from the ends (0.3 mm), so separate approaches
/// of the path to the point are seen as separate minima. The scan samples the path at the
/// multiples of that spacing inside the window (and at its ends), fixed path times that
/// consecutive scans share, so a ContourScanSamples cache answers most of them.
constexpr int kScanIntervals = 128;

/// Bound on the bracketed refinement after the scan. Bisection alone shrinks a 4 ms bracket
/// below 1e-12 s in 32 steps; the Newton steps it takes when they stay inside the bracket
/// only make it faster.
constexpr int kRefineIterations = 100;

double cross(const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

/// The squared distance phi(t) = |p - r(t)|^2 / 2 at one path time, with its derivatives
///   phi' = -(p - r) . r',   phi'' = |r'|^2 - (p - r) . r''.
struct DistanceProbe {
  double t = 0.0;
  double phi = 0.0;
  double dphi = 0.0;
  double d2phi = 0.0;
  /// |p| + |r(t)| [m]: the magnitude the rounding error of p - r is relative to.
  double scale = 0.0;
  /// |v|, |a|, |j| at t: bound how far the path point moves over a step.
  double speed = 0.0;
  double acceleration = 0.0;
  double jerk = 0.0;
};

DistanceProbe probe_of(const PathSample& sample, const Vector2d& p, double t) {
  const Vector2d offset = p - sample.position;
  DistanceProbe result;
  result.t = t;
  result.phi = 0.5 * offset.squaredNorm();
  result.dphi = -offset.dot(sample.velocity);
  result.d2phi = sample.velocity.squaredNorm() - offset.dot(sample.acceleration);
  result.scale = p.norm() + sample.position.norm();
  result.speed = sample.velocity.norm();
  result.acceleration = sample.acceleration.norm();
  result.jerk = sample.jerk.norm();
  return result;
}

DistanceProbe probe(const Trajectory& path, const Vector2d& p, double t) {
  return probe_of(path.evaluate(t), p, t);
}

/// The rounding noise of a computed path point. Evaluating r(t) takes a few dozen roundings
/// of terms about as large as the coordinates (|p| + |r| stands for them). Near the origin
/// the terms (A cos u r(u) and A (e - 2) for the butterfly) are far larger than r itself, so
/// the noise has an absolute floor too, kPositionResolution: 1e-15 m, a millionth of a
/// nanometre, about the rounding of coordinates of a few metres.
constexpr double kNoiseRoundings = 64.0;
constexpr double kPositionResolution = 1e-15;  // [m]
double position_noise(const DistanceProbe& at) {
  return kNoiseRoundings * kEpsilon * at.scale + kPositionResolution;
}

/// The rounding noise of a computed phi = |p - r|^2 / 2: |p - r| times the position noise.
/// phi is large compared with its changes near the optimum (they are second order in the
/// step), so comparing two values of phi is only meaningful above this.
double phi_noise(const DistanceProbe& at) {
  const double noise = position_noise(at);
  return noise * (std::sqrt(2.0 * at.phi) + noise);
}

/// Plain (undamped) Newton on phi from `best`, each iterate clamped to [lo, hi]. Returns true
/// on convergence at positive curvature (a local minimum, or a window end the minimum lies
/// beyond): the step is below the time tolerance, or it would move the path point by less
/// than the rounding noise of positions, so no later step can matter either. Returns false
/// when the curvature is not positive, a step raised phi by more than its noise (the
/// quadratic model overshot), or the iterations ran out; `best` is then the best iterate.
bool newton_search(const Trajectory& path, const Vector2d& p, double lo, double hi,
                   const ContourErrorOptions& options, DistanceProbe& best) {
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    if (!(best.d2phi > 0.0)) return false;
    const double next = std::clamp(best.t - best.dphi / best.d2phi, lo, hi);
    const double step = std::abs(next - best.t);
    // Taylor bound on |r(next) - r(t)|; the jerk term keeps it honest at standstills.
    const double path_move =
        step * (best.speed + step * (0.5 * best.acceleration + step * best.jerk / 6.0));
    if (step <= options.tolerance_s || path_move <= position_noise(best)) return true;
    const DistanceProbe trial = probe(path, p, next);
    if (!(trial.phi <= best.phi + phi_noise(best))) return false;
    best = trial;
  }
  return false;
}

/// A local minimum of phi inside a bracket where phi' changes sign from - to +: Newton steps
/// on phi' while they stay inside the bracket, bisection otherwise (rtsafe). The bracket keeps
/// phi'(left) < 0 < phi'(right), so the result is a minimum, never a maximum.
DistanceProbe refine_bracket(const Trajectory& path, const Vector2d& p, const DistanceProbe& a,
                             const DistanceProbe& b, double tolerance) {
  double left = a.t;
  double right = b.t;
  DistanceProbe current = a.phi <= b.phi ? a : b;
  DistanceProbe best = current;
  for (int iteration = 0; iteration < kRefineIterations; ++iteration) {
    double next = 0.5 * (left + right);
    if (current.d2phi > 0.0) {
      const double newton = current.t - current.dphi / current.d2phi;
      if (newton > left && newton < right) next = newton;
    }
    const double step = next - current.t;
    current = probe(path, p, next);
    if (current.phi < best.phi) best = current;
    if (current.dphi < 0.0) {
      left = next;
    } else if (current.dphi > 0.0) {
      right = next;
    } else {
      break;
    }
    if (std::abs(step) <= tolerance || right - left <= tolerance) break;
  }
  return best;
}

/// Coarse scan of [lo, hi] at lo, the multiples of `spacing` inside it and hi: every sample
/// is a candidate, and every interval where phi' turns from negative to positive is refined
/// to its minimum. Returns the nearest candidate (or `best` if nothing in the window beats
/// it). No allocation: candidates are kept one at a time. The samples at the multiples come
/// from `samples` when given (the same path values, kept between calls).
DistanceProbe scan_window(const Trajectory& path, const Vector2d& p, double lo, double hi,
                          double spacing, double tolerance, DistanceProbe best,
                          ContourScanSamples* samples) {
  DistanceProbe previous = probe(path, p, lo);
  if (previous.phi < best.phi) best = previous;
  const auto consider = [&](const DistanceProbe& current) {
    if (current.phi < best.phi) best = current;
    if (previous.dphi < 0.0 && current.dphi > 0.0) {
      const DistanceProbe refined = refine_bracket(path, p, previous, current, tolerance);
      if (refined.phi < best.phi) best = refined;
    }
    previous = current;
  };
  for (auto i = static_cast<std::int64_t>(std::floor(lo / spacing)) + 1;; ++i) {
    const double t = static_cast<double>(i) * spacing;
    if (t <= lo) continue;  // rounding of the floor
    if (t >= hi) break;
    consider(samples ? probe_of(samples->at(path, spacing, i), p, t) : probe(path, p, t));
  }
  consider(probe(path, p, hi));
  return best;
}

/// The direction of travel at path time t. Where the path stands still (v = 0, as the
/// butterfly does at both ends and the heart at its cusp), it is the limit of v(t + h) for
/// h -> 0 from the side the path is travelled on: v(t + h) ~ a h + j h^2 / 2 leaving t,
/// v(t - h) ~ -a h + j h^2 / 2 arriving at the end of the path.
Vector2d travel_direction(const PathSample& sample, bool arriving) {
  if (sample.velocity.squaredNorm() > 0.0) return sample.velocity;
  if (sample.acceleration.squaredNorm() > 0.0) {
    return arriving ? Vector2d(-sample.acceleration) : sample.acceleration;
  }
  return sample.jerk;
}

/// Where velocity, acceleration and jerk all vanish (the ramped circle at t = 0 starts with
/// a snap), the direction of the chord to a nearby path point, the shortest of
/// window * 1e-6, 1e-4, 1e-2, 1 that the rounding of the positions does not swallow.
/// Zero when the path does not move within the window.
Vector2d chord_direction(const Trajectory& path, double t, bool arriving, double window) {
  const Vector2d here = path.evaluate(t).position;
  for (const double fraction : {1e-6, 1e-4, 1e-2, 1.0}) {
    const double h = fraction * window;
    Vector2d chord = arriving ? Vector2d(here - path.evaluate(t - h).position)
                              : Vector2d(path.evaluate(t + h).position - here);
    if (chord.squaredNorm() > 0.0) return chord;
  }
  return Vector2d::Zero();
}

void validate(const ContourErrorOptions& options, double t_guess) {
  if (!(std::isfinite(options.window_s) && options.window_s > 0.0)) {
    throw std::invalid_argument("contour error window_s must be finite and positive, got " +
                                std::to_string(options.window_s));
  }
  if (options.max_iterations < 0) {
    throw std::invalid_argument("contour error max_iterations must be >= 0, got " +
                                std::to_string(options.max_iterations));
  }
  if (!(std::isfinite(options.tolerance_s) && options.tolerance_s > 0.0)) {
    throw std::invalid_argument("contour error tolerance_s must be finite and positive, got " +
                                std::to_string(options.tolerance_s));
  }
  if (!std::isfinite(t_guess)) {
    throw std::invalid_argument("contour error t_guess must be finite");
  }
}

}  // namespace

const PathSample& ContourScanSamples::at(const Trajectory& path, double spacing,
                                         std::int64_t index) {
  if (spacing != spacing_) {
    index_.fill(-1);
    spacing_ = spacing;
  }
  const auto slot = static_cast<std::size_t>(index & (kSlots - 1));
  if (index_[slot] != index) {
    samples_[slot] = path.evaluate(static_cast<double>(index) * spacing);
    index_[slot] = index;
  }
  return samples_[slot];
}

ContourPoint contour_error(const Trajectory& path, const Eigen::Vector2d& p, double t_guess,
                           const ContourErrorOptions& options) {
  return contour_error(path, p, t_guess, options, nullptr);
}

ContourPoint contour_error(const Trajectory& path, const Eigen::Vector2d& p, double t_guess,
                           const ContourErrorOptions& options, ContourScanSamples* samples) {
  validate(options, t_guess);
  const double duration = path.duration();
  const double start = std::clamp(t_guess, 0.0, duration);
  if (!p.allFinite()) {
    // A diverged simulation: report it as such rather than as a distance.
    return {std::numeric_limits<double>::quiet_NaN(), start};
  }
  const double lo = std::max(0.0, start - options.window_s);
  const double hi = std::min(duration, start + options.window_s);

  DistanceProbe nearest = probe(path, p, start);
  if (!newton_search(path, p, lo, hi, options, nearest)) {
    nearest = scan_window(path, p, lo, hi, 2.0 * options.window_s / kScanIntervals,
                          options.tolerance_s, nearest, samples);
  }

  const PathSample foot = path.evaluate(nearest.t);
  const Vector2d offset = p - foot.position;
  const bool arriving = nearest.t >= duration;
  Vector2d tangent = travel_direction(foot, arriving);
  if (!(tangent.squaredNorm() > 0.0)) {
    tangent = chord_direction(path, nearest.t, arriving, options.window_s);
  }
  return {std::copysign(offset.norm(), cross(tangent, offset)), nearest.t};
}

// ---------------------------------------------------------------------------------------
// ContourTracker

namespace {

/// The model error accepted for a tracked foot [m]: 1e-3 of the 1e-9 m agreement promised,
/// so the model, the rounding and the exact search's own tolerance fit inside it together.
constexpr double kModelTolerance = 1e-12;
/// Newton on the model stops when its step is below this [s]: |v| times it is < 1e-15 m at
/// the paths' speeds, and it is still above the rounding of t (~1e-16 s at t ~ 10 s).
constexpr double kModelStep = 1e-14;
constexpr int kModelIterations = 12;
/// Newton on the model trusts its quadratic convergence bound only once a step is this small
/// relative to the bound's scale (M / 2m) step <= kQuadraticStep, where the curvature and the
/// third derivative cannot have changed by more than the bound's factors of 2 allow.
constexpr double kQuadraticStep = 0.01;
/// A foot this far outside the verified interval [s] still counts as inside: even a kink of
/// the path there (a velocity jump of 1 m/s) moves it by at most 1e-12 m... that is the
/// model tolerance again.
constexpr double kSliver = 1e-12;
/// Strong convexity demanded at the foot: d2 >= kConvexity |v|^2, i.e. p at most half the
/// radius of curvature away, so that Newton from the reference time stays in its basin.
constexpr double kConvexity = 0.5;
/// Newton from the reference time, replayed on the models of the kept samples, must come
/// this close to the tracked foot [s] (where the foot's strong convexity takes over) for the
/// foot to count as its answer.
constexpr double kBranchMatch = 1e-9;
/// Model solves per tracked step: a bracket from the kept samples, then at most
/// kMaxEvaluations evaluations of the path, each followed by a solve.
constexpr int kMaxRounds = 2 + ContourTracker::kMaxEvaluations + 1;
/// A sample evaluated ahead of a leading point lies this many sample intervals beyond
/// twice its lead: later calls reuse it while their feet stay below it.
constexpr double kAheadIntervals = 8.0;

/// A known sample of the path (its jet) at path time t.
struct Jet {
  double t = 0.0;
  const PathSample* sample = nullptr;
};

/// The cubic Taylor model of the path about a jet, at offset s = t - jet.t.
struct ModelPoint {
  Vector2d position;
  Vector2d velocity;
  Vector2d acceleration;
};

ModelPoint model_at(const PathSample& j, double s) {
  return {j.position + s * (j.velocity + s * (0.5 * j.acceleration + s * (j.jerk / 6.0))),
          j.velocity + s * (j.acceleration + s * (0.5 * j.jerk)), j.acceleration + s * j.jerk};
}

enum class ModelOutcome { kAccepted, kElsewhere, kDoubt };

struct ModelFoot {
  ModelOutcome outcome = ModelOutcome::kDoubt;
  ContourFallback doubt = ContourFallback::kNone;
  double t = 0.0;                       ///< the model's foot [s]
  Vector2d offset = Vector2d::Zero();   ///< p - T(t)
  ModelPoint model;                     ///< T, T' (the tangent), T'' at t
};

/// Newton on |p - T(t)|^2 / 2 for the model T about `a`, from t_start, confined to [lo, hi].
/// Accepted when its foot lies in the interval between a and b (to kSliver) and T matches b
/// well enough there; kElsewhere (with the foot to evaluate next) when it lies outside or
/// the model is not good enough; kDoubt when the tracking cannot be trusted.
ModelFoot model_foot(const Jet& a, const Jet& b, const Vector2d& p, double t_start, double lo,
                     double hi) {
  ModelFoot out;
  const PathSample& ja = *a.sample;
  const double jerk = ja.jerk.norm();
  double s = std::clamp(t_start, lo, hi) - a.t;
  bool converged = false;
  for (int iteration = 0; iteration < kModelIterations; ++iteration) {
    const ModelPoint m = model_at(ja, s);
    const Vector2d offset = p - m.position;
    const double d1 = -offset.dot(m.velocity);
    const double d2 = m.velocity.squaredNorm() - offset.dot(m.acceleration);
    if (!(d2 > 0.0)) {
      out.doubt = ContourFallback::kCurvature;
      return out;
    }
    const double next = std::clamp(a.t + (s - d1 / d2), lo, hi) - a.t;
    const double step = std::abs(next - s);
    s = next;
    // Converged when the step is below kModelStep, or when Newton's quadratic convergence
    // bounds what is left below it, which saves the iteration that would only confirm a
    // step that small: near the foot the error after a step is at most (M / 2m) step^2,
    // with phi'' >= m = d2 / 2 over the step and |phi'''| = |3 v.a - (p - T).j| <= M =
    // 2 (3 (|v.a| + (|a|^2 + |v|_1 |j|) step) + |p - T|_1 |j|), v.a moving by at most
    // (|a|^2 + |v| |j|) step over it (the factors 2 cover how little the rest changes over
    // the step, which the second condition keeps small).
    const double velocity_acceleration =
        std::abs(m.velocity.dot(m.acceleration)) +
        (m.acceleration.squaredNorm() + m.velocity.lpNorm<1>() * jerk) * step;
    const double contraction =
        (3.0 * velocity_acceleration + offset.lpNorm<1>() * jerk) / (0.5 * d2);
    if (step <= kModelStep ||
        (contraction * step * step <= kModelStep && contraction * step <= kQuadraticStep &&
         next > lo - a.t && next < hi - a.t)) {
      converged = true;
      break;
    }
  }
  if (!converged) {
    out.doubt = ContourFallback::kNotConverged;
    return out;
  }
  const ModelPoint m = model_at(ja, s);
  out.t = a.t + s;
  out.offset = p - m.position;
  out.model = m;
  const double speed2 = m.velocity.squaredNorm();
  const double d2 = speed2 - out.offset.dot(m.acceleration);
  if (!(speed2 > 0.0 && d2 >= kConvexity * speed2)) {
    out.doubt = ContourFallback::kCurvature;
    return out;
  }
  if (!(out.t > lo && out.t < hi)) {
    out.doubt = ContourFallback::kWindow;
    return out;
  }
  out.outcome = ModelOutcome::kElsewhere;
  if (out.t < std::min(a.t, b.t) - kSliver || out.t > std::max(a.t, b.t) + kSliver) return out;
  // The model's error on the interval, from its mismatch with the other end: position, and
  // velocity times the interval (which is 4x the position's on a smooth path, and catches a
  // knot whose position terms happen to cancel).
  const double h = b.t - a.t;
  const ModelPoint at_b = model_at(ja, h);
  // 2 mismatch + noise <= kModelTolerance, compared in squares; the noise takes the 1-norms
  // of the points, which bound their lengths, so it is never underestimated.
  const double noise = kNoiseRoundings * kEpsilon * (p.lpNorm<1>() + ja.position.lpNorm<1>()) +
                       kPositionResolution;
  const double allowed = 0.5 * (kModelTolerance - noise);
  const double allowed2 = allowed * allowed;
  if (allowed > 0.0 && (at_b.position - b.sample->position).squaredNorm() <= allowed2 &&
      (at_b.velocity - b.sample->velocity).squaredNorm() * (h * h) <= allowed2) {
    out.outcome = ModelOutcome::kAccepted;
  }
  return out;
}

/// Newton's error contracts by at least this factor per step, from the reference time on, for
/// a foot to count as where contour_error()'s Newton goes. The contraction bound is computed on
/// the cubic model at the foot; 1/8 rather than the 1/2 that keeps the iterates in their
/// interval leaves the true path's third derivative a factor of 4 beyond the model's.
constexpr double kContraction = 0.125;

/// Whether contour_error()'s Newton iteration from t0 (newton_search(): undamped, clamped to
/// [lo, hi], stopping when a step falls below the time tolerance or moves the path point by
/// less than its rounding; failing on a non-positive curvature, a rise of phi or running out
/// of iterations) must converge to the foot found on the cubic model about a jet (`at_foot`:
/// the model's point there, `jerk`: its constant third derivative, `offset`: p - T(foot)).
/// Constant work, no path evaluation.
///
/// Why: with phi = |p - r(t)|^2 / 2, phi'' >= m > 0 and |phi'''| <= M on
/// J = [foot - e0, foot + e0], e0 = |t0 - foot|, Newton's error obeys e_next <= (M / 2m) e^2.
/// With q = M e0 / 2m <= kContraction every iterate stays in J and the error shrinks at least
/// q-fold per step, so the iteration converges to the foot and stops within a time tolerance
/// of it (the distances then agree to |v| times that tolerance). phi falls at every step when
/// q^2 M2 < m, M2 >= phi'' on J, because phi - phi(foot) lies between m e^2 / 2 and
/// M2 e^2 / 2. On the model (v, a of the foot, j constant) the third derivative
/// 3 v.a - (p - r).j is bounded on J by 3 min(V A, |v.a|_foot + e0 (A^2 + V |j|)) + D |j|,
/// with V, A, D bounds of |v|, |a|, |p - r| over J, and phi'' at the foot +- M e0 bounds
/// phi'' on J. The steps until one is
/// below the tolerance are counted on e_next = (M / 2m) e^2 and must fit in
/// options.max_iterations.
bool newton_from_reference_reaches(const ModelPoint& at_foot, const Vector2d& jerk,
                                   const Vector2d& offset, double foot, double t0, double lo,
                                   double hi, const ContourErrorOptions& options) {
  const double e0 = std::abs(t0 - foot);
  if (!(foot - e0 >= lo && foot + e0 <= hi)) return false;  // no clamp on the way
  const double j = jerk.norm();
  const double acceleration = at_foot.acceleration.norm();
  const double a = acceleration + j * e0;
  const double v = at_foot.velocity.norm() + e0 * (acceleration + 0.5 * j * e0);
  const double d = offset.norm() + v * e0;
  // |v.a| on J: its value at the foot plus e0 times a bound of (v.a)' = |a|^2 + v.j (tight
  // where v and a are orthogonal, as on a circle).
  const double va = std::abs(at_foot.velocity.dot(at_foot.acceleration)) + e0 * (a * a + v * j);
  const double third = 3.0 * std::min(va, v * a) + d * j;  // >= |phi'''| on J
  const double curvature = at_foot.velocity.squaredNorm() - offset.dot(at_foot.acceleration);
  const double m = curvature - third * e0;   // <= phi'' on J
  const double m2 = curvature + third * e0;  // >= phi'' on J
  if (!(m > 0.0)) return false;
  const double k = third / (2.0 * m);  // e_next <= k e^2
  const double q = k * e0;
  if (!(q <= kContraction && q * q * m2 < m)) return false;
  // newton_search() stops at the first iterate whose step is below the tolerance; the step
  // from an iterate with error e is at most e (1 + q).
  double e = e0;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    if (e * (1.0 + q) <= options.tolerance_s) return true;
    e = k * e * e;
  }
  return false;
}

}  // namespace

ContourTracker::ContourTracker(const Trajectory& path, const ContourErrorOptions& options)
    : path_(&path), options_(options) {}

void ContourTracker::reset() {
  history_size_ = 0;
  has_lag_ = false;
  has_ahead_ = false;
}

void ContourTracker::remember(double t, const PathSample& reference) {
  history_head_ = (history_head_ + 1) % kHistory;
  history_samples_[static_cast<std::size_t>(history_head_)] = reference;
  history_times_[static_cast<std::size_t>(history_head_)] = t;
  history_size_ = std::min(history_size_ + 1, kHistory);
}

ContourPoint ContourTracker::fall_back(const Eigen::Vector2d& p, double t,
                                       const PathSample& reference, ContourFallback reason) {
  ++stats_.exact;
  last_fallback_ = reason;
  const ContourPoint exact = contour_error(*path_, p, t, options_, &scan_samples_);
  has_lag_ = std::isfinite(exact.signed_distance);
  lag_ = exact.path_time - t;
  lag_step_ = 0.0;
  remember(t, reference);
  return exact;
}

ContourPoint ContourTracker::next(const Eigen::Vector2d& p, double t_ref) {
  return next(p, t_ref, path_->evaluate(t_ref));
}

ContourPoint ContourTracker::next(const Eigen::Vector2d& p, double t_ref,
                                  const PathSample& reference) {
  ++stats_.samples;
  if (!std::isfinite(t_ref)) {
    ++stats_.exact;
    last_fallback_ = ContourFallback::kNonFinite;
    return contour_error(*path_, p, t_ref, options_);  // throws, as it documents
  }
  const double duration = path_->duration();
  const double t = std::clamp(t_ref, 0.0, duration);
  if (!p.allFinite()) return fall_back(p, t, reference, ContourFallback::kNonFinite);
  if (history_size_ == 0) return fall_back(p, t, reference, ContourFallback::kFirstSample);

  const double window = options_.window_s;
  const double lo = std::max(0.0, t - window);
  const double hi = std::min(duration, t + window);
  // The inner half of the window: a foot beyond it is left to the exact search.
  const double inner_lo = std::max(lo, t - 0.5 * window);
  const double inner_hi = std::min(hi, t + 0.5 * window);
  // The lag extrapolated by its last change: Newton on the model then starts within the
  // lag's second difference of the foot and mostly converges in one step.
  const double predicted = has_lag_ ? t + lag_ + lag_step_ : t;
  const double max_jump = 0.25 * window;

  // Newton from t_ref, as contour_error() starts: it must not fail at once,
  // and, as at the foot, the distance must be strongly convex there (which a path standing
  // still at the reference, v = 0, is not).
  // The path standing still at the reference on the scale of a sample interval (its speed
  // below what its acceleration adds over one) is left to the exact search too.
  // (Squared norms throughout: the comparisons need no square root.)
  const double reference_speed2 = reference.velocity.squaredNorm();
  const double reference_d2phi =
      reference_speed2 - (p - reference.position).dot(reference.acceleration);
  const double sample_interval =
      std::abs(t - history_times_[static_cast<std::size_t>(history_head_)]);
  if (!(reference_speed2 > 0.0 && reference_d2phi >= kConvexity * reference_speed2 &&
        reference_speed2 > reference.acceleration.squaredNorm() * sample_interval * sample_interval)) {
    return fall_back(p, t, reference, ContourFallback::kCurvature);
  }

  // Two consecutive known reference samples around `at` (the nearer first), if any.
  const auto bracket = [&](double at, Jet& near, Jet& far) {
    if (at > t + kSliver) {
      if (!(has_ahead_ && ahead_time_ >= at)) return false;
      const Jet ahead{ahead_time_, &ahead_sample_};
      const Jet here{t, &reference};
      const bool ahead_nearer = ahead_time_ - at < at - t;
      near = ahead_nearer ? ahead : here;
      far = ahead_nearer ? here : ahead;
      return true;
    }
    Jet newer{t, &reference};
    for (int j = 0; j < history_size_; ++j) {
      const auto i = static_cast<std::size_t>(history_index(j));
      const Jet older{history_times_[i], &history_samples_[i]};
      if (older.t <= at) {
        const bool older_nearer = at - older.t < newer.t - at;
        near = older_nearer ? older : newer;
        far = older_nearer ? newer : older;
        return true;
      }
      newer = older;
    }
    return false;
  };

  const auto newest = static_cast<std::size_t>(history_head_);
  Jet a{t, &reference};
  Jet b{history_times_[newest], &history_samples_[newest]};
  double start = predicted;
  {
    Jet near, far;
    if (bracket(predicted, near, far)) {
      a = near;
      b = far;
    }
  }
  int evaluations = 0;
  for (int round = 0; round < kMaxRounds; ++round) {
    const ModelFoot foot = model_foot(a, b, p, start, inner_lo, inner_hi);
    if (foot.outcome == ModelOutcome::kDoubt) return fall_back(p, t, reference, foot.doubt);
    if (foot.t <= inner_lo || foot.t >= inner_hi) {
      return fall_back(p, t, reference, ContourFallback::kWindow);
    }
    if (std::abs(foot.t - predicted) > max_jump) {
      return fall_back(p, t, reference, ContourFallback::kJump);
    }
    if (foot.outcome == ModelOutcome::kAccepted) {
      // The path standing still at the foot on the scale of a sample is left to the exact
      // search, as at the reference.
      const PathSample& at_foot = *a.sample;
      const ModelPoint& m = foot.model;
      if (!(m.velocity.squaredNorm() >
            m.acceleration.squaredNorm() * sample_interval * sample_interval)) {
        return fall_back(p, t, reference, ContourFallback::kCurvature);
      }
      // contour_error()'s Newton from t_ref (newton_search()) must stop at this foot: not
      // fail, not stop elsewhere (as it does where the path barely moves and a step moves it
      // less than the rounding), not run out of iterations. A bound on Newton's contraction
      // proves it in constant work for most samples; where the bound is too coarse (a large
      // lag, a slow path) the iteration is replayed step for step on the models of the kept
      // samples, with its tests.
      bool reached = newton_from_reference_reaches(m, at_foot.jerk, foot.offset, foot.t, t, lo,
                                                   hi, options_);
      if (reached) {
        ++stats_.certified;
      } else {
        const double p_norm = p.norm();
        double x = t;
        for (int iteration = 0; iteration < options_.max_iterations; ++iteration) {
          Jet near = a, far = a;
          bracket(x, near, far);
          const PathSample& jet = *near.sample;
          const ModelPoint at_x = model_at(jet, x - near.t);
          const Vector2d offset = p - at_x.position;
          const double d2 = at_x.velocity.squaredNorm() - offset.dot(at_x.acceleration);
          if (!(d2 > 0.0)) break;
          const double next = std::clamp(x + offset.dot(at_x.velocity) / d2, lo, hi);
          const double step = std::abs(next - x);
          if (step <= options_.tolerance_s) {
            reached = std::abs(x - foot.t) <= kBranchMatch;
            break;
          }
          const double path_move =
              step * (at_x.velocity.norm() +
                      step * (0.5 * at_x.acceleration.norm() + step * jet.jerk.norm() / 6.0));
          const double noise =
              kNoiseRoundings * kEpsilon * (p_norm + at_x.position.norm()) + kPositionResolution;
          if (path_move <= noise) {
            reached = std::abs(x - foot.t) <= kBranchMatch;
            break;
          }
          const ModelPoint at_next = model_at(jet, next - near.t);
          const double phi = 0.5 * offset.squaredNorm();
          if (!(0.5 * (p - at_next.position).squaredNorm() <=
                phi + noise * (std::sqrt(2.0 * phi) + noise))) {
            break;
          }
          x = next;
        }
      }
      if (!reached) return fall_back(p, t, reference, ContourFallback::kBranch);
      ++(evaluations == 0 ? stats_.modelled : stats_.refined);
      last_fallback_ = ContourFallback::kNone;
      lag_step_ = has_lag_ ? foot.t - t - lag_ : 0.0;
      has_lag_ = true;
      lag_ = foot.t - t;
      remember(t, reference);
      return {std::copysign(foot.offset.norm(), cross(foot.model.velocity, foot.offset)), foot.t};
    }
    start = foot.t;
    // The foot lies outside the interval the model is verified on: two kept reference
    // samples around it, else the path evaluated there.
    Jet near, far;
    if (evaluations == 0 && bracket(foot.t, near, far) &&
        !(near.sample == a.sample && far.sample == b.sample)) {
      a = near;
      b = far;
      continue;
    }
    if (evaluations == kMaxEvaluations) break;
    if (evaluations == 0 && foot.t > t && !(has_ahead_ && ahead_time_ >= foot.t)) {
      // A lead: a sample beyond the foot, by the lead again plus a few sample intervals, so
      // that it brackets the feet of the next calls too.
      ahead_time_ = std::min(duration, foot.t + (foot.t - t) + kAheadIntervals * sample_interval);
      ahead_sample_ = path_->evaluate(ahead_time_);
      has_ahead_ = true;
      ++stats_.evaluations;
      ++evaluations;
      if (bracket(foot.t, near, far)) {
        a = near;
        b = far;
        continue;
      }
    }
    PathSample& sample = evaluated_[static_cast<std::size_t>(evaluations)];
    sample = path_->evaluate(foot.t);
    ++stats_.evaluations;
    ++evaluations;
    b = a;
    a = Jet{foot.t, &sample};
  }
  return fall_back(p, t, reference, ContourFallback::kNotConverged);
}

double contour_error_tangential(const PathSample& reference, const Eigen::Vector2d& p) {
  const Vector2d direction = travel_direction(reference, false);
  const Vector2d offset = p - reference.position;
  const double length = direction.norm();
  // A reference that stands still with no acceleration or jerk has no direction: the
  // distance to that point is all that is left.
  if (!(length > 0.0)) return offset.norm();
  return cross(direction, offset) / length;
}

double contour_error_circular(const PathSample& reference, const Eigen::Vector2d& p) {
  const double speed = reference.velocity.norm();
  if (!(speed > 0.0)) return contour_error_tangential(reference, p);
  const Vector2d tangent = reference.velocity / speed;
  const Vector2d normal(-tangent.y(), tangent.x());  // left of the direction of travel
  const double curvature =
      cross(reference.velocity, reference.acceleration) / (speed * speed * speed);
  const Vector2d offset = p - reference.position;
  // Signed distance to the osculating circle (centre r + normal / kappa, radius 1/|kappa|),
  //   sgn(kappa) (1/|kappa| - |p - centre|),
  // rewritten as (2 e.n - kappa |e|^2) / (1 + |kappa e - n|) with e = p - r. This form has no
  // cancellation as kappa -> 0, where it becomes the tangential value e.n, so straight
  // pieces need no special case.
  const Vector2d to_centre_scaled = curvature * offset - normal;
  return (2.0 * offset.dot(normal) - curvature * offset.squaredNorm()) /
         (1.0 + to_centre_scaled.norm());
}

}  // namespace feedtune
