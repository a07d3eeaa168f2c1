"""Scenario files: the paper's tables as loaded, and one clear error per kind of bad input."""
import math
from pathlib import Path

import pytest

from usv_formation.scenario import ScenarioError, load_scenario, parse_scenario, read_scenario_data


def test_circle_parallel_is_table_1_and_2(circle_path):
    s = load_scenario(circle_path)
    assert [v.name for v in s.vessels] == ["leader", "follower_1", "follower_2"]
    assert s.leader.initial == (-5.0, -25.0, 0.0, 0.0, 0.0, 0.0)
    f1, f2 = s.followers
    assert f1.offset == pytest.approx((0.0, 5.0), abs=1e-12)       # pi/2: port
    assert f2.offset == pytest.approx((0.0, -5.0), abs=1e-12)      # -pi/2: starboard
    assert f2.gains["lambda3"] == 0.018 and f1.gains["lambda2"] == 30.0
    assert (f2.limits.tau_r_max, f1.limits.dtau_u_max) == (15.0, 300.0)
    assert s.reference == {"type": "circle", "radius": 20.0, "omega": 0.05, "center": (0.0, 0.0), "phase": 0.0}


def test_straight_triangle_is_table_3_and_4(line_path):
    s = load_scenario(line_path)
    assert s.leader.initial[2] == pytest.approx(math.pi / 2)
    f1, f2 = s.followers
    assert f1.offset == pytest.approx((-5 * math.cos(5 * math.pi / 12), 5 * math.sin(5 * math.pi / 12)))
    assert f2.gains["T1"] == 1e-5 and f2.gains["k2"] == 12.0
    assert s.leader.limits.tau_r_max == 10.0


def _write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _variant(tmp_path, circle_path, extra: str):
    return _write(tmp_path, f"base: {circle_path}\n{extra}")


@pytest.mark.parametrize("extra, field, bound", [
    ("control_period: 0.0", "control_period", "> 0"),
    ("control_period: -0.01", "control_period", "> 0"),
    ("duration: 0", "duration", "> 0"),
    ("duration: .nan", "duration", "finite"),
    ("duration: .inf", "duration", "finite"),
    ("duration: '200'", "duration", "must be a number"),
    ("lvtd: 1", "lvtd", "true or false"),
    ("seed: 1.5", "seed", "integer"),
    ("model: {m11: 0.0}", "model.m11", "> 0"),
    ("model: {m22: -3}", "model.m22", "> 0"),
    ("model: {d11: -1}", "model.d11", ">= 0"),
    ("bogus: 1", "bogus", "unknown key"),
    ("model: {m44: 1}", "model.m44", "unknown key"),
    ("controller: {lvtd_rr: 200}", "controller.lvtd_rr", "< 1"),
    ("reference: {type: spiral}", "reference.type", "one of"),
    ("noise: {position: -0.1}", "noise.position", ">= 0"),
    ("plant_error: {mass: 1.5}", "plant_error.mass", "<= 0.9"),
    ("vessels: []", "vessels", "non-empty"),
])
def test_bad_top_level_fields(tmp_path, circle_path, extra, field, bound):
    p = _variant(tmp_path, circle_path, extra)
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: {field}"), msg
    assert bound in msg, msg


def _vessels(text):
    return "vessels:\n" + text


LEADER = """  - name: leader
    role: leader
    initial: {x: 0, y: 0}
    gains: {k1: 4.0, k2: 4.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 25.0, lambda3: 0.55,
            eta1: 0.1, eta2: 0.1, eps1: 0.01, eps2: 0.01, C: 10.0}
    limits: {tau_u_max: 30, tau_r_max: 20, dtau_u_max: 150, dtau_r_max: 100}
"""


def _follower(name, offset="{L: 5, theta: pi/2}", gains_extra=""):
    return f"""  - name: {name}
    role: follower
    offset: {offset}
    initial: {{x: 0, y: 5}}
    gains: {{k1: 4.0, k2: 4.0, T1: 0.1, T2: 0.1, lambda1: 0.0001, lambda2: 25.0, lambda3: 0.55,
            eta1: 0.1, eta2: 0.1, eps1: 0.01, eps2: 0.01, C: 10.0{gains_extra}}}
    limits: {{tau_u_max: 30, tau_r_max: 20, dtau_u_max: 150, dtau_r_max: 100}}
"""


@pytest.mark.parametrize("vessels, field, bound", [
    (LEADER, "vessels", "at least one follower"),
    (LEADER + _follower("f1") + _follower("f1", "{L: 5, theta: -pi/2}"), "vessels[2].name", "duplicate"),
    (LEADER + _follower("f1") + _follower("f2", "{L_x: 0.0, L_y: 5.1}"), "vessels[2].offset", ">= 0.5 m apart"),
    (LEADER + _follower("f1", "{L_x: 0.1, L_y: 0.2}"), "vessels[1].offset", ">= 0.5 m apart"),
    (LEADER + _follower("f1", "{L: 5}"), "vessels[1].offset.theta", "missing"),
    (LEADER + _follower("f1", "{L: 5, theta: 1, L_x: 2}"), "vessels[1].offset", "either"),
    (LEADER + _follower("f1", gains_extra=", k3: 1"), "vessels[1].gains.k3", "unknown key"),
    (LEADER + _follower("Bad-Name"), "vessels[1].name", "must match"),
    (_follower("f1") + LEADER, "vessels[0].role", "first vessel must be the leader"),
    (LEADER.replace("T1: 0.1", "T1: 0.0"), "vessels[0].gains.T1", "> 0"),
    (LEADER.replace("tau_u_max: 30", "tau_u_max: .nan"), "vessels[0].limits.tau_u_max", "finite"),
    (LEADER.replace(" C: 10.0", " C: 10.0, eta1: 2"), "line 7, column 68", "duplicate key 'eta1'"),
])
def test_bad_vessels(tmp_path, circle_path, vessels, field, bound):
    p = _write(tmp_path, f"base: {circle_path}\n" + _vessels(vessels))
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    msg = str(err.value)
    assert field in msg and bound in msg, msg
    assert msg.startswith(str(p)), msg


