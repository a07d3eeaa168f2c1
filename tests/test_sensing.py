"""Sensors (usv_sim.core.sensors) and the estimator (usv_formation.core.estimator)."""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from usv_formation.core import estimator as est
from usv_formation.core.estimator import EKF, SampleHold
from refusals import assert_refused
from usv_formation.scenario import load_scenario, parse_scenario, read_scenario_data
from usv_sim.core import native
from usv_sim.core.sensors import PRESETS, FleetSensors, due, timing
from usv_sim.core.world import build_plant, build_sensors, plant_parts

DT = 0.01


def _suite(**kinds):
    base = PRESETS["rtk"]
    return dataclasses.replace(base, **{k: dataclasses.replace(base.sensor(k), **v) for k, v in kinds.items()})


def _still(n):
    return np.zeros((n, 6))


def test_gnss_bias_is_gauss_markov_with_its_std_and_time_constant():
    suite = _suite(gnss=dict(rate=100.0, latency=0.0, noise_std=0.0, bias_std=0.5, bias_time_constant=2.0))
    n, K = 400, 1000
    s = FleetSensors(suite, n, DT, [11])
    xs = np.array([s.step(k, _still(n)).samples["gnss"][2][:, 0] for k in range(K)])      # (K, n) bias on x
    assert xs.std() == pytest.approx(0.5, rel=0.05)
    lag = int(2.0 / DT)               # autocorrelation at one time constant: e^-1
    rho = np.mean(xs[:-lag] * xs[lag:]) / np.mean(xs * xs)
    assert rho == pytest.approx(math.exp(-1.0), abs=0.05)


def test_gyro_bias_walks_and_heading_bias_is_constant():
    suite = _suite(gyro=dict(noise_std=0.0, bias_std=0.0, bias_walk=0.01), heading=dict(noise_std=0.0, bias_std=0.02,
                                                                                           rate=100.0, latency=0.0))
    n, K = 500, 2000
    s = FleetSensors(suite, n, DT, [4])
    g, h = [], []
    for k in range(K):
        d = s.step(k, _still(n))
        g.append(d.samples["gyro"][2][:, 0])
        h.append(d.samples["heading"][2][:, 0])
    g, h = np.array(g), np.array(h)
    assert g[-1].var() == pytest.approx(0.01 ** 2 * (K - 1) * DT, rel=0.15)      # a random walk: var = q t
    assert np.ptp(h, axis=0).max() == 0.0 and h[0].std() == pytest.approx(0.02, rel=0.15)


def test_rates_latency_and_stamps_follow_the_schedule():
    suite = _suite(gnss=dict(rate=5.0, latency=0.07))
    tim = timing(suite, DT)
    assert tim["gnss"] == (20, 7, 0) and tim["gyro"] == (1, 0, 0) and tim["heading"] == (10, 5, 0)
    s = FleetSensors(suite, 2, DT, [1])
    for k in range(100):
        d = s.step(k, _still(2))
        assert sorted((kd, j) for kd, (j, _, _) in d.samples.items()) == sorted(due(tim, k))
        if "gnss" in d.samples:
            assert d.samples["gnss"][0] == k - 7 and (k - 7) % 20 == 0


def test_dropouts_have_their_probability_and_length():
    suite = _suite(gnss=dict(rate=100.0, latency=0.0, dropout_probability=0.01, outage_s=0.5))
    n, K = 200, 3000
    s = FleetSensors(suite, n, DT, [9])
    got = np.array([s.step(k, _still(n)).samples["gnss"][1] for k in range(K)])        # (K, n) delivered?
    starts = np.sum(got[:-1] & ~got[1:])
    lengths = np.sum(~got) / max(starts, 1)
    assert lengths == pytest.approx(50, abs=1.5)                 # 0.5 s at 100 Hz
    # an outage starts with p = 0.01 at each sample outside one: a share of p L / (1 + p L) lost
    assert np.mean(~got) == pytest.approx(0.5 / 1.5, abs=0.05)


