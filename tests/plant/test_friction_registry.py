"""A friction law is one object in one registry (issue 22, item 3): the parameter
groups, the TOML writer, the numpy reference, the kernel types and the sweepable plant
parameters all read :data:`tsmdob.params.friction_laws.FRICTION_MODELS`; an unknown law
is an error naming the known ones; docs/examples/add_a_friction_law.py adds a law from
outside and is run here."""

import contextlib
import dataclasses
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
from numba import njit

import tsmdob
from tsmdob.kernels import friction as kfriction
from tsmdob.kernels import kernel_type
from tsmdob.params import Friction, params_to_dict
from tsmdob.params import friction_laws as laws
from tsmdob.plant import FrictionLaw, friction_law, plant_model, register_friction_law
from tsmdob.plant.friction import check_friction_laws
from tsmdob.plant.model import friction_coefficient_np, friction_rate_np
from tsmdob.robust.uncertainty import PLANT_PARAMETERS, PhysicalUncertainty

REAL = tsmdob.load_preset("lee2025-real")
ROOT = pathlib.Path(__file__).parents[2]
EXAMPLE = ROOT / "docs" / "examples" / "add_a_friction_law.py"


@njit(inline="always", error_model="numpy")
def _toy_coefficient(plant, z, v):
    return plant.sigma_2 * v


@njit(inline="always", error_model="numpy")
def _toy_step(plant, z, dq, v0, h):
    return z, plant.sigma_2 * 2.0 / h


@njit(error_model="numpy")
def _toy_rate(plant, z, v):
    return 0.0


TOY_HOOKS = {"friction_coefficient": _toy_coefficient, "friction_step": _toy_step, "friction_rate": _toy_rate}


def _viscous_np(g, z, v):
    return g["sigma_2"] * np.asarray(v, float)


def _zero_rate(g, z, v):
    return np.zeros_like(np.asarray(z, float))


@contextlib.contextmanager
def _toy_registered():
    """A viscous-only law ("toy_viscous", c = sigma_2 v) registered inside the block and
    taken out of both registries after it."""
    law = FrictionLaw("toy_viscous", ("coulomb_coefficient", "viscous_coefficient_s_per_m"), _viscous_np,
                      _zero_rate, sweep=("viscous_coefficient_s_per_m",))
    try:
        yield register_friction_law(law, TOY_HOOKS)
    finally:
        laws.FRICTION_MODELS.pop("toy_viscous")
        kfriction.FRICTION_LAWS.pop("toy_viscous")


@pytest.fixture
def toy_law():
    """:func:`_toy_registered` for one test."""
    with _toy_registered() as law:
        yield law


def test_the_built_in_laws_are_one_list_with_hooks_for_each():
    assert list(laws.FRICTION_MODELS) == ["dahl", "lugre", "coulomb"]
    check_friction_laws()  # every law has kernel hooks, and every set of hooks a law
    assert friction_law("lugre").fields[:2] == ("coulomb_coefficient", "dahl_stiffness_per_m")
    # what a sweep may vary: the pretension and each law's sweep fields, in that order
    assert list(PLANT_PARAMETERS) == ["pretension_N", "dahl_stiffness_per_m", "static_coefficient",
                                      "stribeck_velocity_m_per_s", "microdamping_s_per_m",
                                      "viscous_coefficient_s_per_m", "regularization_velocity_m_per_s"]


def test_an_unknown_law_is_an_error_naming_the_known_ones():
    msg = "friction.model must be one of 'dahl', 'lugre', 'coulomb', got 'stribeck'"
    with pytest.raises(ValueError, match=re.escape(msg)):
        Friction(0.1, 1e4, model="stribeck")
    with pytest.raises(ValueError, match=re.escape(msg)):
        friction_law("stribeck")
    # the numpy reference no longer takes an unknown law for LuGre
    with pytest.raises(ValueError, match=re.escape(msg)):
        friction_coefficient_np("stribeck", {}, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match=r"friction 'stribeck'.*friction: dahl, lugre, coulomb"):
        kernel_type("stall", "stribeck")


def test_a_law_needs_friction_fields_and_all_three_hooks():
    with pytest.raises(ValueError, match="FrictionLaw.fields of 'bad' must be Friction fields .* got 'mu_c'"):
        register_friction_law(FrictionLaw("bad", ("mu_c",), _viscous_np, _zero_rate), TOY_HOOKS)
    with pytest.raises(ValueError, match=r"missing \['friction_rate'\], unknown \[\]"):
        kfriction.register_friction_hooks("bad", {k: v for k, v in TOY_HOOKS.items() if k != "friction_rate"})
    with pytest.raises(ValueError, match="FrictionLaw.sweep of 'bad' may name only its fields"):
        FrictionLaw("bad", ("coulomb_coefficient",), _viscous_np, _zero_rate, sweep=("dahl_stiffness_per_m",))
    with pytest.raises(ValueError, match="FrictionLaw.rate_np of 'bad' must be callable"):
        FrictionLaw("bad", ("coulomb_coefficient",), _viscous_np, None)
    with pytest.raises(ValueError, match="friction law 'dahl' is already registered"):
        register_friction_law(FrictionLaw("dahl", ("coulomb_coefficient",), _viscous_np, _zero_rate), TOY_HOOKS)
    assert "bad" not in laws.FRICTION_MODELS and "bad" not in kfriction.FRICTION_LAWS


