"""Read a rosbag2/MCAP file, also a truncated or damaged one.

`read_bag(path)` walks the file record by record and keeps every message it can
decode.  A chunk that fails its CRC or decompression is skipped and reported; a
file cut short (a recorder killed with SIGKILL) is read up to the last complete
chunk.  `BagContents.problems` says what could not be read; `complete` is True
only for a file with its footer and no problem.

A split bag (recorded with `max_bag_duration_s`) is read from the name it was
recorded as, `<stem>.mcap`: bag_pieces() finds `<stem>_0.mcap`, `<stem>_1.mcap`, ...
and read_bag() joins them in order (complete only if every piece is).
"""
from __future__ import annotations

import importlib
import struct
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from .writer import piece_path

MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """The file cannot be read as a bag at all (missing, not MCAP)."""


@dataclass
class BagContents:
    path: Path
    topics: dict[str, str] = field(default_factory=dict)           # topic -> pkg/msg/Type
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)   # topic -> [(log_time, data)]
    schemas: dict[str, str] = field(default_factory=dict)          # type -> schema text
    channel_metadata: dict[str, dict] = field(default_factory=dict)
    metadata: dict[str, dict] = field(default_factory=dict)        # metadata records by name
    attachments: dict[str, bytes] = field(default_factory=dict)    # attachments by name (the scenario file)
    profile: str = ""
    complete: bool = False
    problems: list[str] = field(default_factory=list)

    def count(self, topic: str) -> int:
        return len(self.messages.get(topic, ()))

    @property
    def rosbag2_metadata(self) -> dict | None:
        m = self.metadata.get("rosbag2")
        return yaml.safe_load(m["serialized_metadata"]) if m and "serialized_metadata" in m else None

    def decoded(self, topic: str):
        """[(log_time, message)] for a topic, deserialized with the installed message class."""
        from rclpy.serialization import deserialize_message
        cls = message_class(self.topics[topic])
        return [(t, deserialize_message(d, cls)) for t, d in self.messages.get(topic, ())]


def message_class(type_name: str):
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def bag_pieces(path: str | Path) -> list[Path]:
    """The files of the bag recorded as `path`: [path] if it exists, else the pieces
    <stem>_0.mcap, <stem>_1.mcap, ... of a split bag, in order (a gap ends the list)."""
    path = Path(path)
    if path.exists():
        return [path]
    pieces = []
    while (p := piece_path(path, len(pieces))).exists():
        pieces.append(p)
    return pieces


def read_bag(path: str | Path) -> BagContents:
    """Read the bag recorded as `path`: one file, or every piece of a split bag."""
    path = Path(path)
    pieces = bag_pieces(path)
    if len(pieces) <= 1:
        return _read_file(pieces[0] if pieces else path)
    out = BagContents(path, complete=True)
    for piece in pieces:
        part = _read_file(piece)
        out.topics.update(part.topics)
        out.schemas.update(part.schemas)
        out.channel_metadata.update(part.channel_metadata)
        for name, record in part.metadata.items():
            out.metadata.setdefault(name, record)        # run info: the same in every piece
        for name, data in part.attachments.items():
            out.attachments.setdefault(name, data)
        for topic, messages in part.messages.items():
            out.messages.setdefault(topic, []).extend(messages)
        out.profile = out.profile or part.profile
        out.complete = out.complete and part.complete
        out.problems += [f"{piece.name}: {p}" for p in part.problems]
    out.metadata.pop("rosbag2", None)       # each piece's describes that piece only
    return out


def _read_file(path: Path) -> BagContents:
    try:
        f = open(path, "rb")
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror or exc}") from None
    with f:
        head = f.read(len(MAGIC))
        if head != MAGIC:
            raise BagError(f"{path}: not an MCAP file (no MCAP magic at the start)")
        f.seek(0)
        out = BagContents(path)
        channels: dict[int, Channel] = {}
        schemas: dict[int, Schema] = {}
        reader = StreamReader(f, emit_chunks=True, validate_crcs=False)
        n_chunks = bad_chunks = 0
        try:
            for rec in reader.records:
                if isinstance(rec, Chunk):
                    n_chunks += 1
                    try:
                        records = list(breakup_chunk(rec, validate_crc=True))
                    except Exception as exc:   # CRC mismatch, bad compression: skip this chunk only
                        bad_chunks += 1
                        out.problems.append(f"chunk {n_chunks} (messages {rec.message_start_time}-"
                                            f"{rec.message_end_time} ns) unreadable: {exc}")
                        continue
                    for r in records:
                        _take(out, r, channels, schemas)
                else:
                    if isinstance(rec, Footer):
                        out.complete = True
                    _take(out, rec, channels, schemas)
        except (McapError, EOFError, ValueError, OSError, struct.error) as exc:   # struct: a record cut short
            out.problems.append(f"file ends or breaks after {n_chunks} chunk(s): {type(exc).__name__}: {exc}; "
                                "everything before that point was read")
        except Exception as exc:  # anything else from a damaged file: report, keep what was read
            out.problems.append(f"unreadable from chunk {n_chunks + 1} on: {type(exc).__name__}: {exc}")
        if out.problems:
            out.complete = False
        elif not out.complete:
            out.problems.append("no footer: the file was not finalized")
    return out


def _take(out: BagContents, rec, channels, schemas) -> None:
    if isinstance(rec, Schema):
        schemas[rec.id] = rec
        out.schemas[rec.name] = rec.data.decode(errors="replace")
    elif isinstance(rec, Channel):
        channels[rec.id] = rec
        schema = schemas.get(rec.schema_id)
        out.topics[rec.topic] = schema.name if schema else ""
        out.channel_metadata[rec.topic] = dict(rec.metadata)
        out.messages.setdefault(rec.topic, [])
    elif isinstance(rec, Message):
        ch = channels.get(rec.channel_id)
        if ch is not None:
            out.messages[ch.topic].append((rec.log_time, rec.data))
    elif isinstance(rec, Metadata):
        out.metadata[rec.name] = dict(rec.metadata)
    elif isinstance(rec, Attachment):
        out.attachments[rec.name] = rec.data
    elif isinstance(rec, Header):
        out.profile = rec.profile