def test_a_run_draws_the_same_samples_alone_and_in_a_batch(tmp_path, line_path):
    p = tmp_path / "s.yaml"
    p.write_text(f"base: {line_path}\nsensors: standalone\n")
    s = load_scenario(p)
    parts = [plant_parts(dataclasses.replace(s, seed=q)) for q in (3, 8)]
    batch = build_sensors(s, parts)
    alone = build_sensors(dataclasses.replace(s, seed=8))
    x = np.tile(np.array([v.initial for v in s.vessels], float), (2, 1))
    V = len(s.vessels)
    for k in range(300):
        db, da = batch.step(k, x), alone.step(k, x[V:])
        for kind, (j, mask, val) in da.samples.items():
            assert db.samples[kind][0] == j
            np.testing.assert_array_equal(db.samples[kind][1][V:], mask)
            np.testing.assert_array_equal(db.samples[kind][2][V:], val)


# --- scenario fields ------------------------------------------------------------------------

@pytest.mark.parametrize("text, field, says", [
    ("sensors: gps", "sensors.preset", "one of ideal, rtk, standalone"),
    ("sensors: {preset: rtk, gnss: {rate: 30}}", "sensors.gnss.rate", "must divide the control rate 100 Hz"),
    ("sensors: {preset: rtk, gnss: {rate: 200}}", "sensors.gnss.rate", "<= 100"),
    ("sensors: {preset: rtk, gnss: {noise_std: -0.1}}", "sensors.gnss.noise_std", ">= 0"),
    ("sensors: {preset: rtk, gnss: {bias_time_constant: 0}}", "sensors.gnss.bias_time_constant", "> 0"),
    ("sensors: {preset: rtk, gnss: {latency: 0.015}}", "sensors.gnss.latency", "whole number of control periods"),
    ("sensors: {preset: rtk, gnss: {latency: 500}}", "sensors.gnss.latency", "<= 200"),
    ("sensors: {preset: rtk, heading: {dropout_probability: 1.0}}", "sensors.heading.dropout_probability", "[0, 1)"),
    ("sensors: {preset: rtk, velocity: {frame: ned}}", "sensors.velocity.frame", "one of world, body"),
    ("sensors: {preset: rtk, gyro: {rate: 50}}", "sensors.gyro", "the control rate"),
    ("sensors: {preset: ideal, gnss: {rate: 5}}", "sensors.gnss", "ideal preset has no sensors"),
    ("sensors: {preset: rtk, datum: [89, 0]}", "sensors.datum", "[-85, 85]"),
    ("sensors: rtk\nnoise: {position: 0.01}", "noise", "sensors: rtk give each sensor's noise_std"),
    ("controller: {estimator: ukf}", "controller.estimator", "one of none, ekf"),
    ("controller: {estimator: ekf}", "controller.estimator", "needs sensors"),
    ("sensors: {preset: rtk, heading: {noise_std: 0}}\ncontroller: {estimator: ekf}", "sensors.heading.noise_std",
     "singular"),
    ("controller: {estimator_disturbance_rate: [1, 0, 1]}", "controller.estimator_disturbance_rate[1]", "> 0"),
    ("sensors: {preset: standalone, heading: {moving_base: true}}", "sensors.heading", "moving_base"),
    ("sensors: {preset: standalone, gnss: {moving_base: 1}}", "sensors.gnss.moving_base", "true or false"),
    ("sensors: {preset: standalone, gnss: {relative_noise_std: -0.01}}", "sensors.gnss.relative_noise_std", ">= 0"),
    ("controller: {estimator_gnss_std: -0.5}", "controller.estimator_gnss_std", ">= 0"),
    ("controller: {estimator_accel_noise: [0.02, 0, 0.02]}", "controller.estimator_accel_noise[1]", "> 0"),
    ("controller: {estimator_accel_noise: [0.02, 0.02]}", "controller.estimator_accel_noise", "3"),
])
def test_bad_sensor_and_estimator_fields_are_named(tmp_path, circle_path, text, field, says):
    assert_refused(tmp_path, circle_path, text, field, says)


def test_presets_and_overrides(tmp_path, circle_path):
    p = tmp_path / "ok.yaml"
    p.write_text(f"base: {circle_path}\nsensors: {{preset: standalone, gnss: {{rate: 10}}}}\n")
    s = load_scenario(p).sensors
    assert s.preset == "standalone" and s.gnss.rate == 10.0 and s.gnss.bias_std == PRESETS["standalone"].gnss.bias_std
    assert load_scenario(circle_path).sensors.ideal


# --- the estimator --------------------------------------------------------------------------

