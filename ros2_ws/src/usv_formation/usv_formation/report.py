"""One self-contained HTML file per run: the metrics table, the paper's figures as
interactive plots (zoom, pan, hover), the scenario and the command that made it.

Written by `analyze.sh BAG --html`, `simulate.sh SCENARIO --html` and
`montecarlo.sh SCENARIO --runs N --html`.  The plots are drawn by Plotly's JavaScript
library, which the file carries inline (from the `plotly` package, pinned in
requirements.txt), so it opens with no network.  Plotly because it is the well-kept
library for zoomable scientific plots in one static file; matplotlib (the PNG figures)
draws pictures, not plots one can zoom.

The page reports on itself for tests and for users who open its source: the `<html>`
element gets `data-figures` (the plots drawn) and `data-errors` (script errors and
console errors seen while drawing; absent when there were none).
No rclpy here.
"""
from __future__ import annotations

import html
import json
import math
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usv_sim.core.metrics import formation_errors

MAX_POINTS = 2000       # per line; longer series are thinned by a stride (the plots stay light)
COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


@dataclass
class Traces:
    """A run as per-step arrays (step k on the rows, vessels on the columns), from a bag
    (analyze.Run) or from a headless run (core.runner.RunResult)."""

    names: list[str]
    t: np.ndarray            # (K,) [s]
    state: np.ndarray        # (K, n, 6) true x, y, psi, u, v, r
    desired: np.ndarray      # (K, n, 2) the point each vessel aimed at
    tau: np.ndarray          # (K, n, 2) applied surge force, yaw moment
    d_true: np.ndarray       # (K, n, 3) the disturbance of eq. (2)
    d_hat: np.ndarray        # (K, n, 3) the observer's estimate, eq. (9)
    formation: np.ndarray    # (K, n) formation error [m] (the slot from the leader's true pose)
    estimate: np.ndarray | None = None     # (K, n, 6) the estimator's state, NaN where none
    fixes: np.ndarray | None = None        # (K, n, 2) raw GNSS fixes, NaN between them


def traces_of_result(res) -> Traces:
    """From core.runner.RunResult (a headless run)."""
    from .core.runner import SERIES
    col = {c: SERIES.index(c) for c in ("x_d", "tau_u", "d_hat_u", "d_u")}
    s = res.series
    desired = s[:, :, col["x_d"]:col["x_d"] + 2]
    form = formation_errors(s[:, :, :6], np.array(res.scenario.offsets), desired[:, 0])
    sensing = res.sensing or {}
    return Traces([v.name for v in res.scenario.vessels], res.t, s[:, :, :6], desired,
                  s[:, :, col["tau_u"]:col["tau_u"] + 2], s[:, :, col["d_u"]:col["d_u"] + 3],
                  s[:, :, col["d_hat_u"]:col["d_hat_u"] + 3], form, sensing.get("estimate"), sensing.get("gnss"))


def traces_of_run(run) -> Traces:
    """From analyze.Run (a bag)."""
    from .analyze import formation_error, held_desired
    has_estimate = np.isfinite(run.estimate[:, :, 0]).any()
    return Traces(run.names, run.t, run.state, held_desired(run), run.tau, run.d_true, run.d_hat, formation_error(run),
                  run.estimate if has_estimate else None, run.fixes if has_estimate else None)


# --- figures: Plotly's JSON (data and layout), stacked panels sharing the time axis ---------
def _thin(*series: np.ndarray) -> list[list[float]]:
    """The points where every series is finite, at most MAX_POINTS of them, as lists for JSON."""
    series = [np.asarray(a, float) for a in series]
    keep = np.logical_and.reduce([np.isfinite(a) for a in series])
    idx = np.nonzero(keep)[0]
    idx = idx[::max(1, math.ceil(len(idx) / MAX_POINTS))]
    return [np.round(a[idx], 6).tolist() for a in series]


def _line(x, y, name: str, colour: str, dash: str = "solid", legend: bool = True) -> dict:
    x, y = _thin(x, y)
    return {"type": "scatter", "mode": "lines", "x": x, "y": y, "name": name, "legendgroup": name,
            "showlegend": legend, "line": {"color": colour, "dash": dash, "width": 1.5}, "xaxis": "x"}


