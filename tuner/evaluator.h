#pragma once
// Evaluation of one gain vector: the tuned controller over the whole scenario set, folded to
// the job's objectives (2 or 3) and the constraint values, with feasibility and its reason.

#include "tuning_job.h"

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace feedtune {

struct Evaluation {
  int run = 0;                ///< which search run asked for it (0: the reference gains)
  int index = 0;              ///< its position in that run
  std::vector<double> x;      ///< the free gains, normalised to [0, 1]
  std::vector<double> gains;  ///< the free gains' values
  bool feasible = false;
  /// "feasible", "constraint" (simulated, a constraint broken), "diverged", "out_of_bounds"
  /// (early abort: a bound of the scenario's abort block) or "failed" (the simulation threw).
  std::string status;
  std::string reason;               ///< empty when feasible
  ObjectiveVector objectives;       ///< one per job objective; NaN unless every scenario completed
  std::vector<double> constraints;  ///< folded value per job constraint (NaN as objectives)
  double completed_fraction = 0.0;  ///< mean over the set of simulated time / duration
  double wall_time_s = 0.0;         ///< timing only
};

class Evaluator {
 public:
  explicit Evaluator(const TuningJob& job);
  /// Simulates the set at normalised free gains `x`, `threads` scenarios at a time. Returns
  /// std::nullopt if `cancel` was raised before every scenario finished (nothing is kept).
  std::optional<Evaluation> evaluate(const std::vector<double>& x, int threads,
                                     const std::atomic<bool>* cancel) const;
  /// Job `index` of the scenario set with the controller built at normalised free gains `x`
  /// and the learning law at its free parameters: what evaluate() runs, and what an MPI
  /// worker rebuilds from (index, x) (distributed/cluster.h). Throws when the controller
  /// rejects the gains.
  BatchJob job_at(const std::vector<double>& x, int index) const;
  /// The controller's full gain vector at normalised free gains `x`.
  GainVector gains_at(const std::vector<double>& x) const;
  /// `base` with the free learning-law parameters (TuningJob::free_learning) at `x`.
  LearningOptions learning_at(const std::vector<double>& x, LearningOptions base) const;
  /// The free gains' values at `x`.
  std::vector<double> free_values_at(const std::vector<double>& x) const;
  /// The reference gains' normalised coordinates.
  std::vector<double> reference_x() const;

  /// Bound of the memory the scenarios' precomputed references may take [bytes]: the job's
  /// scenarios, in set order, get a SampledTrajectory (trajectory/sampled_trajectory.h) while
  /// the tables fit; one table serves every scenario with the same trajectory and time grid.
  static constexpr double kReferenceTableBytes = 256.0 * 1024.0 * 1024.0;

 private:
  /// The scenarios' trajectories with their references on each run's grid, built at the
  /// first job_at() (an Evaluator that only maps points builds none), then read-only.
  struct ReferenceTables;
  const std::vector<TrajectoryPtr>& reference_tables() const;

  const TuningJob& job_;
  std::shared_ptr<ReferenceTables> tables_;
};

}  // namespace feedtune
