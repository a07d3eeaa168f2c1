"""The simulator's side of the lock-step protocol, without ROS: the step barrier.

Step k goes out (every vessel's odometry, stamped k h); the barrier collects each
vessel's two answers for step k (its command and its desired point) and says when
the plant may integrate to k + 1.  Time is passed in (`now`, wall seconds from any
monotonic clock), so the rules below are tested with a fake clock.

  * Messages lost at start-up are recovered: after `retry_s` without an answer the
    step is published again to the vessels that have not answered (`Tick.retry`; the
    leader too whenever a follower waits, since the leader's answer carries the state
    the followers need).
  * A vessel that has not answered after `step_timeout_s` (step 0: `startup_timeout_s`,
    if longer) gets zero thrust for the step, is counted as missed and marked degraded.
    A degraded vessel is not waited for while it is silent; once heard from again it
    is waited for like any other, and rejoins when it answers a step in time.
  * If every vessel is degraded (a stall of the whole machine), each step waits up to
    ALL_DEGRADED_WAIT_S for them instead of racing ahead of controllers that are only slow.
  * A tick that comes more than STALL_S late means the simulator itself did not run
    (SIGSTOP, a starved CPU): that time is not held against the vessels.
  * With a recorder, the next step is held while the recorder is more than
    `recorder_max_lag` steps behind, and the hold is not held against the vessels.

Real time has no barrier: each vessel's last command holds, and one older than
`cmd_timeout_s` gives zero thrust (`realtime_commands`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ALL_DEGRADED_WAIT_S = 0.1
STALL_S = 0.5


@dataclass
class Tick:
    """What a watchdog tick asks of the simulator (at most one of advance and retry)."""

    advance: np.ndarray | None = None     # close the step now; the vessels without an answer (bool, n)
    timed_out: np.ndarray | None = None   # the vessels just marked degraded (bool, n), with advance
    retry: np.ndarray | None = None       # publish the step again to these vessel indices
    stalled_s: float = 0.0                # the simulator itself did not run this long (not counted)


class StepBarrier:
    """Collects step k's answers of n vessels and decides when to step (module docstring)."""

    def __init__(self, n: int, step_timeout_s: float, retry_s: float, startup_timeout_s: float,
                 recorder_max_lag: int | None = None, realtime: bool = False):
        """`recorder_max_lag`: hold a step while a recorder is more than this many steps
        behind (None: no recorder to wait for).  `realtime`: no barrier, only the
        newest answers (realtime_commands)."""
        self.n, self.realtime = n, realtime
        self.step_timeout, self.retry_s, self.startup_timeout = step_timeout_s, retry_s, startup_timeout_s
        self.recorder_max_lag = recorder_max_lag
        self.k = 0
        self.cmd = np.zeros((n, 2))                  # the command received for step k
        self.has_cmd = np.zeros(n, bool)
        self.desired = np.full((n, 2), np.nan)       # the desired point received for step k
        self.has_desired = np.zeros(n, bool)
        self.n_answered = 0                          # vessels with both of the step's answers in
        self.last_desired = np.full((n, 2), np.nan)  # each vessel's newest desired point
        self.degraded = np.zeros(n, bool)
        self.last_heard = np.full(n, -math.inf)      # when any message of the vessel came
        self.missed = np.zeros(n, dtype=np.int64)
        self.last_cmd = np.zeros((n, 2))             # real time: newest command and when it came
        self.last_cmd_at = np.full(n, -math.inf)
        self.step_at = self.published_at = self.last_tick = 0.0
        self.running = False
        self.recorder_k = 0                          # the newest step the recorder has written
        self.held_since: float | None = None         # holding step k for the recorder since then
        self.held_s = 0.0

    # --- start and answers --------------------------------------------------------
    def start(self, ready: np.ndarray, now: float) -> None:
        """Step 0 goes out; the vessels not `ready` (no controller matched) start degraded."""
        self.degraded[~np.asarray(ready, bool)] = True
        self.running = True
        self.step_at = self.published_at = self.last_tick = now

    def published(self, now: float) -> None:
        """Step k (or a part of it) was just published."""
        self.published_at = now

    def take_cmd(self, i: int, k: int, tau, now: float) -> bool:
        """Vessel i's command for step k; True if it is one the barrier waited for."""
        self.last_heard[i] = now
        if self.realtime:
            self.last_cmd[i], self.last_cmd_at[i] = tau, now
            return False
        if not self.running or k != self.k or self.has_cmd[i]:
            return False
        self.cmd[i], self.has_cmd[i] = tau, True
        self.n_answered += bool(self.has_desired[i])
        return True

    def take_desired(self, i: int, k: int, xy, now: float) -> bool:
        """Vessel i's desired point for step k; True if it is one the barrier waited for."""
        self.last_heard[i] = now
        if self.realtime:
            self.last_desired[i] = xy
            return False
        if not self.running or k != self.k or self.has_desired[i]:
            return False
        self.desired[i], self.has_desired[i] = xy, True
        self.n_answered += bool(self.has_cmd[i])
        return True

    def take_rows(self, k: int, idx, tau: np.ndarray, desired: np.ndarray, now: float, check=None) -> bool:
        """A fleet node's answers for step k, one row per vessel index in `idx`; a row whose
        desired point is NaN has none this step (a stale leader).  `check(i, tau)` sees every
        command.  True if any was one the barrier waited for."""
        took = False
        for row, i in enumerate(idx):
            cmd = (float(tau[row, 0]), float(tau[row, 1]))
            if check is not None:
                check(i, cmd)
            took |= self.take_cmd(i, k, cmd, now)
            if np.isfinite(desired[row]).all():
                took |= self.take_desired(i, k, (float(desired[row, 0]), float(desired[row, 1])), now)
        return took

    def answered(self) -> np.ndarray:
        return self.has_cmd & self.has_desired

    def skipped(self, now: float) -> np.ndarray:
        """Degraded vessels not heard from within the step timeout: not waited for."""
        return self.degraded & (now - self.last_heard > self.step_timeout)

    def ready_to_step(self, now: float) -> np.ndarray | None:
        """After an answer: the vessels without one if the step may close now, else None.

        A degraded vessel that answered this step rejoins (`rejoined` says which)."""
        self.rejoined = np.zeros(self.n, bool)
        # every answer but a step's last: someone is awaited and nobody may be skipped
        # (a plain count: this runs 2 n times a step)
        if self.n_answered < self.n and not self.degraded.any():
            return None
        if self.held_since is not None:
            return None
        answered, skipped = self.answered(), self.skipped(now)
        if skipped.all():
            if not answered.all():
                return None           # tick() gives up after ALL_DEGRADED_WAIT_S
        elif not np.all(answered | skipped):
            return None
        self.rejoined = self.degraded & answered
        self.degraded[self.rejoined] = False
        return ~answered

    # --- closing a step -----------------------------------------------------------
    def close(self, missing: np.ndarray, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Close step k: (commands, desired points) to apply and score, then on to k + 1.

        A vessel in `missing` gets zero thrust and a missed step; its desired point is
        its newest one (NaN if it never sent one)."""
        tau = np.where(missing[:, None], 0.0, self.cmd)
        self.missed += missing
        desired = np.where(self.has_desired[:, None], self.desired, self.last_desired)
        self.last_desired = desired
        self.has_cmd[:] = False
        self.has_desired[:] = False
        self.n_answered = 0
        self.k += 1
        self.step_at = now
        return tau, desired

    def realtime_commands(self, now: float, cmd_timeout_s: float) -> np.ndarray:
        """Real time: hold each vessel's newest command; the vessels whose command is older
        than `cmd_timeout_s` (bool, n) get zero thrust in the close() that follows."""
        fresh = now - self.last_cmd_at <= cmd_timeout_s
        self.cmd[:] = np.where(fresh[:, None], self.last_cmd, 0.0)
        self.desired[:] = self.last_desired
        self.has_desired[:] = ~np.isnan(self.last_desired[:, 0])
        return ~fresh

    # --- the recorder ---------------------------------------------------------------
    def recorder_behind(self) -> bool:
        return (self.recorder_max_lag is not None and not self.realtime
                and self.k - self.recorder_k > self.recorder_max_lag)

    def hold(self, now: float) -> None:
        """Do not publish step k until the recorder has caught up (release)."""
        self.held_since = now

    def recorder_at(self, k: int, now: float) -> bool:
        """The recorder has written step k; True if a held step is to be published now."""
        self.recorder_k = k
        if self.held_since is not None and not self.recorder_behind():
            self.release(now)
            return True
        return False

    def release(self, now: float) -> None:
        """End a hold; its time does not count against the vessels' timeouts."""
        held = now - self.held_since
        self.held_since = None
        self.held_s += held
        self.shift(held)

    def recorder_gone(self, now: float) -> None:
        """Stop waiting for a recorder (it left the graph)."""
        self.recorder_max_lag = None
        if self.held_since is not None:
            self.release(now)

    # --- the watchdog -------------------------------------------------------------
    def shift(self, seconds: float) -> None:
        """Time the simulator did not step the vessels does not count against their timeouts."""
        self.step_at += seconds
        self.published_at += seconds
        self.last_heard += seconds

    def tick(self, now: float) -> Tick:
        """A periodic check while running lock-step (and not held): time-outs and retries."""
        out = Tick()
        stalled, self.last_tick = now - self.last_tick, now
        if stalled > STALL_S:
            self.shift(stalled)                 # the answers that came meanwhile are still queued
            out.stalled_s = stalled
        if not self.running or self.realtime or self.held_since is not None:
            return out
        answered, skipped = self.answered(), self.skipped(now)
        waiting = ~(answered | skipped)
        timeout = self.timeout_now
        if skipped.all():
            if now - self.step_at >= min(self.step_timeout, ALL_DEGRADED_WAIT_S):
                out.advance = ~answered
            elif now - self.published_at >= self.retry_s:
                out.retry = np.nonzero(~answered)[0]
        elif now - self.step_at >= timeout:
            out.timed_out = waiting
            self.degraded |= waiting
            out.advance = ~answered
        elif now - self.published_at >= self.retry_s:
            # the leader answers a repeated step from its cache, formation_state included,
            # so a follower that lost the leader's message gets it again
            retry = waiting.copy()
            retry[0] |= waiting[1:].any()
            out.retry = np.nonzero(retry)[0]
        return out

    @property
    def timeout_now(self) -> float:
        """The time-out in force for step k: step 0 is still start-up (a controller already
        matched may not be spinning yet), so it waits startup_timeout_s if that is longer."""
        return max(self.step_timeout, self.startup_timeout) if self.k == 0 else self.step_timeout
