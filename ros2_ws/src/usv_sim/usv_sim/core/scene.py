"""What a 3D view of the run shows, as world-frame geometry (no ROS here): per vessel its
hull outline at its true pose, the point it aims at, its trail, its slot in the formation
(eq. (6) from the leader's true pose) and the true disturbance as an arrow from its hull;
the leader's path (the reference points it was given).  The simulator node sends it as
`/scene` (visualization_msgs/MarkerArray in `map`) while something subscribes.

Every item is (vessel, kind, points (m, 2) [m]); kinds:
    hull     closed outline, bow first        desired  one point
    trail    the last TRAIL_POINTS positions  slot     one point (followers)
    force    arrow [from, to], DISTURBANCE_M_PER_N metres per newton   path  the leader's reference
"""
from __future__ import annotations

import numpy as np

from .metrics import formation_slots

TRAIL_EVERY_S = 1.0          # a trail point every this long
TRAIL_POINTS = 120           # the trail's length (2 minutes), and the leader's path's
DISTURBANCE_M_PER_N = 0.25   # the disturbance arrow's length per newton of force


def hull_outline(length: float, beam: float) -> np.ndarray:
    """(6, 2) in the body frame (x forward): a pointed bow, a square stern, closed (the
    first point again at the end)."""
    half_l, half_b = 0.5 * length, 0.5 * beam
    pts = [(half_l, 0.0), (0.2 * half_l, half_b), (-half_l, half_b), (-half_l, -half_b), (0.2 * half_l, -half_b)]
    return np.array(pts + pts[:1])


class Scene:
    """The scene of one run; `add(k, x, desired, d)` at the steps shown, in order (a trail point
    at the first of them in each TRAIL_EVERY_S, whatever the period they come at)."""

    def __init__(self, names: list[str], offsets, control_period: float, length: float, beam: float):
        self.names = list(names)
        self.offsets = np.asarray(offsets, float)
        self.outline = hull_outline(length, beam)
        self.trail_every = max(1, round(TRAIL_EVERY_S / control_period))
        self.trails = np.full((TRAIL_POINTS, len(names), 2), np.nan)
        self.path = np.full((TRAIL_POINTS, 2), np.nan)       # the leader's reference, newest last
        self.kept = 0
        self.next_trail_k = 0

    def add(self, k: int, x: np.ndarray, desired: np.ndarray, d: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
        """The items of step k: x (n, 6) true states, desired (n, 2), d (n, 3) true disturbance."""
        if k >= self.next_trail_k:
            self.next_trail_k = (k // self.trail_every + 1) * self.trail_every
            self.trails = np.roll(self.trails, -1, axis=0)
            self.trails[-1] = x[:, :2]
            self.path = np.roll(self.path, -1, axis=0)
            self.path[-1] = desired[0]
            self.kept += 1
        sx, sy = formation_slots(x, self.offsets)
        items = []
        for i, nm in enumerate(self.names):
            c, s = np.cos(x[i, 2]), np.sin(x[i, 2])
            rot = np.array([[c, -s], [s, c]])
            hull = self.outline @ rot.T + x[i, :2]
            force = rot @ d[i, :2] * DISTURBANCE_M_PER_N
            trail = self.trails[-min(self.kept, TRAIL_POINTS):, i]
            items += [(nm, "hull", hull), (nm, "desired", desired[i:i + 1]), (nm, "trail", trail),
                      (nm, "force", np.array([x[i, :2], x[i, :2] + force]))]
            if i > 0:
                items.append((nm, "slot", np.array([[sx[i], sy[i]]])))
        path = self.path[np.isfinite(self.path[:, 0])]
        items.append((self.names[0], "path", path))
        return items
