"""The scenario format page (tsmdob.reference) lists exactly what the readers accept."""

import pytest

from tsmdob.cli import main
from tsmdob.params import dumps_toml
from tsmdob.reference import scenario_reference, table_keys
from tsmdob.scenario import paper_scenario, scenario_to_dict
from tsmdob.sweep.compare import COMPARE_DEFAULTS
from tsmdob.sweep.runner import scenario_and_options


def _load(tmp_path, table, key, value):
    from tsmdob.design.tune import DESIGN_DEFAULTS

    data = scenario_to_dict(paper_scenario())
    if table in ("reference",):
        data[table] = {"kind": "step", key: value} if key != "kind" else {"kind": "step", "amplitude_N": 1.0}
    else:
        data.setdefault(table, {})[key] = value
    path = tmp_path / "probe.toml"
    path.write_text(dumps_toml(data))
    return scenario_and_options(path, {"compare": COMPARE_DEFAULTS, "design": DESIGN_DEFAULTS})


# tables whose keys a reader checks against a set (the others become the dataclass that
# lists them, by construction)
CHECKED = ["simulation", "pil", "analysis", "sampling", "sweep", "compare", "design", "motor", "disturbance"]


@pytest.mark.parametrize("table", CHECKED)
def test_every_listed_key_is_accepted_and_an_unlisted_one_refused(table, tmp_path):
    for key in sorted(table_keys()[table]):
        try:
            _load(tmp_path, table, key, "probe")
        except (ValueError, TypeError) as exc:  # a bad value is fine here: the key itself was accepted
            assert "unknown key" not in str(exc), f"[{table}] {key}: {exc}"
    with pytest.raises(ValueError, match=rf"unknown key {table}\.not_a_key"):
        _load(tmp_path, table, "not_a_key", 1.0)


def test_the_page_names_every_table_the_readers_know_and_prints_from_the_cli(capsys):
    page = scenario_reference()
    for table, keys in table_keys().items():
        assert f"## `[{table}]`" in page, table
        for key in keys:
            assert f"`{key}`" in page, f"[{table}] {key}"
    # the defaults are the objects' own: the paper's sampling rate, 10 kHz
    assert "| `sample_time_s` | 0.0001 |" in page
    assert ":attr:" not in page and ":mod:" not in page  # roles are rendered as code
    assert main(["config", "format"]) == 0
    assert capsys.readouterr().out.startswith("# The scenario file format")
    assert "| `v_max_V` | inf (none) |" in page
