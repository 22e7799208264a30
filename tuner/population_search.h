#pragma once
// One adapter in front of pagmo2's multi-objective population algorithms (NSGA-II, MOEA/D-DE,
// NSPSO), as search.h is in front of NLopt. pagmo's headers (Boost, TBB) stay inside
// population_search.cpp: no other file pays for them.
//
// The problem is posed on the unit box [0, 1]^n with `objectives` objectives to minimise;
// pagmo sees it through a batch evaluation the caller supplies (the tuner's: archive answers,
// checkpoint replay, failure penalties, the budget). A population (an NSGA-II or NSPSO
// generation, or the initial population) is one batch; MOEA/D asks for one point at a time (a
// batch of one). pagmo never evaluates in threads of its own (no thread_bfe, no islands: no TBB
// worker starts), and its generators are seeded, so a run is reproducible.

#include "search.h"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace feedtune {

/// Fitness vectors (one per point, in order) of a batch of points, or std::nullopt when the
/// search must stop (cancel, budget): the run ends there, what was evaluated stays evaluated.
using PopulationBatch = std::function<std::optional<std::vector<std::vector<double>>>(
    const std::vector<std::vector<double>>& points)>;

struct PopulationProblem {
  SearchAlgorithm algorithm = SearchAlgorithm::kNsga2;  ///< is_population()
  std::size_t objectives = 2;
  /// The initial population (its size is the population size; valid_population's rules).
  std::vector<std::vector<double>> initial;
  int generations = 1;  ///< each asks for one population's worth of points
  std::uint64_t seed = 1;
  PopulationBatch evaluate;
};

struct PopulationResult {
  int generations = 0;   ///< asked for (the problem's), 0 if the initial batch stopped the run
  bool stopped = false;  ///< the batch evaluation asked to stop
  std::string message;   ///< how the run ended (an algorithm's refusal becomes this, no throw)
};

/// Evolves the initial population for the stated generations. Exceptions from `evaluate` other
/// than its stop propagate.
PopulationResult evolve_population(const PopulationProblem& problem);

/// The population size a budget gets when the job leaves it automatic (search.population = 0):
/// NSGA-II and MOEA/D 16 from 96 evaluations on (120: 16 x 6 generations, 600: 16 x 36), NSPSO
/// and smaller budgets about sqrt(budget) (NSPSO at 120: 11 x 10, at 600: 24 x 24), within the
/// algorithm's rules (NSGA-II at 24 evaluations: 8 x 2).
int automatic_population_size(SearchAlgorithm algorithm, int budget);

/// Why `population` members (0: automatic) cannot run on `budget` evaluations with this
/// algorithm, or an empty string when they can. Rules: NSGA-II needs a multiple of 4, at least 8
/// (pagmo's tournament pairs); MOEA/D and NSPSO at least 4; and every algorithm a budget of at
/// least two populations (the initial one and one generation).
std::string population_rule_violation(SearchAlgorithm algorithm, int population, int budget);

}  // namespace feedtune
