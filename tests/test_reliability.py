"""Failing safely: non-finite commands, divergence, parameter refusal, intruding publishers."""
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from rosutil import private_domain
from usv_formation.nodes.follower_node import FollowerNode
from usv_transport.node import NodeSetupError
from usv_sim.core.actuator import ActuatorLimits
from usv_sim.core.disturbance import DisturbanceSpec, FleetDisturbance
from usv_sim.core.model import VesselParams
from usv_sim.core.plant import DivergenceError, FleetPlant


def _plant(x0, dt=0.01):
    n = len(x0)
    return FleetPlant([f"v{i}" for i in range(n)], x0, [VesselParams()] * n,
                      [ActuatorLimits(30, 20, 150, 100)] * n, FleetDisturbance([DisturbanceSpec()] * n), dt)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_command_gives_zero_thrust_and_finite_state(bad):
    p = _plant([[0, 0, 0, 1, 0, 0], [0, 5, 0, 1, 0, 0]])
    p.tau[:] = [[10.0, 5.0], [10.0, 5.0]]     # previous command: the rate limit must not hold it either
    applied = p.step(np.array([[bad, 1.0], [1.0, bad]]))
    assert applied[0, 0] == 0.0 and applied[1, 1] == 0.0
    # the finite axes are still rate-limited from the previous command: 5 - 1 N m, 10 - 1.5 N
    assert applied[0, 1] == 4.0 and applied[1, 0] == 8.5
    for _ in range(100):
        p.step(np.array([[bad, bad], [bad, bad]]))
    assert np.all(np.isfinite(p.x))


def test_divergence_names_vessel_quantity_and_step():
    p = _plant([[0, 0, 0, 1, 0, 0], [0, 5, 0, 49.99, 0, 0]])
    p.params = type(p.params)(**{**p.params.__dict__, "m11": np.array([25.8, 1e-6])})   # a broken hull
    with pytest.raises(DivergenceError) as err:
        for _ in range(10):
            p.step(np.array([[0.0, 0.0], [30.0, 0.0]]))
    e = err.value
    assert e.vessel == "v1" and e.quantity == "u" and e.step >= 1
    assert "vessel 'v1' diverged at step" in str(e) and "|u| <= 50" in str(e)


