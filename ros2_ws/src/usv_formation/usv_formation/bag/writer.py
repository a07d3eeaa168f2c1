"""A rosbag2-compatible MCAP writer (profile `ros2`), fed with serialized messages.

Layout, as rosbag2_storage_mcap writes it:
  * profile `ros2`; one schema per type: name `pkg/msg/Type`, encoding `ros2msg`,
    data definitions.full_definition(type);
  * one channel per topic: message encoding `cdr`, metadata `offered_qos_profiles`
    (YAML list of the publishers' QoS, bag metadata version 9 strings) and
    `topic_type_hash`;
  * messages with log_time = receive time (here: simulation time) and publish_time;
  * chunked, zstd-compressed; on close a metadata record `rosbag2` whose
    `serialized_metadata` is the YAML of rosbag2's BagMetadata, then the summary.

The file is opened unbuffered, so every finished chunk is on disk: after a crash
everything but the chunk being filled can be read back (reader.read_bag).
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from .definitions import full_definition, normalize

INFINITE = {"sec": 9223372036, "nsec": 854775807}
UNSPECIFIED = {"sec": 0, "nsec": 0}


def qos_yaml(profiles: list[dict]) -> str:
    """offered_qos_profiles: each profile {history, depth, reliability, durability, ...}."""
    full = [{"history": p.get("history", "keep_last"), "depth": int(p.get("depth", 10)),
             "reliability": p.get("reliability", "reliable"), "durability": p.get("durability", "volatile"),
             "deadline": p.get("deadline", UNSPECIFIED), "lifespan": p.get("lifespan", UNSPECIFIED),
             "liveliness": p.get("liveliness", "automatic"),
             "liveliness_lease_duration": p.get("liveliness_lease_duration", UNSPECIFIED),
             "avoid_ros_namespace_conventions": False} for p in profiles]
    return yaml.safe_dump(full, sort_keys=False)


class _WriteThrough:
    """A file stream that hands every write to the OS at once.

    mcap's Writer buffers a raw file itself (and leaves that buffer unflushed at
    finish()); given this object it writes straight through, so each finished
    chunk is on disk as soon as it is written.
    """

    def __init__(self, path: Path):
        self._f = open(path, "wb", buffering=0)

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = self._f.write(view)
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self._f.tell()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._f.close()


@dataclass
class _Topic:
    name: str
    type: str
    channel_id: int
    qos: str
    count: int = 0
    sequence: int = 0


@dataclass
class BagWriter:
    path: Path
    chunk_size: int = 768 * 1024
    topics: dict[str, _Topic] = field(default_factory=dict)

    def __post_init__(self):
        self.path = Path(self.path)
        self._file = _WriteThrough(self.path)
        self._writer = Writer(self._file, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="usv-formation recorder")
        self._schemas: dict[str, int] = {}
        self.first_time: int | None = None
        self.last_time = 0
        self.closed = False

    def add_topic(self, topic: str, type_name: str, qos_profiles: list[dict] | None = None) -> None:
        if topic in self.topics:
            return
        type_name = normalize(type_name)
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=full_definition(type_name).encode())
        qos = qos_yaml(qos_profiles or [{}])
        cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
                                            metadata={"offered_qos_profiles": qos, "topic_type_hash": ""})
        self.topics[topic] = _Topic(topic, type_name, cid, qos)

    def add_run_info(self, info: dict, scenario_file: str | None = None) -> None:
        """Metadata record `usv_formation` (JSON values) and the scenario file as an attachment."""
        self._writer.add_metadata("usv_formation", {k: json.dumps(v) for k, v in info.items()})
        if scenario_file:
            data = Path(scenario_file).read_bytes()
            self._writer.add_attachment(create_time=time.time_ns(), log_time=0, name=Path(scenario_file).name,
                                        media_type="application/yaml", data=data)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        t = self.topics[topic]
        self._writer.add_message(channel_id=t.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=t.sequence)
        t.sequence += 1
        t.count += 1
        if self.first_time is None or log_time_ns < self.first_time:
            self.first_time = log_time_ns
        self.last_time = max(self.last_time, log_time_ns)

    def bag_metadata(self) -> dict:
        start = self.first_time or 0
        duration = max(self.last_time - start, 0)
        count = sum(t.count for t in self.topics.values())
        return {"rosbag2_bagfile_information": {
            "version": 9, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": ""},
                 "message_count": t.count} for t in self.topics.values()],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": {"recorded_by": "usv-formation", "recorded_at_unix_s": str(int(time.time()))},
            "ros_distro": "jazzy"}}

    def close(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer."""
        if self.closed:
            return
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self.bag_metadata(),
                                                                                    sort_keys=False)})
        self._writer.finish()
        self._file.close()
        self.closed = True
