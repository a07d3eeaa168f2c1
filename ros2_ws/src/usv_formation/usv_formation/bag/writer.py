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

Split bags (`max_duration_ns` > 0, rosbag2's `--max-bag-duration`): the recording is
`<stem>_0.mcap`, `<stem>_1.mcap`, ... next to `path`, each a complete file with its
own schemas, channels, run info and summary.  File i is closed when the first
message at or past t0 + (i + 1) D arrives (t0: the first log time, D:
`max_duration_ns`); a message stamped earlier that arrives later (from another
process) goes into the next file, so per topic log times still never go backwards.
A writer holds the chunk index of the file it is writing until it writes that file's
summary; splitting releases it at every split, so a long recording's memory stays flat.  reader.bag_pieces(path) finds the pieces again from `path`.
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
    qos: str
    count: int = 0               # messages written, in all pieces
    sequence: int = 0


def piece_path(path: Path, index: int) -> Path:
    """The index-th file of a split bag recorded as `path`: <stem>_<index>.mcap."""
    return path.with_name(f"{path.stem}_{index}{path.suffix}")


@dataclass
class BagWriter:
    path: Path
    chunk_size: int = 768 * 1024
    max_duration_ns: int = 0      # 0: one file at `path`; > 0: split bag, see the module text
    topics: dict[str, _Topic] = field(default_factory=dict)

    def __post_init__(self):
        self.path = Path(self.path)
        self.files: list[Path] = []          # the files written so far, the open one last
        self._run_info: tuple[dict, str | None] | None = None
        self.first_time: int | None = None
        self._piece_end: int | None = None   # split bags: log time at which the open file is closed
        self.closed = False
        self._open_piece()

    def _open_piece(self) -> None:
        path = piece_path(self.path, len(self.files)) if self.max_duration_ns > 0 else self.path
        self.files.append(path)
        self._file = _WriteThrough(path)
        self._writer = Writer(self._file, chunk_size=self.chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="usv-formation recorder")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._piece_counts: dict[str, int] = {}
        self._piece_first: int | None = None
        self._piece_last = 0
        if self._run_info is not None:
            self._write_run_info(*self._run_info)

    def _register(self, t: _Topic) -> None:
        if t.type not in self._schemas:
            self._schemas[t.type] = self._writer.register_schema(
                name=t.type, encoding="ros2msg", data=full_definition(t.type).encode())
        self._channels[t.name] = self._writer.register_channel(
            topic=t.name, message_encoding="cdr", schema_id=self._schemas[t.type],
            metadata={"offered_qos_profiles": t.qos, "topic_type_hash": ""})
        self._piece_counts[t.name] = 0

    def add_topic(self, topic: str, type_name: str, qos_profiles: list[dict] | None = None) -> None:
        if topic in self.topics:
            return
        # its channel is written with its first message: a topic the run never uses leaves
        # no empty channel in the bag
        self.topics[topic] = _Topic(topic, normalize(type_name), qos_yaml(qos_profiles or [{}]))

    def add_run_info(self, info: dict, scenario_file: str | None = None) -> None:
        """Metadata record `usv_formation` (JSON values) and the scenario file as an attachment
        (in every piece of a split bag)."""
        self._run_info = (info, scenario_file)
        self._write_run_info(info, scenario_file)

    def _write_run_info(self, info: dict, scenario_file: str | None) -> None:
        self._writer.add_metadata("usv_formation", {k: json.dumps(v) for k, v in info.items()})
        if scenario_file:
            data = Path(scenario_file).read_bytes()
            self._writer.add_attachment(create_time=time.time_ns(), log_time=0, name=Path(scenario_file).name,
                                        media_type="application/yaml", data=data)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        if self.max_duration_ns > 0:
            if self._piece_end is None:
                self._piece_end = log_time_ns + self.max_duration_ns
            elif log_time_ns >= self._piece_end:
                self._close_piece()
                self._open_piece()
                # the boundary past this message (a gap longer than D makes no empty files)
                periods = (log_time_ns - self.first_time) // self.max_duration_ns + 1
                self._piece_end = self.first_time + periods * self.max_duration_ns
        t = self.topics[topic]
        if topic not in self._channels:
            self._register(t)
        self._writer.add_message(channel_id=self._channels[topic], log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
                                 sequence=t.sequence)
        t.sequence += 1
        t.count += 1
        self._piece_counts[topic] += 1
        if self._piece_first is None or log_time_ns < self._piece_first:
            self._piece_first = log_time_ns
        self._piece_last = max(self._piece_last, log_time_ns)
        if self.first_time is None or log_time_ns < self.first_time:
            self.first_time = log_time_ns

    def bag_metadata(self) -> dict:
        """rosbag2's BagMetadata of the file being written."""
        start = self._piece_first or 0
        duration = max(self._piece_last - start, 0)
        count = sum(self._piece_counts.values())
        name = self.files[-1].name
        return {"rosbag2_bagfile_information": {
            "version": 9, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos, "type_description_hash": ""},
                 "message_count": self._piece_counts[t.name]} for t in self.topics.values() if t.name in self._channels],
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [name],
            "files": [{"path": name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": count}],
            "custom_data": {"recorded_by": "usv-formation", "recorded_at_unix_s": str(int(time.time()))},
            "ros_distro": "jazzy"}}

    def _close_piece(self) -> None:
        """Write the rosbag2 metadata record, the summary and the footer of the open file."""
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(self.bag_metadata(),
                                                                                    sort_keys=False)})
        self._writer.finish()
        self._file.close()

    def close(self) -> None:
        if self.closed:
            return
        self._close_piece()
        self.closed = True
