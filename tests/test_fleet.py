"""The fleet interface: one node steers many followers, one message each way per step."""
import json

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray

from rosutil import private_domain
from test_ros_graph import assert_same_metrics
from usv_formation.core.runner import run_headless
from usv_formation.inprocess import run_graph
from usv_formation.nodes.fleet_node import FleetNode
from usv_formation.scenario import load_scenario
from usv_transport import messages as msg


def test_fleet_messages_round_trip():
    states = np.arange(18, dtype=float).reshape(3, 6) * 0.1
    k, back = msg.fleet_states_of(msg.fleet_states(7, states), 3)
    assert k == 7 and np.array_equal(back, states)
    tau, desired = np.array([[1.0, -2.0], [3.0, 4.0]]), np.array([[5.0, 6.0], [np.nan, np.nan]])
    k, idx, t, d = msg.fleet_commands_of(msg.fleet_commands(123456, [2, 1], tau, desired), 3)
    assert k == 123456 and idx.tolist() == [2, 1] and np.array_equal(t, tau)
    assert np.array_equal(d, desired, equal_nan=True)


def _bad(data, offset=1):
    """A Float64MultiArray as rclpy serializes it (as the nodes receive it)."""
    m = Float64MultiArray(data=[float(x) for x in data])
    m.layout.data_offset = offset
    return serialize_message(m)


@pytest.mark.parametrize("m, n, expect", [
    (_bad([0.0] + [0.0] * 12), 3, "2 vessels, the scenario has 3"),
    (_bad([0.0] + [0.0] * 13), 3, "got 14 values"),
    (_bad([0.0] * 19, offset=0), 3, "data_offset 0"),
    (_bad([1.5] + [0.0] * 18), 3, "step 1.5 is not a whole number"),
    (_bad([]), 3, "got 0 values"),
])
def test_malformed_fleet_states_are_named(m, n, expect):
    with pytest.raises(ValueError, match="/fleet/odom") as e:
        msg.fleet_states_of(m, n)
    assert expect in str(e.value)


@pytest.mark.parametrize("index", [3.0, -1.0, 0.5, float("nan")])
def test_fleet_command_for_a_vessel_that_does_not_exist(index):
    with pytest.raises(ValueError, match="/fleet/cmd: vessel indices"):
        msg.fleet_commands_of(_bad([4.0, index, 0.0, 0.0, 0.0, 0.0]), 3)


def _run(scen, tmp_path, **kw):
    with private_domain() as domain:
        code = run_graph(scen, domain, tmp_path / "metrics.json", **kw)
    assert code == 0
    return json.loads((tmp_path / "metrics.json").read_text())


def test_fleet_run_equals_headless(tmp_path, line_path):
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 8.0\n")
    ros = _run(p, tmp_path, fleet=True)
    assert ros["missed_steps"] == {"leader": 0, "follower_1": 0, "follower_2": 0}
    assert_same_metrics(ros, run_headless(load_scenario(p)).metrics, tol=0.0)


@pytest.mark.parametrize("lvtd, noise", [(None, ""), (False, "noise: {position: 0.01, heading: 0.002, sway: 0.005}")])
def test_fleet_with_the_leader_equals_headless(tmp_path, circle_path, lvtd, noise):
    """The leader steered inside the fleet node too: no leader node, the same numbers."""
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {circle_path}\nduration: 4.0\n{noise}\n")
    ros = _run(p, tmp_path, fleet=True, fleet_leader=True, lvtd=lvtd)
    assert ros["missed_steps"] == {"leader": 0, "follower_1": 0, "follower_2": 0}
    assert_same_metrics(ros, run_headless(load_scenario(p), lvtd=lvtd).metrics, tol=0.0)


def test_fleet_with_the_leader_publishes_the_leader_state_for_tools(line_path):
    """A repeated step is answered from the cache; formation_state and leader_pose go to subscribers."""
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            node = FleetNode(None, with_leader=True, context=ctx,
                             parameter_overrides=[Parameter("scenario", value=str(line_path))])
            sent, states, poses = [], [], []
            node.cmd_pub.publish = sent.append
            node.state_pub.publish, node.state_pub.get_subscription_count = states.append, lambda: 1
            node.pose_pub.publish, node.pose_pub.get_subscription_count = poses.append, lambda: 1
            rows = np.zeros((3, 6))
            rows[:, 3] = 0.5
            node._on_states(msg.fleet_states(0, rows))
            node._on_states(msg.fleet_states(0, rows))        # the simulator's retry
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
    assert len(sent) == 2 and sent[0] == sent[1]
    k, idx, tau, desired = msg.fleet_commands_of(sent[0], 3)
    assert k == 0 and idx.tolist() == [0, 1, 2] and np.isfinite(tau).all() and np.isfinite(desired).all()
    assert len(states) == 1 and msg.formation_state_of(states[0])[0] == 0
    assert len(poses) == 1 and msg.point_of(poses[0]) == (0, 0.0, 0.0)


def test_fleet_parity_with_noise_without_lvtd(tmp_path, circle_path):
    p = tmp_path / "noisy.yaml"
    p.write_text(f"base: {circle_path}\nduration: 3.0\nnoise: {{position: 0.01, heading: 0.002, sway: 0.005}}\n")
    ros = _run(p, tmp_path, fleet=True, lvtd=False, executor="single")
    assert_same_metrics(ros, run_headless(load_scenario(p), lvtd=False).metrics, tol=0.0)


