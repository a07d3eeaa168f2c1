"""`scripts/formations.sh [--runs N] [--condition C] [--followers 5 10 20] [--shapes v line]
[--paths circle wide] [--spacing M] [--duration S] [--robust SUFFIX] [--base-leader]
[--with KEY=VALUE] [--workers W] [--out DIR]`: the robust configuration on larger
formations (docs/robust.md's targets; `--with`: one of its controller options or gains set
otherwise).

For each path, shape and size it generates the formation (generate.py: one leader, N
followers in a V or line abreast, `--spacing` between neighbouring slots) from a robust
configuration of case 1 (scenarios/circle_parallel_robust_rtk.yaml, tuned on RTK sensing, or
`--robust _robust`: circle_parallel_robust.yaml; its controller, and its leader's and first
follower's gains and limits), the leader with gentler guidance gains and a stiffer approach
(FORMATION_LEADER_GAINS, FORMATION_LEADER_OPTIONS below, on the wide circle also
FORMATION_WIDE_LEADER_OPTIONS, a gentler integral; `--base-leader`: the file's own),
every vessel with a quieter sway estimate (FORMATION_SWAY, with `--base-leader` too):
  circle  case 1's path (radius 20 m at 0.05 rad/s), the robust file itself;
  wide    scenarios/wide_circle.yaml's path (radius 100 m at 0.005 rad/s), its start and
          duration, with the robust file's controller options, sensors, gains and limits.
Then N Monte Carlo runs of each (seeds 0 .. N-1) in `--condition` (montecarlo.CONDITIONS,
default rtk): the converged share, the steady formation RMS median and 90th percentile, and
the settling time's 90th percentile; and the floor the leader's heading bias alone puts under
that RMS (heading_bias_floor).  A formation is feasible when every slot's speed
along the path (eq. 6 on the reference path's pose) stays within the top speed the surge
limit gives each follower (tau_u_max = d11 u + d11_abs u^2, calm water); an infeasible one
is not run ("where feasible" in the targets) and its row says what it needs.  A feasible
one's row also gives the least headroom over its runs (drawn_headroom: a follower's top speed
on the plant the run draws, less its slot's speed), the rate at which its tightest follower
closes a lag.  Prints the table as Markdown and writes DIR/formations.json and the
generated scenarios to DIR/scenarios/.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

from usv_sim.core.model import VesselParams
from usv_sim.core.scenario import Scenario, VesselSpec
from usv_sim.core.world import plant_parts

from .cli import caller_path, out_folder
from .core.formation import make_path
from .generate import generate
from .levers import ROBUST_SUFFIXES, fmt, mc_summary, parse_with, with_controller
from .montecarlo import CONDITIONS, merged, run_seeds
from .scenario import ScenarioError, parse_scenario, read_scenario_data

SCENARIOS = Path(__file__).resolve().parents[4] / "scenarios"


# The leader of a generated formation: gentler guidance than case 1's file gives it (eq. (18):
# near its path, k / sqrt(C) = 3 / sqrt(800) = 0.11 1/s against that file's 0.47 and 0.35 1/s
# for k1 and k2), so its heading swings less with its sensors' noise; a slot L metres from the
# leader moves by L times that swing, which the outer followers cannot follow (docs/robust.md,
# "Larger formations").  Gains that gentle close its start error slowly, so it approaches
# with them 4 times stiffer, easing to them over its first 30 s (dssmc.py's approach; the
# soft start's smoothstep).  `--base-leader` keeps the robust file's own leader, without either.
# lambda2 = 60 (the file's 30.1): a stiffer sway surface (eq. 25), meant to hold the leader's
# heading closer against the yaw disturbance's 0.5 rad/s swing, which moves every slot by L
# times it (the intent; docs/robust.md measures the effect).
FORMATION_LEADER_GAINS = {"k1": 3.0, "k2": 3.0, "C": 800.0, "lambda2": 60.0}
FORMATION_LEADER_OPTIONS = {"leader_approach_gain": 4.0, "leader_approach_s": 30.0}
# On the wide circle that leader's integral of its path error (dssmc.py's position_integral,
# given to the leader only) at 0.005 1/s^2 instead of the file's 0.045.  Near the path, eq. (18)
# with the integral makes its error follow e'' + k_p e' + k_i e = 0, k_p = k / sqrt(C) (W about
# sqrt(C)): the file's leader has
# k_p = 0.35 1/s (k2), a damping ratio k_p / (2 sqrt(k_i)) of 0.82; the gentler guidance
# above, k_p = 0.11 1/s, would leave 0.25, a resonance near 0.03 Hz (that its sensors' noise
# excites it is inferred, not measured term by term; docs/robust.md measures what the setting
# does) and every slot feels L times a heading swing.  0.005 gives it 0.75 again.  On
# case 1's circle (1 m/s in a 20 m turn) the file's integral holds the formations closer, and
# it keeps it (docs/robust.md, "Larger formations").
FORMATION_WIDE_LEADER_OPTIONS = {"leader_position_integral": 0.005}
# Every vessel of a generated formation, leader included (`--base-leader` too): the sway
# element of two controller vectors, the file's others kept.  The observer's sway channel
# (eq. 9-11, its estimate in v'_f) at 0.03 1/s instead of 0.15, and the EKF's sway
# acceleration noise at 0.005 m/s^2/sqrt(Hz) instead of 0.02 (its model carries v between
# samples): less noise in the sway estimate that the yaw law turns into heading swings
# (docs/robust.md, "Larger formations").  Case 1's sway disturbance varies at 0.01 rad/s, and
# a current or wind turns with the path, on the wide circle at 0.005 rad/s: both inside 0.03.
FORMATION_SWAY = {"observer_bandwidth": 0.03, "estimator_accel_noise": 0.005}


def robust_file(suffix: str) -> Path:
    return SCENARIOS / f"circle_parallel{suffix}.yaml"


def robust_on_wide(robust: dict, wide: dict) -> dict:
    """wide_circle.yaml's path, start and duration with the robust file's controller, sensors
    and its leader's and followers' gains and limits (its first follower's for every follower)."""
    out = json.loads(json.dumps(wide))
    out["name"] = "wide_circle_robust"
    out["controller"] = {**wide.get("controller", {}), **robust.get("controller", {})}
    if "sensors" in robust:                        # a file tuned on sensors runs with them
        out["sensors"] = robust["sensors"]
    for v in out["vessels"]:
        src = robust["vessels"][0] if v["role"] == "leader" else robust["vessels"][1]
        v["gains"], v["limits"] = dict(src["gains"]), dict(src["limits"])
    return out


def formation_sway(controller: dict) -> list:
    """FORMATION_SWAY as --with pairs: each vector of the robust file's parsed controller (its
    own, or the default the parser gives) with its sway element (index 1) replaced."""
    out = []
    for key, sway in FORMATION_SWAY.items():
        vector = [float(x) for x in controller[key]]
        vector[1] = sway
        out.append((key, vector))
    return out


def with_all(data: dict, pairs: list) -> dict:
    """Scenario data with every (key, value) of `pairs` set in order (levers.with_controller)."""
    for key, value in pairs:
        data = with_controller(data, key, value)
    return data


def hull_top_speed(model: VesselParams, tau_u_max: float) -> float:
    """The steady surge speed of full thrust in calm water [m/s]: tau_u_max = d11 u + d11_abs u^2
    (eq. 2's damping)."""
    if model.d11_abs == 0.0:
        return tau_u_max / model.d11
    return (-model.d11 + math.sqrt(model.d11 ** 2 + 4.0 * model.d11_abs * tau_u_max)) / (2.0 * model.d11_abs)


def top_speed(scenario: Scenario, vessel: VesselSpec) -> float:
    """hull_top_speed of the vessel on the nominal model."""
    return hull_top_speed(scenario.model, vessel.limits.tau_u_max)


def drawn_headroom(scenario: Scenario, seeds: list[int], need: np.ndarray) -> list[float]:
    """Per seed, the least over the followers of the top speed of its plant as that seed draws
    it (plant_error scales its damping; world.plant_parts) less its slot's speed `need` [m/s]:
    the rate at which, at full thrust, the follower with the least to spare closes a lag."""
    out = []
    for seed in seeds:
        params = plant_parts(dataclasses.replace(scenario, seed=int(seed))).params[1:]
        top = np.array([hull_top_speed(p, f.limits.tau_u_max) for p, f in zip(params, scenario.followers)])
        out.append(float((top - need).min()))
    return out


def slot_speeds(scenario: Scenario, samples: int = 400) -> np.ndarray:
    """Each follower's largest speed [m/s] along the path if it sat on its slot (eq. 6 with the
    reference's pose: heading along its velocity, turning at psi' = (x' y'' - y' x'') / |v|^2)."""
    path = make_path(scenario.reference)
    off = np.array([f.offset for f in scenario.followers])              # (F, 2) L_x, L_y
    best = np.zeros(len(off))
    for t in np.linspace(0.0, scenario.duration, samples):
        r = path.at(float(t))
        v2 = r.x_dot ** 2 + r.y_dot ** 2
        if v2 < 1e-12:
            continue
        psi = math.atan2(r.y_dot, r.x_dot)
        psi_dot = (r.x_dot * r.y_ddot - r.y_dot * r.x_ddot) / v2
        c, s = math.cos(psi), math.sin(psi)
        vx = r.x_dot + psi_dot * (-off[:, 0] * s - off[:, 1] * c)
        vy = r.y_dot + psi_dot * (off[:, 0] * c - off[:, 1] * s)
        best = np.maximum(best, np.hypot(vx, vy))
    return best


# |b| for b ~ N(0, s^2) is below 0.6745 s in half the draws and below 1.6449 s in 90 % of them
HALF_NORMAL_MEDIAN, HALF_NORMAL_P90 = 0.6745, 1.6449


def heading_bias_floor(scenario: Scenario) -> tuple[float, float]:
    """The steady formation RMS [m] that the leader's heading bias alone leaves, at the median
    and the 90th percentile of the runs.  A follower's slot turns with the leader's heading
    (eq. 6), and the leader's dual-antenna heading carries a constant bias b ~ N(0, bias_std^2)
    (sensors.py) that no estimator can tell from the heading itself; the followers steer on
    slots turned by b, so the farthest one, L_max from the leader, sits about L_max |b| off its
    true slot on average, and the formation RMS (the worst vessel's) can hardly be less (its
    own errors add to that mean, not cancel it, but for its GNSS bias).  0 with exact state."""
    if scenario.sensors.ideal:
        return 0.0, 0.0
    reach = max(math.hypot(*f.offset) for f in scenario.followers) * scenario.sensors.heading.bias_std
    return HALF_NORMAL_MEDIAN * reach, HALF_NORMAL_P90 * reach


def formation_row(data: dict, source: str, runs: int, condition: str, workers: int) -> dict:
    sensed = merged(data, CONDITIONS[condition])     # the condition changes the sensors, not path or hull
    s = parse_scenario(sensed, source)
    need = slot_speeds(s)
    top = np.array([top_speed(s, f) for f in s.followers])
    floor = heading_bias_floor(s)
    row = {"vessels": len(s.vessels), "slot_speed_max_mps": float(need.max()),
           "top_speed_mps": float(top.min()), "feasible": bool((need <= top).all()),
           "bias_floor_median_m": floor[0], "bias_floor_p90_m": floor[1]}
    if not row["feasible"]:
        return row
    seeds = list(range(runs))
    headroom = drawn_headroom(s, seeds, need)
    results, _ = run_seeds(sensed, source, seeds, None, workers)
    return {**row, "headroom_min_mps": min(headroom), "headroom_by_seed_mps": headroom,
            **mc_summary(results, s.band_m)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="formations", description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--condition", choices=list(CONDITIONS), default="rtk")
    ap.add_argument("--followers", type=int, nargs="+", default=[5, 10, 20])
    ap.add_argument("--shapes", nargs="+", choices=("v", "line"), default=["v", "line"])
    ap.add_argument("--paths", nargs="+", choices=("circle", "wide"), default=["circle", "wide"])
    ap.add_argument("--spacing", type=float, default=5.0, help="between neighbouring slots [m] (default 5, case 1's L)")
    ap.add_argument("--duration", type=float, default=None, help="each run's duration [s] (default: the path's)")
    ap.add_argument("--robust", choices=ROBUST_SUFFIXES, default="_robust_rtk",
                    help="case 1's robust file: circle_parallel_robust_rtk.yaml (default) or circle_parallel_robust.yaml")
    ap.add_argument("--base-leader", action="store_true",
                    help="the leader with the robust file's gains and options (default: FORMATION_LEADER_GAINS, "
                         "gentler guidance, FORMATION_LEADER_OPTIONS, a stiffer approach, and on the wide circle "
                         "FORMATION_WIDE_LEADER_OPTIONS, a gentler integral; FORMATION_SWAY applies either way)")
    ap.add_argument("--with", dest="tried", action="append", default=[], metavar="KEY=VALUE",
                    help="the robust file with controller.KEY set to VALUE (YAML), or a gain: gains.NAME (every "
                         "vessel's), leader.gains.NAME, followers.gains.NAME; after the formation leader's gains; "
                         "repeatable")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/formations")
    args = ap.parse_args(argv)
    if not 1 <= args.runs <= 100_000:
        print(f"error: --runs must be in 1..100000, got {args.runs}", file=sys.stderr)
        return 2
    if not all(1 <= n <= 500 for n in args.followers) or not 0.5 <= args.spacing <= 1e4:
        print("error: --followers must be in 1..500 and --spacing in [0.5, 10000] m", file=sys.stderr)
        return 2
    source = robust_file(args.robust)
    tried = parse_with(args.tried, [source])
    if tried is None:
        return 2
    out = out_folder(caller_path(args.out))
    if out is None:
        return 2
    (out / "scenarios").mkdir(exist_ok=True)
    robust = read_scenario_data(source)
    leader = [] if args.base_leader else ([(f"leader.gains.{k}", v) for k, v in FORMATION_LEADER_GAINS.items()]
                                          + list(FORMATION_LEADER_OPTIONS.items()))
    wide_leader = [] if args.base_leader else list(FORMATION_WIDE_LEADER_OPTIONS.items())
    sway = formation_sway(parse_scenario(robust, str(source)).controller)
    formation = with_all(robust, sway + leader)           # every path's settings; --with comes last
    bases = {"circle": out / "scenarios" / f"{source.stem}_formation.yaml"}
    bases["circle"].write_text(yaml.safe_dump(with_all(formation, tried), sort_keys=False))
    if "wide" in args.paths:
        wide = robust_on_wide(formation, read_scenario_data(SCENARIOS / "wide_circle.yaml"))
        bases["wide"] = out / "scenarios" / "wide_circle_robust.yaml"
        bases["wide"].write_text(yaml.safe_dump(with_all(wide, wide_leader + tried), sort_keys=False))
    lines = ["| path | shape | followers | slot speed max / top speed [m/s] | least drawn headroom [m/s] | "
             "heading-bias floor median / p90 [m] | MC converged | MC RMS median [m] | MC RMS p90 [m] | "
             "MC settle p90 [s] |", "|" + "---|" * 10]
    print("\n".join(lines), flush=True)
    table = []
    for path in args.paths:
        for shape in args.shapes:
            for n in args.followers:
                name = f"{path}_{shape}{n}"
                try:
                    data = generate(bases[path], n, shape, args.spacing)
                    if args.duration is not None:
                        data["duration"] = args.duration
                    (out / "scenarios" / f"{name}.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
                    r = formation_row(data, name, args.runs, args.condition, args.workers)
                except ScenarioError as exc:           # a --duration the scenario refuses, say
                    print(f"error: {exc}", file=sys.stderr)
                    return 2
                table.append({"path": path, "shape": shape, "followers": n, **r})
                speeds = f"{r['slot_speed_max_mps']:.2f} / {r['top_speed_mps']:.2f}"
                floor = f"{r['bias_floor_median_m']:.4f} / {r['bias_floor_p90_m']:.4f}"
                if not r["feasible"]:
                    lines.append(f"| {path} | {shape} | {n} | {speeds} | | {floor} | infeasible: not run | | | |")
                else:
                    lines.append(f"| {path} | {shape} | {n} | {speeds} | {r['headroom_min_mps']:.2f} | {floor} | "
                                 f"{r['converged'] * 100:.1f} % | "
                                 f"{fmt(r['rms_median_m'], '.4f', 'diverged')} | {fmt(r['rms_p90_m'], '.4f', 'diverged')} | "
                                 f"{fmt(r['settle_p90_s'], '.1f', 'never')} |")
                print(lines[-1], flush=True)
    finite = lambda v: None if isinstance(v, float) and not np.isfinite(v) else v     # noqa: E731  (JSON: null)
    (out / "formations.json").write_text(json.dumps(
        {"runs": args.runs, "condition": args.condition, "robust": args.robust, "spacing_m": args.spacing,
         "leader_gains": {} if args.base_leader else FORMATION_LEADER_GAINS,
         "leader_options": {} if args.base_leader else FORMATION_LEADER_OPTIONS,
         "wide_leader_options": dict(wide_leader), "sway": dict(sway),
         "with": dict(tried),
         "table": [{k: finite(v) for k, v in row.items()} for row in table]}, indent=2) + "\n")
    print(f"\n{args.runs} Monte Carlo runs per row, condition {args.condition}; wrote {out}/formations.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
