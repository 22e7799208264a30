// Frequency response of the closed loop (analysis/frequency_response.h): margins of a textbook
// loop with known answers, and the measured response of the simulated loop against the
// analytic one for PD and PID on the feed drive (tests/gantry_loop_test.cpp: on the gantry).

#include "analysis/frequency_response.h"
#include "cli_support.h"
#include "frequency_test_support.h"
#include "io/scenario_json.h"
#include "sim/learning.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <numbers>

namespace feedtune {
namespace {

constexpr double kPi = std::numbers::pi;

// L(s) = 2 / (s (s + 1) (s + 2)) at s = j 2 pi f.
Complex textbook(double f) {
  const Complex s(0.0, 2.0 * kPi * f);
  return 2.0 / (s * (s + 1.0) * (s + 2.0));
}

// Root of g on [a, b] by bisection (g(a), g(b) of opposite signs).
template <class G>
double bisect(G g, double a, double b) {
  for (int i = 0; i < 200; ++i) {
    const double m = 0.5 * (a + b);
    ((g(a) > 0) == (g(m) > 0) ? a : b) = m;
  }
  return 0.5 * (a + b);
}

TEST(LoopMargins, ATextbookLoopHasItsKnownMargins) {
  std::vector<double> f;
  std::vector<Complex> l;
  for (int i = 0; i <= 4000; ++i) {
    f.push_back(1e-3 * std::pow(10.0, 4.0 * i / 4000.0));  // 1 mHz .. 10 Hz
    l.push_back(textbook(f.back()));
  }
  const LoopMargins m = loop_margins(response_from_open_loop(f, l));
  // Phase -180 deg at w = sqrt(2), where |L| = 1/3: gain margin 20 log10 3.
  EXPECT_NEAR(m.gain_margin_db, 20.0 * std::log10(3.0), 1e-3);
  EXPECT_NEAR(m.phase_crossover_hz, std::sqrt(2.0) / (2.0 * kPi), 1e-4);
  // |L| = 1 where w sqrt(w^2 + 1) sqrt(w^2 + 4) = 2; the margin is 90 - atan w - atan w/2.
  const double wc = bisect(
      [](double w) { return w * std::sqrt(w * w + 1.0) * std::sqrt(w * w + 4.0) - 2.0; }, 0.1, 2.0);
  EXPECT_NEAR(m.gain_crossover_hz, wc / (2.0 * kPi), 1e-4);
  EXPECT_NEAR(m.phase_margin_deg, 90.0 - (std::atan(wc) + std::atan(wc / 2.0)) * 180.0 / kPi, 0.01);
  // |T| = 1/sqrt(2): |L|^2 = |1 + L|^2 / 2.
  const double wb = bisect(
      [](double w) {
        const Complex lw = textbook(w / (2.0 * kPi));
        return std::norm(lw / (1.0 + lw)) - 0.5;
      },
      0.5, 3.0);
  EXPECT_NEAR(m.bandwidth_hz, wb / (2.0 * kPi), 1e-4);
  // Modulus margin against a ten times denser search.
  double smallest = 1e9;
  for (int i = 0; i <= 40000; ++i)
    smallest =
        std::min(smallest, std::abs(1.0 + textbook(1e-3 * std::pow(10.0, 4.0 * i / 40000.0))));
  EXPECT_NEAR(m.modulus_margin, smallest, 1e-4);
  EXPECT_GT(m.modulus_margin, 0.3);
  EXPECT_LT(m.modulus_margin, 0.6);
}

TEST(LoopMargins, ALoopThatNeverCrossesHasInfiniteMargins) {
  const std::vector<double> f = {1.0, 2.0, 4.0};
  const LoopMargins m = loop_margins(
      response_from_open_loop(f, {Complex(0.5, 0.0), Complex(0.4, 0.0), Complex(0.3, 0.0)}));
  EXPECT_TRUE(std::isinf(m.gain_margin_db));
  EXPECT_TRUE(std::isinf(m.phase_margin_deg));
}

// `gain_scale` multiplies the loop gains kp, kd and ki (so L) of the type's defaults.
Scenario feed_drive_scenario(const std::string& type, const std::string& sensor, bool delay,
                             double gain_scale = 1.0) {
  nlohmann::json sensor_block = {{"kind", sensor}};
  if (sensor != "ideal") sensor_block["encoder_resolution_m"] = 5e-7;
  nlohmann::json doc = {{"name", "frequency"},
                        {"sample_time_s", 1e-4},
                        {"trajectory", {{"kind", "circle"}}},
                        {"sensor", sensor_block},
                        {"actuator", {{"computation_delay", delay}}},
                        {"controllers", {{{"name", type}, {"type", type}}}}};
  if (gain_scale != 1.0) {
    const Scenario defaults = parse_scenario(doc, "test", ".");
    const GainVector& g = defaults.controllers.front().controller->gains();
    nlohmann::json gains = nlohmann::json::object();
    for (const char* name : {"kp", "kd", "ki"}) {
      if (g.index(name) >= 0) gains[name] = g.value(g.index(name)) * gain_scale;
    }
    doc["controllers"][0]["gains"] = gains;
  }
  return parse_scenario(doc, "test", ".");
}

// The dense response's largest |S|, in dB, over 1 mHz to Nyquist.
double dense_sensitivity_peak_db(const Scenario& scenario) {
  std::vector<double> f;
  const double nyquist = 0.5 / scenario.options.sample_time_s;
  constexpr int kPoints = 200000;
  for (int i = 0; i <= kPoints; ++i)
    f.push_back(1e-3 * std::pow(nyquist / 1e-3, static_cast<double>(i) / kPoints));
  const AnalyticResponse r =
      analytic_response(scenario, *scenario.controllers.front().controller, 0, 0.01, f);
  double peak = 0.0;
  for (const Complex s : r.response.sensitivity) peak = std::max(peak, std::abs(s));
  return 20.0 * std::log10(peak);
}

struct LoopCase {
  const char* type;
  const char* sensor;
  bool delay;
};
constexpr LoopCase kLoopCases[] = {{"pd", "ideal", false},
                                   {"pd", "realistic", true},
                                   {"pid", "ideal", true},
                                   {"pid", "realistic", true},
                                   {"pd", "observer", true}};

// The peak the tuner reads is the dense response's, found to far below a grid step.
TEST(LoopFigures, TheSensitivityPeakIsTheDenseResponsesLargestSensitivity) {
  for (const LoopCase& c : kLoopCases) {
    const Scenario scenario = feed_drive_scenario(c.type, c.sensor, c.delay);
    const SensitivityPeak peak =
        sensitivity_peak(scenario, *scenario.controllers.front().controller, 0, 0.01);
    ASSERT_TRUE(peak.available) << peak.reason;
    EXPECT_TRUE(peak.closed_loop_stable);
    // 200001 log-spaced points from 1 mHz to 5 kHz are 7.7e-5 decades apart: the dense peak
    // is within 1e-4 dB of the true one, and never above it.
    const double dense = dense_sensitivity_peak_db(scenario);
    EXPECT_GE(peak.peak_db, dense - 1e-9) << c.type << " " << c.sensor;
    EXPECT_NEAR(peak.peak_db, dense, 1e-4) << c.type << " " << c.sensor;
    EXPECT_GT(peak.peak_db, 0.0);  // Bode's sensitivity integral: max |S| >= 1
  }
}

// The state map's eigenvalues are the closed loop's poles: 1 + L vanishes at each.
TEST(LoopFigures, TheClosedLoopPolesAreTheZerosOfOnePlusL) {
  for (const LoopCase& c : kLoopCases) {
    const Scenario scenario = feed_drive_scenario(c.type, c.sensor, c.delay);
    const Controller& controller = *scenario.controllers.front().controller;
    int checked = 0;
    for (const Complex p : analytic_closed_loop_poles(scenario, controller, 0, 0.01)) {
      if (std::abs(p) < 1e-9) continue;  // a pure delay state: L has its pole there too
      const Complex l = analytic_open_loop_at(scenario, controller, 0, 0.01, p);
      if (!std::isfinite(std::abs(l)) || std::abs(l) > 1e12)
        continue;  // a pole of L cancelled by the loop
      // One Newton step from p to the zero of 1 + L (L' by central differences): the zero is
      // within 1e-6 of the eigenvalue. The state map mixes metres and newtons (entries from
      // 1e-9 to 1e7), so its eigenvalues carry errors of a few 1e-8; a wrong loop (a delay
      // or a filter state too many) moves the poles by 1e-2 or more. (|1 + L| alone is no fair
      // measure: the poles near z = 1 sit beside L's own pole there, where L is steep.)
      constexpr double kH = 1e-7;
      const Complex slope = (analytic_open_loop_at(scenario, controller, 0, 0.01, p + kH) -
                             analytic_open_loop_at(scenario, controller, 0, 0.01, p - kH)) /
                            (2.0 * kH);
      EXPECT_LT(std::abs((1.0 + l) / slope), 1e-6) << c.type << " " << c.sensor << " pole " << p;
      ++checked;
    }
    EXPECT_GE(checked, 2) << c.type << " " << c.sensor;
  }
}

// The Nyquist criterion and the poles agree: scaling the loop gain by the gain margin is the
// edge of stability, found on the frequency response and on the state map alike.
TEST(LoopFigures, StabilityEndsWhereTheGainMarginSaysItDoes) {
  for (const LoopCase& c :
       {LoopCase{"pd", "realistic", true}, LoopCase{"pid", "realistic", true}}) {
    const Scenario nominal = feed_drive_scenario(c.type, c.sensor, c.delay);
    std::vector<double> f;
    for (int i = 0; i <= 20000; ++i)
      f.push_back(1e-1 * std::pow(5e4, i / 20000.0));  // 0.1 Hz .. 5 kHz
    const AnalyticResponse r =
        analytic_response(nominal, *nominal.controllers.front().controller, 0, 0.01, f);
    ASSERT_TRUE(r.closed_loop_stable);
    const LoopMargins m = loop_margins(r.response);
    ASSERT_TRUE(std::isfinite(m.gain_margin_db)) << c.type;
    const double edge = std::pow(10.0, m.gain_margin_db / 20.0);
    for (const double factor : {0.97, 1.03}) {
      const Scenario scaled = feed_drive_scenario(c.type, c.sensor, c.delay, edge * factor);
      const SensitivityPeak peak =
          sensitivity_peak(scaled, *scaled.controllers.front().controller, 0, 0.01);
      ASSERT_TRUE(peak.available) << peak.reason;
      EXPECT_EQ(peak.closed_loop_stable, factor < 1.0)
          << c.type << " at " << factor << " x the gain margin";
      if (factor > 1.0) {
        EXPECT_TRUE(std::isinf(peak.peak_db));
      } else {
        EXPECT_GT(peak.peak_db, 20.0);  // near the edge |S| is large
      }
    }
  }
}

// The measured response of the simulated loop against the analytic one, line by line.
void expect_agreement(const Scenario& scenario, double up_to_hz, double gain_db, double phase_deg,
                      double amplitude_n = 20.0, int periods = 2) {
  ExcitationOptions options;
  options.period_samples = 1 << 13;
  options.amplitude_n = amplitude_n;
  options.periods = periods;
  options.velocity_m_s = 0.05;
  const MeasuredResponse measured =
      measure_response(scenario, scenario.controllers.front(), 0, options);
  ASSERT_EQ(measured.status, RunStatus::kCompleted) << measured.reason;
  EXPECT_FALSE(measured.reversed) << measured.reason;
  EXPECT_FALSE(measured.saturated);
  const AnalyticResponse analytic =
      analytic_response(scenario, *scenario.controllers.front().controller, 0, options.velocity_m_s,
                        measured.response.frequency_hz);
  ASSERT_TRUE(analytic.available) << analytic.reason;
  const feedtune::testing::LoopAgreement agreement =
      feedtune::testing::expect_loop_responses_agree(measured.response, analytic.response,
                                                     up_to_hz, gain_db, phase_deg, "channel 0");
  EXPECT_GE(agreement.compared, 25);
}

// Ideal sensor: the loop is linear at constant velocity, so the two agree to the integrator's
// accuracy over the whole band up to 40% of the sample rate.
TEST(FrequencyResponse, MeasuredEqualsAnalyticForPdWithAnIdealSensor) {
  expect_agreement(feed_drive_scenario("pd", "ideal", false), 4000.0, 0.05, 0.5);
}

TEST(FrequencyResponse, MeasuredEqualsAnalyticForPidWithDelayAndAnEncoder) {
  // The 0.5 um encoder's quantisation is noise on the measured lines that more periods do not
  // average away: the 0.5 dB and 5 degrees hold while the position's response to each
  // line stays well above a count. At 300 N RMS (40 lines) that is up to about 750 Hz (20 N:
  // 180 Hz); the test states 600 Hz.
  expect_agreement(feed_drive_scenario("pid", "realistic", true), 600.0, 0.5, 5.0, 300.0, 2);
}

// The observer's prediction and correction are linear at constant velocity (its friction model
// linearised there like the plant's): the same 0.5 dB and 5 degrees, the encoder's counts
// limiting the band as above.
TEST(FrequencyResponse, MeasuredEqualsAnalyticForPdWithDelayAndTheObserver) {
  expect_agreement(feed_drive_scenario("pd", "observer", true), 600.0, 0.5, 5.0, 300.0, 2);
}

TEST(FrequencyResponse, TheAnalyticResponseSaysWhenItDoesNotApply) {
  const Scenario scenario = feed_drive_scenario("artsm", "ideal", false);
  const AnalyticResponse r =
      analytic_response(scenario, *scenario.controllers.front().controller, 0, 0.01, {10.0});
  EXPECT_FALSE(r.available);
  EXPECT_NE(r.reason.find("artsm"), std::string::npos) << r.reason;
}

// One trial's tracking error e = ref - pos of the first channel, from the log of `trial`.
std::vector<double> trial_error(const Scenario& scenario, int trial) {
  const TimeSeries log = feedtune::testing::logged_trial(scenario, trial);
  const auto column = [&](const std::string& name) {
    return feedtune::testing::column_index(log, name);
  };
  const std::size_t ref = column("ref_x"), pos = column("pos_x"), width = log.columns.size();
  std::vector<double> e;
  for (std::int64_t r = 0; r < log.rows(); ++r) {
    const auto row = static_cast<std::size_t>(r) * width;
    e.push_back(log.values[row + ref] - log.values[row + pos]);
  }
  return e;
}

// The learning law's per-trial map, measured on the simulated trials of a linear axis (no
// Coulomb friction) against the analytic factor: a sinusoidal force disturbance puts a line
// into trial 1's error, and trial 2's line is (1 - Q + factor) times it, read by a DFT over
// whole periods in the middle of the trial (away from the start transient and the ends the
// analysis leaves out).
TEST(LearningResponse, TheMeasuredTrialToTrialRatioIsTheAnalyticOne) {
  struct Case {
    const char* sensor;
    bool delay;
    double frequency_hz;
  };
  for (const Case& c :
       {Case{"ideal", false, 12.0}, Case{"ideal", true, 30.0}, Case{"realistic", true, 60.0}}) {
    nlohmann::json sensor = {{"kind", c.sensor}};
    if (std::string(c.sensor) == "realistic") sensor["encoder_resolution_m"] = 1e-9;
    const nlohmann::json doc = {
        {"name", "learning"},
        {"sample_time_s", 1e-4},
        {"plant", {{"axes", {{{"coulomb_n", 0.0}}}}}},
        {"trajectory", {{"kind", "circle"}, {"duration_s", 2.0}}},
        {"disturbances",
         {{{"kind", "sinusoid"}, {"amplitude_n", 200.0}, {"frequency_hz", c.frequency_hz}}}},
        {"sensor", sensor},
        {"actuator", {{"computation_delay", c.delay}}},
        {"trials", 2},
        {"learning", {{"gain", 0.8}, {"lead_samples", 5}, {"q_cutoff_hz", 80.0}}},
        {"controllers", {{{"name", "pd"}, {"type", "pd"}}}}};
    const Scenario scenario = parse_scenario(doc, "test", ".");
    const LearningResponse analytic =
        learning_response(scenario, scenario.controllers.front(), 0, 0.01, {c.frequency_hz});
    ASSERT_TRUE(analytic.available) << analytic.reason;
    const Complex predicted = analytic.residual[0] + analytic.factor[0];
    const std::vector<double> e1 = trial_error(scenario, 1), e2 = trial_error(scenario, 2);
    const double ts = scenario.options.sample_time_s;
    const auto line = [&](const std::vector<double>& e) {
      // 0.5 s to 1.5 s: whole periods of every tested frequency.
      Complex sum = 0.0;
      for (std::size_t k = 5000; k < 15000; ++k)
        sum += e[k] * std::polar(1.0, -2.0 * kPi * c.frequency_hz * static_cast<double>(k) * ts);
      return sum;
    };
    const Complex measured = line(e2) / line(e1);
    // Seen: agreement to 1e-6 (the disturbance's line dominates trial 1's error in the bin;
    // the circle's own error and the encoder's nanometre steps hardly leak into it).
    EXPECT_LT(std::abs(measured - predicted), 1e-3)
        << c.sensor << " delay " << c.delay << " at " << c.frequency_hz << " Hz: measured "
        << measured << ", analytic " << predicted;
    EXPECT_GT(std::abs(1.0 - predicted), 0.1)
        << "a line the learning changes, so the test can fail";
  }
}

TEST(LearningResponse, SaysWhenItDoesNotApply) {
  const Scenario single = feed_drive_scenario("pd", "ideal", false);
  const LearningResponse r = learning_response(single, single.controllers.front(), 0, 0.01, {10.0});
  EXPECT_FALSE(r.available);
  EXPECT_NE(r.reason.find("trials"), std::string::npos) << r.reason;
}

// Through the binary: every controller and channel of a shipped scenario, margins measured
// and computed side by side; a band without harmonics is refused before anything is written.
TEST(FrequencyCli, WritesMeasuredAndAnalyticMarginsThatAgree) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "feedtune_frequency_cli";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string out = (dir / "f.json").string();
  const std::string scenario = std::string(FEEDTUNE_SOURCE_DIR) + "/scenarios/circle.json";
  const auto r = testing::run_feedtune("frequency " + scenario + " -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("measured: GM"), std::string::npos) << r.output;
  const nlohmann::json doc = testing::read_json(out);
  EXPECT_EQ(doc["kind"], "frequency");
  ASSERT_EQ(doc["loops"].size(), 4u);  // pd and pid on x and y
  for (const auto& loop : doc["loops"]) {
    EXPECT_EQ(loop["measured"]["status"], "completed");
    EXPECT_FALSE(loop["measured"]["reversed"].get<bool>());
    ASSERT_TRUE(loop["analytic"]["available"].get<bool>()) << loop["analytic"]["reason"];
    const auto& m = loop["measured"]["margins"];
    const auto& a = loop["analytic"]["margins"];
    EXPECT_NEAR(m["phase_margin_deg"].get<double>(), a["phase_margin_deg"].get<double>(), 0.5);
    EXPECT_NEAR(m["bandwidth_hz"].get<double>() / a["bandwidth_hz"].get<double>(), 1.0, 0.02);
    EXPECT_NEAR(m["modulus_margin"].get<double>(), a["modulus_margin"].get<double>(), 0.02);
    EXPECT_EQ(loop["measured"]["response"]["frequency_hz"].size(),
              loop["measured"]["response"]["open_loop"]["magnitude_db"].size());
  }
  // A learning scenario: the learning block beside the loop that learns, a reason elsewhere.
  const std::string learning_out = (dir / "l.json").string();
  const auto l = testing::run_feedtune("frequency " + std::string(FEEDTUNE_SOURCE_DIR) +
                                       "/scenarios/learning_pd.json -o " + learning_out);
  ASSERT_EQ(l.exit_code, 0) << l.output;
  EXPECT_NE(l.output.find("learning: largest per-trial factor"), std::string::npos) << l.output;
  const nlohmann::json learning_doc = testing::read_json(learning_out);  // outlives the loop
  for (const auto& loop : learning_doc["loops"]) {
    const bool learns = loop["controller"] == "pd_learning";
    EXPECT_EQ(loop["learning"]["available"].get<bool>(), learns) << loop["learning"]["reason"];
    if (learns) {
      EXPECT_TRUE(loop["learning"]["monotonic"].get<bool>());
      EXPECT_LT(loop["learning"]["max_factor"].get<double>(), 1.0);
      EXPECT_EQ(loop["learning"]["factor"]["magnitude_db"].size(),
                loop["learning"]["frequency_hz"].size());
    }
  }
  const std::string refused = (dir / "g.json").string();
  const auto bad = testing::run_feedtune("frequency " + scenario + " --min-hz 4500 -o " + refused);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("--min-hz"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("4500"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(refused));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace feedtune
