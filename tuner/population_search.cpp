#include "population_search.h"

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/moead.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/algorithms/nspso.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>
#include <pagmo/types.hpp>

#include <fmt/format.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <utility>

namespace feedtune {

namespace {

// Thrown by the fitness and the batch evaluator when the caller's batch asks to stop; caught
// around evolve() only (pagmo evaluates on this thread: no OpenMP region or TBB task lies
// between the throw and the catch).
struct StopSearch {};

/// What pagmo's copies of the problem and the batch evaluator share (they are copied into
/// pagmo::problem, pagmo::bfe and every population).
struct Context {
  const PopulationProblem* problem = nullptr;
  std::size_t dimension = 0;
};

std::vector<std::vector<double>> evaluate_or_stop(const Context& c,
                                                  const std::vector<std::vector<double>>& points) {
  std::optional<std::vector<std::vector<double>>> f = c.problem->evaluate(points);
  if (!f) throw StopSearch{};
  if (f->size() != points.size())
    throw std::logic_error("population search: the batch returned another number of points");
  for (const std::vector<double>& v : *f) {
    if (v.size() != c.problem->objectives)
      throw std::logic_error("population search: a fitness with another number of objectives");
  }
  return std::move(*f);
}

/// pagmo's user-defined problem: the unit box, `objectives` objectives, no constraints (a
/// failure is penalised by the caller in every objective). Not thread safe: pagmo must never
/// call it from threads of its own.
struct UnitBoxProblem {
  const Context* context = nullptr;

  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    return evaluate_or_stop(*context, {x}).front();
  }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {pagmo::vector_double(context->dimension, 0.0),
            pagmo::vector_double(context->dimension, 1.0)};
  }
  pagmo::vector_double::size_type get_nobj() const { return context->problem->objectives; }
  pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
  std::string get_name() const { return "feedtune unit box"; }
};

/// pagmo's user-defined batch evaluator: one population in one batch of the caller's (which
/// evaluates it in parallel on the tuner's threads, in a fixed order).
struct Batch {
  const Context* context = nullptr;

  pagmo::vector_double operator()(const pagmo::problem&, const pagmo::vector_double& dvs) const {
    const std::size_t n = context->dimension;
    std::vector<std::vector<double>> points;
    for (std::size_t i = 0; i + n <= dvs.size(); i += n)
      points.emplace_back(dvs.begin() + static_cast<std::ptrdiff_t>(i),
                          dvs.begin() + static_cast<std::ptrdiff_t>(i + n));
    pagmo::vector_double out;
    for (const std::vector<double>& f : evaluate_or_stop(*context, points))
      out.insert(out.end(), f.begin(), f.end());
    return out;
  }
  pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::none; }
  std::string get_name() const { return "feedtune batch"; }
};

// Variation operators. NSGA-II: Deb's usual simulated binary crossover and polynomial mutation
// (distribution indices 20, crossover probability 0.9, mutation probability 1/n per gene);
// pagmo's defaults (mutation 0.01 per gene, eta_m 50) hardly mutate a 2-8 gene genome.
constexpr double kNsga2Crossover = 0.9;
constexpr double kNsga2EtaC = 20.0;
constexpr double kNsga2EtaM = 20.0;
// MOEA/D: neighbourhoods of a fifth of the population (at least 2, pagmo's minimum); pagmo's
// default of 20 exceeds the populations of small budgets.
constexpr int kMoeadNeighbourhoodDivisor = 5;

constexpr int kMeasuredPopulation = 16;

unsigned pagmo_seed(std::uint64_t seed) {
  return static_cast<unsigned>((seed ^ (seed >> 32)) & 0xffffffffu);
}

}  // namespace

