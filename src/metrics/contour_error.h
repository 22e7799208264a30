#pragma once
// Contour error: the signed distance from an actual point to the nearest point of the
// reference path, found locally so the search cannot jump across a self-intersection.

#include "trajectory/trajectory.h"

#include <array>
#include <cstdint>

namespace feedtune {

struct ContourErrorOptions {
  /// Half-width of the search window around the guess, in path time [s]. The nearest point
  /// is searched only inside [t_guess - window, t_guess + window] (clamped to the path).
  /// It must be shorter than the time between two passes of the path through one point
  /// (0.52 s at least for the default butterfly, whose six branches cross at (0, -A (e - 2))),
  /// and longer than the lag of the actual point behind the reference.
  double window_s = 0.25;
  /// Newton iterations before falling back to the scan; 0 scans at once.
  int max_iterations = 20;
  /// Newton stops when the step in t is below this [s], or when the step would move the
  /// path point by less than the rounding noise of positions (~1e-15 m).
  double tolerance_s = 1e-12;
};

/// Result of a local nearest-point search.
struct ContourPoint {
  /// Distance to the path [m], positive when the point lies to the left of the direction
  /// of travel (cross(tangent, p - r) > 0), negative to the right.
  double signed_distance = 0.0;
  double path_time = 0.0;  ///< t of the nearest path point [s]
};

/// Exact local contour error: Newton on the path time t minimising |p - r(t)|^2, started at
/// t_guess (normally the current reference time) and confined to the window; safeguarded by
/// a coarse scan of the window when Newton fails to decrease the distance.
///
/// Newton needs positive curvature of |p - r(t)|^2, which fails where the path stands still
/// (the butterfly at t = 0 and t = T, the ramped circle at t = 0) or overshoots; the scan
/// (the window's ends and the multiples of window_s / 64 between them: up to 128 intervals,
/// at fixed path times, each interval where the distance turns from falling to rising refined
/// by safeguarded Newton) then returns the nearest point of the window. When Newton converges
/// its local minimum is the answer even if the window holds a nearer one. The sign uses the
/// direction of travel at the nearest point: v, or where v = 0 the first non-zero of a, j
/// (a reversed when arriving at the end of the path), or a short chord of the path.
/// Costs about 5 evaluations of the path per call when tracking; allocates nothing.
/// Throws std::invalid_argument for a non-finite t_guess or invalid options; a non-finite p
/// (a diverged simulation) gives a NaN distance.
ContourPoint contour_error(const Trajectory& path, const Eigen::Vector2d& p, double t_guess,
                           const ContourErrorOptions& options = {});

/// The path's samples at the scan times of contour_error() (the multiples of its scan
/// spacing), kept between calls on one path: consecutive scans of a run share almost all of
/// them, so a scan then evaluates the path only at its window's ends, its new grid times
/// and its refinements. 256 slots, indexed by the multiple: a window's 129 fit with room.
class ContourScanSamples {
 public:
  ContourScanSamples() { index_.fill(-1); }
  /// path.evaluate(index * spacing), kept; a new spacing forgets what was kept.
  const PathSample& at(const Trajectory& path, double spacing, std::int64_t index);

