"""``tsmdob export-c``: a scenario's sampled-data controller as C99."""

from __future__ import annotations

from ..control.contract import capabilities_of
from ..control.discrete import DiscreteController, SampledSettings
from .config import load_scenario

__all__ = ["export_controller_c"]


def export_controller_c(path, out_dir, *, real="double", echo=print):
    """The scenario's PI+DOB (or its first controller with discrete blocks) as C99;
    sampling settings absent from the file take the defaults of :class:`SampledSettings`
    (10 kHz, ZOH, no limit)."""
    from ..codegen import export_c

    s = load_scenario(path)
    ctrls = s.controllers()
    exportable = [c for c in ctrls.values() if capabilities_of(c).exportable]
    if not exportable:
        raise ValueError(f"export-c needs a controller with discrete blocks (pi, pi_dob), got "
                         f"simulation.controller = {s.controller!r}")
    ctrl = ctrls.get("pi_dob", exportable[0])
    sampling = s.sampling or SampledSettings()
    dc = DiscreteController.build(ctrl, sampling)
    paths = export_c(dc, out_dir, real=real, nominal=s.design)
    echo(f"wrote {', '.join(p.name for p in paths)} to {out_dir} ({dc.kind}, T_s = {sampling.sample_time_s} s, "
         f"{sampling.method}, {real})")
    return paths