def _chi2_bounds(dof: int, p: float = 0.975):
    """Two-sided chi-square quantiles by Wilson-Hilferty (accurate to < 0.5 % for dof > 50)."""
    z = 1.959963984540054
    f = lambda zz: dof * (1 - 2 / (9 * dof) + zz * math.sqrt(2 / (9 * dof))) ** 3     # noqa: E731
    return f(-z), f(z)


def _open_loop(scenario, runs, steps, seed0=0, with_ekf=True, **ekf_kw):
    """Plant, sensors and one EKF over `runs` runs of every vessel: steady thrust, the yaw held
    against the disturbance from the estimate.  Returns per step (true x, estimate, P)."""
    parts = [plant_parts(dataclasses.replace(scenario, seed=seed0 + r)) for r in range(runs)]
    plant, sensors = build_plant(scenario, parts), build_sensors(scenario, parts)
    n = plant.n
    x0 = np.tile(np.array([v.initial for v in scenario.vessels], float), (runs, 1))
    f = EKF(scenario.model, scenario.sensors, scenario.control_period, x0, np.array([1.0, 1.0, 0.1, 0.1, 0.1, 0.05]),
            (3.0, 1.0, 3.0), 20, **ekf_kw)
    out = []
    for k in range(steps):
        e = f.step(k, sensors.step(k, plant.x))
        tau = np.column_stack([np.full(n, 8.0), -plant.disturbance.value(k * DT)[:, 2] - 3.0 * (e[:, 5] - 0.1)])
        out.append((plant.x.copy(), f.z.copy(), f.P.copy()))
        f.commanded(plant.step(tau))
    return out, f, sensors


@pytest.fixture(scope="module")
def rtk_case(circle_path):
    d = read_scenario_data(circle_path)
    d.update(sensors="rtk", duration=40.0, initial_spread={"position": 1.0, "heading": 0.1})
    return parse_scenario(d, "rtk-case")


def test_the_ekf_is_consistent_nees_within_its_chi_square_bounds(rtk_case):
    """Normalised estimation error squared of the pose (x, y, psi) over 30 runs x 3 vessels: the
    ensemble mean stays inside its two-sided 95 % chi-square interval at >= 90 % of the times
    checked after the first 10 s (the velocities are conservative: their NEES is lower)."""
    out, f, _ = _open_loop(rtk_case, 30, 3000)
    m = 90
    lo, hi = _chi2_bounds(3 * m)
    inside = []
    for x, z, P in out[1000::20]:
        e = x[:, :3] - z[:, :3]
        e[:, 2] = est.wrap(e[:, 2])
        nees = np.einsum("ni,nij,nj->n", e, np.linalg.inv(P[:, :3, :3]), e)
        inside.append(lo / m <= nees.mean() <= hi / m)
    assert np.mean(inside) >= 0.9, np.mean(inside)
    assert f.repairs.sum() == 0


def test_the_ekf_tracks_the_gyro_bias(rtk_case):
    out, f, sensors = _open_loop(rtk_case, 10, 3000)
    true_b = sensors.biases()[:, 3]
    err = np.abs(f.z[:, est.BR] - true_b)
    assert np.all(err < 3 * np.sqrt(f.P[:, est.BR, est.BR]) + 1e-4)
    assert np.median(err) < 0.2 * np.median(np.abs(true_b))      # most of the bias found


