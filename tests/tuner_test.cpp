// The tuner's mathematics: Pareto sets and hypervolume against hand-computed answers, the
// NLopt adapter on problems with known minima, and the driver on a two-objective benchmark
// with a known front (ZDT1), including determinism, failures and interrupt-and-resume, and
// the archive answering repeated points without simulating them.

#include "pareto.h"
#include "population_search.h"
#include "search.h"
#include "tuner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>

namespace feedtune {
namespace {

TEST(Pareto, NonDominatedSetOfAKnownCloud) {
  const std::vector<ObjectivePair> p = {{1, 3}, {2, 2}, {3, 1}, {2, 3}, {3, 3}, {1, 3}, {0.5, NAN}, {4, 0.5}};
  const std::vector<int> front = non_dominated(p);
  // (2,3) and (3,3) are dominated, the second (1,3) duplicates the first, NaN is ignored.
  EXPECT_EQ(front, (std::vector<int>{0, 1, 2, 7}));
  EXPECT_TRUE(dominates({1, 1}, {1, 2}));
  EXPECT_FALSE(dominates({1, 2}, {1, 2}));
  EXPECT_FALSE(dominates({0, 3}, {1, 2}));
}

TEST(Pareto, HypervolumeOfAStaircase) {
  // Strips: (2-1)(4-3) + (3-2)(4-2) + (4-3)(4-1) = 6; a point outside the box adds nothing.
  EXPECT_DOUBLE_EQ(hypervolume({{1, 3}, {2, 2}, {3, 1}, {5, 0}}, {4, 4}), 6.0);
  EXPECT_DOUBLE_EQ(hypervolume({}, {4, 4}), 0.0);
  EXPECT_DOUBLE_EQ(hypervolume({{2, 2}, {2.5, 2.5}}, {4, 4}), 4.0);
}

TEST(Pareto, HypervolumeAgreesWithMonteCarlo) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ObjectivePair> points;
  for (int i = 0; i < 40; ++i) points.push_back({u(rng), u(rng)});
  const ObjectivePair ref{1.0, 1.0};
  int inside = 0;
  const int samples = 400000;
  for (int s = 0; s < samples; ++s) {
    const ObjectivePair q{u(rng), u(rng)};
    for (const ObjectivePair& p : points) {
      if (p[0] <= q[0] && p[1] <= q[1]) {
        ++inside;
        break;
      }
    }
  }
  const double mc = static_cast<double>(inside) / samples;
  EXPECT_NEAR(hypervolume(points, ref), mc, 4.0 * std::sqrt(mc * (1 - mc) / samples));
}

TEST(Pareto, HistoryIsMonotoneAndEndsAtTheTotal) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ObjectivePair> points;
  for (int i = 0; i < 200; ++i) points.push_back({u(rng), u(rng)});
  const std::vector<double> h = hypervolume_history(points, {}, {1.0, 1.0});
  ASSERT_EQ(h.size(), points.size());
  for (std::size_t i = 1; i < h.size(); ++i) EXPECT_GE(h[i], h[i - 1]);
  EXPECT_NEAR(h.back(), hypervolume(points, {1.0, 1.0}), 1e-12);
}

TEST(Pareto, KneeOfAnLShapedFront) {
  // Extremes (0, 10) and (10, 0); (1, 1) bulges furthest towards the origin.
  const std::vector<ObjectivePair> p = {{0, 10}, {1, 1}, {5, 0.5}, {10, 0}};
  EXPECT_EQ(knee_point(p, non_dominated(p)), 1);
  EXPECT_EQ(knee_point(p, {}), -1);
}

// A shifted sphere: minimum 0 at (0.3, 0.7, 0.2).
std::optional<double> sphere(const std::vector<double>& x) {
  if (x.size() != 3) throw std::invalid_argument("sphere: three coordinates");
  const double c[3] = {0.3, 0.7, 0.2};
  double f = 0.0;
  for (std::size_t i = 0; i < 3; ++i) f += (x[i] - c[i]) * (x[i] - c[i]);
  return f;
}

TEST(Search, EveryAlgorithmFindsTheMinimumOfASphere) {
  for (const std::string& name : search_algorithm_names()) {
    if (name == "random" || is_population(search_algorithm_from_name(name))) continue;
    SearchProblem p;
    p.algorithm = search_algorithm_from_name(name);
    p.start = {0.9, 0.1, 0.9};
    p.max_evaluations = 3000;
    p.seed = 11;
    p.objective = sphere;
    const SearchResult r = minimize(p);
    // Local methods converge on a convex bowl; the evolutionary ones get close.
    const double tolerance = is_global(p.algorithm) ? 1e-3 : 1e-8;
    EXPECT_LT(r.best_value, tolerance) << name << ": " << r.message;
    EXPECT_LE(r.evaluations, p.max_evaluations) << name;
    EXPECT_GT(r.evaluations, 0) << name;
  }
}

TEST(Search, ConstraintsAreHonouredNatively) {
  // min x0 + x1 subject to x0 >= 0.6 and x1 >= 0.3, as g <= 0: optimum 0.9.
  for (const char* name : {"cobyla", "isres"}) {
    SearchProblem p;
    p.algorithm = search_algorithm_from_name(name);
    p.start = {0.9, 0.9};
    p.max_evaluations = 4000;
    p.objective = [](const std::vector<double>& x) -> std::optional<double> { return x[0] + x[1]; };
    p.constraints = {[](const std::vector<double>& x) { return 0.6 - x[0]; },
                     [](const std::vector<double>& x) { return 0.3 - x[1]; }};
    const SearchResult r = minimize(p);
    // COBYLA converges; ISRES (evolutionary) gets within a few hundredths at this budget.
    EXPECT_NEAR(r.best_x[0] + r.best_x[1], 0.9, p.algorithm == SearchAlgorithm::kCobyla ? 1e-4 : 3e-2) << name << ": " << r.message;
    EXPECT_GE(r.best_x[0], 0.6 - 1e-3) << name;
    EXPECT_GE(r.best_x[1], 0.3 - 1e-3) << name;
  }
}

TEST(Search, ObjectiveErrorsAndStopsNeverEscape) {
  SearchProblem p;
  p.algorithm = SearchAlgorithm::kBobyqa;
  p.start = {0.5, 0.5, 0.5};
  p.max_evaluations = 100;
  int calls = 0;
  p.objective = [&](const std::vector<double>& x) -> std::optional<double> {
    if (++calls == 5) throw std::runtime_error("simulated failure");
    return sphere(x);
  };
  SearchResult r;
  EXPECT_NO_THROW(r = minimize(p));
  EXPECT_NE(r.message.find("simulated failure"), std::string::npos) << r.message;
  EXPECT_EQ(r.evaluations, 4);

  calls = 0;
  p.objective = [&](const std::vector<double>& x) -> std::optional<double> {
    if (++calls > 7) return std::nullopt;
    return sphere(x);
  };
  r = minimize(p);
  EXPECT_TRUE(r.stopped);
  EXPECT_EQ(r.evaluations, 7);
}

TEST(Search, RandomSearchIsSeeded) {
  const auto a = random_unit_points(5, 3, 10), b = random_unit_points(5, 3, 10), c = random_unit_points(6, 3, 10);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  for (const auto& x : a) {
    for (const double v : x) {
      EXPECT_GE(v, 0.0);
      EXPECT_LT(v, 1.0);
    }
  }
}

