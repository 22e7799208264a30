#pragma once
// Screening identification logs for position samples that no physical motion explains (README,
// "System identification", "Position jumps"), shared by `feedtune identify` and
// `feedtune identify-gantry`.
//
// The rule, per axis, on the steps s_k = |x_k - x_{k-1}| between consecutive samples (in any
// unit: it compares the log with itself, so it is scale-free):
//
//   step k is a jump  when  s_k > kJumpFactor * max(Q99, r)  and  s_k > kJumpFactor * max(L_k, r)
//
// with Q99 the 99th percentile of every step of the axis (the log's own velocity scale, blind to
// up to 1% of corrupt steps), L_k the largest step within kJumpWindow samples on either side of
// step k, leaving out k and its two neighbours (the velocity the axis has around it: a jump into
// a bad sample and back out is two large steps side by side), and r the smallest nonzero step
// (the position resolution, so that a one-count flicker of a standing axis is not a jump). A
// real move, however fast, builds up and decays over more than the three steps left out, so its
// largest step is at most a few times its neighbours'; a step ten times every step around it and
// ten times the log's fast steps would need the axis to reach ten times its velocity in one
// sample and lose it again: no drive does that.

#include "identification/motion_log.h"

#include <cstddef>
#include <string>
#include <vector>

namespace feedtune {

/// A step must exceed this many times the log's velocity scales to be a jump.
inline constexpr double kJumpFactor = 10.0;
/// Steps on each side of a step that give its local velocity scale.
inline constexpr int kJumpWindow = 10;

/// One step no physical motion explains: from sample - 1 to sample of `axis` (index into axes).
struct PositionJump {
  std::size_t axis = 0;
  std::size_t sample = 0;
  double step_m = 0.0;       ///< x_sample - x_{sample-1} [m]
  double threshold_m = 0.0;  ///< the larger of the two bounds it exceeds [m]
};

/// Every jump of every axis of `log`, ordered by sample.
std::vector<PositionJump> find_position_jumps(const MotionLog& log);

/// What screening did to one log.
struct ScreenedLog {
  std::vector<MotionLog> pieces;  ///< the log itself when it has no jump
  int jumps = 0;                  ///< jumps found
  int dropped_samples = 0;        ///< samples in pieces too short to keep
};

/// Screens `log`. Without `drop`, the first jump throws InputError naming the file, "line L,
/// column C" of the sample after the jump, the position and the rule. With `drop`, the log is
/// cut before every jump: each piece between jumps becomes a log of its own (fitted with the
/// others, but no residual or continuity condition spans a cut), named `file (lines A-B)`;
/// pieces shorter than `minimum_samples` are dropped and counted, and the pieces kept say so in
/// their notes. Throws InputError when no piece is long enough.
ScreenedLog screen_log(const MotionLog& log, bool drop, int minimum_samples);

}  // namespace feedtune
