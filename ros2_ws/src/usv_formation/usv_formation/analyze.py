"""`analyze BAG.mcap [--compare OTHER.mcap] [--out DIR] [--no-figures] [--html]`: metrics and
figures from a bag.

Reads a recorded run without a live ROS graph and
  * recomputes metrics.json from the true state and the applied commands
    (`/simulator/truth`), the desired points (`desired_pose`) and the missed
    steps (`/simulator/missed`), with the same accumulator the live run used, so the
    numbers equal the live run's;
  * draws the paper's figures as PNG: trajectories (Fig. 2/7), states against
    desired (Fig. 3/8), observer estimate against true disturbance (Fig. 4/9),
    surge force and yaw moment (Fig. 5/10) and, with --compare, the position error
    of the two runs (Fig. 6/11; e.g. with and without LVTD); with sensors, the
    estimate's and the GNSS fixes' errors against the truth (`odom/filtered`,
    `gnss/fix`: sensing.png);
  * with --html, writes DIR/report.html: the metrics, the same figures as zoomable plots,
    the scenario file the bag carries and the command that recorded it (report.py).
A truncated or damaged bag, or the bag of a run that stopped early (Ctrl-C), is analyzed
as far as it goes, with a warning and exit code 4.
A split bag (`run_scenario.sh --split-bag`) is given by the name it was recorded as,
DIR/<scenario>.mcap; its pieces <scenario>_0.mcap, _1.mcap ... are read in order.
Exit: 0 done, 2 not a readable bag, 4 analyzed with parts missing.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usv_sim.core.metrics import MetricsAccumulator, formation_errors, summary_table, write_metrics
from usv_transport.frames import geodetic_to_enu
from usv_transport.messages import (FLEET_COMMAND_TOPIC, FLEET_TERMS_TOPIC, TRUTH_TOPIC, fleet_commands_of,
                                    fleet_terms_of, truth_of)

from .bag.reader import BagContents, BagError, read_bag
from .cli import out_folder


D_HAT = ("d_hat_u", "d_hat_v", "d_hat_r")     # the observer's estimate in control_terms
VIRTUAL = ("alpha_u", "alpha_v")               # the virtual (desired) surge and sway velocities, eq. (18)


@dataclass
class Run:
    """A bag turned into per-step arrays (step k on the rows, vessels on the columns)."""

    info: dict
    bag: BagContents
    t: np.ndarray            # (K,) [s]
    state: np.ndarray        # (K, n, 6) true state
    desired: np.ndarray      # (K, n, 2)
    tau: np.ndarray          # (K, n, 2) applied
    d_true: np.ndarray       # (K, n, 3)
    d_hat: np.ndarray        # (K, n, 3)
    missed: np.ndarray       # (K, n) bool
    virtual: np.ndarray      # (K, n, 2) alpha_u, alpha_v
    estimate: np.ndarray     # (K, n, 6) odom/filtered (NaN: none recorded)
    fixes: np.ndarray        # (K, n, 2) gnss/fix in the world frame, at the step measured (NaN: none)

    @property
    def names(self) -> list[str]:
        return [v[0] for v in self.info["vessels"]]


def load_run(path) -> Run:
    bag = read_bag(path)
    if "usv_formation" not in bag.metadata:
        raise BagError(f"{path}: no 'usv_formation' metadata record: not recorded by this project's recorder")
    info = {k: json.loads(v) for k, v in bag.metadata["usv_formation"].items()}
    dt_ns = int(round(info["control_period_s"] * 1e9))
    names = [v[0] for v in info["vessels"]]
    n = len(names)

    def steps(topic):
        return [(int((lt + dt_ns // 2) // dt_ns), m) for lt, m in bag.decoded(topic)] if topic in bag.topics else []

    truth = []
    for lt, data in bag.messages.get(TRUTH_TOPIC, ()):
        try:
            truth.append(((lt + dt_ns // 2) // dt_ns, *truth_of(data, names)[1:]))
        except ValueError as exc:
            raise BagError(f"{path}: {exc}") from None
    K = max((k for k, *_ in truth), default=-1) + 1
    if K <= 0:
        raise BagError(f"{path}: no {TRUTH_TOPIC} messages: nothing to analyze")
    state = np.full((K, n, 6), np.nan)
    desired = np.full((K, n, 2), np.nan)
    tau = np.zeros((K, n, 2))
    d_true = np.full((K, n, 3), np.nan)
    d_hat = np.full((K, n, 3), np.nan)
    virtual = np.full((K, n, 2), np.nan)
    missed = np.zeros((K, n), bool)
    for k, x, d, applied in truth:
        state[k], d_true[k], tau[k] = x, d, applied
    for i, nm in enumerate(names):
        for k, m in steps(f"/{nm}/desired_pose"):
            if k < K:
                desired[k, i] = (m.pose.position.x, m.pose.position.y)
        for k, m in steps(f"/{nm}/control_terms"):
            if k < K and D_HAT[-1] in m.name:
                d_hat[k, i] = [m.position[m.name.index(name)] for name in D_HAT]
                virtual[k, i] = [m.position[m.name.index(name)] for name in VIRTUAL]
    _fleet_rows(bag, K, n, desired, d_hat, virtual)
    estimate = np.full((K, n, 6), np.nan)
    fixes = np.full((K, n, 2), np.nan)
    datum = info.get("datum")
    for i, nm in enumerate(names):
        for k, m in steps(f"/{nm}/odom/filtered"):
            if k < K:
                q = m.pose.pose.orientation
                estimate[k, i] = (m.pose.pose.position.x, m.pose.pose.position.y, 2.0 * np.arctan2(q.z, q.w),
                                  m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z)
        for k, m in (steps(f"/{nm}/gnss/fix") if datum else ()):
            if k < K and m.status.status >= 0:
                fixes[k, i] = geodetic_to_enu(m.latitude, m.longitude, tuple(datum))
    if "/simulator/missed" in bag.topics:
        for _, m in bag.decoded("/simulator/missed"):
            k, idx = m.data[0], list(m.data[1:])
            if k < K:
                missed[k, idx] = True
    state[:, :, 2] = np.unwrap(state[:, :, 2], axis=0) if np.isfinite(state[:, :, 2]).all() else state[:, :, 2]
    return Run(info, bag, np.arange(K) * info["control_period_s"], state, desired, tau, d_true, d_hat, missed,
               virtual, estimate, fixes)


def _fleet_rows(bag: BagContents, K: int, n: int, desired, d_hat, virtual) -> None:
    """A fleet node's vessels: desired points from /fleet/cmd (NaN: none that step), the
    observer and virtual velocities from /fleet/terms; filled in place."""
    from .core.dssmc import TERM_NAMES
    for _, data in bag.messages.get(FLEET_COMMAND_TOPIC, ()):
        k, idx, _, xy = fleet_commands_of(data, n)
        if k < K:
            desired[k, idx] = xy
    col = [TERM_NAMES.index(name) for name in D_HAT + VIRTUAL]
    for _, data in bag.messages.get(FLEET_TERMS_TOPIC, ()):
        k, idx, terms = fleet_terms_of(data, TERM_NAMES)
        if k < K:
            d_hat[k, idx] = terms[:, col[:3]]
            virtual[k, idx] = terms[:, col[3:]]


def held_desired(run: Run) -> np.ndarray:
    """(K, n, 2): the desired points, holding the last one where a step has none (as the
    simulator does)."""
    desired = run.desired.copy()
    for k in range(1, len(desired)):
        gap = np.isnan(desired[k, :, 0])
        desired[k, gap] = desired[k - 1, gap]
    return desired


def position_error(run: Run) -> np.ndarray:
    """(K, n): distance to the desired point, holding the last one where a step has none."""
    desired = held_desired(run)
    return np.hypot(run.state[:, :, 0] - desired[:, :, 0], run.state[:, :, 1] - desired[:, :, 1])


def formation_error(run: Run) -> np.ndarray:
    """(K, n): the formation error, each vessel against its slot by eq. (6) from the leader's
    true pose.  A bag without the slots in its run info (recorded before they were kept)
    gives the tracking error instead."""
    offsets = run.info.get("offsets")
    return formation_errors(run.state, np.array(offsets), held_desired(run)[:, 0]) if offsets else position_error(run)


def metrics_of(run: Run) -> dict:
    """metrics.json of the run, as the live simulator computed it."""
    acc = MetricsAccumulator(run.names, [v[1] for v in run.info["vessels"]], run.info["control_period_s"],
                             run.info["band_m"])
    err, form = position_error(run), formation_error(run)
    for k in range(len(run.t)):
        acc.add(err[k], run.tau[k], run.missed[k], formation_err=form[k])
    return acc.result(run.info["scenario"], run.info["lvtd"])


def figures(run: Run, out: Path, other: Run | None = None) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    label = f"{run.info['scenario']} (LVTD {'on' if run.info['lvtd'] else 'off'})"

    def save(fig, name):
        fig.tight_layout()
        p = out / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

    # Fig. 2/7: trajectories
    fig, ax = plt.subplots(figsize=(7, 6))
    for i, nm in enumerate(run.names):
        line, = ax.plot(run.state[:, i, 0], run.state[:, i, 1], label=f"{nm}")
        ax.plot(run.desired[:, i, 0], run.desired[:, i, 1], "--", color=line.get_color(), lw=0.8,
                label=f"{nm} desired")
        ax.plot(run.state[0, i, 0], run.state[0, i, 1], "o", color=line.get_color())
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"Formation trajectories: {label}")
    ax.legend(fontsize=7)
    save(fig, "trajectories.png")

    # Fig. 3/8: states against desired
    fig, axes = plt.subplots(3, 2, figsize=(11, 8), sharex=True)
    units = [("x", "m"), ("y", "m"), ("psi", "rad"), ("u", "m/s"), ("v", "m/s"), ("r", "rad/s")]
    for j, (ax, (q, u)) in enumerate(zip(axes.T.flat, units)):
        for i, nm in enumerate(run.names):
            line, = ax.plot(run.t, run.state[:, i, j], lw=1, label=nm)
            if j < 2:
                ax.plot(run.t, run.desired[:, i, j], "--", lw=0.8, color=line.get_color())
            elif j in (3, 4):               # u, v against the virtual velocities alpha_u, alpha_v
                ax.plot(run.t, run.virtual[:, i, j - 3], "--", lw=0.8, color=line.get_color())
        ax.set_ylabel(f"{q} [{u}]")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"States (solid), desired position and virtual velocities alpha_u, alpha_v of eq. (18) "
                 f"(dashed; the law sets no desired psi or r): {label}", fontsize=9)
    save(fig, "states.png")

    # Fig. 4/9: observer
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for j, (ax, (q, u)) in enumerate(zip(axes, [("d_u", "N"), ("d_v", "N"), ("d_r", "N m")])):
        ax.plot(run.t, run.d_true[:, 0, j], "k", lw=1.5, label="true")
        for i, nm in enumerate(run.names):
            ax.plot(run.t, run.d_hat[:, i, j], lw=0.8, label=f"{nm} estimate")
        ax.set_ylabel(f"{q} [{u}]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Disturbance observer, eq. (9): {label}")
    save(fig, "disturbance_observer.png")

    # Fig. 5/10: commands
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for j, (ax, (q, u)) in enumerate(zip(axes, [("tau_u", "N"), ("tau_r", "N m")])):
        for i, nm in enumerate(run.names):
            ax.plot(run.t, run.tau[:, i, j], lw=0.8, label=nm)
        ax.set_ylabel(f"{q} [{u}]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Surge force and yaw moment: {label}")
    save(fig, "commands.png")

    def per_vessel(draw, ylabel: str, title: str, name: str) -> None:
        """One log-scale panel per vessel: draw(ax, i, vessel name) plots into it."""
        fig, axes = plt.subplots(len(run.names), 1, figsize=(10, 2.4 * len(run.names)), sharex=True, squeeze=False)
        for i, (ax, nm) in enumerate(zip(axes[:, 0], run.names)):
            draw(ax, i, nm)
            ax.set_ylabel(ylabel.format(nm))
            ax.set_yscale("log")
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=7)
        axes[-1, 0].set_xlabel("t [s]")
        fig.suptitle(title)
        save(fig, name)

    # with sensors: the estimate and the fixes against the truth
    if np.isfinite(run.estimate[:, :, 0]).any():
        def sensing(ax, i, nm):
            has = np.isfinite(run.fixes[:, i, 0])
            ax.plot(run.t[has], np.linalg.norm(run.fixes[has, i] - run.state[has, i, :2], axis=1), ".", ms=2,
                    color="C3", label="GNSS fix error")
            est = np.isfinite(run.estimate[:, i, 0])              # (odom/filtered comes at its own rate)
            ax.plot(run.t[est], np.linalg.norm(run.estimate[est, i, :2] - run.state[est, i, :2], axis=1), lw=1,
                    color="C0", label="estimate error (odom/filtered)")
        per_vessel(sensing, "{} [m]", f"Position error of the estimate and of the raw fixes against the truth: {label}",
                   "sensing.png")

    # Fig. 6/11: position error comparison
    if other is not None:
        e1, e2 = position_error(run), position_error(other)
        olabel = f"LVTD {'on' if other.info['lvtd'] else 'off'}"

        def comparison(ax, i, nm):
            ax.plot(run.t, e1[:, i], lw=1, label=f"LVTD {'on' if run.info['lvtd'] else 'off'}")
            if nm in other.names:
                ax.plot(other.t, e2[:, other.names.index(nm)], lw=1, label=olabel)
            ax.axhline(run.info["band_m"], color="grey", ls=":", lw=0.8)
        per_vessel(comparison, "{} error [m]", f"Position error, eq. (7): {run.info['scenario']}",
                   "position_error_comparison.png")
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="analyze", description=__doc__.split("\n")[0])
    ap.add_argument("bag")
    ap.add_argument("--compare", default=None, help="a second bag (e.g. the same scenario without LVTD)")
    ap.add_argument("--out", default=None, help="output folder (default: <bag folder>/analysis)")
    ap.add_argument("--no-figures", action="store_true", help="write metrics.json only, no figures")
    ap.add_argument("--html", action="store_true", help="also write DIR/report.html (self-contained)")
    args = ap.parse_args(argv)
    try:
        run = load_run(args.bag)
        other = load_run(args.compare) if args.compare else None
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    incomplete = False
    for r, p in ((run, args.bag), (other, args.compare)):
        if r is not None and r.bag.problems:
            incomplete = True
            for problem in r.bag.problems:
                print(f"warning: {p}: {problem}", file=sys.stderr)
            print(f"warning: {p}: analyzing the {len(r.t)} steps that could be read", file=sys.stderr)
        planned = r.info.get("steps") if r is not None else None
        if r is not None and planned and len(r.t) < planned:
            incomplete = True
            h = r.info["control_period_s"]
            print(f"warning: {p}: the bag holds {len(r.t) * h:g} s of a {planned * h:g} s run: the run stopped "
                  "early, and the metrics are those of what was recorded", file=sys.stderr)
    out = out_folder(args.out or Path(args.bag).resolve().parent / "analysis")
    if out is None:
        return 2
    m = metrics_of(run)
    write_metrics(m, out / "metrics.json")
    print(summary_table(m))
    if other is not None:
        mo = metrics_of(other)
        write_metrics(mo, out / "metrics_compare.json")
        print()
        print(summary_table(mo))
    if not args.no_figures:
        for p in figures(run, out, other):
            print(f"wrote {p}")
    if args.html:
        print(f"wrote {html_report(run, m, args.bag, out / 'report.html', argv)}")
    return 4 if incomplete else 0


def html_report(run: Run, metrics: dict, bag_path, page: Path, argv) -> Path:
    """report.html of a bag: its run's command, then this analysis's."""
    from .report import command_line, run_report, traces_of_run
    command = f"{run.info.get('command') or '(not recorded)'}\n{command_line('analyze.sh', argv)}"
    name = run.info["scenario"]
    yaml_files = [d for n, d in run.bag.attachments.items() if n.endswith((".yaml", ".yml"))]
    scenario_text = yaml_files[0].decode(errors="replace") if yaml_files else "(the bag carries no scenario file)"
    return run_report(page, f"{name}: recorded run {Path(bag_path).name} (LVTD {'on' if run.info['lvtd'] else 'off'})",
                      traces_of_run(run), metrics, scenario_text, command)


if __name__ == "__main__":
    sys.exit(main())
