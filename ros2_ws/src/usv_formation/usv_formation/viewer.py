"""The live view's server side, without ROS: which topics it serves, how often, and the
Foxglove WebSocket server (foxglove-sdk) that serves them.

The viewer forwards the graph's own messages, serialized as they come (CDR, schema
`ros2msg`, the rosbag2 definitions of bag/definitions.py), on the topics they have in a
bag: so one Foxglove layout (layout.py) shows a live run and a recorded one alike.  It
forwards the newest message of each topic DEFAULT_RATE_HZ times a wall second, and at most
one per topic every DEFAULT_PERIOD_S of simulation time (by the stamp in its header): a
display needs no more, and a lock-step run goes several times faster than real time.

Why foxglove-sdk: it is Foxglove's own implementation of its WebSocket protocol (the one
the Foxglove app speaks), kept with the app; writing the protocol by hand would have to
follow it release by release.
"""
from __future__ import annotations

import re
import socket

from .bag.definitions import stamp_reader

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765      # Foxglove's default port
DEFAULT_PERIOD_S = 0.1        # at most one message per topic every this much simulation time
DEFAULT_RATE_HZ = 20.0        # the newest message of each topic taken this many times a wall second
# what the view shows: the scene, the truth (state, disturbance, applied wrench of every
# vessel), and per vessel the control terms (errors, observer) and the commands
SERVED = re.compile(r"/scene|/simulator/truth|/[^/]+/control_terms|/[^/]+/cmd_wrench")


class ViewError(Exception):
    """Bad input for the viewer: one line (the launcher and view.sh exit 2)."""


def served(topic: str) -> bool:
    return SERVED.fullmatch(topic) is not None


def served_topics(scenario, fleet: str = "") -> dict[str, str]:
    """topic -> type of what the view shows of a scenario's graph (bag.topics.expected_topics)."""
    from .bag.topics import expected_topics
    return {t: ty for t, ty in expected_topics(scenario, fleet)[0].items() if served(t)}


def cdr_stamp_ns(data: bytes, type_name: str) -> int:
    """A served message's stamp, as the recorder reads it (bag.definitions.stamp_reader: its
    header's; a MarkerArray's first marker's); -1 for an empty array or an unstamped type."""
    read = stamp_reader(type_name)
    return read(data) if read is not None else -1


class Decimator:
    """Per topic, keep the first message in each `period_ns` of stamps (and any message whose
    stamp goes back: a replay started again)."""

    def __init__(self, period_ns: int):
        self.period = max(1, int(period_ns))
        self.next: dict[str, int] = {}

    def keep(self, topic: str, stamp_ns: int) -> bool:
        nxt = self.next.get(topic)
        if nxt is not None and nxt - self.period <= stamp_ns < nxt:
            return False
        self.next[topic] = (stamp_ns // self.period + 1) * self.period
        return True


def check_address(host: str, port: int) -> None:
    """ViewError (one line) if a server cannot listen on host:port: a port out of range,
    an address that is not this machine's, a port in use.  The server binds again at once
    after this check; what comes in between is reported by `Server` the same way."""
    if not 0 <= port <= 65535:
        raise ViewError(f"port {port}: must be in 0..65535 (0: any free port)")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError) as exc:
        raise ViewError(f"bind address '{host}': not an address or a host name ({exc})") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            if exc.errno == 98:
                raise ViewError(f"port {port} on {host}: in use (another viewer? choose one with the port option, "
                                "or 0 for any free port)") from None
            raise ViewError(f"bind address '{host}': cannot listen there ({exc.strerror}): "
                            "not an address of this machine") from None


def exposure_note(host: str) -> str:
    """'' for a loopback address, else a warning that the view is open to the network."""
    try:
        addr = socket.getaddrinfo(host, 0)[0][4][0]
    except socket.gaierror:
        addr = host
    if addr.startswith("127.") or addr == "::1":
        return ""
    return (f"warning: the viewer listens on {host}, not only on this machine: anyone who can reach it "
            "sees the run (no authentication)")


class Server:
    """A Foxglove WebSocket server of its own (its own foxglove.Context) and a channel per
    forwarded topic: those of `topics` (topic -> type) made before it listens, any other
    when its first message comes.

    Give it the topics when they are known: foxglove-sdk 0.30.3 can answer a client that
    subscribes at once to a channel made while it is connected with "Unknown channel ID"
    (seen on a loaded machine, with the SDK alone), and that client then gets nothing on
    the channel until it connects again."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, topics: dict[str, str] | None = None,
                 name: str = "usv-formation"):
        import foxglove
        self._foxglove = foxglove
        check_address(host, port)
        self.context = foxglove.Context()
        self.channels: dict[str, object] = {}
        for topic, type_name in (topics or {}).items():
            self._channel(topic, type_name)
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context)
        except RuntimeError as exc:           # FoxgloveError: Failed to bind port: ...
            raise ViewError(f"{host}:{port}: {exc}") from None
        self.host, self.port = host, self.server.port

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def _channel(self, topic: str, type_name: str):
        from .bag.definitions import full_definition, normalize
        type_name = normalize(type_name)
        schema = self._foxglove.Schema(name=type_name, encoding="ros2msg", data=full_definition(type_name).encode())
        ch = self.channels[topic] = self._foxglove.Channel(topic, schema=schema, message_encoding="cdr",
                                                           context=self.context)
        return ch

    def log(self, topic: str, type_name: str, data: bytes, stamp_ns: int) -> None:
        """Forward one serialized message, log time = its stamp (simulation time)."""
        ch = self.channels.get(topic) or self._channel(topic, type_name)
        ch.log(data, log_time=stamp_ns)

    def stop(self) -> None:
        self.server.stop()
