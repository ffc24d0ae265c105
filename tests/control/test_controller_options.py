"""Controller options: a factory takes the options it declares, and any other raises a
ValueError naming the option, its value and the known options (a misspelt option used to
be dropped silently, and PI.from_params(nominal, kp=5.0) ignored kp)."""

import re

import pytest

import tsmdob
from tsmdob.control import CONTROLLERS, PDOB, PI, PIDOB, register_controller
from tsmdob.scenario import Scenario
from tsmdob.sim import Step

NOM = tsmdob.load_preset("lee2025-nominal")
BUILT_IN_OPTIONS = {"open_loop": (), "pi": (), "pi_dob": ("nominal_model",), "p_dob": ("nominal_model",),
                    "capstan_ff": (), "pi_capstan_ff": (), "pi_dob_capstan_ff": ("nominal_model",),
                    "hysteresis_ff": (), "pi_hysteresis_ff": ()}


def test_pi_from_params_refuses_a_gain_it_would_ignore():
    with pytest.raises(ValueError, match=re.escape("controller 'pi' has no option 'kp' (got kp = 5.0); "
                                                   "its options: none")):
        PI.from_params(NOM, kp=5.0)


@pytest.mark.parametrize("cls, name", [(PIDOB, "pi_dob"), (PDOB, "p_dob")])
def test_a_dob_names_the_misspelt_option_its_value_and_the_known_one(cls, name):
    with pytest.raises(ValueError, match=re.escape(f"controller {name!r} has no option 'nominal_modle' "
                                                   "(got nominal_modle = 'dynamic'); its options: nominal_model")):
        cls.from_params(NOM, nominal_modle="dynamic")
    assert cls.from_params(NOM, nominal_model="compliance_aware").nominal_model == "compliance_aware"


def test_the_built_in_controllers_declare_their_options():
    assert {name: CONTROLLERS[name].options for name in BUILT_IN_OPTIONS} == BUILT_IN_OPTIONS


@pytest.mark.parametrize("name", sorted(BUILT_IN_OPTIONS))
def test_every_registered_factory_refuses_an_unknown_option(name):
    with pytest.raises(ValueError, match=rf"controller {name!r} has no option 'gain' \(got gain = 2\.0\)"):
        CONTROLLERS[name].factory(NOM, None, gain=2.0)
    for option in CONTROLLERS[name].options:  # and takes its own
        ctrl = CONTROLLERS[name].factory(NOM, None, **{option: "compliance_aware"})
        assert "compliance_aware" in repr(ctrl)


def test_a_registered_factory_takes_the_options_it_declares():
    seen = {}

    def factory(design, q=None, **options):
        seen.update(options)
        return PI.from_params(design)

    try:
        register_controller("opt_demo", factory)  # a catch-all declares no option
        with pytest.raises(ValueError, match="its options: none"):
            CONTROLLERS["opt_demo"].factory(NOM, None, gain=1.0)
        register_controller("opt_demo", factory, options=("gain",))
        CONTROLLERS["opt_demo"].factory(NOM, None, gain=1.0)
        assert seen == {"gain": 1.0}
        with pytest.raises(ValueError, match="'gian'.*its options: gain"):
            CONTROLLERS["opt_demo"].factory(NOM, None, gian=1.0)
    finally:
        CONTROLLERS.pop("opt_demo", None)


def test_a_scenario_gives_nominal_model_to_the_controllers_that_take_it():
    s = Scenario(params=tsmdob.load_preset("lee2025-real"), reference=Step(5.0), controller=("pi", "pi_dob", "p_dob"),
                 nominal=NOM, nominal_model="compliance_aware")
    ctrls = s.controllers()
    assert isinstance(ctrls["pi"], PI)
    assert ctrls["pi_dob"].nominal_model == ctrls["p_dob"].nominal_model == "compliance_aware"
