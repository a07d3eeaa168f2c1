"""Run metrics: the one metrics.json schema that every runner and the bag analyzer write.

Two position errors per vessel.  The tracking error: for the leader, distance to its
reference point; for a follower, distance to its desired point, eq. (6)-(7), as the
follower computed it from the leader's state it received (noise and all).  The formation
error (keys `formation_*`): for a follower, distance to its slot computed from the
leader's *true* pose by eq. (6); for the leader, its tracking error.  Per vessel, for each:
  settled             False if the error was still above band_m at the last sample
  settling_time_s     last sample time at which the error exceeded band_m (0 if never;
                      None if it never settled)
  steady_rms_error_m  RMS error over the steady window: the last `window_s` (50 s) of the
                      run, or its second half if the run is shorter than twice that
                      (`steady_window_s` in the result)
  steady_max_error_m  max error over that window
  final_error_m       error at the last sample
  max_abs_tau_u / max_abs_tau_r     [N] / [N m]
  tau_r_total_variation             sum over k of |tau_r(k) - tau_r(k-1)| [N m]
and, for the whole run, the steps each vessel missed (no command in time: zero thrust) and
the `formation` summary: the worst vessel by the formation error.

`MetricsAccumulator` takes one sample per control step, in order, and keeps only
the steady window, so memory stays flat however long the run.  Every runner uses
it, so they all compute the same numbers the same way.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

STEADY_WINDOW_S = 50.0


class _ErrorTrack:
    """One error signal of every vessel: when it last left the band, its steady window, its last value."""

    def __init__(self, n: int, window: int):
        self.ring = np.zeros((window, n))
        self.last_above = np.full(n, -1, dtype=np.int64)
        self.final = np.zeros(n)

    def add(self, k: int, err: np.ndarray, band_m: float) -> None:
        self.ring[k % len(self.ring)] = err
        self.last_above[err > band_m] = k
        self.final = err.copy()

    def vessel(self, i: int, steady: np.ndarray, count: int, dt: float, prefix: str) -> dict:
        """Vessel i's settled, settling time, steady RMS and max, final error, keys prefixed."""
        w = steady[:, i][np.isfinite(steady[:, i])]   # NaN: no desired point known (vessel never answered)
        settled = bool(self.last_above[i] < count - 1)            # within the band at the last sample
        return {
            f"{prefix}settled": settled,
            f"{prefix}settling_time_s": (float(self.last_above[i] * dt) if self.last_above[i] >= 0 else 0.0)
            if settled else None,
            f"{prefix}steady_rms_error_m": float(np.sqrt(np.mean(w ** 2))) if len(w) else None,
            f"{prefix}steady_max_error_m": float(np.max(w)) if len(w) else None,
            f"{prefix}final_error_m": float(self.final[i]) if np.isfinite(self.final[i]) else None,
        }


def window_samples(window_s: float, dt: float) -> int:
    """How many samples a window of `window_s` [s] holds at period `dt`: the samples k with
    k dt >= t_last - window_s (+1e-9, so a window of whole periods holds its first sample)."""
    return int(math.floor((window_s - 1e-9) / dt)) + 1