// ZDT1 with two variables: f0 = x0, g = 1 + 9 x1, f1 = g (1 - sqrt(f0 / g)). Pareto set
// x1 = 0, front f1 = 1 - sqrt(f0) on [0, 1]. Against (1.1, 1.1) the true hypervolume is
// int_0^1 (1.1 - 1 + sqrt(f)) df + 0.1 x 1.1 = 0.1 + 2/3 + 0.11.
constexpr double kZdt1TrueHypervolume = 0.1 + 2.0 / 3.0 + 0.11;
// Three objectives (DTLZ2, BOBYQA, 600 evaluations over 13 subproblems and gap runs): the share
// of the true hypervolume the front must reach. Measured 87% with achievement (printed): 13
// points of a 3-D front leave more of its volume uncovered than 13 of a 2-D one, and the max
// of an achievement function slows BOBYQA down near its optimum. Weighted sums (69%) reach
// only the corners of a front as concave as this one, and what the runs pass on the way.
constexpr double kDtlz2ShareOfTheTrueHypervolume = 0.8;
constexpr double kDtlz2WeightedSumShare = 0.6;

Evaluation zdt1(const std::vector<double>& x) {
  Evaluation e;
  e.x = x;
  e.gains = x;
  const double g = 1.0 + 9.0 * x[1];
  e.objectives = {x[0], g * (1.0 - std::sqrt(x[0] / g))};
  e.feasible = true;
  e.status = "feasible";
  e.completed_fraction = 1.0;
  return e;
}

TuningJob zdt1_job(const std::string& algorithm, int evaluations, int front_points) {
  TuningJob job;
  job.name = "zdt1";
  job.free_gains = GainVector({GainSpec{"x0", 0.5, 0.0, 1.0, GainScale::kLinear, "", ""},
                               GainSpec{"x1", 0.5, 0.0, 1.0, GainScale::kLinear, "", ""}});
  job.search.algorithm = search_algorithm_from_name(algorithm);
  job.search.front_points = front_points;
  job.budget.evaluations = evaluations;
  job.reference_point = ObjectivePair{1.1, 1.1};
  job.seed = 3;
  return job;
}

const EvaluateFunction kZdt1 = [](const std::vector<double>& x, int, const std::atomic<bool>*) {
  return std::optional<Evaluation>(zdt1(x));
};

TEST(Tuner, Zdt1FrontWithinOnePercentOfTheTrueHypervolume) {
  // Stated budget: 40 subproblems x 30 evaluations with BOBYQA (1200 evaluations).
  const TuningJob job = zdt1_job("bobyqa", 1200, 40);
  TuningOptions options;
  options.threads = 2;
  const TuningResult r = run_tuning(job, kZdt1, options);
  EXPECT_LE(r.archive.size(), 1201u);
  EXPECT_GT(r.hypervolume, 0.99 * kZdt1TrueHypervolume) << r.hypervolume / kZdt1TrueHypervolume;
  EXPECT_LE(r.hypervolume, kZdt1TrueHypervolume + 1e-12);
  // Every front point is on the Pareto set (x1 = 0) to the search's tolerance.
  for (const int i : r.front) EXPECT_LT(r.archive[static_cast<std::size_t>(i)].x[1], 1e-2);
  EXPECT_GE(r.knee, 0);
  EXPECT_LT(r.archive[static_cast<std::size_t>(r.most_accurate)].objectives[0], 1e-3);
  EXPECT_LT(r.archive[static_cast<std::size_t>(r.most_frugal)].objectives[1], 1e-3);
}

TEST(Tuner, EveryScalarisationTracesTheFront) {
  // ZDT1's front is convex, so the weighted sum reaches it too; epsilon-constraint runs both
  // natively (COBYLA) and as a penalty (BOBYQA).
  struct Case {
    Scalarization kind;
    const char* algorithm;
  };
  for (const Case c : {Case{Scalarization::kWeightedSum, "bobyqa"}, Case{Scalarization::kEpsilonConstraint, "bobyqa"},
                       Case{Scalarization::kEpsilonConstraint, "cobyla"}, Case{Scalarization::kAchievement, "sbplx"}}) {
    TuningJob job = zdt1_job(c.algorithm, 600, 12);
    job.search.scalarization = c.kind;
    TuningOptions options;
    options.threads = 2;
    const TuningResult r = run_tuning(job, kZdt1, options);
    const std::string name = scalarization_names()[static_cast<std::size_t>(c.kind)] + "/" + c.algorithm;
    // Weighted sums crowd where the front bends least (runs 10-12 all land on (1, 0)), so
    // they get a looser bound; the others place the 12 points evenly along the front.
    const double share = c.kind == Scalarization::kWeightedSum ? 0.95 : 0.97;
    EXPECT_GT(r.hypervolume, share * kZdt1TrueHypervolume) << name << " " << r.hypervolume;
    // Each interior run ends near its own part of the front: the runs' best points spread out.
    std::vector<double> ends;
    for (const TuningRun& run : r.runs) {
      const bool interior = run.id >= 3 && run.role.rfind("gap", 0) != 0;  // not the gap runs
      if (interior && run.best_evaluation >= 0) ends.push_back(r.archive[static_cast<std::size_t>(run.best_evaluation)].objectives[0]);
    }
    if (std::getenv("FEEDTUNE_DEBUG_TUNER")) {
      for (const TuningRun& run : r.runs) {
        if (run.best_evaluation < 0) continue;
        const Evaluation& e = r.archive[static_cast<std::size_t>(run.best_evaluation)];
        std::printf("%s run %d t=%.2f evals %d: x = (%.4f, %.4f) f = (%.4f, %.4f) %s\n", name.c_str(), run.id, run.t,
                    run.evaluations, e.x[0], e.x[1], e.objectives[0], e.objectives[1], run.message.c_str());
      }
    }
    ASSERT_EQ(ends.size(), 10u) << name;
    std::sort(ends.begin(), ends.end());
    EXPECT_GT(ends.back() - ends.front(), 0.3) << name;
  }
}

TEST(Tuner, GlobalSearchesBeatRandomSearchAtEqualBudget) {
  TuningOptions options;
  options.threads = 2;
  const double random_hv = run_tuning(zdt1_job("random", 400, 8), kZdt1, options).hypervolume;
  for (const char* algorithm : {"crs2", "isres", "esch", "mlsl", "direct_l", "bobyqa", "sbplx", "cobyla"}) {
    const double hv = run_tuning(zdt1_job(algorithm, 400, 8), kZdt1, options).hypervolume;
    EXPECT_GT(hv, random_hv) << algorithm << " " << hv << " vs random " << random_hv;
    std::printf("zdt1, 400 evaluations: %-9s hypervolume %.5f (random %.5f, true %.5f)\n", algorithm, hv, random_hv,
                kZdt1TrueHypervolume);
  }
}

