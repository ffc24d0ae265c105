"""Engine options as objects (issue 22, item 6): ``FixedStep``, ``Adaptive`` and
``Recording`` give the runs the keywords give, bit for bit; an object together with a
keyword it replaces is refused, naming both; bad values name the field."""

import numpy as np
import pytest

import tsmdob
from tsmdob.sim import PI, Adaptive, FixedStep, Recording, Step, simulate
from tsmdob.sim.engine import prepare
from tsmdob.sim.options import engine_keywords, recording_keywords

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")
CTRL = PI.from_params(NOM)


def _same(a, b):
    assert list(a.channels) == list(b.channels)
    for name in a.channels:
        np.testing.assert_array_equal(a.channels[name], b.channels[name], err_msg=name)


def test_a_fixed_step_object_is_the_step_keyword():
    a = simulate(REAL, CTRL, Step(2.0), 0.002, engine=FixedStep(2e-6), output_dt_s=1e-5)
    b = simulate(REAL, CTRL, Step(2.0), 0.002, step_s=2e-6, output_dt_s=1e-5)
    _same(a, b)
    # and it is not the default step: the option reached the engine
    c = simulate(REAL, CTRL, Step(2.0), 0.002, output_dt_s=1e-5)
    assert np.max(np.abs(a.force - c.force)) > 0.0


def test_an_adaptive_object_is_the_adaptive_keywords():
    a = simulate(REAL, CTRL, Step(2.0), 0.01, engine=Adaptive(1e-6, error_tol_N=1e-2, max_step_s=6.4e-5),
                 output_dt_s=1e-5)
    b = simulate(REAL, CTRL, Step(2.0), 0.01, adaptive=True, error_tol_N=1e-2, max_step_s=6.4e-5, output_dt_s=1e-5)
    _same(a, b)
    # it did choose its steps: far fewer than the 10 000 of 1 us
    assert a.meta["steps"] == b.meta["steps"] and a.meta["steps"] < 5000


def test_a_recording_object_is_the_recording_keywords():
    a = simulate(REAL, CTRL, Step(2.0), 0.001, recording=Recording(every_s=2e-5, level=2))
    b = simulate(REAL, CTRL, Step(2.0), 0.001, output_dt_s=2e-5, record_states=True)
    _same(a, b)
    assert np.allclose(np.diff(a.time), 2e-5) and a.position.shape == (len(a.time), REAL.tendon.segments)
    lean = simulate(REAL, CTRL, Step(2.0), 0.001, recording=Recording(every_s=2e-5, level=0))
    assert "tension" not in lean.channels and "force" in lean.channels
    np.testing.assert_array_equal(lean.force, a.force)


def test_prepare_takes_the_option_objects():
    a = prepare(REAL, CTRL, Step(2.0), 0.001, engine=Adaptive(2e-6, 1e-4, 1.28e-4), recording=Recording(1e-5))
    b = prepare(REAL, CTRL, Step(2.0), 0.001, step_s=2e-6, adaptive=True, error_tol_N=1e-4, max_step_s=1.28e-4,
                output_dt_s=1e-5)
    np.testing.assert_array_equal(a.settings, b.settings)
    assert (a.max_level, a.every, a.step_s) == (b.max_level, b.every, b.step_s) == (6, 5, 2e-6)


def test_an_option_object_with_the_keyword_it_replaces_is_refused():
    with pytest.raises(ValueError, match=r"step_s = 2e-06 and engine = FixedStep\(step_s=1e-06\) both set the "
                                         r"engine: give one"):
        simulate(REAL, CTRL, 1.0, 1e-3, step_s=2e-6, engine=FixedStep())
    with pytest.raises(ValueError, match=r"adaptive = True and engine = FixedStep"):
        prepare(REAL, CTRL, 1.0, 1e-3, adaptive=True, engine=FixedStep())
    with pytest.raises(ValueError, match=r"record_states = True and recording = Recording\(every_s=None, level=1\) "
                                         r"both set the recording"):
        simulate(REAL, CTRL, 1.0, 1e-3, record_states=True, recording=Recording())
    with pytest.raises(ValueError, match=r"output_dt_s = 1e-05 and recording"):
        prepare(REAL, CTRL, 1.0, 1e-3, output_dt_s=1e-5, recording=Recording())
    with pytest.raises(ValueError, match="engine must be a FixedStep or an Adaptive .*got 'adaptive'"):
        simulate(REAL, CTRL, 1.0, 1e-3, engine="adaptive")
    with pytest.raises(ValueError, match="recording must be a Recording .*got 1e-05"):
        simulate(REAL, CTRL, 1.0, 1e-3, recording=1e-5)


def test_bad_option_values_name_the_field_the_value_and_the_rule():
    with pytest.raises(ValueError, match=r"FixedStep.step_s must be > 0, got -1"):
        FixedStep(-1)
    with pytest.raises(ValueError, match=r"Adaptive.error_tol_N must be > 0, got 0"):
        Adaptive(error_tol_N=0.0)
    with pytest.raises(ValueError, match=r"Adaptive.max_step_s must be >= Adaptive.step_s \(2e-06\), got 1e-06"):
        Adaptive(2e-6, max_step_s=1e-6)
    with pytest.raises(ValueError, match=r"Recording.level must be one of 0, 1, 2, got 3"):
        Recording(level=3)
    with pytest.raises(ValueError, match=r"Recording.level must be one of 0, 1, 2, got True"):
        Recording(level=True)
    with pytest.raises(ValueError, match=r"Recording.every_s must be > 0"):
        Recording(every_s=0.0)


def test_the_keyword_forms():
    # without an object the keywords pass through as given (prepare checks them)
    assert engine_keywords(None, step_s=3e-6) == {"step_s": 3e-6, "adaptive": False, "error_tol_N": 1e-3,
                                                  "max_step_s": None}
    assert engine_keywords(FixedStep(5e-6)) == {"step_s": 5e-6, "adaptive": False, "error_tol_N": 1e-3,
                                                "max_step_s": None}
    assert engine_keywords(Adaptive(1e-6, 2e-4)) == {"step_s": 1e-6, "adaptive": True, "error_tol_N": 2e-4,
                                                     "max_step_s": None}
    assert recording_keywords(None, 1e-5, True) == (1e-5, 2)
    assert recording_keywords(None) == (None, 1)
    assert recording_keywords(Recording(3e-5, 0)) == (3e-5, 0)


def test_simulate_batch_takes_the_engine_as_an_object():
    """simulate_batch(engine=Adaptive(...)) is its keyword run, bit for bit; both at once
    is refused, naming both."""
    from tsmdob.sim import simulate_batch

    plants = [REAL, REAL.replace(name="copy")]
    a = simulate_batch(plants, CTRL, 1.0, 2e-3, engine=Adaptive(error_tol_N=1e-3))
    b = simulate_batch(plants, CTRL, 1.0, 2e-3, adaptive=True, error_tol_N=1e-3)
    np.testing.assert_array_equal(a.channels["force"], b.channels["force"])
    with pytest.raises(ValueError, match=r"step_s = 2e-06 and engine = Adaptive"):
        simulate_batch(plants, CTRL, 1.0, 2e-3, step_s=2e-6, engine=Adaptive())
