#include "tuner.h"

#include "population_search.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>

namespace feedtune {

const std::vector<std::string>& scalarization_names() {
  static const std::vector<std::string> names = {"achievement", "weighted_sum",
                                                 "epsilon_constraint"};
  return names;
}

namespace {

constexpr double kAugmentation = 1e-3;    // rho: breaks ties towards properly non-dominated points
constexpr double kEpsilonPenalty = 10.0;  // per unit of normalised epsilon violation (penalty form)
constexpr double kTiny = 1e-300;
constexpr int kGapRounds = 4;  // rounds of gap runs at most (each aims at the front so far)

/// U_k = (g(f_k) - lo_k) / span_k with g = log for log-scaled objectives (the natural log:
/// only differences of g matter here, and the search's numbers stay those of two objectives).
struct Normalisation {
  std::vector<double> lo, span;
  std::vector<char> log;
  explicit Normalisation(std::size_t objectives = 2)
      : lo(objectives, 0.0), span(objectives, 1.0), log(objectives, 0) {}
  std::size_t size() const { return lo.size(); }
  double g(std::size_t k, double f) const { return log[k] ? std::log(std::max(f, kTiny)) : f; }
  double u(std::size_t k, double f) const { return (g(k, f) - lo[k]) / span[k]; }
};

/// u_a + rho x the sum of the other normalised objectives: anchor a's objective.
double anchored(const std::vector<double>& u, std::size_t a) {
  double others = 0.0;
  for (std::size_t k = 0; k < u.size(); ++k) {
    if (k != a) others += u[k];
  }
  return u[a] + kAugmentation * others;
}

struct Subproblem {
  bool anchor = false;
  std::size_t anchor_objective = 0;
  Scalarization kind = Scalarization::kAchievement;
  double t = 0.0;                // two objectives: position = (t, 1 - t)
  std::vector<double> position;  // r on the simplex (achievement)
  std::vector<double> weights;   // weighted sum: (1 - r_k) / (N - 1)
  bool native_epsilon = false;   // the epsilon bound goes to NLopt as a constraint
  Normalisation norm;

  /// Position r and the weighted sum's weights; two objectives: r = (t, 1 - t), w = (1 - t, t).
  void place(const std::vector<double>& r) {
    position = r;
    weights.clear();
    if (r.size() == 2) {
      weights = {1.0 - t, t};
      return;
    }
    for (const double rk : r) weights.push_back((1.0 - rk) / static_cast<double>(r.size() - 1));
  }

  double value(const ObjectiveVector& f) const {
    std::vector<double> u(f.size());
    for (std::size_t k = 0; k < f.size(); ++k) u[k] = norm.u(k, f[k]);
    if (anchor) return anchored(u, anchor_objective);
    switch (kind) {
      case Scalarization::kAchievement: {
        double worst = u[0] - position[0], sum = u[0];
        for (std::size_t k = 1; k < u.size(); ++k) {
          worst = std::max(worst, u[k] - position[k]);
          sum += u[k];
        }
        return worst + kAugmentation * sum;
      }
      case Scalarization::kWeightedSum: {
        double sum = weights[0] * u[0];
        for (std::size_t k = 1; k < u.size(); ++k) sum += weights[k] * u[k];
        return sum;
      }
      case Scalarization::kEpsilonConstraint:  // two objectives only (load_tuning_job)
        return u[0] + kAugmentation * u[1] +
               (native_epsilon ? 0.0 : kEpsilonPenalty * std::max(0.0, epsilon_gap(f)));
    }
    return u[0];
  }
  /// U_1 - epsilon: <= 0 when the epsilon bound holds.
  double epsilon_gap(const ObjectiveVector& f) const { return norm.u(1, f[1]) - (1.0 - t); }
};

/// The NLopt algorithm of the scalarised runs: the job's, or with a population algorithm its
/// local one (the gap runs after the population run).
SearchAlgorithm run_algorithm(const TuningJob& job) {
  return is_population(job.search.algorithm) ? job.search.local_algorithm : job.search.algorithm;
}

using EvaluationKey = std::pair<int, int>;
/// "The same point": the free gains' values at x, the doubles a simulation is built from and
/// that the checkpoint and results store (JSON numbers that read back to the same double).
/// Equal values give the same simulation, so an answer from the archive is exact.
using PointKey = std::vector<double>;

/// What the runs share: the job, the archive (under a lock), the replay cache, the stop
/// conditions, and the part of the archive every run of the current phase may look up.
struct Shared {
  const TuningJob* job = nullptr;
  const TuningOptions* options = nullptr;
  const EvaluateFunction* evaluate = nullptr;
  std::unique_ptr<Evaluator> points;  // x -> PointKey (no simulation)
  std::mutex lock;
  std::vector<Evaluation> archive;
  std::map<EvaluationKey, Evaluation> replay;
  int replayed = 0;
  /// The archive as it was when the current phase began, first (run, index) of each point.
  /// Read-only while the phase runs: a lookup cannot depend on which thread finished first.
  std::map<PointKey, Evaluation> frozen;
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
  std::atomic<bool> out_of_time{false};
  std::atomic<bool> callback_failed{false};
  std::string callback_error;

  bool must_stop() {
    if (options->cancel && options->cancel->load()) return true;
    if (callback_failed.load()) return true;
    if (std::chrono::steady_clock::now() >= deadline) {
      out_of_time = true;
      return true;
    }
    return false;
  }

  PointKey key(const std::vector<double>& x) const { return points->free_values_at(x); }

  /// Between phases: what every run of the next phase may look up (`sorted` in (run, index)
  /// order).
  void freeze(const std::vector<Evaluation>& sorted) {
    frozen.clear();
    for (const Evaluation& e : sorted) frozen.emplace(key(e.x), e);
  }
  const Evaluation* find_frozen(const PointKey& k) const {
    const auto it = frozen.find(k);
    return it == frozen.end() ? nullptr : &it->second;
  }

