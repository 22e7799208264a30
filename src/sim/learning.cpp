#include "sim/learning.h"

#include <fmt/format.h>

#include "core/zero_phase_filter.h"
#include "trajectory/sampled_trajectory.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feedtune {

const char* to_string(TrialAggregation a) {
  switch (a) {
    case TrialAggregation::kLast: return "last";
    case TrialAggregation::kMean: return "mean";
    case TrialAggregation::kWorst: return "worst";
  }
  return "unknown";
}

std::uint64_t mix_trial_seed(std::uint64_t seed, int trial) {
  if (trial <= 1) return seed;
  // splitmix64 of (seed, trial): trials of neighbouring seeds do not share noise.
  constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15, kMix1 = 0xBF58476D1CE4E5B9,
                          kMix2 = 0x94D049BB133111EB;
  const auto t = static_cast<std::uint64_t>(trial);
  std::uint64_t z = seed + kGolden * t;
  z = (z ^ (z >> 30)) * kMix1;
  z = (z ^ (z >> 27)) * kMix2;
  return z ^ (z >> 31);
}

std::string validate(const TrialPlan& plan, double sample_time_s) {
  if (plan.trials < 1) return fmt::format("trials {} must be >= 1", plan.trials);
  if (plan.log_trial < 0 || plan.log_trial > plan.trials) {
    return fmt::format("log trial {} must be in [0, trials = {}]", plan.log_trial, plan.trials);
  }
  const LearningOptions& l = plan.learning;
  if (!std::isfinite(l.gain)) return fmt::format("learning gain {} must be finite", l.gain);
  if (l.lead_samples < 0) return fmt::format("learning lead {} samples must be >= 0", l.lead_samples);
  if (!(l.q_cutoff_hz > 0.0) || !(l.q_cutoff_hz * sample_time_s < 0.5)) {
    return fmt::format("learning Q cutoff {} Hz must be > 0 and below the Nyquist frequency {:.6g} Hz",
                       l.q_cutoff_hz, 0.5 / sample_time_s);
  }
  return {};
}

std::vector<double> learning_update(const std::vector<double>& learned,
                                    const std::vector<double>& reference,
                                    const std::vector<double>& measured,
                                    const LearningOptions& options, double sample_time_s) {
  const std::size_t size = learned.size();
  if (reference.size() != size || measured.size() != size || size == 0) {
    throw std::invalid_argument("learning_update: signals must have the same, non-zero length");
  }
  const std::size_t n = size - 1;
  std::vector<double> next(size);
  if (options.law == LearningOptions::Law::kStandard) {
    for (std::size_t k = 0; k <= n; ++k) {
      const std::size_t lead = std::min(k + static_cast<std::size_t>(options.lead_samples), n);
      next[k] = learned[k] + options.gain * (reference[lead] - measured[lead]);
    }
    next = zero_phase_lowpass(next, options.q_cutoff_hz, sample_time_s);
  } else {
    for (std::size_t k = 0; k <= n; ++k) {
      next[k] = learned[k] + options.gain * (reference[k] + learned[k] - measured[k]);
    }
  }
  return next;
}

TrialRuns run_trials(const Plant& truth, const DisturbanceSet& disturbances,
                     const Trajectory& trajectory, const Controller& controller,
                     const SimulationOptions& options, const TrialPlan& plan, bool learn) {
  if (const std::string err = validate(plan, options.sample_time_s); !err.empty()) {
    throw std::invalid_argument(err);
  }
  TrialRuns runs;
  if (plan.trials == 1) {
    runs.trials.push_back(simulate(truth, disturbances, trajectory, controller, options));
    runs.logged_trial = options.log_every > 0 ? 1 : 0;
    return runs;
  }
  const double ts = options.sample_time_s;
  const double duration = options.duration_s > 0.0 ? options.duration_s : trajectory.duration();
  const auto n = static_cast<std::size_t>(sample_count(duration, ts));
  const auto channels = static_cast<std::size_t>(truth.channels());
  // The channels' references at the samples, the offsets learned and the measured positions.
  std::vector<std::vector<double>> reference(channels, std::vector<double>(n + 1));
  std::vector<std::vector<double>> learned(channels, std::vector<double>(n + 1, 0.0));
  std::vector<std::vector<double>> measured(channels);
  std::array<AxisReference, kMaxAxes> r{};
  for (std::size_t k = 0; k <= n; ++k) {
    truth.channel_references(trajectory.evaluate(sample_instant(static_cast<std::int64_t>(k), ts)), r.data());
    for (std::size_t c = 0; c < channels; ++c) reference[c][k] = r[c].position;
  }
  const int log_trial = plan.log_trial > 0 ? plan.log_trial : plan.trials;
  ReferenceLearning hooks;
  for (std::size_t c = 0; c < channels; ++c) {
    if (learn) hooks.offset[c] = &learned[c];
    hooks.measured[c] = &measured[c];
  }
  for (int trial = 1; trial <= plan.trials; ++trial) {
    SimulationOptions o = options;
    o.seed = mix_trial_seed(options.seed, trial);
    // Only the logged trial keeps a log; a run that stops early is logged where it stops.
    const bool logging = options.log_every > 0 && trial <= log_trial;
    if (!logging) o.log_every = 0;
    SimulationSummary s = simulate(truth, disturbances, trajectory, controller, o, &hooks);
    const bool stopped = s.status != RunStatus::kCompleted || s.interrupted;
    if (logging) {
      // The previously logged trial gives its log up to this one.
      if (!runs.trials.empty()) runs.trials.back().log = TimeSeries{};
      runs.logged_trial = trial;
    }
    runs.trials.push_back(std::move(s));
    if (stopped) break;
    if (learn && trial < plan.trials) {
      for (std::size_t c = 0; c < channels; ++c) {
        learned[c] = learning_update(learned[c], reference[c], measured[c], plan.learning, ts);
      }
    }
  }
  return runs;
}

}  // namespace feedtune
