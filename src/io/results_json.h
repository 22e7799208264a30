#pragma once
// Results JSON (format: results/README.md) and the CSV time-series log.

#include "io/output_files.h"
#include "metrics/metric_registry.h"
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

/// Metrics of one run, named with their units (for example "rms_contour_error_um"): per channel
/// under "axes", the contour block, the energy totals. The keys shared with the run-level
/// metrics are the registry's (metrics/metric_registry.h).
nlohmann::ordered_json metrics_to_json(const RunMetrics& metrics);

/// A run-level metric read from a "metrics" object written by metrics_to_json (a job record's,
/// possibly read back from a checkpoint): the registry's key in the contour or total block, or
/// its per-channel key folded over "axes" (channels without the number are skipped). NaN when
/// the number is absent (null metrics, no contour block).
double metric_from_json(const nlohmann::ordered_json& metrics, Metric metric);

/// The run's spectra (RunMetrics::spectra) for the `simulate` results: per entry the signal,
/// its axis (none for the contour error), the density's unit and the decimated bins.
nlohmann::ordered_json spectra_json(const RunMetrics& metrics);

/// The ballbar's polar view for the `simulate` results: angle [deg] and radial deviation [um].
nlohmann::ordered_json ballbar_polar_json(const RunMetrics& metrics);

/// Learning trials of one run: per trial (1-based) its status, reason and metrics.
nlohmann::ordered_json trials_to_json(const std::vector<SimulationSummary>& trials);

/// The whole results document of one `feedtune simulate`.
nlohmann::ordered_json simulation_results_json(const Scenario& scenario, const std::vector<ScenarioRun>& runs,
                                       const nlohmann::ordered_json& context);


/// The time series as CSV: a header of column names, then one row per logged sample.
std::string time_series_csv(const TimeSeries& series);

}  // namespace feedtune