def figure(title: str, panels: list[tuple[str, list[dict]]], xlabel: str = "t [s]") -> dict:
    """Panels stacked top to bottom on one shared x axis: [(y label, traces)]."""
    n, gap = len(panels), 0.06
    height = (1.0 - gap * (n - 1)) / n
    layout = {"title": {"text": title}, "height": 260 + 190 * n, "margin": {"l": 70, "r": 20, "t": 60, "b": 50},
              "xaxis": {"title": {"text": xlabel}, "anchor": f"y{n}" if n > 1 else "y"}, "hovermode": "x unified"}
    data = []
    for i, (ylabel, traces) in enumerate(panels, start=1):
        top = 1.0 - (i - 1) * (height + gap)
        layout["yaxis" if i == 1 else f"yaxis{i}"] = {"title": {"text": ylabel}, "domain": [top - height, top]}
        for tr in traces:
            tr["yaxis"] = "y" if i == 1 else f"y{i}"
            data.append(tr)
    return {"data": data, "layout": layout}


def run_figures(tr: Traces) -> list[dict]:
    """The paper's figures of one run (Fig. 2-5 / 7-10) and, with sensors, the estimate's."""
    c = {nm: COLOURS[i % len(COLOURS)] for i, nm in enumerate(tr.names)}
    figs, paths = [], []
    for i, nm in enumerate(tr.names):
        paths += [_line(tr.state[:, i, 0], tr.state[:, i, 1], nm, c[nm]),
                  _line(tr.desired[:, i, 0], tr.desired[:, i, 1], f"{nm} desired", c[nm], "dash")]
    traj = figure("Trajectories (Fig. 2/7): true (solid) and desired (dashed)", [("y [m]", paths)], "x [m]")
    traj["layout"]["yaxis"]["scaleanchor"] = "x"
    figs.append(traj)
    figs.append(figure("Formation error: each vessel against its slot from the leader's true pose (eq. (6))",
                       [("error [m]", [_line(tr.t, tr.formation[:, i], nm, c[nm]) for i, nm in enumerate(tr.names)])]))
    figs.append(figure("Position against desired (Fig. 3/8)", [
        (f"{q} [m]", [_line(tr.t, tr.state[:, i, j], nm, c[nm], legend=j == 0) for i, nm in enumerate(tr.names)]
         + [_line(tr.t, tr.desired[:, i, j], f"{nm} desired", c[nm], "dash", legend=j == 0)
            for i, nm in enumerate(tr.names)]) for j, q in enumerate("xy")]))
    figs.append(figure("Observer estimate (dashed) against the true disturbance (Fig. 4/9)", [
        (lab, [_line(tr.t, tr.d_true[:, i, j], nm, c[nm], legend=j == 0) for i, nm in enumerate(tr.names)]
         + [_line(tr.t, tr.d_hat[:, i, j], f"{nm} estimate", c[nm], "dash", legend=j == 0)
            for i, nm in enumerate(tr.names)])
        for j, lab in enumerate(("d_u [N]", "d_v [N]", "d_r [N m]"))]))
    figs.append(figure("Commands (Fig. 5/10)", [
        (lab, [_line(tr.t, tr.tau[:, i, j], nm, c[nm], legend=j == 0) for i, nm in enumerate(tr.names)])
        for j, lab in enumerate(("surge force tau_u [N]", "yaw moment tau_r [N m]"))]))
    if tr.estimate is not None:
        err = np.hypot(*(tr.estimate[:, :, :2] - tr.state[:, :, :2]).transpose(2, 0, 1))
        fix = np.hypot(*(tr.fixes[:, :, :2] - tr.state[:, :, :2]).transpose(2, 0, 1))
        lines = []
        for i, nm in enumerate(tr.names):
            lines.append(_line(tr.t, err[:, i], f"{nm} estimate", c[nm]))
            lines.append({**_line(tr.t, fix[:, i], f"{nm} GNSS fix", c[nm]), "mode": "markers", "marker": {"size": 3}})
        figs.append(figure("Position error of the estimate and of the raw fixes against the truth",
                           [("error [m]", lines)]))
    return figs


def histogram(title: str, values: np.ndarray, xlabel: str, band: float | None = None) -> dict:
    """The finite values' histogram; `band`: a dashed line there (the settling band)."""
    finite = np.asarray(values, float)[np.isfinite(values)]
    layout = {"title": {"text": title}, "height": 360, "xaxis": {"title": {"text": xlabel}},
              "yaxis": {"title": {"text": "runs"}}, "margin": {"l": 70, "r": 20, "t": 60, "b": 50}}
    if band is not None:
        layout["shapes"] = [{"type": "line", "x0": band, "x1": band, "yref": "paper", "y0": 0, "y1": 1,
                             "line": {"color": "#d62728", "dash": "dash"}}]
    if not len(finite):
        layout["annotations"] = [{"text": "no value to show (no run converged)", "showarrow": False,
                                  "xref": "paper", "yref": "paper", "x": 0.5, "y": 0.5}]
    return {"data": [{"type": "histogram", "x": np.round(finite, 6).tolist(), "nbinsx": 40,
                      "marker": {"color": COLOURS[0]}, "name": xlabel}], "layout": layout}


