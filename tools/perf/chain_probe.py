"""The lock-step graph's messages with no work in them: how fast can rclpy go here?

    python -m tools.perf.chain_probe [--followers N] [--steps K] [--executor events|single] [--typed]
                                        [--rt-priority N]

starts N + 2 processes (a simulator, a leader, N followers), as run_scenario.sh
does for a paper case with N = 2, and steps them lock-step through the same topics,
message types and QoS, with the same number of messages per step:

    simulator -> /<v>/odom (Odometry) for every vessel
    leader    -> /leader/formation_state (MultiDOFJointTrajectory), leader_pose,
                 cmd_wrench (WrenchStamped) and desired_pose (PoseStamped)
    follower  -> cmd_wrench and desired_pose, once it holds both its odometry and the
                 leader's state of the step
    simulator -> the next step, once every command and desired point has come.

The callbacks only stamp and publish prebuilt messages: no controller, no plant, no
recorder.  As the nodes do, it publishes serialized messages and subscribes raw
(usv_transport.cdr); `--typed` publishes and takes message objects instead, as
rclpy does by default, to measure what that conversion costs.  The real-time factor at
100 Hz (steps x 0.01 s / wall time) is the most any lock-step ROS run of that graph can
reach on this machine with this middleware: the ceiling for bench.py's
`lockstep_multiprocess_rtf`.  Prints one JSON line.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import struct
import subprocess
import sys
import time

PERIOD_S = 0.01


def _node(role: str, name: str, names: list[str], steps: int, executor: str, typed: bool) -> int:
    import rclpy
    import rclpy.executors
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rclpy.task import Future
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    from usv_transport.node import make_executor
    from usv_transport.qos import PUBLISH_QOS, STEP_QOS

    rclpy.init()
    node = Node(f"probe_{name}")
    done = Future()

    def blank(cls):
        m = cls()
        if cls is MultiDOFJointTrajectory:
            m.joint_names = [name]
            m.points = [MultiDOFJointTrajectoryPoint()]
        return m
    prebuilt: dict = {}

    def stamped(cls, ns: int):
        """A prebuilt message of the type, stamped ns: an object (--typed) or its bytes."""
        sec, nsec = divmod(ns, 1_000_000_000)
        if cls not in prebuilt:
            prebuilt[cls] = blank(cls) if typed else bytearray(serialize_message(blank(cls)))
        if typed:
            m = prebuilt[cls]
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            return m
        data = prebuilt[cls]
        struct.pack_into("<iI", data, 4, sec, nsec)        # the header's stamp, after the CDR header
        return bytes(data)

    def stamp_ns(m) -> int:
        sec, nsec = (m.header.stamp.sec, m.header.stamp.nanosec) if typed else struct.unpack_from("<iI", m, 4)
        return sec * 1_000_000_000 + nsec

    def subscribe(cls, topic, callback):
        return node.create_subscription(cls, topic, callback, STEP_QOS, raw=not typed)

    def answer_pubs(vessel):
        return (node.create_publisher(WrenchStamped, f"/{vessel}/cmd_wrench", PUBLISH_QOS),
                node.create_publisher(PoseStamped, f"/{vessel}/desired_pose", PUBLISH_QOS))

    def answer(pubs, ns):
        for pub, cls in zip(pubs, (WrenchStamped, PoseStamped)):
            pub.publish(stamped(cls, ns))

    if role == "simulator":
        odom = [node.create_publisher(Odometry, f"/{v}/odom", PUBLISH_QOS) for v in names]
        got: set = set()
        k = [0]
        t0 = [0.0]

        def publish_step():
            for pub in odom:
                pub.publish(stamped(Odometry, k[0] * 10_000_000))

        def on_answer(key, m):
            if stamp_ns(m) != k[0] * 10_000_000:
                return
            got.add(key)
            if len(got) == 2 * len(names):
                got.clear()
                k[0] += 1
                if k[0] == steps:
                    done.set_result(time.perf_counter() - t0[0])
                else:
                    publish_step()

        subs = []
        for v in names:
            subs.append(subscribe(WrenchStamped, f"/{v}/cmd_wrench", lambda m, v=v: on_answer((v, 0), m)))
            subs.append(subscribe(PoseStamped, f"/{v}/desired_pose", lambda m, v=v: on_answer((v, 1), m)))
        matched_since = [None]
        seen = [-1]

        def retry():
            # as the real simulator does: a step nobody answered in 0.25 s is published
            # again (a message sent before its subscription matched is not delivered)
            if t0[0] and not done.done():
                if seen[0] == k[0]:
                    publish_step()
                seen[0] = k[0]
        node.create_timer(0.25, retry)

        def start_when_matched():
            ok = all(p.get_subscription_count() >= 1 for p in odom) and all(s.get_publisher_count() >= 1 for s in subs)
            now = time.perf_counter()
            if not ok:
                matched_since[0] = None
            elif matched_since[0] is None:
                matched_since[0] = now
            elif now - matched_since[0] >= 1.0 and t0[0] == 0.0:
                t0[0] = now
                timer.cancel()
                publish_step()
        timer = node.create_timer(0.05, start_when_matched)
    elif role == "leader":
        state_pub = node.create_publisher(MultiDOFJointTrajectory, f"/{name}/formation_state", PUBLISH_QOS)
        pose_pub = node.create_publisher(PoseStamped, f"/{name}/leader_pose", PUBLISH_QOS)
        pubs = answer_pubs(name)

        def on_odom(m):
            ns = stamp_ns(m)
            state_pub.publish(stamped(MultiDOFJointTrajectory, ns))
            answer(pubs, ns)
            pose_pub.publish(stamped(PoseStamped, ns))
        subscribe(Odometry, f"/{name}/odom", on_odom)
    else:
        pubs = answer_pubs(name)
        have = {}

        def on(kind, m):
            key = stamp_ns(m)
            have.setdefault(key, set()).add(kind)
            if len(have[key]) == 2:
                del have[key]
                answer(pubs, key)
        subscribe(Odometry, f"/{name}/odom", lambda m: on("odom", m))
        subscribe(MultiDOFJointTrajectory, f"/{names[0]}/formation_state", lambda m: on("leader", m))
    ex = make_executor(executor)
    ex.add_node(node)
    try:
        if role == "simulator":
            while not done.done():
                ex.spin_once(timeout_sec=0.1)
            wall = done.result()
            print(json.dumps({"steps": steps, "wall_s": wall, "ms_per_step": 1e3 * wall / steps,
                              "real_time_factor": steps * PERIOD_S / wall}), flush=True)
        else:
            while rclpy.ok():                       # (EventsExecutor.spin() did not deliver here)
                ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run(followers: int = 2, steps: int = 3000, executor: str = "events", typed: bool = False,
        timeout: float = 600.0, rt_priority: int = 0) -> dict:
    """Start the graph's processes, step it `steps` times, stop it; the simulator's timing.

    rt_priority > 0 starts them under SCHED_FIFO at that priority, as run_scenario.sh
    --rt-priority does (needs root or CAP_SYS_NICE)."""
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))      # so that `finally` stops the others
    names = ["leader"] + [f"follower_{i}" for i in range(1, followers + 1)]
    fifo = ["chrt", "-f", str(rt_priority)] if rt_priority else []
    base = fifo + [sys.executable, "-m", "tools.perf.chain_probe", "--steps", str(steps), "--executor", executor,
            "--names", ",".join(names)] + (["--typed"] if typed else [])
    others = [subprocess.Popen(base + ["--role", "leader" if i == 0 else "follower", "--name", nm],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
              for i, nm in enumerate(names)]
    try:
        sim = subprocess.run(base + ["--role", "simulator", "--name", "simulator"], capture_output=True,
                             text=True, timeout=timeout)
    finally:
        for p in others:
            p.terminate()
        for p in others:
            p.wait(timeout=10)
    if sim.returncode != 0 or not sim.stdout.strip():
        raise RuntimeError(f"chain probe failed ({sim.returncode}): {sim.stderr[-2000:]}")
    return json.loads(sim.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="chain_probe", description=__doc__.split("\n")[0])
    ap.add_argument("--followers", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--executor", choices=("events", "single"), default="events")
    ap.add_argument("--typed", action="store_true", help="message objects instead of serialized messages")
    ap.add_argument("--rt-priority", type=int, default=0, help="run the processes under SCHED_FIFO at this priority")
    ap.add_argument("--role", choices=("simulator", "leader", "follower"), help=argparse.SUPPRESS)
    ap.add_argument("--name", help=argparse.SUPPRESS)
    ap.add_argument("--names", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.followers < 1 or args.steps < 1:
        ap.error("--followers and --steps must be >= 1")
    if not 0 <= args.rt_priority <= 99:
        ap.error(f"--rt-priority must be in 0..99 (0: not SCHED_FIFO), got {args.rt_priority}")
    if args.role:
        return _node(args.role, args.name, args.names.split(","), args.steps, args.executor, args.typed)
    if "ROS_DOMAIN_ID" not in os.environ:
        print("note: ROS_DOMAIN_ID is not set; using the default domain 0", file=sys.stderr)
    print(json.dumps(run(args.followers, args.steps, args.executor, args.typed, rt_priority=args.rt_priority)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
