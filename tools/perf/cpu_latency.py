"""Keep idle CPUs awake while a run lasts: `python -m tools.perf.cpu_latency`.

A lock-step step hops from process to process, and each hop wakes a process that was
waiting.  When that process's CPU was idle and halted, the hop waits for the CPU to wake
up, and on a virtual machine (this project's machines) the hypervisor does the waking.
Linux PM QoS lets a process ask for a bound on that latency: while it holds
/dev/cpu_dma_latency open with a value written to it, cpuidle uses only idle states
that wake within that many microseconds.  With 0, an idle CPU polls instead of halting.

The cost: idle CPUs spin at full power for as long as this runs, and on a shared host
they take that time from the neighbours.  So it is opt-in (`run_scenario.sh
--low-latency`) and lasts only as long as this process: the kernel drops the request
when the file is closed, however the process ends.

Prints "holding cpu_dma_latency 0 us" once it holds, then waits for SIGINT/SIGTERM
(exit 0).  Exit 2, with the reason, if the device is missing or not writable (it is
root's).  USV_CPU_LATENCY_DEVICE replaces the device path (tests).
"""
from __future__ import annotations

import contextlib
import os
import signal
import struct
import sys

from usv_transport.parent import exit_with_parent

DEVICE = "/dev/cpu_dma_latency"


def device() -> str:
    return os.environ.get("USV_CPU_LATENCY_DEVICE", DEVICE)


def current_us() -> int | None:
    """The latency bound in force now [us] (reading the device needs root), or None."""
    try:
        with open(device(), "rb") as f:
            raw = f.read(4)
    except OSError:
        return None
    return struct.unpack("<i", raw)[0] if len(raw) == 4 else None


class Unavailable(Exception):
    """The device is missing or not writable; the message says which."""


def _hold() -> int:
    """Open the device and ask for 0 us; the file descriptor keeps the request."""
    path = device()
    fd = -1
    try:
        fd = os.open(path, os.O_WRONLY)
        os.write(fd, struct.pack("<i", 0))
    except OSError as exc:
        if fd >= 0:
            os.close(fd)
        raise Unavailable(f"cannot hold {path}: {exc.strerror}"
                          + (" (it needs root)" if isinstance(exc, PermissionError) else "")) from None
    return fd


@contextlib.contextmanager
def held():
    """Idle CPUs poll while the block runs (in this process: bench.py's chain probe)."""
    fd = _hold()
    try:
        yield
    finally:
        os.close(fd)


def unavailable() -> str:
    """Why the bound cannot be held here ("" if it can): tried once, released at once."""
    try:
        with held():
            return ""
    except Unavailable as exc:
        return str(exc)


def main() -> int:
    stop = {signal.SIGINT, signal.SIGTERM}
    signal.pthread_sigmask(signal.SIG_BLOCK, stop)     # taken by sigwait, not lost before it
    exit_with_parent()          # a SIGTERM when run_scenario.sh dies, however: never left holding
    try:
        with held():
            print(f"holding {device()} 0 us", flush=True)
            signal.sigwait(stop)
    except Unavailable as exc:
        print(f"error: --low-latency: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