// A local search stops when its steps fall below the tolerance, often far below its share of
// the budget. What it leaves goes to gap runs aimed at the widest gaps of the front: the whole
// budget is spent, and the front is no worse (ZDT1, 400 evaluations, 8 subproblems; numbers
// printed).
TEST(Tuner, UnusedBudgetGoesToGapRuns) {
  TuningOptions options;
  options.threads = 2;
  for (const char* algorithm : {"bobyqa", "cobyla", "sbplx"}) {
    TuningJob job = zdt1_job(algorithm, 400, 8);
    job.search.reuse_budget = false;
    const TuningResult without = run_tuning(job, kZdt1, options);
    job.search.reuse_budget = true;
    const TuningResult with = run_tuning(job, kZdt1, options);
    int gap_runs = 0;
    for (const TuningRun& run : with.runs) gap_runs += run.role.rfind("gap", 0) == 0;
    std::printf("zdt1, %s, 400 evaluations: without reuse %zu evaluations, hypervolume %.5f; with reuse %zu "
                "evaluations in %d gap runs, hypervolume %.5f\n",
                algorithm, without.archive.size() - 1, without.hypervolume, with.archive.size() - 1, gap_runs,
                with.hypervolume);
    EXPECT_LE(with.archive.size(), 401u) << algorithm;
    if (without.archive.size() - 1 < 400 - 2 * (2 * 2 + 2)) {
      // Unused budget beyond two minimal runs: it was used.
      EXPECT_GT(gap_runs, 0) << algorithm;
      EXPECT_GT(with.archive.size(), without.archive.size()) << algorithm;
    }
    if (std::string(algorithm) == "bobyqa") {
      // BOBYQA leaves the most (309 of 400): the gap runs must show in the front.
      EXPECT_GT(with.hypervolume, without.hypervolume + 0.005);
    }
    // The first 8 subproblems are the same runs either way.
    for (std::size_t i = 0; i < without.archive.size(); ++i) {
      if (i >= with.archive.size()) break;
      EXPECT_EQ(with.archive[i].x, without.archive[i].x) << algorithm << " " << i;
    }
    if (gap_runs == 0) continue;
    // Interrupted inside the first gap round and resumed, or run on one thread: the same archive.
    std::atomic<bool> cancel{false};
    std::vector<Evaluation> checkpoint;
    TuningOptions first;
    first.threads = 2;
    first.cancel = &cancel;
    const std::size_t cut = without.archive.size() + 3;
    first.on_evaluation = [&](const Evaluation& e) {
      checkpoint.push_back(e);
      if (checkpoint.size() == cut) cancel = true;
    };
    EXPECT_FALSE(run_tuning(job, kZdt1, first).complete);
    TuningOptions second;
    second.threads = 2;
    second.resumed = checkpoint;
    TuningOptions one;
    one.threads = 1;
    for (const TuningResult& again : {run_tuning(job, kZdt1, second), run_tuning(job, kZdt1, one)}) {
      ASSERT_EQ(again.archive.size(), with.archive.size()) << algorithm;
      for (std::size_t i = 0; i < with.archive.size(); ++i) {
        EXPECT_EQ(again.archive[i].x, with.archive[i].x) << algorithm << " " << i;
        EXPECT_EQ(again.archive[i].run, with.archive[i].run) << algorithm << " " << i;
      }
      EXPECT_EQ(again.hypervolume, with.hypervolume) << algorithm;
    }
  }
}

TEST(Tuner, SameSeedSameArchiveWhateverTheThreadCount) {
  for (const char* algorithm : {"crs2", "random", "isres"}) {
    TuningOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const TuningResult a = run_tuning(zdt1_job(algorithm, 160, 4), kZdt1, one);
    const TuningResult b = run_tuning(zdt1_job(algorithm, 160, 4), kZdt1, two);
    ASSERT_EQ(a.archive.size(), b.archive.size()) << algorithm;
    for (std::size_t i = 0; i < a.archive.size(); ++i) {
      EXPECT_EQ(a.archive[i].x, b.archive[i].x) << algorithm << " " << i;
      EXPECT_EQ(a.archive[i].run, b.archive[i].run);
      EXPECT_EQ(a.archive[i].index, b.archive[i].index);
    }
    EXPECT_EQ(a.front, b.front) << algorithm;
    EXPECT_EQ(a.hypervolume, b.hypervolume) << algorithm;
  }
}

TEST(Tuner, FailuresArePenalisedNotFatal) {
  // Gains with x0 + x1 > 1.2 "diverge" half-way: recorded with a reason, a finite penalty,
  // and the front still found in the feasible part.
  const EvaluateFunction evaluate = [](const std::vector<double>& x, int, const std::atomic<bool>*) {
    Evaluation e = zdt1(x);
    if (x[0] + x[1] > 1.2) {
      e.feasible = false;
      e.status = "diverged";
      e.reason = "state not finite";
      e.completed_fraction = 0.5;
      e.objectives = {NAN, NAN};
    }
    return std::optional<Evaluation>(e);
  };
  TuningJob job = zdt1_job("crs2", 300, 4);
  job.free_gains.set("x0", 0.9);
  job.free_gains.set("x1", 0.9);  // the reference itself diverges
  TuningOptions options;
  const TuningResult r = run_tuning(job, evaluate, options);
  int failed = 0;
  for (const Evaluation& e : r.archive) failed += e.status == "diverged";
  EXPECT_GT(failed, 0);
  EXPECT_FALSE(r.front.empty());
  for (const TuningRun& run : r.runs) EXPECT_TRUE(std::isfinite(run.best_value)) << run.role;
  EXPECT_GT(r.hypervolume, 0.9 * kZdt1TrueHypervolume);
}

// --- Three objectives. -----------------------------------------------------------------

// DTLZ2 with three variables: x0, x1 place a point on the front, x2 is its distance
// (g = (x2 - 0.5)^2). The front is the unit sphere's positive octant; against (1.1, 1.1, 1.1)
// its hypervolume is 1.1^3 - pi / 6.
const double kDtlz2TrueHypervolume = 1.1 * 1.1 * 1.1 - std::acos(-1.0) / 6.0;

const EvaluateFunction kDtlz2 = [](const std::vector<double>& x, int, const std::atomic<bool>*) {
  Evaluation e;
  e.x = x;
  e.gains = x;
  const double half_pi = std::acos(-1.0) / 2.0, g = (x[2] - 0.5) * (x[2] - 0.5);
  e.objectives = {(1.0 + g) * std::cos(x[0] * half_pi) * std::cos(x[1] * half_pi),
                  (1.0 + g) * std::cos(x[0] * half_pi) * std::sin(x[1] * half_pi),
                  (1.0 + g) * std::sin(x[0] * half_pi)};
  e.feasible = true;
  e.status = "feasible";
  e.completed_fraction = 1.0;
  return std::optional<Evaluation>(e);
};

TuningJob dtlz2_job(const std::string& algorithm, int evaluations, int front_points) {
  TuningJob job;
  job.name = "dtlz2";
  job.objectives.resize(3);
  job.free_gains = GainVector({GainSpec{"x0", 0.3, 0.0, 1.0, GainScale::kLinear, "", ""},
                               GainSpec{"x1", 0.6, 0.0, 1.0, GainScale::kLinear, "", ""},
                               GainSpec{"x2", 0.9, 0.0, 1.0, GainScale::kLinear, "", ""}});
  job.search.algorithm = search_algorithm_from_name(algorithm);
  job.search.front_points = front_points;
  job.budget.evaluations = evaluations;
  job.reference_point = ObjectiveVector{1.1, 1.1, 1.1};
  job.seed = 2;
  return job;
}

