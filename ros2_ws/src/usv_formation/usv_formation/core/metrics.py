"""Run metrics: the one metrics.json schema that every runner and the bag analyzer write.

Position error: for the leader, distance to its reference point; for a follower,
distance to its desired point, eq. (6)-(7).  Per vessel:
  settling_time_s     last sample time at which the error exceeded band_m (0 if never)
  steady_rms_error_m  RMS error over the last `steady_window_s` (50 s) of the run
  steady_max_error_m  max error over that window
  final_error_m       error at the last sample
  max_abs_tau_u / max_abs_tau_r     [N] / [N m]
  tau_r_total_variation             sum over k of |tau_r(k) - tau_r(k-1)| [N m]
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

STEADY_WINDOW_S = 50.0


def vessel_metrics(t: np.ndarray, err: np.ndarray, tau_u: np.ndarray, tau_r: np.ndarray,
                   band_m: float, window_s: float = STEADY_WINDOW_S) -> dict[str, float]:
    t, err = np.asarray(t, float), np.asarray(err, float)
    above = np.nonzero(err > band_m)[0]
    steady = err[t >= t[-1] - window_s + 1e-9]
    return {
        "settling_time_s": float(t[above[-1]]) if len(above) else 0.0,
        "steady_rms_error_m": float(np.sqrt(np.mean(steady ** 2))),
        "steady_max_error_m": float(np.max(steady)),
        "final_error_m": float(err[-1]),
        "max_abs_tau_u": float(np.max(np.abs(tau_u))),
        "max_abs_tau_r": float(np.max(np.abs(tau_r))),
        "tau_r_total_variation": float(np.sum(np.abs(np.diff(tau_r)))),
    }


def run_metrics(scenario_name: str, lvtd: bool, duration_s: float, control_period_s: float,
                band_m: float, t: np.ndarray, roles: dict[str, str], err: dict[str, np.ndarray],
                tau: dict[str, np.ndarray], extra: dict | None = None) -> dict:
    """metrics.json as a dict; err[name] (K,), tau[name] (K, 2), all on the sample times t (K,)."""
    vessels = {}
    for name, role in roles.items():
        vessels[name] = {"role": role, **vessel_metrics(t, err[name], tau[name][:, 0], tau[name][:, 1], band_m)}
    out = {
        "scenario": scenario_name, "lvtd": bool(lvtd), "duration_s": float(duration_s),
        "control_period_s": float(control_period_s), "band_m": float(band_m),
        "vessels": vessels,
        "formation": {
            "settling_time_s": max(v["settling_time_s"] for v in vessels.values()),
            "steady_rms_error_m": max(v["steady_rms_error_m"] for v in vessels.values()),
        },
    }
    if extra:
        out.update(extra)
    return out


def write_metrics(metrics: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(metrics, indent=2, sort_keys=False) + "\n")


def summary_table(metrics: dict) -> str:
    """A short text table of a metrics dict, one row per vessel plus the formation."""
    head = f"{'vessel':<14}{'role':<10}{'settle [s]':>11}{'rms [m]':>10}{'max [m]':>10}{'final [m]':>10}" \
           f"{'|tau_u| [N]':>12}{'|tau_r| [Nm]':>13}{'TV(tau_r)':>11}"
    rows = [f"scenario {metrics['scenario']}  lvtd={'on' if metrics['lvtd'] else 'off'}  "
            f"duration {metrics['duration_s']:g} s  period {metrics['control_period_s']:g} s  "
            f"band {metrics['band_m']:g} m", head, "-" * len(head)]
    for name, v in metrics["vessels"].items():
        rows.append(f"{name:<14}{v['role']:<10}{v['settling_time_s']:>11.2f}{v['steady_rms_error_m']:>10.4f}"
                    f"{v['steady_max_error_m']:>10.4f}{v['final_error_m']:>10.4f}{v['max_abs_tau_u']:>12.2f}"
                    f"{v['max_abs_tau_r']:>13.2f}{v['tau_r_total_variation']:>11.1f}")
    f = metrics["formation"]
    rows.append(f"{'formation':<24}{f['settling_time_s']:>11.2f}{f['steady_rms_error_m']:>10.4f}")
    return "\n".join(rows)