 private:
  static constexpr int kSlots = 256;
  double spacing_ = 0.0;
  std::array<std::int64_t, kSlots> index_{};
  std::array<PathSample, kSlots> samples_{};
};

/// The same, its scan's grid samples taken from (and added to) `samples` (null: none). The
/// result is bit for bit the one without: the kept values are the path's at the same times.
ContourPoint contour_error(const Trajectory& path, const Eigen::Vector2d& p, double t_guess,
                           const ContourErrorOptions& options, ContourScanSamples* samples);

/// Why a ContourTracker step fell back to contour_error() (kNone: it did not).
enum class ContourFallback {
  kNone,
  kFirstSample,   ///< no previous reference sample yet (first sample, after reset())
  kNonFinite,     ///< p or t_ref not finite (contour_error() gives NaN or throws)
  kCurvature,     ///< |p - r(t)|^2 not strongly convex at the reference or the foot: the
                  ///< path stands still (butterfly ends, cusps) or p is beyond a centre of
                  ///< curvature
  kWindow,        ///< the foot reached the window around the reference time, or left its
                  ///< inner half
  kJump,          ///< the foot moved more than a quarter window from the predicted one
  kBranch,        ///< neither the contraction bound nor the replay shows Newton from the
                  ///< reference time reaching the tracked foot
  kNotConverged,  ///< no certified foot after kMaxEvaluations path evaluations
};

/// What a ContourTracker did over its calls (for tests and the benchmark).
struct ContourTrackerStats {
  std::int64_t samples = 0;      ///< calls of next()
  std::int64_t modelled = 0;     ///< answered from the reference samples alone
  std::int64_t refined = 0;      ///< answered after 1 to kMaxEvaluations path evaluations
  std::int64_t exact = 0;        ///< fell back to contour_error()
  /// Of the modelled and refined: where a bound on Newton's contraction proved that
  /// contour_error() would reach the same foot (the others replayed its iteration).
  std::int64_t certified = 0;
  std::int64_t evaluations = 0;  ///< path evaluations of the tracking (the fallback's excluded)
};

/// Incremental exact contour error along one run: the same answer as
///   contour_error(path, p, t_ref, options)
/// (to about 1e-12 m, far inside the 1e-9 m the tests demand), at a fraction of its cost.
///
/// How: r(t) near a path time t_a where its jet (r, v, a, j) is known is the cubic Taylor
/// model T(t). The reference sample of this call (t_ref, free: the simulator evaluates it
/// anyway) and of the previous calls bound short intervals; T from one end reproduces the
/// other end's position and velocity to within the model's error on the whole interval
/// (its mismatch, doubled, bounds it: the error grows like (t - t_a)^4 on a smooth path,
/// and monotonically from a knot of a piecewise cubic such as a user path's spline). Newton
/// on |p - T(t)|^2, started at the previous foot advanced by the elapsed reference time,
/// gives the foot. It is accepted, with no path evaluation, when it lies in the interval,
/// the model error there is below 1e-12 m, and the guards below hold. A foot outside (a lag
/// or lead over one sample) is refined by evaluating the path at the model's foot and
/// repeating with that jet (at most kMaxEvaluations times).
///
/// Why it equals contour_error(): that function is Newton from t_ref confined to the window,
/// its local minimum the answer, and a scan of the window only when Newton fails. The
/// tracker accepts a foot only where Newton from t_ref must converge to it: |p - r|^2 is
/// strongly convex at t_ref and at the foot (d2 >= |v|^2 / 2: p nearer than half the radius
/// of curvature), the path moves at both (its speed above what its acceleration adds over a
/// sample interval: no standstill, no cusp), contour_error()'s Newton iteration from t_ref
/// provably reaches the foot, and the foot is inside the inner half of the window (so no window end
/// and no other branch, the self-intersection guarantee). Everywhere else, or for a jump of the
/// foot of more than a quarter window, a first sample, or non-finite input, it calls
/// contour_error() (ContourFallback says why).
///
/// The proof that Newton from t_ref reaches the foot is, for most samples, a bound on its
/// contraction: the distance's curvature and third derivative bounded over the interval
/// around the foot that holds t_ref, from the model, give Newton's quadratic convergence from
/// t_ref to the foot with every step lowering the distance, in fewer steps than its iteration
/// limit (constant work, no path evaluation; stats().certified counts them). Where that bound
/// is too coarse (a lag of many samples, a slowly moving path), the iteration is replayed step
/// for step on the models of the kept samples and must come to within 1e-9 s of the foot.
///
/// Contract: `reference` must be path.evaluate(t_ref) (not checked: it is what makes the
/// model exact), t_ref non-decreasing over calls is the efficient case (any order is
/// correct). The reference samples of the last kHistory calls are kept, so a foot up to that
/// many samples behind the reference is bracketed by two of them; for a point ahead of the
/// reference, one path sample a little beyond its foot is evaluated and kept for the next
/// calls. Allocates nothing.
class ContourTracker {
 public:
  /// Path evaluations a step may spend before it falls back.
  static constexpr int kMaxEvaluations = 3;

  /// Invalid options throw std::invalid_argument at the first next() (the first sample is
  /// always contour_error()'s).
  explicit ContourTracker(const Trajectory& path, const ContourErrorOptions& options = {});

  /// The contour point of p for the reference at t_ref (clamped to the path) whose sample
  /// `reference` = path.evaluate(t_ref) is given.
  ContourPoint next(const Eigen::Vector2d& p, double t_ref, const PathSample& reference);
  /// The same, evaluating the reference itself (one evaluation more per call).
  ContourPoint next(const Eigen::Vector2d& p, double t_ref);

  /// Forgets the previous sample: the next call is a first sample again.
  void reset();

  const ContourTrackerStats& stats() const { return stats_; }
  /// Why the last call fell back (kNone if it did not).
  ContourFallback last_fallback() const { return last_fallback_; }

 private:
  ContourPoint fall_back(const Eigen::Vector2d& p, double t, const PathSample& reference,
                         ContourFallback reason);
  void remember(double t, const PathSample& reference);

  const Trajectory* path_;
  ContourErrorOptions options_;
  /// Reference samples of the previous calls kept (a ring, newest at history_head_): the
  /// foot of a point lagging up to this many samples is bracketed without evaluating the path.
  static constexpr int kHistory = 64;
  /// The j-th newest kept reference sample (0: the previous call's) and its clamped time.
  int history_index(int j) const { return (history_head_ - j + kHistory) % kHistory; }
  std::array<PathSample, kHistory> history_samples_{};
  std::array<double, kHistory> history_times_{};
  int history_head_ = 0;
  int history_size_ = 0;
  /// A path sample ahead of the reference, evaluated for a point that leads it and kept for
  /// the following calls (their feet lie between the reference and it).
  std::array<PathSample, kMaxEvaluations> evaluated_{};  ///< scratch of one call
  bool has_ahead_ = false;
  double ahead_time_ = 0.0;
  PathSample ahead_sample_;
  bool has_lag_ = false;
  double lag_ = 0.0;  ///< previous foot time - previous reference time [s]
  double lag_step_ = 0.0;  ///< the lag's change at the previous call [s] (0 after a fallback)
  ContourTrackerStats stats_;
  ContourFallback last_fallback_ = ContourFallback::kNone;
  ContourScanSamples scan_samples_;  ///< the fallback's scan samples, shared between calls
};

/// Tangential approximation: component of the tracking error (p - r) normal to the
/// reference velocity at the same instant [m], signed as above. An extra metric only.
/// Where the reference stands still the direction of leaving it (a, else j) is used; with
/// no direction at all the result is |p - r|.
double contour_error_tangential(const PathSample& reference, const Eigen::Vector2d& p);

/// Circular approximation: distance from p to the osculating circle of the reference at the
/// same instant [m], signed as above; falls back to the tangential one on straight pieces
/// (computed in a form that tends to it continuously as the curvature vanishes) and where
/// the reference stands still.
double contour_error_circular(const PathSample& reference, const Eigen::Vector2d& p);

}  // namespace feedtune
