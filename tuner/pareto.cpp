#include "pareto.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace feedtune {

bool dominates(const ObjectivePair& a, const ObjectivePair& b) {
  return a[0] <= b[0] && a[1] <= b[1] && (a[0] < b[0] || a[1] < b[1]);
}

std::vector<int> non_dominated(const std::vector<ObjectivePair>& points) {
  std::vector<int> order;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    const ObjectivePair& p = points[static_cast<std::size_t>(i)];
    if (std::isfinite(p[0]) && std::isfinite(p[1])) order.push_back(i);
  }
  // Sweep by f0 ascending (then f1, then index): a point is non-dominated iff its f1 is
  // strictly below every f1 seen before it.
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const ObjectivePair& pa = points[static_cast<std::size_t>(a)];
    const ObjectivePair& pb = points[static_cast<std::size_t>(b)];
    return pa[0] != pb[0] ? pa[0] < pb[0] : pa[1] < pb[1];
  });
  std::vector<int> front;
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

double hypervolume(const std::vector<ObjectivePair>& points, const ObjectivePair& reference) {
  std::vector<ObjectivePair> inside;
  for (const ObjectivePair& p : points) {
    if (std::isfinite(p[0]) && std::isfinite(p[1]) && p[0] < reference[0] && p[1] < reference[1]) inside.push_back(p);
  }
  const std::vector<int> front = non_dominated(inside);
  // Front sorted by f0 ascending has f1 descending: sum the vertical strips.
  double area = 0.0;
  for (std::size_t k = 0; k < front.size(); ++k) {
    const ObjectivePair& p = inside[static_cast<std::size_t>(front[k])];
    const double right = k + 1 < front.size() ? inside[static_cast<std::size_t>(front[k + 1])][0] : reference[0];
    area += (right - p[0]) * (reference[1] - p[1]);
  }
  return area;
}

int knee_point(const std::vector<ObjectivePair>& points, const std::vector<int>& front) {
  if (front.empty()) return -1;
  double lo[2], hi[2];
  for (int k = 0; k < 2; ++k) {
    lo[k] = std::numeric_limits<double>::infinity();
    hi[k] = -lo[k];
    for (const int i : front) {
      lo[k] = std::min(lo[k], points[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]);
      hi[k] = std::max(hi[k], points[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]);
    }
  }
  auto scaled = [&](int i, int k) {
    const double span = hi[k] - lo[k];
    return span > 0.0 ? (points[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] - lo[k]) / span : 0.0;
  };
  int best = front.front();
  if (front.size() < 3) {
    for (const int i : front) {
      if (scaled(i, 0) + scaled(i, 1) < scaled(best, 0) + scaled(best, 1)) best = i;
    }
    return best;
  }
  // Scaled extremes are (0, 1) and (1, 0): the line x + y = 1. Distance below it is
  // (1 - x - y) / sqrt(2); the knee bulges most towards the origin.
  double best_gap = -std::numeric_limits<double>::infinity();
  for (const int i : front) {
    const double gap = 1.0 - scaled(i, 0) - scaled(i, 1);
    if (gap > best_gap) {
      best_gap = gap;
      best = i;
    }
  }
  return best;
}

std::vector<double> hypervolume_history(const std::vector<ObjectivePair>& points,
                                        const std::vector<bool>& include, const ObjectivePair& reference) {
  std::vector<double> history;
  history.reserve(points.size());
  std::vector<ObjectivePair> front;  // current non-dominated set
  double current = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const ObjectivePair& p = points[i];
    const bool counts = (include.empty() || include[i]) && std::isfinite(p[0]) && std::isfinite(p[1]) &&
                        p[0] < reference[0] && p[1] < reference[1];
    if (counts) {
      bool dominated = false;
      for (const ObjectivePair& q : front) dominated = dominated || dominates(q, p) || q == p;
      if (!dominated) {
        std::erase_if(front, [&](const ObjectivePair& q) { return dominates(p, q); });
        front.push_back(p);
        current = hypervolume(front, reference);
      }
    }
    history.push_back(current);
  }
  return history;
}

}  // namespace feedtune