TEST(Tuner, ThreeObjectivesTraceTheDtlz2Front) {
  // 13 subproblems: 3 anchors and the h = 3 grid's 10 positions; 600 evaluations.
  TuningOptions options;
  options.threads = 2;
  for (const Scalarization kind : {Scalarization::kAchievement, Scalarization::kWeightedSum}) {
    TuningJob job = dtlz2_job("bobyqa", 600, 13);
    job.search.scalarization = kind;
    const TuningResult r = run_tuning(job, kDtlz2, options);
    const std::string name = scalarization_names()[static_cast<std::size_t>(kind)];
    std::printf(
        "dtlz2, 3 objectives, %s, 600 evaluations: hypervolume %.5f (true %.5f), front %zu "
        "points\n",
        name.c_str(), r.hypervolume, kDtlz2TrueHypervolume, r.front.size());
    EXPECT_LE(r.archive.size(), 601u) << name;
    EXPECT_LE(r.hypervolume, kDtlz2TrueHypervolume + 1e-12) << name;
    const double share = kind == Scalarization::kAchievement ? kDtlz2ShareOfTheTrueHypervolume
                                                             : kDtlz2WeightedSumShare;
    EXPECT_GT(r.hypervolume, share * kDtlz2TrueHypervolume) << name;
    // The reference, 3 anchors, the 10 grid positions, then gap runs for what BOBYQA left.
    ASSERT_GE(r.runs.size(), 1u + 3u + 10u) << name;
    for (std::size_t i = 4; i < r.runs.size(); ++i) {
      const std::vector<double>& p = r.runs[i].position;
      ASSERT_EQ(p.size(), 3u) << r.runs[i].role;
      EXPECT_NEAR(p[0] + p[1] + p[2], 1.0, 1e-12) << r.runs[i].role;
      for (const double v : p) EXPECT_GE(v, 0.0) << r.runs[i].role;
      EXPECT_EQ(r.runs[i].role.rfind("gap", 0) == 0, i >= 14) << r.runs[i].role;
    }
    if (kind == Scalarization::kAchievement) {
      EXPECT_GT(r.runs.size(), 14u)
          << "BOBYQA converges early: its unused evaluations go to gap runs";
    }
    // Each objective's best front point, and the front is non-dominated in 3-D.
    ASSERT_EQ(r.best_of.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_LT(r.archive[static_cast<std::size_t>(r.best_of[k])].objectives[k], 0.05)
          << name << " " << k;
    }
    for (const int a : r.front) {
      for (const int b : r.front) {
        EXPECT_FALSE(dominates(r.archive[static_cast<std::size_t>(a)].objectives,
                               r.archive[static_cast<std::size_t>(b)].objectives));
      }
    }
  }
}

/// Runs `job` on `evaluate` (ZDT1 unless given) at 2 threads until `cut` new evaluations, then resumes from what
/// on_evaluation saw (the checkpoint); `partial` gets the interrupted run, `checkpoint` its size.
TuningResult interrupted_and_resumed(const TuningJob& job, std::size_t cut, TuningResult& partial,
                                     std::size_t& checkpoint_size, const EvaluateFunction& evaluate = kZdt1) {
  std::atomic<bool> cancel{false};
  std::vector<Evaluation> checkpoint;
  TuningOptions first;
  first.threads = 2;
  first.cancel = &cancel;
  first.on_evaluation = [&](const Evaluation& e) {
    checkpoint.push_back(e);
    if (checkpoint.size() == cut) cancel = true;
  };
  partial = run_tuning(job, evaluate, first);
  checkpoint_size = checkpoint.size();
  TuningOptions second;
  second.threads = 2;
  second.resumed = checkpoint;
  return run_tuning(job, evaluate, second);
}

TEST(Tuner, ThreeObjectivesAreThreadIndependentAndResumable) {
  struct Case {
    const char* algorithm;
    int evaluations, front_points;
  };
  for (const Case c : {Case{"bobyqa", 600, 13}, Case{"crs2", 180, 9}}) {
    const char* algorithm = c.algorithm;
    const TuningJob job = dtlz2_job(algorithm, c.evaluations, c.front_points);
    TuningOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const TuningResult a = run_tuning(job, kDtlz2, one);
    const TuningResult b = run_tuning(job, kDtlz2, two);
    ASSERT_EQ(a.archive.size(), b.archive.size()) << algorithm;
    for (std::size_t i = 0; i < a.archive.size(); ++i)
      EXPECT_EQ(a.archive[i].x, b.archive[i].x) << algorithm << " " << i;
    EXPECT_EQ(a.front, b.front) << algorithm;
    EXPECT_EQ(a.hypervolume, b.hypervolume) << algorithm;
    // Cut inside the first gap round when there is one (BOBYQA), else inside the grid's phase.
    std::size_t cut = 77;
    for (const TuningRun& run : b.runs) {
      if (run.role.rfind("gap 1:", 0) != 0) continue;
      cut = 3;
      for (const Evaluation& e : b.archive) cut += e.run < run.id ? 1 : 0;
      break;
    }
    ASSERT_LT(cut, b.archive.size()) << algorithm;

    TuningResult partial;
    std::size_t checkpoint_size = 0;
    const TuningResult resumed = interrupted_and_resumed(job, cut, partial, checkpoint_size, kDtlz2);
    EXPECT_FALSE(partial.complete) << algorithm;
    ASSERT_EQ(resumed.archive.size(), b.archive.size()) << algorithm;
    for (std::size_t i = 0; i < b.archive.size(); ++i)
      EXPECT_EQ(resumed.archive[i].x, b.archive[i].x) << algorithm << " " << i;
    EXPECT_EQ(resumed.hypervolume, b.hypervolume) << algorithm;
    EXPECT_EQ(resumed.knee, b.knee) << algorithm;
  }
}

TEST(Tuner, AnEvaluationWithTheWrongNumberOfObjectivesFails) {
  // ZDT1's two objectives for a three-objective job: every evaluation is a failure with its
  // reason, none a front point.
  TuningJob job = zdt1_job("bobyqa", 30, 3);
  job.objectives.resize(3);
  const TuningResult r = run_tuning(job, kZdt1, TuningOptions{});
  ASSERT_FALSE(r.archive.empty());
  for (const Evaluation& e : r.archive) {
    EXPECT_EQ(e.status, "failed");
    EXPECT_NE(e.reason.find("returned 2 objectives, the job has 3"), std::string::npos) << e.reason;
    EXPECT_EQ(e.objectives.size(), 3u);
  }
  EXPECT_TRUE(r.front.empty());
  EXPECT_EQ(r.hypervolume, 0.0);
}

TEST(Tuner, EpsilonConstraintNeedsTwoObjectives) {
  TuningJob job = dtlz2_job("bobyqa", 60, 6);
  job.search.scalarization = Scalarization::kEpsilonConstraint;
  EXPECT_THROW(run_tuning(job, kDtlz2, TuningOptions{}), std::invalid_argument);
  job.objectives.resize(4);
  job.search.scalarization = Scalarization::kAchievement;
  EXPECT_THROW(run_tuning(job, kDtlz2, TuningOptions{}), std::invalid_argument);
}

