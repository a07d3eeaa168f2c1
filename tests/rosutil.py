"""Helpers for tests that start ROS nodes: a private domain id."""
from __future__ import annotations

import contextlib
import fcntl
import tempfile
from pathlib import Path

LOCK_DIR = Path(tempfile.gettempdir()) / "usv_formation_domains"
_USED: set[int] = set()   # never reuse a domain in one session: a destroyed node lingers in discovery


@contextlib.contextmanager
def private_domain():
    """Hold a ROS_DOMAIN_ID in 101..200 that no other test or run holds (scripts use 1..100)."""
    LOCK_DIR.mkdir(exist_ok=True)
    for domain in range(101, 201):
        if domain in _USED:
            continue
        f = open(LOCK_DIR / f"{domain}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _USED.add(domain)
        try:
            yield domain
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
        return
    raise RuntimeError("no free ROS domain id in 101..200")
