#pragma once
// Pareto geometry of two or three objectives, all minimised: the non-dominated set, the exact
// hypervolume against a reference point, and the knee of a front.

#include <vector>

namespace feedtune {

/// The objective values of one point, one per objective (2 or 3 in a tuning job). Every point
/// of one call has the same size.
using ObjectiveVector = std::vector<double>;
/// The two-objective name it had; the same type.
using ObjectivePair = ObjectiveVector;

/// True if a is no worse than b in every objective and better in at least one.
bool dominates(const ObjectiveVector& a, const ObjectiveVector& b);

/// Indices of the non-dominated points, sorted by the first objective (ties: by the next
/// objectives, then the first index). Exact duplicates keep only the lowest index. Points
/// with a non-finite value are ignored.
std::vector<int> non_dominated(const std::vector<ObjectiveVector>& points);

/// Volume (area in 2-D) dominated by `points` and bounded by `reference` (points not strictly
/// better than the reference in every objective add nothing). Exact: in 2-D a sweep over the
/// sorted front; in 3-D the front is cut into slabs between successive values of the third
/// objective, each a 2-D area times its thickness (O(n^2 log n)). Throws std::invalid_argument
/// for another dimension.
double hypervolume(const std::vector<ObjectiveVector>& points, const ObjectiveVector& reference);

/// Knee of a front (indices into `points`, as returned by non_dominated), each objective
/// scaled to [0, 1] over the front: the point with the smallest sum of scaled objectives, the
/// first in front order on a tie. In 2-D with three points or more that is the point farthest
/// below the straight line through the two extremes, (0, 1) and (1, 0). Returns -1 for an
/// empty front.
int knee_point(const std::vector<ObjectiveVector>& points, const std::vector<int>& front);

/// Hypervolume after each point is added in order (incremental: recomputed on the current
/// front whenever a point enters it).
std::vector<double> hypervolume_history(const std::vector<ObjectiveVector>& points,
                                        const std::vector<bool>& include,
                                        const ObjectiveVector& reference);

}  // namespace feedtune