# --- the page ------------------------------------------------------------------------------
_WATCH = """window.__errors = [];
function __note(msg) { window.__errors.push(String(msg)); document.documentElement.dataset.errors = window.__errors.length; }
window.addEventListener("error", function (e) { __note(e.message); });
window.addEventListener("unhandledrejection", function (e) { __note(e.reason); });
var __console_error = console.error;
console.error = function () { __note(Array.prototype.join.call(arguments, " ")); __console_error.apply(console, arguments); };"""

_DRAW = """var __figures = JSON.parse(document.getElementById("figures").textContent);
Promise.all(__figures.map(function (f, i) {
  return Plotly.newPlot("figure-" + i, f.data, f.layout, {responsive: true, displaylogo: false});
})).then(function () { document.documentElement.dataset.figures = __figures.length; },
         function (e) { __note(e); });"""

_STYLE = """body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
pre { background: #f5f5f5; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
.figure { margin: 1.5em 0; }"""


def command_line(script: str, argv: list[str] | None) -> str:
    """The command a user typed: `scripts/<script> ARGS` (argv: the arguments given to main,
    or None for the process's own)."""
    return f"scripts/{script} " + " ".join(shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))


def plotly_js() -> str:
    from plotly.offline import get_plotlyjs
    return get_plotlyjs()


def metrics_table(metrics: dict) -> str:
    """Per vessel: the formation error's and the tracking error's scores (metrics.json)."""
    cols = [("formation_settling_time_s", "formation settling [s]"),
            ("formation_steady_rms_error_m", "formation steady RMS [m]"),
            ("formation_steady_max_error_m", "formation steady max [m]"),
            ("formation_final_error_m", "formation final [m]"),
            ("settling_time_s", "tracking settling [s]"), ("steady_rms_error_m", "tracking steady RMS [m]")]
    rows = []
    for name, v in metrics.get("vessels", {}).items():
        cells = "".join(f"<td>{_cell(v.get(key))}</td>" for key, _ in cols)
        rows.append(f"<tr><td>{html.escape(name)} ({html.escape(str(v.get('role', '')))})</td>{cells}</tr>")
    head = "".join(f"<th>{html.escape(label)}</th>" for _, label in cols)
    return f"<table><tr><th>vessel</th>{head}</tr>{''.join(rows)}</table>"


def summary_list(items: dict) -> str:
    """A two-column table of (label: value)."""
    rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{_cell(v)}</td></tr>" for k, v in items.items())
    return f"<table>{rows}</table>"


def _cell(v) -> str:
    if v is None:
        return "never"
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def write_report(path: Path, title: str, tables: list[tuple[str, str]], figures: list[dict], scenario_text: str,
                 command: str) -> Path:
    """The page: title, the command, tables [(heading, HTML table)], the figures, the scenario."""
    parts = [f"<h1>{html.escape(title)}</h1>", "<h2>Command</h2>", f"<pre>{html.escape(command)}</pre>"]
    for heading, table in tables:
        parts += [f"<h2>{html.escape(heading)}</h2>", table]
    parts += ["<h2>Figures</h2>"] + [f'<div class="figure" id="figure-{i}"></div>' for i in range(len(figures))]
    parts += ["<h2>Scenario</h2>", f"<pre>{html.escape(scenario_text)}</pre>"]
    data = json.dumps(figures, allow_nan=False).replace("</", "<\\/")
    page = (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n<title>{html.escape(title)}</title>\n'
            f"<style>{_STYLE}</style>\n<script>{_WATCH}</script>\n<script>{plotly_js()}</script>\n</head>\n<body>\n"
            + "\n".join(parts)
            + f'\n<script type="application/json" id="figures">{data}</script>\n<script>{_DRAW}</script>\n'
            "</body>\n</html>\n")
    path = Path(path)
    path.write_text(page, encoding="utf-8")
    return path


def run_report(path: Path, title: str, tr: Traces, metrics: dict, scenario_text: str, command: str) -> Path:
    """The page of one run (bag or headless)."""
    return write_report(path, title, [("Metrics", metrics_table(metrics))], run_figures(tr), scenario_text, command)
