"""The DSSMC laws eq. (18)-(36): kinematics, sliding-surface signs, limits, guards."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from usv_formation.core.dssmc import (ARRAY_MATH, POSITION_INTEGRAL_FORMS, SCALAR_MATH, ControllerConfig,
                                      DSSMCController, Gains, approach, soft_start)
from usv_formation.core.geometry import Reference
from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.model import VesselParams, dynamics, rk4_step

P = VesselParams()
WIDE = ActuatorLimits(1e6, 1e6, 1e9, 1e9)


def test_virtual_velocity_law_drives_kinematic_error_to_zero():
    """With u = alpha_u, v = alpha_v exactly (eq. 18 into eq. 15): e' = -diag(k1, k2) e / W, so V' < 0."""
    g = Gains(k1=4.0, k2=2.0, C=10.0)
    ctrl = DSSMCController(g, WIDE, P, ControllerConfig(), 0.001)
    ref = Reference(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    x, y, psi = 8.0, -6.0, 0.7
    V = [0.5 * (x * x + y * y)]
    for _ in range(20000):
        au, av, _, _ = ctrl._alpha_and_p((x, y, psi, 0.0, 0.0, 0.0), ref)
        W = math.sqrt(x * x + y * y + g.C)
        xd, yd = au * math.cos(psi) - av * math.sin(psi), au * math.sin(psi) + av * math.cos(psi)
        assert (xd, yd) == pytest.approx((-g.k1 * x / W, -g.k2 * y / W))
        x, y = x + 0.001 * xd, y + 0.001 * yd
        V.append(0.5 * (x * x + y * y))
    assert np.all(np.diff(V) < 0)
    assert math.hypot(x, y) < 0.05


def _closed_loop_single(gains, n, h=0.01, x0=(0.0, 2.0, 0.3, 0.5, 0.0, 0.0), cfg=ControllerConfig()):
    """One vessel, nominal plant, no disturbance, following the line y = 0 at 1 m/s."""
    ctrl = DSSMCController(gains, WIDE, P, cfg, h)
    x = np.array(x0, float)
    log = []
    for k in range(n):
        t = k * h
        ref = Reference(1.0 * t, 0.0, 1.0, 0.0, 0.0, 0.0)
        tau = ctrl.step(tuple(x), ref)
        log.append(dict(ctrl.terms, t=t))
        x = rk4_step(dynamics, t, x, h, np.array(tau), np.zeros(3), P)
    return log


def test_surge_sliding_surface_follows_reaching_law():
    """eq. (23): s1' = -eps1 tanh(s1) - eta1 s1.  A sign error in eq. (19)/(24) makes s1 grow."""
    g = Gains(eta1=2.0, eps1=0.05, T1=0.01, T2=0.01)
    log = _closed_loop_single(g, 300, x0=(0.0, 0.5, 0.0, 1.8, 0.0, 0.0))
    s1 = np.array([e["s1"] for e in log])
    assert abs(s1[0]) > 0.2
    # predicted by the reaching law from s1(0)
    pred = [s1[0]]
    for _ in range(len(s1) - 1):
        pred.append(pred[-1] + 0.01 * (-g.eps1 * math.tanh(pred[-1]) - g.eta1 * pred[-1]))
    assert_allclose(s1[50:], np.array(pred)[50:], atol=0.02 * abs(s1[0]))
    assert abs(s1[-1]) < 0.01 * abs(s1[0])


