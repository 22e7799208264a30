#pragma once
// One comparison of a measured loop response with the analytic one, line by line, shared by
// the feed drive's and the gantry's agreement tests.

#include "analysis/frequency_response.h"
#include "sim/learning.h"
#include "sim/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace feedtune::testing {

struct LoopAgreement {
  int compared = 0;        ///< lines compared (frequencies up to the limit)
  double worst_db = 0.0;   ///< largest |gain difference| over S, T, PS and L [dB]
  double worst_deg = 0.0;  ///< largest |phase difference| [deg]
};

/// Expects S, T, PS and L of `measured` within `gain_db` and `phase_deg` of `analytic` at every
/// line up to `up_to_hz` (both on the same frequencies); `label` names the loop in failures.
inline LoopAgreement expect_loop_responses_agree(const LoopResponse& measured,
                                                 const LoopResponse& analytic, double up_to_hz,
                                                 double gain_db, double phase_deg,
                                                 const std::string& label) {
  constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;
  LoopAgreement out;
  for (std::size_t i = 0; i < measured.frequency_hz.size(); ++i) {
    const double f = measured.frequency_hz[i];
    if (f > up_to_hz) break;
    const std::pair<Complex, Complex> pairs[] = {
        {measured.sensitivity[i], analytic.sensitivity[i]},
        {measured.complementary[i], analytic.complementary[i]},
        {measured.process_sensitivity[i], analytic.process_sensitivity[i]},
        {measured.open_loop[i], analytic.open_loop[i]}};
    int k = 0;
    for (const auto& [m, a] : pairs) {
      const double db = 20.0 * std::log10(std::abs(m) / std::abs(a));
      const double deg = std::remainder(std::arg(m / a) * kDegPerRad, 360.0);
      out.worst_db = std::max(out.worst_db, std::abs(db));
      out.worst_deg = std::max(out.worst_deg, std::abs(deg));
      EXPECT_NEAR(db, 0.0, gain_db) << label << " at " << f << " Hz, function " << k;
      EXPECT_NEAR(deg, 0.0, phase_deg) << label << " at " << f << " Hz, function " << k;
      ++k;
    }
    ++out.compared;
  }
  return out;
}

/// The log of learning trial `trial` (1-based) of the scenario's first controller, every sample.
inline TimeSeries logged_trial(const Scenario& scenario, int trial) {
  TrialPlan plan = scenario.trials;
  plan.log_trial = trial;
  SimulationOptions options = scenario.options;
  options.log_every = 1;
  TrialRuns runs = run_trials(*scenario.truth, scenario.disturbances, *scenario.trajectory,
                              *scenario.controllers.front().controller, options, plan, true);
  return std::move(runs.trials.at(static_cast<std::size_t>(trial - 1)).log);
}

/// The index of the log's column `name` (columns.size() when there is none).
inline std::size_t column_index(const TimeSeries& log, const std::string& name) {
  return static_cast<std::size_t>(std::find(log.columns.begin(), log.columns.end(), name) -
                                  log.columns.begin());
}

}  // namespace feedtune::testing
