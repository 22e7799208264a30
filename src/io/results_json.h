#pragma once
// Results JSON (format: results/README.md) and the CSV time-series log.

#include "io/output_files.h"
#include "sim/scenario.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// Version of the results format; readers refuse versions they do not know.
inline constexpr int kResultsSchemaVersion = 1;

/// The program's version, git revision and build type, as compiled in.
const char* feedtune_version();
const char* feedtune_git_revision();
const char* feedtune_build_type();

/// The `context` block: date, host, git revision, build type, compiler, threads, library
/// versions. `extra` entries (for example the CLI library's version) are merged in.
nlohmann::ordered_json make_context(const nlohmann::ordered_json& extra = nlohmann::ordered_json::object());

/// Metrics of one run, named with their units (for example "rms_contour_error_um").
nlohmann::ordered_json metrics_to_json(const RunMetrics& metrics);

/// Learning trials of one run: per trial (1-based) its status, reason and metrics.
nlohmann::ordered_json trials_to_json(const std::vector<SimulationSummary>& trials);

/// The whole results document of one `feedtune simulate`.
nlohmann::ordered_json simulation_results_json(const Scenario& scenario, const std::vector<ScenarioRun>& runs,
                                       const nlohmann::ordered_json& context);


/// The time series as CSV: a header of column names, then one row per logged sample.
std::string time_series_csv(const TimeSeries& series);

}  // namespace feedtune