@pytest.mark.parametrize("x0", [(0.0, 0.5, 0.0, 1.0, 0.0, 0.0), (0.0, -1.0, 0.2, 1.0, 0.0, 0.0)])
def test_yaw_sliding_surface_follows_reaching_law(x0):
    """eq. (33): s2' = -eps2 tanh(s2) - eta2 s2, while alpha_u stays near 1 (eq. 34 well posed).

    The law solves s2' = ... taking v''_f as measured; r'_d also moves v''_f (eq. 3,
    gain -m11 u / m22), a loop that converges since m11 u / (m22 alpha_u) < 1, so s2
    follows the law within about 10 % of s2(0).  A sign error in eq. (34)/(36) diverges.
    """
    g = Gains(eta2=1.0, eps2=0.05, lambda2=5.0, lambda3=0.5)
    log = _closed_loop_single(g, 1500, x0=x0)
    s2 = np.array([e["s2"] for e in log])
    pred = [s2[0]]
    for _ in range(len(s2) - 1):
        pred.append(pred[-1] + 0.01 * (-g.eps2 * math.tanh(pred[-1]) - g.eta2 * pred[-1]))
    assert abs(s2[0]) > 3.0
    assert_allclose(s2[:300], np.array(pred)[:300], atol=0.1 * abs(s2[0]))
    assert np.max(np.abs(s2[1000:])) < 1e-3 * abs(s2[0])


def test_position_converges_single_vessel():
    """Leader gains of Table 2 from 0.5 m off the path.

    Measured: 0.29 m at 5 s, 0.0007 m at 20 s, then a slow excursion of the sway
    integral mode (pole about -lambda3/lambda2 = -0.022 1/s) peaking at 0.047 m.
    """
    log = _closed_loop_single(Gains(), 6000, x0=(0.0, 0.5, 0.0, 1.0, 0.0, 0.0))
    err = np.hypot([e["xe"] for e in log], [e["ye"] for e in log])
    assert err[0] == pytest.approx(0.5)
    assert err[500] < 0.3
    assert err[2000] < 0.005
    assert np.max(err[3000:]) < 0.05


def test_commands_respect_magnitude_and_rate_limits():
    lim = ActuatorLimits(5.0, 1.0, 20.0, 10.0)
    ctrl = DSSMCController(Gains(), lim, P, ControllerConfig(), 0.01)
    x = np.array([0.0, 8.0, 2.0, 0.0, 0.0, 0.0])
    prev = (0.0, 0.0)
    for k in range(2000):
        t = k * 0.01
        tau = ctrl.step(tuple(x), Reference(t, 0.0, 1.0, 0.0, 0.0, 0.0))
        assert abs(tau[0]) <= 5.0 and abs(tau[1]) <= 1.0
        assert abs(tau[0] - prev[0]) <= 0.2 + 1e-12 and abs(tau[1] - prev[1]) <= 0.1 + 1e-12
        prev = tau
        x = rk4_step(dynamics, t, x, 0.01, np.array(tau), np.zeros(3), P)


@pytest.mark.parametrize("psi", [-1e-3, -1e-9, 0.0, 1e-9, 1e-3])
def test_yaw_law_bounded_as_alpha_u_crosses_zero(psi):
    """Reference straight abeam (alpha_u = 0 at psi = 0): eq. (34) divides by the floored |alpha_u|."""
    cfg = ControllerConfig(alpha_u_min=0.1)
    ctrl = DSSMCController(Gains(), WIDE, P, cfg, 0.01)
    ref = Reference(0.0, 5.0, 0.0, 0.0, 0.0, 0.0)
    ctrl.step((0.0, 0.0, psi, 0.0, 0.0, 0.0), ref)
    t = ctrl.terms
    assert abs(t["alpha_u"]) < 1e-2
    assert math.isfinite(t["tau_r_raw"]) and math.isfinite(t["r_dot_d"])
    # |r'_d| <= |numerator| / alpha_u_min
    numerator = abs(t["r_dot_d"]) * max(abs(t["alpha_u"]), 0.1)
    assert abs(t["r_dot_d"]) <= numerator / 0.1 + 1e-12
    assert abs(t["tau_r_raw"]) < 1e3


