"""A minimal Foxglove WebSocket client, as the Foxglove app talks to a server (the
protocol of foxglove.dev/docs/sdk/websocket or ws-protocol's spec): it takes the
server's `advertise` operations, subscribes to every channel advertised, and keeps the
binary `messageData` frames (opcode 1, subscription id u32, log time u64, payload)."""
from __future__ import annotations

import json
import struct
import threading

from mcap_ros2._dynamic import generate_dynamic    # (what mcap_ros2.decoder uses)
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

# the protocol's names: foxglove-sdk's servers speak foxglove.sdk.v1 (they refuse a client
# that offers only the older foxglove.websocket.v1); a client offers what it can speak
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")


class Client:
    def __init__(self, url: str, subprotocols=SUBPROTOCOLS):
        self._connection = connect(url, subprotocols=list(subprotocols), open_timeout=10)
        self.ws = self._connection.__enter__()          # (websockets' context manager, closed in close())
        self.channels: dict[int, dict] = {}         # channel id -> its advertisement
        self.messages: list[tuple[str, int, bytes]] = []     # (topic, log time, payload)
        self.server_info: dict = {}
        self.error: Exception | None = None
        self.status: list[dict] = []                 # the server's status messages (errors, warnings)
        self._subs: dict[int, int] = {}              # subscription id -> channel id
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            for frame in self.ws:
                if isinstance(frame, str):
                    self._on_text(json.loads(frame))
                elif frame[0] == 1:
                    sub, t = struct.unpack_from("<IQ", frame, 1)
                    with self._lock:
                        self.messages.append((self.channels[self._subs[sub]]["topic"], t, bytes(frame[13:])))
        except ConnectionClosed:      # the run ended, or we closed it
            pass
        except Exception as exc:      # a frame we could not read: the test says which
            self.error = exc

    def _on_text(self, op: dict) -> None:
        if op["op"] == "serverInfo":
            self.server_info = op
        elif op["op"] == "status":
            self.status.append(op)
        elif op["op"] == "advertise":
            new = []
            with self._lock:
                for ch in op["channels"]:
                    if ch["id"] in self.channels:        # advertised again: subscribed already
                        continue
                    self.channels[ch["id"]] = ch
                    sub = len(self._subs) + 1
                    self._subs[sub] = ch["id"]
                    new.append({"id": sub, "channelId": ch["id"]})
            self.ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))

    def topics(self) -> dict[str, dict]:
        with self._lock:
            return {ch["topic"]: ch for ch in self.channels.values()}

    def received(self) -> list[tuple[str, int, bytes]]:
        with self._lock:
            return list(self.messages)

    def decode(self, topic: str, payload: bytes):
        """The payload as a message, from the schema the server advertised (ros2msg)."""
        ch = self.topics()[topic]
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg", ch
        return generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]](payload)

    def close(self) -> None:
        self._connection.__exit__(None, None, None)
        self._thread.join(timeout=5)
