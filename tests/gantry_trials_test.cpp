// Paper 001 on the gantry: the learning update and its Q filter, and the paper's claims on the
// shipped trial scenarios (results/paper001_reproduction.md).

#include "core/zero_phase_filter.h"
#include "io/scenario_json.h"
#include "sim/learning.h"
#include "sim/scenario.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>

namespace feedtune {
namespace {

constexpr double kTs = 5e-5;

double rms(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v * v;
  return std::sqrt(s / static_cast<double>(x.size()));
}

TEST(GantryLearning, ZeroPhaseLowPassPassesLowAndStopsHighFrequencies) {
  const std::size_t n = 40000;
  std::vector<double> low(n), high(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * kTs;
    low[k] = std::sin(2 * std::numbers::pi * 2.0 * t);
    high[k] = std::sin(2 * std::numbers::pi * 2000.0 * t);
  }
  const std::vector<double> low_in = low;
  low = zero_phase_lowpass(low, 40.0, kTs);
  high = zero_phase_lowpass(high, 40.0, kTs);
  // Away from the ends: no phase shift (so no delay), gain ~1 at 2 Hz, ~(40/2000)^4 at 2 kHz.
  double worst = 0.0;
  for (std::size_t k = n / 4; k < 3 * n / 4; ++k) worst = std::max(worst, std::abs(low[k] - low_in[k]));
  EXPECT_LT(worst, 1e-3);
  std::vector<double> mid(high.begin() + n / 4, high.begin() + 3 * n / 4);
  EXPECT_LT(rms(mid), 1e-5);
}

// A carriage that follows its (modified) reference exactly but whose encoder adds a fixed
// high-frequency error: y_k = r + w_k + noise. The ideal learning law should not feed the noise
// back trial after trial.
std::vector<double> learned_after(int trials, const LearningOptions& options, double* noise_rms) {
  const std::size_t n = 20000;
  std::vector<double> r(n + 1), noise(n + 1), w(n + 1, 0.0);
  for (std::size_t k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * kTs;
    r[k] = 0.02 * std::sin(2 * std::numbers::pi * t);
    noise[k] = 1e-6 * std::sin(2 * std::numbers::pi * 3000.0 * t + 0.3);
  }
  *noise_rms = rms(noise);
  for (int trial = 0; trial < trials; ++trial) {
    std::vector<double> y(n + 1);
    for (std::size_t k = 0; k <= n; ++k) y[k] = r[k] + w[k] + noise[k];
    w = learning_update(w, r, y, options, kTs);
  }
  return w;
}

TEST(GantryLearning, QFilterDoesNotAmplifyInjectedHighFrequencyError) {
  LearningOptions standard;
  double noise_rms = 0.0;
  const double after5 = rms(learned_after(5, standard, &noise_rms));
  const std::vector<double> w30 = learned_after(30, standard, &noise_rms);
  const double after30 = rms(w30);
  // The 3 kHz error is filtered out, not learned: away from the ends nothing of it remains ...
  const std::size_t n = w30.size();
  const std::vector<double> middle(w30.begin() + static_cast<std::ptrdiff_t>(n / 4),
                                   w30.begin() + static_cast<std::ptrdiff_t>(3 * n / 4));
  std::printf("learned after 30 trials: rms %.3g of the error's, %.3g in the middle half\n",
              after30 / noise_rms, rms(middle) / noise_rms);
  EXPECT_LT(rms(middle), 1e-3 * noise_rms);
  // ... and what remains over the whole trial is the filter's end transient (the zero-phase
  // filter keeps each end's value, here one sample of the error): a few percent.
  EXPECT_LT(after30, 0.05 * noise_rms);
  EXPECT_LT(after30, 2.0 * after5 + 1e-12);  // and does not grow with trials
}

TEST(GantryLearning, AsPublishedLawAccumulatesTheNoiseEveryTrial) {
  // The printed law w_{k+1} = w_k + l (r_k - y_k), with r_k = r + w_k the modified reference,
  // adds -l * noise every trial: the learned offset grows linearly with the trial count.
  LearningOptions printed;
  printed.law = LearningOptions::Law::kAsPublished;
  double noise_rms = 0.0;
  const double after5 = rms(learned_after(5, printed, &noise_rms));
  const double after30 = rms(learned_after(30, printed, &noise_rms));
  EXPECT_NEAR(after5, 5.0 * noise_rms, 1e-3 * noise_rms);
  EXPECT_NEAR(after30, 30.0 * noise_rms, 1e-3 * noise_rms);
}

double mean_rms_error(const SimulationSummary& s) {
  const std::vector<AxisMetrics>& a = s.metrics.axes;
  return (a[0].tracking.rms + a[1].tracking.rms + a[2].tracking.rms) / 3.0;
}

struct PaperRuns {
  std::vector<ScenarioRun> runs;  // C1, C2, C3
};

PaperRuns run_paper_scenario(const std::string& file, int trials = 0,
                             LearningOptions::Law law = LearningOptions::Law::kStandard) {
  Scenario s = load_scenario(std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/gantry/" + file);
  if (trials > 0) s.trials.trials = trials;
  s.trials.learning.law = law;
  return PaperRuns{run_scenario(s)};
}

class Paper001Claims : public ::testing::TestWithParam<std::string> {};

TEST_P(Paper001Claims, WithoutLearningC2IsFarWorse) {
  // Holds: after 6 trials the learning controllers track several times better than C2.
  const PaperRuns r = run_paper_scenario(GetParam());
  const double c1 = mean_rms_error(r.runs[0].trials.back());
  const double c2 = mean_rms_error(r.runs[1].trials.back());
  const double c3 = mean_rms_error(r.runs[2].trials.back());
  EXPECT_GT(c2, 5.0 * c1);
  EXPECT_GT(c2, 3.0 * c3);
  // C2 does not learn: every trial is the same.
  EXPECT_EQ(mean_rms_error(r.runs[1].trials.front()), c2);
}

TEST_P(Paper001Claims, C1ErrorFallsOverTheTrials) {
  // Holds: the error falls at every trial, most in the second one.
  const PaperRuns r = run_paper_scenario(GetParam());
  const std::vector<SimulationSummary>& t = r.runs[0].trials;
  ASSERT_EQ(t.size(), 6u);
  for (std::size_t k = 1; k < t.size(); ++k) EXPECT_LT(mean_rms_error(t[k]), mean_rms_error(t[k - 1])) << k;
  EXPECT_LT(mean_rms_error(t.back()), 0.05 * mean_rms_error(t.front()));
}

TEST_P(Paper001Claims, C1BestThenC3ThenC2) {
  // Holds with the paper's gains: after 6 trials C1 < C3 < C2 on both tasks.
  const PaperRuns r = run_paper_scenario(GetParam());
  const double c1 = mean_rms_error(r.runs[0].trials.back());
  const double c2 = mean_rms_error(r.runs[1].trials.back());
  const double c3 = mean_rms_error(r.runs[2].trials.back());
  EXPECT_LT(c1, c3);
  EXPECT_LT(c3, c2);
}

INSTANTIATE_TEST_SUITE_P(Shipped, Paper001Claims, ::testing::Values("paper001_circle.json", "paper001_heart.json"),
                         [](const auto& param_info) { return param_info.param.substr(0, param_info.param.size() - 5); });

TEST(Paper001Learning, StableOverThirtyTrialsWithQAndDivergentAsPublished) {
  // With Q the error keeps falling to trial 30; the printed law grows without bound.
  const PaperRuns q = run_paper_scenario("paper001_circle.json", 30);
  const std::vector<SimulationSummary>& t = q.runs[0].trials;
  ASSERT_EQ(t.size(), 30u);
  EXPECT_LT(mean_rms_error(t.back()), mean_rms_error(t[5]));
  const PaperRuns printed = run_paper_scenario("paper001_circle.json", 30, LearningOptions::Law::kAsPublished);
  const std::vector<SimulationSummary>& p = printed.runs[0].trials;
  EXPECT_GT(mean_rms_error(p.back()), 100.0 * mean_rms_error(t.back()));
}

}  // namespace
}  // namespace feedtune
