#pragma once
// One adapter in front of NLopt (and a seeded random search as the yardstick).
//
// Every problem is posed on the unit box [0, 1]^n (gains normalised with their linear or log
// scale, core/gain_vector.h). The objective may report that the search must stop (budget,
// interrupt) by returning std::nullopt. No exception from NLopt leaves minimize(): roundoff
// and forced stops are normal endings, and any other NLopt failure becomes the result's
// `message`.
//
// The budget counts the objective's calls; a point the caller already knows (`known`) is
// answered without a call and counted apart (`answered`), so a search that asks for a point
// twice does not pay twice. Every local search starts at `start` exactly (BOBYQA would move a
// coordinate lying within its first step of a bound: its box is widened there, see minimize).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace feedtune {

enum class SearchAlgorithm {
  kCrs2,     ///< GN_CRS2_LM: controlled random search with local mutation (global)
  kIsres,    ///< GN_ISRES: improved stochastic ranking evolution strategy (global, constraints)
  kDirectL,  ///< GN_DIRECT_L: locally biased DIRECT (global, deterministic)
  kEsch,     ///< GN_ESCH: evolutionary strategy (global)
  kMlsl,     ///< G_MLSL_LDS: multi-level single linkage on a low-discrepancy sequence (global)
  kBobyqa,   ///< LN_BOBYQA: quadratic trust-region model (local)
  kSbplx,    ///< LN_SBPLX: subplex, a Nelder-Mead variant (local)
  kCobyla,   ///< LN_COBYLA: linear approximations, handles constraints (local)
  kRandom,   ///< uniform random samples (yardstick, not NLopt)
  // Multi-objective population algorithms (pagmo2): the tuner runs them on the whole front
  // (tuner/population_search.h), never through minimize().
  kNsga2,  ///< NSGA-II: non-dominated sorting genetic algorithm
  kMoead,  ///< MOEA/D-DE: decomposition into neighbouring Tchebycheff subproblems
  kNspso,  ///< NSPSO: non-dominated sorting particle swarm
};

/// Names as written in job files: crs2, isres, direct_l, esch, mlsl, bobyqa, sbplx, cobyla,
/// random, nsga2, moead, nspso. (Plain Nelder-Mead is left out: on the unit box it collapses onto
/// the bounds; sbplx is its robust form.)
const std::vector<std::string>& search_algorithm_names();
/// Throws std::invalid_argument naming the known algorithms.
SearchAlgorithm search_algorithm_from_name(const std::string& name);
const std::string& to_string(SearchAlgorithm algorithm);
bool is_global(SearchAlgorithm algorithm);
/// nsga2, moead, nspso: multi-objective, run by the tuner on a population (minimize() refuses).
bool is_population(SearchAlgorithm algorithm);
/// Whether NLopt handles inequality constraints natively for this algorithm.
bool supports_constraints(SearchAlgorithm algorithm);

/// f(x) on the unit box; std::nullopt stops the search (the point is not counted).
using SearchObjective = std::function<std::optional<double>(const std::vector<double>& x)>;
/// f(x) if it is already known (no cost, no budget), else std::nullopt.
using SearchLookup = std::function<std::optional<double>(const std::vector<double>& x)>;
/// g(x) <= 0 is feasible; evaluated right after the objective at the same x.
using SearchConstraint = std::function<double(const std::vector<double>& x)>;

struct SearchProblem {
  SearchAlgorithm algorithm = SearchAlgorithm::kCrs2;
  SearchAlgorithm local_algorithm = SearchAlgorithm::kBobyqa;  ///< MLSL's local search
  std::vector<double> start;  ///< x0 in [0, 1]^n (local algorithms start here)
  int max_evaluations = 100;  ///< budget of objective calls (>= 1), a hard cap
  /// Asked before every objective call; a known value is answered without calling it.
  SearchLookup known;
  /// Answered points are free, but a search must end: it stops after max_evaluations
  /// objective calls or max_evaluations + max_answered points in all, whichever comes first
  /// (NLopt's own limit is the second). Only with `known`.
  int max_answered = 0;
  double x_tolerance = 1e-6;  ///< relative x tolerance of local searches on the unit box
  /// CRS2/ISRES/ESCH population; 0: automatic (NLopt's default when the budget is at least
  /// four populations, else a quarter of the budget, at least n + 2).
  int population = 0;
  std::uint64_t seed = 1;  ///< NLopt's (thread-local) generator, and the random search
  SearchObjective objective;
  /// Used natively by supports_constraints() algorithms; others never call it (the objective
  /// must penalise violations itself).
  std::vector<SearchConstraint> constraints;
};

struct SearchResult {
  std::vector<double> best_x;
  double best_value = 0.0;  ///< +inf if nothing was evaluated
  int evaluations = 0;      ///< objective calls (the budget's count)
  int answered = 0;         ///< points answered by `known`
  bool stopped = false;     ///< the objective asked to stop
  /// How NLopt ended, for example "XTOL_REACHED"; "MAXEVAL_REACHED" whenever the search
  /// stopped because the budget (or the answered-point limit) was spent, whichever side
  /// noticed it first; "FORCED_STOP" only when the objective asked to stop.
  std::string message;
};

SearchResult minimize(const SearchProblem& problem);

/// `count` uniform points in [0, 1]^dimension from a seeded 64-bit Mersenne twister, 53 bits
/// per coordinate: the same numbers on every platform (std::uniform_real_distribution's
/// algorithm is implementation-defined). The random search draws exactly these.
std::vector<std::vector<double>> random_unit_points(std::uint64_t seed, std::size_t dimension,
                                                    int count);

}  // namespace feedtune
