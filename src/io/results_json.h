#pragma once
// Results JSON (format: results/README.md) and the CSV time-series log.

#include "sim/scenario.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

/// Version of the results format; readers refuse versions they do not know.
inline constexpr int kResultsSchemaVersion = 1;

/// The `context` block: date, host, git revision, build type, compiler, threads, library
/// versions. `extra` entries (for example the CLI library's version) are merged in.
nlohmann::ordered_json make_context(const nlohmann::ordered_json& extra = nlohmann::ordered_json::object());

/// Metrics of one run, named with their units (for example "rms_contour_error_um").
nlohmann::ordered_json metrics_to_json(const RunMetrics& metrics);

/// The whole results document of one `feedtune simulate`.
nlohmann::ordered_json simulation_results_json(const Scenario& scenario, const std::vector<ScenarioRun>& runs,
                                       const nlohmann::ordered_json& context);

/// Writes text to `path` atomically: a temporary file in the same folder, then rename, so a
/// reader never sees a half-written file and a failure leaves any old file untouched.
/// Creates missing parent folders. Throws std::runtime_error on I/O failure.
void write_file_atomically(const std::string& path, const std::string& text);

/// The time series as CSV: a header of column names, then one row per logged sample.
std::string time_series_csv(const TimeSeries& series);

}  // namespace feedtune
