// Pareto geometry in two and three objectives against brute force (issue 16): the exact 3-D
// hypervolume against a grid count on seeded random sets with ties and points outside the
// reference, the non-dominated set against the O(n^2) definition, and the tuner's
// hypervolume in the objectives' declared scale (log10 for a "log" objective) against
// figures computed by hand, with references of either sign.

#include "pareto.h"
#include "tuner.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace feedtune {
namespace {

// Sums of products of coordinate differences: the exact and the brute-force figure agree to
// rounding, a few ulps of the box's volume per term.
constexpr double kRelativeTolerance = 1e-12;

/// The dominated volume by definition: the grid of every point coordinate (and the
/// reference's) per axis cuts the box into cells; a cell is dominated when a point strictly
/// inside the reference is <= its lower corner in every objective.
double brute_force_hypervolume(const std::vector<ObjectiveVector>& points,
                               const ObjectiveVector& reference) {
  const std::size_t n = reference.size();
  std::vector<ObjectiveVector> inside;
  for (const ObjectiveVector& p : points) {
    bool in = true;
    for (std::size_t k = 0; k < n; ++k) in = in && std::isfinite(p[k]) && p[k] < reference[k];
    if (in) inside.push_back(p);
  }
  std::vector<std::vector<double>> grid(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (const ObjectiveVector& p : inside) grid[k].push_back(p[k]);
    grid[k].push_back(reference[k]);
    std::sort(grid[k].begin(), grid[k].end());
    grid[k].erase(std::unique(grid[k].begin(), grid[k].end()), grid[k].end());
  }
  std::vector<std::size_t> cell(n, 0);
  double volume = 0.0;
  while (true) {
    bool valid = true;
    for (std::size_t k = 0; k < n; ++k) valid = valid && cell[k] + 1 < grid[k].size();
    if (valid) {
      const bool covered = std::any_of(inside.begin(), inside.end(), [&](const ObjectiveVector& p) {
        for (std::size_t k = 0; k < n; ++k) {
          if (p[k] > grid[k][cell[k]]) return false;
        }
        return true;
      });
      if (covered) {
        double v = 1.0;
        for (std::size_t k = 0; k < n; ++k) v *= grid[k][cell[k] + 1] - grid[k][cell[k]];
        volume += v;
      }
    }
    std::size_t k = 0;
    while (k < n && ++cell[k] >= grid[k].size()) cell[k++] = 0;
    if (k == n) break;
  }
  return volume;
}

/// The non-dominated set by definition: not dominated by any point, and not an exact copy of
/// an earlier one; finite points only. In the order non_dominated promises (lexicographic).
std::vector<int> brute_force_front(const std::vector<ObjectiveVector>& points) {
  std::vector<int> front;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ObjectiveVector& p = points[i];
    if (!std::all_of(p.begin(), p.end(), [](double v) { return std::isfinite(v); })) continue;
    bool keep = true;
    for (std::size_t j = 0; j < points.size() && keep; ++j) {
      const ObjectiveVector& q = points[j];
      if (!std::all_of(q.begin(), q.end(), [](double v) { return std::isfinite(v); })) continue;
      keep = !dominates(q, p) && !(j < i && q == p);
    }
    if (keep) front.push_back(static_cast<int>(i));
  }
  std::stable_sort(front.begin(), front.end(), [&](int a, int b) {
    return std::lexicographical_compare(
        points[static_cast<std::size_t>(a)].begin(), points[static_cast<std::size_t>(a)].end(),
        points[static_cast<std::size_t>(b)].begin(), points[static_cast<std::size_t>(b)].end());
  });
  return front;
}

/// Seeded random sets of `dimension` objectives and `count` points: on a coarse grid of
/// values (many ties: equal coordinates and duplicate points) or continuous, some beyond the
/// reference (1, ..., 1) in one objective or more, a few with a NaN.
std::vector<ObjectiveVector> random_set(std::mt19937_64& rng, std::size_t dimension, int count,
                                        bool coarse) {
  std::uniform_real_distribution<double> u(0.0, 1.25);  // a fifth of each axis lies outside
  std::uniform_int_distribution<int> level(0, 5);
  std::uniform_int_distribution<int> rare(0, 29);
  std::vector<ObjectiveVector> points;
  for (int i = 0; i < count; ++i) {
    ObjectiveVector p(dimension);
    for (double& v : p) v = coarse ? 0.25 * level(rng) : u(rng);
    if (rare(rng) == 0) p[static_cast<std::size_t>(rare(rng)) % dimension] = NAN;
    points.push_back(p);
  }
  return points;
}