def test_floor_abs_keeps_sign():
    assert SCALAR_MATH.floor_abs(0.05, 0.1) == 0.1
    assert SCALAR_MATH.floor_abs(-0.05, 0.1) == -0.1
    assert SCALAR_MATH.floor_abs(0.0, 0.1) == 0.1
    assert SCALAR_MATH.floor_abs(-0.3, 0.1) == -0.3
    assert_allclose(ARRAY_MATH.floor_abs(np.array([0.05, -0.05, 0.0, -0.3]), 0.1), [0.1, -0.1, 0.1, -0.3])


def test_heading_wrap_gives_identical_commands():
    """The laws use psi only through sin/cos: psi and psi + 2 pi give the same commands."""
    a = DSSMCController(Gains(), WIDE, P, ControllerConfig(), 0.01)
    b = DSSMCController(Gains(), WIDE, P, ControllerConfig(), 0.01)
    for k, psi in enumerate(np.linspace(math.pi - 0.05, math.pi + 0.05, 20)):
        ref = Reference(-k * 0.01, 0.5, -1.0, 0.0, 0.0, 0.0)
        wrapped = math.atan2(math.sin(psi), math.cos(psi))
        ta = a.step((0.0, 0.0, psi, 0.8, 0.0, 0.01), ref)
        tb = b.step((0.0, 0.0, wrapped, 0.8, 0.0, 0.01), ref)
        assert_allclose(ta, tb, rtol=1e-9, atol=1e-9)


