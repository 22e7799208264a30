#pragma once
// A tuning job as domain objects (the JSON file format is read by tune_json.h; see
// tuner/README.md): which controller, which gains are free and how they are searched, the
// scenario set, the two objectives, constraints, budget, search strategy and seed.

#include "batch/study.h"
#include "core/gain_vector.h"
#include "objective.h"
#include "pareto.h"
#include "search.h"

#include "sim/learning.h"

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace feedtune {

/// How each point of the front is asked for (one NLopt run per point; see tuner.h).
enum class Scalarization {
  kAchievement,        ///< min max_i (U_i - r_i) + rho sum U_i, r on the line between the anchors
  kWeightedSum,        ///< min (1 - t) U_0 + t U_1 (finds only the convex part of a front)
  kEpsilonConstraint,  ///< min U_0 subject to U_1 <= 1 - t
};
/// achievement, weighted_sum, epsilon_constraint
const std::vector<std::string>& scalarization_names();

struct TuningSearch {
  SearchAlgorithm algorithm = SearchAlgorithm::kCrs2;
  SearchAlgorithm local_algorithm = SearchAlgorithm::kBobyqa;  ///< MLSL's local search
  Scalarization scalarization = Scalarization::kAchievement;
  int front_points = 6;  ///< scalarised subproblems (the two anchors included), >= 2
  int population = 0;    ///< 0: automatic (search.h)
  /// Evaluations the runs leave unused (a local search that converged early) go to further
  /// runs aimed at the largest gaps of the front (tuner.h, "gap runs").
  bool reuse_budget = true;
};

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
  std::array<ObjectiveSpec, 2> objectives{};
  std::vector<ConstraintSpec> constraints;
  TuningBudget budget;
  TuningSearch search;
  std::uint64_t seed = 1;
  /// How a learning scenario's trials fold into its value of a metric (before the set's
  /// aggregate): the last trial, the mean over trials, or the worst (largest) trial.
  TrialAggregation trials = TrialAggregation::kLast;
  /// Hypervolume reference point in objective units; when absent, each reference-gain
  /// objective f moved out to f + (reference_point_factor - 1) |f| (factor x f when f > 0).
  std::optional<ObjectivePair> reference_point;
  double reference_point_factor = 2.0;
};

}  // namespace feedtune