def test_a_five_second_gnss_outage_is_survived(rtk_case):
    """Every fix from 15 s to 20 s dropped: the estimate drifts on the model and the gyro, its
    covariance says so, and both come back when the fixes do."""
    s = rtk_case
    out, f, _ = _open_loop(s, 4, 3000)
    plant_err = lambda i: np.hypot(*(out[i][0][:, :2] - out[i][1][:, :2]).T).max()      # noqa: E731
    sigma = lambda i: np.sqrt(out[i][2][:, 0, 0]).max()                                  # noqa: E731

    # the same runs with the outage: patch the GNSS masks in flight
    parts = [plant_parts(dataclasses.replace(s, seed=r)) for r in range(4)]
    plant, sensors = build_plant(s, parts), build_sensors(s, parts)
    n = plant.n
    x0 = np.tile(np.array([v.initial for v in s.vessels], float), (4, 1))
    g = EKF(s.model, s.sensors, DT, x0, np.array([1.0, 1.0, 0.1, 0.1, 0.1, 0.05]), (3.0, 1.0, 3.0), 20)
    worst, sig = 0.0, []
    for k in range(3000):
        d = sensors.step(k, plant.x)
        if "gnss" in d.samples and 1500 <= d.samples["gnss"][0] < 2000:
            j, mask, val = d.samples["gnss"]
            d.samples["gnss"] = (j, np.zeros_like(mask), val)
        e = g.step(k, d)
        sig.append(np.sqrt(g.P[:, 0, 0]).max())
        if 1500 <= k < 2100:
            worst = max(worst, np.hypot(*(plant.x[:, :2] - g.z[:, :2]).T).max())
        tau = np.column_stack([np.full(n, 8.0), -plant.disturbance.value(k * DT)[:, 2] - 3.0 * (e[:, 5] - 0.1)])
        g.commanded(plant.step(tau))
    assert sig[1990] > 2 * sig[1490]                 # it knows it is drifting (the GNSS velocity still holds it)
    assert worst < 0.5                               # and does not drift far in 5 s
    assert np.hypot(*(plant.x[:, :2] - g.z[:, :2]).T).max() < 3 * plant_err(2999) + 0.01   # back on its fixes
    assert sig[2999] < 2 * sigma(2999)


def test_a_late_sample_is_applied_at_its_own_stamp():
    """All sensors 5 steps late: at step k the filter equals a filter without latency at step
    k - 5, predicted 5 steps on with the same commands (re-filtering is exact)."""
    lat = {k: dict(latency=0.05, rate=100.0) for k in ("gnss", "heading", "velocity")}
    late = _suite(**lat)
    late = dataclasses.replace(late, gyro=dataclasses.replace(late.gyro, latency=0.05))
    now = _suite(**{k: dict(latency=0.0, rate=100.0) for k in ("gnss", "heading", "velocity")})
    p = est.VesselParams()
    x0 = np.array([[0.0, 0.0, 0.3, 0.5, 0.0, 0.0]])
    std = np.array([0.5, 0.5, 0.1, 0.1, 0.1, 0.05])
    a, b = EKF(p, late, DT, x0, std, (3, 1, 3), 10), EKF(p, now, DT, x0, std, (3, 1, 3), 10)
    rng = np.random.default_rng(1)
    samples = [{kd: (k, np.ones(1, bool), rng.normal(size=(1, 2 if kd in ("gnss", "velocity") else 1)) * 0.1)
                for kd in ("gnss", "heading", "gyro", "velocity")} for k in range(60)]
    taus = rng.normal(size=(60, 1, 2))
    from usv_sim.core.sensors import Delivery
    for k in range(60):
        b.step(k, Delivery(k, 1, samples[k]))
        b.commanded(taus[k])
        a.step(k, Delivery(k, 1, samples[k - 5] if k >= 5 else {}))
        a.commanded(taus[k])
    # b's state at 54, predicted on with the commands of 54..58 -> a's state at 59
    c = EKF(p, now, DT, x0, std, (3, 1, 3), 10)
    for k in range(55):
        c.step(k, Delivery(k, 1, samples[k]))
        c.commanded(taus[k])
    z, P = c.z, c.P
    for k in range(55, 60):
        z, P = c._predict(z, P, taus[k - 1])
    np.testing.assert_allclose(a.z, z, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(a.P, P, rtol=1e-9, atol=1e-15)


def test_a_sample_that_comes_again_is_applied_once():
    """One sample per sensor and step: a fix re-sent a step later (the same measurement)
    replaces the first in the filter's ring, so the filter holds what it holds with it once;
    a sample from before the filter started is dropped."""
    suite = _suite(gnss=dict(latency=0.0, rate=100.0))
    p, x0, std = est.VesselParams(), np.array([[0.0, 0.0, 0.3, 0.5, 0.0, 0.0]]), np.full(6, 0.3)
    from usv_sim.core.sensors import Delivery
    fix = {"gnss": (3, np.ones(1, bool), np.array([[0.4, -0.2]]))}
    once, twice = EKF(p, suite, DT, x0, std, (3, 1, 3), 10), EKF(p, suite, DT, x0, std, (3, 1, 3), 10)
    for k in range(8):
        once.step(k, Delivery(k, 1, fix if k == 3 else {}))
        twice.step(k, Delivery(k, 1, fix if k in (3, 4) else {}))
        for f in (once, twice):
            f.commanded(np.array([[1.0, 0.1]]))
    np.testing.assert_array_equal(once.z, twice.z)
    np.testing.assert_array_equal(once.P, twice.P)
    late, fresh = EKF(p, suite, DT, x0, std, (3, 1, 3), 10), EKF(p, suite, DT, x0, std, (3, 1, 3), 10)
    late.step(5, Delivery(5, 1, fix))                     # measured at 3, before the filter's first step
    fresh.step(5, None)
    np.testing.assert_array_equal(late.z, fresh.z)


def test_a_bad_sample_or_command_never_makes_a_nan():
    f = EKF(est.VesselParams(), PRESETS["rtk"], DT, np.zeros((2, 6)), np.full(6, 0.1), (3, 1, 3), 10)
    from usv_sim.core.sensors import Delivery
    bad = {"gnss": (0, np.ones(2, bool), np.array([[np.nan, 1.0], [np.inf, 0.0]])),
           "gyro": (0, np.ones(2, bool), np.array([[1e308], [0.0]]))}
    for k in range(5):
        e = f.step(k, Delivery(k, 2, bad if k == 0 else {}))
        f.commanded(np.array([[np.nan, 1.0], [np.inf, -np.inf]]))
        assert np.all(np.isfinite(e)) and np.all(np.isfinite(f.P))
    f.P[0, 3, 3] = -1.0                                       # a covariance gone wrong: repaired
    e = f.step(5, None)
    assert f.repairs[0] == 1 and np.all(np.diagonal(f.P[0]) > 0)


@pytest.mark.skipif(est.native_lib() is None, reason="no C compiler here")
def test_the_c_filter_agrees_with_the_numpy_filter(rtk_case):
    s = dataclasses.replace(rtk_case, duration=5.0)
    with native.forced("on"):
        (out_c, f_c, _) = _open_loop(s, 2, 500)
    with native.forced("off"):
        (out_p, f_p, _) = _open_loop(s, 2, 500)
    assert f_c.backend == "c" and f_p.backend == "python"
    np.testing.assert_allclose(f_c.z, f_p.z, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(f_c.P, f_p.P, rtol=1e-8, atol=1e-15)


def test_sample_hold_uses_the_newest_sample_as_it_is():
    suite = _suite(velocity=dict(frame="world"))
    h = SampleHold(suite, np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]]))
    from usv_sim.core.sensors import Delivery
    one = lambda v: (0, np.ones(1, bool), np.array([v], float))      # noqa: E731
    x = h.step(0, Delivery(0, 1, {"gnss": one([1.0, 2.0]), "heading": one([math.pi / 2]), "velocity": one([0.0, 0.5])}))
    np.testing.assert_allclose(x[0], [1.0, 2.0, math.pi / 2, 0.5, 0.0, 0.0], atol=1e-15)