class MetricsAccumulator:
    def __init__(self, names: list[str], roles: list[str], dt: float, band_m: float,
                 window_s: float = STEADY_WINDOW_S):
        self.names, self.roles = list(names), list(roles)
        n = len(self.names)
        self.dt, self.band_m = float(dt), float(band_m)
        self.window = window_samples(window_s, self.dt)
        self.window_len_s = float(window_s)
        self.tracking, self.formation = _ErrorTrack(n, self.window), _ErrorTrack(n, self.window)
        self.count = 0
        self.max_tau = np.zeros((n, 2))
        self.tv_r = np.zeros(n)
        self._prev_tau_r = None
        self.missed = np.zeros(n, dtype=np.int64)

    def add(self, err, tau, missed=None, formation_err=None) -> None:
        """One control step: tracking errors (n,) (to the point each controller aimed at),
        applied commands (n, 2), missed (n,) bools, and formation errors (n,) (to the slot
        of the leader's true pose, formation_errors; None: the tracking errors)."""
        err, tau = np.asarray(err, float), np.asarray(tau, float)
        k = self.count
        self.tracking.add(k, err, self.band_m)
        self.formation.add(k, err if formation_err is None else np.asarray(formation_err, float), self.band_m)
        np.maximum(self.max_tau, np.abs(tau), out=self.max_tau)
        if self._prev_tau_r is not None:
            self.tv_r += np.abs(tau[:, 1] - self._prev_tau_r)
        self._prev_tau_r = tau[:, 1].copy()
        if missed is not None:
            self.missed += np.asarray(missed, bool)
        self.count += 1

    def window_s(self, count: int | None = None) -> float:
        """The steady window [s]: the last window_s of the run (of `count` samples; default: so
        far), at most its second half."""
        return min(self.window_len_s, 0.5 * (self.count if count is None else count) * self.dt)

    def window_samples(self, count: int | None = None) -> int:
        """How many of the last samples of a run of `count` (default: so far) the window holds."""
        count = self.count if count is None else count
        return min(count, self.window, window_samples(self.window_s(count), self.dt))

    def steady(self, track: _ErrorTrack | None = None) -> np.ndarray:
        """The window's samples (oldest first), shape (m, n), of the tracking error (or `track`)."""
        ring = (track or self.tracking).ring
        m = self.window_samples()
        start = (self.count - m) % self.window
        idx = (start + np.arange(m)) % self.window
        return ring[idx]

    def result(self, scenario_name: str, lvtd: bool, extra: dict | None = None) -> dict:
        if self.count == 0:
            raise ValueError("no samples: the run did not complete a single step")
        steady, steady_f = self.steady(), self.steady(self.formation)
        vessels = {}
        for i, (name, role) in enumerate(zip(self.names, self.roles)):
            vessels[name] = {"role": role, **self.tracking.vessel(i, steady, self.count, self.dt, ""),
                             **self.formation.vessel(i, steady_f, self.count, self.dt, "formation_"),
                             "max_abs_tau_u": float(self.max_tau[i, 0]),
                             "max_abs_tau_r": float(self.max_tau[i, 1]),
                             "tau_r_total_variation": float(self.tv_r[i])}
        out = _run_metrics(scenario_name, lvtd, self.count * self.dt, self.dt, self.band_m, self.window_s(), vessels,
                           {name: int(m) for name, m in zip(self.names, self.missed)})
        if extra:
            out.update(extra)
        return out

    def result_per_run(self, scenario_name: str, lvtd: bool, runs: int) -> list[dict]:
        """A batch of `runs` runs of V vessels each (rows r V .. r V + V - 1, named
        "<r>:<vessel>"): one metrics dict per run, each the schema of `result`."""
        m = self.result(scenario_name, lvtd)
        V = len(self.names) // runs
        out = []
        for r in range(runs):
            names = self.names[r * V:(r + 1) * V]
            out.append(_run_metrics(scenario_name, lvtd, m["duration_s"], self.dt, self.band_m, m["steady_window_s"],
                                    {nm.split(":", 1)[1]: m["vessels"][nm] for nm in names},
                                    {nm.split(":", 1)[1]: m["missed_steps"][nm] for nm in names}))
        return out


def _run_metrics(scenario_name, lvtd, duration_s, dt, band_m, window_s, vessels: dict, missed: dict) -> dict:
    """One run's metrics.json from its vessels' metrics and missed steps; the `formation`
    summary is the worst vessel by the formation error."""
    settled = all(v["formation_settled"] for v in vessels.values())
    return {
        "scenario": scenario_name, "lvtd": bool(lvtd), "duration_s": float(duration_s),
        "control_period_s": dt, "band_m": band_m, "steady_window_s": float(window_s),
        "vessels": vessels,
        "formation": {
            "settled": settled,
            "settling_time_s": max(v["formation_settling_time_s"] for v in vessels.values()) if settled else None,
            "steady_rms_error_m": max((v["formation_steady_rms_error_m"] for v in vessels.values()
                                       if v["formation_steady_rms_error_m"] is not None), default=None),
            "steady_max_error_m": max((v["formation_steady_max_error_m"] for v in vessels.values()
                                       if v["formation_steady_max_error_m"] is not None), default=None),
        },
        "missed_steps": missed,
        "degraded": [name for name, m in missed.items() if m > 0],
    }


