"""Scenario files: one YAML file describes one formation experiment.

The simulator, the leader and every follower read the same file.  This module owns
its frame (name, timing, seed, the reference path, the vessels and their slots) and
the plant's sections (model, plant error, initial spread, disturbance, noise, actuator
limits); the controller's sections (`controller`, `default_gains`, each vessel's
`gains`) are validated by the controller package (usv_formation.scenario), given here
as `controller_sections`.  Without it, as in the simulator node, they are kept as
read and not checked: the simulator does not use them.

Every problem raises one ScenarioError that names the file, the field and the bound
(strict_yaml.py).  See docs/scenarios.md for every field, its unit and its bounds.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from typing import Protocol

from .actuator import ActuatorLimits
from .disturbance import AxisDisturbance, DisturbanceSpec, Sinusoid
from .model import PARAM_NAMES, VesselParams
from .plant import MeasurementNoise
from .sensors import KINDS as SENSOR_KINDS
from .sensors import PACER, PRESETS, Sensor, SensorSuite
from .waves import MAX_STEEPNESS, Waves
from .wind import Wind
from .strict_yaml import Reader, ScenarioError, check_number, read_yaml  # noqa: F401 (ScenarioError: re-exported)


LIMIT_NAMES = ("tau_u_max", "tau_r_max", "dtau_u_max", "dtau_r_max")
STATE_KEYS = ("x", "y", "psi", "u", "v", "r")
NAME_RE = re.compile(r"^[a-z][a-z0-9_]{0,62}$")
MIN_SEPARATION_M = 0.5          # two formation slots must be at least this far apart
MAX_STEPS = 50_000_000          # duration / control_period


@dataclass(frozen=True)
class VesselSpec:
    name: str
    role: str                                   # "leader" | "follower"
    initial: tuple[float, ...]                  # [x, y, psi, u, v, r]
    gains: dict[str, float]
    limits: ActuatorLimits
    disturbance: DisturbanceSpec
    offset: tuple[float, float] | None = None   # (L_x, L_y) in the leader frame [m]; followers only


@dataclass(frozen=True)
class Scenario:
    name: str
    source: str
    duration: float                 # [s]
    control_period: float           # [s]
    plant_substeps: int
    seed: int
    lvtd: bool
    reference: dict[str, Any]       # leader path: {"type": ..., parameters}
    model: VesselParams             # nominal model (controllers)
    plant_error: dict[str, float]   # {"mass": f, "damping": f}: relative, uniform in [-f, f]
    random_phases: bool
    noise: MeasurementNoise
    initial_spread: dict[str, float]  # {"position": m, "heading": rad}: uniform +- added to each initial pose
    controller: dict[str, Any]      # observer_bandwidth, lvtd_rr, alpha_u_min, anti_windup, sway_estimate_in_vdot,
                                    # leader_yaw_accel_feedforward, ... (usv_formation core/config.py: every key)
    vessels: tuple[VesselSpec, ...]
    band_m: float = 0.2             # settling band for the metrics [m]
    current: tuple[float, float] = (0.0, 0.0)   # ocean current, world frame [m/s] (environment.current)
    wind: Wind = Wind()                          # environment.wind
    waves: Waves = Waves()                       # environment.waves
    sensors: SensorSuite = SensorSuite()         # sensors (default: ideal, the paper's exact state)
    link: dict[str, Any] = field(default_factory=dict)   # the leader-to-follower link (usv_formation.core.link)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.control_period))

    @property
    def offsets(self) -> list[tuple[float, float]]:
        """Every vessel's slot (L_x, L_y) in the leader's frame [m], the leader's (0, 0)."""
        return [v.offset or (0.0, 0.0) for v in self.vessels]

    @property
    def leader(self) -> VesselSpec:
        return self.vessels[0]

    @property
    def followers(self) -> tuple[VesselSpec, ...]:
        return self.vessels[1:]

    def vessel(self, name: str) -> VesselSpec:
        for v in self.vessels:
            if v.name == name:
                return v
        raise ScenarioError(f"{self.source}: no vessel named '{name}' (vessels: "
                            f"{', '.join(v.name for v in self.vessels)})")


# --- sections ---------------------------------------------------------------------

