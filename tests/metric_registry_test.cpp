// The run-level metric registry (src/metrics/metric_registry.h): the one list of names, units
// and channel folds that the tuner, the batch columns and the results JSON share.

#include "metrics/metric_registry.h"
#include "io/batch_results.h"
#include "io/results_json.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <iterator>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace feedtune {
namespace {

// Values go through a metre -> micrometre product and sums of a few terms: a few ulps.
constexpr double kRelTol = 1e-12;

std::vector<Metric> all_metrics() {
  std::vector<Metric> all;
  for (const MetricInfo& m : metric_registry()) all.push_back(m.metric);
  return all;
}

// Two channels and a contour with round numbers (SI units), and what each metric must read.
RunMetrics known_run() {
  RunMetrics m;
  AxisMetrics x, y;
  x.channel = "x";
  x.tracking = {1e-6, 2e-6, 5e-6};
  x.convergence_time_s = 0.1;
  x.energy.copper = 1.0;
  x.energy.mechanical = 2.0;
  x.energy.no_regen_mechanical = 2.5;
  x.energy.ideal = 2.75;
  x.control_total_variation_n = 10.0;
  x.peak_force_n = 30.0;
  x.saturation_time_s = 0.01;
  x.chatter_band_power_n2 = 2.0;
  x.has_step = true;
  x.step.overshoot_percent = 4.0;
  x.step.settling_time_2pct_s = 0.05;
  x.step.settling_time_band_s = 0.07;
  x.has_loop = true;
  x.closed_loop_stable = true;
  x.sensitivity_peak_db = 4.5;
  y.channel = "y";
  y.tracking = {3e-6, 4e-6, 4e-6};
  y.convergence_time_s = 0.3;
  y.energy.copper = 0.5;
  y.energy.mechanical = 1.0;
  y.energy.no_regen_mechanical = 1.5;
  y.energy.ideal = 1.0;
  y.control_total_variation_n = 5.0;
  y.peak_force_n = 20.0;
  y.saturation_time_s = 0.0;
  y.chatter_band_power_n2 = 3.0;
  // y does not move: its relative step figures are undefined and the fold skips them.
  y.has_step = true;
  y.step.overshoot_percent = NAN;
  y.step.settling_time_2pct_s = NAN;
  y.step.settling_time_band_s = 0.02;
  y.has_loop = true;
  y.closed_loop_stable = true;
  y.sensitivity_peak_db = 5.5;
  m.axes = {x, y};
  m.has_contour = true;
  m.contour.exact = {0.5e-6, 1e-6, 2e-6};
  m.has_ballbar = true;
  m.ballbar.circularity_m = 3e-6;
  return m;
}

double expected(Metric metric) {
  switch (metric) {
    case Metric::kRmsContourErrorUm:
      return 1.0;
    case Metric::kMaxContourErrorUm:
      return 2.0;
    case Metric::kMeanContourErrorUm:
      return 0.5;
    case Metric::kMeanAbsErrorUm:
      return 3.0;  // worst channel
    case Metric::kRmsErrorUm:
      return std::sqrt(10.0);  // sqrt((2^2 + 4^2) / 2)
    case Metric::kMaxAbsErrorUm:
      return 5.0;  // worst channel
    case Metric::kEnergyNetJ:
      return 4.5;  // (1 + 2) + (0.5 + 1)
    case Metric::kEnergyCopperJ:
      return 1.5;
    case Metric::kEnergyNoRegenJ:
      return 5.5;  // (1 + 2.5) + (0.5 + 1.5)
    case Metric::kEnergyExcessJ:
      return 0.75;  // (3 - 2.75) + (1.5 - 1)
    case Metric::kConvergenceTimeS:
      return 0.3;
    case Metric::kSaturationTimeS:
      return 0.01;
    case Metric::kPeakForceN:
      return 30.0;
    case Metric::kControlTotalVariationN:
      return 15.0;  // summed
    case Metric::kChatterBandPowerN2:
      return 3.0;  // worst channel
    case Metric::kOvershootPercent:
      return 4.0;  // the moving channel (y's NaN skipped)
    case Metric::kSettlingTimeS:
      return 0.05;
    case Metric::kSettlingTimeBandS:
      return 0.07;
    case Metric::kCircularityUm:
      return 3.0;
    case Metric::kSensitivityPeakDb:
      return 5.5;  // worst channel
  }
  return NAN;
}

void expect_near_rel(double actual, double want, const std::string& what) {
  EXPECT_NEAR(actual, want, kRelTol * std::abs(want)) << what;
}

TEST(MetricRegistry, NamesAndRecordKeysAreUniqueAndTheEnumIndexesTheRegistry) {
  std::set<std::string> names, channel_keys, block_keys;
  for (std::size_t i = 0; i < metric_registry().size(); ++i) {
    const MetricInfo& m = metric_registry()[i];
    EXPECT_EQ(static_cast<std::size_t>(m.metric), i) << m.name;
    EXPECT_TRUE(names.insert(m.name).second) << "duplicate name " << m.name;
    // The name ends in its unit, as every results key does.
    const std::string suffix = std::string("_") + m.unit;
    std::string lower_suffix;
    for (const char c : suffix)
      lower_suffix += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    EXPECT_TRUE(std::string(m.name).ends_with(lower_suffix)) << m.name << " unit " << m.unit;
    const bool run_level = m.fold == ChannelFold::kContour || m.fold == ChannelFold::kBallbar;
    EXPECT_EQ(run_level, needs_contour(m.metric)) << m.name;
    EXPECT_EQ(run_level, m.channel_key == nullptr) << m.name;
    EXPECT_EQ(run_level, m.run_value != nullptr) << m.name;
    EXPECT_EQ(m.block == RecordBlock::kNone, m.block_key == nullptr) << m.name;
    if (m.fold == ChannelFold::kContour) {
      EXPECT_EQ(m.block, RecordBlock::kContour) << m.name;
    }
    if (m.fold == ChannelFold::kBallbar) {
      EXPECT_EQ(m.block, RecordBlock::kBallbar) << m.name;
    }
    if (m.channel_key) {
      EXPECT_TRUE(channel_keys.insert(m.channel_key).second) << m.channel_key;
    }
    if (m.block_key) {
      EXPECT_TRUE(block_keys.insert(std::to_string(static_cast<int>(m.block)) + m.block_key).second)
          << m.block_key;
    }
    EXPECT_EQ(to_string(m.metric), m.name);
    EXPECT_EQ(metric_from_name(m.name), m.metric);
  }
  EXPECT_EQ(metric_names().size(), metric_registry().size());
}

// The tuner reads its metric names through the registry; what tuner/README.md documents and
// what a refusal lists are exactly the registry's names.
TEST(MetricRegistry, EveryTunerMetricNameIsInTheRegistry) {
  std::ifstream in(std::string(FEEDTUNE_SOURCE_DIR) + "/tuner/README.md");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t from = text.find("Metrics (per scenario");
  ASSERT_NE(from, std::string::npos);
  const std::size_t to = text.find("Definitions:", from);
  ASSERT_NE(to, std::string::npos);
  const std::string paragraph = text.substr(from, to - from);
  std::vector<std::string> documented;
  // Every `name` in backticks made of lower-case letters, digits and underscores.
  for (std::size_t open = paragraph.find('`'); open != std::string::npos;) {
    const std::size_t close = paragraph.find('`', open + 1);
    if (close == std::string::npos) break;
    const std::string word = paragraph.substr(open + 1, close - open - 1);
    const bool is_name =
        !word.empty() &&
        word.find_first_not_of("abcdefghijklmnopqrstuvwxyz_0123456789") == std::string::npos;
    if (is_name) documented.push_back(word);
    open = paragraph.find('`', close + 1);
  }
  EXPECT_EQ(documented, metric_names());

  try {
    metric_from_name("rms_contour_error");
    ADD_FAILURE() << "an unknown name was accepted";
  } catch (const std::invalid_argument& e) {
    for (const std::string& n : metric_names())
      EXPECT_NE(std::string(e.what()).find(n), std::string::npos) << n;
  }
}

TEST(MetricRegistry, AKnownRunGivesTheExpectedValuesFromTheRunAndFromItsRecord) {
  const RunMetrics run = known_run();
  const nlohmann::ordered_json json = metrics_to_json(run);
  for (const Metric metric : all_metrics()) {
    expect_near_rel(metric_value(metric, run), expected(metric), to_string(metric));
    // A record read back (a checkpoint) gives the same number.
    expect_near_rel(metric_from_json(json, metric), expected(metric),
                    to_string(metric) + " from JSON");
  }
  // The batch headline is the registry's headline metrics of the record, in registry order.
  const std::vector<double> h = headline(nlohmann::ordered_json{{"metrics", json}});
  ASSERT_EQ(h.size(), batch_headline_metrics().size());
  for (std::size_t c = 0; c < h.size(); ++c) {
    expect_near_rel(h[c], expected(batch_headline_metrics()[c]),
                    to_string(batch_headline_metrics()[c]));
  }
}

TEST(MetricRegistry, ContourMetricsAreAbsentWithoutAContourAndEverythingWithoutMetrics) {
  RunMetrics run = known_run();
  run.has_contour = false;
  run.has_ballbar = false;
  const nlohmann::ordered_json json = metrics_to_json(run);
  for (const Metric metric : all_metrics()) {
    EXPECT_EQ(std::isnan(metric_value(metric, run)), needs_contour(metric)) << to_string(metric);
    EXPECT_EQ(std::isnan(metric_from_json(json, metric)), needs_contour(metric))
        << to_string(metric);
    EXPECT_TRUE(std::isnan(metric_from_json(nlohmann::ordered_json(), metric)))
        << to_string(metric);
  }
  for (const double v : headline(nlohmann::ordered_json{{"metrics", nullptr}}))
    EXPECT_TRUE(std::isnan(v));
}

// A run that is no point-to-point move has no step figures: NaN from the run and from its
// record alike (a tuning job on such a scenario sees no number, not a perfect 0).
TEST(MetricRegistry, StepMetricsAreAbsentWithoutAMove) {
  RunMetrics run = known_run();
  for (AxisMetrics& a : run.axes) a.has_step = false;
  const nlohmann::ordered_json json = metrics_to_json(run);
  for (const Metric metric :
       {Metric::kOvershootPercent, Metric::kSettlingTimeS, Metric::kSettlingTimeBandS}) {
    EXPECT_TRUE(std::isnan(metric_value(metric, run))) << to_string(metric);
    EXPECT_TRUE(std::isnan(metric_from_json(json, metric))) << to_string(metric);
  }
}

}  // namespace
}  // namespace feedtune
