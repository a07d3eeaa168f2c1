"""First-order dynamic-surface filter, eq. (21)-(22) and (29)-(30).

    T X' + X = a,   X(0) = a(0)

The filter replaces the analytic derivative of a virtual signal `a` (alpha_u in
eq. 21, p_f in eq. 29) by X'.  Table 4 uses T = 1e-5 s with a 0.01 s period;
forward Euler is unstable for h > 2T, so we use backward Euler, stable for every
T/h:
    X(k)  = (T X(k-1) + h a(k)) / (T + h)
    X'(k) = (a(k) - X(k)) / T = (a(k) - X(k-1)) / (T + h)
As T -> 0, X -> a and X' -> (a(k) - a(k-1)) / h, the backward difference.
The second form of X' never divides by T alone.
"""
from __future__ import annotations


class FirstOrderFilter:
    def __init__(self, T: float, dt: float):
        if not T > 0.0 or not dt > 0.0:
            raise ValueError(f"filter needs T > 0 and dt > 0, got T={T}, dt={dt}")
        self.T, self.dt = float(T), float(dt)
        self.X = 0.0
        self.X_dot = 0.0

    def reset(self, a0) -> None:
        """X(0) = a(0), X'(0) = 0 (eq. 21, second line)."""
        self.X, self.X_dot = a0, 0.0 * a0

    def __call__(self, a):
        """Feed a(k); returns (X(k), X'(k))."""
        self.X_dot = (a - self.X) / (self.T + self.dt)
        self.X = (self.T * self.X + self.dt * a) / (self.T + self.dt)
        return self.X, self.X_dot
