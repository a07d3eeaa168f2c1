"""The controller's sections of a scenario file, checked where the controller is defined.

`CONTROLLER_SECTIONS` is what usv_sim.core.scenario.parse_scenario is given to check
`controller`, `default_gains` and each vessel's `gains` (usv_formation.scenario
passes it).  The gains' units and bounds come from the fields of dssmc.Gains, the
controller options' defaults from dssmc.ControllerConfig: one place each.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any

from usv_sim.core.strict_yaml import Reader

from .dssmc import GAIN_MAX, POSITION_INTEGRAL_FORMS, ControllerConfig, Gains
from .estimator import ACCEL_NOISE
from .laws import LAW_GAIN_FIELDS, LAWS

HEADING_FILTER_FORMS = ("tracker", "complementary")   # formation.HeadingFilter

ESTIMATORS = ("none", "ekf")
GAIN_FIELDS = {f.name: f.metadata for f in fields(Gains)}     # name -> {"unit", "positive"}


def check_gain(name: str, value: float) -> str:
    """'' if `value` is allowed for gain `name`, else why not (the nodes' run-time check)."""
    if GAIN_FIELDS[name]["positive"] and not value > 0.0:
        return f"{name} must be > 0, got {value:g}"
    if not 0.0 <= value <= GAIN_MAX:
        return f"{name} must be in [0, {GAIN_MAX:g}], got {value:g}"
    return ""


class ControllerSections:
    """parse_scenario's checks of the controller's sections (usv_sim ControllerSections)."""

    def gains(self, rg: Reader, defaults: dict) -> dict[str, float]:
        rg.expect(GAIN_FIELDS)
        out = {name: rg.number(name, defaults.get(name, ...), lo=0.0, lo_strict=meta["positive"], hi=GAIN_MAX)
               for name, meta in GAIN_FIELDS.items()}
        rg.done()
        return out

    @staticmethod
    def law_gains(rg: Reader, meta: dict) -> dict[str, float]:
        """A baseline law's gains: every field given, each within its bound (laws.py)."""
        rg.expect(meta)
        out = {}
        for name, m in meta.items():
            if m["integer"]:
                out[name] = rg.integer(name, lo=1, hi=int(m["hi"]))
            else:
                out[name] = rg.number(name, lo=0.0, lo_strict=m["positive"], hi=m["hi"])
        rg.done()
        return out

    def default_gains(self, rg: Reader) -> None:
        self.gains(rg, {name: 1.0 for name in GAIN_FIELDS})      # every key optional here

    def controller(self, rc: Reader, control_period: float) -> dict[str, Any]:
        d = ControllerConfig()
        out = {
            "observer_bandwidth": rc.vector("observer_bandwidth", 3, list(d.observer_bandwidth), lo=0.0,
                                            lo_strict=True, hi=1e4),
            "lvtd_rr": rc.number("lvtd_rr", d.lvtd_rr, lo=0.0, lo_strict=True, hi=1e4),
            "alpha_u_min": rc.number("alpha_u_min", d.alpha_u_min, lo=0.0, lo_strict=True, hi=10.0),
            "anti_windup": rc.boolean("anti_windup", d.anti_windup),
            # dssmc.py: the surge reference never astern (alpha_u >= alpha_u_min); off: the paper's
            "forward_only": rc.boolean("forward_only", d.forward_only),
            # dssmc.py: eq. (18)'s k1, k2 rise from 0 over this many seconds [s]; 0: off (the paper)
            "soft_start_s": rc.number("soft_start_s", d.soft_start_s, lo=0.0, hi=100.0),
            # dssmc.py: the leader's k1, k2 start at this many times their value, easing to it ...
            "leader_approach_gain": rc.number("leader_approach_gain", d.approach_gain, lo=1.0, hi=100.0),
            # ... over this many seconds [s]; 0: off (the paper)
            "leader_approach_s": rc.number("leader_approach_s", d.approach_s, lo=0.0, hi=1000.0),
            "sway_estimate_in_vdot": rc.boolean("sway_estimate_in_vdot", d.sway_estimate_in_vdot),
            "leader_yaw_accel_feedforward": rc.boolean("leader_yaw_accel_feedforward", True),
            # dssmc.py: the leader's path error integrated in eq. (18) [1/s^2]; 0: off (the paper)
            "leader_position_integral": rc.number("leader_position_integral", d.position_integral, lo=0.0, hi=10.0),
            # ... while the leader is within this distance of its reference point [m]
            "position_integral_zone": rc.number("position_integral_zone", d.position_integral_zone, lo=0.0,
                                                lo_strict=True, hi=100.0),
            # ... taken into eq. (18)/(27) exactly, or as a correction of the reference's velocity
            "position_integral_form": rc.string("position_integral_form", d.position_integral_form,
                                                choices=POSITION_INTEGRAL_FORMS),
            # formation.py: the followers' formation frame from a filtered leader heading [s]; 0: off
            "leader_heading_filter_s": rc.number("leader_heading_filter_s", 0.0, lo=0.0, hi=10.0),
            # ... a tracker of the heading alone, or complementary with the leader's yaw rate
            "leader_heading_filter_form": rc.string("leader_heading_filter_form", "tracker",
                                                    choices=HEADING_FILTER_FORMS),
            # formation.py: the followers take the leader's acceleration through a filter [s]; 0: off
            "leader_accel_filter_s": rc.number("leader_accel_filter_s", 0.0, lo=0.0, hi=10.0),
            # formation.py: ... and the leader's velocity through a complementary filter [s]; 0: off
            "leader_velocity_filter_s": rc.number("leader_velocity_filter_s", 0.0, lo=0.0, hi=10.0),
            # estimator.py: what stands between the sensors and the law (none with sensors: ideal)
            "estimator": rc.string("estimator", "none", choices=ESTIMATORS),
            "estimator_disturbance_rate": rc.vector("estimator_disturbance_rate", 3, [3.0, 1.0, 3.0], lo=0.0,
                                                    lo_strict=True, hi=1e4),
            # ... the white noise it assumes of its model's accelerations u', v', r'
            "estimator_accel_noise": rc.vector("estimator_accel_noise", 3, list(ACCEL_NOISE), lo=0.0,
                                               lo_strict=True, hi=100.0),
            # ... the white noise it assumes of a GNSS fix [m]; 0: the sensor's noise_std
            "estimator_gnss_std": rc.number("estimator_gnss_std", 0.0, lo=0.0, hi=100.0),
            # laws.py: the law every vessel runs, and a baseline law's gains (one set for all vessels)
            "law": rc.string("law", "dssmc", choices=LAWS),
        }
        for law, meta in LAW_GAIN_FIELDS.items():
            if rc.has(law):
                out[law] = self.law_gains(rc.child(law), meta)
        if out["law"] != "dssmc" and out["law"] not in out:
            rc.fail(rc.here(out["law"]), f"missing: law {out['law']} needs its gains here "
                                         f"({', '.join(LAW_GAIN_FIELDS[out['law']])})")
        rc.done()
        if out["lvtd_rr"] * control_period >= 1.0:
            rc.fail(rc.here("lvtd_rr"), f"lvtd_rr * control_period must be < 1 (LVTD stability), "
                                        f"got {out['lvtd_rr']:g} * {control_period:g}")
        return out


CONTROLLER_SECTIONS = ControllerSections()
