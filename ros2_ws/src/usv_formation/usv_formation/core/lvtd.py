"""Lateral velocity tracking differentiator (LVTD), eq. (35).

    x1(k+1) = x1(k) + h x2(k)
    x2(k+1) = x2(k) + h (-rr^2 (x1(k) - w(k)) - 2 rr x2(k))

fed w = v'_f, the follower's sway acceleration from the model.  x1 is a smoothed
v'_f (it replaces v'_f inside s2, eq. 25) and x2 its derivative (it replaces
v''_f in the yaw law, eq. 34/36).  Continuous-time, this is a critically damped
second-order system with both poles at -rr; forward Euler keeps it stable for
h rr < 1 (both discrete poles at 1 - h rr).  We return the values after the
update with w(k), so x2 already reacts to the newest input.
"""
from __future__ import annotations


class TrackingDifferentiator:
    def __init__(self, rr: float, h: float):
        if not rr > 0.0 or not h > 0.0:
            raise ValueError(f"LVTD needs rr > 0 and h > 0, got rr={rr}, h={h}")
        if rr * h >= 1.0:
            raise ValueError(f"LVTD needs rr * h < 1 to be stable and not overshoot, got rr*h = {rr * h:g}")
        self.rr, self.h = float(rr), float(h)
        self.x1 = 0.0
        self.x2 = 0.0

    def reset(self, w0) -> None:
        """Start at rest on the current input: x1 = w(0), x2 = 0."""
        self.x1, self.x2 = w0, 0.0 * w0

    def __call__(self, w):
        """Feed w(k); returns (x1(k+1), x2(k+1)) of eq. (35)."""
        rr, h = self.rr, self.h
        x1, x2 = self.x1, self.x2
        self.x1 = x1 + h * x2
        self.x2 = x2 + h * (-rr * rr * (x1 - w) - 2.0 * rr * x2)
        return self.x1, self.x2
