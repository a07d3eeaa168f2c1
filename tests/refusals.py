"""A scenario that must be refused: one line naming the file, the field and the bound."""
import pytest

from usv_formation.scenario import ScenarioError, load_scenario


def assert_refused(tmp_path, base, text: str, field: str, says: str) -> None:
    """`text` added to a file based on `base`: load_scenario refuses it with a message that
    starts with the file and `field` and says `says`."""
    p = tmp_path / "bad.yaml"
    p.write_text(f"base: {base}\n{text}\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(p)
    msg = str(err.value)
    assert msg.startswith(f"{p}: {field}"), msg
    assert says in msg, msg
