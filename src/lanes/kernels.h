#pragma once
// The lockstep lane kernels: the feed drive's sample interval and the PD, PID and RTSM laws for
// kMaxLanes closed loops at once (plant/feed_drive_plant.cpp, controller/pid.cpp,
// controller/recursive_terminal_smc.cpp gather each lane's values into these structs and
// scatter the results). One lane of a kernel is the whole of that model's computation, so a
// single run (simulate()) is the one-lane case and gives the same bits as in a group.
//
// Plain arrays in and out, no xsimd here: the kernels are compiled twice (kernels.inc), for
// x86-64's baseline (SSE2) and for AVX2, and the one the CPU runs best is chosen once at
// start-up; both give the same bits. The arithmetic runs in xsimd batches; tanh and pow are
// the C library's, lane by lane (lanes.h says why), so the lanes keep the scalar engine's bits.

#include "core/signals.h"

#include <array>
#include <string>

namespace feedtune {

/// One double per lane.
using LaneValues = std::array<double, kMaxLanes>;

/// c v + L f(v) of each lane's axis model (feed_drive.h): friction_force() lane by lane.
struct FrictionLaneValues {
  LaneValues viscous{}, coulomb{};  ///< c [N s/m], L [N]
  LaneValues velocity_scale{};      ///< v_s of the smooth shape [m/s] (1 on sign lanes)
  LaneValues sign_shape{};          ///< 1 on lanes whose shape is kSign, else 0
  bool any_sign = false;
};

/// One axis of the feed drive over one sample interval (FeedDrivePlant::advance).
struct FeedDriveAxisLanes {
  LaneValues mass{};
  FrictionLaneValues friction;
  LaneValues exogenous{}, k_q{}, k_v{}, k_a{};  ///< the held disturbance (AxisDisturbance)
  LaneValues force{};                           ///< tau, held [N]
  LaneValues q{}, v{};                          ///< in: at the interval's start; out: at its end
  /// Out: the interval's energy quadratures (AxisEnergy's mechanical to disturbance terms).
  LaneValues mechanical{}, no_regen{}, viscous_work{}, coulomb_work{}, disturbance_work{};
};
/// `substeps` RK4 steps of h [s] of m q'' + c q' + L f(q') + d = tau, lane by lane.
/// Every kernel computes the first `runs` lanes (1 to kMaxLanes); the others are idle.
void advance_feed_drive_axis(std::size_t runs, FeedDriveAxisLanes& axis, double h, int substeps);

/// What a channel law sees of one channel (ControllerInput) and its nominal axis model.
struct ChannelLanes {
  LaneValues rp{}, rv{}, ra{};  ///< reference position, velocity, acceleration
  LaneValues yp{}, yv{}, ya{};  ///< measured position, velocity, acceleration
  LaneValues commanded{}, applied{};  ///< the previous command before and after the limit
  LaneValues mass{};                  ///< nominal m0
  FrictionLaneValues friction;        ///< nominal c0, L0, shape
};

/// PD with model feedforward (PdFeedforwardController): force out.
void pd_law(std::size_t runs, const ChannelLanes& c, const LaneValues& kp, const LaneValues& kd,
            LaneValues& force);

/// PID with model feedforward and conditional integration (PidController).
struct PidLanes {
  LaneValues kp{}, kd{}, ki{};
  LaneValues integral{};        ///< in/out: the error integral
  LaneValues force{}, integral_force{};  ///< out
};
void pid_law(std::size_t runs, const ChannelLanes& c, PidLanes& pid, double sample_time_s);

/// The recursive terminal sliding-mode law (RecursiveTerminalSmc, both variants).
struct RtsmLanes {
  LaneValues lam1{}, lam2{}, g1{}, g2{}, lam{}, v_ratio{}, beta{};
  LaneValues proposed{};  ///< 1 on ARTSM lanes (proportional gains), 0 on SO-RTSM lanes
  bool any_proposed = false;
  std::array<LaneValues, 4> eta_i_inv{}, eta_p_inv{};
  /// In/out: the integrators.
  LaneValues sigma_integral{}, switching_force{};
  std::array<LaneValues, 4> integral_gain{};
  /// Out: the command and the signals of this sample.
  LaneValues force{}, s{}, sigma{}, switching_signal{};
  std::array<LaneValues, 4> adaptive_gain{};
};
void rtsm_law(std::size_t runs, const ChannelLanes& c, RtsmLanes& law, double sample_time_s);

/// The instruction set the kernels run on in this process: "avx2" or "baseline" (SSE2).
std::string lane_instruction_set();

/// For tests: the kernels' vector maths on one instruction set ("avx2" only where the CPU has
/// it, else false is returned and nothing computed): x^y, tanh x, sig(x)^y, sgn x.
enum class LaneFunction { kPow, kTanh, kSignedPower, kSign };
bool lane_maths(const std::string& instruction_set, LaneFunction function, const LaneValues& x,
                const LaneValues& y, LaneValues& out);

}  // namespace feedtune
