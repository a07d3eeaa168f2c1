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
