#pragma once
// Two-objective Pareto geometry (both objectives minimised): the non-dominated set, the exact
// hypervolume against a reference point, and the knee of a front.

#include <array>
#include <vector>

namespace feedtune {

using ObjectivePair = std::array<double, 2>;

/// True if a is no worse than b in both objectives and better in at least one.
bool dominates(const ObjectivePair& a, const ObjectivePair& b);

/// Indices of the non-dominated points, sorted by the first objective (ties: the first
/// index). Exact duplicates keep only the lowest index. Non-finite points are ignored.
std::vector<int> non_dominated(const std::vector<ObjectivePair>& points);

/// Area dominated by `points` and bounded by `reference` (points not strictly better than the
/// reference in both objectives add nothing). Exact: a sweep over the sorted front.
double hypervolume(const std::vector<ObjectivePair>& points, const ObjectivePair& reference);

/// Knee of a front (indices into `points`, as returned by non_dominated): the point farthest
/// from the straight line through the two extreme points, after scaling each objective to
/// [0, 1] over the front. With fewer than three points, the one with the smallest sum of
/// scaled objectives. Returns -1 for an empty front.
int knee_point(const std::vector<ObjectivePair>& points, const std::vector<int>& front);

/// Hypervolume after each point is added in order (incremental, O(n * front size)).
std::vector<double> hypervolume_history(const std::vector<ObjectivePair>& points,
                                        const std::vector<bool>& include, const ObjectivePair& reference);

}  // namespace feedtune
