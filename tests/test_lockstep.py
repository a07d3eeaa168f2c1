"""The lock-step protocol without ROS: the simulator's barrier on a fake clock, and the
controllers' step answers."""
import numpy as np
import pytest

from usv_sim.core.lockstep import ALL_DEGRADED_WAIT_S, STALL_S, StepBarrier
from usv_transport.lockstep import StepAnswers, StepPairs



def _barrier(n=3, **kw):
    args = dict(step_timeout_s=2.0, retry_s=0.25, startup_timeout_s=5.0)
    args.update(kw)
    b = StepBarrier(n, **args)
    b.start(np.ones(n, bool), now=0.0)
    return b


def _ticks(b, t0, t1, dt=0.02):
    """The watchdog on a fake clock, every dt from t0 to t1: (time, Tick) of the first tick
    that asks for something, else (t1, None)."""
    for j in range(int(round((t1 - t0) / dt)) + 1):
        now = t0 + j * dt
        t = b.tick(now)
        if t.advance is not None or t.retry is not None:
            return now, t
    return t1, None


def _answer(b, i, k, now, tau=(1.0, 2.0), xy=(3.0, 4.0)):
    took = b.take_cmd(i, k, tau, now)
    took |= b.take_desired(i, k, xy, now)
    return b.ready_to_step(now) if took else None


def test_a_step_closes_when_every_vessel_has_both_answers():
    b = _barrier()
    assert _answer(b, 0, 0, 0.01) is None
    assert _answer(b, 1, 0, 0.02) is None
    assert not b.take_cmd(2, 1, (9.0, 9.0), 0.03)          # another step's answer: not this one
    missing = _answer(b, 2, 0, 0.03)
    assert missing is not None and not missing.any()
    tau, desired = b.close(missing, 0.03)
    assert tau.tolist() == [[1.0, 2.0]] * 3 and desired.tolist() == [[3.0, 4.0]] * 3
    assert b.k == 1 and not b.answered().any() and b.missed.tolist() == [0, 0, 0]


def test_retry_then_time_out_marks_degraded_and_zero_thrust():
    b = _barrier(startup_timeout_s=0.0)
    _answer(b, 0, 0, 0.01)
    _answer(b, 1, 0, 0.01)
    now, t = _ticks(b, 0.02, 1.0)
    assert now == pytest.approx(0.26)                        # retry_s after publishing step 0
    assert t.retry.tolist() == [0, 2]                        # the leader again, for the waiting follower
    retries = 1
    while t.advance is None:                                 # every retry_s, until the time-out
        b.published(now)
        now, t = _ticks(b, now + 0.02, 3.0)
        retries += t.retry is not None
    assert now == pytest.approx(2.0) and retries == 7
    assert t.timed_out.tolist() == [False, False, True] and t.advance.tolist() == [False, False, True]
    tau, desired = b.close(t.advance, 2.01)
    assert tau[2].tolist() == [0.0, 0.0] and np.isnan(desired[2]).all()
    assert b.degraded.tolist() == [False, False, True] and b.missed.tolist() == [0, 0, 1]


def test_a_silent_degraded_vessel_is_not_waited_for_and_rejoins_when_it_answers():
    b = _barrier(startup_timeout_s=0.0)
    b.degraded[2] = True                       # started without its controller
    _answer(b, 0, 0, 0.01)
    missing = _answer(b, 1, 0, 0.01)
    assert missing.tolist() == [False, False, True]     # never heard from: skipped at once
    b.close(missing, 0.01)
    # it speaks again: waited for like any other, and rejoins with an answer in time
    b.take_cmd(2, 0, (0.0, 0.0), 0.02)                   # a stale step: heard, not taken
    _answer(b, 0, 1, 0.03)
    assert _answer(b, 1, 1, 0.03) is None                # follower_2 is awaited now
    missing = _answer(b, 2, 1, 0.04)
    assert not missing.any() and b.rejoined.tolist() == [False, False, True]
    assert not b.degraded.any()


def test_when_everyone_is_degraded_each_step_waits_a_little():
    b = _barrier(startup_timeout_s=0.0)
    b.degraded[:] = True
    assert b.tick(0.01).advance is None
    t = b.tick(ALL_DEGRADED_WAIT_S + 0.001)
    assert t.advance.tolist() == [True, True, True]


def test_a_stall_of_the_simulator_is_not_held_against_the_vessels():
    b = _barrier(startup_timeout_s=0.0)
    b.tick(0.02)
    t = b.tick(0.02 + STALL_S + 2.5)          # the simulator was stopped longer than the step timeout
    assert t.stalled_s == pytest.approx(STALL_S + 2.5)
    assert t.advance is None and not b.degraded.any()


def test_the_recorder_hold_stops_the_clock_of_the_timeouts():
    b = _barrier(recorder_max_lag=2, startup_timeout_s=0.0)
    for k in range(3):
        for i in range(3):
            _answer(b, i, k, 0.0)
        b.close(np.zeros(3, bool), 0.0)
    assert b.recorder_behind()
    b.hold(0.0)
    assert _ticks(b, 0.02, 10.0) == (10.0, None)      # held: no time-out, no retry
    assert not b.recorder_at(0, 10.0)                 # still behind
    assert b.recorder_at(1, 10.0)                     # caught up: publish the held step
    assert b.held_s == pytest.approx(10.0) and b.step_at == pytest.approx(10.0)
    b.hold(13.0)
    b.recorder_gone(14.0)
    assert b.held_since is None and not b.recorder_behind()


def test_real_time_holds_the_newest_command_until_it_ages_out():
    b = _barrier(realtime=True)
    assert not b.take_cmd(0, 0, (5.0, 1.0), 0.0) and not b.take_desired(0, 0, (1.0, 1.0), 0.0)
    assert b.tick(100.0).advance is None              # no barrier in real time
    missing = b.realtime_commands(0.3, cmd_timeout_s=0.5)
    assert missing.tolist() == [False, True, True]
    tau, desired = b.close(missing, 0.3)
    assert tau.tolist() == [[5.0, 1.0], [0.0, 0.0], [0.0, 0.0]] and desired[0].tolist() == [1.0, 1.0]
    assert b.realtime_commands(0.6, cmd_timeout_s=0.5).all()


def test_step_answers_compute_once_repeat_from_cache_and_reset_on_restart():
    sent, restarts = [], []
    a = StepAnswers(sent.append, lambda k, last: restarts.append((k, last)))
    assert a.new_step(0)
    a.answered(0, "answer 0")
    assert not a.new_step(0) and sent == ["answer 0"]        # the simulator's retry
    assert a.new_step(1) and not restarts
    a.answered(1, "answer 1")
    assert a.new_step(0) and restarts == [(0, 1)]             # an older step: the simulator restarted


def test_step_pairs_wait_for_both_and_forget_older_steps():
    p = StepPairs()
    p.own[1], p.leader[2] = "own 1", "leader 2"
    assert p.pop(1) is None and p.pop(2) is None
    p.own[2] = "own 2"
    assert p.pop(2) == ("own 2", "leader 2") and not p.own and not p.leader


def test_a_fleet_nodes_rows_are_answers_and_nan_is_no_desired_point():
    b = _barrier(n=3)
    seen = []
    took = b.take_rows(0, [1, 2], np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([[5.0, 6.0], [np.nan, np.nan]]),
                       0.01, check=lambda i, tau: seen.append(i))
    assert took and seen == [1, 2]
    assert b.has_cmd.tolist() == [False, True, True] and b.has_desired.tolist() == [False, True, False]
