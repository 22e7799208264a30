#pragma once
// Classical fixed-step fourth-order Runge-Kutta.

namespace feedtune {

/// One RK4 step of x' = f(t, x) from (t, x) over h. State must support +, scalar *.
template <typename State, typename Derivative>
State rk4_step(const Derivative& f, double t, const State& x, double h) {
  const State k1 = f(t, x);
  const State k2 = f(t + 0.5 * h, State(x + (0.5 * h) * k1));
  const State k3 = f(t + 0.5 * h, State(x + (0.5 * h) * k2));
  const State k4 = f(t + h, State(x + h * k3));
  return State(x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4));
}

}  // namespace feedtune
