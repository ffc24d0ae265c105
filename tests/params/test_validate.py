"""The field checks of tsmdob.params.validate, one rule at a time: each accepts the values
on its side of the boundary, refuses those on the other, and its ValueError reads exactly
"<group.field> must be <rule>, got <value>" (the format the module's docstring promises and
config-file users read). Messages are compared whole: a stray character is a wrong message.
"""

import math

import numpy as np
import pytest

from tsmdob.params import validate as v


def _message(call, *args, **kwargs) -> str:
    with pytest.raises(ValueError) as err:
        call(*args, **kwargs)
    return str(err.value)


class _HasTolist:
    """Not a NumPy object, but it has a tolist(): shown() must not call it."""

    def tolist(self):
        return "converted"

    def __repr__(self):
        return "HasTolist()"


def test_shown_prints_numpy_values_as_python_numbers():
    assert v.shown(np.float64(2.0)) == "2.0"
    assert v.shown(np.int64(3)) == "3"
    assert v.shown(np.array([1.0, 2.5])) == "[1.0, 2.5]"
    assert v.shown((np.float64(1.5), 2)) == "(1.5, 2)"
    assert v.shown([np.int64(3), "a"]) == "[3, 'a']"
    assert v.shown("1e-3") == "'1e-3'"
    assert v.shown(0.5) == "0.5"


def test_shown_converts_only_numpy_objects():
    # a tolist() outside NumPy is not called, alone or inside a tuple
    assert v.shown(_HasTolist()) == "HasTolist()"
    assert v.shown((_HasTolist(), 1)) == "(HasTolist(), 1)"
    # a NumPy object without tolist() (a ufunc) is shown by its repr, alone or in a list
    assert v.shown(np.add) == repr(np.add)
    assert v.shown([np.add]) == f"[{np.add!r}]"


def test_real_accepts_finite_numbers_as_floats_and_refuses_the_rest():
    out = v.real("motor.resistance_ohm", 3)
    assert out == 3.0 and type(out) is float
    assert v.real("motor.resistance_ohm", -2.5) == -2.5
    assert _message(v.real, "motor.resistance_ohm", True) == "motor.resistance_ohm must be a real number, got True"
    assert _message(v.real, "motor.resistance_ohm", "2.6") == "motor.resistance_ohm must be a real number, got '2.6'"
    assert _message(v.real, "motor.resistance_ohm", math.nan) == "motor.resistance_ohm must be finite, got nan"
    assert _message(v.real, "motor.resistance_ohm", math.inf) == "motor.resistance_ohm must be finite, got inf"
    assert _message(v.real, "motor.resistance_ohm", -math.inf) == "motor.resistance_ohm must be finite, got -inf"
    # inf only on request, and nan never
    assert v.real("x.y", math.inf, allow_inf=True) == math.inf
    assert _message(v.real, "x.y", math.nan, allow_inf=True) == "x.y must be finite, got nan"


def test_positive_boundary_and_inf():
    assert v.positive("tendon.mass_kg", 0.003) == 0.003
    assert v.positive("tendon.mass_kg", 0.5) == 0.5  # a rule "> 1" would refuse it
    out = v.positive("tendon.mass_kg", 2)
    assert out == 2.0 and type(out) is float
    assert _message(v.positive, "tendon.mass_kg", -0.003) == "tendon.mass_kg must be > 0, got -0.003"
    assert _message(v.positive, "tendon.mass_kg", 0.0) == "tendon.mass_kg must be > 0, got 0.0"
    assert _message(v.positive, "tendon.mass_kg", math.inf) == "tendon.mass_kg must be finite, got inf"
    assert v.positive("tendon.mass_kg", math.inf, allow_inf=True) == math.inf
    assert _message(v.positive, "tendon.mass_kg", True) == "tendon.mass_kg must be a real number, got True"


def test_nonnegative_boundary():
    assert v.nonnegative("friction.coulomb_coefficient", 0.0) == 0.0
    out = v.nonnegative("friction.coulomb_coefficient", 1)
    assert out == 1.0 and type(out) is float
    assert (_message(v.nonnegative, "friction.coulomb_coefficient", -0.1)
            == "friction.coulomb_coefficient must be >= 0, got -0.1")
    assert (_message(v.nonnegative, "friction.coulomb_coefficient", -1e-300)
            == "friction.coulomb_coefficient must be >= 0, got -1e-300")
    assert (_message(v.nonnegative, "friction.coulomb_coefficient", math.inf)
            == "friction.coulomb_coefficient must be finite, got inf")