  /// The evaluation (run, index) at x: replayed if the checkpoint has it at the same x, else
  /// simulated and recorded. std::nullopt when the job must stop.
  std::optional<Evaluation> fetch(int run, int index, const std::vector<double>& x, int threads) {
    {
      std::lock_guard<std::mutex> guard(lock);
      const auto it = replay.find({run, index});
      if (it != replay.end() && it->second.x == x) {
        Evaluation e = it->second;
        archive.push_back(e);
        ++replayed;
        return e;
      }
    }
    if (must_stop()) return std::nullopt;
    std::optional<Evaluation> e = (*evaluate)(x, threads, options->cancel);
    if (!e) return std::nullopt;
    e->run = run;
    e->index = index;
    const std::size_t count = job->objectives.size();
    if (e->objectives.size() != count) {
      // An evaluation function that returns another number of objectives than the job has
      // cannot be compared with the rest: a failed evaluation, not a crash in a parallel loop.
      e->reason = fmt::format("the evaluation returned {} objectives, the job has {}",
                              e->objectives.size(), count);
      e->objectives.assign(count, NAN);
      e->feasible = false;
      e->status = "failed";
    }
    std::lock_guard<std::mutex> guard(lock);
    archive.push_back(*e);
    try {
      if (options->on_evaluation) options->on_evaluation(*e);
    } catch (const std::exception& ex) {
      if (!callback_failed.exchange(true)) callback_error = ex.what();
    }
    return e;
  }
};

/// A failed or infeasible evaluation's value: worse than every feasible value seen
/// (max(1, worst) + 1), plus the unfinished fraction of the simulated time and each relative
/// constraint violation (capped at 1), so a search is pulled towards gains that survive longer
/// and break constraints less. One rule for the scalarised runs and the population run.
double failure_penalty(const TuningJob& job, const Evaluation& e, double worst_feasible) {
  double penalty = std::max(1.0, worst_feasible) + 1.0 + (1.0 - e.completed_fraction);
  for (std::size_t j = 0; j < e.constraints.size() && j < job.constraints.size(); ++j) {
    const ConstraintSpec& c = job.constraints[j];
    const double scale = c.limit != 0.0 ? std::abs(c.limit) : 1.0;
    if (std::isfinite(e.constraints[j]))
      penalty += std::min(1.0, std::max(0.0, (e.constraints[j] - c.limit) / scale));
  }
  return penalty;
}

/// One search run: its subproblem, its own penalty memory and evaluation counter.
class RunDriver {
 public:
  RunDriver(Shared& shared, TuningRun& record, EvaluationKey& best, Subproblem subproblem,
            std::vector<double> start)
      : shared_(shared),
        record_(record),
        best_key_(best),
        sub_(std::move(subproblem)),
        start_(std::move(start)),
        algorithm_(run_algorithm(*shared.job)) {}

  void execute(int inner_threads) {
    inner_threads_ = inner_threads;
    const TuningJob& job = *shared_.job;
    SearchProblem p;
    p.algorithm = algorithm_;
    p.local_algorithm = job.search.local_algorithm;
    p.start = start_;
    p.max_evaluations = record_.budget - next_index_;  // less its shared design (prefetch)
    p.population = job.search.population;
    p.seed = job.seed + static_cast<std::uint64_t>(record_.id);
    p.objective = [this](const std::vector<double>& x) { return objective(x); };
    p.known = [this](const std::vector<double>& x) { return known(x); };
    p.max_answered = record_.budget;
    if (supports_constraints(p.algorithm)) {
      for (std::size_t j = 0; j < job.constraints.size(); ++j) {
        p.constraints.push_back(
            [this, j](const std::vector<double>& x) { return constraint(x, static_cast<int>(j)); });
      }
      if (sub_.native_epsilon) {
        p.constraints.push_back([this](const std::vector<double>& x) { return constraint(x, -1); });
      }
    }
    try {
      const SearchResult r = minimize(p);
      record_.message = r.message;
    } catch (const std::exception& e) {
      record_.message = fmt::format("not run: {}", e.what());
    }
    record_.evaluations = next_index_;
    record_.best_value = best_value_;
  }

  double best_value() const { return best_value_; }
  int id() const { return record_.id; }

  /// The points BOBYQA will ask for first: its initial interpolation set of 2n + 1 points,
  /// which depends only on the start and the box (Powell's PRELIM chooses them before any
  /// value is known). Empty for other algorithms, or when the run's budget does not exceed it.
  std::vector<std::vector<double>> initial_design() const {
    if (algorithm_ != SearchAlgorithm::kBobyqa) return {};
    const int size = 2 * static_cast<int>(start_.size()) + 1;
    if (record_.budget <= size) return {};
    std::vector<std::vector<double>> asked;
    SearchProblem probe;
    probe.algorithm = SearchAlgorithm::kBobyqa;
    probe.start = start_;
    probe.max_evaluations = size;
    probe.objective = [&asked](const std::vector<double>& x) -> std::optional<double> {
      asked.push_back(x);
      return 0.0;
    };
    minimize(probe);
    return asked;
  }
  /// The first `count` indices of this run were evaluated before it started (its share of the
  /// phase's initial designs).
  void set_prefetched(int count) {
    next_index_ = count;
    for (int i = 0; i < count; ++i) unclaimed_.insert(i);
  }

 private:
  /// A point this run may already know: an earlier phase's (Shared::frozen) or its own. Not
  /// a new archive entry; the search gets the value, penalised as if it were simulated now.
  std::optional<double> known(const std::vector<double>& x) {
    const PointKey k = shared_.key(x);
    const Evaluation* e = shared_.find_frozen(k);
    if (!e) {
      const auto it = own_.find(k);
      if (it != own_.end()) e = &it->second;
    }
    if (!e) return std::nullopt;
    // The first ask for a point of its own prefetched design is no saving: it was simulated
    // for this run.
    if (!(e->run == record_.id && unclaimed_.erase(e->index) > 0)) ++record_.answered;
    return value_of(*e, x);
  }

  std::optional<double> objective(const std::vector<double>& x) {
    const std::optional<Evaluation> e = shared_.fetch(record_.id, next_index_, x, inner_threads_);
    if (!e) return std::nullopt;
    own_.emplace(shared_.key(x), *e);
    ++next_index_;
    return value_of(*e, x);
  }

  double value_of(const Evaluation& e, const std::vector<double>& x) {
    last_ = e;
    last_x_ = x;
    const double v = scalarised(e);
    // With native constraints an infeasible point can score lower than every feasible one:
    // it is never the run's best.
    const bool native = supports_constraints(algorithm_);
    const bool admissible =
        !native ||
        ((e.feasible || e.status != "constraint") &&
         (!sub_.native_epsilon || !e.feasible || sub_.epsilon_gap(e.objectives) <= 1e-9));
    if (admissible && v < best_value_) {
      best_value_ = v;
      best_key_ = {e.run, e.index};
    }
    return v;
  }

