"""Helpers every node of the system shares: declared parameters with ranges, executors, main()."""
from __future__ import annotations

import contextlib
import faulthandler
import os
import signal
import sys
import time
import traceback

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from .parent import exit_with_parent


def sched_policy() -> str:
    """This process's scheduling policy, e.g. "SCHED_OTHER" or "SCHED_FIFO 10" (the launcher's
    USV_RT_PRIORITY=10)."""
    policy = os.sched_getscheduler(0)
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR",
             os.SCHED_BATCH: "SCHED_BATCH", os.SCHED_IDLE: "SCHED_IDLE"}
    name = names.get(policy, f"policy {policy}")
    return f"{name} {os.sched_getparam(0).sched_priority}" if policy in (os.SCHED_FIFO, os.SCHED_RR) else name


class NodeSetupError(RuntimeError):
    """A node cannot start: bad parameter or scenario.  main() prints it and exits 2."""


class DeclaredParameters:
    """Declares a node's parameters with descriptors and ranges, and refuses the rest.

    After all `declare` calls, `check_overrides()` raises NodeSetupError for any
    `-p name:=value` that names no declared parameter.  Parameters declared with
    `dynamic=True` may be set on the running node; an out-of-range value is refused
    (rclpy checks the range) and the old value kept.
    """

    def __init__(self, node: Node):
        self.node = node
        self.names: set[str] = {"use_sim_time"}
        self.floats: set[str] = set()
        node.add_pre_set_parameters_callback(self._integers_as_floats)

    def _integers_as_floats(self, params: list[Parameter]) -> list[Parameter]:
        """`k1:=3` for a float parameter means 3.0 (rclpy would refuse the integer)."""
        return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
                if p.name in self.floats and p.type_ == Parameter.Type.INTEGER else p for p in params]

    def declare(self, name: str, default, description: str, lo=None, hi=None, dynamic=False,
                read_only=None):
        desc = ParameterDescriptor(description=description,
                                   read_only=(not dynamic) if read_only is None else read_only)
        if lo is not None or hi is not None:
            if isinstance(default, bool):
                raise TypeError("no range on a bool parameter")
            if isinstance(default, int):
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            else:
                desc.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
        self.names.add(name)
        overrides = self.node._parameter_overrides                   # noqa: SLF001 (no public API)
        if isinstance(default, float):
            self.floats.add(name)
            if name in overrides and overrides[name].type_ == Parameter.Type.INTEGER:
                overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(overrides[name].value))
        try:
            return self.node.declare_parameter(name, default, desc).value
        except Exception as exc:  # rclpy raises several types for a bad override
            raise NodeSetupError(f"node '{self.node.get_name()}': parameter '{name}': {exc}") from None

    def check_overrides(self) -> None:
        unknown = sorted(set(self.node._parameter_overrides) - self.names)  # noqa: SLF001 (no public API)
        if unknown:
            raise NodeSetupError(f"node '{self.node.get_name()}': unknown parameter(s) {', '.join(unknown)}; "
                                 f"declared: {', '.join(sorted(self.names))}")


def subscribe_decoded(node: Node, msg_type, topic: str, decode, callback, qos):
    """Subscribe to `topic`'s serialized messages (raw: no rclpy conversion, see cdr.py) and
    call `callback(decode(data))`; a message `decode` refuses (ValueError) is logged, at
    most once a second, and dropped."""
    def on_data(data: bytes) -> None:
        try:
            fields = decode(data)
        except ValueError as exc:
            node.get_logger().error(f"{topic}: ignoring a malformed message: {exc}", throttle_duration_sec=1.0)
            return
        callback(fields)
    return node.create_subscription(msg_type, topic, on_data, qos, raw=True)


def new_extra_publishers(node: Node, topics: dict[str, str], seen: dict[str, int]) -> list:
    """[(key, publishers, their node names)] for each topic of `topics` (key -> topic) that
    has more than one publisher, and more than `seen` holds for it (then updated)."""
    out = []
    for key, topic in topics.items():
        count = node.count_publishers(topic)
        if count > 1 and count > seen.get(key, 1):
            seen[key] = count
            out.append((key, count, [f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                     for i in node.get_publishers_info_by_topic(topic)]))
    return out


def wait_for_acks(publishers, seconds: float) -> bool:
    """Wait up to `seconds` in all until every subscriber of every publisher (reliable)
    acknowledged what it was sent; False if time ran out first."""
    deadline = time.monotonic() + seconds
    for pub in publishers:
        left = deadline - time.monotonic()
        if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            return False
    return True


