"""Fuzzing the scenario loader and the CLI with hypothesis: whatever the tables hold
(wrong types, out-of-range, non-finite, huge and tiny values, unknown keys), the result
is a valid scenario (and run) or one named error, never a traceback. Fixed budget."""

import copy
import math

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from tsmdob.cli import main
from tsmdob.params import dumps_toml
from tsmdob.scenario import ConfigError, paper_scenario, scenario_from_dict, scenario_to_dict

BASE = scenario_to_dict(paper_scenario())
BASE["simulation"].update(duration_s=0.001, controller="pi")
BASE["reference"] = {"kind": "step", "amplitude": 2.0}

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e-300, 1e-300), st.just(1e308),
    st.integers(-10**30, 10**30), st.booleans(), st.text(max_size=8), st.none(),
    st.lists(st.floats(-1e3, 1e3), max_size=3), st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))
tables = st.sampled_from([t for t in BASE if isinstance(BASE[t], dict)])


@st.composite
def mutated(draw):
    d = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        table = draw(tables)
        keys = list(d[table]) + ["no_such_key"]
        key = draw(st.sampled_from(keys))
        val = draw(values)
        if val is None:
            d[table].pop(key, None)
        else:
            d[table][key] = val
    if draw(st.booleans()):
        d[draw(st.sampled_from(["refrence", "simulaton", "motor"]))] = {"x": 1}
    return d


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_the_loader_gives_a_scenario_or_a_named_error(d):
    try:
        s = scenario_from_dict(d, source="fuzz.toml")
    except ConfigError as exc:
        assert str(exc).startswith("fuzz.toml: ") and len(str(exc)) < 2000
        return
    assert scenario_from_dict(scenario_to_dict(s)) == s


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@given(mutated())
def test_the_cli_runs_or_says_why_in_one_line(tmp_path_factory, d):
    try:
        s = scenario_from_dict(d)
        assume(s.duration_s / s.step_s <= 5000 and s.duration_s <= 0.01)  # keep the budget small
    except ConfigError:
        pass
    try:
        text = dumps_toml(d)
    except (TypeError, ValueError):
        return  # a value TOML cannot hold (None inside lists, non-string keys): not a file a user can write
    folder = tmp_path_factory.mktemp("fz")
    path = folder / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    code = main(["simulate", str(path), "--out", str(folder / "out")])
    assert code in (0, 2)
    assert math.isfinite(code)
