"""The whole ROS 2 graph in one process: simulator, leader and followers on one executor.

`python -m usv_formation.inprocess SCENARIO.yaml [--no-lvtd] [--out DIR] [--executor events|single] [--fleet [--fleet-leader]]`
is what `scripts/run_scenario.sh --in-process` runs.  The nodes are the same classes
the multi-process run starts, with their own rclpy Context, so tests and benchmarks
can run several graphs side by side (each on its own ROS_DOMAIN_ID).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from usv_sim.core.metrics import summary_table
from usv_formation.scenario import ScenarioError, load_scenario
from usv_transport.node import NodeSetupError, make_executor, spin_until_done
from usv_sim.nodes.simulator_node import SimulatorNode

from .cli import out_folder
from .nodes.fleet_node import FleetNode
from .nodes.follower_node import FollowerGroup
from .nodes.leader_node import LeaderNode


def _params(d: dict) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in d.items()]


def run_graph(scenario_path, domain_id: int, metrics_path=None, lvtd: bool | None = None,
              executor: str = "events", followers: list[str] | None = None,
              sim_params: dict | None = None, extra_nodes=None, fleet: bool = False,
              fleet_leader: bool = False, controller_params: dict | None = None) -> int:
    """Run the graph to the end; returns the simulator's exit code.

    `followers` limits which followers run (default: all), `fleet` steers them with
    one fleet node instead of one follower node each (`fleet_leader`: the leader too,
    and no leader node), `sim_params` adds simulator
    parameters and `controller_params` the controllers' (`lockstep: False` with a real-time
    simulator), `extra_nodes(context)` may return more nodes (a recorder).
    """
    scenario = load_scenario(scenario_path)
    names = [v.name for v in scenario.followers] if followers is None else followers
    ctl = {"scenario": str(scenario_path)}
    if lvtd is not None:
        ctl["lvtd"] = lvtd
    sim = {**ctl, "progress_period_s": 0.0, **(sim_params or {})}
    ctl.update(controller_params or {})
    if metrics_path:
        sim["metrics_path"] = str(metrics_path)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    nodes, ex = [], None
    try:
        ex = make_executor(executor, ctx)
        nodes.append(SimulatorNode(context=ctx, parameter_overrides=_params(sim)))
        if fleet_leader:   # the leader and the followers in one fleet node
            nodes.append(FleetNode(names, with_leader=True, context=ctx, parameter_overrides=_params(ctl)))
        else:
            nodes.append(LeaderNode(context=ctx, namespace=f"/{scenario.leader.name}", parameter_overrides=_params(ctl)))
            if names and fleet:
                nodes.append(FleetNode(names, context=ctx, parameter_overrides=_params(ctl)))
            elif names:   # one leader-state subscription for all of them
                nodes += FollowerGroup(names, context=ctx, parameter_overrides=_params(ctl)).nodes
        graph = len(nodes)
        if extra_nodes is not None:
            nodes += list(extra_nodes(ctx))
        for n in nodes:
            ex.add_node(n)
        spin_until_done(ex, nodes[0].done_future, context=ctx)
        # extra nodes that finish by themselves (a recorder draining its queue) get 10 s more
        deadline = time.monotonic() + 10.0
        for n in nodes[graph:]:
            fut = getattr(n, "done_future", None)
            while fut is not None and not fut.done() and ctx.ok() and time.monotonic() < deadline:
                ex.spin_until_future_complete(fut, timeout_sec=0.25)
        return nodes[0].exit_code if nodes[0].done_future.done() else 130
    finally:
        if ex is not None:
            ex.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="inprocess", description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--no-lvtd", dest="lvtd", action="store_false", default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--executor", default="events", choices=("events", "single"))
    ap.add_argument("--fleet", action="store_true", help="one fleet node steers every follower")
    ap.add_argument("--fleet-leader", action="store_true", help="with --fleet: the fleet node steers the leader too")
    args = ap.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    lvtd = scenario.lvtd if args.lvtd is None else args.lvtd
    out = out_folder(args.out or f"runs/{scenario.name}{'' if lvtd else '_nolvtd'}_inprocess")
    if out is None:
        return 2
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    try:
        code = run_graph(args.scenario, domain, out / "metrics.json", args.lvtd, args.executor, fleet=args.fleet,
                         fleet_leader=args.fleet_leader)
    except (NodeSetupError, ScenarioError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    if code == 0:
        print(summary_table(json.loads((out / "metrics.json").read_text())))
    return code


if __name__ == "__main__":
    sys.exit(main())
