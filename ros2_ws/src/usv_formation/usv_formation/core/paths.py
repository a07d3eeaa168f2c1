"""Reference paths for the leader, each with analytic first and second derivatives.

`path.at(t)` returns a geometry.Reference (position, velocity, acceleration; world
frame).  The paper's two cases:
    circle, eq. (45):  x_d = 20 sin(0.05 t),  y_d = -20 cos(0.05 t)
    line,   eq. (46):  x_d = 0.5 t,           y_d = 0.25 t
Beyond the paper: a lemniscate of Gerono and a C2 cubic spline through waypoints.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Reference


@dataclass(frozen=True)
class Circle:
    """x = cx + R sin(w t + phase), y = cy - R cos(w t + phase)   (eq. 45 for R=20, w=0.05)."""

    radius: float = 20.0        # [m]
    omega: float = 0.05         # [rad/s]; positive is counter-clockwise
    center: tuple[float, float] = (0.0, 0.0)
    phase: float = 0.0          # [rad]

    def at(self, t: float) -> Reference:
        R, w = self.radius, self.omega
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        return Reference(self.center[0] + R * s, self.center[1] - R * c,
                         R * w * c, R * w * s, -R * w * w * s, R * w * w * c)


@dataclass(frozen=True)
class Line:
    """x = x0 + vx t, y = y0 + vy t   (eq. 46 for x0 = y0 = 0, vx = 0.5, vy = 0.25)."""

    velocity: tuple[float, float] = (0.5, 0.25)   # [m/s]
    start: tuple[float, float] = (0.0, 0.0)       # [m]

    def at(self, t: float) -> Reference:
        vx, vy = self.velocity
        return Reference(self.start[0] + vx * t, self.start[1] + vy * t, vx, vy, 0.0, 0.0)


@dataclass(frozen=True)
class Lemniscate:
    """Figure eight (Gerono): x = cx + a sin(w t), y = cy + (a/2) sin(2 w t)."""

    size: float = 20.0          # half-width a [m]
    omega: float = 0.04         # [rad/s]
    center: tuple[float, float] = (0.0, 0.0)

    def at(self, t: float) -> Reference:
        a, w = self.size, self.omega
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
        return Reference(self.center[0] + a * s1, self.center[1] + 0.5 * a * s2,
                         a * w * c1, a * w * c2, -a * w * w * s1, -2.0 * a * w * w * s2)


class Waypoints:
    """Natural cubic spline in time through waypoints (C2: continuous acceleration).

    Knot times follow the chord lengths at a constant nominal `speed` [m/s]; before
    the first and after the last knot the path is held still at its end points.
    """

    def __init__(self, points, speed: float = 0.5):
        self.points = np.asarray(points, float)
        if self.points.ndim != 2 or self.points.shape[1] != 2 or len(self.points) < 2:
            raise ValueError("waypoints need at least two [x, y] points")
        chords = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        if np.any(chords <= 0.0):
            raise ValueError("consecutive waypoints must differ")
        self.speed = float(speed)
        self.times = np.concatenate([[0.0], np.cumsum(chords) / self.speed])
        self._m = np.stack([_natural_spline_moments(self.times, self.points[:, j]) for j in (0, 1)], axis=1)

    def at(self, t: float) -> Reference:
        tk = self.times
        if t <= tk[0] or t >= tk[-1]:
            p = self.points[0] if t <= tk[0] else self.points[-1]
            return Reference(float(p[0]), float(p[1]), 0.0, 0.0, 0.0, 0.0)
        i = int(np.searchsorted(tk, t, side="right")) - 1
        h = tk[i + 1] - tk[i]
        a, b = (tk[i + 1] - t) / h, (t - tk[i]) / h
        y0, y1 = self.points[i], self.points[i + 1]
        m0, m1 = self._m[i], self._m[i + 1]
        pos = a * y0 + b * y1 + ((a ** 3 - a) * m0 + (b ** 3 - b) * m1) * h * h / 6.0
        vel = (y1 - y0) / h + (-(3 * a * a - 1) * m0 + (3 * b * b - 1) * m1) * h / 6.0
        acc = a * m0 + b * m1
        return Reference(float(pos[0]), float(pos[1]), float(vel[0]), float(vel[1]),
                         float(acc[0]), float(acc[1]))


def _natural_spline_moments(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Second derivatives at the knots of the natural cubic spline (M_0 = M_n = 0)."""
    n = len(t)
    m = np.zeros(n)
    if n < 3:
        return m
    h = np.diff(t)
    A = np.zeros((n - 2, n - 2))
    rhs = 6.0 * (np.diff(y[1:]) / h[1:] - np.diff(y[:-1]) / h[:-1])
    for i in range(n - 2):
        A[i, i] = 2.0 * (h[i] + h[i + 1])
        if i > 0:
            A[i, i - 1] = h[i]
        if i < n - 3:
            A[i, i + 1] = h[i + 1]
    m[1:-1] = np.linalg.solve(A, rhs)
    return m