  // Native constraints (ISRES, COBYLA) are evaluated right after the objective at the same
  // x; the evaluation is looked up, not repeated.
  double constraint(const std::vector<double>& x, int j) {
    if (!last_ || last_x_ != x) {
      if (!known(x) && !objective(x)) return 0.0;  // stopping: the value no longer matters
    }
    const Evaluation& e = *last_;
    const bool simulated = e.status == "feasible" || e.status == "constraint";
    if (!simulated) return 1.0 + (1.0 - e.completed_fraction);
    if (j < 0) return sub_.epsilon_gap(e.objectives);
    const ConstraintSpec& c = shared_.job->constraints[static_cast<std::size_t>(j)];
    const double scale = c.limit != 0.0 ? std::abs(c.limit) : 1.0;
    return (e.constraints[static_cast<std::size_t>(j)] - c.limit) / scale;
  }

  double scalarised(const Evaluation& e) {
    const bool native = supports_constraints(algorithm_);
    if (e.feasible || (native && e.status == "constraint")) {
      const double v = sub_.value(e.objectives);
      if (e.feasible) worst_feasible_ = std::max(worst_feasible_, v);
      return v;
    }
    return failure_penalty(*shared_.job, e, worst_feasible_);
  }

  Shared& shared_;
  TuningRun& record_;
  EvaluationKey& best_key_;  // (run, index) of its best point, possibly an earlier run's
  Subproblem sub_;
  std::vector<double> start_;
  SearchAlgorithm algorithm_;
  int inner_threads_ = 1;
  int next_index_ = 0;  // its simulations so far (answered points take no index)
  double worst_feasible_ = -std::numeric_limits<double>::infinity();
  double best_value_ = std::numeric_limits<double>::infinity();
  std::optional<Evaluation> last_;  // the evaluation last asked for, at last_x_
  std::vector<double> last_x_;
  std::map<PointKey, Evaluation> own_;  // its own simulations
  std::set<int> unclaimed_;             // indices of its prefetched design not yet asked for
};

void sort_archive(std::vector<Evaluation>& archive) {
  std::sort(archive.begin(), archive.end(), [](const Evaluation& a, const Evaluation& b) {
    return a.run != b.run ? a.run < b.run : a.index < b.index;
  });
}

/// The population run (nsga2, moead, nspso): one pagmo evolution of the whole front
/// (population_search.h) over the archive. Its fitness is the declared-scale objectives (log10
/// of a log objective), a failure's the penalty below in every objective. Points the archive
/// holds (the phase's frozen part and the run's own) are answered without a simulation; the
/// new points of a batch are numbered in batch order and simulated in parallel, so the
/// archive is the same on any thread count and replays by (run, index) on resume. The budget
/// is a hard cap: a batch that would exceed it stops the run.
class PopulationDriver {
 public:
  PopulationDriver(Shared& shared, TuningRun& record, int threads)
      : shared_(shared),
        record_(record),
        threads_(threads),
        worst_(shared.job->objectives.size(), -std::numeric_limits<double>::infinity()) {}

  /// `seeds`: the reference gains first, then the archive's best points; the rest of the
  /// initial population is drawn from the run's seed.
  void execute(const std::vector<std::vector<double>>& seeds) {
    const TuningJob& job = *shared_.job;
    const int size = job.search.population > 0
                         ? job.search.population
                         : automatic_population_size(job.search.algorithm, record_.budget);
    PopulationProblem p;
    p.algorithm = job.search.algorithm;
    p.objectives = job.objectives.size();
    p.seed = job.seed + static_cast<std::uint64_t>(record_.id);
    // More seeds than members: the reference and an even spread of the others (the front's
    // order), so both of its ends stay.
    const std::size_t members = static_cast<std::size_t>(size);
    for (std::size_t k = 0; k < std::min(seeds.size(), members); ++k) {
      const std::size_t i =
          seeds.size() <= members || k == 0
              ? k
              : 1 + (k - 1) * (seeds.size() - 2) / std::max<std::size_t>(1, members - 2);
      p.initial.push_back(seeds[i]);
    }
    const int drawn = size - static_cast<int>(p.initial.size());
    for (std::vector<double>& x :
         random_unit_points(p.seed, static_cast<std::size_t>(job.free_gains.size()), drawn))
      p.initial.push_back(std::move(x));
    // Generations from what the initial population leaves (its drawn members are new points;
    // the seeds are the archive's). Points answered on the way are left to the gap runs.
    p.generations = std::max(0, (record_.budget - drawn) / size);
    p.evaluate = [this](const std::vector<std::vector<double>>& points) { return batch(points); };
    const PopulationResult r = evolve_population(p);
    record_.evaluations = next_index_ + partial_;
    record_.message = r.message;
    if (budget_spent_ || record_.evaluations == record_.budget) record_.message = "MAXEVAL_REACHED";
    record_.role = fmt::format("population: {} x {} generations", size, p.generations);
  }

