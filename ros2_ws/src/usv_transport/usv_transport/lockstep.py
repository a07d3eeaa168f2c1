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