def _disturbance(rd: Reader) -> DisturbanceSpec:
    axes = {}
    for axis in ("surge", "sway", "yaw"):
        if not rd.has(axis):
            axes[axis] = AxisDisturbance()
            rd.raw(axis, None)
            continue
        ra = rd.child(axis)
        bias = ra.number("bias", 0.0, lo=-1e4, hi=1e4)
        terms_raw = ra.raw("terms", [])
        if not isinstance(terms_raw, list):
            ra.fail(ra.here("terms"), f"must be a list of {{amplitude, omega, phase}}, got {terms_raw!r}")
        terms = []
        for i, t in enumerate(terms_raw):
            rt = Reader(rd.source, t, ra.here(f"terms[{i}]"))
            terms.append(Sinusoid(rt.number("amplitude", lo=-1e4, hi=1e4),
                                  rt.number("omega", lo=0.0, hi=1e3),
                                  rt.number("phase", 0.0, lo=-1e3, hi=1e3)))
            rt.done()
        ra.done()
        axes[axis] = AxisDisturbance(bias, tuple(terms))
    rd.done()
    return DisturbanceSpec(**axes)


def _model(rm: Reader) -> VesselParams:
    rm.expect(PARAM_NAMES)
    default = VesselParams()
    values = {}
    for name in PARAM_NAMES:
        strict = name.startswith("m")
        values[name] = rm.number(name, getattr(default, name), lo=0.0, lo_strict=strict, hi=1e7)
    rm.done()
    return VesselParams(**values)


def _reference(rr: Reader) -> dict[str, Any]:
    kind = rr.string("type", choices=("circle", "line", "lemniscate", "waypoints"))
    ref: dict[str, Any] = {"type": kind}
    if kind == "circle":
        ref["radius"] = rr.number("radius", 20.0, lo=0.0, lo_strict=True, hi=1e5)
        ref["omega"] = rr.number("omega", 0.05, lo=-10.0, hi=10.0)
        ref["center"] = rr.vector("center", 2, [0.0, 0.0], lo=-1e6, hi=1e6)
        ref["phase"] = rr.number("phase", 0.0, lo=-1e3, hi=1e3)
    elif kind == "line":
        ref["velocity"] = rr.vector("velocity", 2, [0.5, 0.25], lo=-20.0, hi=20.0)
        ref["start"] = rr.vector("start", 2, [0.0, 0.0], lo=-1e6, hi=1e6)
    elif kind == "lemniscate":
        ref["size"] = rr.number("size", 20.0, lo=0.0, lo_strict=True, hi=1e5)
        ref["omega"] = rr.number("omega", 0.04, lo=0.0, lo_strict=True, hi=10.0)
        ref["center"] = rr.vector("center", 2, [0.0, 0.0], lo=-1e6, hi=1e6)
    else:
        pts = rr.raw("points")
        if not isinstance(pts, list) or len(pts) < 2:
            rr.fail(rr.here("points"), f"must be a list of at least 2 [x, y] points, got {pts!r}")
        ref["points"] = []
        for i, pt in enumerate(pts):
            if not isinstance(pt, list) or len(pt) != 2:
                rr.fail(rr.here(f"points[{i}]"), f"must be [x, y], got {pt!r}")
            ref["points"].append([check_number(rr.source, rr.here(f"points[{i}][{j}]"), c, -1e6, 1e6)
                                  for j, c in enumerate(pt)])
        for i in range(1, len(ref["points"])):
            if ref["points"][i] == ref["points"][i - 1]:
                rr.fail(rr.here(f"points[{i}]"), "repeats the previous point (consecutive points must differ)")
        ref["speed"] = rr.number("speed", 0.5, lo=0.0, lo_strict=True, hi=20.0)
    rr.done()
    return ref


