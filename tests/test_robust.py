"""The robust scenarios (docs/robust.md): the paper's cases with other options and gains only,
and scripts/levers.sh's table."""
import json

import pytest

from usv_formation import levers
from usv_formation.scenario import load_scenario, read_scenario_data

CASES = ("circle_parallel", "straight_triangle")


@pytest.mark.unit
@pytest.mark.parametrize("case", CASES)
def test_a_robust_scenario_is_the_paper_case_with_other_options_and_gains(repo, case):
    paper, robust = (read_scenario_data(repo / "scenarios" / f"{case}{s}.yaml") for s in ("", "_robust"))
    assert robust["name"] == f"{case}_robust"
    for key in set(paper) | set(robust):
        if key not in ("name", "controller", "vessels"):
            assert robust.get(key) == paper.get(key), key          # path, disturbance, model, timing ...
    for pv, rv in zip(paper["vessels"], robust["vessels"], strict=True):
        assert {k: v for k, v in rv.items() if k != "gains"} == {k: v for k, v in pv.items() if k != "gains"}
    assert load_scenario(repo / "scenarios" / f"{case}_robust.yaml").lvtd      # the method keeps its LVTD


def test_the_lever_table_has_a_row_per_lever(tmp_path):
    assert levers.main(["--runs", "2", "--cases", "straight_triangle", "--workers", "1", "--out", str(tmp_path)]) == 0
    table = json.loads((tmp_path / "levers.json").read_text())["table"]["straight_triangle"]
    rows = list(table)
    assert rows[0] == "robust, as shipped" and rows[-1] == "the paper's configuration"
    assert any("lvtd_rr" in r for r in rows) and any("tried, not kept" in r for r in rows)
    assert not any("gains" in r for r in rows)          # case 2's robust file keeps the paper's gains
    assert table["the paper's configuration"]["tv_over_paper"] == 1.0
    for r in table.values():
        assert 0.0 <= r["mc_converged"] <= 1.0 and r["rms_max_m"] > 0


@pytest.mark.unit
def test_the_heading_filter_passes_a_steady_turn_and_smooths_jitter():
    """A leader turning at 0.05 rad/s (case 1's rate) through +-pi, its heading with 0.01 rad
    of jitter: the filtered heading follows the turn with no steady lag (type 2), its
    jitter at least five times smaller, and the rate it gives is the turn's."""
    import math

    import numpy as np

    from usv_formation.core.formation import HeadingFilter
    from usv_formation.core.geometry import LeaderState
    f, rng = HeadingFilter(2.0, 0.01), np.random.default_rng(1)
    err, rate = [], []
    for k in range(12000):                                   # 120 s: the heading wraps once
        true = math.remainder(0.05 * 0.01 * k + 2.0, 2 * math.pi)
        out = f(LeaderState(0.0, 0.0, math.remainder(true + rng.normal(0.0, 0.01), 2 * math.pi), 1.0, 0.0,
                            0.05 + rng.normal(0.0, 0.05), 0.0, 0.0, rng.normal(0.0, 1.0)))
        if k > 6000:
            err.append(math.remainder(out.psi - true, 2 * math.pi))
            rate.append(out.r)
    assert abs(np.mean(err)) < 1e-3 and np.std(err) < 0.01 / 5
    assert np.mean(rate) == pytest.approx(0.05, abs=2e-3)


@pytest.mark.unit
def test_the_heading_filter_is_off_by_default(circle_path):
    from usv_formation.core.formation import Formation
    sc = load_scenario(circle_path)
    assert sc.controller["leader_heading_filter_s"] == 0.0
    assert all(f.heading_filter is None for f in Formation(sc).followers)
