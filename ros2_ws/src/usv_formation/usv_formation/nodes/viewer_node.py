"""The viewer node: the run, live, to Foxglove (usv_formation.viewer serves it).

It finds the topics it shows as they appear (viewer.SERVED: /scene, /simulator/truth,
and every vessel's control_terms and cmd_wrench), next to any graph on its domain:
run_scenario.sh --view, a graph started otherwise, or replay.sh.  Its subscriptions are
best effort and one message deep (it never holds a publisher back), and they belong to a
node that no executor spins: DDS keeps the newest message of each topic, with no Python
callback per message, and a wall-clock timer takes them `rate_hz` times a second and
forwards each that is the first of its `period_s` of simulation time.  So a client gets at
most 10 Hz of simulation time and at most `rate_hz` updates a wall second, whatever the
run's speed, and the viewer's cost does not grow with it.  A subscription of the viewer
makes the graph publish its diagnostics (truth, control terms, scene), as a recorder does.

Parameters: host (default 127.0.0.1), port (default 8765; 0: any free port), period_s,
rate_hz, and scenario (and fleet): the run's topics, served from the start (viewer.Server
says why).  It prints `[view] Foxglove: open ws://HOST:PORT` once it listens.
"""
from __future__ import annotations

import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from usv_transport.node import DeclaredParameters, NodeSetupError, run_node

from .. import viewer
from ..bag.definitions import normalize
from ..bag.reader import message_class
from ..bag.topics import FLEET
from ..scenario import ScenarioError, load_scenario

VIEW_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


class ViewerNode(Node):
    def __init__(self, **kwargs):
        super().__init__("viewer", **kwargs)
        p = DeclaredParameters(self)
        host = p.declare("host", viewer.DEFAULT_HOST, "address to listen on (127.0.0.1: this machine only)")
        port = p.declare("port", viewer.DEFAULT_PORT, "port to listen on (0: any free port)", 0, 65535)
        period = p.declare("period_s", viewer.DEFAULT_PERIOD_S, "forward at most one message per topic every "
                           "this much simulation time", 0.001, 3600.0)
        rate = p.declare("rate_hz", viewer.DEFAULT_RATE_HZ, "take the newest message of each topic this many "
                         "times a wall second", 0.1, 1000.0)
        path = p.declare("scenario", "", "the scenario that runs (optional): its topics are served from the "
                         "start; without it, topics are served as they appear")
        fleet = p.declare("fleet", "", "with `scenario`: the vessels a fleet node steers ('', followers or all)")
        p.check_overrides()
        if fleet not in FLEET:
            raise NodeSetupError(f"viewer: parameter 'fleet' must be one of '', followers, all; got '{fleet}'")
        self.types = viewer.served_topics(load_scenario(path), fleet) if path else {}
        try:
            self.server = viewer.Server(host, port, self.types)
        except viewer.ViewError as exc:
            raise NodeSetupError(f"viewer: {exc}") from None
        self.decimate = viewer.Decimator(int(round(period * 1e9)))
        # the subscriptions' node: never spun, so no callback runs per message (see above)
        self.readers = Node("viewer_readers", context=self.context, start_parameter_services=False)
        self.subs: dict[str, object] = {}
        for topic, type_name in self.types.items():
            self._subscribe(topic, type_name)
        self.received: dict[str, int] = {}
        self.forwarded: dict[str, int] = {}
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.5, self._discover, clock=wall)
        self.create_timer(1.0 / rate, self._take, clock=wall)
        self._discover()
        note = viewer.exposure_note(host)
        if note:
            print(f"[view] {note}", flush=True)
        print(f"[view] Foxglove: open {self.server.url} (Open connection > Foxglove WebSocket); "
              f"layouts in docs/foxglove/", flush=True)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic not in self.subs and types and viewer.served(topic):
                self._subscribe(topic, types[0])

    def _subscribe(self, topic: str, type_name: str) -> None:
        self.types[topic] = type_name
        self.subs[topic] = self.readers.create_subscription(message_class(normalize(type_name)), topic,
                                                            lambda data: None, VIEW_QOS, raw=True)

    def _take(self) -> None:
        for topic, sub in self.subs.items():
            taken = sub.handle.take_message(sub.msg_type, sub.raw)      # the newest (the reader is one deep)
            if taken is None:
                continue
            data = taken[0]
            stamp = viewer.cdr_stamp_ns(data, self.types[topic])
            self.received[topic] = self.received.get(topic, 0) + 1
            if stamp >= 0 and self.decimate.keep(topic, stamp):
                self.server.log(topic, self.types[topic], data, stamp)
                self.forwarded[topic] = self.forwarded.get(topic, 0) + 1

    def destroy_node(self):
        self.readers.destroy_node()
        self.server.stop()
        print(f"[view] stopped: forwarded {sum(self.forwarded.values())} of the {sum(self.received.values())} "
              f"messages it took, on {len(self.forwarded)} topics", flush=True)
        return super().destroy_node()


def main(args=None) -> int:
    return run_node(ViewerNode, args, input_errors=(ScenarioError,))


if __name__ == "__main__":
    sys.exit(main())
