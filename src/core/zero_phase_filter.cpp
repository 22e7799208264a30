#include "core/zero_phase_filter.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>

namespace feedtune {

std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double cutoff_hz, double ts) {
  const std::size_t n = x.size();
  if (n < 2) return x;
  const double k = std::tan(std::numbers::pi * cutoff_hz * ts);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k * k);
  const double b0 = k * k * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - std::numbers::sqrt2 * k + k * k) * norm;

  const auto pad =
      std::min<std::size_t>(n - 1, static_cast<std::size_t>(std::ceil(2.0 / (cutoff_hz * ts))));
  std::vector<double> ext(n + 2 * pad);
  for (std::size_t i = 0; i < pad; ++i) ext[i] = 2.0 * x[0] - x[pad - i];
  for (std::size_t i = 0; i < n; ++i) ext[pad + i] = x[i];
  for (std::size_t i = 0; i < pad; ++i) ext[pad + n + i] = 2.0 * x[n - 1] - x[n - 2 - i];

  // Direct form II transposed, started in the steady state of its first input.
  const auto run = [&](std::vector<double>& s) {
    double z2 = (b2 - a2) * s[0];
    double z1 = (b1 - a1) * s[0] + z2;
    for (double& v : s) {
      const double in = v;
      const double out = b0 * in + z1;
      z1 = b1 * in - a1 * out + z2;
      z2 = b2 * in - a2 * out;
      v = out;
    }
  };
  run(ext);
  std::reverse(ext.begin(), ext.end());
  run(ext);
  std::reverse(ext.begin(), ext.end());
  return std::vector<double>(ext.begin() + static_cast<std::ptrdiff_t>(pad),
                             ext.begin() + static_cast<std::ptrdiff_t>(pad + n));
}

}  // namespace feedtune