 private:
  std::optional<std::vector<ObjectiveVector>> batch(const std::vector<std::vector<double>>& xs) {
    struct Item {
      std::size_t slot;
      int index;
    };
    std::vector<const Evaluation*> found(xs.size(), nullptr);
    std::vector<Item> items;
    std::map<PointKey, std::size_t> pending;  // a point new in this batch -> its item
    std::vector<std::ptrdiff_t> copy_of(xs.size(), -1);
    for (std::size_t i = 0; i < xs.size(); ++i) {
      PointKey k = shared_.key(xs[i]);
      if (const Evaluation* e = shared_.find_frozen(k)) {
        found[i] = e;
      } else if (const auto it = own_.find(k); it != own_.end()) {
        found[i] = &it->second;
      } else if (const auto p = pending.find(k); p != pending.end()) {
        copy_of[i] = static_cast<std::ptrdiff_t>(p->second);
      } else {
        pending.emplace(std::move(k), items.size());
        items.push_back({i, next_index_ + static_cast<int>(items.size())});
      }
    }
    if (next_index_ + static_cast<int>(items.size()) > record_.budget) {
      budget_spent_ = true;
      return std::nullopt;
    }
    const int n = static_cast<int>(items.size());
    std::vector<std::optional<Evaluation>> fresh(items.size());
    if (n > 0) {
      const int outer = std::min(threads_, n);
      const int inner = std::max(1, threads_ / n);
#pragma omp parallel for schedule(dynamic, 1) num_threads(outer)
      for (int j = 0; j < n; ++j) {
        const Item& item = items[static_cast<std::size_t>(j)];
        fresh[static_cast<std::size_t>(j)] =
            shared_.fetch(record_.id, item.index, xs[item.slot], inner);
      }
    }
    // A stop (cancel, wall time) after part of the batch: the evaluated part stays in the
    // archive (a resume replays it), the run ends.
    if (std::any_of(fresh.begin(), fresh.end(), [](const auto& e) { return !e.has_value(); })) {
      partial_ = static_cast<int>(
          std::count_if(fresh.begin(), fresh.end(), [](const auto& e) { return e.has_value(); }));
      return std::nullopt;
    }
    next_index_ += n;
    std::vector<char> simulated(xs.size(), 0);
    for (std::size_t j = 0; j < items.size(); ++j) {
      const auto it = own_.emplace(shared_.key(xs[items[j].slot]), *fresh[j]).first;
      found[items[j].slot] = &it->second;
      simulated[items[j].slot] = 1;
    }
    std::vector<ObjectiveVector> fitness(xs.size());
    for (std::size_t i = 0; i < xs.size(); ++i) {
      // Answered: known before this batch, or a repeat of a point new in it.
      if (found[i] == nullptr) {
        found[i] = found[items[static_cast<std::size_t>(copy_of[i])].slot];
        ++record_.answered;
      } else if (!simulated[i]) {
        ++record_.answered;
      }
      fitness[i] = fitness_of(*found[i]);
    }
    return fitness;
  }

  /// Declared-scale objectives; a failure (or a log objective without a logarithm) gets the
  /// tuner's penalty in every objective: worse than every feasible value the run has seen
  /// (max(1, worst) + 1), plus the unfinished fraction and the relative constraint violations
  /// (each capped at 1), as the scalarised runs' penalty.
  ObjectiveVector fitness_of(const Evaluation& e) {
    const TuningJob& job = *shared_.job;
    const std::size_t count = job.objectives.size();
    ObjectiveVector f(count, NAN);
    bool finite = e.feasible;
    for (std::size_t k = 0; k < count && finite; ++k) {
      f[k] = declared_scale(job.objectives[k], e.objectives[k]);
      finite = std::isfinite(f[k]);
    }
    if (finite) {
      for (std::size_t k = 0; k < count; ++k) worst_[k] = std::max(worst_[k], f[k]);
      return f;
    }
    for (std::size_t k = 0; k < count; ++k) f[k] = failure_penalty(job, e, worst_[k]);
    return f;
  }

  Shared& shared_;
  TuningRun& record_;
  int threads_;
  int next_index_ = 0;  // its simulations so far
  int partial_ = 0;     // simulations of a batch cut short by a stop
  bool budget_spent_ = false;
  ObjectiveVector worst_;               // per objective: the worst feasible value seen
  std::map<PointKey, Evaluation> own_;  // its own simulations
};

/// Phase-1 normalisation: relative to the reference gains' objectives (raw units if the
/// reference is infeasible).
Normalisation reference_normalisation(const TuningJob& job, const Evaluation& reference) {
  Normalisation n(job.objectives.size());
  for (std::size_t k = 0; k < n.size(); ++k) {
    n.log[k] = job.objectives[k].log_scale;
    if (reference.feasible && reference.objectives[k] > 0.0) {
      n.lo[k] = n.g(k, reference.objectives[k]);
      n.span[k] = n.log[k] ? 1.0 : reference.objectives[k];
    } else {
      n.lo[k] = 0.0;
      n.span[k] = 1.0;
    }
  }
  return n;
}

/// Phase-2 normalisation: ideal = the archive's best of each objective (0), nadir = the worst
/// of each objective at the other anchors' optima (1; two objectives: the other anchor's). The
/// anchors' optima, not the front's extremes: a point better by 1e-17 in one objective and far
/// worse in the other is non-dominated, and would stretch the nadir; the anchors' augmented
/// objectives rule it out.
Normalisation front_normalisation(const TuningJob& job, const std::vector<Evaluation>& archive,
                                  const Normalisation& phase1) {
  Normalisation n = phase1;
  const std::size_t count = phase1.size();
  std::vector<const Evaluation*> anchor(count, nullptr);
  std::vector<double> best(count, std::numeric_limits<double>::infinity());
  std::vector<double> ideal(count, std::numeric_limits<double>::infinity());
  std::vector<double> u(count);
  for (const Evaluation& e : archive) {
    if (!e.feasible) continue;
    for (std::size_t k = 0; k < count; ++k) u[k] = phase1.u(k, e.objectives[k]);
    for (std::size_t a = 0; a < count; ++a) {
      const double v = anchored(u, a);
      if (v < best[a]) {
        best[a] = v;
        anchor[a] = &e;
      }
      ideal[a] = std::min(ideal[a], phase1.g(a, e.objectives[a]));
    }
  }
  if (std::find(anchor.begin(), anchor.end(), nullptr) != anchor.end()) return n;
  for (std::size_t k = 0; k < count; ++k) {
    n.log[k] = job.objectives[k].log_scale;
    double nadir = -std::numeric_limits<double>::infinity();
    for (std::size_t a = 0; a < count; ++a) {
      if (a != k) nadir = std::max(nadir, n.g(k, anchor[a]->objectives[k]));
    }
    // Three objectives: the anchors' optima can all sit at objective k's best (on DTLZ2 each
    // anchor ties between two corners, and the ones found may all have f_k = 0); the span
    // would collapse and every subproblem chase objective k alone. Then the nadir is the
    // worst feasible value of k in the archive (the front's worst can be as close to the best).
    if (count > 2 && !(nadir > ideal[k])) {
      for (const Evaluation& e : archive) {
        if (e.feasible) nadir = std::max(nadir, n.g(k, e.objectives[k]));
      }
    }
    n.lo[k] = ideal[k];
    n.span[k] = nadir > ideal[k] ? nadir - ideal[k]
                                 : (n.log[k] ? 1.0 : std::max(std::abs(ideal[k]), 1e-12));
  }
  return n;
}

/// The subproblem position t whose optimum lies towards the midpoint m of a gap of the front
/// (normalised objectives u): achievement points at (t, 1 - t) from the ideal, so a front point
/// u is reached at t = (u0 - u1 + 1) / 2; a weighted sum touches the front where its weights
/// match the gap's slope; an epsilon bound 1 - t = m1 cuts the front at the midpoint's U_1.
double gap_position(Scalarization kind, const std::array<double, 2>& a,
                    const std::array<double, 2>& b) {
  const std::array<double, 2> m{0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])};
  double t = 0.5;
  switch (kind) {
    case Scalarization::kAchievement:
      t = 0.5 * (m[0] - m[1] + 1.0);
      break;
    case Scalarization::kWeightedSum: {
      const double d0 = std::abs(b[0] - a[0]), d1 = std::abs(b[1] - a[1]);
      t = d0 + d1 > 0.0 ? d0 / (d0 + d1) : 0.5;
      break;
    }
    case Scalarization::kEpsilonConstraint:
      t = 1.0 - m[1];
      break;
  }
  return std::clamp(t, 0.0, 1.0);
}

