#pragma once
// An estimator's raw residuals per log, channel and sample, with the statistics both models take
// of them. A channel is one measured signal: the feed drive's axis (one channel per fit), the
// gantry's three carriages.

#include <cstddef>
#include <vector>

#include "identification/statistics.h"

namespace feedtune {

struct ResidualSet {
  /// raw[log][channel][sample]: the residual before weighting (N or m), 0 where absent.
  std::vector<std::vector<std::vector<double>>> raw;
  /// present[log][channel][sample]: 1 where the residual is fitted.
  std::vector<std::vector<std::vector<char>>> present;

  /// Zeros for logs of `samples` samples with `channels` channels, every presence `present_value`.
  void reset(const std::vector<int>& samples, int channels, char present_value);
  std::size_t logs() const { return raw.size(); }
  std::size_t channels() const { return raw.empty() ? 0 : raw.front().size(); }
  /// Channel `c` of every log joined, with `gap` absent samples between consecutive logs (so that
  /// lagged products never pair samples of two logs when gap exceeds the lag).
  void joined(std::size_t c, std::size_t gap, std::vector<double>& r, std::vector<char>& p) const;
  /// Present entries over logs, channels and samples.
  int present_count() const;
  /// Per log and sample: 1 where any channel is present.
  std::vector<std::vector<char>> samples_with_data() const;
};

/// Per channel: the robust noise scale of the present residuals (statistics.h), at least `floor`.
std::vector<double> robust_scales(const ResidualSet& r, double floor);

/// Per channel: root mean square of the present residuals; `count` gets their total number.
std::vector<double> rms_present(const ResidualSet& r, int& count);

/// Per channel: the Ljung-Box test of `lags` lags at `stride` samples over the joined logs.
std::vector<WhitenessTest> whiteness(const ResidualSet& r, int lags, int stride);

/// The longest, over channels, of the first lag at which the residual autocorrelation falls below
/// 0.1 (searched on a growing grid up to `max_lag`) [samples].
double correlation_length(const ResidualSet& r, int max_lag);

}  // namespace feedtune
