// The flat SIMD yardstick of the closed-loop benchmark (issue 17, item 6): the flat loops of
// closed_loop_bench.cpp (PD with model feedforward, and the ARTSM law of
// flat_smc_closed_loop<true, ExactPower>), with the same feed-drive plant interval (RK4
// sub-steps, tanh friction, the energy quadratures), advanced for kSimdLanes axis-loops
// together in SIMD lanes with xsimd and its vector maths (pow, tanh, abs, copysign, sign).
//
// simd_yardstick.cpp is compiled with -mavx2 -mfma -ffp-contract=off (4-wide AVX2 batches, no
// contraction of the source's a * b + c), so its functions may only be called when the CPU has
// AVX2 and FMA (simd_yardstick_cpu_supported(), which lives in the caller's translation unit).
// This header is plain data on purpose: it includes nothing of the library, so no inline
// function of the library is compiled with AVX2 and shared with the baseline code.
#pragma once

#include <array>
#include <cstddef>

namespace feedtune_bench {

/// Axis-loops advanced together: 32 copies of a 2-axis run, lane 2k = axis x, 2k + 1 = axis y.
inline constexpr std::size_t kSimdLanes = 64;
inline constexpr int kSimdAxes = 2;

/// One lane quantity per axis-loop, aligned for the vector loads.
struct alignas(64) SimdLanes {
  std::array<double, kSimdLanes> v{};
  double& operator[](std::size_t i) { return v[i]; }
  double operator[](std::size_t i) const { return v[i]; }
};

/// The reference of both axes at one instant: position [m], velocity [m/s], acceleration
/// [m/s^2].
struct SimdReference {
  double position[kSimdAxes];
  double velocity[kSimdAxes];
  double acceleration[kSimdAxes];
};

/// Evaluates the path (shared by every copy) at t [s] into `out`; called once per control
/// instant and once per interval midpoint, for all lanes at once.
using SimdReferenceFunction = void (*)(const void* context, double t, SimdReference& out);

/// One batch of runs. Plant and controller quantities are per lane (SI units as in
/// AxisParameters, MotorConstants and RecursiveTerminalSmc's gains); the path and the paper 000
/// disturbance coefficients are shared.
struct SimdProblem {
  SimdReferenceFunction reference = nullptr;
  const void* reference_context = nullptr;
  int samples = 0;              ///< n control samples; errors are also recorded at t_n
  double sample_time = 0.0;     ///< Ts [s]
  int substeps = 0;             ///< RK4 steps per sample
  double velocity_scale = 0.0;  ///< v_s of the tanh friction [m/s]
  /// Paper 000 reference-form disturbance d = c0 + c_q r + c_v r' + c_a r'' [N].
  double disturbance_constant = 0.0, disturbance_position = 0.0, disturbance_velocity = 0.0,
         disturbance_acceleration = 0.0;
  // True plant and nominal model per lane.
  SimdLanes mass, viscous, coulomb;  ///< [kg], [N s/m], [N]
  SimdLanes nominal_mass, nominal_viscous, nominal_coulomb;
  SimdLanes force_constant, resistance;  ///< Ku [N/A], R [Ohm]
  // PD with model feedforward.
  SimdLanes kp, kd;  ///< [N/m], [N s/m]
  // ARTSM (RecursiveTerminalSmc with the proportional adaptive terms).
  SimdLanes lam1, lam2, g1, g2, lam, v_ratio, beta;
  std::array<SimdLanes, 4> eta_i_inv, eta_p_inv, a_initial;
};

/// Per-lane tracking-error sums and energies, as FlatAxisResult and AxisEnergy define them.
struct SimdRunResult {
  int samples = 0;                                       ///< sample instants recorded (n + 1)
  SimdLanes sum_abs_error, sum_sq_error, max_abs_error;  ///< [m], [m^2], [m]
  SimdLanes ideal, copper, mechanical, no_regen_mechanical, viscous, coulomb,
      disturbance;  ///< [J]
};

/// The PD + model feedforward flat loop for every lane. Allocates nothing.
void simd_pd_closed_loop(const SimdProblem& problem, SimdRunResult& out);
/// The ARTSM flat loop (std::pow replaced by xsimd::pow) for every lane. Allocates nothing.
void simd_artsm_closed_loop(const SimdProblem& problem, SimdRunResult& out);

/// The vector maths alone (maths/xsimd_*): out[i] = pow(x[i], y) or tanh(x[i]) with xsimd's
/// AVX2 + FMA functions, batch by batch; count a multiple of 4.
enum class SimdMaths { kPow, kTanh };
void simd_maths(SimdMaths function, const double* x, double y, double* out, std::size_t count);

}  // namespace feedtune_bench