/// The largest gaps between neighbours of the feasible front of `archive`, in the phase-2
/// normalised objectives: at most `count`, each as the subproblem position aimed at it, largest
/// first (ties in front order, so the choice is reproducible).
std::vector<double> gap_positions(const std::vector<Evaluation>& archive, const Normalisation& norm,
                                  Scalarization kind, int count) {
  std::vector<ObjectiveVector> points;
  for (const Evaluation& e : archive)
    points.push_back(e.feasible ? e.objectives : ObjectiveVector(2, NAN));
  const std::vector<int> front = non_dominated(points);  // ascending in objective 0
  struct Gap {
    double length, t;
  };
  std::vector<Gap> gaps;
  for (std::size_t i = 0; i + 1 < front.size(); ++i) {
    const ObjectiveVector& fa = points[static_cast<std::size_t>(front[i])];
    const ObjectiveVector& fb = points[static_cast<std::size_t>(front[i + 1])];
    const std::array<double, 2> a{norm.u(0, fa[0]), norm.u(1, fa[1])},
        b{norm.u(0, fb[0]), norm.u(1, fb[1])};
    const double length = std::hypot(b[0] - a[0], b[1] - a[1]);
    if (std::isfinite(length) && length > 0.0) gaps.push_back({length, gap_position(kind, a, b)});
  }
  std::stable_sort(gaps.begin(), gaps.end(),
                   [](const Gap& x, const Gap& y) { return x.length > y.length; });
  // Two gaps can ask for the same t (weighted sums see only a gap's slope; epsilon bounds
  // clamp): the run would be the same run twice.
  std::vector<double> t;
  for (const Gap& g : gaps) {
    if (static_cast<int>(t.size()) >= count) break;
    const bool repeated =
        std::any_of(t.begin(), t.end(), [&](double u) { return std::abs(u - g.t) < 1e-9; });
    if (!repeated) t.push_back(g.t);
  }
  return t;
}

/// Three objectives: the positions of phase 2, the regular grid r = (i, j, h - i - j) / h on
/// the triangle, vertices included, for the largest h >= 1 whose (h + 1)(h + 2) / 2 points are
/// at most `points`; none when `points` < 3.
std::vector<std::vector<double>> simplex_grid(int points) {
  int h = 0;
  while ((h + 2) * (h + 3) / 2 <= points) ++h;
  std::vector<std::vector<double>> grid;
  if (h == 0) return grid;
  const double d = static_cast<double>(h);
  for (int i = h; i >= 0; --i) {
    for (int j = h - i; j >= 0; --j) grid.push_back({i / d, j / d, (h - i - j) / d});
  }
  return grid;
}

/// Three objectives: positions aimed at the largest gaps of the feasible front of `archive`,
/// in the phase-2 normalised objectives u. A gap is a front point and its nearest front
/// neighbour, as long as the distance between them; the largest first (ties in front order).
/// The run aims at the pair's midpoint m: achievement moves along the diagonal from its
/// position r, so r = m + (1 - sum m) / 3 (m moved onto the plane sum r = 1 along the
/// diagonal), negative coordinates set to 0 and r scaled back to sum 1. At most `count`, none
/// repeated.
std::vector<std::vector<double>> gap_positions_3d(const std::vector<Evaluation>& archive,
                                                  const Normalisation& norm, int count) {
  const std::size_t n = norm.size();
  std::vector<ObjectiveVector> points;
  for (const Evaluation& e : archive)
    points.push_back(e.feasible ? e.objectives : ObjectiveVector(n, NAN));
  std::vector<std::vector<double>> u;
  for (const int i : non_dominated(points)) {
    std::vector<double> v(n);
    for (std::size_t k = 0; k < n; ++k) v[k] = norm.u(k, points[static_cast<std::size_t>(i)][k]);
    if (std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) u.push_back(v);
  }
  struct Gap {
    double length;
    std::vector<double> r;
  };
  std::vector<Gap> gaps;
  for (std::size_t i = 0; i < u.size(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    std::size_t j_best = i;
    for (std::size_t j = 0; j < u.size(); ++j) {
      if (j == i) continue;
      double d = 0.0;
      for (std::size_t k = 0; k < n; ++k) d += (u[i][k] - u[j][k]) * (u[i][k] - u[j][k]);
      if (d < nearest) {
        nearest = d;
        j_best = j;
      }
    }
    if (j_best == i || !(nearest > 0.0)) continue;
    std::vector<double> r(n);
    double sum_m = 0.0;
    for (std::size_t k = 0; k < n; ++k) sum_m += 0.5 * (u[i][k] + u[j_best][k]);
    double sum_r = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      r[k] = std::max(0.0, 0.5 * (u[i][k] + u[j_best][k]) + (1.0 - sum_m) / static_cast<double>(n));
      sum_r += r[k];
    }
    if (!(sum_r > 0.0)) continue;
    for (double& v : r) v /= sum_r;
    gaps.push_back({std::sqrt(nearest), r});
  }
  std::stable_sort(gaps.begin(), gaps.end(),
                   [](const Gap& x, const Gap& y) { return x.length > y.length; });
  // A point and its nearest neighbour are often each other's: the same gap twice.
  std::vector<std::vector<double>> positions;
  for (const Gap& g : gaps) {
    if (static_cast<int>(positions.size()) >= count) break;
    const bool repeated = std::any_of(positions.begin(), positions.end(), [&](const auto& p) {
      double d = 0.0;
      for (std::size_t k = 0; k < n; ++k) d += std::abs(p[k] - g.r[k]);
      return d < 1e-9;
    });
    if (!repeated) positions.push_back(g.r);
  }
  return positions;
}

