#pragma once
// Power spectral density by Welch's method (definition: results/README.md, "Spectra").

#include <cstddef>
#include <vector>

namespace feedtune {

/// A one-sided PSD: frequencies [Hz] and density [unit^2/Hz] of the same length.
struct Spectrum {
  std::vector<double> frequency_hz;
  std::vector<double> density;
};

/// Welch's PSD of the `samples` values signal[k * stride] sampled at `sample_rate_hz`
/// (the stride reads one channel of an interleaved buffer): Hann-windowed segments of
/// `segment_length` samples (clamped to the signal's length; at least 2) with 50% overlap, no
/// detrending, averaged periodograms, one-sided (the bins between DC and Nyquist doubled).
/// Scaled as a density so that sum(density) * df equals the mean over the segments of
/// sum(w^2 x^2) / sum(w^2): the signal's mean square for a stationary signal (Parseval).
/// Bins k = 0 .. segment_length / 2 at k * sample_rate_hz / segment_length. Empty for fewer
/// than 2 samples.
Spectrum welch_psd(const double* signal, std::size_t samples, std::size_t stride,
                   double sample_rate_hz, std::size_t segment_length);

/// The segment length the run metrics use for a signal of `samples` samples: the largest
/// power of two <= samples / 4 (about 7 averaged segments at 50% overlap), between 256 and
/// 8192, and never more than the signal.
std::size_t default_segment_length(std::size_t samples);

/// Integral of the density over frequencies strictly above `cutoff_hz` [unit^2] (rectangle
/// rule with the bin width: the same sum as the Parseval identity).
double band_power_above(const Spectrum& spectrum, double cutoff_hz);

/// At most `max_bins` log-spaced bins (DC dropped): each the mean frequency and mean density of
/// the original bins it holds, so the densities stay densities. Unchanged (less DC) when the
/// spectrum already has no more bins.
Spectrum decimate_log(const Spectrum& spectrum, std::size_t max_bins);

}  // namespace feedtune