def formation_errors(x: np.ndarray, offsets: np.ndarray, leader_desired: np.ndarray) -> np.ndarray:
    """Every vessel's distance to where the formation wants it, from the true states.

    x: true states (..., V, 6) with the leader in row 0; offsets: (V, 2) slots (L_x, L_y) in
    the leader's body frame (row 0 unused); leader_desired: (..., 2) the leader's reference
    point.  A follower's slot is eq. (6) with the leader's true pose:
        x_s = x_l + L_x cos(psi_l) - L_y sin(psi_l),  y_s = y_l + L_x sin(psi_l) + L_y cos(psi_l)
    and the leader's error is its distance to its reference point.  Returns (..., V).
    """
    x = np.asarray(x, float)
    sx, sy = formation_slots(x, offsets)
    err = np.hypot(x[..., 0] - sx, x[..., 1] - sy)
    desired = np.asarray(leader_desired, float)
    err[..., 0] = np.hypot(x[..., 0, 0] - desired[..., 0], x[..., 0, 1] - desired[..., 1])
    return err


def formation_slots(x: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x_s, y_s) (..., V): each vessel's slot by eq. (6) from the leader's true pose (row 0
    of x (..., V, 6)); the leader's own row is the leader's position (offset (0, 0))."""
    lead = x[..., 0:1, :]
    c, s = np.cos(lead[..., 2]), np.sin(lead[..., 2])
    return (lead[..., 0] + offsets[:, 0] * c - offsets[:, 1] * s,
            lead[..., 1] + offsets[:, 0] * s + offsets[:, 1] * c)


def write_metrics(metrics: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(metrics, indent=2) + "\n")


def most_missed(metrics: dict) -> list[tuple[str, int]]:
    """(vessel, missed steps) of every vessel that missed any, the most first (a degraded run)."""
    return [(name, n) for n, name in sorted(((n, name) for name, n in metrics.get("missed_steps", {}).items() if n),
                                             reverse=True)]


def summary_table(metrics: dict) -> str:
    """A short text table of a metrics dict, one row per vessel plus the formation.

    "settle", "rms", "max" are the tracking error's (to the point the controller aimed
    at), "form rms" the formation error's (to the slot of the leader's true pose); the
    formation row is the worst vessel by the formation error."""
    head = f"{'vessel':<14}{'role':<10}{'settle [s]':>11}{'rms [m]':>10}{'max [m]':>10}{'final [m]':>10}" \
           f"{'form rms [m]':>13}{'|tau_u| [N]':>12}{'|tau_r| [Nm]':>13}{'TV(tau_r)':>11}"
    rows = [f"scenario {metrics['scenario']}  lvtd={'on' if metrics['lvtd'] else 'off'}  "
            f"duration {metrics['duration_s']:g} s  period {metrics['control_period_s']:g} s  "
            f"band {metrics['band_m']:g} m", head, "-" * len(head)]

    def num(x, fmt):
        return "n/a" if x is None else format(x, fmt)

    def settle(t):
        return "never" if t is None else format(t, ".2f")

    for name, v in metrics["vessels"].items():
        rows.append(f"{name:<14}{v['role']:<10}{settle(v['settling_time_s']):>11}"
                    f"{num(v['steady_rms_error_m'], '.4f'):>10}{num(v['steady_max_error_m'], '.4f'):>10}"
                    f"{num(v['final_error_m'], '.4f'):>10}{num(v['formation_steady_rms_error_m'], '.4f'):>13}"
                    f"{v['max_abs_tau_u']:>12.2f}{v['max_abs_tau_r']:>13.2f}{v['tau_r_total_variation']:>11.1f}")
    f = metrics["formation"]
    rows.append(f"{'formation':<24}{settle(f['settling_time_s']):>11}{num(f['steady_rms_error_m'], '.4f'):>10}"
                f"{num(f['steady_max_error_m'], '.4f'):>10}")
    window = metrics.get("steady_window_s")
    late = [n for n, v in metrics["vessels"].items()
            if window is not None and (v["settling_time_s"] is None
                                       or v["settling_time_s"] > metrics["duration_s"] - window)]
    if late:
        rows.append(f"note: the steady window (the last {window:g} s) starts before {', '.join(late)} settled: "
                    "their steady values hold part of the transient")
    missed = {k: v for k, v in metrics.get("missed_steps", {}).items() if v}
    if missed:
        rows.append("DEGRADED: missed steps (zero thrust applied): "
                    + ", ".join(f"{k} {v}" for k, v in missed.items()))
    return "\n".join(rows)