# --- headless runs with sensors ---------------------------------------------------------------

def test_a_sensed_run_is_deterministic_and_the_batch_agrees(tmp_path, line_path):
    from usv_formation.core.batch import run_batch
    from usv_formation.core.runner import run_headless
    p = tmp_path / "ekf.yaml"
    p.write_text(f"base: {line_path}\nduration: 4.0\nsensors: standalone\ncontroller: {{estimator: ekf}}\n")
    s = load_scenario(p)
    a, b = run_headless(s).metrics, run_headless(s).metrics
    assert a == b
    runs = run_batch(s, [s.seed, s.seed + 1])
    for v in a["vessels"]:
        assert runs[0]["vessels"][v]["formation_final_error_m"] == pytest.approx(
            a["vessels"][v]["formation_final_error_m"], rel=1e-7)
    assert runs[1]["vessels"] != runs[0]["vessels"]


# --- a moving-base RTK between the vessels --------------------------------------------------

def _moving_base(**gnss):
    base = PRESETS["standalone"]
    return dataclasses.replace(base, gnss=dataclasses.replace(base.gnss, moving_base=True, **gnss))


def _fixes(suite, x, K=400, seeds=(5, 6)):
    s = FleetSensors(suite, len(x), DT, list(seeds))
    return [s.step(k, x).samples.get("gnss") for k in range(K)]


