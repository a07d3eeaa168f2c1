"""`robustness [--runs N] [--out DIR]`: the Monte Carlo grid of docs/robustness.md.

Both paper cases, LVTD on and off, without and with sensor noise (scenarios/*_noise.yaml),
N runs each (default 500) with the montecarlo defaults: +-20 % on masses and damping,
1 m / 0.1 rad initial spread, random disturbance phases.  Prints the table and writes
DIR/<config>/ (summary, runs.csv, histograms, worst seeds) and DIR/robustness.md.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from .cli import table_tool
from .montecarlo import main as montecarlo_main

CONFIGS = [(case + noise, lvtd) for case in ("circle_parallel", "straight_triangle")
           for noise in ("", "_noise") for lvtd in (True, False)]


def main(argv: list[str] | None = None) -> int:
    args, out = table_tool("robustness", __doc__, "runs/robustness",
                           lambda ap: ap.add_argument("--runs", type=int, default=500), argv)
    if out is None:
        return 2
    rows = ["| scenario | LVTD | runs | converged | settling median / p90 [s] | steady RMS median / p90 [cm] | "
            "worst seeds | wall [s] |", "|---|---|---|---|---|---|---|---|"]
    for name, lvtd in CONFIGS:
        d = out / f"{name}{'' if lvtd else '_nolvtd'}"
        argv_mc = [str(Path(args.scenarios) / f"{name}.yaml"), "--runs", str(args.runs), "--out", str(d)]
        if not lvtd:
            argv_mc.append("--no-lvtd")
        if montecarlo_main(argv_mc) != 0:
            return 1
        s = json.loads((d / "summary.json").read_text())
        st, rms = s["settling_time_s"], s["steady_rms_error_m"]
        fmt = lambda x, k=1.0: "n/a" if x is None else f"{x * k:.1f}"  # noqa: E731
        rows.append(f"| {name} | {'on' if lvtd else 'off'} | {s['runs']} | {s['converged_share'] * 100:.1f} % | "
                    f"{fmt(st['median'])} / {fmt(st['p90'])} | {fmt(rms['median'], 100)} / {fmt(rms['p90'], 100)} | "
                    f"{', '.join(map(str, s['worst_seeds'][:3]))} | {s['wall_time_s']:.0f} |")
    table = "\n".join(rows) + "\n"
    (out / "robustness.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
