#pragma once
// The one registry of run-level metrics: what the tuner optimises, what a batch reports per
// group, table and CSV column, and the names the results JSON writes them under.
//
// A run-level metric is one number per run. It is either read from the contour block (two-axis
// runs only) or the ballbar block (circles on a planar machine), or folded over the run's
// channels from one number per channel: the worst (largest) channel, the sum over the
// channels, or the RMS over the channels.
//
// Every metric also knows where its number sits in a results record (io/results_json.h), so a
// record read back from a file or a checkpoint gives the same value as the run it was written
// from: the run-level key in the "contour" or "total" block when the record carries one, else
// the per-channel key under "axes", folded as above.

#include "metrics/metrics.h"

#include <string>
#include <vector>

namespace feedtune {

/// The run-level metrics, in registry order (the order of metric_names()).
enum class Metric {
  kRmsContourErrorUm,
  kMaxContourErrorUm,
  kMeanContourErrorUm,
  kMeanAbsErrorUm,
  kRmsErrorUm,
  kMaxAbsErrorUm,
  kEnergyNetJ,
  kEnergyCopperJ,
  kEnergyNoRegenJ,
  kEnergyExcessJ,
  kConvergenceTimeS,
  kSaturationTimeS,
  kPeakForceN,
  kControlTotalVariationN,
  kChatterBandPowerN2,
  kOvershootPercent,
  kSettlingTimeS,
  kSettlingTimeBandS,
  kCircularityUm,
  kSensitivityPeakDb,
};

/// How a metric folds one number per channel into one per run.
enum class ChannelFold {
  kContour,  ///< not per channel: the contour block's value (needs a planar plant)
  kBallbar,  ///< not per channel: the ballbar block's value (a circle on a planar plant)
  kWorst,    ///< the largest channel
  kSum,      ///< summed over the channels
  kRms,      ///< sqrt(mean over the channels of the square)
};

/// The block of a results record's "metrics" object that holds a run-level value.
enum class RecordBlock {
  kNone,     ///< no run-level key: fold the per-channel key over "axes"
  kContour,  ///< "contour"
  kTotal,    ///< "total"
  kBallbar,  ///< "ballbar"
};

struct MetricInfo {
  Metric metric;
  const char* name;  ///< the name in tuning jobs, batch stats, tables and CSV columns
  const char* unit;  ///< "um", "J", "s", "N", "N2", "percent" or "dB" (the name's suffix, lower case)
  ChannelFold fold;
  /// Metric unit per SI unit (1e6 for um): applied after the fold, so the fold sees SI values.
  double scale;
  /// The per-channel value in SI units [m, J, s, N, N^2, %] (null for kContour, kBallbar);
  /// NaN where the channel has none (the step figures of a run that is no move).
  double (*channel_value)(const AxisMetrics&);
  /// The run-level value in SI units [m] (only for kContour and kBallbar).
  double (*run_value)(const RunMetrics&);
  /// Per-channel key in a record's "axes" entries (null for kContour, kBallbar).
  const char* channel_key;
  RecordBlock block;
  const char* block_key;  ///< key in `block` (null for RecordBlock::kNone)
  bool batch_headline;    ///< a column of batch groups, the CSV and (some) the table
};

/// Every metric, in the order of the enum.
const std::vector<MetricInfo>& metric_registry();
const MetricInfo& metric_info(Metric metric);

/// Every metric name, in registry order (for error messages and docs).
const std::vector<std::string>& metric_names();
/// Throws std::invalid_argument naming the known metrics.
Metric metric_from_name(const std::string& name);
const std::string& to_string(Metric metric);
/// Whether the metric needs a planar machine (the contour error or the ballbar view).
bool needs_contour(Metric metric);

/// The metric's value for one run (NaN if the run has no contour or ballbar block and the
/// metric needs one; a fold over no channels is 0; a worst-channel fold skips NaN channels and
/// is NaN when every channel is).
double metric_value(Metric metric, const RunMetrics& metrics);

/// The batch headline metrics, in registry order.
const std::vector<Metric>& batch_headline_metrics();

}  // namespace feedtune