std::vector<int> split_budget(int total, int runs) {
  std::vector<int> b(static_cast<std::size_t>(runs), total / runs);
  for (int i = 0; i < total % runs; ++i) ++b[static_cast<std::size_t>(i)];
  for (int& v : b) v = std::max(v, 1);
  return b;
}

}  // namespace

void summarise_front(const TuningJob& job, TuningResult& r) {
  const std::size_t n = job.objectives.size();
  std::vector<ObjectiveVector> points, scaled;  // objective units; declared scale
  std::vector<bool> feasible;
  r.reference = -1;
  for (std::size_t i = 0; i < r.archive.size(); ++i) {
    const Evaluation& e = r.archive[i];
    points.push_back(e.feasible ? e.objectives : ObjectiveVector(n, NAN));
    ObjectiveVector s(n);
    for (std::size_t k = 0; k < n; ++k) s[k] = declared_scale(job.objectives[k], points.back()[k]);
    scaled.push_back(s);
    feasible.push_back(e.feasible);
    if (e.run == 0 && e.index == 0) r.reference = static_cast<int>(i);
  }
  r.front = non_dominated(points);
  // Reference point: the job's, else the reference gains' objectives moved out by the factor,
  // else the worst feasible value of each objective moved out by it.
  r.reference_point.assign(n, 0.0);
  r.scaled_reference_point.assign(n, 0.0);
  if (job.reference_point) {
    r.reference_point = *job.reference_point;
    for (std::size_t k = 0; k < n; ++k)
      r.scaled_reference_point[k] = declared_scale(job.objectives[k], r.reference_point[k]);
  } else {
    ObjectiveVector base(n, -std::numeric_limits<double>::infinity());
    if (r.reference >= 0 && r.archive[static_cast<std::size_t>(r.reference)].feasible) {
      base = r.archive[static_cast<std::size_t>(r.reference)].objectives;
    } else {
      for (std::size_t i = 0; i < points.size(); ++i) {
        if (!feasible[i]) continue;
        for (std::size_t k = 0; k < n; ++k) base[k] = std::max(base[k], points[i][k]);
      }
    }
    if (std::isfinite(base[0])) {
      for (std::size_t k = 0; k < n; ++k) {
        // f + (factor - 1) |f|: factor x f for positive objectives, still beyond f for
        // negative ones (energy excess can be below zero). In the declared scale, a log
        // objective's reference is log10 f + log10 factor (factor x f in objective units).
        const double f = base[k];
        r.reference_point[k] = f + (job.reference_point_factor - 1.0) * std::abs(f);
        r.scaled_reference_point[k] =
            job.objectives[k].log_scale
                ? declared_scale(job.objectives[k], f) + std::log10(job.reference_point_factor)
                : r.reference_point[k];
      }
    }
  }
  r.hypervolume = hypervolume(scaled, r.scaled_reference_point);
  r.hypervolume_raw = hypervolume(points, r.reference_point);
  r.hypervolume_history = hypervolume_history(scaled, feasible, r.scaled_reference_point);
  // The knee in the declared scale, among the front points that have one (a log objective's
  // value <= 0 has none).
  std::vector<int> scaled_front;
  for (const int i : r.front) {
    const ObjectiveVector& s = scaled[static_cast<std::size_t>(i)];
    if (std::all_of(s.begin(), s.end(), [](double v) { return std::isfinite(v); }))
      scaled_front.push_back(i);
  }
  r.knee = knee_point(scaled, scaled_front);
  // Each objective's best on the front, the first in front order on a tie (two objectives:
  // the front's two ends).
  r.best_of.assign(n, -1);
  r.ideal.assign(n, NAN);
  r.nadir.assign(n, NAN);
  for (std::size_t k = 0; k < n && !r.front.empty(); ++k) {
    r.ideal[k] = std::numeric_limits<double>::infinity();
    r.nadir[k] = -std::numeric_limits<double>::infinity();
    for (const int i : r.front) {
      const double v = points[static_cast<std::size_t>(i)][k];
      if (v < r.ideal[k]) {
        r.ideal[k] = v;
        r.best_of[k] = i;
      }
      r.nadir[k] = std::max(r.nadir[k], v);
    }
  }
  r.most_accurate = r.best_of[0];
  r.most_frugal = r.best_of[1];
}

TuningResult run_tuning(const TuningJob& job, const TuningOptions& options) {
  const Evaluator evaluator(job);
  const EvaluateFunction evaluate = [&evaluator](const std::vector<double>& x, int threads,
                                                 const std::atomic<bool>* cancel) {
    return evaluator.evaluate(x, threads, cancel);
  };
  return run_tuning(job, evaluate, options);
}

