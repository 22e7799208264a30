#pragma once
// Results of `feedtune frequency` (format: results/README.md, "Frequency response").

#include "analysis/frequency_response.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// One controller on one channel: what was measured and, for the linear controllers, computed.
struct ChannelAnalysis {
  std::string controller;  ///< the scenario's display name
  std::string type;
  std::string channel;
  MeasuredResponse measured;
  LoopMargins measured_margins;
  AnalyticResponse analytic;
  LoopMargins analytic_margins;
  LearningResponse learning;  ///< the learning law's trial-to-trial map (scenarios with trials)
};

nlohmann::ordered_json frequency_results_json(const Scenario& scenario, const ExcitationOptions& excitation,
                                              const std::vector<ChannelAnalysis>& analyses,
                                              const nlohmann::ordered_json& context);

}  // namespace feedtune
