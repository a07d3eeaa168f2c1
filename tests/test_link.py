"""The leader-to-follower link model (usv_formation.core.link) and its scenario field."""

import numpy as np
import pytest

from usv_formation.core.geometry import LeaderState
from usv_formation.core.link import LeaderLink, LinkSpec, extrapolate
from refusals import assert_refused
from usv_formation.scenario import load_scenario

DT = 0.01


def _ls(k):
    return LeaderState(float(k), 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_extrapolation_is_exact_at_constant_acceleration():
    ls = LeaderState(1.0, 2.0, 0.3, 0.5, -0.2, 0.1, 0.04, 0.02, -0.01)
    t = 0.7
    e = extrapolate(ls, t)
    assert e.x == pytest.approx(1.0 + 0.5 * t + 0.02 * t * t) and e.y == pytest.approx(2.0 - 0.2 * t + 0.01 * t * t)
    assert e.psi == pytest.approx(0.3 + 0.1 * t - 0.005 * t * t) and e.r == pytest.approx(0.1 - 0.01 * t)
    assert e.x_dot == pytest.approx(0.5 + 0.04 * t) and extrapolate(ls, 0.0) == ls


def test_a_delay_is_whole_steps_and_the_follower_holds_the_newest_arrived():
    link = LeaderLink(LinkSpec(delay=0.05), DT, 1)
    got = []
    for k in range(20):
        link.send(k, _ls(k))
        got.append(link.receive(k))
    assert got[:5] == [None] * 5
    assert [g[0] for g in got[5:]] == list(range(15))


def test_jitter_never_makes_the_follower_go_back_in_time():
    link = LeaderLink(LinkSpec(delay=0.02, jitter=0.1), DT, 3)
    stamps = []
    for k in range(2000):
        link.send(k, _ls(k))
        held = link.receive(k)
        if held:
            stamps.append((k, held[0]))
    js = [j for _, j in stamps]
    assert js == sorted(js)                                          # newest stamp only ever grows
    ages = np.array([k - j for k, j in stamps])
    assert ages.min() >= 2 and ages.max() <= 12                      # delay 2 steps + jitter < 10


def test_loss_and_outages_have_their_share_and_the_timeout_ends_the_hold():
    link = LeaderLink(LinkSpec(loss=0.2, outages=((5.0, 3.0),), timeout=0.5), DT, 7)
    fresh, none = 0, []
    for k in range(2000):
        link.send(k, _ls(k))
        held = link.receive(k)
        fresh += held is not None and held[0] == k
        if held is None:
            none.append(k)
    # outside the outage 80 % get through at once
    assert fresh / (2000 - 300) == pytest.approx(0.8, abs=0.03)
    assert none[0] == 550 and none[-1] == 799                        # 0.5 s after the last state, until the end


def test_the_link_draws_the_same_numbers_whatever_happens():
    a, b = LeaderLink(LinkSpec(loss=0.3, jitter=0.05), DT, 11), LeaderLink(LinkSpec(loss=0.3, jitter=0.05), DT, 11)
    for k in range(500):
        a.send(k, _ls(k))
        b.send(k, _ls(k))
        assert a.receive(k) == b.receive(k)


@pytest.mark.parametrize("text, field, says", [
    ("link: {delay: -0.1}", "link.delay", ">= 0"),
    ("link: {loss: 1.0}", "link.loss", "[0, 1)"),
    ("link: {jitter: 1000}", "link.jitter", "<= 200"),
    ("link: {outages: [[10]]}", "link.outages[0]", "[start, duration]"),
    ("link: {outages: [[10, 0]]}", "link.outages[0][1]", "> 0"),
    ("link: {timeout: 0}", "link.timeout", "> 0"),
    ("link: {latency: 0.1}", "link.latency", "unknown key"),
])
def test_bad_link_fields_are_named(tmp_path, line_path, text, field, says):
    assert_refused(tmp_path, line_path, text, field, says)


def test_a_cut_link_holds_zero_thrust_and_the_followers_rejoin(tmp_path, line_path):
    """The link cut from 30 s to 35 s: after the 1 s timeout every follower holds zero
    thrust until states arrive again, then settles back into the band; the paper case
    without a link is unchanged (no draw, no extrapolation)."""
    from usv_formation.core.runner import SERIES, run_headless
    p = tmp_path / "cut.yaml"
    p.write_text(f"base: {line_path}\nduration: 80\nlink: {{outages: [[30, 5]]}}\n")
    r = run_headless(load_scenario(p))
    tau = r.series[:, 1:, [SERIES.index("tau_u"), SERIES.index("tau_r")]]
    held = np.all(tau == 0.0, axis=(1, 2))
    k = lambda t: int(round(t / 0.01))                                  # noqa: E731
    # (zero thrust within the actuators' rate limits: about 0.2 s after the timeout)
    assert held[k(31.3):k(35.0)].all() and not held[k(29):k(30.99)].any() and not held[k(35.1):].any()
    for v in r.scenario.followers:
        m = r.metrics["vessels"][v.name]
        assert m["formation_settled"] and 35.0 < m["formation_settling_time_s"] < 60.0, m
    plain = tmp_path / "plain.yaml"
    plain.write_text(f"base: {line_path}\nduration: 80\nlink: {{}}\n")
    q = tmp_path / "q.yaml"
    q.write_text(f"base: {line_path}\nduration: 80\n")
    assert run_headless(load_scenario(plain)).metrics == run_headless(load_scenario(q)).metrics


def test_the_batch_refuses_a_link(tmp_path, line_path):
    from usv_formation.core.batch import run_batch
    p = tmp_path / "l.yaml"
    p.write_text(f"base: {line_path}\nduration: 1\nlink: {{loss: 0.1}}\n")
    with pytest.raises(ValueError, match="link: a lossy link is simulated run by run"):
        run_batch(load_scenario(p), [0, 1])
