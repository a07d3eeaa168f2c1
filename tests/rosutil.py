"""Helpers for tests that start ROS nodes: a private domain id and an in-process graph."""
from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

LOCK_DIR = Path(tempfile.gettempdir()) / "usv_formation_domains"


@contextlib.contextmanager
def private_domain():
    """Hold a ROS_DOMAIN_ID in 101..200 that no other test or run holds (scripts use 1..100)."""
    LOCK_DIR.mkdir(exist_ok=True)
    for domain in range(101, 201):
        f = open(LOCK_DIR / f"{domain}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
        return
    raise RuntimeError("no free ROS domain id in 101..200")


def params(**kw) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in kw.items()]


@contextlib.contextmanager
def graph(domain: int):
    """An initialised private Context (localhost discovery), shut down afterwards."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


def spin_until(executor, future, deadline_s: float) -> None:
    """Spin until the future is done; fail the test at the wall-clock deadline."""
    end = time.monotonic() + deadline_s
    while not future.done():
        if time.monotonic() > end:
            raise TimeoutError(f"graph did not finish within {deadline_s} s")
        executor.spin_once(timeout_sec=0.05)