def test_in_range_open_and_closed_lower_end():
    # (0, 1]: the motor efficiency's rule
    assert v.in_range("motor.efficiency", 1.0, 0.0, 1.0) == 1.0
    assert v.in_range("motor.efficiency", 1e-9, 0.0, 1.0) == 1e-9
    out = v.in_range("motor.efficiency", 1, 0.0, 1.0)
    assert out == 1.0 and type(out) is float
    assert _message(v.in_range, "motor.efficiency", 0.0, 0.0, 1.0) == "motor.efficiency must be in (0.0, 1.0], got 0.0"
    assert _message(v.in_range, "motor.efficiency", 1.2, 0.0, 1.0) == "motor.efficiency must be in (0.0, 1.0], got 1.2"
    assert (_message(v.in_range, "motor.efficiency", math.nan, 0.0, 1.0)
            == "motor.efficiency must be finite, got nan")
    # [0, 1]: the lower end belongs
    assert v.in_range("x.share", 0.0, 0.0, 1.0, lo_open=False) == 0.0
    assert v.in_range("x.share", 1.0, 0.0, 1.0, lo_open=False) == 1.0
    assert _message(v.in_range, "x.share", -0.1, 0.0, 1.0, lo_open=False) == "x.share must be in [0.0, 1.0], got -0.1"
    assert (_message(v.in_range, "x.share", 1.0000001, 0.0, 1.0, lo_open=False)
            == "x.share must be in [0.0, 1.0], got 1.0000001")


def test_whole_numbers_only():
    out = v.whole("tendon.segments", np.int64(20), 2)
    assert out == 20 and type(out) is int
    assert v.whole("tendon.segments", 2, 2) == 2
    assert _message(v.whole, "tendon.segments", 1, 2) == "tendon.segments must be >= 2, got 1"
    assert _message(v.whole, "tendon.segments", 20.0, 2) == "tendon.segments must be a whole number, got 20.0"
    assert _message(v.whole, "tendon.segments", True, 0) == "tendon.segments must be a whole number, got True"
    assert _message(v.whole, "tendon.segments", "20", 2) == "tendon.segments must be a whole number, got '20'"


def test_flag_is_a_bool_and_nothing_else():
    assert v.flag("sim.adaptive", True) is True
    assert v.flag("sim.adaptive", False) is False
    assert _message(v.flag, "sim.adaptive", 1) == "sim.adaptive must be true or false, got 1"
    assert _message(v.flag, "sim.adaptive", "true") == "sim.adaptive must be true or false, got 'true'"


def test_choice_lists_the_options():
    assert v.choice("sim.method", "rk4", ("rk4", "ivp")) == "rk4"
    assert v.choice("sim.method", "ivp", ("rk4", "ivp")) == "ivp"
    assert (_message(v.choice, "sim.method", "euler", ("rk4", "ivp"))
            == "sim.method must be one of 'rk4', 'ivp', got 'euler'")
    assert (_message(v.choice, "sim.method", 1, ("rk4", "ivp"))
            == "sim.method must be one of 'rk4', 'ivp', got 1")
    # a non-string that compares equal to an option is still refused
    assert _message(v.choice, "sim.method", 1, (1,)) == "sim.method must be one of 1, got 1"


def test_table_of_names_the_first_unknown_key_and_the_allowed_ones():
    t = {"a": 1, "b": 2}
    assert v.table_of("motor", t, ("a", "b", "c")) is t
    assert v.table_of("motor", {}, ()) == {}
    assert _message(v.table_of, "motor", 3, ("a",)) == "[motor] must be a table, got 3"
    assert _message(v.table_of, "motor", [("a", 1)], ("a",)) == "[motor] must be a table, got [('a', 1)]"
    # the first unknown key in sorted order, whatever order the table holds them in
    keys = {k: 0 for k in "zyxwvutsrqponmlkjihgfedcb"}
    assert _message(v.table_of, "motor", keys, ["a", "bb"]) == "unknown key motor.b (allowed: a, bb)"
    assert _message(v.table_of, "motor", {"q": 1, "a": 1}, iter(["a"])) == "unknown key motor.q (allowed: a)"
