#pragma once
// The tuning driver: a family of scalarised problems, one NLopt run each, over one archive.
// A job has N = 2 or 3 objectives.
//
//   run 0      the reference gains (the job's starting point), once
//   phase 1    N anchor runs, in parallel: anchor k minimises objective k, normalised by the
//              reference values, plus 1e-3 x the sum of the others (so a weakly dominated
//              optimum loses)
//   phase 2    the other subproblems, in parallel: each minimises the job's scalarisation at a
//              position r on the simplex (tuning_job.h), in objectives normalised to [0, 1] by
//              the phase-1 archive (ideal = best of each objective, nadir = the worst value of
//              each objective at the other anchors' optima; three objectives, when those are
//              all at its best: its worst feasible value). Two objectives: front_points - 2
//              positions r = (t, 1 - t), t = k / (front_points - 1) (the anchors sit at the
//              simplex's two vertices). Three: the regular grid r = (i, j, h - i - j) / h on
//              the triangle, vertices included, for the largest h >= 1 with
//              3 + (h + 1)(h + 2) / 2 <= front_points (none below 6): front_points 6 gives
//              h = 1 (the 3 vertices: r = (1, 0, 0) balances objectives 1 and 2), 9 gives
//              h = 2 (6 points), 13 gives h = 3 (10). Each starts from the archive point that
//              is best for its own subproblem.
//   gap runs   (search.reuse_budget) what the runs left unused (a local search stops at its
//              tolerance), in up to 4 rounds of at most max(1, phase-2 runs) runs, each of at
//              least 2n + 2 evaluations: scalarised runs aimed at the largest gaps of the front
//              so far, started like phase 2's. Two objectives: gaps between neighbours along the
//              front. Three: each front point and its nearest front neighbour (normalised
//              objectives), the farthest apart first, the run aimed at their midpoint.
//   random     (algorithm "random") all evaluations are independent uniform samples, in
//              parallel; the yardstick the NLopt searches must beat.
// The front is the non-dominated set of the whole feasible archive, not the runs' optima.
//
// Hypervolume: in the objectives' declared scale (`hypervolume`: log10 of a log objective,
// a linear one as is), against the reference point in that scale; `hypervolume_raw` is the
// same front in objective units against the reference point in objective units. The history
// and the knee are in the declared scale too.
//
// No evaluation twice: a run asking for a point the archive already holds gets its value
// without a simulation and without spending budget (TuningRun::answered; not a new archive
// entry). The same point means the same free gains' values (what a simulation is built from,
// stored exactly in the checkpoint). What a run may look up is fixed in (run, index) order:
// the archive as it stood when the run's phase began, and the run's own evaluations; never a
// concurrent run's, so the answers do not depend on the thread count. BOBYQA's initial designs
// (2n + 1 points fixed by the start) are evaluated before their phase, each point once, so
// runs sharing a start share them. The budget stays a hard cap on simulations.
//
// Failures (divergence, early abort, broken constraint) get a finite penalty: worse than
// every feasible value the run has seen (max(1, worst) + 1), plus the unfinished fraction of
// the simulated time and the relative constraint violation (each capped at 1), so a search
// is pulled back towards gains that survive longer and break constraints less.
//
// Reproducible: runs draw on their own seeds (job seed + run id), their evaluations are
// numbered, and the archive is ordered by (run, index), whatever thread finishes first.
// Resumable: evaluations handed in as `resumed` are replayed by (run, index) when the
// search asks for the same x again (it does: the runs are deterministic), so a resumed job
// gives the same archive as an uninterrupted one. A wall-time budget breaks both (it stops
// runs at machine-dependent points).

#include "evaluator.h"

#include <atomic>
#include <functional>
#include <string>
#include <vector>

namespace feedtune {

struct TuningOptions {
  int threads = 1;
  const std::atomic<bool>* cancel = nullptr;
  /// Called once per new evaluation (not for replayed ones), serialised.
  std::function<void(const Evaluation&)> on_evaluation;
  /// Evaluations from a checkpoint of the same job.
  std::vector<Evaluation> resumed;
};

struct TuningRun {
  int id = 0;
  std::string role;  ///< "reference", "anchor 0", "anchor 1", "achievement t=0.25", ...
  double t = 0.0;    ///< position along the front (0: objective 0's anchor); two objectives
  std::string algorithm;
  int budget = 0;            ///< simulations it may spend
  int evaluations = 0;       ///< simulations it spent (its archive entries)
  int answered = 0;          ///< points it asked for that the archive answered (no simulation)
  double best_value = 0.0;   ///< of its own scalarised objective
  int best_evaluation = -1;  ///< index into the archive
  std::string message;       ///< how the search ended
  /// The scalarised subproblem's position r on the simplex (tuning_job.h): (t, 1 - t) with
  /// two objectives; empty for the reference, the anchors and random runs.
  std::vector<double> position;
};

struct TuningResult {
  std::vector<Evaluation> archive;  ///< every evaluation, ordered by (run, index)
  std::vector<TuningRun> runs;
  std::vector<int> front;  ///< archive indices of the non-dominated feasible points, by objective 0
  ObjectiveVector reference_point;          ///< in objective units
  ObjectiveVector scaled_reference_point;   ///< in the declared scale (log10 for log objectives)
  double hypervolume = 0.0;                 ///< in the declared scale
  double hypervolume_raw = 0.0;             ///< in objective units, against reference_point
  std::vector<double> hypervolume_history;  ///< after each archive entry, declared scale
  int reference = -1;                       ///< archive index of the reference gains' evaluation
  int knee = -1;                            ///< archive indices (-1 when the front is empty)
  int most_accurate = -1;                   ///< best objective 0 on the front
  int most_frugal = -1;                     ///< best objective 1 on the front
  std::vector<int> best_of;                 ///< per objective: the front's best (-1: empty)
  ObjectiveVector ideal, nadir;             ///< of the front (objective units)
  int replayed = 0;                         ///< evaluations served from `resumed`
  int archive_hits =
      0;  ///< points asked for again and answered from the archive (the runs' `answered`)
  bool complete = true;  ///< false when cancelled before the budget was spent
  bool wall_time_exhausted = false;
  double wall_time_s = 0.0;
};

/// Tunes the job's controller over its scenario set (Evaluator).
TuningResult run_tuning(const TuningJob& job, const TuningOptions& options);

/// The same search with another evaluation (test problems with known fronts): it must return
/// an Evaluation with x, feasibility and objectives set (run and index are filled in here), or
/// std::nullopt when cancelled. The job supplies everything but the scenario set.
using EvaluateFunction = std::function<std::optional<Evaluation>(
    const std::vector<double>& x, int threads, const std::atomic<bool>* cancel)>;
TuningResult run_tuning(const TuningJob& job, const EvaluateFunction& evaluate,
                        const TuningOptions& options);

/// The front, hypervolume, history and chosen points of an archive (run_tuning's last step;
/// also used to report a partial archive).
void summarise_front(const TuningJob& job, TuningResult& result);

}  // namespace feedtune