def _waves(rw: Reader) -> Waves:
    d = Waves()
    w = Waves(significant_height=rw.number("significant_height", 0.0, lo=0.0, hi=2.0),
              peak_period=rw.number("peak_period", d.peak_period, lo=0.3, hi=25.0),
              direction=rw.number("direction", 0.0, lo=-2 * math.pi, hi=2 * math.pi),
              gamma=rw.number("gamma", d.gamma, lo=1.0, hi=7.0),
              components=rw.integer("components", d.components, lo=1, hi=500),
              length=rw.number("length", d.length, lo=0.0, lo_strict=True, hi=1e3),
              beam=rw.number("beam", d.beam, lo=0.0, lo_strict=True, hi=1e3),
              draft=rw.number("draft", d.draft, lo=0.0, lo_strict=True, hi=1e2))
    steep = w.significant_height / w.peak_wavelength
    if steep > MAX_STEEPNESS:
        rw.fail(rw.here("significant_height"), f"{w.significant_height:g} m at peak_period {w.peak_period:g} s "
                f"is a steepness H_s / lambda_p of {steep:.3f}: breaking waves, outside the spectrum's "
                f"model (<= 1/7; a longer peak_period or a lower height)")
    rw.done()
    return w


SENSOR_BOUNDS = {               # field: (lo, hi), the units of sensors.Sensor
    "noise_std": (0.0, 100.0), "bias_std": (0.0, 100.0), "bias_walk": (0.0, 10.0),
    "dropout_probability": (0.0, 1.0), "outage_s": (0.0, 1e6)}


def _sensor(rs: Reader, base: Sensor, kind: str, dt: float, duration: float) -> Sensor:
    rs.expect(("rate", "latency", "bias_time_constant", "frame", *SENSOR_BOUNDS,
               *(("moving_base", "relative_noise_std") if kind == "gnss" else ())))
    vals = {f: rs.number(f, getattr(base, f), lo=lo, hi=hi) for f, (lo, hi) in SENSOR_BOUNDS.items()}
    if vals["dropout_probability"] >= 1.0:
        rs.fail(rs.here("dropout_probability"), f"must be in [0, 1), got {vals['dropout_probability']:g}")
    rate = rs.number("rate", base.rate, lo=0.0, lo_strict=True, hi=1.0 / dt)
    every = 1.0 / (rate * dt)
    if abs(every - round(every)) > 1e-6:
        rs.fail(rs.here("rate"), f"{rate:g} Hz must divide the control rate {1 / dt:g} Hz "
                                 f"(a sample every whole number of control periods)")
    latency = rs.number("latency", base.latency, lo=0.0, hi=duration)
    if abs(latency / dt - round(latency / dt)) > 1e-6:
        rs.fail(rs.here("latency"), f"{latency:g} s must be a whole number of control periods ({dt:g} s)")
    tc = rs.number("bias_time_constant", base.bias_time_constant, lo=0.0, lo_strict=True, hi=1e7)
    frame = rs.string("frame", base.frame, choices=("world", "body"))
    if kind == "gnss":
        vals["moving_base"] = rs.boolean("moving_base", base.moving_base)
        vals["relative_noise_std"] = rs.number("relative_noise_std", base.relative_noise_std, lo=0.0, hi=100.0)
    rs.done()
    return Sensor(rate=rate, latency=latency, bias_time_constant=tc, frame=frame, **vals)


def _sensors(top: Reader, dt: float, duration: float) -> SensorSuite:
    raw = top.raw("sensors", "ideal")
    if isinstance(raw, str):
        raw = {"preset": raw}
    if not isinstance(raw, dict):
        top.fail("sensors", f"must be a preset name ({', '.join(PRESETS)}) or a mapping, got {raw!r}")
    rs = Reader(top.source, raw, "sensors")
    preset = rs.string("preset", "ideal", choices=tuple(PRESETS))
    suite = PRESETS[preset]
    if preset == "ideal":
        for kind in (*SENSOR_KINDS, "datum"):
            if rs.has(kind):
                rs.fail(rs.here(kind), "the ideal preset has no sensors to set (choose preset: rtk or standalone)")
        rs.done()
        return suite
    parts = {}
    for kind in SENSOR_KINDS:
        if rs.has(kind):
            parts[kind] = _sensor(rs.child(kind), suite.sensor(kind), kind, dt, duration)
        else:
            parts[kind] = _sensor(Reader(top.source, {}, rs.here(kind)), suite.sensor(kind), kind, dt, duration)
    gyro = parts[PACER]
    if abs(gyro.rate * dt - 1.0) > 1e-9 or gyro.latency != 0.0:
        rs.fail(rs.here(PACER), f"rate must be the control rate ({1 / dt:g} Hz) and latency 0, got {gyro.rate:g} Hz "
                                f"and {gyro.latency:g} s: the gyro's samples open each controller's step (an "
                                "IMU's few milliseconds are below one control period)")
    datum = rs.vector("datum", 2, list(suite.datum), lo=-180.0, hi=180.0)
    if abs(datum[0]) > 85.0:
        rs.fail(rs.here("datum"), f"latitude must be in [-85, 85] deg (a local tangent plane), got {datum[0]:g}")
    rs.done()
    return SensorSuite(preset=preset, datum=datum, **parts)


