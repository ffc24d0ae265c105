"""simulate() as a user calls it: results, files, references, errors."""

import math

import numpy as np
import pytest

import tsmdob
from tsmdob.sim import (
    PI,
    PIDOB,
    Chirp,
    CsvReference,
    MultiSine,
    OpenLoop,
    PiecewiseLinear,
    Ramp,
    SimulationError,
    SimulationResult,
    Sine,
    Step,
    Sum,
    paper_demo_reference,
    reference_from_dict,
    simulate,
)

REAL = tsmdob.load_preset("lee2025-real")
NOM = tsmdob.load_preset("lee2025-nominal")


@pytest.fixture(scope="module")
def run():
    return simulate(REAL, PIDOB.from_params(NOM), Step(5.0), 0.005, record_states=True)


def test_result_channels_and_units(run):
    f = 20
    n = len(run.time)
    assert n == round(0.005 / 5e-5) + 1
    for name in ("reference", "force", "voltage", "d_hat", "current", "tension_in"):
        assert run[name].shape == (n,)
    for name in ("tension", "friction", "dahl", "position", "velocity"):
        assert run[name].shape == (n, f)
    assert run.units["force"] == "N" and run.units["voltage"] == "V" and run.units["current"] == "A"
    # F_ext = rho_r T_out / h, eq. (3) at rest
    np.testing.assert_allclose(run.force, run.tension_out * 0.01 / 0.05, rtol=1e-12)
    # F_d,i = z_i N_i with N_i = (phi/2)(T_{i-1} + T_i), T_0 = T_in
    left = np.column_stack([run.tension_in, run.tension[:, :-1]])
    phi = 0.2 / (0.4 / math.pi * 20)
    np.testing.assert_allclose(run.friction, run.dahl * phi / 2 * (left + run.tension), atol=1e-12)
    assert run.meta["controller"] == "pi_dob" and not run.negative_tension


