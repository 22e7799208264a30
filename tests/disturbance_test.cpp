// Disturbance components: the band-limited random force's phasor evaluation against the sum it
// stands for (a long-double reference), its RMS and its band.

#include "disturbance/disturbance.h"
#include "metrics/spectrum.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

namespace feedtune {
namespace {

// sum_k sin(w_k t + p_k) in long double, from the same phases (std::mt19937_64 as the
// constructor draws them) and the same w_k = w_0 + k dw.
long double reference_sum(double f_min_hz, double f_max_hz, int tones, std::uint64_t seed, double t) {
  std::mt19937_64 engine(seed);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  const long double two_pi = 2.0L * std::numbers::pi_v<long double>;
  const long double w0 = two_pi * f_min_hz;
  const long double dw = tones == 1 ? 0.0L : two_pi * (f_max_hz - f_min_hz) / (tones - 1);
  long double sum = 0.0L;
  for (int k = 0; k < tones; ++k) {
    const long double p = phase(engine);
    sum += std::sin((w0 + static_cast<long double>(k) * dw) * static_cast<long double>(t) + p);
  }
  return sum;
}

TEST(RandomDisturbance, PhasorSumEqualsTheToneByToneSum) {
  struct Case {
    double f_min, f_max;
    int tones;
  };
  // The shipped default (64 tones), a single tone, a non-multiple of the four chains, a band
  // of one frequency, and a wide band with many tones.
  const std::vector<Case> cases = {{1.0, 100.0, 64}, {5.0, 5.0, 1}, {20.0, 400.0, 7},
                                   {3.0, 3.0, 5},       {0.5, 2000.0, 257}};
  std::mt19937_64 times(11);
  for (const Case& c : cases) {
    const double rms = 30.0;
    const RandomDisturbance d(rms, c.f_min, c.f_max, c.tones, 7);
    const double amplitude = rms * std::sqrt(2.0 / c.tones);
    for (const double horizon : {1.0, 100.0}) {
      std::uniform_real_distribution<double> at(0.0, horizon);
      double worst_phasor = 0.0, worst_direct = 0.0;
      for (int i = 0; i < 2000; ++i) {
        const double t = i == 0 ? 0.0 : at(times);
        const long double exact = reference_sum(c.f_min, c.f_max, c.tones, 7, t);
        const double phasor = d.evaluate(t, AxisReference{}).exogenous / amplitude;
        worst_phasor = std::max(worst_phasor, static_cast<double>(std::abs(phasor - exact)));
        worst_direct = std::max(worst_direct, static_cast<double>(std::abs(d.direct_sum(t) - exact)));
      }
      std::printf("[ random   ] %4d tones %6.1f-%6.1f Hz, t <= %5.0f s: |phasor - exact| %.3g, "
                  "|direct - exact| %.3g (in tone amplitudes)\n",
                  c.tones, c.f_min, c.f_max, horizon, worst_phasor, worst_direct);
      // Both carry the rounding of the phase arguments (an ulp of w t: 2e-10 rad at 2 kHz and
      // 100 s); the phasor's grows with k instead. Measured, it is never the larger by more
      // than 13% (and mostly the smaller).
      EXPECT_LE(worst_phasor, 1.5 * worst_direct + 1e-14 * c.tones) << c.tones << " tones";
    }
  }
}

TEST(RandomDisturbance, HasItsRmsAndStaysInItsBand) {
  const double rms = 30.0, fs = 10000.0;
  const RandomDisturbance d(rms, 10.0, 100.0, 64, 3);
  std::vector<double> force(200000);
  double square = 0.0;
  for (std::size_t i = 0; i < force.size(); ++i) {
    force[i] = d.evaluate(static_cast<double>(i) / fs, AxisReference{}).exogenous;
    square += force[i] * force[i];
  }
  // Over 20 s the tones (spaced 1.43 Hz) are nearly orthogonal: the mean square is N A^2 / 2.
  EXPECT_NEAR(std::sqrt(square / static_cast<double>(force.size())), rms, 0.02 * rms);
  const Spectrum s = welch_psd(force.data(), force.size(), 1, fs, 8192);
  double total = 0.0, outside = 0.0;
  const double df = s.frequency_hz[1] - s.frequency_hz[0];
  for (std::size_t k = 0; k < s.density.size(); ++k) {
    total += s.density[k] * df;
    // The Hann window leaks a few bins (df = 1.2 Hz) past the band's edges.
    if (s.frequency_hz[k] < 10.0 - 4.0 * df || s.frequency_hz[k] > 100.0 + 4.0 * df) outside += s.density[k] * df;
  }
  EXPECT_NEAR(total, rms * rms, 0.03 * rms * rms);
  EXPECT_LT(outside, 1e-4 * total);
}

}  // namespace
}  // namespace feedtune
