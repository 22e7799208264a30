#include "lanes/kernels.h"

namespace feedtune {

// The kernels of each instruction set (kernels.inc), declared here without xsimd.
#define FEEDTUNE_DECLARE_LANE_KERNELS(isa)                                                    \
  namespace isa {                                                                             \
  void advance_feed_drive_axis(std::size_t runs, FeedDriveAxisLanes& axis, double h,         \
                               int substeps);                                                \
  void pd_law(std::size_t runs, const ChannelLanes& c, const LaneValues& kp,                 \
              const LaneValues& kd, LaneValues& force);                                      \
  void pid_law(std::size_t runs, const ChannelLanes& c, PidLanes& pid, double sample_time_s); \
  void rtsm_law(std::size_t runs, const ChannelLanes& c, RtsmLanes& law, double sample_time_s); \
  void lane_maths(LaneFunction function, const LaneValues& x, const LaneValues& y,           \
                  LaneValues& out);                                                           \
  }
FEEDTUNE_DECLARE_LANE_KERNELS(lanes_baseline)
FEEDTUNE_DECLARE_LANE_KERNELS(lanes_avx2)
#undef FEEDTUNE_DECLARE_LANE_KERNELS

namespace {

bool cpu_has_avx2() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

// Chosen once: the two give the same bits, AVX2 in about half the time.
const bool kAvx2 = cpu_has_avx2();

}  // namespace

void advance_feed_drive_axis(std::size_t runs, FeedDriveAxisLanes& axis, double h, int substeps) {
  if (kAvx2) return lanes_avx2::advance_feed_drive_axis(runs, axis, h, substeps);
  lanes_baseline::advance_feed_drive_axis(runs, axis, h, substeps);
}

void pd_law(std::size_t runs, const ChannelLanes& c, const LaneValues& kp, const LaneValues& kd,
            LaneValues& force) {
  if (kAvx2) return lanes_avx2::pd_law(runs, c, kp, kd, force);
  lanes_baseline::pd_law(runs, c, kp, kd, force);
}

void pid_law(std::size_t runs, const ChannelLanes& c, PidLanes& pid, double sample_time_s) {
  if (kAvx2) return lanes_avx2::pid_law(runs, c, pid, sample_time_s);
  lanes_baseline::pid_law(runs, c, pid, sample_time_s);
}

void rtsm_law(std::size_t runs, const ChannelLanes& c, RtsmLanes& law, double sample_time_s) {
  if (kAvx2) return lanes_avx2::rtsm_law(runs, c, law, sample_time_s);
  lanes_baseline::rtsm_law(runs, c, law, sample_time_s);
}

std::string lane_instruction_set() { return kAvx2 ? "avx2" : "baseline"; }

bool lane_maths(const std::string& instruction_set, LaneFunction function, const LaneValues& x,
                const LaneValues& y, LaneValues& out) {
  if (instruction_set == "avx2") {
    if (!kAvx2) return false;
    lanes_avx2::lane_maths(function, x, y, out);
    return true;
  }
  lanes_baseline::lane_maths(function, x, y, out);
  return true;
}

}  // namespace feedtune
