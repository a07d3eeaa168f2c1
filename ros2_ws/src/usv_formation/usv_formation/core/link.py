"""The leader-to-follower radio link as a model: delay, jitter, loss and outages, seeded.

The kernels here have no `tc netem`, so the link is part of the simulation, applied at
the follower's end the same way in the headless run and in a lock-step ROS run: every
step the leader's state goes in (`send`), and what the follower holds at step k is the
newest state that has arrived by then (`receive`).  A state sent at step j arrives at
step j + round((delay + jitter U) / h), U uniform in [0, 1), unless it is lost (with
probability `loss`) or sent during an outage.  Each step draws the same two random
numbers, so a follower's link is the same whatever happens to the messages.

The follower steers on the state it holds, extrapolated from its stamp to now with the
leader's velocity and acceleration (`extrapolate`), not as if it were new; holding
nothing younger than `timeout`, it holds zero thrust (and re-initialises its law when a
state comes again).  No rclpy here.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import LeaderState


@dataclass(frozen=True)
class LinkSpec:
    delay: float = 0.0                              # [s]
    jitter: float = 0.0                             # [s], uniform extra delay in [0, jitter)
    loss: float = 0.0                               # probability a message is lost, [0, 1)
    outages: tuple[tuple[float, float], ...] = ()   # (start [s], duration [s]): nothing gets through
    timeout: float = 1.0                            # [s]: an older leader state is not steered on

    def any(self) -> bool:
        return self.delay > 0 or self.jitter > 0 or self.loss > 0 or bool(self.outages)


def extrapolate(ls: LeaderState, tau: float) -> LeaderState:
    """The leader's state `tau` seconds after its stamp, at constant acceleration (world frame)."""
    h2 = 0.5 * tau * tau
    return LeaderState(ls.x + ls.x_dot * tau + ls.x_ddot * h2, ls.y + ls.y_dot * tau + ls.y_ddot * h2,
                       ls.psi + ls.r * tau + ls.r_dot * h2, ls.x_dot + ls.x_ddot * tau, ls.y_dot + ls.y_ddot * tau,
                       ls.r + ls.r_dot * tau, ls.x_ddot, ls.y_ddot, ls.r_dot)


class LeaderLink:
    """One follower's end of the link."""

    def __init__(self, spec: LinkSpec, dt: float, seed: int):
        self.spec, self.dt = spec, float(dt)
        self.rng = np.random.default_rng(seed)
        self.inbox: list[tuple[int, int, LeaderState]] = []     # (arrival step, stamp step, state)
        self.held: tuple[int, LeaderState] | None = None        # (stamp step, state)
        self.timeout_steps = int(round(spec.timeout / dt))

    def delay_of(self, k: int) -> int | None:
        """The delay [steps] of the state sent at step k, or None if it is lost.  Draws the
        step's two random numbers: call it once per step, in order."""
        lose, jit = self.rng.random(2)
        t = k * self.dt
        if lose < self.spec.loss or any(a <= t < a + d for a, d in self.spec.outages):
            return None
        return int(round((self.spec.delay + self.spec.jitter * jit) / self.dt))

    def send(self, k: int, ls: LeaderState) -> None:
        """The leader's state of step k goes out."""
        d = self.delay_of(k)
        if d is not None:
            self.inbox.append((k + d, k, ls))

    def receive(self, k: int) -> tuple[int, LeaderState] | None:
        """(stamp step, state) of the newest state arrived by step k, or None if there is none
        younger than the timeout."""
        arrived = [m for m in self.inbox if m[0] <= k]
        if arrived:
            self.inbox = [m for m in self.inbox if m[0] > k]
            _, j, ls = max(arrived, key=lambda m: m[1])
            if self.held is None or j > self.held[0]:
                self.held = (j, ls)
        if self.held is None or k - self.held[0] > self.timeout_steps:
            return None
        return self.held
