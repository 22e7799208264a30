#pragma once
// Sizes of a run, checked before any work starts: the sample count in 64 bits, its bounds,
// and the memory a run keeps in proportion to its length against a configurable bound.
//
// Every buffer that grows with the duration (the metrics' per-sample errors, the log, the
// gantry's learned references) is reserved once before the first sample; these functions
// estimate it from the options alone, so a run that could not finish (or would exhaust the
// machine) is refused with the estimate instead of allocating for minutes.

#include <cstdint>
#include <string>

namespace feedtune {

/// The smallest sample time a run accepts [s]. The exact contour search resolves path time to
/// 1e-12 s and the controller's sample time must match the run's to 1e-15 s: at 1e-9 s a
/// sample still spans a thousand of the search's steps, and motion controllers sample at
/// kHz to a few hundred kHz.
inline constexpr double kMinSampleTime = 1e-9;

/// The most samples one run (one controller, one gantry trial) may have. The metrics are
/// running sums whose worst-case relative rounding grows as n 2^-53 (1e-6 at 1e10), and at the
/// simulator's speed (about 1 M samples/s for two axes, 4 sub-steps, contour error on) 1e10
/// samples take about 3 hours. It is far above what the default memory bound admits (about
/// 7e7 samples); it matters when that bound is raised.
inline constexpr std::int64_t kMaxSamples = 10'000'000'000;

/// The most integration (RK4) steps one run may take: samples x substeps, x trials for the
/// gantry. At about 0.25 us a step (two axes with the contour search, 1 us a sample of 4
/// sub-steps) that is 7 hours; a larger count is a typo, not a study.
inline constexpr double kMaxSteps = 1e11;

/// Default memory bound of one command's per-sample buffers [GiB] (the scenario or trial key
/// `memory_limit_gib` raises it).
inline constexpr double kDefaultMemoryLimitGib = 2.0;
inline constexpr double kBytesPerGib = 1024.0 * 1024.0 * 1024.0;
inline constexpr double kDefaultMemoryLimitBytes = kDefaultMemoryLimitGib * kBytesPerGib;

/// Bytes of one recorded value (a double).
inline constexpr double kBytesPerValue = 8.0;
/// Bytes of one logged value once written as CSV text, kept whole before the file is written:
/// time_series_csv writes at most 20 characters a value ("{:.12g}" and a comma), and a string
/// grown by appending holds up to a fifth more than it uses.
inline constexpr double kLogTextBytesPerValue = 24.0;

/// Sample intervals of a run of `duration_s` at `sample_time_s`: round(duration / Ts), in 64
/// bits. A ratio above kMaxSamples (or not finite) gives kMaxSamples + 1, so callers compare
/// against kMaxSamples and never overflow; a negative ratio gives 0.
std::int64_t sample_count(double duration_s, double sample_time_s);

/// "1.5 GiB", "640 MiB", "3.2 TiB": binary units, three significant digits.
std::string human_bytes(double bytes);

/// Which size rule a run breaks, if any.
enum class SizeRule { kNone, kSampleTime, kSampleCount, kSteps, kMemory };

/// The outcome of a size check: the rule broken and a message that states the estimate, the
/// bound and what would help. `log_is_the_cause`: the run fits without its log.
struct SizeCheck {
  SizeRule rule = SizeRule::kNone;
  bool log_is_the_cause = false;
  std::string message;
  bool ok() const { return rule == SizeRule::kNone; }
};

/// What a run needs, for check_size().
struct SizeEstimate {
  double duration_s = 0.0;
  double sample_time_s = 0.0;
  double samples = 0.0;      ///< round(duration / Ts), as a double (no overflow)
  double steps = 0.0;        ///< integration steps of the run (see kMaxSteps)
  std::string steps_detail;  ///< how `steps` is made ("samples x substeps 4")
  double bytes = 0.0;        ///< everything kept at once [bytes]
  double log_bytes = 0.0;    ///< the part of `bytes` due to logs [bytes]
  double memory_limit_bytes = kDefaultMemoryLimitBytes;
  std::string breakdown;  ///< what `bytes` counts, for the message
};

/// The sample time rule alone (kMinSampleTime), for a reader that checks it where it reads it.
SizeCheck check_sample_time(double sample_time_s);

/// Checks the sample time, the sample count, the steps and the memory bound, in that order.
SizeCheck check_size(const SizeEstimate& estimate);

}  // namespace feedtune