TEST(Pareto, HypervolumeAgreesWithBruteForceIn2DAnd3D) {
  std::mt19937_64 rng(16);
  for (const std::size_t dimension : {std::size_t{2}, std::size_t{3}}) {
    const ObjectiveVector reference(dimension, 1.0);
    for (int count = 1; count <= 40; ++count) {
      for (const bool coarse : {true, false}) {
        const std::vector<ObjectiveVector> points = random_set(rng, dimension, count, coarse);
        const double exact = hypervolume(points, reference);
        const double brute = brute_force_hypervolume(points, reference);
        EXPECT_NEAR(exact, brute, kRelativeTolerance * std::max(1.0, brute))
            << dimension << "-D, " << count << " points, " << (coarse ? "coarse" : "continuous");
      }
    }
  }
}

TEST(Pareto, HypervolumeOfAKnown3DSet) {
  // Three unit-offset boxes against (2, 2, 2): (0,1,1) and (1,0,1) and (1,1,0) each dominate
  // a 2 x 1 x 1 box; pairwise overlaps are 1 x 1 x 1, the triple overlap 1 x 1 x 1:
  // 3 x 2 - 3 x 1 + 1 = 4. The origin alone dominates the whole 8.
  EXPECT_DOUBLE_EQ(hypervolume({{0, 1, 1}, {1, 0, 1}, {1, 1, 0}}, {2, 2, 2}), 4.0);
  // The brute force that the random sets are checked against gives it too.
  EXPECT_DOUBLE_EQ(brute_force_hypervolume({{0, 1, 1}, {1, 0, 1}, {1, 1, 0}}, {2, 2, 2}), 4.0);
  EXPECT_DOUBLE_EQ(hypervolume({{0, 0, 0}, {1, 1, 1}}, {2, 2, 2}), 8.0);
  // A point on the reference's face (not strictly inside) adds nothing.
  EXPECT_DOUBLE_EQ(hypervolume({{0, 0, 2}}, {2, 2, 2}), 0.0);
  EXPECT_THROW(hypervolume({{0.0}}, {1.0}), std::invalid_argument);
}

TEST(Pareto, NonDominatedIn3DAgreesWithTheDefinition) {
  std::mt19937_64 rng(61);
  for (int count = 1; count <= 40; ++count) {
    for (const bool coarse : {true, false}) {
      const std::vector<ObjectiveVector> points = random_set(rng, 3, count, coarse);
      EXPECT_EQ(non_dominated(points), brute_force_front(points))
          << count << " points, " << (coarse ? "coarse" : "continuous");
    }
  }
}

TEST(Pareto, HistoryIn3DEndsAtTheTotal) {
  std::mt19937_64 rng(5);
  const std::vector<ObjectiveVector> points = random_set(rng, 3, 60, false);
  const ObjectiveVector reference{1.0, 1.0, 1.0};
  const std::vector<double> h = hypervolume_history(points, {}, reference);
  ASSERT_EQ(h.size(), points.size());
  for (std::size_t i = 1; i < h.size(); ++i) EXPECT_GE(h[i], h[i - 1]);
  EXPECT_NEAR(h.back(), hypervolume(points, reference), kRelativeTolerance);
}

TEST(Pareto, KneeIn3DHasTheSmallestSumOfScaledObjectives) {
  // Scaled to [0, 1] over the front (every span is 1): the extremes sum to 2, (0.2, 0.2, 0.2) to
  // 0.6.
  const std::vector<ObjectiveVector> p = {{0, 1, 1}, {1, 0, 1}, {1, 1, 0}, {0.2, 0.2, 0.2}};
  EXPECT_EQ(knee_point(p, non_dominated(p)), 3);
}

Evaluation evaluation(int run, int index, ObjectiveVector f) {
  Evaluation e;
  e.run = run;
  e.index = index;
  e.x = {0.5};
  e.gains = {0.5};
  e.objectives = std::move(f);
  e.feasible = true;
  e.status = "feasible";
  e.completed_fraction = 1.0;
  return e;
}

TEST(TunerHypervolume, DeclaredScaleHypervolumeOfAKnownFront) {
  // Objective 0 log, objective 1 linear; the reference gains at (10, 4), factor 2: the raw
  // reference point is (20, 8), in the declared scale (log10 10 + log10 2, 8).
  TuningJob job;
  job.objectives[0].log_scale = true;
  TuningResult r;
  r.archive = {evaluation(0, 0, {10, 4}), evaluation(1, 0, {1, 2}), evaluation(1, 1, {0.1, 6})};
  summarise_front(job, r);
  EXPECT_EQ(r.front, (std::vector<int>{2, 1}));
  ASSERT_EQ(r.reference_point.size(), 2u);
  EXPECT_DOUBLE_EQ(r.reference_point[0], 20.0);
  EXPECT_DOUBLE_EQ(r.reference_point[1], 8.0);
  EXPECT_NEAR(r.scaled_reference_point[0], std::log10(20.0), 1e-15);
  // Declared scale: front (-1, 6), (0, 2) against (log10 20, 8): strips 1 x 2 + log10(20) x 6.
  EXPECT_NEAR(r.hypervolume, 2.0 + 6.0 * std::log10(20.0), 1e-12);
  // Raw: front (0.1, 6), (1, 2) against (20, 8): strips 0.9 x 2 + 19 x 6.
  EXPECT_NEAR(r.hypervolume_raw, 0.9 * 2.0 + 19.0 * 6.0, 1e-12);
  EXPECT_NEAR(r.hypervolume_history.back(), r.hypervolume, 1e-12);
}

