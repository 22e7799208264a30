#include "search.h"

#include <nlopt.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>

namespace feedtune {

namespace {

const std::vector<std::string> kNames = {"crs2",  "isres",  "direct_l", "esch",  "mlsl",  "bobyqa",
                                         "sbplx", "cobyla", "random",   "nsga2", "moead", "nspso"};

nlopt_algorithm nlopt_id(SearchAlgorithm a) {
  switch (a) {
    case SearchAlgorithm::kCrs2:
      return NLOPT_GN_CRS2_LM;
    case SearchAlgorithm::kIsres:
      return NLOPT_GN_ISRES;
    case SearchAlgorithm::kDirectL:
      return NLOPT_GN_DIRECT_L;
    case SearchAlgorithm::kEsch:
      return NLOPT_GN_ESCH;
    case SearchAlgorithm::kMlsl:
      return NLOPT_G_MLSL_LDS;
    case SearchAlgorithm::kBobyqa:
      return NLOPT_LN_BOBYQA;
    case SearchAlgorithm::kSbplx:
      return NLOPT_LN_SBPLX;
    case SearchAlgorithm::kCobyla:
      return NLOPT_LN_COBYLA;
    case SearchAlgorithm::kRandom:
    case SearchAlgorithm::kNsga2:
    case SearchAlgorithm::kMoead:
    case SearchAlgorithm::kNspso:
      break;
  }
  throw std::logic_error("not an NLopt algorithm");
}

// The state NLopt's C callbacks reach through their void*. Exceptions must not unwind
// through NLopt's C frames: the trampolines catch everything and force a stop.
struct Context {
  const SearchProblem* problem = nullptr;
  nlopt_opt opt = nullptr;  // the top-level optimiser (force_stop target)
  std::vector<double> x;
  SearchResult* result = nullptr;
  std::exception_ptr error;
  int calls = 0;
  int answered_limit = 0;     // SearchProblem::max_answered, when points may be answered
  bool budget_spent = false;  // the search asked for more than the budget: forced, but by us
};

struct ConstraintContext {
  Context* owner = nullptr;
  std::size_t index = 0;
};

double objective_trampoline(unsigned n, const double* x, double* gradient, void* data) {
  auto* c = static_cast<Context*>(data);
  (void)gradient;  // only derivative-free algorithms are used
  c->x.assign(x, x + n);
  // NLopt may step a hair outside, and BOBYQA's box is wider than the unit box where a start
  // lies near a bound (minimize): the objective is the unit box's, extended flat.
  for (double& v : c->x) v = std::clamp(v, 0.0, 1.0);
  try {
    if (c->result->evaluations + c->result->answered >=
        c->problem->max_evaluations + c->answered_limit) {
      // NLopt's own limit (MLSL's inner searches can overshoot it).
      c->budget_spent = true;
      nlopt_force_stop(c->opt);
      return std::numeric_limits<double>::max();
    }
    if (c->problem->known) {
      if (const std::optional<double> k = c->problem->known(c->x)) {
        ++c->result->answered;
        const double value = std::isfinite(*k) ? *k : std::numeric_limits<double>::max();
        if (value < c->result->best_value) {
          c->result->best_value = value;
          c->result->best_x = c->x;
        }
        return value;
      }
    }
    if (c->calls >= c->problem->max_evaluations) {
      // NLopt's maxeval also counts answered points, and MLSL's inner searches can overshoot
      // it: the budget of objective calls is hard here.
      c->budget_spent = true;
      nlopt_force_stop(c->opt);
      return std::numeric_limits<double>::max();
    }
    const std::optional<double> f = c->problem->objective(c->x);
    if (!f) {
      c->result->stopped = true;
      nlopt_force_stop(c->opt);
      return std::numeric_limits<double>::max();
    }
    ++c->calls;
    ++c->result->evaluations;
    const double value = std::isfinite(*f) ? *f : std::numeric_limits<double>::max();
    if (value < c->result->best_value) {
      c->result->best_value = value;
      c->result->best_x = c->x;
    }
    return value;
  } catch (...) {
    c->error = std::current_exception();
    nlopt_force_stop(c->opt);
    return std::numeric_limits<double>::max();
  }
}

double constraint_trampoline(unsigned n, const double* x, double* gradient, void* data) {
  auto* cc = static_cast<ConstraintContext*>(data);
  (void)gradient;
  try {
    std::vector<double> xv(x, x + n);
    for (double& v : xv) v = std::clamp(v, 0.0, 1.0);
    const double g = cc->owner->problem->constraints[cc->index](xv);
    return std::isfinite(g) ? g : std::numeric_limits<double>::max();
  } catch (...) {
    cc->owner->error = std::current_exception();
    nlopt_force_stop(cc->owner->opt);
    return 0.0;
  }
}

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using OptHandle = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

// NLopt's default populations (CRS2 10 (n + 1), ISRES 20 (n + 1), ESCH 40) assume budgets of
// thousands; one subproblem of a front gets tens. Below four generations' worth the
// population shrinks to a quarter of the budget, never under n + 2 (CRS2 needs n + 1 points
// for its simplex reflections). 0: keep NLopt's default.
// Local searches' first steps, a tenth of the unit box (NLopt's default is a heuristic on the
// bounds that can be half of it).
constexpr double kLocalInitialStep = 0.1;
// BOBYQA's box reaches this fraction of a step beyond the step from a start near a bound:
// far above roundoff in Powell's test, small enough to waste little of the box.
constexpr double kBobyqaWidening = 1e-3;

int automatic_population(SearchAlgorithm a, unsigned n, int budget) {
  int standard = 0;
  if (a == SearchAlgorithm::kCrs2) standard = 10 * static_cast<int>(n + 1);
  if (a == SearchAlgorithm::kIsres) standard = 20 * static_cast<int>(n + 1);
  if (a == SearchAlgorithm::kEsch) standard = 40;
  if (standard == 0 || budget >= 4 * standard) return 0;
  return std::max(static_cast<int>(n) + 2, budget / 4);
}

SearchResult random_search(const SearchProblem& p) {
  SearchResult r;
  r.best_value = std::numeric_limits<double>::infinity();
  for (const std::vector<double>& x :
       random_unit_points(p.seed, p.start.size(), p.max_evaluations)) {
    std::optional<double> f;
    if (p.known) f = p.known(x);
    if (f) {
      ++r.answered;
    } else {
      f = p.objective(x);
      if (!f) {
        r.stopped = true;
        break;
      }
      ++r.evaluations;
    }
    if (*f < r.best_value) {
      r.best_value = *f;
      r.best_x = x;
    }
  }
  r.message = r.stopped ? "FORCED_STOP" : "MAXEVAL_REACHED";
  return r;
}

}  // namespace

std::vector<std::vector<double>> random_unit_points(std::uint64_t seed, std::size_t dimension,
                                                    int count) {
  std::mt19937_64 engine(seed);
  std::vector<std::vector<double>> points(static_cast<std::size_t>(std::max(count, 0)),
                                          std::vector<double>(dimension));
  for (std::vector<double>& x : points) {
    for (double& v : x) v = static_cast<double>(engine() >> 11) * 0x1.0p-53;
  }
  return points;
}

const std::vector<std::string>& search_algorithm_names() { return kNames; }

SearchAlgorithm search_algorithm_from_name(const std::string& name) {
  const auto it = std::find(kNames.begin(), kNames.end(), name);
  if (it == kNames.end())
    throw std::invalid_argument(fmt::format("expected one of: {}", fmt::join(kNames, ", ")));
  return static_cast<SearchAlgorithm>(it - kNames.begin());
}

const std::string& to_string(SearchAlgorithm a) { return kNames[static_cast<std::size_t>(a)]; }

bool is_global(SearchAlgorithm a) {
  return a == SearchAlgorithm::kCrs2 || a == SearchAlgorithm::kIsres ||
         a == SearchAlgorithm::kDirectL || a == SearchAlgorithm::kEsch ||
         a == SearchAlgorithm::kMlsl || a == SearchAlgorithm::kRandom;
}

bool is_population(SearchAlgorithm a) {
  return a == SearchAlgorithm::kNsga2 || a == SearchAlgorithm::kMoead ||
         a == SearchAlgorithm::kNspso;
}

bool supports_constraints(SearchAlgorithm a) {
  return a == SearchAlgorithm::kIsres || a == SearchAlgorithm::kCobyla;
}

SearchResult minimize(const SearchProblem& p) {
  if (p.start.empty()) throw std::invalid_argument("search: the problem has no free variables");
  if (p.max_evaluations < 1)
    throw std::invalid_argument("search: the budget must be at least one evaluation");
  if (p.algorithm == SearchAlgorithm::kRandom) return random_search(p);
  if (is_population(p.algorithm))
    throw std::invalid_argument(
        fmt::format("search: {} is a multi-objective population algorithm (the tuner runs it)",
                    to_string(p.algorithm)));

  const auto n = static_cast<unsigned>(p.start.size());
  SearchResult result;
  result.best_value = std::numeric_limits<double>::infinity();
  OptHandle opt(nlopt_create(nlopt_id(p.algorithm), n));
  if (!opt) {
    result.message = "NLopt could not create the optimiser";
    return result;
  }
  nlopt_srand(static_cast<unsigned long>(p.seed));  // thread-local in NLopt: one stream per run
  Context context;
  context.problem = &p;
  context.opt = opt.get();
  context.result = &result;
  std::vector<double> lower(n, 0.0), upper(n, 1.0);
  std::vector<double> x = p.start;
  for (double& v : x) v = std::clamp(v, 0.0, 1.0);
  if (p.algorithm == SearchAlgorithm::kBobyqa) {
    // Powell's BOBYQA moves a start coordinate lying strictly within its first step (rhobeg)
    // of a bound to rhobeg from it (a start on the bound stays). Widening the box on that side
    // to a little more than rhobeg from the start keeps the start where it is; the trampoline
    // clamps what BOBYQA asks for in the widened strip back onto the bound.
    const double reach = kLocalInitialStep * (1.0 + kBobyqaWidening);
    for (unsigned i = 0; i < n; ++i) {
      if (x[i] > 0.0 && x[i] < kLocalInitialStep) lower[i] = x[i] - reach;
      if (x[i] < 1.0 && x[i] > 1.0 - kLocalInitialStep) upper[i] = x[i] + reach;
    }
  }
  nlopt_set_lower_bounds(opt.get(), lower.data());
  nlopt_set_upper_bounds(opt.get(), upper.data());
  nlopt_set_min_objective(opt.get(), objective_trampoline, &context);
  // NLopt counts every call, answered ones too; the budget itself is held in the trampoline.
  context.answered_limit = p.known ? std::max(0, p.max_answered) : 0;
  nlopt_set_maxeval(opt.get(), p.max_evaluations + context.answered_limit);
  if (!is_global(p.algorithm)) nlopt_set_xtol_rel(opt.get(), p.x_tolerance);
  if (p.population > 0) {
    nlopt_set_population(opt.get(), static_cast<unsigned>(p.population));
  } else if (const int pop = automatic_population(p.algorithm, n, p.max_evaluations); pop > 0) {
    nlopt_set_population(opt.get(), static_cast<unsigned>(pop));
  }
  if (!is_global(p.algorithm)) nlopt_set_initial_step1(opt.get(), kLocalInitialStep);

  OptHandle local;
  if (p.algorithm == SearchAlgorithm::kMlsl) {
    local.reset(nlopt_create(nlopt_id(p.local_algorithm), n));
    nlopt_set_xtol_rel(local.get(), 1e-3);
    nlopt_set_ftol_rel(local.get(), 1e-6);
    nlopt_set_initial_step1(local.get(), 0.05);
    nlopt_set_maxeval(local.get(), std::max(10, p.max_evaluations / 8));
    nlopt_set_local_optimizer(opt.get(), local.get());
  }
  std::vector<ConstraintContext> constraint_contexts(p.constraints.size());
  if (supports_constraints(p.algorithm)) {
    for (std::size_t i = 0; i < p.constraints.size(); ++i) {
      constraint_contexts[i] = ConstraintContext{&context, i};
      nlopt_add_inequality_constraint(opt.get(), constraint_trampoline, &constraint_contexts[i],
                                      1e-8);
    }
  }

  double f = 0.0;
  const nlopt_result code = nlopt_optimize(opt.get(), x.data(), &f);
  for (double& v : x) v = std::clamp(v, 0.0, 1.0);  // BOBYQA's widened box
  result.message = code == NLOPT_FORCED_STOP && context.budget_spent
                       ? nlopt_result_to_string(NLOPT_MAXEVAL_REACHED)
                       : nlopt_result_to_string(code);
  if (context.error) {
    try {
      std::rethrow_exception(context.error);
    } catch (const std::exception& e) {
      result.message = fmt::format("stopped by an error in the objective: {}", e.what());
    } catch (...) {
      result.message = "stopped by an unknown error in the objective";
    }
  } else if (code < 0 && code != NLOPT_FORCED_STOP && code != NLOPT_ROUNDOFF_LIMITED) {
    result.message = fmt::format("NLopt failed: {}", nlopt_result_to_string(code));
  }
  // With constraints NLopt's answer is the best feasible point (the tracked minimum may be
  // infeasible); without, the two agree unless the search was stopped mid-way.
  const bool answer_valid = code > 0 || code == NLOPT_FORCED_STOP || code == NLOPT_ROUNDOFF_LIMITED;
  if (supports_constraints(p.algorithm) && !p.constraints.empty() && answer_valid &&
      std::isfinite(f) && f < std::numeric_limits<double>::max() && !context.error) {
    result.best_x = x;
    result.best_value = f;
  }
  if (result.best_x.empty()) result.best_x = x;
  return result;
}

}  // namespace feedtune
