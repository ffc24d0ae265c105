"""Simulation results: named channels with units, pandas, CSV/NPZ and plots."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

__all__ = ["SimulationResult", "SimulationError", "set_result_plotter"]

#: What :meth:`SimulationResult.plot` draws with: set by :mod:`tsmdob.plots` when it is
#: imported (to its ``plot_tracking``), so that this layer does not import the output layer.
RESULT_PLOTTER = {"plot": None}


def set_result_plotter(plot) -> None:
    """Make ``plot(result, ax=None, **kw) -> Figure`` what :meth:`SimulationResult.plot`
    calls (:mod:`tsmdob.plots` installs ``plot_tracking`` when imported)."""
    if not callable(plot):
        raise ValueError(f"the result plotter must be callable, got {plot!r}")
    RESULT_PLOTTER["plot"] = plot


class SimulationError(RuntimeError):
    """A run that went bad: carries the time and the state at which it stopped."""

    def __init__(self, message: str, time_s: float, state: dict, hint: str = ""):
        self.time_s = time_s
        self.state = state
        shown = ", ".join(f"{k}={np.array2string(np.asarray(v), precision=6, threshold=8)}"
                          for k, v in state.items())
        super().__init__(f"{message} at t = {time_s:.9g} s{hint}" + (f"; state: {shown}" if state else ""))


def _frozen_array(a):
    a = np.array(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class SimulationResult:
    """Channels (1-D arrays over ``time``) and their units, plus run metadata.

    Scalar channels: time, reference, force (F_ext), voltage (u), d_hat, current,
    tension_in; per segment (2-D, time x f): tension (T_1..T_f, T_f = T_out),
    friction (F_d,i), dahl (z_i), and when recorded position (q_i, displacement from
    rest) and velocity; a plant model may declare more (``theta``, ``omega`` for the
    dynamic coupling).

    A result is not changed after it is made: channels are read-only arrays and the
    mappings are read-only views; :meth:`replace` gives a new result.
    """

    channels: Mapping[str, np.ndarray]
    units: Mapping[str, str]
    meta: Mapping = field(default_factory=dict)
    #: the engine state at the end of the run ([q, v, z] per segment, i_a, theta_l,
    #: omega_l, controller states): ``simulate(..., initial_state=result)`` continues from it
    final_state: np.ndarray | None = None

    def __post_init__(self):
        missing = sorted(set(self.channels) - set(self.units))
        if missing:
            raise ValueError(f"channels {missing} have no unit")
        object.__setattr__(self, "channels", MappingProxyType({k: _frozen_array(v) for k, v in self.channels.items()}))
        object.__setattr__(self, "units", MappingProxyType(dict(self.units)))
        object.__setattr__(self, "meta", MappingProxyType(dict(self.meta)))
        if self.final_state is not None:
            object.__setattr__(self, "final_state", _frozen_array(self.final_state))

    def replace(self, *, channels=None, units=None, meta=None) -> SimulationResult:
        """A new result with channels, units and metadata added or replaced."""
        return SimulationResult({**self.channels, **(channels or {})}, {**self.units, **(units or {})},
                                {**self.meta, **(meta or {})}, self.final_state)

    def __getitem__(self, name):
        return self.channels[name]

    def __getattr__(self, name):
        ch = self.__dict__.get("channels", {})
        if name in ch:
            return ch[name]
        raise AttributeError(name)

    @property
    def segments(self) -> int:
        """f, the number of tendon segments recorded."""
        return self.channels["tension"].shape[1]

    @property
    def tension_out(self) -> np.ndarray:
        """T_out = T_f, the distal spring's tension at each sample, N."""
        return self.channels["tension"][:, -1]

    @property
    def negative_tension(self) -> bool:
        """True if any tension (T_in or T_i) went below zero: the paper's springs push."""
        return self.meta.get("first_negative_tension_s") is not None

    # ---- tables -------------------------------------------------------------
    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns, in order."""
        c = self.channels
        f = self.segments
        cols = {
            "time_s": c["time"], "reference_N": c["reference"], "force_N": c["force"],
            "voltage_V": c["voltage"], "disturbance_estimate_V": c["d_hat"],
            "current_A": c["current"], "tension_in_N": c["tension_in"],
        }
        for name in ("proximal_displacement", "distal_displacement"):
            if name in c:
                cols[f"{name}_m"] = c[name]
        cols.update({f"tension_{i + 1}_N": c["tension"][:, i] for i in range(f)})
        cols.update({f"friction_{i + 1}_N": c["friction"][:, i] for i in range(f)})
        return cols

    def to_pandas(self):
        """A ``pandas.DataFrame`` with the CSV columns (pandas is an optional extra)."""
        try:
            import pandas as pd
        except ImportError as exc:  # pragma: no cover
            raise ImportError("to_pandas needs pandas: pip install 'tsmdob[pandas]'") from exc
        return pd.DataFrame(self.columns())

    def save(self, path) -> Path:
        """Write ``.csv`` (the columns of :meth:`columns`) or ``.npz`` (every channel and
        the metadata); written to a temporary file first."""
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        if path.suffix == ".csv":
            cols = self.columns()
            data = np.column_stack(list(cols.values()))
            with tmp.open("w") as fh:
                np.savetxt(fh, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
        elif path.suffix == ".npz":
            with tmp.open("wb") as fh:
                extra = {} if self.final_state is None else {"__final_state__": self.final_state}
                np.savez_compressed(fh, **self.channels, **extra,
                                    __units__=json.dumps(dict(self.units)), __meta__=json.dumps(dict(self.meta)))
        else:
            raise ValueError(f"path must end in .csv or .npz, got {str(path)!r}")
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path) -> SimulationResult:
        """Read a result written by :meth:`save` as ``.npz``."""
        with np.load(path) as data:
            channels = {k: data[k] for k in data.files if not k.startswith("__")}
            units = json.loads(str(data["__units__"]))
            meta = json.loads(str(data["__meta__"]))
            final = data["__final_state__"] if "__final_state__" in data.files else None
        return cls(channels, units, meta, final)

    def plot(self, ax=None, **kw):
        """r and F_ext against time, drawn by :func:`tsmdob.plots.plot_tracking` (import
        :mod:`tsmdob.plots` first; see there for the Figure-4 layout)."""
        plot = RESULT_PLOTTER["plot"]
        if plot is None:
            raise RuntimeError("SimulationResult.plot draws with tsmdob.plots, which is not imported: "
                               "`import tsmdob.plots` first, or call tsmdob.plots.plot_tracking(result)")
        return plot(self, ax=ax, **kw)
