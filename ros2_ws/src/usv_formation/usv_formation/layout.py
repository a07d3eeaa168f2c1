"""`scripts/layout.sh SCENARIO.yaml [--out FILE]`: a Foxglove layout for a scenario's runs.

Built with foxglove-sdk's `foxglove.layouts` (the layout format's own classes, kept with
the app).  It reads only topics that a bag records and the live viewer serves alike
(viewer.SERVED), so the same layout shows `run_scenario.sh --view` live and the run's
bag opened in Foxglove:

  3D        /scene (visualization_msgs/MarkerArray in `map`), seen from above
  errors    x_e and y_e of every vessel (its control_terms, TERM_NAMES)
  commands  tau_u and tau_r of every vessel (cmd_wrench: force.x, torque.z)
  observer  the observer's surge, sway and yaw disturbance estimates (d_hat, eq. (9))
            against the true disturbance (/simulator/truth), per vessel
  table     /simulator/truth: every vessel's state, disturbance and applied wrench

A plot's line follows the message's header stamp (simulation time).  JointState values
are read by index: control_terms' TERM_NAMES, and truth's TRUTH_FIELDS per vessel.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")


def _series(path: str, label: str, colour: str, dashed: bool = False):
    from foxglove.layouts import PlotSeries
    return PlotSeries(value=path, label=label, color=colour, enabled=True, timestamp_method="headerStamp",
                      line_style="dashed" if dashed else "solid")


def _plot(title: str, series: list, y_label: str):
    from foxglove.layouts import PlotConfig, PlotPanel
    return PlotPanel(title=title, config=PlotConfig(paths=series, show_legend=True, legend_display="top",
                                                     x_axis_val="timestamp", y_axis_label=y_label))


def _camera(scenario) -> tuple[tuple[float, float, float], float]:
    """(target, distance): the centre of the leader's path and of the vessels' starts, and
    a distance that shows them all."""
    from .core.formation import make_path
    path = make_path(scenario.reference)
    ts = np.linspace(0.0, scenario.duration, 200)
    pts = np.array([[path.at(t).x, path.at(t).y] for t in ts]
                   + [list(v.initial[:2]) for v in scenario.vessels])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = np.round((lo + hi) / 2, 1)
    return (float(centre[0]), float(centre[1]), 0.0), float(round(max(20.0, 1.4 * (hi - lo).max())))


def build_layout(scenario):
    """The foxglove.layouts.Layout of a scenario's run."""
    from foxglove.layouts import (BaseRendererRosMarkerTopicSettings, Layout, SplitContainer, SplitItem,
                                  TableConfig, TablePanel, ThreeDeeCameraState, ThreeDeeConfig, ThreeDeePanel)
    from usv_transport.messages import TRUTH_FIELDS, TRUTH_TOPIC, SCENE_TOPIC

    from .core.dssmc import TERM_NAMES

    names = [v.name for v in scenario.vessels]
    colour = {n: COLOURS[i % len(COLOURS)] for i, n in enumerate(names)}
    term = {n: i for i, n in enumerate(TERM_NAMES)}
    truth = lambda i, field: f"{TRUTH_TOPIC}.position[{i * len(TRUTH_FIELDS) + TRUTH_FIELDS.index(field)}]"  # noqa: E731
    errors = [_series(f"/{n}/control_terms.position[{term[e]}]", f"{n} {e}", colour[n], dashed=e == "ye")
              for n in names for e in ("xe", "ye")]
    surge = [_series(f"/{n}/cmd_wrench.wrench.force.x", f"{n} tau_u", colour[n]) for n in names]
    yaw = [_series(f"/{n}/cmd_wrench.wrench.torque.z", f"{n} tau_r", colour[n]) for n in names]
    observer = []
    for axis in ("u", "v", "r"):
        observer.append(_plot(f"observer d_hat_{axis} (solid) and true d_{axis} (dashed)",
                              [s for i, n in enumerate(names) for s in (
                                  _series(f"/{n}/control_terms.position[{term['d_hat_' + axis]}]", f"{n} d_hat_{axis}", colour[n]),
                                  _series(truth(i, "d_" + axis), f"{n} d_{axis}", colour[n], dashed=True))],
                              "N m" if axis == "r" else "N"))
    target, distance = _camera(scenario)
    three_d = ThreeDeePanel(title=f"{scenario.name}: the formation (/scene)", config=ThreeDeeConfig(
        follow_tf="map", follow_mode="follow-none",
        topics={SCENE_TOPIC: BaseRendererRosMarkerTopicSettings(visible=True)},
        camera_state=ThreeDeeCameraState(target=target, distance=distance, perspective=False, phi=0.0,
                                         theta_offset=0.0)))
    table = TablePanel(title="formation state (/simulator/truth: name, position)",
                       config=TableConfig(topic_path=TRUTH_TOPIC))
    column = lambda panels: SplitContainer(direction="column", items=[SplitItem(content=p) for p in panels])  # noqa: E731
    return Layout(content=SplitContainer(direction="row", items=[
        SplitItem(proportion=1.2, content=column([three_d, table])),
        SplitItem(proportion=1.0, content=column([_plot("tracking errors x_e, y_e (dashed)", errors, "m"),
                                                  _plot("surge force tau_u", surge, "N"),
                                                  _plot("yaw moment tau_r", yaw, "N m")])),
        SplitItem(proportion=1.0, content=column(observer)),
    ]))


def layout_json(scenario) -> str:
    """The layout as Foxglove imports it (Layouts > Import from file), indented."""
    return json.dumps(json.loads(build_layout(scenario).to_json()), indent=2, sort_keys=True) + "\n"


USAGE = "usage: scripts/layout.sh SCENARIO.yaml [--out FILE]   (default: print the layout)"


def main(argv: list[str] | None = None) -> int:
    from .cli import caller_path
    from .scenario import ScenarioError, load_scenario
    args = sys.argv[1:] if argv is None else argv
    out = None
    if "--out" in args:
        i = args.index("--out")
        if i + 1 >= len(args):
            print(f"error: --out needs a file\n{USAGE}", file=sys.stderr)
            return 2
        out = caller_path(args[i + 1])
        args = args[:i] + args[i + 2:]
    if len(args) != 1 or args[0].startswith("-"):
        print(USAGE, file=sys.stderr)
        return 0 if args[:1] in (["-h"], ["--help"]) else 2
    try:
        scenario = load_scenario(caller_path(args[0]))
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = layout_json(scenario)
    if out is None:
        sys.stdout.write(text)
        return 0
    try:
        Path(out).write_text(text)
    except OSError as exc:
        print(f"error: --out {out}: {exc.strerror}", file=sys.stderr)
        return 2
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