def _link(rl: Reader, duration: float) -> dict[str, Any]:
    out = {"delay": rl.number("delay", 0.0, lo=0.0, hi=duration),
           "jitter": rl.number("jitter", 0.0, lo=0.0, hi=duration),
           "loss": rl.number("loss", 0.0, lo=0.0, hi=1.0),
           "timeout": rl.number("timeout", 1.0, lo=0.0, lo_strict=True, hi=3600.0)}
    if out["loss"] >= 1.0:
        rl.fail(rl.here("loss"), f"must be in [0, 1), got {out['loss']:g}")
    raw = rl.raw("outages", [])
    if not isinstance(raw, list):
        rl.fail(rl.here("outages"), f"must be a list of [start, duration] pairs [s], got {raw!r}")
    outages = []
    for i, o in enumerate(raw):
        where = rl.here(f"outages[{i}]")
        if not isinstance(o, list) or len(o) != 2:
            rl.fail(where, f"must be [start, duration] [s], got {o!r}")
        outages.append((check_number(rl.source, f"{where}[0]", o[0], 0.0, duration),
                        check_number(rl.source, f"{where}[1]", o[1], 0.0, duration, True)))
    out["outages"] = tuple(outages)
    rl.done()
    return out


class ControllerSections(Protocol):
    """The controller package's checks of its sections (usv_formation.core.config)."""

    def gains(self, rg: Reader, defaults: dict) -> dict[str, float]:
        """A vessel's `gains` mapping (missing keys from `defaults`), checked."""

    def default_gains(self, rg: Reader) -> None:
        """The file's `default_gains` mapping, checked (every key optional)."""

    def controller(self, rc: Reader, control_period: float) -> dict[str, Any]:
        """The `controller` mapping, checked, with its defaults filled in."""


class _Unchecked:
    """Without the controller package: its sections as read, not checked."""

    def gains(self, rg: Reader, defaults: dict) -> dict:
        return {**defaults, **rg.data}

    def default_gains(self, rg: Reader) -> None:
        pass

    def controller(self, rc: Reader, control_period: float) -> dict:
        return dict(rc.data)


def _limits(rl: Reader, defaults: dict[str, float]) -> ActuatorLimits:
    rl.expect(LIMIT_NAMES)
    values = [rl.number(n, defaults.get(n, ...), lo=0.0, lo_strict=True, hi=1e7) for n in LIMIT_NAMES]
    rl.done()
    return ActuatorLimits(*values)


def offset_from_polar(L: float, theta: float) -> tuple[float, float]:
    """(L, theta) -> (L_x, L_y) in the leader's body frame: L_x = -L cos(theta), L_y = L sin(theta).

    theta is measured from the leader's stern (convention: usv_formation.core.geometry).
    """
    return -L * math.cos(theta), L * math.sin(theta)


def _offset(ro: Reader) -> tuple[float, float]:
    polar, cart = ro.has("L") or ro.has("theta"), ro.has("L_x") or ro.has("L_y")
    if polar == cart:
        ro.fail(ro.path, "give either {L, theta} or {L_x, L_y}")
    if polar:
        L = ro.number("L", lo=0.0, lo_strict=True, hi=1e4)
        theta = ro.number("theta", lo=-2 * math.pi, hi=2 * math.pi)
        off = offset_from_polar(L, theta)
    else:
        off = (ro.number("L_x", lo=-1e4, hi=1e4), ro.number("L_y", lo=-1e4, hi=1e4))
    ro.done()
    return off


def _raw_mapping(top: Reader, key: str) -> dict:
    value = top.raw(key, {})
    if value is None:
        return {}
    if not isinstance(value, dict):
        top.fail(top.here(key), f"must be a mapping, got {type(value).__name__}")
    return value