def make_executor(kind: str, context=None):
    """'single' (SingleThreadedExecutor) or 'events' (rclpy.experimental.EventsExecutor)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    raise NodeSetupError(f"--executor must be 'single' or 'events', got '{kind}'")


def spin_until_done(executor, done: Future, context=None, stop=lambda: False) -> None:
    """Spin until `done` completes, `stop()` is true or the context shuts down.

    Always with a timeout, in a loop: rclpy 7.1.6's EventsExecutor never returns
    from spin() or from spin_until_future_complete() without a timeout (its timers
    stop after the first call and signals are not seen), while this form works for
    both executors at full speed.
    """
    ok = (lambda: context.ok()) if context is not None else rclpy.ok
    while ok() and not done.done() and not stop():
        executor.spin_until_future_complete(done, timeout_sec=0.25)


def pop_option(argv: list[str], flag: str, default: str) -> tuple[str, list[str]]:
    """Remove `FLAG VALUE` from argv (an option of ours, not a ROS argument)."""
    argv = list(argv)
    value = default
    if flag in argv:
        i = argv.index(flag)
        value = argv[i + 1] if i + 1 < len(argv) else ""
        del argv[i:i + 2]
    return value, argv


def pop_flag(argv: list[str], flag: str) -> tuple[bool, list[str]]:
    """Remove a value-less FLAG (an option of ours, not a ROS argument); True if it was there."""
    argv = list(argv)
    if flag not in argv:
        return False, argv
    argv.remove(flag)
    return True, argv


def pop_executor_arg(argv: list[str], default: str = "events") -> tuple[str, list[str]]:
    """Remove `--executor KIND` from argv (default: the events executor, the fast one)."""
    return pop_option(argv, "--executor", default)


SHUTDOWN_TIMEOUT_S = 10.0


@contextlib.contextmanager
def bounded_shutdown():
    """Destroy nodes and shut rclpy down inside this: if that takes longer than
    SHUTDOWN_TIMEOUT_S, the process prints every thread's traceback on stderr and exits
    with code 1.  Fast DDS has been seen to hang there (docs/reliability.md), and a node
    that never exits would hang its run.  faulthandler's watchdog is a C thread, so it
    fires even if the hang holds the GIL."""
    faulthandler.dump_traceback_later(SHUTDOWN_TIMEOUT_S, exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()


def run_node(make_node, argv=None, input_errors: tuple = ()) -> int:
    """Jazzy entry point around a node factory (one node, or a list on one executor).

    Returns the exit code.

    `--executor single|events` (before --ros-args) picks the executor.  Under
    run_scenario.sh the process ends with the script (usv_transport.parent).  A
    NodeSetupError, or one of `input_errors` (a bad scenario file, say), is printed as one
    line and gives exit code 2.
    A node with a `done_future` (rclpy.task.Future) ends the spin when it completes,
    and its `exit_code` is returned; other nodes spin until shutdown (SIGINT/SIGTERM).
    """
    executor_kind, argv = pop_executor_arg(sys.argv if argv is None else argv)
    exit_with_parent()          # under run_scenario.sh: end with it, even if it is killed
    # SIGINT and SIGTERM end the spin between callbacks; the nodes are then destroyed and
    # rclpy shut down in order (rclpy's own handler shuts the context down at once, and a
    # callback publishing at that moment fails with a traceback)
    stopped: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stopped.append(signum))
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    nodes, code = [], 0
    try:
        executor = make_executor(executor_kind)
        made = make_node()
        nodes = made if isinstance(made, list) else [made]
        for node in nodes:
            executor.add_node(node)
        node = nodes[0]
        spin_until_done(executor, getattr(node, "done_future", None) or Future(), stop=lambda: bool(stopped))
        code = 130 if stopped else getattr(node, "exit_code", 0)
    except (NodeSetupError, *input_errors) as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except Exception:
        if not rclpy.ok():
            code = 130  # SIGINT/SIGTERM shut the context down while a callback was publishing
        else:
            # say what failed before shutting down: after a failed node creation, Fast DDS
            # has been seen to hang in shutdown (docs/reliability.md)
            traceback.print_exc()
            sys.stderr.flush()
            code = 1
    finally:
        with bounded_shutdown():
            for node in nodes:
                node.destroy_node()
            rclpy.try_shutdown()
    return code
