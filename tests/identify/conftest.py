"""Synthetic rig logs made by tsmdob's own simulator, each simulated once noise-free per
session; the tests add seeded sensor noise to them."""

import dataclasses

import pytest

import tsmdob
from tsmdob.identify import plan_excitation
from tsmdob.sim import OpenLoop, PiecewiseLinear, simulate


def _truth(**tendon):
    """A plant that is not a preset: lee2025-real with mu_c = 0.12 (lambda = 0.1885),
    efficiency 0.58 and R_a = 2.9 ohm."""
    p = tsmdob.load_preset("lee2025-real")
    return p.replace(friction=dataclasses.replace(p.friction, coulomb_coefficient=0.12),
                     motor=dataclasses.replace(p.motor, efficiency=0.58, resistance_ohm=2.9),
                     tendon=dataclasses.replace(p.tendon, **tendon), name="truth")


@pytest.fixture(scope="session")
def truth():
    return _truth()


@pytest.fixture(scope="session")
def truth_pretensioned():
    return _truth(pretension_N=20.0)


def _replay(params, plan, coupling):
    ref = PiecewiseLinear(tuple(plan.time), tuple(plan["voltage_V"]))
    return simulate(params, OpenLoop(), ref, plan.duration_s, coupling=coupling, step_s=2e-6, output_dt_s=5e-5)


@pytest.fixture(scope="session")
def staircase_run(truth):
    """A rising staircase (the pulling branch only) on the reduced stall plant, 50 ms."""
    plan = plan_excitation("staircase", truth, duration_s=0.05, seed=3)
    return _replay(truth, plan, "stall_reduced")


@pytest.fixture(scope="session")
def pull_release_run(truth_pretensioned):
    """Two pull-and-release cycles on the full stall plant with T_0 = 20 N, 80 ms."""
    plan = plan_excitation("pull_release", truth_pretensioned, duration_s=0.08)
    return _replay(truth_pretensioned, plan, "stall")