def test_fleet_node_and_a_follower_node_share_a_run(tmp_path, line_path):
    """follower_1 through the fleet interface, follower_2 through its own topics."""
    p = tmp_path / "mixed.yaml"
    p.write_text(f"base: {line_path}\nduration: 3.0\n")

    def fleet(ctx):
        return [FleetNode(["follower_1"], context=ctx, parameter_overrides=[Parameter("scenario", value=str(p))])]
    ros = _run(p, tmp_path, followers=["follower_2"], extra_nodes=fleet)
    assert ros["missed_steps"] == {"leader": 0, "follower_1": 0, "follower_2": 0}
    assert_same_metrics(ros, run_headless(load_scenario(p)).metrics, tol=0.0)


def test_real_time_fleet_follows_and_holds_zero_thrust_without_a_leader(tmp_path, line_path):
    p = tmp_path / "rt.yaml"
    p.write_text(f"base: {line_path}\nduration: 2.0\n")
    ros = _run(p, tmp_path, fleet=True, sim_params={"realtime": True, "rate": 2.0})
    for name in ("follower_1", "follower_2"):
        assert ros["vessels"][name]["max_abs_tau_u"] > 0.0
    # no leader state at all: zero thrust and no desired point, the controllers re-initialised
    with private_domain() as domain:
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain)
        try:
            node = FleetNode(None, context=ctx, parameter_overrides=[Parameter("scenario", value=str(p)),
                                                                      Parameter("lockstep", value=False)])
            sent = []
            node.cmd_pub.publish = sent.append
            node.formation.followers[0].controller._started = True
            node._on_states(msg.fleet_states(5, np.zeros((3, 6))))
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
    k, idx, tau, desired = msg.fleet_commands_of(sent[0], 3)
    assert k == 5 and idx.tolist() == [1, 2]
    assert not tau.any() and np.isnan(desired).all()
    assert not node.formation.followers[0].controller._started


def test_a_second_fleet_node_claiming_a_vessel_is_reported(tmp_path, line_path):
    """Two fleet nodes steering follower_1: the simulator says so in its log and marks the
    run in metrics.json (fleet_conflicts), as it does a second cmd_wrench publisher."""
    p = tmp_path / "two.yaml"
    p.write_text(f"base: {line_path}\nduration: 1.0\n")

    def fleets(ctx):
        return [FleetNode(["follower_1"], context=ctx, parameter_overrides=[Parameter("scenario", value=str(p))])
                for _ in range(2)]
    ros = _run(p, tmp_path, followers=["follower_2"], extra_nodes=fleets)
    claims = ros["fleet_conflicts"]["follower_1"]
    assert list(ros["fleet_conflicts"]) == ["follower_1"] and len(claims) == 2
    assert all(c.startswith("/fleet ") for c in claims) and claims[0] != claims[1]


def test_the_fleet_interface_refuses_sensors(tmp_path, line_path, repo):
    """The fleet messages carry exact states: with sensors the fleet node and the launcher's
    --fleet say so in one line (exit 2) instead of steering on the wrong input."""
    import subprocess
    from usv_transport.node import NodeSetupError
    p = tmp_path / "sensed.yaml"
    p.write_text(f"base: {line_path}\nsensors: rtk\n")
    ctx = Context()
    with private_domain() as domain:
        rclpy.init(context=ctx, domain_id=domain)
        try:
            with pytest.raises(NodeSetupError, match="sensors: rtk; the fleet interface carries exact states"):
                FleetNode(context=ctx, parameter_overrides=[Parameter("scenario", value=str(p))])
        finally:
            rclpy.shutdown(context=ctx)
    r = subprocess.run([str(repo / "scripts" / "run_scenario.sh"), str(p), "--fleet", "--no-record", "--out",
                        str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--fleet: " in r.stderr and "run without --fleet" in r.stderr, r.stderr


@pytest.mark.parametrize("fleet_leader", [False, True])
def test_a_fleet_run_is_recorded_and_its_bag_gives_the_headless_numbers(tmp_path, line_path, fleet_leader):
    """The recorder takes the fleet's topics (/fleet/odom, /fleet/cmd and, while it listens,
    /fleet/terms) instead of per-vessel ones; analyze reads them: the bag's metrics are the
    live run's and the headless run's, and the observer's estimate is in it."""
    from usv_formation.analyze import load_run, metrics_of
    from usv_formation.nodes.recorder_node import RecorderNode
    p = tmp_path / "short.yaml"
    p.write_text(f"base: {line_path}\nduration: 3.0\n")
    bag = tmp_path / "fleet.mcap"

    def recorder(ctx):
        return [RecorderNode(context=ctx, parameter_overrides=[
            Parameter("scenario", value=str(p)), Parameter("path", value=str(bag)),
            Parameter("fleet", value="all" if fleet_leader else "followers")])]
    live = _run(p, tmp_path, fleet=True, fleet_leader=fleet_leader, sim_params={"wait_for_recorder": True},
                extra_nodes=recorder)
    headless = run_headless(load_scenario(p)).metrics
    assert_same_metrics(live, headless, tol=0.0)
    run = load_run(bag)
    assert_same_metrics(metrics_of(run), live, tol=0.0)
    assert np.isfinite(run.d_hat[:, 1:]).all() and np.isfinite(run.virtual[:, 1:]).all()
    assert "/follower_1/cmd_wrench" not in run.bag.topics and "/fleet/cmd" in run.bag.topics
