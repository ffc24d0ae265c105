"""tsmdob design's objectives: weights by name, the Pareto filter against brute force,
and a Pareto run whose front is non-dominated among what the search scored."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tsmdob.design import design
from tsmdob.design.objectives import OBJECTIVES, pareto_front, parse_weights, weighted


def _brute_force_front(p):
    keep = []
    for i, a in enumerate(p):
        if not np.all(np.isfinite(a)):
            continue
        if not any(np.all(b <= a) and np.any(b < a) for j, b in enumerate(p) if j != i and np.all(np.isfinite(b))):
            keep.append(i)
    return keep


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[st.sampled_from([0.0, 1.0, 2.0, 3.0, np.nan])] * 3), min_size=1, max_size=12))
def test_pareto_front_is_the_brute_force_front(rows):
    p = np.array(rows, float)
    assert list(pareto_front(p)) == _brute_force_front(p)


def test_weights_by_name_and_the_default_score_is_the_tracking_error():
    vals = {"tracking": 0.07, "disturbance": 0.4, "noise": 0.5, "limit_cycle": 0.003}
    w = parse_weights(None, {})
    assert w == {"tracking": 1.0, "disturbance": 0.0, "noise": 0.0, "limit_cycle": 0.0}
    assert weighted(vals, w) == 0.07
    w = parse_weights("disturbance=0.5, noise=2", {"weight_tracking": 1.0})
    assert weighted(vals, w) == pytest.approx(0.07 + 0.2 + 1.0, rel=1e-15)
    with pytest.raises(ValueError, match="OBJECTIVE one of tracking, disturbance, noise, limit_cycle.*'speed=1'"):
        parse_weights("speed=1", {})
    with pytest.raises(ValueError, match="the weight of noise must be a number, got 'x'"):
        parse_weights("noise=x", {})
    with pytest.raises(ValueError, match="design.weight_noise"):
        parse_weights("noise=-1", {})
    with pytest.raises(ValueError, match="at least one of"):
        parse_weights("tracking=0", {})


@pytest.mark.slow
def test_a_pareto_run_returns_a_non_dominated_verified_front(tmp_path, gate_scenario):
    cfg = tmp_path / "s.toml"
    cfg.write_text(gate_scenario + "design_step_s = 1e-5\ngate_candidates = 1\npareto_max = 3\n")
    out = tmp_path / "d"
    res = design(cfg, "pi", samples=1, seed=0, maxiter=2, popsize=3, local_maxfev=2, screen_samples=1,
                 weights="tracking=1,disturbance=0.2", pareto=True, out_dir=out, keep_failing=True,
                 echo=lambda *a: None, progress=None)
    assert res.settings["weight_disturbance"] == 0.2
    assert 1 <= len(res.pareto) <= 3
    pool = [h for h in res.history if h["score"] < 1e3 and h["scored_on"] == "stall"]
    keys = ("tracking.rms_error_N.worst", "disturbance.peak_deviation_N.worst", "noise.voltage_noise_V.worst")
    for m in res.pareto:  # no design the search scored on the full plant beats a member in all three
        a = np.array([m["tracking"], m["disturbance"], m["noise"]])
        assert not any(np.all(b <= a) and np.any(b < a) for b in (np.array([h[k] for k in keys]) for h in pool))
        assert isinstance(m["verified"], bool) and m["verification"]
    assert [m["tracking"] for m in res.pareto] == sorted(m["tracking"] for m in res.pareto)
    csv = (out / "pareto.csv").read_text().splitlines()
    assert csv[0].split(",")[-len(OBJECTIVES) - 3:] == ["scored_on", *OBJECTIVES, "verified", "verification"]
    assert len(csv) == 1 + len(res.pareto)
    assert len(json.loads((out / "report.json").read_text())["pareto"]) == len(res.pareto)
    assert "Pareto front of the search" in (out / "report.md").read_text()
    # pareto_max caps the front: every member is on the brute-force front of the pool
    pool_pts = np.array([[h[k] for k in keys] for h in pool])
    front_rows = {tuple(pool_pts[i]) for i in _brute_force_front(pool_pts)}
    assert all((m["tracking"], m["disturbance"], m["noise"]) in front_rows for m in res.pareto)
