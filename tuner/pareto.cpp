#include "pareto.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace feedtune {

namespace {

bool all_finite(const ObjectiveVector& p) {
  return std::all_of(p.begin(), p.end(), [](double v) { return std::isfinite(v); });
}

/// a <= b in every objective (a dominates b or equals it).
bool weakly_dominates(const ObjectiveVector& a, const ObjectiveVector& b) {
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (!(a[k] <= b[k])) return false;
  }
  return true;
}

bool strictly_inside(const ObjectiveVector& p, const ObjectiveVector& reference) {
  if (!all_finite(p)) return false;
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (!(p[k] < reference[k])) return false;
  }
  return true;
}

/// Area dominated by 2-D points (f0, f1) already strictly inside `reference`.
double area_2d(const std::vector<ObjectiveVector>& inside, const ObjectiveVector& reference) {
  const std::vector<int> front = non_dominated(inside);
  // Front sorted by f0 ascending has f1 descending: sum the vertical strips.
  double area = 0.0;
  for (std::size_t k = 0; k < front.size(); ++k) {
    const ObjectiveVector& p = inside[static_cast<std::size_t>(front[k])];
    const double right =
        k + 1 < front.size() ? inside[static_cast<std::size_t>(front[k + 1])][0] : reference[0];
    area += (right - p[0]) * (reference[1] - p[1]);
  }
  return area;
}

}  // namespace

bool dominates(const ObjectiveVector& a, const ObjectiveVector& b) {
  bool better = false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (!(a[k] <= b[k])) return false;
    better = better || a[k] < b[k];
  }
  return better;
}

std::vector<int> non_dominated(const std::vector<ObjectiveVector>& points) {
  std::vector<int> order;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    if (all_finite(points[static_cast<std::size_t>(i)])) order.push_back(i);
  }
  // Lexicographic order (then index): whatever dominates or equals a point comes before it.
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const ObjectiveVector& pa = points[static_cast<std::size_t>(a)];
    const ObjectiveVector& pb = points[static_cast<std::size_t>(b)];
    return std::lexicographical_compare(pa.begin(), pa.end(), pb.begin(), pb.end());
  });
  std::vector<int> front;
  if (!points.empty() && points.front().size() == 2) {
    // 2-D sweep: a point is non-dominated iff its f1 is strictly below every f1 before it.
    double best_f1 = std::numeric_limits<double>::infinity();
    for (const int i : order) {
      const double f1 = points[static_cast<std::size_t>(i)][1];
      if (f1 < best_f1) {
        front.push_back(i);
        best_f1 = f1;
      }
    }
    return front;
  }
  // A point dominated by anything is dominated by (or equal to) a point already kept: the
  // dominator comes earlier, and is itself kept or dominated by a kept point. O(n x front).
  for (const int i : order) {
    const ObjectiveVector& p = points[static_cast<std::size_t>(i)];
    const bool covered = std::any_of(front.begin(), front.end(), [&](int j) {
      return weakly_dominates(points[static_cast<std::size_t>(j)], p);
    });
    if (!covered) front.push_back(i);
  }
  return front;
}

double hypervolume(const std::vector<ObjectiveVector>& points, const ObjectiveVector& reference) {
  if (reference.size() != 2 && reference.size() != 3) {
    throw std::invalid_argument("hypervolume: " + std::to_string(reference.size()) +
                                " objectives (2 or 3 are supported)");
  }
  std::vector<ObjectiveVector> inside;
  for (const ObjectiveVector& p : points) {
    if (strictly_inside(p, reference)) inside.push_back(p);
  }
  if (reference.size() == 2) return area_2d(inside, reference);
  // 3-D: sort by f2; between successive levels z_i < z_{i+1} the dominated cross-section is
  // the 2-D area of the points with f2 <= z_i.
  const std::vector<int> front = non_dominated(inside);
  std::vector<ObjectiveVector> by_f2;
  for (const int i : front) by_f2.push_back(inside[static_cast<std::size_t>(i)]);
  std::stable_sort(by_f2.begin(), by_f2.end(),
                   [](const ObjectiveVector& a, const ObjectiveVector& b) { return a[2] < b[2]; });
  double volume = 0.0;
  std::vector<ObjectiveVector> slice;
  for (std::size_t k = 0; k < by_f2.size(); ++k) {
    slice.push_back({by_f2[k][0], by_f2[k][1]});
    const double top = k + 1 < by_f2.size() ? by_f2[k + 1][2] : reference[2];
    if (top > by_f2[k][2]) volume += area_2d(slice, reference) * (top - by_f2[k][2]);
  }
  return volume;
}

int knee_point(const std::vector<ObjectiveVector>& points, const std::vector<int>& front) {
  if (front.empty()) return -1;
  const std::size_t n = points[static_cast<std::size_t>(front.front())].size();
  std::vector<double> lo(n, std::numeric_limits<double>::infinity()),
      hi(n, -std::numeric_limits<double>::infinity());
  for (std::size_t k = 0; k < n; ++k) {
    for (const int i : front) {
      lo[k] = std::min(lo[k], points[static_cast<std::size_t>(i)][k]);
      hi[k] = std::max(hi[k], points[static_cast<std::size_t>(i)][k]);
    }
  }
  auto scaled = [&](int i, std::size_t k) {
    const double span = hi[k] - lo[k];
    return span > 0.0 ? (points[static_cast<std::size_t>(i)][k] - lo[k]) / span : 0.0;
  };
  int best = front.front();
  if (front.size() < 3) {
    auto sum = [&](int i) {
      double s = 0.0;
      for (std::size_t k = 0; k < n; ++k) s += scaled(i, k);
      return s;
    };
    for (const int i : front) {
      if (sum(i) < sum(best)) best = i;
    }
    return best;
  }
  // In 2-D the scaled extremes are (0, 1) and (1, 0): the line x + y = 1. Distance below it
  // is (1 - x - y) / sqrt(2); the knee bulges most towards the origin. In 3-D the same gap
  // below the plane x + y + z = 1.
  double best_gap = -std::numeric_limits<double>::infinity();
  for (const int i : front) {
    double gap = 1.0;
    for (std::size_t k = 0; k < n; ++k) gap -= scaled(i, k);
    if (gap > best_gap) {
      best_gap = gap;
      best = i;
    }
  }
  return best;
}

std::vector<double> hypervolume_history(const std::vector<ObjectiveVector>& points,
                                        const std::vector<bool>& include,
                                        const ObjectiveVector& reference) {
  std::vector<double> history;
  history.reserve(points.size());
  std::vector<ObjectiveVector> front;  // current non-dominated set
  double current = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ObjectiveVector& p = points[i];
    const bool counts = (include.empty() || include[i]) && strictly_inside(p, reference);
    if (counts) {
      const bool dominated = std::any_of(front.begin(), front.end(), [&](const ObjectiveVector& q) {
        return weakly_dominates(q, p);
      });
      if (!dominated) {
        std::erase_if(front, [&](const ObjectiveVector& q) { return dominates(p, q); });
        front.push_back(p);
        current = hypervolume(front, reference);
      }
    }
    history.push_back(current);
  }
  return history;
}

}  // namespace feedtune
