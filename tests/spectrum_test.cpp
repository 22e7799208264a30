// Welch's PSD (src/metrics/spectrum.h) on signals whose spectrum is known, and the run
// spectra and chattering figure the recorder derives from it.

#include "metrics/spectrum.h"
#include "metrics/metrics.h"
#include "trajectory/builtin.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace feedtune {
namespace {

constexpr double kFs = 10000.0;  // [Hz]
constexpr std::size_t kSamples = 1 << 17;
constexpr std::size_t kSegment = 4096;  // df = 2.44 Hz, 63 segments at 50% overlap
// Power of a tone and level of a white floor from 63 averaged Hann periodograms: the estimate's
// relative scatter is about 1/sqrt(63 x bins summed), well under the brief's 5%.
constexpr double kPowerTol = 0.05;
// The Hann main lobe is 4 bins wide: the tone's power is summed over +-3 bins.
constexpr int kLobeBins = 3;
// Parseval holds exactly for the windowed segments: rounding only.
constexpr double kExactTol = 1e-12;
// Against the plain mean square a stationary signal differs by the window's edge weighting:
// a statistical fraction of a percent at this length.
constexpr double kMeanSquareTol = 0.01;

std::vector<double> tone_plus_noise(double amplitude, double f0, double sigma, unsigned seed) {
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> x(kSamples);
  for (std::size_t k = 0; k < kSamples; ++k) {
    x[k] = amplitude * std::sin(2.0 * std::numbers::pi * f0 * static_cast<double>(k) / kFs + 0.3) +
           noise(engine);
  }
  return x;
}

double mean_square(const std::vector<double>& x) {
  double s = 0.0;
  for (double v : x) s += v * v;
  return s / static_cast<double>(x.size());
}

// Tones between bins and on a bin, at several levels against the noise: the peak is within one
// bin of the tone, the lobe's power is A^2/2 and the floor is sigma^2 / (fs / 2).
TEST(Spectrum, WelchFindsAToneAndTheWhiteNoiseFloor) {
  for (const double f0 : {123.4, 400.0 * kFs / kSegment, 2718.3}) {
    for (const auto& [amplitude, sigma] : {std::pair{1.0, 0.1}, std::pair{0.05, 0.2}}) {
      const std::vector<double> x = tone_plus_noise(amplitude, f0, sigma, 7);
      const Spectrum s = welch_psd(x.data(), x.size(), 1, kFs, kSegment);
      ASSERT_EQ(s.density.size(), kSegment / 2 + 1);
      const double df = s.frequency_hz[1];
      EXPECT_NEAR(df, kFs / kSegment, 1e-12);
      const auto peak = static_cast<std::size_t>(
          std::max_element(s.density.begin(), s.density.end()) - s.density.begin());
      EXPECT_LE(std::abs(s.frequency_hz[peak] - f0), df) << f0;
      // The floor: the mean density away from the tone.
      double floor_sum = 0.0;
      std::size_t floor_bins = 0;
      for (std::size_t k = 1; k + 1 < s.density.size(); ++k) {
        if (std::abs(static_cast<double>(k) - static_cast<double>(peak)) > 20) {
          floor_sum += s.density[k];
          ++floor_bins;
        }
      }
      const double floor = floor_sum / static_cast<double>(floor_bins);
      const double white = sigma * sigma / (kFs / 2.0);
      EXPECT_NEAR(floor, white, kPowerTol * white) << f0 << " " << amplitude;
      double lobe = 0.0;
      for (int k = -kLobeBins; k <= kLobeBins; ++k) {
        lobe += (s.density[static_cast<std::size_t>(static_cast<int>(peak) + k)] - floor) * df;
      }
      const double tone = amplitude * amplitude / 2.0;
      EXPECT_NEAR(lobe, tone, kPowerTol * tone) << f0 << " " << amplitude;
      RecordProperty("tone_power_ratio_" + std::to_string(static_cast<int>(f0)) + "_" +
                         std::to_string(static_cast<int>(1000 * amplitude)),
                     std::to_string(lobe / tone));
    }
  }
}

// Parseval: the integral of the density is the mean over the segments of sum(w^2 x^2)/sum(w^2)
// (exactly), and the mean square of a stationary signal (closely); with an odd segment length
// too (no Nyquist bin), and strided reads give the same spectrum as a packed copy.
TEST(Spectrum, IntegralOfTheDensityIsTheMeanSquare) {
  const std::vector<double> x = tone_plus_noise(0.7, 333.3, 0.3, 11);
  for (const std::size_t m : {kSegment, std::size_t{1001}}) {
    const Spectrum s = welch_psd(x.data(), x.size(), 1, kFs, m);
    double integral = 0.0;
    for (double d : s.density) integral += d * (kFs / static_cast<double>(m));
    double weighted = 0.0, window_power = 0.0;
    std::size_t segments = 0;
    for (std::size_t start = 0; start + m <= x.size(); start += m / 2, ++segments) {
      for (std::size_t i = 0; i < m; ++i) {
        const double w = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                              static_cast<double>(m));
        weighted += w * w * x[start + i] * x[start + i];
        if (segments == 0) window_power += w * w;
      }
    }
    weighted /= window_power * static_cast<double>(segments);
    EXPECT_NEAR(integral, weighted, kExactTol * weighted) << m;
    EXPECT_NEAR(integral, mean_square(x), kMeanSquareTol * mean_square(x)) << m;
    EXPECT_NEAR(band_power_above(s, -1.0), integral, kExactTol * integral);
  }
  std::vector<double> interleaved(2 * x.size(), -5.0);
  for (std::size_t k = 0; k < x.size(); ++k) interleaved[2 * k + 1] = x[k];
  const Spectrum packed = welch_psd(x.data(), x.size(), 1, kFs, kSegment);
  const Spectrum strided = welch_psd(interleaved.data() + 1, x.size(), 2, kFs, kSegment);
  EXPECT_EQ(packed.density, strided.density);
}