def parse_scenario(data: Any, source: str, controller_sections: ControllerSections | None = None) -> Scenario:
    """Validate already-parsed YAML data; `source` names the file in messages."""
    sections = controller_sections or _Unchecked()
    top = Reader(source, data, "")
    name = top.string("name", pattern=re.compile(r"^[A-Za-z0-9_.-]{1,64}$"))
    duration = top.number("duration", lo=0.0, lo_strict=True, hi=1e7)
    dt = top.number("control_period", lo=0.0, lo_strict=True, hi=1.0)
    if duration / dt > MAX_STEPS:
        top.fail("duration", f"duration / control_period must be <= {MAX_STEPS}, got {duration / dt:.0f}")
    if duration < dt:
        top.fail("duration", f"must be >= control_period ({dt:g} s), got {duration:g}")
    substeps = top.integer("plant_substeps", 1, lo=1, hi=1000)
    seed = top.integer("seed", 0, lo=0, hi=2**63 - 1)
    lvtd = top.boolean("lvtd", True)
    band = top.number("band_m", 0.2, lo=0.0, lo_strict=True, hi=1e3)
    reference = _reference(top.child("reference"))
    model = _model(top.child("model", {}))

    rpe = top.child("plant_error", {})
    plant_error = {"mass": rpe.number("mass", 0.0, lo=0.0, hi=0.9),
                   "damping": rpe.number("damping", 0.0, lo=0.0, hi=0.9)}
    rpe.done()

    rsp = top.child("initial_spread", {})
    initial_spread = {"position": rsp.number("position", 0.0, lo=0.0, hi=1e3),
                      "heading": rsp.number("heading", 0.0, lo=0.0, hi=math.pi)}
    rsp.done()

    rn = top.child("noise", {})
    noise = MeasurementNoise(**{k: rn.number(k, 0.0, lo=0.0, hi=100.0)
                                for k in ("position", "heading", "surge", "sway", "yaw_rate")})
    rn.done()

    controller = sections.controller(top.child("controller", {}), dt)

    renv = top.child("environment", {})
    rc = renv.child("current", {})
    speed = rc.number("speed", 0.0, lo=0.0, hi=5.0)
    direction = rc.number("direction", 0.0, lo=-2 * math.pi, hi=2 * math.pi)
    rc.done()
    current = (speed * math.cos(direction), speed * math.sin(direction))
    rw = renv.child("wind", {})
    d = Wind()
    wind = Wind(speed=rw.number("speed", 0.0, lo=0.0, hi=40.0),
                direction=rw.number("direction", 0.0, lo=-2 * math.pi, hi=2 * math.pi),
                gust_std=rw.number("gust_std", 0.0, lo=0.0, hi=20.0),
                gust_time_constant=rw.number("gust_time_constant", d.gust_time_constant, lo=0.0, lo_strict=True,
                                             hi=3600.0),
                frontal_area=rw.number("frontal_area", d.frontal_area, lo=0.0, lo_strict=True, hi=1e4),
                lateral_area=rw.number("lateral_area", d.lateral_area, lo=0.0, lo_strict=True, hi=1e5),
                length=rw.number("length", d.length, lo=0.0, lo_strict=True, hi=1e3),
                lateral_centroid=rw.number("lateral_centroid", d.lateral_centroid, lo=-1e3, hi=1e3))
    rw.done()
    waves = _waves(renv.child("waves", {}))
    renv.done()
    sensors = _sensors(top, dt, duration)
    link = _link(top.child("link", {}), duration)
    if not sensors.ideal and noise.any():
        top.fail("noise", "is the exact state's white noise (sensors: ideal); with sensors: "
                 f"{sensors.preset} give each sensor's noise_std under sensors instead")

    rdist = top.child("disturbance", {})
    random_phases = rdist.boolean("random_phases", False)
    if rdist.data:
        # the disturbance section holds the axes plus random_phases
        axes = {k: v for k, v in rdist.data.items() if k != "random_phases"}
        disturbance = _disturbance(Reader(source, axes, "disturbance"))
    else:
        disturbance = DisturbanceSpec()

    default_gains = _raw_mapping(top, "default_gains")
    default_limits = _raw_mapping(top, "default_limits")
    if default_gains:
        sections.default_gains(Reader(source, default_gains, "default_gains"))
    if default_limits:
        _limits(Reader(source, default_limits, "default_limits"), {k: 1.0 for k in LIMIT_NAMES})

    raw_vessels = top.raw("vessels")
    if not isinstance(raw_vessels, list) or len(raw_vessels) < 1:
        top.fail("vessels", f"must be a non-empty list of vessels, got {raw_vessels!r}")
    vessels, names = [], set()
    for i, raw in enumerate(raw_vessels):
        rv = Reader(source, raw, f"vessels[{i}]")
        vname = rv.string("name", pattern=NAME_RE)
        if vname in names:
            rv.fail(rv.here("name"), f"duplicate vessel name '{vname}'")
        names.add(vname)
        rv.label = f" (vessel '{vname}')"            # after its index in every message below
        role = rv.string("role", choices=("leader", "follower"))
        if (i == 0) != (role == "leader"):
            rv.fail(rv.here("role"), "the first vessel must be the leader, and only the first")
        ri = rv.child("initial")
        initial = tuple(ri.number(k, 0.0, lo=-1e6, hi=1e6) for k in STATE_KEYS)
        ri.done()
        gains = sections.gains(rv.child("gains", {}), default_gains)
        limits = _limits(rv.child("limits", {}), default_limits)
        vdist = _disturbance(rv.child("disturbance")) if rv.has("disturbance") else disturbance
        offset = None
        if role == "follower":
            if not rv.has("offset"):
                rv.fail(rv.here("offset"), "missing (a follower's slot: {L, theta} or {L_x, L_y})")
            offset = _offset(rv.child("offset"))
        elif rv.has("offset"):
            rv.fail(rv.here("offset"), "only followers have a formation offset")
        rv.done()
        vessels.append(VesselSpec(vname, role, initial, gains, limits, vdist, offset))
    if len(vessels) < 2:
        top.fail("vessels", "needs a leader and at least one follower")

    slots = [("leader", (0.0, 0.0))] + [(v.name, v.offset) for v in vessels[1:]]
    for a in range(len(slots)):
        for b in range(a + 1, len(slots)):
            dist = math.dist(slots[a][1], slots[b][1])
            if dist < MIN_SEPARATION_M:
                idx = b
                top.fail(f"vessels[{idx}].offset",
                         f"puts '{slots[b][0]}' {dist:.3f} m from '{slots[a][0]}' in the formation; "
                         f"slots must be >= {MIN_SEPARATION_M} m apart")
    top.done()
    return Scenario(name=name, source=source, duration=duration, control_period=dt, plant_substeps=substeps,
                    seed=seed, lvtd=lvtd, reference=reference, model=model, plant_error=plant_error,
                    random_phases=random_phases, noise=noise, initial_spread=initial_spread, controller=controller,
                    vessels=tuple(vessels), band_m=band, current=current, wind=wind,
                    waves=waves, sensors=sensors, link=link)