def test_headless_divergence_exits_3_with_names(repo, tmp_path, line_path):
    p = tmp_path / "div.yaml"
    p.write_text(f"base: {line_path}\nmodel: {{m11: 0.0001, d11: 0.0, d11_abs: 0.0}}\nduration: 5.0\n")
    r = subprocess.run([str(repo / "scripts" / "simulate.sh"), str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    assert "diverged at step" in r.stderr and "vessel '" in r.stderr and "Traceback" not in r.stderr


def test_running_node_refuses_out_of_range_gains(circle_path):
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            node = FollowerNode(context=ctx, namespace="/follower_1",
                                parameter_overrides=[Parameter("scenario", value=str(circle_path))])
            try:
                k1 = node.get_parameter("k1").value
                for name, value in (("k1", -1.0), ("T1", 0.0), ("eta2", 2e6)):
                    result = node.set_parameters([Parameter(name, value=value)])[0]
                    assert not result.successful, name
                assert node.get_parameter("k1").value == k1 == node.controller.g.k1
                ok = node.set_parameters([Parameter("k1", value=5.0)])[0]
                assert ok.successful and node.controller.g.k1 == 5.0
                assert not node.set_parameters([Parameter("lockstep", value=False)])[0].successful  # read-only
                ok = node.set_parameters([Parameter("k2", value=3)])[0]         # an integer for a float gain
                assert ok.successful and node.controller.g.k2 == 3.0
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)


def test_an_integer_is_taken_for_a_float_parameter_at_start(circle_path):
    """`-p k1:=3`: rclpy types the override as an integer; the node takes it as 3.0."""
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            node = FollowerNode(context=ctx, namespace="/follower_1",
                                parameter_overrides=[Parameter("scenario", value=str(circle_path)),
                                                     Parameter("k1", value=3), Parameter("leader_timeout_s", value=2)])
            try:
                assert node.get_parameter("k1").value == 3.0 and node.controller.g.k1 == 3.0
                assert node.leader_timeout == 2.0
            finally:
                node.destroy_node()
            with pytest.raises(NodeSetupError, match="parameter 'T1': T1 must be > 0, got 0"):
                FollowerNode(context=ctx, namespace="/follower_1",
                             parameter_overrides=[Parameter("scenario", value=str(circle_path)), Parameter("T1", value=0)])
        finally:
            rclpy.try_shutdown(context=ctx)


def test_unknown_parameter_is_an_error(circle_path):
    from usv_transport.node import NodeSetupError
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            with pytest.raises(NodeSetupError, match="unknown parameter.*gain_k9"):
                FollowerNode(context=ctx, namespace="/follower_1",
                             parameter_overrides=[Parameter("scenario", value=str(circle_path)),
                                                  Parameter("gain_k9", value=1.0)])
            with pytest.raises(NodeSetupError, match="namespace '/follower_2' must be the vessel's name"):
                FollowerNode(context=ctx, namespace="/follower_2",
                             parameter_overrides=[Parameter("scenario", value=str(circle_path)),
                                                  Parameter("vessel", value="follower_1")])
            for rate, says in ((30.0, "'filtered_rate' = 30 Hz: must be the control rate 100 Hz divided by a "
                                      "whole number"), (200.0, "parameter 'filtered_rate'")):
                with pytest.raises(NodeSetupError, match=says):
                    FollowerNode(context=ctx, namespace="/follower_1",
                                 parameter_overrides=[Parameter("scenario", value=str(circle_path)),
                                                      Parameter("filtered_rate", value=rate)])
        finally:
            rclpy.try_shutdown(context=ctx)


STUCK_NODE = """
import sys, time
from rclpy.node import Node
from rclpy.task import Future
import usv_transport.node as common
common.SHUTDOWN_TIMEOUT_S = 1.0

class DoneAtOnce(Node):
    def __init__(self):
        super().__init__("done_at_once")
        self.done_future, self.exit_code = Future(), 0
        self.done_future.set_result(True)

class HangsInDestroy(DoneAtOnce):
    def destroy_node(self):
        time.sleep(600)                       # as Fast DDS's shutdown once did

sys.exit(common.run_node(HangsInDestroy if sys.argv[1] == "hang" else DoneAtOnce, ["node"]))
"""


@pytest.mark.parametrize("kind, code", [("hang", 1), ("clean", 0)])
def test_a_node_hung_in_shutdown_exits_with_its_traceback(kind, code):
    """A node whose shutdown hangs exits 1 after SHUTDOWN_TIMEOUT_S, with the traceback of
    where it hung on stderr, instead of hanging its run; a clean one exits 0 as before."""
    with private_domain() as domain:
        r = subprocess.run([sys.executable, "-c", STUCK_NODE, kind], capture_output=True, text=True, timeout=60,
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"))
    assert r.returncode == code, r.stderr[-2000:]
    assert ("Timeout" in r.stderr and "in destroy_node" in r.stderr) == (kind == "hang"), r.stderr[-2000:]


@pytest.mark.parametrize("parent, code, says", [("ours", 0, ""), ("gone", 1, "is gone: not starting"),
                                                 ("abc", 2, "expected the PID")])
def test_a_node_started_for_a_parent_that_is_gone_does_not_start(parent, code, says):
    """run_scenario.sh exports USV_PARENT_PID (its PID): a node started while that process
    runs, runs; one started after it died (before the node could ask to end with it,
    usv_transport.parent) exits 1 at once; a value that is no PID is refused (2)."""
    if parent == "gone":
        ended = subprocess.Popen(["true"])
        ended.wait()
        parent = str(ended.pid)
    with private_domain() as domain:
        r = subprocess.run([sys.executable, "-c", STUCK_NODE, "clean"], capture_output=True, text=True, timeout=60,
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                                    USV_PARENT_PID=str(os.getpid()) if parent == "ours" else parent))
    assert r.returncode == code, r.stderr[-2000:]
    assert says in r.stderr


def test_second_publisher_on_cmd_wrench_is_reported(tmp_path, line_path):
    from geometry_msgs.msg import WrenchStamped
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 2.5\n")

    def intruder(ctx):
        n = rclpy.create_node("intruder", context=ctx)
        n.create_publisher(WrenchStamped, "/follower_1/cmd_wrench", 10)
        return [n]

    from usv_formation.inprocess import run_graph
    import json
    with private_domain() as domain:
        assert run_graph(p, domain, tmp_path / "m.json", extra_nodes=intruder) == 0
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["extra_publishers"] == {"follower_1": 2}


def test_soak_script_checks_the_bag_and_reports_memory(repo, tmp_path):
    r = subprocess.run([str(repo / "tools" / "perf" / "soak.sh"), "--sim-seconds", "40", "--split-bag", "15",
                        "--out", str(tmp_path / "soak")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    report = json.loads((tmp_path / "soak" / "soak.json").read_text())
    assert report["steps"] == 4000 and report["per_step_topics_complete"] and report["log_time_went_backwards"] == 0
    assert {"simulator", "leader", "follower_1", "follower_2", "recorder"} <= set(report["rss_kb"])
    assert report["bag_files"] == 3 and not report["bag_files_unfinished"]      # [0, 15), [15, 30), [30, 40)
    assert report["bag_chunks"] >= 3 and 0 < report["chunk_index_mb_largest_file"] < report["chunk_index_mb_all_files"]
    assert "growth after warm-up" in r.stdout


def test_fast_dds_loads_our_profile_without_errors(repo):
    """scripts/fastdds_profiles.xml (0.1 s heartbeats) is what every node loads; a broken
    file would only print an error and fall back to 3 s repairs, so check that it parses."""
    import os
    import sys
    profile = os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE", "")
    assert profile == str(repo / "scripts" / "fastdds_profiles.xml")
    code = "import rclpy; rclpy.init(); rclpy.create_node('profile_check'); print('ok')"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]
    assert "XMLPARSER" not in r.stderr and "Error" not in r.stderr, r.stderr[-2000:]


def test_run_node_prints_an_unexpected_error_before_shutting_down():
    """A node that fails to come up for a reason of its own (not bad input) prints its traceback
    and exits 1; it is printed before rclpy's shutdown, which has been seen to hang after it."""
    import os
    import sys
    code = ("import sys\nfrom usv_transport.node import run_node\n"
            "def boom():\n    raise RuntimeError('boom in make_node')\n"
            "sys.exit(run_node(boom, ['prog']))\n")
    with private_domain() as domain:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                           env=dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"))
    assert r.returncode == 1, r.stderr[-2000:]
    assert "Traceback" in r.stderr and "RuntimeError: boom in make_node" in r.stderr