def test_batch_math_equals_scalar_math():
    """ARRAY_MATH runs a batch of vessels through the same code; each lane equals the scalar run."""
    states = [(0.0, 2.0, 0.3, 0.5, 0.0, 0.0), (1.0, -1.0, -0.4, 0.2, 0.1, 0.05), (-2.0, 0.5, 1.2, 0.0, 0.0, 0.0)]
    scalars = [DSSMCController(Gains(), ActuatorLimits(30, 20, 150, 100), P, ControllerConfig(), 0.01)
               for _ in states]
    batch = DSSMCController(Gains(), ActuatorLimits(30, 20, 150, 100), P, ControllerConfig(), 0.01, xp=ARRAY_MATH)
    arr = tuple(np.array(c) for c in zip(*states))
    for k in range(50):
        ref = Reference(0.01 * k, 0.0, 1.0, 0.0, 0.0, 0.0)
        tb = batch.step(arr, ref)
        for i, c in enumerate(scalars):
            ts = c.step(states[i], ref)
            assert_allclose([tb[0][i], tb[1][i]], ts, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("anti_windup", [True, False])
def test_integrals_hold_while_saturated_only_with_anti_windup(anti_windup):
    lim = ActuatorLimits(30.0, 0.05, 150.0, 100.0)    # tiny yaw moment: tau_r saturates at once
    ctrl = DSSMCController(Gains(), lim, P, ControllerConfig(anti_windup=anti_windup), 0.01)
    x = np.array([0.0, 6.0, 0.0, 0.0, 0.0, 0.0])
    ints = []
    for k in range(300):
        t = k * 0.01
        tau = ctrl.step(tuple(x), Reference(t, 0.0, 1.0, 0.0, 0.0, 0.0))
        ints.append(ctrl.int_ve)
        x = rk4_step(dynamics, t, x, 0.01, np.array(tau), np.zeros(3), P)
    assert abs(ctrl.terms["tau_r_raw"]) > 0.05      # still saturated at the end
    if anti_windup:
        assert ints[-1] == ints[0] == 0.0
    else:
        assert abs(ints[-1]) > 0.01


@pytest.mark.parametrize("xp", [SCALAR_MATH, ARRAY_MATH], ids=["scalar", "array"])
def test_forward_only_floors_the_surge_reference_not_only_its_magnitude(xp):
    """A vessel 4 m ahead of a reference point coming at 0.5 m/s: eq. (18) asks it to back
    towards it (alpha_u < 0); forward_only makes that alpha_u_min ahead, and a reference
    ahead of the vessel is left as it is."""
    def alpha_u(ahead_m, **cfg):
        ctrl = DSSMCController(Gains(), ActuatorLimits(30.0, 20.0, 150.0, 100.0), P, ControllerConfig(**cfg), 0.01, xp)
        state = (ahead_m, 0.0, 0.0, 0.0, 0.0, 0.0)
        ctrl.step(state if xp is SCALAR_MATH else tuple(np.array([s]) for s in state),
                  Reference(0.0, 0.0, 0.5, 0.0, 0.0, 0.0))
        return np.asarray(ctrl.terms["alpha_u"]).item()
    assert alpha_u(4.0) < 0.0
    assert alpha_u(4.0, forward_only=True) == 0.1 and alpha_u(4.0, forward_only=True, alpha_u_min=0.3) == 0.3
    assert alpha_u(-4.0, forward_only=True) == alpha_u(-4.0) > 0.1


def _line_run(cfg, steps=6000):
    """On a line at 1 m/s from 5 m off, a steady push the observer's slow surge channel hardly
    follows: the position errors' integrals, |(x_e, y_e)| and the command of every step."""
    ctrl = DSSMCController(Gains(C=100.0), ActuatorLimits(30.0, 20.0, 150.0, 100.0), P, cfg, 0.01)
    x = np.array([0.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    ints, err, taus = [], [], []
    for k in range(steps):
        t = k * 0.01
        tau = ctrl.step(tuple(x), Reference(t, 0.0, 1.0, 0.0, 0.0, 0.0))
        ints.append((ctrl.int_xe, ctrl.int_ye))
        err.append(math.hypot(ctrl.terms["xe"], ctrl.terms["ye"]))
        taus.append(tau)
        x = rk4_step(dynamics, t, x, 0.01, np.array(tau), np.array([-1.0, 0.0, 0.0]), P)
    return np.array(ints), np.array(err), taus


@pytest.mark.parametrize("form", POSITION_INTEGRAL_FORMS)
def test_the_position_integral_removes_a_steady_offset_and_winds_nothing_up_far_off(form):
    slow = dict(observer_bandwidth=(0.005, 10.0, 10.0))
    _, plain, _ = _line_run(ControllerConfig(**slow), steps=12000)
    ints, integ, _ = _line_run(ControllerConfig(**slow, position_integral=0.05, position_integral_zone=2.0,
                                             position_integral_form=form), steps=12000)
    far = integ > 2.0
    assert far[0] and np.all(ints[:np.argmin(far)] == 0.0)     # nothing integrated until within 2 m
    assert plain[-500:].mean() > 0.5                             # the plain law keeps an offset ...
    assert integ[-500:].mean() < 0.3 * plain[-500:].mean()      # ... which the integral removes


def test_soft_start_is_a_smoothstep_from_zero_to_one():
    assert soft_start(0.0, 2.0) == (0.0, 0.0) and soft_start(2.0, 2.0) == (1.0, 0.0)
    assert soft_start(5.0, 0.0) == (1.0, 0.0) and soft_start(0.0, 0.0) == (1.0, 0.0)   # off
    t = np.linspace(0.0, 2.0, 201)
    f = np.array([soft_start(ti, 2.0)[0] for ti in t])
    assert np.all(np.diff(f) > 0.0)
    f_dot = np.array([soft_start(ti, 2.0)[1] for ti in t])
    assert_allclose(f_dot[1:-1], (f[2:] - f[:-2]) / (t[2] - t[0]), atol=1e-4)


def test_approach_eases_from_its_gain_to_one():
    assert approach(0.0, 3.0, 2.0) == (3.0, 0.0) and approach(2.0, 3.0, 2.0) == (1.0, 0.0)
    assert approach(1.0, 1.0, 2.0) == (1.0, 0.0) and approach(1.0, 3.0, 0.0) == (1.0, 0.0)   # off
    assert approach(1.0, 3.0, 2.0) == (2.0, -2.0 * 1.5 / 2.0)       # half-way: s = 1/2, s' = 1.5 / 2 s
    t = np.linspace(0.0, 2.0, 201)
    g = np.array([approach(ti, 3.0, 2.0)[0] for ti in t])
    assert np.all(np.diff(g) < 0.0)
    g_dot = np.array([approach(ti, 3.0, 2.0)[1] for ti in t])
    assert_allclose(g_dot[1:-1], (g[2:] - g[:-2]) / (t[2] - t[0]), atol=1e-4)


SCALES = {  # a config, its scale of eq. (18)'s k1, k2 at time t, and the central difference's error in p
    "soft start": (ControllerConfig(soft_start_s=2.0), lambda t: soft_start(t, 2.0)[0], 2e-4),
    # with the approach the product f g has larger second derivatives: 2.6e-4 at n = 40 (2.6e-6 at dt / 10)
    "and approach": (ControllerConfig(soft_start_s=2.0, approach_gain=3.0, approach_s=4.0),
                     lambda t: soft_start(t, 2.0)[0] * approach(t, 3.0, 4.0)[0], 5e-4)}


@pytest.mark.parametrize("case", SCALES)
@pytest.mark.parametrize("n", [0, 40, 150, 300])
def test_soft_start_scales_the_position_feedback_and_takes_its_rate_into_p(n, case):
    """soft_start_s = 2 s (and approach_gain 3 over 4 s): eq. (18)'s feedback -h k e / W scaled
    by h(n dt), the soft start's f (times the approach's g), and eq. (28)'s p the time
    derivative of (A, B) along a motion (central difference; r = 0), h' included."""
    cfg, scale, tol = SCALES[case]
    dt, psi, vel = 0.01, 0.3, np.array([0.8, 0.2])
    plain = DSSMCController(Gains(), WIDE, P, ControllerConfig(), dt)
    soft = DSSMCController(Gains(), WIDE, P, cfg, dt)
    R = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])

    def world_ab(ctrl, k):
        ctrl.n_steps = k
        x, y = np.array([3.0, -2.0]) + R @ vel * (k * dt)
        ref = Reference(k * dt, 0.0, 1.0, 0.0, 0.0, 0.0)          # a point moving along x at 1 m/s
        au, av, p, _ = ctrl._alpha_and_p((x, y, psi, *vel, 0.0), ref)
        return R @ np.array([au, av]), p

    h = scale(n * dt)
    ab_soft, p = world_ab(soft, n)
    ab_plain, _ = world_ab(plain, n)
    assert_allclose(ab_soft, (1.0 - h) * np.array([1.0, 0.0]) + h * ab_plain, atol=1e-12)
    if n > 0:
        dA, dB = (world_ab(soft, n + 1)[0] - world_ab(soft, n - 1)[0]) / (2 * dt)
        assert p == pytest.approx(-dA * math.sin(psi) + dB * math.cos(psi), abs=tol)


@pytest.mark.parametrize("form", POSITION_INTEGRAL_FORMS)
def test_the_position_integral_changes_nothing_outside_its_zone(form):
    """Far off the integrals do not advance, so neither they nor their rates (eq. 27) enter
    the law: from 5 m off with a 2 m zone, the same commands as without the integral until
    the vessel first comes within 2 m."""
    def commands(cfg):
        _, err, taus = _line_run(cfg, steps=3000)
        return list(zip(taus, err))
    plain = commands(ControllerConfig())
    integ = commands(ControllerConfig(position_integral=0.05, position_integral_zone=2.0, position_integral_form=form))
    far = next(k for k, (_, e) in enumerate(integ) if e < 2.0)
    assert far > 100
    assert [tau for tau, _ in integ[:far]] == [tau for tau, _ in plain[:far]]
    assert integ[-1][0] != plain[-1][0]                 # and within the zone it does act