TuningResult run_tuning(const TuningJob& job, const EvaluateFunction& evaluate,
                        const TuningOptions& options) {
  const auto start_time = std::chrono::steady_clock::now();
  if (job.free_gains.size() < 1) throw std::invalid_argument("tuning: no free gains");
  const std::size_t objectives = job.objectives.size();
  if (objectives < kMinObjectives || objectives > kMaxObjectives)
    throw std::invalid_argument("tuning: 2 or 3 objectives");
  if (objectives != 2 && job.search.scalarization == Scalarization::kEpsilonConstraint)
    throw std::invalid_argument("tuning: epsilon_constraint needs two objectives");
  Shared shared;
  shared.job = &job;
  shared.options = &options;
  shared.evaluate = &evaluate;
  shared.points = std::make_unique<Evaluator>(job);
  std::vector<double> reference_x(static_cast<std::size_t>(job.free_gains.size()));
  for (int i = 0; i < job.free_gains.size(); ++i)
    reference_x[static_cast<std::size_t>(i)] = job.free_gains.normalized(i);
  for (const Evaluation& e : options.resumed) shared.replay[{e.run, e.index}] = e;
  if (job.budget.wall_time_s > 0.0) {
    shared.deadline = start_time + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                       std::chrono::duration<double>(job.budget.wall_time_s));
  }
  const int threads = std::max(1, options.threads);
  TuningResult result;
  std::vector<EvaluationKey> best_keys;  // per run: its best point's (run, index)

  // Run 0: the reference gains, the set's scenarios in parallel.
  result.runs.push_back(TuningRun{0, "reference", 0.0, "none", 1, 0, 0, 0.0, -1, "", {}});
  best_keys.push_back({0, 0});
  const std::optional<Evaluation> reference = shared.fetch(0, 0, reference_x, threads);
  result.runs[0].evaluations = reference ? 1 : 0;
  result.runs[0].message = reference ? "evaluated" : "stopped";

  // BOBYQA runs of one phase that share a start (both anchors start at the reference) would
  // each simulate the same initial design without seeing the other's. The phase's designs are
  // evaluated first, each new point once, as an evaluation of the first run (in id order)
  // whose design holds it; then every run finds them in the archive. All of it follows from
  // the starts, so it is the same on any thread count and on resume.
  auto prefetch_designs = [&](std::vector<std::unique_ptr<RunDriver>>& drivers) {
    struct Item {
      int run, index;
      std::vector<double> x;
    };
    std::vector<Item> items;
    std::set<PointKey> planned;
    for (const std::unique_ptr<RunDriver>& d : drivers) {
      int count = 0;
      for (const std::vector<double>& x : d->initial_design()) {
        PointKey k = shared.key(x);
        if (shared.find_frozen(k) || !planned.insert(std::move(k)).second) continue;
        items.push_back({d->id(), count++, x});
      }
      d->set_prefetched(count);
    }
    if (items.empty()) return;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (int i = 0; i < static_cast<int>(items.size()); ++i) {
      const Item& item = items[static_cast<std::size_t>(i)];
      shared.fetch(item.run, item.index, item.x, 1);
    }
    std::vector<Evaluation> sorted;
    {
      std::lock_guard<std::mutex> guard(shared.lock);
      sorted = shared.archive;
    }
    sort_archive(sorted);
    shared.freeze(sorted);
  };

  auto run_phase = [&](std::vector<std::unique_ptr<RunDriver>>& drivers) {
    prefetch_designs(drivers);
    const int n = static_cast<int>(drivers.size());
    const int outer = std::min(threads, n);
    const int inner = std::max(1, threads / n);
#pragma omp parallel for schedule(dynamic, 1) num_threads(outer)
    for (int i = 0; i < n; ++i) drivers[static_cast<std::size_t>(i)]->execute(inner);
  };

  if (reference && !shared.must_stop()) {
    const Normalisation phase1 = reference_normalisation(job, *reference);
    // Three objectives: the anchors and the grid on the triangle (simplex_grid).
    const std::vector<std::vector<double>> grid = objectives == 2
                                                      ? std::vector<std::vector<double>>{}
                                                      : simplex_grid(job.search.front_points - 3);
    const int runs = job.search.algorithm == SearchAlgorithm::kRandom ? 1
                     : objectives == 2 ? std::max(2, job.search.front_points)
                                       : 3 + static_cast<int>(grid.size());
    const std::vector<int> budgets = split_budget(job.budget.evaluations, runs);
    shared.freeze({*reference});
    if (job.search.algorithm == SearchAlgorithm::kRandom) {
      // Independent samples: evaluated in parallel, numbered in draw order. A sample may only
      // repeat the reference gains (a draw of the other samples is not fixed yet).
      TuningRun run{1,  "random",          0.0, "random", job.budget.evaluations, 0, 0, 0.0,
                    -1, "MAXEVAL_REACHED", {}};
      const auto points = random_unit_points(
          job.seed + 1, static_cast<std::size_t>(job.free_gains.size()), job.budget.evaluations);
      std::atomic<int> done{0}, answered{0};
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
      for (int k = 0; k < static_cast<int>(points.size()); ++k) {
        const std::vector<double>& x = points[static_cast<std::size_t>(k)];
        if (shared.find_frozen(shared.key(x))) {
          ++answered;
        } else if (shared.fetch(1, k, x, 1)) {
          ++done;
        }
      }
      run.evaluations = done.load();
      run.answered = answered.load();
      if (run.evaluations + run.answered < job.budget.evaluations) run.message = "FORCED_STOP";
      result.runs.push_back(run);
      best_keys.push_back({-1, -1});
    } else {
      const bool population = is_population(job.search.algorithm);
      // A population run on part of the budget starts after the anchors (local_algorithm), so
      // that its first population holds the front's two ends; each anchor gets a share of the
      // rest as large as the gap runs'.
      const int population_evaluations = population_budget(job.search, job.budget.evaluations);
      const bool anchored = population && population_evaluations < job.budget.evaluations;
      const std::vector<int> anchor_budgets =
          anchored ? split_budget(job.budget.evaluations - population_evaluations,
                                  static_cast<int>(objectives) + 1)
                   : budgets;
      std::vector<std::unique_ptr<RunDriver>> drivers;
      for (std::size_t a = 0; a < objectives && (!population || anchored); ++a) {
        const int id = static_cast<int>(a) + 1;
        result.runs.push_back(TuningRun{id,
                                        fmt::format("anchor {}", a),
                                        a == 0 ? 0.0 : 1.0,
                                        to_string(run_algorithm(job)),
                                        anchor_budgets[a],
                                        0,
                                        0,
                                        0.0,
                                        -1,
                                        "",
                                        {}});
      }
      best_keys.resize(result.runs.size(), {-1, -1});
      for (std::size_t a = 0; a < objectives && (!population || anchored); ++a) {
        Subproblem sub;
        sub.anchor = true;
        sub.anchor_objective = a;
        sub.t = a == 0 ? 0.0 : 1.0;
        sub.norm = phase1;
        drivers.push_back(std::make_unique<RunDriver>(shared, result.runs[a + 1], best_keys[a + 1],
                                                      sub, reference_x));
      }
      if (!population || anchored) run_phase(drivers);
      drivers.clear();  // they refer into result.runs, which grows below

      // Scalarised runs at positions on the simplex (two objectives: t, for r = (t, 1 - t)),
      // warm-started from the archive point best for each, in parallel; `role` names them.
      std::vector<Evaluation> so_far;
      Normalisation phase2 = phase1;
      const auto snapshot = [&] {
        std::lock_guard<std::mutex> guard(shared.lock);
        so_far = shared.archive;
        sort_archive(so_far);
        shared.freeze(so_far);  // every run of the next phase may look these up
      };
      const auto simplex_position = [&](double t) { return std::vector<double>{t, 1.0 - t}; };
      const auto scalarised_runs = [&](const std::vector<std::vector<double>>& positions,
                                       const std::vector<int>& run_budgets,
                                       const std::string& role) {
        std::vector<std::unique_ptr<RunDriver>> drivers_here;
        const std::size_t first = result.runs.size();
        const auto& names = scalarization_names();
        for (std::size_t k = 0; k < positions.size(); ++k) {
          const std::vector<double>& r = positions[k];
          const std::string where = r.size() == 2 ? fmt::format("t={:.3g}", r[0])
                                                  : fmt::format("r=({:.3g})", fmt::join(r, ", "));
          TuningRun run{
              static_cast<int>(first + k),
              fmt::format("{}{} {}", role,
                          names[static_cast<std::size_t>(job.search.scalarization)], where),
              r.size() == 2 ? r[0] : 0.0,
              to_string(run_algorithm(job)),
              run_budgets[k],
              0,
              0,
              0.0,
              -1,
              "",
              r};
          result.runs.push_back(run);
        }
        best_keys.resize(result.runs.size(), {-1, -1});
        for (std::size_t k = 0; k < positions.size(); ++k) {
          Subproblem sub;
          sub.kind = job.search.scalarization;
          sub.t = positions[k][0];
          sub.place(positions[k]);
          sub.norm = phase2;
          sub.native_epsilon = sub.kind == Scalarization::kEpsilonConstraint &&
                               supports_constraints(run_algorithm(job));
          // Warm start: the archive point best for this subproblem.
          std::vector<double> x0 = reference_x;
          double best = std::numeric_limits<double>::infinity();
          for (const Evaluation& e : so_far) {
            if (!e.feasible) continue;
            const double v =
                sub.value(e.objectives) +
                (sub.native_epsilon ? kEpsilonPenalty * std::max(0.0, sub.epsilon_gap(e.objectives))
                                    : 0.0);
            if (v < best) {
              best = v;
              x0 = e.x;
            }
          }
          drivers_here.push_back(std::make_unique<RunDriver>(shared, result.runs[first + k],
                                                             best_keys[first + k], sub, x0));
        }
        run_phase(drivers_here);
      };

      if (population) {
        // One population run over the whole budget (the reference excluded), seeded with the
        // reference gains and the archive's front (on a fresh job: the reference alone).
        result.runs.push_back(TuningRun{static_cast<int>(result.runs.size()),
                                        "population",
                                        0.0,
                                        to_string(job.search.algorithm),
                                        population_budget(job.search, job.budget.evaluations),
                                        0,
                                        0,
                                        0.0,
                                        -1,
                                        "",
                                        {}});
        best_keys.push_back({-1, -1});
        snapshot();
        std::vector<std::vector<double>> seeds{reference_x};
        std::vector<ObjectiveVector> points;
        for (const Evaluation& e : so_far)
          points.push_back(e.feasible ? e.objectives : ObjectiveVector(objectives, NAN));
        for (const int i : non_dominated(points)) {
          const std::vector<double>& x = so_far[static_cast<std::size_t>(i)].x;
          if (shared.key(x) != shared.key(reference_x)) seeds.push_back(x);
        }
        PopulationDriver(shared, result.runs.back(), threads).execute(seeds);
      }

      if (!population && !shared.must_stop() && runs > static_cast<int>(objectives)) {
        snapshot();
        phase2 = front_normalisation(job, so_far, phase1);
        std::vector<std::vector<double>> positions = grid;
        for (int k = 1; objectives == 2 && k < runs - 1; ++k)
          positions.push_back(
              simplex_position(static_cast<double>(k) / static_cast<double>(runs - 1)));
        scalarised_runs(positions,
                        std::vector<int>(budgets.begin() + static_cast<std::ptrdiff_t>(objectives),
                                         budgets.end()),
                        "");
      }

      // Gap runs: what the runs left unused (local searches that converged early), in rounds
      // aimed at the largest gaps of the front so far. Each round's positions and budgets follow
      // from the archive of the rounds before, so a job stays reproducible and resumable.
      const int dimension = static_cast<int>(job.free_gains.size());
      const int minimum_run = 2 * dimension + 2;  // BOBYQA's interpolation set and a step
      const int anchors = static_cast<int>(objectives);
      for (int round = 1; job.search.reuse_budget && round <= kGapRounds && !shared.must_stop();
           ++round) {
        int used = 0;
        for (std::size_t i = 1; i < result.runs.size(); ++i) used += result.runs[i].evaluations;
        const int left = job.budget.evaluations - used;
        const int count = std::min(std::max(1, runs - anchors), left / minimum_run);
        if (count < 1) break;
        snapshot();
        if (runs <= anchors || population) phase2 = front_normalisation(job, so_far, phase1);
        std::vector<std::vector<double>> positions;
        if (objectives == 2) {
          for (const double t : gap_positions(so_far, phase2, job.search.scalarization, count))
            positions.push_back(simplex_position(t));
        } else {
          positions = gap_positions_3d(so_far, phase2, count);
        }
        if (positions.empty()) break;
        scalarised_runs(positions, split_budget(left, static_cast<int>(positions.size())),
                        fmt::format("gap {}: ", round));
        int after = 0;
        for (std::size_t i = 1; i < result.runs.size(); ++i) after += result.runs[i].evaluations;
        if (after == used) break;  // the round found nothing to do
      }
    }
  }
  if (shared.callback_failed.load()) throw std::runtime_error(shared.callback_error);

  result.archive = std::move(shared.archive);
  sort_archive(result.archive);
  result.replayed = shared.replayed;
  for (const TuningRun& run : result.runs) result.archive_hits += run.answered;
  result.wall_time_exhausted = shared.out_of_time.load();
  result.complete = !(options.cancel && options.cancel->load());
  summarise_front(job, result);
  // Each run's best point ((run, index), an earlier run's when it was answered) as an archive
  // index.
  for (TuningRun& run : result.runs) {
    const EvaluationKey best = best_keys[static_cast<std::size_t>(run.id)];
    run.best_evaluation = -1;
    for (std::size_t i = 0; i < result.archive.size() && best.first >= 0; ++i) {
      if (result.archive[i].run == best.first && result.archive[i].index == best.second)
        run.best_evaluation = static_cast<int>(i);
    }
  }
  result.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return result;
}

}  // namespace feedtune