TEST(Tuner, InterruptAndResumeEqualsAnUninterruptedRun) {
  for (const char* algorithm : {"crs2", "bobyqa", "random"}) {
    const TuningJob job = zdt1_job(algorithm, 200, 5);
    TuningOptions plain;
    plain.threads = 2;
    const TuningResult uninterrupted = run_tuning(job, kZdt1, plain);

    // Interrupt after 57 new evaluations; the checkpoint is what on_evaluation saw.
    TuningResult partial;
    std::size_t checkpoint_size = 0;
    const TuningResult resumed = interrupted_and_resumed(job, 57, partial, checkpoint_size);
    EXPECT_FALSE(partial.complete) << algorithm;
    EXPECT_LT(partial.archive.size(), uninterrupted.archive.size()) << algorithm;
    EXPECT_TRUE(resumed.complete);
    EXPECT_GE(resumed.replayed, 57) << algorithm;
    ASSERT_EQ(resumed.archive.size(), uninterrupted.archive.size()) << algorithm;
    for (std::size_t i = 0; i < resumed.archive.size(); ++i) {
      EXPECT_EQ(resumed.archive[i].x, uninterrupted.archive[i].x) << algorithm << " " << i;
    }
    EXPECT_EQ(resumed.front, uninterrupted.front) << algorithm;
    EXPECT_EQ(resumed.hypervolume, uninterrupted.hypervolume) << algorithm;
  }
}

// --- No evaluation twice, every run starts where it says, a spent budget says so. ---------

// A local search's first point is its start, to the bit, wherever the start lies: on a bound,
// within a first step (0.1) of one, or inside (BOBYQA used to move the second kind).
TEST(Search, LocalSearchesStartExactlyAtTheirStart) {
  const std::vector<std::vector<double>> starts = {
      {0.01, 0.5, 0.995}, {0.0, 1.0, 0.05}, {0.0999, 0.9001, 0.5}, {1e-9, 1.0 - 1e-9, 0.3}};
  for (const char* name : {"bobyqa", "cobyla", "sbplx"}) {
    for (const std::vector<double>& start : starts) {
      SearchProblem p;
      p.algorithm = search_algorithm_from_name(name);
      p.start = start;
      p.max_evaluations = 40;
      std::vector<std::vector<double>> asked;
      p.objective = [&](const std::vector<double>& x) -> std::optional<double> {
        asked.push_back(x);
        return sphere(x);
      };
      minimize(p);
      ASSERT_FALSE(asked.empty()) << name;
      EXPECT_EQ(asked.front(), start) << name << " started at (" << asked.front()[0] << ", "
                                      << asked.front()[1] << ", " << asked.front()[2] << ")";
      for (const std::vector<double>& x : asked) {
        for (const double v : x) {
          EXPECT_GE(v, 0.0) << name;
          EXPECT_LE(v, 1.0) << name;
        }
      }
    }
  }
}

// Whatever side notices that the budget is spent (NLopt's own count or the adapter's hard
// cap, which also holds when answered points lift NLopt's limit), the run says
// MAXEVAL_REACHED; FORCED_STOP is left to an objective that asks to stop.
TEST(Search, ASpentBudgetIsReportedAsMaxevalReached) {
  for (const std::string& name : search_algorithm_names()) {
    if (is_population(search_algorithm_from_name(name))) continue;  // not minimize()'s
    for (const bool with_known : {false, true}) {
      SearchProblem p;
      p.algorithm = search_algorithm_from_name(name);
      p.start = {0.9, 0.1, 0.9};
      p.max_evaluations = 12;
      p.seed = 5;
      p.objective = sphere;
      if (with_known) {
        // Pretend every point with x0 < 0.5 is known (answered, free).
        p.known = [](const std::vector<double>& x) -> std::optional<double> {
          if (x[0] < 0.5) return sphere(x);
          return std::nullopt;
        };
        p.max_answered = 12;
      }
      const SearchResult r = minimize(p);
      const std::string label = name + (with_known ? " with known points" : "");
      EXPECT_LE(r.evaluations, p.max_evaluations) << label;
      EXPECT_LE(r.evaluations + r.answered, p.max_evaluations + (with_known ? p.max_answered : 0))
          << label;
      EXPECT_NE(r.message, "FORCED_STOP") << label;
      // The global searches (and the random one) always spend a limit this small: the budget,
      // or with answered points the limit on points in all (the random search draws exactly
      // its budget of points, answered or not).
      const bool budget_spent = r.evaluations == p.max_evaluations;
      const bool all_spent = r.evaluations + r.answered == p.max_evaluations + p.max_answered;
      const bool draws_spent = p.algorithm == SearchAlgorithm::kRandom &&
                               r.evaluations + r.answered == p.max_evaluations;
      if (is_global(p.algorithm)) {
        EXPECT_TRUE(budget_spent || (with_known && (all_spent || draws_spent)))
            << label << ": " << r.evaluations << " evaluations, " << r.answered << " answered";
      }
      if (budget_spent || (with_known && all_spent)) {
        EXPECT_EQ(r.message, "MAXEVAL_REACHED") << label;
      }
    }
  }
  SearchProblem p;
  p.algorithm = SearchAlgorithm::kCrs2;
  p.start = {0.5, 0.5, 0.5};  // sphere() reads three coordinates
  p.max_evaluations = 50;
  int calls = 0;
  p.objective = [&](const std::vector<double>& x) -> std::optional<double> {
    if (++calls > 10) return std::nullopt;
    return sphere(x);
  };
  EXPECT_EQ(minimize(p).message, "FORCED_STOP");
}

/// The phase of a run, from its role: the runs of one phase run concurrently and cannot
/// look up each other's evaluations.
std::string phase_of(const TuningRun& run) {
  if (run.role == "reference") return "reference";
  if (run.role.rfind("anchor", 0) == 0) return "anchors";
  if (run.role.rfind("gap", 0) == 0) return run.role.substr(0, run.role.find(':'));
  return "front";
}

