"""The controllers' side of the lock-step protocol, without ROS.

The simulator publishes step k (each vessel's odometry, stamped k h) and waits for each
vessel's answer (command and desired point, stamped k h); after `retry_s` without one
it publishes step k again (usv_sim.core.lockstep.StepBarrier).  A controller therefore:
  * computes a step once: the same step again is answered from a cache, bit for bit
    (its first answer was lost, or the leader's state for a follower was);
  * takes a step older than its last as the simulator's restart, and resets;
  * in a follower, waits until it holds both its own input and the leader's state of
    the same step (StepPairs).
The follower, leader and fleet nodes all use these two classes.
"""
from __future__ import annotations

from typing import Callable


class StepAnswers:
    """Which steps to compute, and the cache that answers a repeated one.

    `resend(cached)` publishes a cached answer again; `restart(k, last_k)` is called
    when step k comes after the later step last_k (the controller resets there).
    """

    def __init__(self, resend: Callable[[object], None], restart: Callable[[int, int], None]):
        self._resend, self._restart = resend, restart
        self.last_k = -1
        self._cached = None

    def new_step(self, k: int) -> bool:
        """True if step k is to be computed; a repeat of the last step is answered here."""
        if k == self.last_k:
            self._resend(self._cached)
            return False
        if k < self.last_k:
            self._restart(k, self.last_k)
        return True

    def answered(self, k: int, cached) -> None:
        """Step k was answered with `cached` (whatever `resend` takes)."""
        self.last_k, self._cached = k, cached


class StepPairs:
    """Lock-step: a follower's own input and the leader's state of each step, waiting for each other."""

    def __init__(self):
        self.own: dict[int, object] = {}
        self.leader: dict[int, object] = {}

    def pop(self, k: int):
        """(own input, leader state) of step k once both are in, forgetting older steps; else None."""
        if k not in self.own or k not in self.leader:
            return None
        pair = self.own.pop(k), self.leader.pop(k)
        for buf in (self.own, self.leader):
            for old in [j for j in buf if j < k]:
                del buf[old]
        return pair


class SensedSteps:
    """With sensors: each step's samples come on their own topics, in any order.  Which
    samples step k delivers follows from the sensors' rates and latencies (`due(k)`, from
    the scenario); a dropped sample comes as a marker (value None).  The pacer (the gyro,
    every step, no latency) names the steps; a step is ready when every sample due in it
    is in.  Steps are handed out in order."""

    def __init__(self, due, pacer: str):
        self.due, self.pacer = due, pacer
        self.samples: dict[tuple[str, int], object] = {}     # (sensor, measured step) -> value or None
        self.steps: set[int] = set()

    def sample(self, kind: str, j: int, value) -> None:
        self.samples[(kind, j)] = value
        if kind == self.pacer:
            self.steps.add(j)

    def ready(self, wait: bool = True):
        """Yield (k, [(sensor, measured step, value)]) for each step whose samples are all in,
        lowest step first, dropped ones left out (`wait=False`, real time: every step the
        pacer named, with what is in)."""
        for k in sorted(self.steps):
            need = self.due(k)
            if wait and any(key not in self.samples for key in need):
                return
            self.steps.discard(k)
            got = [(kind, j, self.samples.pop((kind, j))) for kind, j in need if (kind, j) in self.samples]
            yield k, [(kind, j, v) for kind, j, v in got if v is not None]
            for key in [key for key in self.samples if key[1] < k - 1000]:
                del self.samples[key]        # left over from a step that was given up

    def clear(self) -> None:
        self.samples.clear()
        self.steps.clear()
