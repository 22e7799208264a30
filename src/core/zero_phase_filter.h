#pragma once
// The one zero-phase low-pass: identification filters its logs with it, and paper 001's learning
// law its Q filter.

#include <vector>

namespace feedtune {

/// Zero-phase low-pass: a second-order Butterworth at cutoff_hz (bilinear, pre-warped), run
/// forward then backward (so |H|^2, fourth order, no phase). The ends are padded by odd
/// reflection over two cutoff periods and the filter starts in steady state, which keeps the
/// end transients short; identification still discards two cutoff periods at each end.
std::vector<double> zero_phase_lowpass(const std::vector<double>& x, double cutoff_hz,
                                       double sample_time_s);

}  // namespace feedtune