TEST(TunerHypervolume, TheFactorIsAppliedInTheDeclaredScale) {
  // Factor 3: the log objective's reference is log10 f + log10 3, the linear one's f + 2 |f|.
  TuningJob job;
  job.objectives[0].log_scale = true;
  job.reference_point_factor = 3.0;
  TuningResult r;
  r.archive = {evaluation(0, 0, {0.01, -2.0}), evaluation(1, 0, {0.001, -3.0})};
  summarise_front(job, r);
  EXPECT_NEAR(r.scaled_reference_point[0], std::log10(0.01) + std::log10(3.0), 1e-15);
  EXPECT_DOUBLE_EQ(r.scaled_reference_point[1], 2.0);
  EXPECT_NEAR(r.reference_point[0], 0.03, 1e-15);
  // (log10 0.001, -3) dominates the reference gains: box (log10 0.03 + 3) x (2 + 3).
  EXPECT_NEAR(r.hypervolume, (std::log10(0.03) + 3.0) * 5.0, 1e-12);
}

TEST(TunerHypervolume, ALogObjectiveAtZeroHasNoDeclaredValue) {
  // A log objective's 0 has no logarithm: the point is on the front (nothing beats it) and in
  // the raw hypervolume, but not in the declared-scale one, and it cannot be the knee.
  TuningJob job;
  job.objectives[0].log_scale = true;
  TuningResult r;
  r.archive = {evaluation(0, 0, {10, 4}), evaluation(1, 0, {0.0, 3}), evaluation(1, 1, {1, 2})};
  summarise_front(job, r);
  EXPECT_EQ(r.front, (std::vector<int>{1, 2}));
  EXPECT_EQ(r.knee, 2);
  // Declared: (0, 2) alone against (log10 20, 8). Raw: (0, 3) and (1, 2) against (20, 8).
  EXPECT_NEAR(r.hypervolume, std::log10(20.0) * 6.0, 1e-12);
  EXPECT_NEAR(r.hypervolume_raw, 1.0 * 5.0 + 19.0 * 6.0, 1e-12);
}

TEST(TunerHypervolume, ANegativeReferenceIsUsedAsGiven) {
  // Energy excess below zero: a linear objective's reference may be negative.
  TuningJob job;
  job.reference_point = ObjectiveVector{1.0, -0.5};
  TuningResult r;
  r.archive = {evaluation(0, 0, {0.8, -0.4}), evaluation(1, 0, {0.5, -1.0}),
               evaluation(1, 1, {0.2, -0.8})};
  summarise_front(job, r);
  EXPECT_EQ(r.reference_point, (ObjectiveVector{1.0, -0.5}));
  // (0.8, -0.4) lies beyond the reference; strips (0.5 - 0.2) x 0.3 + (1 - 0.5) x 0.5.
  EXPECT_NEAR(r.hypervolume, 0.3 * 0.3 + 0.5 * 0.5, 1e-12);
  EXPECT_NEAR(r.hypervolume_raw, r.hypervolume, 1e-15);
  // The default reference moves a negative reference-gains value outwards: f + |f| for factor 2.
  job.reference_point.reset();
  summarise_front(job, r);
  EXPECT_DOUBLE_EQ(r.reference_point[1], 0.0);
  EXPECT_DOUBLE_EQ(r.reference_point[0], 1.6);
}

TEST(TunerHypervolume, ThreeObjectivesInTheDeclaredScale) {
  // Objectives 0 and 2 log. Reference gains (10, 1, 100), factor 2; front (1, 0.5, 10) alone:
  // declared-scale box (log10 20 - 0) x (2 - 0.5) x (log10 200 - 1).
  TuningJob job;
  job.objectives.resize(3);
  job.objectives[0].log_scale = true;
  job.objectives[2].log_scale = true;
  TuningResult r;
  r.archive = {evaluation(0, 0, {10, 1, 100}), evaluation(1, 0, {1, 0.5, 10})};
  summarise_front(job, r);
  EXPECT_EQ(r.front, (std::vector<int>{1}));
  EXPECT_NEAR(r.hypervolume, std::log10(20.0) * 1.5 * (std::log10(200.0) - 1.0), 1e-12);
  EXPECT_NEAR(r.hypervolume_raw, 19.0 * 1.5 * 190.0, 1e-9);
}

}  // namespace
}  // namespace feedtune