def test_csv_columns_pandas_and_npz(run, tmp_path):
    cols = ["time_s", "reference_N", "force_N", "voltage_V", "disturbance_estimate_V", "current_A",
            "tension_in_N", "proximal_displacement_m", "distal_displacement_m"] + [
                f"tension_{i}_N" for i in range(1, 21)] + [f"friction_{i}_N" for i in range(1, 21)]
    df = run.to_pandas()
    assert list(df.columns) == cols
    path = run.save(tmp_path / "r.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header == cols
    back = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(back[:, 2], run.force, rtol=1e-9, atol=1e-12)
    npz = SimulationResult.load(run.save(tmp_path / "r.npz"))
    np.testing.assert_array_equal(npz.tension, run.tension)
    assert npz.meta == run.meta
    with pytest.raises(ValueError, match="must end in .csv or .npz"):
        run.save(tmp_path / "r.txt")
    assert not list(tmp_path.glob("*.tmp"))


def test_plot_returns_figure(run):
    import matplotlib.figure

    import tsmdob.plots  # noqa: F401  (SimulationResult.plot draws with tsmdob.plots)

    fig = run.plot()
    assert isinstance(fig, matplotlib.figure.Figure)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    np.testing.assert_array_equal(lines["F_ext"].get_xdata(), run.time)  # the plotted data is the run's
    np.testing.assert_array_equal(lines["F_ext"].get_ydata(), run.force)
    assert "N" in fig.axes[0].get_ylabel()


def test_negative_tension_is_flagged():
    # open loop with a negative voltage: the motor pushes the tendon
    res = simulate(REAL, OpenLoop(), Step(-1.0), 0.002)
    assert res.negative_tension
    assert res.meta["min_tension_N"] < 0
    assert res.meta["first_negative_tension_s"] < 1e-4


def test_divergence_stops_with_time_and_state():
    # the dynamic coupling with Table 4's PI is unstable (EQUATIONS.md; tsmdob analyze)
    with pytest.raises(SimulationError) as info:
        simulate(REAL, PI.from_params(NOM), Step(5.0), 0.1, coupling="dynamic")
    err = info.value
    assert 0.0 < err.time_s < 0.1
    assert {"current_A", "tension_in_N", "q_m", "z"} <= set(err.state)
    assert "tensions had gone negative" in str(err)


def test_no_nans_are_returned():
    res = simulate(REAL, PI.from_params(NOM), paper_demo_reference(), 0.01)
    for name, val in res.channels.items():
        assert np.all(np.isfinite(val)), name


@pytest.mark.parametrize("kwargs,match", [
    ({"duration_s": -1.0}, r"duration_s must be > 0, got -1\.0"),
    ({"step_s": 0.0}, r"step_s must be > 0, got 0\.0"),
    ({"coupling": "rigid"}, r"coupling must be one of stall, dynamic, pull_pull_stall, .*, got 'rigid'"),
    ({"controller": "pid"}, r"controller must be one of open_loop, pi, pi_dob, p_dob, .*got 'pid'"),
    ({"reference": "5"}, r"reference must be"),
    ({"step_s": 1.0, "duration_s": 0.1}, r"step_s must be <= duration_s"),
])
def test_bad_arguments(kwargs, match):
    args = {"controller": "pi", "reference": 1.0, "duration_s": 0.001} | kwargs
    with pytest.raises(ValueError, match=match):
        simulate(REAL, **args)


def test_named_controllers_use_nominal_design():
    a = simulate(REAL, "pi_dob", 5.0, 0.002, nominal=NOM)
    b = simulate(REAL, PIDOB.from_params(NOM), Step(5.0), 0.002)
    np.testing.assert_array_equal(a.force, b.force)


def test_references_evaluate():
    t = np.array([0.0, 0.05, 0.1, 0.2, 0.25])
    np.testing.assert_allclose(Step(2.0, time_s=0.1)(t), [0, 0, 2, 2, 2])
    np.testing.assert_allclose(Ramp(final=4.0, end_s=0.2, start_s=0.1)(t), [0, 0, 0, 4, 4])
    np.testing.assert_allclose(Sine(1.0, 5.0, start_s=0.2)(t), [0, 0, 0, 0, 1.0], atol=1e-12)
    np.testing.assert_allclose(MultiSine((1.0, 2.0), (5.0, 2.5))(t),
                               np.sin(2 * np.pi * 5 * t) + 2 * np.sin(2 * np.pi * 2.5 * t))
    c = Chirp(1.0, 1.0, 11.0, 1.0)
    tt = np.linspace(0, 1, 5)
    np.testing.assert_allclose(c(tt), np.sin(2 * np.pi * (tt + 5 * tt**2)))
    np.testing.assert_allclose(PiecewiseLinear((0.0, 0.1), (0.0, 1.0))(t), [0, 0.5, 1, 1, 1])
    demo = paper_demo_reference()
    assert demo(0.05) == pytest.approx(2.5) and demo(0.15) == pytest.approx(5.0)
    assert demo(0.25) == pytest.approx(5.0 + 3.0 * math.sin(2 * math.pi * 5 * 0.05))


def test_reference_dict_round_trip_and_csv(tmp_path):
    for ref in (Step(1.0, 0.1), Ramp(2.0, 0.3), Sine(1.0, 3.0, offset=2.0), MultiSine((1.0,), (2.0,)),
                Chirp(1.0, 1.0, 10.0, 0.5), PiecewiseLinear((0.0, 1.0), (0.0, 2.0)),
                paper_demo_reference()):
        back = reference_from_dict(ref.to_dict())
        t = np.linspace(0, 1, 11)
        np.testing.assert_array_equal(back(t), ref(t))
    path = tmp_path / "r.csv"
    path.write_text("time_s,reference_N\n0,0\n0.1,1\n0.2,3\n")
    ref = CsvReference(str(path))
    np.testing.assert_allclose(ref([0.05, 0.15, 1.0]), [0.5, 2.0, 3.0])
    assert reference_from_dict(ref.to_dict())(0.15) == pytest.approx(2.0)


@pytest.mark.parametrize("build,match", [
    (lambda: reference_from_dict({"kind": "square"}), r"reference\.kind must be one of"),
    (lambda: reference_from_dict({"kind": "step", "amplitude": 1.0, "width": 2}),
     r"unknown key reference\.width"),
    (lambda: Ramp(1.0, end_s=0.0), r"reference\.end_s must be > start_s"),
    (lambda: Sine(1.0, -2.0), r"reference\.frequency_Hz must be > 0, got -2\.0"),
    (lambda: PiecewiseLinear((0.0, 0.0), (1.0, 2.0)), r"strictly increasing"),
    (lambda: CsvReference("/nonexistent.csv"), r"reference\.path must be an existing CSV"),
    (lambda: Sum(()), r"reference\.parts must be a non-empty list"),
])
def test_bad_references(build, match):
    with pytest.raises(ValueError, match=match):
        build()


def test_plot_without_the_output_layer_says_what_to_import():
    # the simulation layer does not import tsmdob.plots; result.plot() names what to do
    import subprocess
    import sys

    code = ("import sys, tsmdob; from tsmdob.sim import SimulationResult\n"
            "r = SimulationResult({'time': [0.0, 1.0]}, {'time': 's'}, {})\n"
            "try:\n    r.plot()\nexcept RuntimeError as e:\n    print(e)\n"
            "print('tsmdob.plots' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "import tsmdob.plots" in out and out.strip().endswith("False")