// The band power above a cutoff holds the tones above it and not those below.
TEST(Spectrum, BandPowerAboveACutoffCountsOnlyTheTonesAboveIt) {
  std::vector<double> x(kSamples);
  for (std::size_t k = 0; k < kSamples; ++k) {
    const double t = static_cast<double>(k) / kFs;
    x[k] = 3.0 * std::sin(2.0 * std::numbers::pi * 50.3 * t) +
           0.5 * std::sin(2.0 * std::numbers::pi * 901.7 * t);
  }
  const Spectrum s = welch_psd(x.data(), x.size(), 1, kFs, kSegment);
  const double above = band_power_above(s, 200.0);
  EXPECT_NEAR(above, 0.125, kPowerTol * 0.125);  // 0.5^2 / 2
  EXPECT_NEAR(band_power_above(s, 20.0), 4.5 + 0.125, kPowerTol * 4.625);
}

// Decimation keeps at most the asked bins, increasing frequencies, and the mean level of a
// flat density.
TEST(Spectrum, LogDecimationKeepsFewBinsAndTheLevel) {
  Spectrum flat;
  for (std::size_t k = 0; k <= 8192; ++k) {
    flat.frequency_hz.push_back(static_cast<double>(k) * 0.5);
    flat.density.push_back(2.0);
  }
  const Spectrum d = decimate_log(flat, 512);
  EXPECT_LE(d.density.size(), 512u);
  EXPECT_GT(d.density.size(), 256u);
  EXPECT_TRUE(std::is_sorted(d.frequency_hz.begin(), d.frequency_hz.end()));
  EXPECT_GT(d.frequency_hz.front(), 0.0);
  for (double v : d.density) EXPECT_DOUBLE_EQ(v, 2.0);
  const Spectrum small = decimate_log(welch_psd(flat.density.data(), 600, 1, kFs, 256), 512);
  EXPECT_EQ(small.density.size(), 128u);  // 129 bins less DC
}

// The recorder's chattering figure is the force PSD's power above the scenario's cutoff: a
// force tone above it counts, one below does not.
TEST(Spectrum, TheChatteringFigureIsTheForcePowerAboveTheCutoff) {
  const TrajectoryPtr path = make_circle(CircleOptions{});
  MetricsOptions options;
  options.chatter_cutoff_hz = 200.0;
  const double ts = 1.0 / kFs;
  const std::int64_t n = 20000;
  MetricsRecorder recorder(options, *path, 2, n + 1, ts, {}, false);
  AxisReference ref[2] = {};
  for (std::int64_t k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) * ts;
    const double q[2] = {0.0, 0.0};
    recorder.record_position(t, path->evaluate(t), ref, q, Eigen::Vector2d::Zero());
    if (k == n) break;
    const double u[2] = {10.0 * std::sin(2.0 * std::numbers::pi * 30.1 * t),
                         2.0 * std::sin(2.0 * std::numbers::pi * 707.3 * t)};
    recorder.record_control(u, u, nullptr);
  }
  const RunMetrics m = recorder.finish(static_cast<double>(n) * ts);
  EXPECT_LT(m.axes[0].chatter_band_power_n2, 1e-3 * 50.0);  // leakage of the 50 N^2 tone only
  EXPECT_NEAR(m.axes[1].chatter_band_power_n2, 2.0, kPowerTol * 2.0);
  // Per channel: tracking error and force; no contour on a non-planar run.
  ASSERT_EQ(m.spectra.size(), 4u);
  for (const NamedSpectrum& s : m.spectra) EXPECT_LE(s.spectrum.density.size(), kSpectrumBins);
}

}  // namespace
}  // namespace feedtune
