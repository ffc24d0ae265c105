"""Re-running one sample of a finished sweep."""

from __future__ import annotations

from pathlib import Path

from ..scenario import scenario_from_dict
from .runner import spec_engine, sweep_controllers
from .sampling import draw_samples, sample_plant
from .store import load_sweep, read_spec

__all__ = ["replay"]


def replay(out_dir, sample_id: int, echo=print):
    """Re-run one sample of a finished sweep with its controllers; writes
    ``replay-<id>.png`` (the Figure-4 layout for PI and PI+DOB) and returns (metrics,
    recorded row)."""
    import matplotlib.pyplot as plt

    from ..control.controllers import PI
    from ..plots import results_figure
    from ..sim.metrics import nominal_response, run_metrics
    from ..sim.simulate import simulate

    out_dir = Path(out_dir)
    spec = read_spec(out_dir)
    df = load_sweep(out_dir)
    sample_id = int(sample_id)
    if sample_id not in set(df["sample_id"]):
        raise ValueError(f"sample_id {sample_id} is not in the sweep at {str(out_dir)!r} "
                         f"(0 .. {int(df['sample_id'].max())})")
    row = df.loc[df["sample_id"] == sample_id].iloc[0]
    s = scenario_from_dict(spec["scenario"])
    (_, vals, _), = draw_samples(spec, [sample_id])
    plant = sample_plant(s.params, vals)
    ctrls = s.controllers()
    results, metrics = {}, {}
    for key in sweep_controllers(s):
        res = simulate(plant, ctrls[key], s.reference, s.duration_s, **spec_engine(spec, s.coupling),
                       output_dt_s=s.output_dt_s, disturbance=s.disturbance)
        y_n = nominal_response(s.design, PI.from_params(s.design), res.time, res.reference)
        results[key], metrics[key] = res, run_metrics(res, y_n, s.tail_fraction)
    fig = results_figure(results)
    fig.suptitle(f"sweep sample {sample_id}")
    path = out_dir / f"replay-{sample_id}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    for key in results:
        echo(f"{key}: rms error {metrics[key]['rms_error_N']:.6g} N (recorded {row[f'{key}_rms_error_N']:.6g} N)")
    echo(f"wrote {path}")
    return metrics, row