def test_a_registered_law_reaches_every_layer_without_other_edits(toy_law):
    fr = Friction(0.1, 1e4, model="toy_viscous", viscous_coefficient_s_per_m=0.5)
    # its fields are checked as the built-in laws' are
    with pytest.raises(ValueError, match=r"friction.microdamping_s_per_m is not used by friction.model = "
                                         r"'toy_viscous' \(it is used by 'lugre'\)"):
        Friction(0.1, 1e4, model="toy_viscous", microdamping_s_per_m=0.1)
    p = REAL.replace(friction=fr)
    # TOML writes the model and the field it set
    assert params_to_dict(p)["friction"]["model"] == "toy_viscous"
    assert params_to_dict(p)["friction"]["viscous_coefficient_s_per_m"] == 0.5
    # the plant gets a kernel type of its own, whose hooks are the law's
    m = plant_model(p, "dynamic")
    kt = m.kernel_type
    assert kt.__name__ == "DynamicToyViscousLinearAnchorPlant"
    assert kfriction.friction_coefficient.implementations[kt] is _toy_coefficient
    # the numpy reference is the law's: c = sigma_2 v, no state
    v = np.array([-2e-3, 0.0, 1e-3])
    g = {"sigma_2": 0.5}
    np.testing.assert_array_equal(friction_coefficient_np("toy_viscous", g, np.ones(3), v), [-1e-3, 0.0, 5e-4])
    np.testing.assert_array_equal(friction_rate_np("toy_viscous", g, np.ones(3), v), np.zeros(3))
    # a sweep may vary its sweep field, and the box spans it when two sets differ in it
    assert PLANT_PARAMETERS["viscous_coefficient_s_per_m"] == ("friction", "viscous_coefficient_s_per_m")
    q = p.replace(friction=dataclasses.replace(fr, viscous_coefficient_s_per_m=0.7))
    box = PhysicalUncertainty.around(p, q, margin=0.0)
    assert box.intervals["viscous_coefficient_s_per_m"].lower == 0.5
    assert box.intervals["viscous_coefficient_s_per_m"].upper == 0.7
    assert "dahl_stiffness_per_m" not in box.intervals  # not a field of this law


def test_the_registry_is_the_one_list_a_law_taken_out_is_unknown_everywhere():
    with _toy_registered():
        Friction(0.1, 1e4, model="toy_viscous")
        kernel_type("stall", "toy_viscous")
        with pytest.raises(ValueError, match=r"\(it is used by 'lugre', 'coulomb', 'toy_viscous'\)"):
            Friction(0.1, 1e4, model="dahl", viscous_coefficient_s_per_m=0.5)
    with pytest.raises(ValueError, match=r"\(it is used by 'lugre', 'coulomb'\); got 0.5"):
        Friction(0.1, 1e4, model="dahl", viscous_coefficient_s_per_m=0.5)
    with pytest.raises(ValueError, match="friction.model must be one of 'dahl', 'lugre', 'coulomb', got 'toy_viscous'"):
        Friction(0.1, 1e4, model="toy_viscous")
    with pytest.raises(ValueError, match="friction 'toy_viscous'"):
        kernel_type("stall", "toy_viscous")
    check_friction_laws()


@pytest.mark.slow
def test_the_documented_friction_law_runs_in_the_engine_and_in_solve_ivp(seeded_numba_cache):
    # docs/examples/add_a_friction_law.py follows docs/architecture.md; run it as a user
    # would (its own numba cache, a copy of the package's, so its law never enters the package's cache)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(seeded_numba_cache))
    out = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True, check=True, env=env).stdout
    engine_vs_ivp = float(re.search(r"engine vs solve_ivp: max \|dF\| / peak = (\S+)", out).group(1))
    viscous = float(re.search(r"mu_c = 0, sqrt_coulomb vs coulomb: max \|dF\| = (\S+) N", out).group(1))
    apart = float(re.search(r"mu_c > 0, sqrt_coulomb vs coulomb: max \|dF\| = (\S+) N", out).group(1))
    # the built-in Coulomb law meets solve_ivp to 1 % of the peak (tests/sim/test_tendon.py);
    # this smooth, stateless law at the same step does better
    assert engine_vs_ivp < 2e-3
    # mu_c = 0: both laws are c = sigma_2 v, the same arithmetic in the kernels
    assert viscous < 1e-12
    # with mu_c > 0 the engine ran the new hooks, not Coulomb's tanh: the runs differ by
    # more than the engine's own error (the 5 N step's peak is about 5 N)
    assert apart > 5.0 * engine_vs_ivp * 5.0


def _code_lines(text: str) -> list[str]:
    """Non-blank lines without their comments, stripped."""
    lines = (line.split("  # ")[0].strip() for line in text.splitlines())
    return [line for line in lines if line and not line.startswith("#")]


def test_the_architecture_doc_shows_the_example_as_it_is():
    doc = (ROOT / "docs" / "architecture.md").read_text()
    block = re.search(r"```python\n(@njit.*?register_friction_law\(.*?)```", doc, flags=re.S).group(1)
    example = set(_code_lines(EXAMPLE.read_text()))
    shown = _code_lines(block)
    assert len(shown) >= 15 and [line for line in shown if line not in example] == []