PopulationResult evolve_population(const PopulationProblem& p) {
  if (!is_population(p.algorithm))
    throw std::invalid_argument("population search: not a population algorithm");
  if (p.initial.empty() || p.initial.front().empty())
    throw std::invalid_argument("population search: an empty initial population");
  Context context;
  context.problem = &p;
  context.dimension = p.initial.front().size();
  PopulationResult result;
  const auto size = static_cast<int>(p.initial.size());
  const unsigned generations = static_cast<unsigned>(std::max(0, p.generations));
  const unsigned seed = pagmo_seed(p.seed);
  // pagmo checks each batch's inputs and outputs with TBB's parallel_for, which would start
  // TBB's workers (one per core) beside the tuner's OpenMP threads, unbounded by --jobs and
  // outside the ThreadSanitizer's view. TBB is serial from the first population run to the
  // process's end (only pagmo uses TBB here; lifting the limit again would start TBB's
  // thread): the checks are microseconds, and the evaluations stay on the tuner's threads.
  static const tbb::global_control serial_tbb(tbb::global_control::max_allowed_parallelism, 1);
  try {
    pagmo::problem problem(UnitBoxProblem{&context});
    const pagmo::bfe batch(Batch{&context});
    // The initial population as one batch, handed to pagmo with its fitness (no evaluation).
    const pagmo::vector_double values = [&] {
      pagmo::vector_double flat;
      for (const std::vector<double>& x : p.initial) flat.insert(flat.end(), x.begin(), x.end());
      return batch(problem, flat);
    }();
    pagmo::population population(problem, 0u, seed);
    for (std::size_t i = 0; i < p.initial.size(); ++i) {
      const auto first = values.begin() + static_cast<std::ptrdiff_t>(i * p.objectives);
      population.push_back(
          p.initial[i],
          pagmo::vector_double(first, first + static_cast<std::ptrdiff_t>(p.objectives)));
    }
    result.generations = static_cast<int>(generations);
    pagmo::algorithm algorithm;
    switch (p.algorithm) {
      case SearchAlgorithm::kNsga2: {
        pagmo::nsga2 a(generations, kNsga2Crossover, kNsga2EtaC,
                       1.0 / static_cast<double>(context.dimension), kNsga2EtaM, seed);
        a.set_bfe(batch);
        algorithm = pagmo::algorithm(a);
        break;
      }
      case SearchAlgorithm::kMoead: {
        // Two objectives: weights on a regular grid (any size); three: a low-discrepancy
        // sequence on the simplex (a grid needs a triangular number).
        const auto neighbours = static_cast<pagmo::population::size_type>(
            std::clamp(size / kMoeadNeighbourhoodDivisor, 2, std::max(2, size - 1)));
        algorithm = pagmo::algorithm(
            pagmo::moead(generations, p.objectives == 2 ? "grid" : "low discrepancy", "tchebycheff",
                         neighbours, 1.0, 0.5, 20.0, 0.9, 2u, true, seed));
        break;
      }
      case SearchAlgorithm::kNspso: {
        pagmo::nspso a(generations, 0.6, 2.0, 2.0, 1.0, 0.5, 60u, "crowding distance", false, seed);
        a.set_bfe(batch);
        algorithm = pagmo::algorithm(a);
        break;
      }
      default:
        break;
    }
    if (generations > 0) population = algorithm.evolve(population);
    result.message = "GENERATIONS_REACHED";
  } catch (const StopSearch&) {
    result.stopped = true;
    result.message = "FORCED_STOP";
  } catch (const std::logic_error&) {
    throw;  // the caller's batch broke its contract
  } catch (const std::exception& e) {
    // pagmo refusing a parameter: an outcome, as NLopt's failures are in search.cpp.
    result.message = fmt::format("not run: {}", e.what());
  }
  return result;
}

int automatic_population_size(SearchAlgorithm algorithm, int budget) {
  const int root = static_cast<int>(std::lround(std::sqrt(std::max(budget, 1))));
  // NSGA-II and MOEA/D: 16 members once the budget holds 6 generations of them (the best of
  // 8-20 at 120 evaluations and of 16-40 at 600 on ZDT1-3 and DTLZ2, tuner/README.md); NSPSO
  // varies little with its size: about sqrt(budget).
  if (algorithm != SearchAlgorithm::kNspso && budget >= 6 * kMeasuredPopulation)
    return kMeasuredPopulation;
  if (algorithm == SearchAlgorithm::kNsga2) {
    const int quarter = std::max(2, static_cast<int>(std::lround(root / 4.0)));
    return std::max(8, std::min(4 * quarter, 4 * (budget / 8)));
  }
  return std::max(4, std::min(root, budget / 2));
}

std::string population_rule_violation(SearchAlgorithm algorithm, int population, int budget) {
  if (!is_population(algorithm)) return "";
  const int size = population > 0 ? population : automatic_population_size(algorithm, budget);
  if (algorithm == SearchAlgorithm::kNsga2 && (size < 8 || size % 4 != 0))
    return fmt::format("nsga2 needs a population that is a multiple of 4, at least 8 (got {})",
                       size);
  if (size < 4)
    return fmt::format("{} needs a population of at least 4 (got {})", to_string(algorithm), size);
  if (budget < 2 * size)
    return fmt::format(
        "{} with a population of {} needs a budget of at least 2 populations ({} evaluations: "
        "the initial population and one generation), got {}",
        to_string(algorithm), size, 2 * size, budget);
  return "";
}

}  // namespace feedtune
