#include "metrics/spectrum.h"

// Eigen's FFT module (kissfft inside): Eigen is already a dependency, so this adds none, and a
// mixed-radix FFT of a few thousand points per segment is far below the cost of the run
// it analyses.
#include <unsupported/Eigen/FFT>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

namespace feedtune {

Spectrum welch_psd(const double* signal, std::size_t samples, std::size_t stride,
                   double sample_rate_hz, std::size_t segment_length) {
  Spectrum out;
  const std::size_t n = samples;
  if (n < 2) return out;
  const std::size_t m = std::clamp<std::size_t>(segment_length, 2, n);
  const std::size_t step = std::max<std::size_t>(m / 2, 1);
  // Periodic Hann window (the DFT-even form Welch's method uses).
  std::vector<double> window(m);
  double window_power = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    window[i] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i) /
                                     static_cast<double>(m));
    window_power += window[i] * window[i];
  }
  const std::size_t bins = m / 2 + 1;
  std::vector<double> sum(bins, 0.0);
  std::vector<double> segment(m);
  std::vector<std::complex<double>> transform;
  Eigen::FFT<double> fft;
  // A real signal: only the bins 0 .. m/2 are needed (the rest mirror them).
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::size_t segments = 0;
  for (std::size_t start = 0; start + m <= n; start += step) {
    for (std::size_t i = 0; i < m; ++i) segment[i] = signal[(start + i) * stride] * window[i];
    fft.fwd(transform, segment);
    for (std::size_t k = 0; k < bins; ++k) sum[k] += std::norm(transform[k]);
    ++segments;
  }
  const double df = sample_rate_hz / static_cast<double>(m);
  // |X_k|^2 / (fs sum w^2) is the two-sided density; the bins other than DC and (for even m)
  // Nyquist also carry their negative-frequency twin.
  const double scale = 1.0 / (sample_rate_hz * window_power * static_cast<double>(segments));
  out.frequency_hz.resize(bins);
  out.density.resize(bins);
  for (std::size_t k = 0; k < bins; ++k) {
    const bool single = k == 0 || (m % 2 == 0 && k == m / 2);
    out.frequency_hz[k] = static_cast<double>(k) * df;
    out.density[k] = sum[k] * scale * (single ? 1.0 : 2.0);
  }
  return out;
}

std::size_t default_segment_length(std::size_t samples) {
  std::size_t m = 256;
  while (m * 2 <= samples / 4 && m < 8192) m *= 2;
  return std::min(m, samples);
}

double band_power_above(const Spectrum& s, double cutoff_hz) {
  if (s.frequency_hz.size() < 2) return 0.0;
  const double df = s.frequency_hz[1] - s.frequency_hz[0];
  double power = 0.0;
  for (std::size_t k = 0; k < s.density.size(); ++k) {
    if (s.frequency_hz[k] > cutoff_hz) power += s.density[k] * df;
  }
  return power;
}

Spectrum decimate_log(const Spectrum& s, std::size_t max_bins) {
  Spectrum out;
  const std::size_t n = s.density.size();
  if (n < 2 || max_bins == 0) return out;
  if (n - 1 <= max_bins) {
    out.frequency_hz.assign(s.frequency_hz.begin() + 1, s.frequency_hz.end());
    out.density.assign(s.density.begin() + 1, s.density.end());
    return out;
  }
  const double lo = std::log(s.frequency_hz[1]);
  const double hi = std::log(s.frequency_hz[n - 1]);
  const double width = (hi - lo) / static_cast<double>(max_bins);
  std::size_t k = 1;
  for (std::size_t b = 0; b < max_bins && k < n; ++b) {
    // Bin b holds the frequencies with log f below its upper edge (the last takes the rest).
    const double edge = b + 1 == max_bins ? hi : lo + width * static_cast<double>(b + 1);
    double f_sum = 0.0, d_sum = 0.0;
    std::size_t count = 0;
    while (k < n && (std::log(s.frequency_hz[k]) <= edge || b + 1 == max_bins)) {
      f_sum += s.frequency_hz[k];
      d_sum += s.density[k];
      ++count;
      ++k;
    }
    if (count == 0) continue;
    out.frequency_hz.push_back(f_sum / static_cast<double>(count));
    out.density.push_back(d_sum / static_cast<double>(count));
  }
  return out;
}

}  // namespace feedtune
