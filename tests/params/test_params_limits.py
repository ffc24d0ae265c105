"""Parameter input a new user met: extreme values and wrong argument types are refused by
name, and any string round-trips through the TOML writer (defects found when tsmdob was
tried as a new user would)."""

import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tsmdob
from tsmdob.params import dumps_toml
from tsmdob.sim import PIDOB

REAL = tsmdob.load_preset("lee2025-real")


def test_extreme_parameter_values_are_refused_by_name(tmp_path, capsys):
    import dataclasses

    with pytest.raises(ValueError, match=r"motor.resistance_ohm must be at most 1e\+30 in magnitude"):
        dataclasses.replace(REAL.motor, resistance_ohm=1e308)


def test_wrong_argument_types_are_named():
    with pytest.raises(ValueError, match="nominal must be a TSMParams"):
        PIDOB.from_params(None)
    with pytest.raises(ValueError, match="preset must be one of"):
        tsmdob.load_preset([])


@settings(max_examples=200, deadline=None)
@given(st.text())
def test_any_string_round_trips_through_the_toml_writer(text):
    assert tomllib.loads(dumps_toml({"t": {"s": text}}))["t"]["s"] == text