def test_missing_gain_is_named(tmp_path, circle_path):
    p = _write(tmp_path, f"base: {circle_path}\n" + _vessels(LEADER.replace("eta2: 0.1, ", "") + _follower("f1")))
    with pytest.raises(ScenarioError, match=r"vessels\[0\]\.gains\.eta2 \(vessel 'leader'\): missing"):
        load_scenario(p)


@pytest.mark.parametrize("text, expect", [
    ("", "the file is empty"),
    ("name: [unclosed\n", "line 2, column 1: YAML error: expected ','"),
    ("name: x\n  bad indent: 1\n", "YAML error"),
    ("!!python/object/apply:os.system ['touch /tmp/usv_pwned']\n", "never loaded"),
    ("- 1\n- 2\n", "must be a mapping"),
])
def test_unparseable_files(tmp_path, text, expect):
    p = _write(tmp_path, text)
    with pytest.raises(ScenarioError, match=expect):
        load_scenario(p)
    assert not Path("/tmp/usv_pwned").exists()


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="file not found"):
        load_scenario(tmp_path / "nope.yaml")


def test_base_merges_and_detects_cycles(tmp_path, circle_path):
    p = _variant(tmp_path, circle_path, "name: variant\nnoise: {position: 0.05}\n")
    s = load_scenario(p)
    assert s.name == "variant" and s.noise.position == 0.05 and len(s.vessels) == 3
    a = _write(tmp_path, "base: b.yaml\nname: a\n", "a.yaml")
    _write(tmp_path, "base: a.yaml\nname: b\n", "b.yaml")
    with pytest.raises(ScenarioError, match="cycle"):
        load_scenario(a)


def test_pi_strings():
    data = read_scenario_data(Path(__file__).resolve().parents[1] / "scenarios" / "straight_triangle.yaml")
    data["vessels"][1]["offset"] = {"L": 5, "theta": "-0.5*pi"}
    s = parse_scenario(data, "x.yaml")
    assert s.vessels[1].offset == pytest.approx((0.0, -5.0), abs=1e-12)
    data["vessels"][1]["offset"] = {"L": 5, "theta": "pie"}
    with pytest.raises(ScenarioError, match=r"vessels\[1\]\.offset\.theta \(vessel 'follower_1'\): must be a number"):
        parse_scenario(data, "x.yaml")


def test_a_base_mapping_of_another_type_is_replaced_whole_and_null_removes_a_key(tmp_path, line_path):
    """A lemniscate reference over the straight line keeps none of the line's fields, and
    `key: null` takes a base value away (its default applies)."""
    p = _write(tmp_path, f"base: {line_path}\nreference: {{type: lemniscate, size: 15.0}}\n")
    assert load_scenario(p).reference == {"type": "lemniscate", "size": 15.0, "omega": 0.04, "center": (0.0, 0.0)}
    q = _write(tmp_path, f"base: {line_path}\nreference: {{start: null}}\n", "q.yaml")
    assert load_scenario(q).reference["start"] == (0.0, 0.0)


@pytest.mark.parametrize("over, says", [
    ('duration: "40"', 'duration: must be a number (or like \'pi/2\', \'-5*pi/12\'), got "40" (a string: write the '
                       'number without quotes)'),
    ("duration: true", "duration: must be a number, got true"),
    ("lvtd: 1", "lvtd: must be true or false, got 1"),
])
def test_values_are_quoted_as_yaml_spells_them(tmp_path, line_path, over, says):
    p = _write(tmp_path, f"base: {line_path}\n{over}\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    assert str(err.value) == f"{p}: {says}"


def test_a_typo_is_an_unknown_key_with_the_nearest_name_and_the_vessel_is_named(tmp_path, line_path):
    data = read_scenario_data(line_path)
    gains = data["vessels"][1]["gains"]
    gains["k_2"] = gains.pop("k2")
    with pytest.raises(ScenarioError, match=r"vessels\[1\]\.gains\.k_2 \(vessel 'follower_1'\): unknown key; "
                                            r"did you mean 'k2'\?"):
        parse_scenario(data, "typo.yaml")
    data = read_scenario_data(line_path)
    data["model"]["m_11"] = data["model"].pop("m11", 1.0)
    with pytest.raises(ScenarioError, match=r"model\.m_11: unknown key; did you mean 'm11'\?"):
        parse_scenario(data, "typo.yaml")
    data = read_scenario_data(line_path)
    del data["vessels"][2]["offset"]
    with pytest.raises(ScenarioError, match=r"vessels\[2\]\.offset \(vessel 'follower_2'\): missing"):
        parse_scenario(data, "nooffset.yaml")
