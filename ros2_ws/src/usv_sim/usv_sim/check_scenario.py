"""`python -m usv_sim.check_scenario FILE`: validate a scenario; print 'name role' per vessel.

Used by the run scripts to learn which nodes to start.  Exit 2 with one line on bad input.
"""
from __future__ import annotations

import sys

from .core.scenario import ScenarioError, load_scenario


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m usv_sim.check_scenario SCENARIO.yaml", file=sys.stderr)
        return 2
    try:
        s = load_scenario(argv[0])
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"scenario {s.name} {'lvtd' if s.lvtd else 'nolvtd'}")
    for v in s.vessels:
        print(f"{v.name} {v.role}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
