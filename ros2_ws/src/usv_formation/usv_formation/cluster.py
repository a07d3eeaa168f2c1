"""Where the batch runs go: this machine's cores, or a Dask cluster (`--cluster ADDRESS`).

`run_chunks(fn, jobs, workers, cluster)` calls `fn(job)` for every job and returns the
results in the jobs' order: in this process (one worker), in a process pool (several), or
on the workers of the Dask scheduler at `cluster` ("tcp://host:8786").  A batch run's
numbers do not depend on which runs share its batch (core/batch.py), so the results are
the same wherever the jobs ran.

Why Dask (distributed): it is pure Python, installs from PyPI with a few small
dependencies, and its LocalCluster starts real worker processes in a test on a 2-core
machine; its scheduler reruns the tasks of a worker that is lost (up to
ALLOWED_FAILURES times a task).  Ray does the same with a heavier runtime (its own object
store and raylet processes), more than Monte Carlo batches of numpy need.

Start a cluster with Dask's own commands, e.g. `dask scheduler` on one machine and
`dask worker tcp://SCHEDULER:8786 --nworkers 2 --nthreads 1` on each worker machine, each with
this project installed (scripts/setup.sh) and its overlay sourced (scripts/env.sh).
"""
from __future__ import annotations

import signal
from concurrent.futures import ProcessPoolExecutor


# a task whose worker died this many times is an error (Dask's distributed.scheduler.allowed-failures)
ALLOWED_FAILURES = 3
CONNECT_TIMEOUT_S = 10


class ClusterError(Exception):
    """The cluster cannot be reached or used: one line."""


def client_of(address: str):
    """A Dask client on the scheduler at `address`; ClusterError if it does not answer."""
    try:
        from distributed import Client
    except ImportError as exc:                   # (requirements.txt installs it)
        raise ClusterError(f"--cluster needs Dask's distributed package ({exc})") from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"--cluster {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S} s "
                           f"({type(exc).__name__})") from None


def run_chunks(fn, jobs: list, workers: int = 1, cluster: str | None = None) -> list:
    """[fn(job) for job in jobs], here or on the cluster."""
    if cluster:
        client = client_of(cluster)
        try:
            futures = client.map(fn, jobs, pure=False)        # a lost worker's tasks: rescheduled
            return client.gather(futures)
        finally:
            client.close()
    if workers <= 1 or len(jobs) <= 1:
        return [fn(j) for j in jobs]
    pool = ProcessPoolExecutor(min(workers, len(jobs)), initializer=_worker_signals)
    try:
        out = list(pool.map(fn, jobs))
    except BaseException:            # Ctrl-C, SIGTERM, a job's error: no worker outlives it
        procs = list(getattr(pool, "_processes", {}).values())    # (the executor keeps no public handle)
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        raise
    pool.shutdown()
    return out


def _worker_signals() -> None:
    """A worker leaves Ctrl-C (sent to the whole process group) to its parent, which stops
    the pool, and ends on SIGTERM: no worker prints a traceback of its own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def cluster_workers(address: str) -> int:
    """How many worker processes the scheduler at `address` has now."""
    client = client_of(address)
    try:
        return len(client.scheduler_info(n_workers=-1)["workers"])
    finally:
        client.close()