def _merge(base: Any, over: Any) -> Any:
    """`over` merged onto `base`: mappings key by key, anything else replaced whole.

    A mapping whose `type` differs from the base's (a lemniscate over a line reference)
    replaces the base's mapping whole, so that no field of the other kind is left over;
    a key set to null (`velocity: null`) removes the base's key."""
    if isinstance(base, dict) and isinstance(over, dict):
        if "type" in over and over["type"] != base.get("type"):
            return {k: v for k, v in over.items() if v is not None}
        out = dict(base)
        for k, v in over.items():
            if v is None:
                out.pop(k, None)
            else:
                out[k] = _merge(base[k], v) if k in base else v
        return out
    return over


def read_scenario_data(path: str | Path, _seen: tuple[str, ...] = ()) -> Any:
    """YAML data of a scenario file, with `base: other.yaml` resolved (path relative to the file).

    The file's own keys are merged over its base's (_merge).
    """
    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict) or "base" not in data:
        return data
    base = data.pop("base")
    if not isinstance(base, str) or not base:
        raise ScenarioError(f"{path}: base: must be the path of another scenario file, got {base!r}")
    base_path = (path.parent / base).resolve()
    if str(base_path) in _seen or base_path == path.resolve():
        raise ScenarioError(f"{path}: base: '{base}' includes itself (cycle)")
    return _merge(read_scenario_data(base_path, _seen + (str(path.resolve()),)), data)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raises ScenarioError with file, field and bound."""
    return parse_scenario(read_scenario_data(path), str(path))