TEST(TunerArchive, RepeatedPointsAreAnsweredWithoutSimulationAndTheBudgetStaysHard) {
  for (const char* algorithm : {"bobyqa", "crs2", "cobyla", "sbplx"}) {
    for (const int budget : {40, 200}) {
      const std::string label = std::string(algorithm) + " " + std::to_string(budget);
      std::atomic<int> simulations{0};
      const EvaluateFunction counting = [&](const std::vector<double>& x, int,
                                            const std::atomic<bool>*) {
        ++simulations;
        return std::optional<Evaluation>(zdt1(x));
      };
      TuningOptions options;
      options.threads = 2;
      const TuningResult r = run_tuning(zdt1_job(algorithm, budget, 5), counting, options);
      // Each simulation is one archive entry; the budget caps simulations, reference excluded.
      EXPECT_EQ(simulations.load(), static_cast<int>(r.archive.size())) << label;
      EXPECT_LE(static_cast<int>(r.archive.size()), budget + 1) << label;
      int spent = 0, answered = 0;
      for (const TuningRun& run : r.runs) {
        answered += run.answered;
        if (run.id == 0) continue;
        spent += run.evaluations;
        EXPECT_LE(run.evaluations, run.budget) << label << " " << run.role;
        EXPECT_NE(run.message, "FORCED_STOP") << label << " " << run.role;
        if (run.evaluations == run.budget) {
          EXPECT_EQ(run.message, "MAXEVAL_REACHED") << label << " " << run.role;
        }
      }
      EXPECT_EQ(spent + 1, static_cast<int>(r.archive.size())) << label;
      EXPECT_EQ(answered, r.archive_hits) << label;
      // Every run starts at an archive point (the reference, or the best for its subproblem)
      // and every such start is answered.
      EXPECT_GE(r.archive_hits, static_cast<int>(r.runs.size()) - 1) << label;
      // A point is simulated twice only by two runs of one phase, which cannot see each other.
      std::map<std::vector<double>, const Evaluation*> first;
      for (const Evaluation& e : r.archive) {
        const auto [it, fresh] = first.emplace(e.x, &e);
        if (fresh) continue;
        const TuningRun& a = r.runs[static_cast<std::size_t>(it->second->run)];
        const TuningRun& b = r.runs[static_cast<std::size_t>(e.run)];
        EXPECT_NE(a.id, b.id) << label << ": run " << a.role << " simulated its own point twice";
        EXPECT_EQ(phase_of(a), phase_of(b))
            << label << ": " << b.role << " re-simulated a point of " << a.role;
        // BOBYQA's initial designs are shared within a phase: the anchors, both started at the
        // reference, never simulate a point twice.
        if (std::string(algorithm) == "bobyqa") {
          EXPECT_NE(phase_of(a), "anchors") << label << ": both anchors simulated a point";
        }
      }
    }
  }
}

TEST(TunerArchive, AnswersDoNotDependOnTheThreadCount) {
  for (const char* algorithm : {"bobyqa", "crs2", "sbplx", "random"}) {
    TuningOptions one, three;
    one.threads = 1;
    three.threads = 3;
    const TuningJob job = zdt1_job(algorithm, 200, 6);
    const TuningResult a = run_tuning(job, kZdt1, one);
    const TuningResult b = run_tuning(job, kZdt1, three);
    if (std::string(algorithm) != "random") {
      EXPECT_GT(a.archive_hits, 0) << algorithm;
    }
    EXPECT_EQ(a.archive_hits, b.archive_hits) << algorithm;
    ASSERT_EQ(a.archive.size(), b.archive.size()) << algorithm;
    for (std::size_t i = 0; i < a.archive.size(); ++i) {
      EXPECT_EQ(a.archive[i].x, b.archive[i].x) << algorithm << " " << i;
      EXPECT_EQ(a.archive[i].run, b.archive[i].run) << algorithm << " " << i;
      EXPECT_EQ(a.archive[i].index, b.archive[i].index) << algorithm << " " << i;
    }
    ASSERT_EQ(a.runs.size(), b.runs.size()) << algorithm;
    for (std::size_t i = 0; i < a.runs.size(); ++i) {
      EXPECT_EQ(a.runs[i].evaluations, b.runs[i].evaluations) << algorithm << " " << a.runs[i].role;
      EXPECT_EQ(a.runs[i].answered, b.runs[i].answered) << algorithm << " " << a.runs[i].role;
      EXPECT_EQ(a.runs[i].best_evaluation, b.runs[i].best_evaluation)
          << algorithm << " " << a.runs[i].role;
      EXPECT_EQ(a.runs[i].message, b.runs[i].message) << algorithm << " " << a.runs[i].role;
    }
    EXPECT_EQ(a.front, b.front) << algorithm;
    EXPECT_EQ(a.hypervolume, b.hypervolume) << algorithm;
  }
}

TEST(TunerArchive, InterruptAndResumeGiveTheSameAnswers) {
  for (const char* algorithm : {"bobyqa", "crs2"}) {
    const TuningJob job = zdt1_job(algorithm, 200, 6);
    TuningOptions plain;
    plain.threads = 2;
    const TuningResult uninterrupted = run_tuning(job, kZdt1, plain);
    ASSERT_GT(uninterrupted.archive_hits, 0) << algorithm;
    // Cut in phase 2 (after the anchors' 2 x 200 / 6 evaluations), where runs answer points
    // of phase 1 and of their own.
    for (const std::size_t cut : {std::size_t{40}, std::size_t{90}}) {
      TuningResult partial;
      std::size_t checkpoint_size = 0;
      const TuningResult resumed = interrupted_and_resumed(job, cut, partial, checkpoint_size);
      EXPECT_FALSE(partial.complete) << algorithm;
      EXPECT_EQ(resumed.replayed, static_cast<int>(checkpoint_size)) << algorithm << " " << cut;
      EXPECT_EQ(resumed.archive_hits, uninterrupted.archive_hits) << algorithm << " " << cut;
      ASSERT_EQ(resumed.archive.size(), uninterrupted.archive.size()) << algorithm << " " << cut;
      for (std::size_t i = 0; i < resumed.archive.size(); ++i)
        EXPECT_EQ(resumed.archive[i].x, uninterrupted.archive[i].x)
            << algorithm << " " << cut << " " << i;
      for (std::size_t i = 0; i < resumed.runs.size(); ++i)
        EXPECT_EQ(resumed.runs[i].answered, uninterrupted.runs[i].answered)
            << algorithm << " " << cut;
      EXPECT_EQ(resumed.hypervolume, uninterrupted.hypervolume) << algorithm << " " << cut;
    }
  }
}

// The anchors start at the reference gains, here within BOBYQA's first step of a bound (as
// paper 000's eta_p_inv_0 is): their first point is the reference itself, answered, and no
// anchor re-simulates it.
TEST(TunerArchive, BobyqaRunsStartAtTheirStatedStart) {
  TuningJob job = zdt1_job("bobyqa", 60, 3);
  job.free_gains.set("x0", 0.01);
  job.free_gains.set("x1", 0.995);
  TuningOptions options;
  options.threads = 2;
  const TuningResult r = run_tuning(job, kZdt1, options);
  ASSERT_GE(r.reference, 0);
  const std::vector<double>& reference = r.archive[static_cast<std::size_t>(r.reference)].x;
  EXPECT_EQ(reference, (std::vector<double>{0.01, 0.995}));
  for (const TuningRun& run : r.runs) {
    if (run.id == 0) continue;
    EXPECT_GE(run.answered, 1) << run.role << ": its start was not asked for";
  }
  for (const Evaluation& e : r.archive) {
    if (e.run != 0) {
      EXPECT_NE(e.x, reference) << "run " << e.run << " re-simulated the reference";
    }
  }
}

// --- Population algorithms (pagmo2: NSGA-II, MOEA/D, NSPSO). ------------------------------

