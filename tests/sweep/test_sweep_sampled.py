"""tsmdob sweep on a scenario with [sampling]: every drawn plant in the sampled-data loop
(the rig structures that read the encoder included), its row the sampled loop's own run."""

from pathlib import Path

import numpy as np
import pytest

from tsmdob.scenario import load_scenario
from tsmdob.sim.sampled import simulate_sampled
from tsmdob.sweep.runner import sweep
from tsmdob.sweep.sampling import draw_samples, sample_plant

RIG = Path(__file__).parents[2] / "docs" / "examples" / "rig_cascade.toml"


def test_a_sweep_of_the_rig_runs_the_sampled_loop(tmp_path):
    cfg = tmp_path / "rig.toml"
    cfg.write_text(RIG.read_text().replace("duration_s = 1.0", "duration_s = 0.03") + "\n[sweep]\nstep_s = 1e-5\n")
    df = sweep(cfg, samples=2, out_dir=tmp_path / "out", workers=1, echo=lambda *a: None)
    assert len(df) == 2 and (df["cascade_pi_status"] == "ok").all()
    # the row of sample 1 is the sampled loop's run of its drawn plant (rms of F_ext - r, numpy)
    s = load_scenario(cfg)
    import json
    spec = json.loads((tmp_path / "out" / "sweep.json").read_text())
    (_, vals, _), = draw_samples(spec, [1])
    res = simulate_sampled(sample_plant(s.params, vals), s.controllers()["cascade_pi"], s.reference, s.duration_s,
                           settings=s.sampling, coupling="dynamic", step_s=1e-5, output_dt_s=s.output_dt_s,
                           nominal=s.nominal)
    e = res.channels["force"] - res.channels["reference"]
    row = df[df["sample_id"] == 1].iloc[0]
    assert row["cascade_pi_rms_error_N"] == pytest.approx(float(np.sqrt(np.mean(e ** 2))), rel=1e-12)
