"""Monte Carlo on a Dask cluster (cluster.py): the same numbers as on this machine, a lost
worker costs its runs a retry, a cluster that does not answer is one line."""
import json
import os
import signal
import threading
import time

import pytest

from usv_formation import montecarlo

pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """A local cluster of 2 worker processes (each under a nanny that restarts it if it dies)."""
    from distributed import LocalCluster
    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1")
    yield c
    c.close()


@pytest.fixture()
def short(tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 20.0\n")
    return p


def _summary(out):
    s = json.loads((out / "summary.json").read_text())
    return {k: v for k, v in s.items() if k not in ("wall_time_s", "workers", "cluster")}


def test_a_cluster_gives_the_numbers_of_one_process(cluster, short, tmp_path):
    assert montecarlo.main([str(short), "--runs", "30", "--workers", "1", "--out", str(tmp_path / "one")]) == 0
    assert montecarlo.main([str(short), "--runs", "30", "--cluster", cluster.scheduler_address,
                            "--out", str(tmp_path / "dask")]) == 0
    assert _summary(tmp_path / "dask") == _summary(tmp_path / "one")
    assert (tmp_path / "dask" / "runs.csv").read_text() == (tmp_path / "one" / "runs.csv").read_text()
    s = json.loads((tmp_path / "dask" / "summary.json").read_text())
    assert s["cluster"] == cluster.scheduler_address and s["workers"] == 2


def test_a_worker_lost_mid_run_costs_a_retry_not_the_sweep(cluster, short, tmp_path):
    from distributed import Client
    assert montecarlo.main([str(short), "--runs", "50", "--workers", "1", "--out", str(tmp_path / "one")]) == 0
    done = {}
    sweep = threading.Thread(target=lambda: done.update(rc=montecarlo.main(
        [str(short), "--runs", "50", "--cluster", cluster.scheduler_address, "--out", str(tmp_path / "dask")])))
    sweep.start()
    with Client(cluster.scheduler_address, set_as_default=False) as client:
        deadline = time.monotonic() + 120
        while not any(client.processing().values()):          # until a worker has a task
            assert time.monotonic() < deadline and sweep.is_alive()
            time.sleep(0.05)
        busy = next(a for a, tasks in client.processing().items() if tasks)
        pid = client.run(os.getpid, workers=[busy])[busy]
        os.kill(pid, signal.SIGKILL)
    sweep.join(timeout=300)
    assert done.get("rc") == 0
    assert _summary(tmp_path / "dask") == _summary(tmp_path / "one")


def test_a_cluster_that_does_not_answer_is_one_line(short, tmp_path, capsys):
    assert montecarlo.main([str(short), "--runs", "2", "--cluster", "tcp://127.0.0.1:9", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --cluster tcp://127.0.0.1:9: no Dask scheduler answered") and err.count("\n") == 1
    assert montecarlo.main([str(short), "--runs", "2", "--cluster", "tcp://127.0.0.1:9", "--workers", "2"]) == 2
    assert "--workers and --cluster: choose one" in capsys.readouterr().err


def test_the_tuner_on_a_cluster_finds_what_it_finds_here(cluster, short, tmp_path):
    from usv_formation import tune
    (tmp_path / "space.yaml").write_text("gains.k1: {low: 2.0, high: 6.0}\n")
    common = [str(short), "--trials", "2", "--runs", "4", "--final-runs", "4", "--space", str(tmp_path / "space.yaml")]
    assert tune.main(common + ["--out", str(tmp_path / "here")]) == 0
    assert tune.main(common + ["--out", str(tmp_path / "there"), "--cluster", cluster.scheduler_address]) == 0
    here, there = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("here", "there"))
    assert here == there
