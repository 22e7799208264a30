// Paper 000's claims, checked on the shipped reproduction scenario (results/paper000_reproduction.md).
// Claims that hold are asserted; for claims that do not hold, the test pins down what our
// simulation shows instead, so a change that alters the finding is noticed and re-reported.

#include "io/scenario_json.h"

#include <gtest/gtest.h>

#include <string>

namespace feedtune {
namespace {

struct PaperRuns {
  SimulationSummary so_rtsm, proposed;
};

const PaperRuns& paper_runs() {
  static const PaperRuns runs = [] {
    const Scenario s = load_scenario(std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/paper000_butterfly.json");
    const std::vector<ScenarioRun> r = run_scenario(s);
    PaperRuns out;
    for (const ScenarioRun& run : r) (run.controller_name == "so_rtsm" ? out.so_rtsm : out.proposed) = run.summary;
    return out;
  }();
  return runs;
}

TEST(Paper000Claims, BothRunsComplete) {
  EXPECT_EQ(paper_runs().so_rtsm.status, RunStatus::kCompleted);
  EXPECT_EQ(paper_runs().proposed.status, RunStatus::kCompleted);
}

TEST(Paper000Claims, ProposedControlIsSmoother) {
  // Holds: the proportional terminal gains cut the control's total variation and the RMS of
  // the sliding variable several-fold (about 3.5x and 5x here).
  constexpr double kMinRatio = 2.5;
  for (std::size_t axis = 0; axis < 2; ++axis) {
    const AxisMetrics& b = paper_runs().so_rtsm.metrics.axes[axis];
    const AxisMetrics& p = paper_runs().proposed.metrics.axes[axis];
    EXPECT_GT(b.control_total_variation_n / p.control_total_variation_n, kMinRatio) << axis;
    EXPECT_GT(b.signals[0].rms / p.signals[0].rms, kMinRatio) << axis;  // signal 0 is s
  }
}

TEST(Paper000Claims, TrackingIsNotSeveralTimesBetterInSimulation) {
  // Does not hold: with ideal sensors both controllers track to a few hundredths of a
  // nanometre on average; the proposed one is within a few percent of the baseline, not the
  // paper's 2-6x.
  for (std::size_t axis = 0; axis < 2; ++axis) {
    const double b = paper_runs().so_rtsm.metrics.axes[axis].tracking.mean_abs;
    const double p = paper_runs().proposed.metrics.axes[axis].tracking.mean_abs;
    EXPECT_LT(b, 1e-9) << axis;  // below a nanometre
    EXPECT_LT(p, 1e-9) << axis;
    EXPECT_GT(p / b, 0.8) << axis;
    EXPECT_LE(p, b * 1.05) << axis;
  }
}

TEST(Paper000Claims, EnergyIsEqualToWithinAPartPerThousand) {
  // Holds in sign only: the proposed controller uses a few millijoules less of ~700 J; the
  // paper's 24 J / 10 J savings do not appear. Both sit within 0.1 J of the ideal-tracking
  // floor, so there is nothing left to save.
  constexpr double kRelativeEqual = 1e-3;
  for (std::size_t axis = 0; axis < 2; ++axis) {
    const AxisEnergy& b = paper_runs().so_rtsm.metrics.axes[axis].energy;
    const AxisEnergy& p = paper_runs().proposed.metrics.axes[axis].energy;
    EXPECT_LE(p.net(), b.net()) << axis;
    EXPECT_LT(std::abs(p.net() - b.net()) / b.net(), kRelativeEqual) << axis;
    EXPECT_LT(b.excess(), 0.1) << axis;
  }
}

}  // namespace
}  // namespace feedtune
