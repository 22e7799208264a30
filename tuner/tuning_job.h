#pragma once
// A tuning job as domain objects (the JSON file format is read by tune_json.h; see
// tuner/README.md): which controller, which gains are free and how they are searched, the
// scenario set, the objectives (2 or 3), constraints, budget, search strategy and seed.

#include "batch/study.h"
#include "core/gain_vector.h"
#include "objective.h"
#include "pareto.h"
#include "search.h"

#include "sim/learning.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace feedtune {

/// How each point of the front is asked for (one NLopt run per point; see tuner.h).
/// Each subproblem has a position r on the simplex (r_k >= 0, sum r_k = 1; two objectives:
/// r = (t, 1 - t)); a small r_k favours objective k.
enum class Scalarization {
  kAchievement,        ///< min max_k (U_k - r_k) + rho sum U_k
  kWeightedSum,        ///< min sum_k w_k U_k, w_k = (1 - r_k) / (N - 1): 2-D (1 - t) U_0 + t U_1
                       ///< (finds only the convex part of a front)
  kEpsilonConstraint,  ///< min U_0 subject to U_1 <= 1 - t (two objectives only)
};
/// achievement, weighted_sum, epsilon_constraint
const std::vector<std::string>& scalarization_names();

struct TuningSearch {
  SearchAlgorithm algorithm = SearchAlgorithm::kCrs2;
  SearchAlgorithm local_algorithm = SearchAlgorithm::kBobyqa;  ///< MLSL's local search
  Scalarization scalarization = Scalarization::kAchievement;
  /// Scalarised subproblems, the anchors included: >= 2 with two objectives; with three
  /// (>= 3), the 3 anchors and the finest regular grid on the triangle that fits (tuner.h).
  int front_points = 6;
  int population = 0;  ///< 0: automatic (search.h)
  /// Evaluations the runs leave unused (a local search that converged early) go to further
  /// runs aimed at the largest gaps of the front (tuner.h, "gap runs").
  bool reuse_budget = true;
  /// Population algorithms: the share of the budget the population run gets, (0, 1]. Below 1
  /// (a hybrid), the anchors run first with `local_algorithm`, each on 1 / (N + 1) of the rest,
  /// and seed the population with the front's ends; what is left (and what the archive saved)
  /// goes to the gap runs with `local_algorithm` when reuse_budget is on.
  double population_share = 1.0;
  /// The job named no algorithm: the tuner's default, the hybrid where the budget holds it and
  /// BOBYQA below (choose_default_algorithm, tuner/tune_json.h).
  bool algorithm_is_default = false;
};

/// The population run's budget: population_share of the job's evaluations, at least 1.
inline int population_budget(const TuningSearch& search, int evaluations) {
  return std::max(1, static_cast<int>(std::lround(search.population_share * evaluations)));
}

struct TuningBudget {
  int evaluations = 120;     ///< evaluations of the scenario set, the reference gains excluded
  double wall_time_s = 0.0;  ///< 0: none. A wall-time stop is not reproducible (README).
};

/// A parameter of the scenarios' learning law (sim/learning.h) that a job may tune beside the
/// controller's gains, as a free gain of this name: the learning gain gamma, and the Q filter's
/// cutoff [Hz]. Accepted only when every scenario of the set runs learning trials (trials > 1).
enum class LearningParameter { kGain, kQCutoffHz };
inline constexpr const char* kLearningGainName = "learning_gain";
inline constexpr const char* kLearningQCutoffName = "learning_q_cutoff_hz";

struct TuningJob {
  std::string name;
  std::string description;
  std::string source_file;
  std::string fingerprint;      ///< of the job file (checkpoints refuse another job)
  std::string controller_type;  ///< registry name, for example "artsm"
  /// Every gain of the controller: defaults overridden by the job's fixed values. The tuner's
  /// first evaluation ("reference") is at these gains.
  GainVector reference_gains{{}};
  /// The free gains as a vector of their own: bounds and scale as searched (may be narrower
  /// than the controller's), default = the reference value.
  GainVector free_gains{{}};
  /// Per free gain (same order): the learning-law parameter it stands for, or none for a gain
  /// of the controller. A learning parameter's value replaces that parameter in every
  /// scenario's TrialPlan::learning; its reference value is the set's (one value for all).
  std::vector<std::optional<LearningParameter>> free_learning;
  /// One job per scenario of the set, each with the tuned controller at the reference gains.
  Study scenario_set;
  /// 2 or 3 (kMinObjectives, kMaxObjectives); two default ones when built in code.
  std::vector<ObjectiveSpec> objectives = std::vector<ObjectiveSpec>(2);
  std::vector<ConstraintSpec> constraints;
  TuningBudget budget;
  TuningSearch search;
  std::uint64_t seed = 1;
  /// How a learning scenario's trials fold into its value of a metric (before the set's
  /// aggregate): the last trial, the mean over trials, or the worst (largest) trial.
  TrialAggregation trials = TrialAggregation::kLast;
  /// Hypervolume reference point in objective units (a log objective's > 0, a linear one's of
  /// any sign); when absent, each reference-gain objective f moved out by the factor in its
  /// declared scale: f + (reference_point_factor - 1) |f| for a linear objective, and
  /// factor x f (log10 f + log10 factor) for a log one. The hypervolume is measured against
  /// it in the declared scale (tuner.h).
  std::optional<ObjectiveVector> reference_point;
  double reference_point_factor = 2.0;
};

}  // namespace feedtune
