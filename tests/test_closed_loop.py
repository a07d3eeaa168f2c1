"""Closed loop, the paper's two cases through the headless core.

Thresholds are the values measured with this code (docs/reproduction.md), with a
small margin for floating-point differences between machines; they are not
loosened to pass.  Measured (200 s, 0.01 s period, seed 0):
  circle_parallel   settle: leader 59.0 s, followers 21.5 / 28.3 s; steady RMS 0.041 / 0.151 / 0.107 m
  straight_triangle settle: 17.9 / 18.6 / 15.6 s;                   steady RMS 0.0076 / 0.0244 / 0.0188 m
  with and without LVTD these agree to < 1 mm and < 0.2 s (no noise).
"""
import dataclasses

import numpy as np
import pytest

from usv_formation.core.runner import SERIES, run_headless
from usv_formation.scenario import load_scenario

MEASURED = {
    # scenario: {vessel: (settling_time_s, steady_rms_error_m)}
    "circle_parallel": {"leader": (59.0, 0.0412), "follower_1": (21.5, 0.1513), "follower_2": (28.3, 0.1073)},
    "straight_triangle": {"leader": (17.9, 0.0076), "follower_1": (18.6, 0.0244), "follower_2": (15.6, 0.0188)},
}


@pytest.fixture(scope="module")
def runs(repo):
    out = {}
    for name in MEASURED:
        s = load_scenario(repo / "scenarios" / f"{name}.yaml")
        for lvtd in (True, False):
            out[name, lvtd] = run_headless(s, lvtd)
    return out


@pytest.mark.parametrize("name", list(MEASURED))
@pytest.mark.parametrize("lvtd", [True, False])
def test_converges_at_measured_level(runs, name, lvtd):
    m = runs[name, lvtd].metrics
    for vessel, (settle, rms) in MEASURED[name].items():
        got = m["vessels"][vessel]
        assert got["settling_time_s"] <= settle * 1.03 + 0.5, (vessel, got)
        assert got["steady_rms_error_m"] <= rms * 1.05, (vessel, got)
    # the paper's claim "10-30 s" holds for every follower
    assert all(v["settling_time_s"] <= 30.0 for v in m["vessels"].values() if v["role"] == "follower")


@pytest.mark.parametrize("name", list(MEASURED))
@pytest.mark.parametrize("lvtd", [True, False])
def test_stays_bounded_and_within_limits(runs, name, lvtd):
    r = runs[name, lvtd]
    for v in r.scenario.vessels:
        err = r.column(v.name, "err")
        settled = r.t >= r.metrics["vessels"][v.name]["settling_time_s"] + r.scenario.control_period
        assert np.all(err[settled] <= r.scenario.band_m)
        tu, tr = r.column(v.name, "tau_u"), r.column(v.name, "tau_r")
        lim, h = v.limits, r.scenario.control_period
        assert np.abs(tu).max() <= lim.tau_u_max + 1e-9 and np.abs(tr).max() <= lim.tau_r_max + 1e-9
        assert np.abs(np.diff(tu)).max() <= lim.dtau_u_max * h + 1e-9
        assert np.abs(np.diff(tr)).max() <= lim.dtau_r_max * h + 1e-9


@pytest.mark.parametrize("name", list(MEASURED))
def test_lvtd_makes_no_difference_without_noise(runs, name):
    """Our finding (docs/reproduction.md): with exact measurements v'_f from eq. (3) is smooth,
    and its backward difference is as good as the LVTD's x2."""
    a, b = runs[name, True].metrics, runs[name, False].metrics
    for vessel in MEASURED[name]:
        va, vb = a["vessels"][vessel], b["vessels"][vessel]
        assert abs(va["steady_rms_error_m"] - vb["steady_rms_error_m"]) < 1e-3
        assert abs(va["settling_time_s"] - vb["settling_time_s"]) < 0.2


def test_observer_tracks_true_disturbance(runs):
    """Fig. 4/9: after the transient the surge estimate stays within |d'|/L = 0.2 N of the truth."""
    r = runs["circle_parallel", True]
    late = r.t > 20.0
    for v in r.scenario.vessels:
        for axis in ("u", "r"):
            err = r.column(v.name, f"d_hat_{axis}") - r.column(v.name, f"d_{axis}")
            assert np.abs(err[late]).max() < 0.2 * 1.1, (v.name, axis)


