"""Processes that end with the script that started them, however it ends.

run_scenario.sh starts every node as its own child and exports USV_PARENT_PID (its own
PID).  A Ctrl-C or SIGTERM to the script stops them through its trap, but a SIGKILL
(a test's or the bench's timeout, an out-of-memory kill) ends the script with no chance
to: its nodes would run on, orphaned, stepping or holding /dev/cpu_dma_latency.  So each
asks Linux to send it SIGTERM when its parent dies (prctl PR_SET_PDEATHSIG) and then
stops as it does on Ctrl-C: the recorder finalizes its bag, the others shut down.
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys

PARENT_ENV = "USV_PARENT_PID"
_PR_SET_PDEATHSIG = 1          # <linux/prctl.h>


def exit_with_parent() -> bool:
    """Under run_scenario.sh (USV_PARENT_PID set): SIGTERM this process when its parent
    dies.  Returns True if asked; False where there is nothing to ask (the variable
    unset, not Linux).  Says why on stderr and exits (SystemExit) if the process the
    variable names is gone already (1) or the variable is not a PID (2)."""
    want = os.environ.get(PARENT_ENV, "")
    if not want or not sys.platform.startswith("linux"):
        return False
    if not want.isdigit():
        print(f"error: {PARENT_ENV}={want!r}: expected the PID of the process that started this one",
              file=sys.stderr)
        raise SystemExit(2)
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
        err = ctypes.get_errno()
        print(f"warning: prctl(PR_SET_PDEATHSIG) failed ({os.strerror(err)}): this process may outlive "
              "its parent", file=sys.stderr)
        return False
    # the script may have died before the request, and then no signal will come.  (The
    # parent itself need not be the script: a wrapper that forks, such as a test's fake
    # `nice`, sits between them.)
    if not _alive(int(want)):
        print(f"error: the process that started this one ({PARENT_ENV}={want}) is gone: not starting",
              file=sys.stderr)
        raise SystemExit(1)
    return True


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:       # another user's process: alive
        pass
    return True
