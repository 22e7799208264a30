#include "identification/residual_set.h"

#include <algorithm>
#include <cmath>

namespace feedtune {

void ResidualSet::reset(const std::vector<int>& samples, int channels, char present_value) {
  raw.assign(samples.size(), {});
  present.assign(samples.size(), {});
  for (std::size_t l = 0; l < samples.size(); ++l) {
    const auto n = static_cast<std::size_t>(samples[l]);
    raw[l].assign(static_cast<std::size_t>(channels), std::vector<double>(n, 0.0));
    present[l].assign(static_cast<std::size_t>(channels), std::vector<char>(n, present_value));
  }
}

void ResidualSet::joined(std::size_t c, std::size_t gap, std::vector<double>& r,
                         std::vector<char>& p) const {
  r.clear();
  p.clear();
  for (std::size_t l = 0; l < raw.size(); ++l) {
    if (l > 0) {
      r.insert(r.end(), gap, 0.0);
      p.insert(p.end(), gap, 0);
    }
    r.insert(r.end(), raw[l][c].begin(), raw[l][c].end());
    p.insert(p.end(), present[l][c].begin(), present[l][c].end());
  }
}

int ResidualSet::present_count() const {
  int n = 0;
  for (const auto& log : present) {
    for (const auto& channel : log) n += static_cast<int>(std::count(channel.begin(), channel.end(), 1));
  }
  return n;
}

std::vector<std::vector<char>> ResidualSet::samples_with_data() const {
  std::vector<std::vector<char>> any(present.size());
  for (std::size_t l = 0; l < present.size(); ++l) {
    any[l].assign(present[l].empty() ? 0 : present[l].front().size(), 0);
    for (const auto& channel : present[l]) {
      for (std::size_t k = 0; k < channel.size(); ++k)
        any[l][k] = static_cast<char>(any[l][k] | channel[k]);
    }
  }
  return any;
}

std::vector<double> robust_scales(const ResidualSet& r, double floor) {
  std::vector<double> scale(r.channels());
  std::vector<double> joined;
  std::vector<char> present;
  for (std::size_t c = 0; c < scale.size(); ++c) {
    r.joined(c, 0, joined, present);
    scale[c] = std::max(robust_sigma(joined, present), floor);
  }
  return scale;
}

std::vector<double> rms_present(const ResidualSet& r, int& count) {
  std::vector<double> rms(r.channels());
  count = 0;
  for (std::size_t c = 0; c < rms.size(); ++c) {
    double ss = 0.0;
    int n = 0;
    for (std::size_t l = 0; l < r.logs(); ++l) {
      for (std::size_t k = 0; k < r.raw[l][c].size(); ++k) {
        if (!r.present[l][c][k]) continue;
        ss += r.raw[l][c][k] * r.raw[l][c][k];
        ++n;
      }
    }
    rms[c] = std::sqrt(ss / std::max(1, n));
    count += n;
  }
  return rms;
}

std::vector<WhitenessTest> whiteness(const ResidualSet& r, int lags, int stride) {
  std::vector<WhitenessTest> tests(r.channels());
  std::vector<double> joined;
  std::vector<char> present;
  for (std::size_t c = 0; c < tests.size(); ++c) {
    r.joined(c, static_cast<std::size_t>(stride * (lags + 1)), joined, present);
    tests[c] = ljung_box(joined, present, lags, stride);
  }
  return tests;
}

double correlation_length(const ResidualSet& r, int max_lag) {
  double longest = 1.0;
  std::vector<double> joined;
  std::vector<char> present;
  for (std::size_t c = 0; c < r.channels(); ++c) {
    r.joined(c, 1, joined, present);
    int lag = 1;
    while (lag < max_lag && std::abs(autocorrelation(joined, present, lag)) >= 0.1)
      lag = std::max(lag + 1, static_cast<int>(std::ceil(lag * 1.25)));
    longest = std::max(longest, static_cast<double>(std::min(lag, max_lag)));
  }
  return longest;
}

}  // namespace feedtune