@pytest.mark.parametrize("name, factor", [("circle_parallel_noise", 1.2), ("straight_triangle_noise", 5.0)])
def test_lvtd_helps_under_sensor_noise(repo, name, factor):
    """With noisy measurements the backward difference amplifies noise by 1/h; the LVTD does not.
    Measured formation RMS (with / without LVTD): circle 0.167 / 0.234 m, line 1.04 / 14.6 m."""
    s = load_scenario(repo / "scenarios" / f"{name}.yaml")
    with_lvtd = run_headless(s, True).metrics["formation"]["steady_rms_error_m"]
    without = run_headless(s, False).metrics["formation"]["steady_rms_error_m"]
    assert without > factor * with_lvtd


def test_same_seed_same_numbers(repo):
    s = load_scenario(repo / "scenarios" / "circle_parallel_noise.yaml")
    a, b = run_headless(s, steps=1500), run_headless(s, steps=1500)
    assert np.array_equal(a.series, b.series)


def test_a_short_run_scores_its_second_half_and_says_never_for_a_vessel_still_outside():
    """A 40 s run: the steady window is its last 20 s (not 50 s holding the start-up); a
    vessel outside the band at the end has not settled (None, 'never'), not 'settled at
    the last sample'; the table says when the window starts before a vessel settled."""
    from usv_sim.core.metrics import MetricsAccumulator, summary_table
    acc = MetricsAccumulator(["a", "b"], ["leader", "follower"], 0.5, 0.2)
    for k in range(80):                                       # 40 s
        t = k * 0.5
        acc.add([1.0 if t < 10 else 0.05, 1.0 if t < 30 or t == 39.5 else 0.1], np.zeros((2, 2)))
    m = acc.result("short", True)
    assert m["steady_window_s"] == 20.0
    a, b = m["vessels"]["a"], m["vessels"]["b"]
    assert a["settled"] and a["settling_time_s"] == 9.5 and a["steady_rms_error_m"] == pytest.approx(0.05)
    assert not b["settled"] and b["settling_time_s"] is None
    assert m["formation"] == {"settled": False, "settling_time_s": None, "steady_rms_error_m": b["steady_rms_error_m"],
                              "steady_max_error_m": b["steady_max_error_m"]}
    table = summary_table(m)
    assert "never" in table and "note: the steady window (the last 20 s) starts before b settled" in table


@pytest.mark.parametrize("case", ["circle_parallel", "straight_triangle"])
def test_without_noise_the_formation_error_is_the_tracking_error(runs, case):
    """With exact feedback a follower's desired point is its slot from the leader's true
    pose (up to the heading's trip through a quaternion), so both errors agree."""
    m = runs[case, True].metrics
    for name, v in m["vessels"].items():
        for key in ("settling_time_s", "steady_rms_error_m", "steady_max_error_m", "final_error_m"):
            assert v[f"formation_{key}"] == pytest.approx(v[key], abs=1e-9), (name, key)
        assert v["formation_settled"] == v["settled"]


def test_with_noise_the_formation_error_scores_the_true_slot(repo):
    """With sensor noise a follower aims at a point that jitters with the leader's measured
    heading; the formation error scores it against the slot of the leader's true pose, and
    the `formation` summary is the worst vessel by that error."""
    from usv_sim.core.metrics import formation_errors
    s = load_scenario(repo / "scenarios" / "straight_triangle_noise.yaml")
    r = run_headless(dataclasses.replace(s, duration=30.0))
    m = r.metrics
    f2 = m["vessels"]["follower_2"]
    assert f2["formation_steady_rms_error_m"] != pytest.approx(f2["steady_rms_error_m"], rel=1e-3)
    assert m["formation"]["steady_rms_error_m"] == max(v["formation_steady_rms_error_m"] for v in m["vessels"].values())
    # by hand at the last step: eq. (6) with the leader's true pose
    x = np.stack([r.series[-1, i, :6] for i in range(3)])
    L = np.array(s.offsets)
    c, sn = np.cos(x[0, 2]), np.sin(x[0, 2])
    slot = x[0, :2] + [L[2, 0] * c - L[2, 1] * sn, L[2, 0] * sn + L[2, 1] * c]
    want = np.hypot(*(x[2, :2] - slot))
    ref = r.series[-1, 0, [SERIES.index("x_d"), SERIES.index("y_d")]]
    got = formation_errors(x, L, ref)
    assert got[2] == pytest.approx(want, rel=1e-12) and f2["formation_final_error_m"] == pytest.approx(want, rel=1e-12)
    assert got[0] == pytest.approx(np.hypot(*(x[0, :2] - ref)), rel=1e-12)
