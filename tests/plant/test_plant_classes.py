"""The plant classes are abstract or final (issue 22 item 5): every registered model is a
final class, every class a model derives from is abstract or a mixin, no method exists
only to raise, and behaviour does not branch on the coupling's name; what a model cannot
do it says by its capabilities (``ode_reference``, ``linear_chain``)."""

import ast
import dataclasses
import inspect
from pathlib import Path

import pytest

import tsmdob
import tsmdob.plant as plant_pkg
from tsmdob.params import Drive
from tsmdob.plant import PLANT_MODELS, PlantModel, plant_model
from tsmdob.sim.chain_stability import chain_growth_rate
from tsmdob.sim.ivp import simulate_ivp

REAL = tsmdob.load_preset("lee2025-real")
PLANT_SRC = Path(plant_pkg.__file__).parent
SRC = PLANT_SRC.parent


def _pair():
    return REAL.replace(drive=Drive("pull_pull"), tendon=dataclasses.replace(REAL.tendon, pretension_N=3.0))


def test_registered_models_are_final_and_their_bases_abstract():
    assert {"stall", "dynamic", "stall_reduced", "pull_pull_stall", "pull_pull_dynamic"} <= set(PLANT_MODELS)
    for name, cls in PLANT_MODELS.items():
        if cls.__module__.startswith("tsmdob."):
            assert getattr(cls, "__final__", False), f"{name}: {cls.__name__} is not marked final"
        assert not inspect.isabstract(cls), name
        for base in cls.__mro__[1:]:
            if issubclass(base, PlantModel) and base is not PlantModel:
                assert inspect.isabstract(base), f"{cls.__name__} derives from the concrete {base.__name__}"


def _functions(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef):
            yield node


def test_no_plant_method_exists_only_to_raise():
    for path in sorted(PLANT_SRC.glob("*.py")):
        for fn in _functions(path):
            body = [s for s in fn.body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant))]
            assert not (len(body) == 1 and isinstance(body[0], ast.Raise)), f"{path.name}:{fn.lineno} {fn.name}"


@pytest.mark.parametrize("folder", ["plant", "codegen", "sim"])
def test_no_behaviour_branches_on_the_coupling_name(folder):
    """``x.coupling == "dynamic"`` and the like: the plant says what it is by its class and
    its declared properties (``shaft_inertia``), not by the string."""
    for path in sorted((SRC / folder).glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                sides = [node.left, *node.comparators]
                named = any(isinstance(s, ast.Attribute) and s.attr == "coupling" for s in sides)
                literal = any(isinstance(s, ast.Constant) and isinstance(s.value, str) for s in sides)
                assert not (named and literal), f"{path.name}:{node.lineno}"


def test_capabilities_say_what_a_model_cannot_do():
    caps = {name: (plant_model(REAL if "pull" not in name else _pair(), name).ode_reference,
                   plant_model(REAL if "pull" not in name else _pair(), name).linear_chain)
            for name in ("stall", "dynamic", "stall_reduced", "pull_pull_stall", "pull_pull_dynamic")}
    assert caps == {"stall": (True, True), "dynamic": (True, True), "stall_reduced": (False, True),
                    "pull_pull_stall": (False, False), "pull_pull_dynamic": (True, False)}
    assert not hasattr(plant_model(REAL, "stall_reduced"), "rhs_factory")
    with pytest.raises(ValueError, match=r"'stall_reduced' has no smooth right-hand side.*coupling = 'stall'"):
        simulate_ivp(REAL, "pi", 1.0, 1e-3, coupling="stall_reduced")
    with pytest.raises(ValueError, match=r"'pull_pull_stall' has no smooth right-hand side"):
        simulate_ivp(_pair(), "pi", 1.0, 1e-3, coupling="stall")
    with pytest.raises(ValueError, match=r"'pull_pull_dynamic' has no linear chain model"):
        chain_growth_rate(_pair(), "pi", coupling="dynamic")