namespace population {

// ZDT2 with two variables: f0 = x0, g = 1 + 9 x1, f1 = g (1 - (f0 / g)^2); front f1 = 1 - f0^2
// (concave). Against (1.1, 1.1): int_0^1 (0.1 + f^2) df + 0.1 x 1.1 = 0.1 + 1/3 + 0.11.
constexpr double kZdt2TrueHypervolume = 0.1 + 1.0 / 3.0 + 0.11;

const EvaluateFunction kZdt2 = [](const std::vector<double>& x, int, const std::atomic<bool>*) {
  Evaluation e = zdt1(x);
  const double g = 1.0 + 9.0 * x[1];
  e.objectives[1] = g * (1.0 - (x[0] / g) * (x[0] / g));
  return std::optional<Evaluation>(e);
};

const std::vector<std::string> kAlgorithms = {"nsga2", "moead", "nspso"};

/// The population run of a population job's result (run 1, or after the anchors with a
/// population_share below 1).
const TuningRun& population_run(const TuningResult& r) {
  for (const TuningRun& run : r.runs) {
    if (run.role.rfind("population", 0) == 0) return run;
  }
  ADD_FAILURE() << "no population run";
  return r.runs.at(0);
}

void expect_same_archive(const TuningResult& a, const TuningResult& b, const std::string& label) {
  ASSERT_EQ(a.archive.size(), b.archive.size()) << label;
  for (std::size_t i = 0; i < a.archive.size(); ++i) {
    EXPECT_EQ(a.archive[i].x, b.archive[i].x) << label << " " << i;
    EXPECT_EQ(a.archive[i].run, b.archive[i].run) << label << " " << i;
    EXPECT_EQ(a.archive[i].index, b.archive[i].index) << label << " " << i;
  }
  ASSERT_EQ(a.runs.size(), b.runs.size()) << label;
  for (std::size_t i = 0; i < a.runs.size(); ++i) {
    EXPECT_EQ(a.runs[i].evaluations, b.runs[i].evaluations) << label << " " << a.runs[i].role;
    EXPECT_EQ(a.runs[i].answered, b.runs[i].answered) << label << " " << a.runs[i].role;
    EXPECT_EQ(a.runs[i].message, b.runs[i].message) << label << " " << a.runs[i].role;
  }
  EXPECT_EQ(a.front, b.front) << label;
  EXPECT_EQ(a.hypervolume, b.hypervolume) << label;
}

TEST(TunerPopulation, SameSeedSameArchiveWhateverTheThreadCount) {
  for (const std::string& algorithm : kAlgorithms) {
    for (const int budget : {120, 600}) {
      const TuningJob job = zdt1_job(algorithm, budget, 6);
      TuningOptions one, two;
      one.threads = 1;
      two.threads = 2;
      expect_same_archive(run_tuning(job, kZdt1, one), run_tuning(job, kZdt1, two),
                          algorithm + " " + std::to_string(budget));
    }
  }
}

TEST(TunerPopulation, InterruptAndResumeEqualsAnUninterruptedRun) {
  for (const std::string& algorithm : kAlgorithms) {
    const TuningJob job = zdt1_job(algorithm, 200, 6);
    TuningOptions plain;
    plain.threads = 2;
    const TuningResult uninterrupted = run_tuning(job, kZdt1, plain);
    // Cut inside the initial population, and inside a generation (16 members at 200
    // evaluations, NSPSO 14).
    for (const std::size_t cut : {std::size_t{5}, std::size_t{57}}) {
      TuningResult partial;
      std::size_t checkpoint_size = 0;
      const TuningResult resumed = interrupted_and_resumed(job, cut, partial, checkpoint_size);
      const std::string label = algorithm + " cut " + std::to_string(cut);
      EXPECT_FALSE(partial.complete) << label;
      EXPECT_LT(partial.archive.size(), uninterrupted.archive.size()) << label;
      EXPECT_TRUE(resumed.complete) << label;
      EXPECT_EQ(resumed.replayed, static_cast<int>(checkpoint_size)) << label;
      EXPECT_GE(resumed.replayed, static_cast<int>(cut)) << label;
      expect_same_archive(resumed, uninterrupted, label);
    }
  }
}

TEST(TunerPopulation, TheBudgetIsAHardCap) {
  for (const std::string& algorithm : kAlgorithms) {
    for (const int budget : {16, 41, 120, 600}) {
      for (const bool reuse : {false, true}) {
        const std::string label = algorithm + " " + std::to_string(budget) + (reuse ? " reuse" : "");
        std::atomic<int> simulations{0};
        const EvaluateFunction counting = [&](const std::vector<double>& x, int,
                                              const std::atomic<bool>*) {
          ++simulations;
          return std::optional<Evaluation>(zdt1(x));
        };
        TuningJob job = zdt1_job(algorithm, budget, 6);
        job.search.reuse_budget = reuse;
        TuningOptions options;
        options.threads = 2;
        const TuningResult r = run_tuning(job, counting, options);
        EXPECT_EQ(simulations.load(), static_cast<int>(r.archive.size())) << label;
        EXPECT_LE(static_cast<int>(r.archive.size()), budget + 1) << label;
        const TuningRun& run = population_run(r);
        EXPECT_LE(run.evaluations, run.budget) << label;
        EXPECT_EQ(run.budget, budget) << label;
        EXPECT_NE(run.message, "FORCED_STOP") << label;
        EXPECT_EQ(run.message.rfind("not run", 0), std::string::npos) << label << ": " << run.message;
        // The generations spend the budget but for less than one population (and what the
        // archive answered); the gap runs, when on, take what is left if a run fits.
        const int dimension = 2, minimum_run = 2 * dimension + 2;
        int spent = 0;
        for (const TuningRun& each : r.runs) spent += each.id == 0 ? 0 : each.evaluations;
        EXPECT_EQ(spent + 1, static_cast<int>(r.archive.size())) << label;
        if (reuse) {
          EXPECT_LT(budget - spent, minimum_run + run.answered) << label;
        } else {
          EXPECT_EQ(r.runs.size(), 2u) << label;
        }
        int answered = 0;
        for (const TuningRun& each : r.runs) answered += each.answered;
        EXPECT_EQ(answered, r.archive_hits) << label;
      }
    }
  }
}

// population_share below 1 (the hybrid): the anchors first (BOBYQA, the local algorithm), each
// with a third of the other half, then the population run on its share, seeded with the
// reference and the archive's front (the anchors' ends among it), then gap runs with the rest;
// still a hard cap, still thread independent and resumable.
TEST(TunerPopulation, AShareOfTheBudgetThenGapRuns) {
  for (const std::string& algorithm : kAlgorithms) {
    TuningJob job = zdt1_job(algorithm, 300, 6);
    job.search.population_share = 0.5;
    TuningOptions two;
    two.threads = 2;
    const TuningResult r = run_tuning(job, kZdt1, two);
    ASSERT_GE(r.runs.size(), 4u) << algorithm;
    for (const int a : {1, 2}) {
      EXPECT_EQ(r.runs[static_cast<std::size_t>(a)].role, "anchor " + std::to_string(a - 1)) << algorithm;
      EXPECT_EQ(r.runs[static_cast<std::size_t>(a)].algorithm, "bobyqa") << algorithm;
      EXPECT_EQ(r.runs[static_cast<std::size_t>(a)].budget, 50) << algorithm;
    }
    EXPECT_EQ(population_run(r).id, 3) << algorithm;
    // The seeds beyond the reference are front points of the anchors' runs: answered.
    EXPECT_GE(population_run(r).answered, 2) << algorithm;
    EXPECT_EQ(population_run(r).budget, 150) << algorithm;
    EXPECT_LE(population_run(r).evaluations, 150) << algorithm;
    EXPECT_LE(r.archive.size(), 301u) << algorithm;
    int gap_runs = 0;
    for (const TuningRun& run : r.runs) {
      if (run.role.rfind("gap", 0) != 0) continue;
      ++gap_runs;
      EXPECT_EQ(run.algorithm, "bobyqa") << algorithm << " " << run.role;
    }
    EXPECT_GT(gap_runs, 0) << algorithm;
    EXPECT_GT(r.archive.size(), 151u) << algorithm << ": the gap runs spent the other half";
    TuningOptions one;
    one.threads = 1;
    expect_same_archive(r, run_tuning(job, kZdt1, one), algorithm + " share 1 thread");
    TuningResult partial;
    std::size_t checkpoint_size = 0;
    expect_same_archive(interrupted_and_resumed(job, 170, partial, checkpoint_size), r,
                        algorithm + " share resumed in the gap runs");
  }
}

TEST(TunerPopulation, TheReferenceGainsAreInTheFirstPopulation) {
  for (const std::string& algorithm : kAlgorithms) {
    // Stopped right after the first population's drawn members (at 120 evaluations 16, NSPSO
    // 11: the reference and the rest drawn): the reference was asked for in that batch and
    // answered from the archive, never simulated again.
    TuningJob job = zdt1_job(algorithm, 120, 6);
    const int size = automatic_population_size(job.search.algorithm, 120);
    job.free_gains.set("x0", 0.0);  // on the Pareto set: f = (0, 1)
    job.free_gains.set("x1", 0.0);
    std::atomic<bool> cancel{false};
    TuningOptions options;
    options.threads = 2;
    options.cancel = &cancel;
    int seen = 0;
    options.on_evaluation = [&](const Evaluation&) {
      if (++seen == size) cancel = true;  // the reference, then the drawn members
    };
    const TuningResult partial = run_tuning(job, kZdt1, options);
    ASSERT_EQ(partial.archive.size(), static_cast<std::size_t>(size)) << algorithm;
    EXPECT_EQ(population_run(partial).answered, 1) << algorithm;
    const TuningResult r = run_tuning(job, kZdt1, TuningOptions{});
    const std::vector<double> reference = {0.0, 0.0};
    for (const Evaluation& e : r.archive) {
      if (e.run != 0) {
        EXPECT_NE(e.x, reference) << algorithm << ": the reference re-simulated";
      }
    }
    // The reference is ZDT1's front's end f0 = 0: no one dominates it, it stays on the front.
    EXPECT_NE(std::find(r.front.begin(), r.front.end(), r.reference), r.front.end()) << algorithm;
  }
}

// ZDT1 and ZDT2 with two variables, seed 3, the automatic population (printed below). Measured
// shares of the true hypervolume: at 600 evaluations ZDT1 0.9941 (NSGA-II), 0.9954 (MOEA/D),
// 0.9969 (NSPSO), ZDT2 0.9895 (NSGA-II); at 120 ZDT1 0.8929 (NSGA-II, 16 x 6 generations). Each
// must reach the stated share: the measured one less a margin for another pagmo release's
// random streams.
struct FrontCase {
  const char* algorithm;
  const char* problem;
  int evaluations;
  double share;
};

TEST(TunerPopulation, KnownFrontsAreApproached) {
  const std::vector<FrontCase> cases = {
      {"nsga2", "zdt1", 600, 0.95}, {"moead", "zdt1", 600, 0.95}, {"nspso", "zdt1", 600, 0.95},
      {"nsga2", "zdt2", 600, 0.95}, {"nsga2", "zdt1", 120, 0.85},
  };
  for (const FrontCase& c : cases) {
    const bool zdt2 = std::string(c.problem) == "zdt2";
    TuningOptions options;
    options.threads = 2;
    const TuningResult r = run_tuning(zdt1_job(c.algorithm, c.evaluations, 6), zdt2 ? kZdt2 : kZdt1, options);
    const double truth = zdt2 ? kZdt2TrueHypervolume : kZdt1TrueHypervolume;
    std::printf("%s, %s, %d evaluations: hypervolume %.5f = %.4f of the true %.5f (%s)\n", c.problem,
                c.algorithm, c.evaluations, r.hypervolume, r.hypervolume / truth, truth,
                population_run(r).role.c_str());
    EXPECT_GT(r.hypervolume, c.share * truth) << c.problem << " " << c.algorithm << " " << c.evaluations;
    EXPECT_LE(r.hypervolume, truth + 1e-12) << c.problem << " " << c.algorithm;
  }
}

TEST(TunerPopulation, ThreeObjectivesRunAndResume) {
  for (const std::string& algorithm : kAlgorithms) {
    const TuningJob job = dtlz2_job(algorithm, 180, 9);
    TuningOptions one, two;
    one.threads = 1;
    two.threads = 2;
    const TuningResult a = run_tuning(job, kDtlz2, one);
    expect_same_archive(a, run_tuning(job, kDtlz2, two), algorithm + " dtlz2");
    EXPECT_LE(a.archive.size(), 181u) << algorithm;
    EXPECT_GT(a.hypervolume, 0.5 * kDtlz2TrueHypervolume) << algorithm;
    TuningResult partial;
    std::size_t checkpoint_size = 0;
    expect_same_archive(interrupted_and_resumed(job, 50, partial, checkpoint_size, kDtlz2), a,
                        algorithm + " dtlz2 resumed");
  }
}

/// Threads of this process (Linux: /proc/self/task).
int thread_count() {
  std::FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return -1;
  char line[256];
  int threads = -1;
  while (std::fgets(line, sizeof line, f)) {
    if (std::sscanf(line, "Threads: %d", &threads) == 1) break;
  }
  std::fclose(f);
  return threads;
}

/// The names of this process's threads (Linux: /proc/self/task/TID/comm), for a failure.
std::string thread_names() {
  std::string names;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    names += task.path().filename().string() + ":" + name + " ";
  }
  return names;
}

