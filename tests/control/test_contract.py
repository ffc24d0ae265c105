"""The controller contract written down (tsmdob.control.contract): what each built-in
controller declares is what it does, and the tools ask the declaration."""

import numpy as np
import pytest

import tsmdob
from tsmdob.control import (
    CONTROLLERS,
    PDOB,
    PI,
    PIDOB,
    Capabilities,
    Controller,
    OpenLoop,
    capabilities_of,
    loop_of,
)
from tsmdob.control.dob import pi_controller_ss
from tsmdob.design.tune import STRUCTURES

NOM = tsmdob.load_preset("lee2025-nominal")
BUILT = {name: CONTROLLERS[name].factory(NOM) for name in ("open_loop", "pi", "pi_dob", "p_dob", "capstan_ff",
                                                           "pi_capstan_ff", "pi_dob_capstan_ff", "hysteresis_ff",
                                                           "pi_hysteresis_ff")}


@pytest.mark.parametrize("name", sorted(BUILT))
def test_a_built_in_controller_declares_what_its_methods_do(name):
    ctrl = BUILT[name]
    caps = ctrl.capabilities
    assert isinstance(ctrl, Controller) and isinstance(caps, Capabilities)
    assert caps.discrete == hasattr(ctrl, "discrete_blocks")
    assert caps.sampled == hasattr(ctrl, "sampled_controller")
    assert caps.feedforward == hasattr(ctrl, "feedforward_voltage")
    # C export runs the discrete blocks, or the encoder form of a controller reading the encoder
    assert not caps.exportable or caps.discrete or (hasattr(ctrl, "export_form") and not caps.force_only)
    assert caps.dob == (name in ("pi_dob", "p_dob", "pi_dob_capstan_ff"))
    assert caps.continuous == (name != "pi_dob_capstan_ff")  # a DOB with feedforward runs sampled only
    assert (loop_of(ctrl) is None) == (name in ("open_loop", "capstan_ff", "hysteresis_ff"))


def test_the_loop_is_the_one_the_certificate_was_given_before():
    ctrl = PIDOB.from_params(NOM)
    C, Q, Pn = loop_of(ctrl)
    w = 1j * np.logspace(0, 5, 7)
    np.testing.assert_allclose(C(w), ctrl.pi.tf()(w))
    assert Q is ctrl.q
    N, D = ctrl.nominal_polys()
    np.testing.assert_allclose(Pn(w), np.polyval(N, w) / np.polyval(D, w))
    assert loop_of(PI(0.1, 1000.0)).Q is None and loop_of(BUILT["pi_dob_capstan_ff"]).Q == BUILT["pi_dob"].q
    assert loop_of(OpenLoop()) is None
    kp = loop_of(PDOB.from_params(NOM)).C
    assert kp(1j) == pytest.approx(NOM.controller.proportional_gain_V_per_N)


def test_design_tunes_only_what_the_controller_declares_tunable():
    for name, st in STRUCTURES.items():
        ctrl = BUILT[st.controller] if st.controller in BUILT else CONTROLLERS[st.controller].factory(NOM)
        assert set(st.bounds) <= set(ctrl.capabilities.tunable), name


class Undeclared:
    """A controller written before the contract had capabilities: kind and state_space()."""

    kind = "p_only"

    def state_space(self):
        """u = 0.1 e."""
        return pi_controller_ss(0.1, 0.0)


def test_an_undeclared_controller_is_read_from_its_methods_and_a_bad_declaration_is_named():
    caps = capabilities_of(Undeclared())
    assert caps == Capabilities(continuous=True)
    assert loop_of(Undeclared()) is None  # nothing to certify, tune or export

    class Bad(Undeclared):
        capabilities = {"dob": True}

    with pytest.raises(ValueError, match=r"controller.capabilities must be a tsmdob.control.Capabilities, "
                                         r"got \{'dob': True\}"):
        capabilities_of(Bad())
