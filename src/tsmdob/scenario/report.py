"""The metrics table that the CLI prints."""

from __future__ import annotations

__all__ = ["format_metrics"]


def format_metrics(metrics: dict) -> str:
    """The metrics of :func:`run_scenario` as a text table, one column per controller, with a note
    on negative tensions."""
    keys = ["rms_error_N", "max_error_N", "rms_deviation_from_nominal_N", "rms_voltage_V",
            "peak_current_A", "limit_cycle_amplitude_N", "limit_cycle_frequency_Hz", "wall_time_s",
            "rms_voltage_noise_V", "saturated_fraction"]
    keys = [k for k in keys if any(k in m for m in metrics.values())]
    head = f"{'metric':<32s}" + "".join(f"{k:>14s}" for k in metrics)
    lines = [head, "-" * len(head)]
    for k in keys:
        row = f"{k:<32s}"
        for m in metrics.values():
            val = m.get(k)
            row += f"{'-':>14s}" if val is None else f"{val:>14.4g}"
        lines.append(row)
    for name, m in metrics.items():
        if m.get("negative_tension"):
            lines.append(f"note: {name}: a tension went below zero (min {m['min_tension_N']:.3g} N); "
                         "the paper's springs push")
    return "\n".join(lines)
