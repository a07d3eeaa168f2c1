"""`links [--out DIR] [--scenarios DIR]`: the table of docs/deploy.md.

Both paper cases, the paper's controller, headless, with the leader-to-follower link of
each row (core/link.py): no link, 50 ms and 200 ms of delay, 50 ms with 50 ms of jitter,
5 % and 20 % loss, and a 5 s cut at t = 60 s.  Scored by the formation error (the
followers' worst), with the longest stretch of zero thrust a follower held.  Prints the
table and writes DIR/links.md.
"""
from __future__ import annotations

import sys
from pathlib import Path


from .cli import table_tool
from .core.runner import SERIES, run_headless
from .scenario import parse_scenario, read_scenario_data

CASES = ("circle_parallel", "straight_triangle")
ROWS = {"none": {}, "delay 50 ms": {"delay": 0.05}, "delay 200 ms": {"delay": 0.2},
        "delay 50 ms, jitter 50 ms": {"delay": 0.05, "jitter": 0.05}, "loss 5 %": {"loss": 0.05},
        "loss 20 %": {"loss": 0.2}, "cut 60-65 s": {"outages": [[60.0, 5.0]]}}


def longest_hold(result) -> float:
    """The longest run of steps [s] in which a follower applied exactly zero thrust."""
    tau = result.series[:, 1:, SERIES.index("tau_u")] == 0.0
    tau &= result.series[:, 1:, SERIES.index("tau_r")] == 0.0
    best = 0
    for col in tau.T:
        run = 0
        for z in col:
            run = run + 1 if z else 0
            best = max(best, run)
    return best * result.scenario.control_period


def main(argv: list[str] | None = None) -> int:
    args, out = table_tool("links", __doc__, "runs/links", argv=argv)
    if out is None:
        return 2
    head = "| link | " + " | ".join(f"{c}: settle [s] / steady RMS / max [cm] / held [s]" for c in CASES) + " |"
    lines = [head, "|---|" + "---|" * len(CASES)]
    for label, link in ROWS.items():
        cells = []
        for case in CASES:
            path = Path(args.scenarios) / f"{case}.yaml"
            data = read_scenario_data(path)
            data["link"] = link
            r = run_headless(parse_scenario(data, str(path)))
            followers = [r.metrics["vessels"][v.name] for v in r.scenario.followers]
            settle = [f["formation_settling_time_s"] for f in followers]
            st = "never" if None in settle else f"{max(settle):.1f}"
            rms = max(f["formation_steady_rms_error_m"] for f in followers) * 100
            mx = max(f["formation_steady_max_error_m"] for f in followers) * 100
            cells.append(f"{st} / {rms:.1f} / {mx:.1f} / {longest_hold(r):.2f}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    (out / "links.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {out / 'links.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
