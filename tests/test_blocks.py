"""Observer (eq. 9), dynamic-surface filter (eq. 21/29) and LVTD (eq. 35) against analytic references."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from usv_formation.core.filters import FirstOrderFilter
from usv_formation.core.lvtd import TrackingDifferentiator
from usv_formation.core.observer import DisturbanceObserver
from usv_sim.core.model import VesselParams, dynamics, rk4_step

P = VesselParams()


def _observe(d_of_t, tau, L=10.0, h=0.01, n=300, x0=None):
    """Run the plant under a known disturbance and return the (t, d_hat, d) histories."""
    obs = DisturbanceObserver(P, (L, L, L), h)
    x = np.array(x0 if x0 is not None else [0, 0, 0, 0.5, 0.1, 0.05], float)
    obs.reset(*x[3:])
    out_hat, out_d, ts = [], [], []
    for k in range(n):
        t = k * h
        out_hat.append(obs.estimate(*x[3:]))
        out_d.append(d_of_t(t))
        ts.append(t)
        obs.apply(*x[3:], *tau)
        x = rk4_step(lambda tt, xx: dynamics(tt, xx, np.array(tau), np.array(d_of_t(tt)), P), t, x, h)
    return np.array(ts), np.array(out_hat), np.array(out_d)


def test_observer_step_response_is_first_order_lag():
    """Constant d, d_hat(0) = 0: d_hat(t) = d (1 - exp(-L t)), eq. (11)-(13)."""
    d = (3.0, -1.0, 0.5)
    t, d_hat, _ = _observe(lambda t: d, tau=(5.0, 0.5), L=10.0)
    expected = np.outer(1 - np.exp(-10.0 * t), d)
    # the discrete lag has exactly the pole exp(-L h); what is left is O(h^2)
    assert_allclose(d_hat, expected, atol=2e-3)
    assert_allclose(d_hat[-1], d, rtol=1e-3)
    # time constant 1/L: at t = 0.1 s the estimate is 1 - 1/e of the step
    k = int(round(0.1 / 0.01))
    assert d_hat[k, 0] == pytest.approx(3.0 * (1 - math.exp(-1.0)), rel=0.1)


@pytest.mark.parametrize("L", [5.0, 10.0, 40.0])
def test_observer_tracks_sinusoid_within_bound(L):
    """eq. (13): steady |d_tilde| <= |d'|_max / L; here d' = 2 cos(0.5 t), so 2 / L."""
    t, d_hat, d = _observe(lambda t: (1 + 4 * math.sin(0.5 * t), 0.0, 1 + 4 * math.sin(0.5 * t)),
                           tau=(2.0, -1.0), L=L, n=3000)
    err = np.abs(d_hat - d)[t > 5.0 / L + 1.0]
    assert err[:, 0].max() <= 2.0 / L * 1.05
    assert err[:, 2].max() <= 2.0 / L * 1.05


def test_observer_stable_for_any_bandwidth():
    """Exact ZOH update: even L h = 50 stays bounded (forward Euler diverges for L h > 2)."""
    _, d_hat, _ = _observe(lambda t: (1.0, 0.0, 1.0), tau=(0.0, 0.0), L=5000.0, n=200)
    assert np.all(np.isfinite(d_hat)) and np.abs(d_hat).max() < 10.0


@pytest.mark.parametrize("T", [0.1, 0.01, 1e-5])
def test_filter_derivative_on_ramp(T):
    """Ramp a = 2 t: X' -> 2 after the transient; X lags a by about T (T + h discrete)."""
    h = 0.01
    f = FirstOrderFilter(T, h)
    f.reset(0.0)
    for k in range(1, 400):
        X, X_dot = f(2.0 * k * h)
    assert X_dot == pytest.approx(2.0, rel=1e-9)
    assert 2.0 * 399 * h - X == pytest.approx(2.0 * T, rel=1e-6)