def test_a_rovers_fix_carries_its_leaders_error_and_the_baseline_noise():
    x = np.zeros((6, 6))                              # two runs of a leader and two followers
    x[:, 0], x[:, 1] = np.arange(6) * 3.0, -np.arange(6)
    plain = _fixes(PRESETS["standalone"], x)
    for rel, tol in ((0.0, 1e-12), (0.02, 0.1)):
        mb = _fixes(_moving_base(relative_noise_std=rel), x)
        rel_err = []
        for p, m in zip(plain, mb):
            if p is None:
                continue
            np.testing.assert_array_equal(m[2][[0, 3]], p[2][[0, 3]])     # the leaders' fixes are their own
            err = m[2] - x[:, :2]
            for run in (0, 3):
                rel_err += [err[run + 1] - err[run], err[run + 2] - err[run]]
        rel_err = np.array(rel_err)
        assert np.abs(rel_err).max() < 5 * rel + 1e-12
        assert rel_err.std() == pytest.approx(rel, abs=tol * max(rel, 1e-12) + 1e-12)


def test_without_its_bases_sample_a_rover_has_no_fix():
    x = np.zeros((6, 6))
    suite = _moving_base(rate=100.0, latency=0.0, dropout_probability=0.02, outage_s=0.1)
    masks = np.array([g[1] for g in _fixes(suite, x, K=3000)])          # (K, 6) delivered?
    lead = masks[:, [0, 0, 0, 3, 3, 3]]
    assert not (masks & ~lead).any()                                   # a rover only with its base
    assert (lead & ~masks).any()                                       # and its own outages still


def test_on_a_moving_base_the_followers_estimates_share_the_leaders_error(tmp_path):
    """The EKFs of a moving-base formation all follow the fixes' common error (their model
    of the GNSS bias is the baseline's): the estimates differ by far less than they are off,
    and the followers' formation error is a fraction of the standalone one."""
    from usv_formation.core.runner import run_headless
    from usv_formation.montecarlo import CONDITIONS, merged
    root = Path(__file__).resolve().parents[1] / "scenarios"
    data = read_scenario_data(root / "circle_parallel_robust_rtk.yaml")
    out = {}
    for cond in ("standalone", "moving_base"):
        r = run_headless(parse_scenario(merged(dict(data, duration=120.0), CONDITIONS[cond]), cond))
        e = r.sensing["estimate"][600:, :, :2] - r.series[600:, :, :2]
        spread = np.sqrt(np.mean(np.sum((e[:, 1:] - e[:, :1]) ** 2, axis=2)))
        off = np.sqrt(np.mean(np.sum(e[:, 1:] ** 2, axis=2)))
        worst = max(v["formation_steady_rms_error_m"] for v in list(r.metrics["vessels"].values())[1:])
        out[cond] = spread, off, worst
    spread, off, worst = out["moving_base"]
    assert spread < 0.25 * off
    assert worst < 0.5 * out["standalone"][2]


def test_the_ekf_assumes_the_fixes_noise_unless_told_otherwise(tmp_path, circle_path):
    from usv_formation.core.estimator import make_estimator
    p = tmp_path / "s.yaml"
    for extra, std in (("", 0.3), (", estimator_gnss_std: 0.9", 0.9)):
        p.write_text(f"base: {circle_path}\nsensors: standalone\ncontroller: {{estimator: ekf{extra}}}\n")
        s = load_scenario(p)
        ekf = make_estimator(s, s.leader)
        np.testing.assert_allclose(ekf.R["gnss"], np.eye(2) * std ** 2)


def test_the_ekf_takes_its_models_acceleration_noise_from_the_controller(tmp_path, circle_path):
    """estimator_accel_noise [u', v', r'] is the process noise of the EKF's velocity states
    (by default estimator.ACCEL_NOISE), and nothing else of Q changes with it."""
    from usv_formation.core.estimator import ACCEL_NOISE, U, V, R, make_estimator
    p = tmp_path / "s.yaml"
    qs = []
    for extra, noise in (("", ACCEL_NOISE), (", estimator_accel_noise: [0.03, 0.005, 0.04]", (0.03, 0.005, 0.04))):
        p.write_text(f"base: {circle_path}\nsensors: rtk\ncontroller: {{estimator: ekf{extra}}}\n")
        s = load_scenario(p)
        q = np.diag(make_estimator(s, s.leader).Q)
        np.testing.assert_allclose(q[[U, V, R]], np.square(noise) * s.control_period)
        qs.append(np.delete(q, [U, V, R]))
    np.testing.assert_array_equal(qs[0], qs[1])
