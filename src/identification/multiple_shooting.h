#pragma once
// The simulation error's multiple-shooting layout, the same for every model: each log cut into
// segments of `segment_s`, one state block per segment (the model's kState values, started from
// the log), and one residual block per segment that ties it to the next segment of its log.

#include <ceres/ceres.h>

#include <array>
#include <cstddef>
#include <vector>

#include "identification/estimation_support.h"
#include "identification/sandwich.h"

namespace feedtune {

template <int kState>
struct ShootingLayout {
  using State = std::array<double, static_cast<std::size_t>(kState)>;
  struct Segment {
    int log = 0, first = 0, length = 0;
    std::size_t state = 0;  ///< index into states
  };
  std::vector<Segment> segments;
  std::vector<State> states;            ///< the problem's state blocks (one per segment)
  std::vector<std::size_t> first_state;  ///< per log: its first segment's state

  /// The segment after j continues the same log (so continuity ties them).
  bool has_next(std::size_t j) const {
    return j + 1 < segments.size() && segments[j + 1].log == segments[j].log;
  }
  /// The problem's columns: theta's p, then every state block's.
  int columns(int p) const { return p + kState * static_cast<int>(states.size()); }
  /// Degrees of freedom the fit spends: theta's free parameters and every state.
  int fitted(int free_theta) const { return free_theta + kState * static_cast<int>(states.size()); }
  /// Each log's initial state (its first segment's state).
  std::vector<State> initial_states() const {
    std::vector<State> s;
    for (const std::size_t i : first_state) s.push_back(states[i]);
    return s;
  }
};

/// Segments of `segment_s` over logs of `samples[l]` samples at `sample_time_s[l]`, each state
/// started at state_at(log, first sample).
template <int kState, class StateAt>
ShootingLayout<kState> shooting_layout(const std::vector<int>& samples,
                                       const std::vector<double>& sample_time_s, double segment_s,
                                       const StateAt& state_at) {
  ShootingLayout<kState> layout;
  for (std::size_t l = 0; l < samples.size(); ++l) {
    const std::vector<int> starts =
        segment_starts(samples[l], segment_samples(segment_s, sample_time_s[l]));
    layout.first_state.push_back(layout.states.size());
    for (std::size_t j = 0; j < starts.size(); ++j) {
      const int end = j + 1 < starts.size() ? starts[j + 1] : samples[l];
      layout.segments.push_back(
          {static_cast<int>(l), starts[j], end - starts[j], layout.states.size()});
      layout.states.push_back(state_at(l, starts[j]));
    }
  }
  return layout;
}

/// Adds segment j's residual block to `problem` and returns its record for the sandwich. The
/// autodiff functor `segment` of (s_j, phi) writes `data_rows` data residuals and, when the
/// segment has a next one, its weighted end state (ShootingCost: `end_weight` times the next
/// state is subtracted from it).
template <class SegmentFunctor, int kState, int P>
ResidualBlock add_shooting_block(ceres::Problem& problem, ShootingLayout<kState>& layout,
                                 std::size_t j, const SegmentFunctor& segment, int data_rows,
                                 const std::array<double, static_cast<std::size_t>(kState)>& end_weight,
                                 double* phi) {
  const auto& s = layout.segments[j];
  ResidualBlock b;
  b.log = s.log;
  b.first_sample = s.first;
  b.data_rows = data_rows;
  const int state_column = P + kState * static_cast<int>(s.state);
  if (layout.has_next(j)) {
    b.cost = new ShootingCost<SegmentFunctor, kState, P>(new SegmentFunctor(segment), data_rows,
                                                         end_weight);
    b.parameters = {layout.states[s.state].data(), layout.states[s.state + 1].data(), phi};
    b.column = {state_column, state_column + kState, 0};
  } else {
    b.cost = new ceres::AutoDiffCostFunction<SegmentFunctor, ceres::DYNAMIC, kState, P>(
        new SegmentFunctor(segment), data_rows);
    b.parameters = {layout.states[s.state].data(), phi};
    b.column = {state_column, 0};
  }
  problem.AddResidualBlock(b.cost, nullptr, b.parameters);
  return b;
}

}  // namespace feedtune
