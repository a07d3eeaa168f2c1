"""`bag_info BAG.mcap`: what a recorded bag holds, as `ros2 bag info` prints it, and the run.

Reads the summary section of each file (the MCAP library's `get_summary`), so a large bag
is described without reading its messages; a file without a summary (not finalized) is
read through, with a warning.  A split bag is read from the name it was recorded as.
Exit codes: 0, 2 not a bag (one line), 4 a bag that was not finalized or is damaged.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader

from .reader import MAGIC, BagError, bag_pieces, read_bag


@dataclass
class BagInfo:
    files: list[Path]
    start_ns: int | None = None
    end_ns: int | None = None
    topics: dict[str, list] = field(default_factory=dict)      # topic -> [type, count]
    run: dict = field(default_factory=dict)                   # the recorder's run info
    scenario: str = ""                                        # the scenario file, as attached
    problems: list[str] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return 0.0 if self.start_ns is None else (self.end_ns - self.start_ns) / 1e9


def _span(info: BagInfo, start: int, end: int) -> None:
    info.start_ns = start if info.start_ns is None else min(info.start_ns, start)
    info.end_ns = end if info.end_ns is None else max(info.end_ns, end)


def bag_info(path: str | Path) -> BagInfo:
    """BagError if `path` is no bag."""
    pieces = bag_pieces(path)
    if not pieces:
        raise BagError(f"{path}: file not found (nor the pieces of a split bag)")
    info = BagInfo(pieces)
    for piece in pieces:
        try:
            with open(piece, "rb") as f:
                reader = make_reader(f)
                summary = reader.get_summary()
                if summary is not None and summary.statistics is not None:
                    st = summary.statistics
                    if st.message_count:
                        _span(info, st.message_start_time, st.message_end_time)
                    for cid, ch in summary.channels.items():
                        schema = summary.schemas.get(ch.schema_id)
                        entry = info.topics.setdefault(ch.topic, [schema.name if schema else "", 0])
                        entry[1] += st.channel_message_counts.get(cid, 0)
                    for rec in reader.iter_metadata():
                        if rec.name == "usv_formation" and not info.run:
                            info.run = {k: json.loads(v) for k, v in rec.metadata.items()}
                    for att in reader.iter_attachments():
                        info.scenario = info.scenario or att.data.decode(errors="replace")
                    continue
        except Exception as exc:  # noqa: BLE001 - any damage: the summary cannot be used
            if isinstance(exc, OSError) and not piece.exists():
                raise BagError(f"{piece}: cannot open: {exc}") from None
            if piece == pieces[0] and not _is_mcap(piece):
                raise BagError(f"{piece}: not an MCAP file") from None
            info.problems.append(f"{piece.name}: no summary ({type(exc).__name__}): read through")
        _read_through(info, piece)
    return info


def _is_mcap(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.read(len(MAGIC)) == MAGIC


def _read_through(info: BagInfo, piece: Path) -> None:
    """A file without a usable summary: every message read (reader.read_bag)."""
    bag = read_bag(piece)
    for topic, messages in bag.messages.items():
        entry = info.topics.setdefault(topic, [bag.topics.get(topic, ""), 0])
        entry[1] += len(messages)
        if messages:
            _span(info, min(t for t, _ in messages), max(t for t, _ in messages))
    if "usv_formation" in bag.metadata and not info.run:
        info.run = {k: json.loads(v) for k, v in bag.metadata["usv_formation"].items()}
    info.problems += [f"{piece.name}: {p}" for p in bag.problems] or [f"{piece.name}: not finalized"]


def report(info: BagInfo) -> str:
    run = info.run
    steps = run.get("steps")
    dt = run.get("control_period_s")
    held = f" of {steps * dt:g} s planned" if steps and dt else ""
    lines = [f"files:       {', '.join(p.name for p in info.files)}",
             f"duration:    {info.duration_s:.2f} s of simulation time{held}",
             f"messages:    {sum(c for _, c in info.topics.values())}",
             f"scenario:    {run.get('scenario', '?')} (LVTD {'on' if run.get('lvtd') else 'off'}, "
             f"control period {dt} s)" if run else "scenario:    (no run info: not recorded by usv-formation)"]
    if run.get("command"):
        lines.append(f"made by:     {run['command']}")
    width = max((len(t) for t in info.topics), default=5)
    lines.append(f"topics:      {len(info.topics)}")
    for topic, (type_name, count) in sorted(info.topics.items()):
        lines.append(f"  {topic:<{width}}  {count:>8}  {type_name}")
    lines += [f"warning: {p}" for p in info.problems]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bag_info", description="What a recorded bag holds.")
    ap.add_argument("bag", help="the .mcap file (for a split bag: the name it was recorded as)")
    ap.add_argument("--scenario", action="store_true", help="also print the scenario file kept in the bag")
    args = ap.parse_args(argv)
    try:
        info = bag_info(args.bag)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(report(info))
    if args.scenario and info.scenario:
        print("\n" + info.scenario.rstrip())
    return 4 if info.problems else 0


if __name__ == "__main__":
    sys.exit(main())