def test_filter_tends_to_backward_difference_for_tiny_T():
    """Table 4's T = 1e-5 s with h = 0.01 s: X' equals (a(k) - a(k-1)) / h to 1e-3, and stays stable."""
    h = 0.01
    f = FirstOrderFilter(1e-5, h)
    a = np.sin(np.arange(500) * h * 3.0) + 0.3 * np.sign(np.sin(np.arange(500) * h * 7.0))
    f.reset(a[0])
    xd = np.array([f(ak)[1] for ak in a[1:]])
    bd = np.diff(a) / h
    # within T/h = 1e-3 of the largest rate (a jump echoes for one step at that size)
    assert_allclose(xd, bd, atol=2e-3 * np.abs(bd).max())
    smooth = np.abs(np.diff(bd, prepend=bd[0])) < 1.0
    assert_allclose(xd[smooth][2:], bd[smooth][2:], rtol=5e-3, atol=1e-3)


def test_filter_matches_exact_continuous_solution():
    """T X' + X = sin(w t): backward Euler converges to the exact response as h -> 0."""
    T, w = 0.1, 2.0
    errs = []
    for h in (0.01, 0.001):
        f = FirstOrderFilter(T, h)
        f.reset(0.0)
        t = np.arange(1, int(3.0 / h) + 1) * h
        X = np.array([f(math.sin(w * tk))[0] for tk in t])
        # exact: X(t) = (sin wt - wT cos wt + wT e^{-t/T}) / (1 + (wT)^2)
        exact = (np.sin(w * t) - w * T * np.cos(w * t) + w * T * np.exp(-t / T)) / (1 + (w * T) ** 2)
        errs.append(np.abs(X - exact).max())
    assert errs[1] < errs[0] / 5   # first order in h
    assert errs[1] < 2e-3


def test_filter_rejects_bad_time_constant():
    with pytest.raises(ValueError):
        FirstOrderFilter(0.0, 0.01)


@pytest.mark.parametrize("w", [0.5, 1.0, 3.0])
def test_lvtd_on_sinusoid(w):
    """Input sin(w t): after the transient, the outputs equal eq. (35)'s exact discrete
    frequency response, and approach (sin, w cos) with the lag of a double pole at -rr."""
    rr, h = 30.0, 0.01
    td = TrackingDifferentiator(rr, h)
    td.reset(0.0)
    k = np.arange(3000)
    out = np.array([td(math.sin(w * kk * h)) for kk in k])      # out[k] = state at k+1
    # state-space form of eq. (35): s(k+1) = A s(k) + B w(k)
    A = np.array([[1.0, h], [-h * rr * rr, 1.0 - 2.0 * h * rr]])
    B = np.array([0.0, h * rr * rr])
    z = np.exp(1j * w * h)
    H = np.linalg.solve(z * np.eye(2) - A, B)        # s = H w for w = z^k
    expected = np.imag(np.outer(np.exp(1j * w * h * (k + 1)), H))
    late = k > 500
    assert_allclose(out[late], expected[late], atol=1e-9)
    # and it is a differentiator: gain ~1 on x1, x2 ~ j w x1, lag between 2/rr and 2/rr + 2h
    lag = -np.angle(H[0] / z) / w          # out[k] is the state at k+1: remove that step
    assert abs(abs(H[0]) - 1.0) < 0.01 * w
    assert 2.0 / rr <= lag <= 2.0 / rr + 2.0 * h
    assert abs(H[1] / (1j * w * H[0]) - 1.0) < 0.02 * w


def test_lvtd_smooths_noise_compared_with_backward_difference():
    rng = np.random.default_rng(0)
    h = 0.01
    t = np.arange(2000) * h
    w = np.sin(t) + 0.01 * rng.standard_normal(len(t))
    td = TrackingDifferentiator(30.0, h)
    td.reset(w[0])
    x2 = np.array([td(wk)[1] for wk in w])
    bd = np.diff(w) / h
    assert np.std(x2[500:] - np.cos(t[500:] - 2 / 30)) < 0.2 * np.std(bd[500:] - np.cos(t[501:]))


def test_lvtd_refuses_unstable_step():
    with pytest.raises(ValueError, match="rr \\* h < 1"):
        TrackingDifferentiator(150.0, 0.01)