// pagmo links TBB, whose workers would run beside the tuner's OpenMP threads, unbounded by
// --jobs. The tuner uses no thread_bfe, islands or archipelagos, and pagmo's own checks of each
// batch (a TBB parallel_for) run with TBB held serial: after an OpenMP run has made its team,
// a population run adds no thread. Run alone (the process's first TBB user) this failed on
// the checks' parallel_for before TBB was held serial.
TEST(TunerPopulation, StartsNoThreadsOfItsOwn) {
  if (thread_count() < 0) GTEST_SKIP() << "no /proc/self/status";
  TuningOptions options;
  options.threads = 2;
  run_tuning(zdt1_job("random", 40, 6), kZdt1, options);  // OpenMP's team of 2
  const int before = thread_count();
  for (const std::string& algorithm : kAlgorithms) {
    run_tuning(zdt1_job(algorithm, 120, 6), kZdt1, options);
    EXPECT_EQ(thread_count(), before) << algorithm << "; threads " << thread_names();
  }
}

TEST(Search, PopulationAlgorithmsAreNotForMinimize) {
  for (const std::string& algorithm : kAlgorithms) {
    SearchProblem p;
    p.algorithm = search_algorithm_from_name(algorithm);
    p.start = {0.5, 0.5, 0.5};
    p.objective = sphere;
    EXPECT_TRUE(is_population(p.algorithm));
    EXPECT_THROW(minimize(p), std::invalid_argument) << algorithm;
  }
}

}  // namespace population

}  // namespace
}  // namespace feedtune
