"""`python -m tools.perf.memory_probe`: RSS growth of BagWriter alone, per chunk size.

Writes 120 000 steps x 26 topics of 100-byte messages (like a recorded 3-USV run) and
prints the resident-memory growth between step 10 000 and the end, for each chunk size.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from usv_formation.bag.writer import BagWriter


def _rss_kb() -> int:
    return int(next(line for line in open("/proc/self/status") if line.startswith("VmRSS")).split()[1])


def growth_mb(chunk_size: int, steps: int = 120_000, topics: int = 26) -> float:
    with tempfile.TemporaryDirectory() as d:
        w = BagWriter(Path(d) / "probe.mcap", chunk_size=chunk_size)
        names = [f"/t{i}" for i in range(topics)]
        for t in names:
            w.add_topic(t, "geometry_msgs/msg/WrenchStamped")
        pad = bytes(100)
        start = 0
        for k in range(steps):
            payload = pad[:50] + k.to_bytes(8, "little") + pad[58:]
            for t in names:
                w.write(t, payload, k * 10_000_000)
            if k == 10_000:
                start = _rss_kb()
        grown = (_rss_kb() - start) / 1024
        w.close()
    return grown


def main() -> int:
    for cs in (256 * 1024, 768 * 1024):
        print(f"chunk {cs // 1024} KiB: RSS growth {growth_mb(cs):.2f} MB over 110 000 steps x 26 messages")
    return 0


if __name__ == "__main__":
    sys.exit(main())
