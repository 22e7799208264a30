#include "sim/run_size.h"

#include <fmt/format.h>

#include <cmath>

namespace feedtune {

std::int64_t sample_count(double duration_s, double sample_time_s) {
  const double ratio = std::round(duration_s / sample_time_s);
  // Compared as doubles: kMaxSamples (1e10) is exact in a double, and the comparison is false
  // for NaN, so no out-of-range value ever reaches the conversion.
  if (!(ratio <= static_cast<double>(kMaxSamples))) return kMaxSamples + 1;
  if (!(ratio > 0.0)) return 0;
  return static_cast<std::int64_t>(ratio);
}

std::string human_bytes(double bytes) {
  static const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  std::size_t u = 0;
  while (bytes >= 1024.0 && u + 1 < std::size(units)) {
    bytes /= 1024.0;
    ++u;
  }
  return fmt::format("{:.3g} {}", bytes, units[u]);
}

SizeCheck check_sample_time(double sample_time_s) {
  SizeCheck c;
  if (!(sample_time_s >= kMinSampleTime)) {
    c.rule = SizeRule::kSampleTime;
    c.message = fmt::format(
        "sample time {:.4g} s must be >= {:.0e} s (the contour search resolves path time to "
        "1e-12 s; a shorter sample is not meaningful)",
        sample_time_s, kMinSampleTime);
  }
  return c;
}

SizeCheck check_size(const SizeEstimate& e) {
  if (SizeCheck c = check_sample_time(e.sample_time_s); !c.ok()) return c;
  SizeCheck c;
  if (!(e.samples <= static_cast<double>(kMaxSamples))) {
    c.rule = SizeRule::kSampleCount;
    c.message = fmt::format(
        "{:.4g} samples ({} s at sample_time_s {} s, about {} in memory) exceed the bound of "
        "{:.0e} samples per run: shorten the duration or raise sample_time_s",
        e.samples, e.duration_s, e.sample_time_s, human_bytes(e.bytes),
        static_cast<double>(kMaxSamples));
    return c;
  }
  if (!(e.steps <= kMaxSteps)) {
    c.rule = SizeRule::kSteps;
    c.message = fmt::format(
        "{:.4g} integration steps ({}) exceed the bound of {:.0e} steps per run: fewer substeps "
        "or trials, a shorter duration or a larger sample_time_s",
        e.steps, e.steps_detail, kMaxSteps);
    return c;
  }
  if (!(e.bytes <= e.memory_limit_bytes)) {
    c.rule = SizeRule::kMemory;
    c.log_is_the_cause = e.bytes - e.log_bytes <= e.memory_limit_bytes;
    c.message = fmt::format(
        "{:.4g} samples ({} s at sample_time_s {} s) need about {} in memory ({}), more "
        "than the bound of {} (memory_limit_gib {:.4g}): {}, or raise memory_limit_gib",
        e.samples, e.duration_s, e.sample_time_s, human_bytes(e.bytes), e.breakdown,
        human_bytes(e.memory_limit_bytes), e.memory_limit_bytes / kBytesPerGib,
        c.log_is_the_cause  ? "log fewer samples (a larger --log-every) or none"
        : e.log_bytes > 0.0 ? "shorten the duration, raise sample_time_s or log fewer samples (a "
                              "larger --log-every)"
                            : "shorten the duration or raise sample_time_s");
  }
  return c;
}

}  // namespace feedtune
