"""Disturbances of Figure 2 for any run: d, added to the plant's input voltage, and v,
added to the measured F_ext (a signal and/or seeded white noise).

The DOB exists to reject d; with these a run shows how well it does. In the engine, d
enters through the voltage input (the plant sees u + d, the controller and its Q filter
see u) and v through the measurement input (the controller sees y + v; ``force`` stays
the true F_ext)."""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass

import numpy as np

from ..params import validate as v
from .references import Reference, Step, reference_from_dict

__all__ = ["Disturbance", "disturbance_from_dict"]


def _signal(name, sig):
    if sig is None or isinstance(sig, Reference) or callable(sig):
        return sig
    if isinstance(sig, numbers.Real) and not isinstance(sig, bool):
        return Step(float(sig))
    raise ValueError(f"disturbance.{name} must be a reference signal, a callable of t or a number, got {sig!r}")


@dataclass(frozen=True)
class Disturbance:
    """``input_V``: d(t) in V, added to the plant's input; ``measurement_N``: v(t) in N,
    added to the measured force; ``noise_std_N``: white Gaussian noise on the
    measurement, one sample per engine step (so its bandwidth is 1/(2 step_s); for a
    sensor sampled at T_s use the sampled-data loop's noise), seeded by ``noise_seed``."""

    input_V: Reference | None = None
    measurement_N: Reference | None = None
    noise_std_N: float = 0.0
    noise_seed: int = 0

    def __post_init__(self):
        object.__setattr__(self, "input_V", _signal("input_V", self.input_V))
        object.__setattr__(self, "measurement_N", _signal("measurement_N", self.measurement_N))
        object.__setattr__(self, "noise_std_N", v.nonnegative("disturbance.noise_std_N", self.noise_std_N))
        object.__setattr__(self, "noise_seed", v.whole("disturbance.noise_seed", self.noise_seed, 0))

    def input_voltage(self, t) -> np.ndarray:
        """d on the time points ``t`` [V]."""
        return np.zeros(np.shape(t)) if self.input_V is None else _finite("input_V", self.input_V(t), t)

    def measurement(self, t) -> np.ndarray:
        """v on the time points ``t`` [N], the noise included."""
        out = np.zeros(np.shape(t)) if self.measurement_N is None else _finite(
            "measurement_N", self.measurement_N(t), t)
        if self.noise_std_N > 0:
            out = out + np.random.default_rng(self.noise_seed).normal(0.0, self.noise_std_N, np.shape(t))
        return out

    def to_dict(self) -> dict:
        """The disturbance as TOML-ready tables; ``ValueError`` if a field is a plain callable."""
        out = {}
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if isinstance(val, Reference):
                out[f.name] = val.to_dict()
            elif val is not None and not callable(val):
                out[f.name] = val
            elif val is not None:
                raise ValueError(f"disturbance.{f.name} is a plain callable and cannot be written to a file")
        return out


def _finite(name, x, t):
    x = np.asarray(x, float)
    if x.shape != np.shape(t) or not np.all(np.isfinite(x)):
        raise ValueError(f"disturbance.{name} must give one finite value per time point")
    return x


def disturbance_from_dict(table: dict) -> Disturbance:
    """A :class:`Disturbance` from a ``[disturbance]`` table: ``input_V`` and
    ``measurement_N`` are signal tables of the kinds of ``[reference]``."""
    args = dict(v.table_of("disturbance", table, (f.name for f in dataclasses.fields(Disturbance))))
    for key in ("input_V", "measurement_N"):
        if key in args:
            try:
                args[key] = reference_from_dict(args[key])
            except ValueError as exc:
                raise ValueError(str(exc).replace("reference", f"disturbance.{key}", 1)) from None
    return Disturbance(**args)
