"""The uncertainty set of a sweep and its seeded draws."""

from __future__ import annotations

import numpy as np

from ..robust.uncertainty import PhysicalUncertainty, latin_hypercube, with_physical_values
from ..scenario import Scenario, scenario_from_dict

__all__ = ["uncertainty_set", "draw_samples", "sample_plant"]


def uncertainty_set(s: Scenario, margin: float) -> PhysicalUncertainty:
    """The scenario's ``[uncertainty]`` box as given (``margin`` unused), or else the box
    spanned by its plant and nominal values, widened by ``margin``."""
    return s.uncertainty_set(margin)


def draw_samples(spec: dict, ids) -> list[tuple[int, dict, str]]:
    """(sample id, physical parameter values, seed text) for the given ids."""
    s = scenario_from_dict(spec["scenario"])
    unc = uncertainty_set(s, spec["margin"])
    root = np.random.SeedSequence(spec["seed"])
    out = []
    if spec["method"] == "lhs":
        u_all = latin_hypercube(np.random.default_rng(root), spec["samples"], len(unc.intervals))
    children = root.spawn(spec["samples"])
    for i in ids:
        if spec["method"] == "lhs":
            u = u_all[i]
            seed_text = f"{spec['seed']}:lhs:{i}"
        else:
            u = np.random.default_rng(children[i]).random(len(unc.intervals))
            seed_text = f"{spec['seed']}:spawn:{i}"
        out.append((i, unc.values_at(u), seed_text))
    return out


def sample_plant(base, vals: dict):
    """The scenario's plant with one sample's physical parameter values."""
    return with_physical_values(base, vals).replace(name="sample")
