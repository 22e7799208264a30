#pragma once
// `feedtune frequency SCENARIO.json`: the closed loop's frequency response of every controller
// on every channel, measured on the simulated loop and, for PD and PID on the feed drive,
// computed (analysis/frequency_response.h).

#include "analysis/frequency_response.h"

#include <CLI/CLI.hpp>

#include <string>

namespace feedtune {

struct FrequencyArguments {
  std::string scenario;
  std::string output;  ///< default results/<scenario name>_frequency.json; "-" for stdout
  ExcitationOptions excitation;
  bool force = false;
  bool quiet = false;
};

CLI::App* register_frequency(CLI::App& app, FrequencyArguments& args);
int run_frequency(const FrequencyArguments& args);

}  // namespace feedtune
