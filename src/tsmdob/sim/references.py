"""Reference signals r(t) in N: step, ramp, sine, multi-sine, chirp, piecewise
linear, from CSV, and sums of these. Each is a frozen, validated dataclass that
evaluates vectorised (``ref(t)``) and round-trips through a config table
(``to_dict`` / :func:`reference_from_dict`)."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..params import validate as v

__all__ = ["Reference", "Step", "Ramp", "Sine", "MultiSine", "Chirp", "PiecewiseLinear",
           "CsvReference", "Sum", "reference_from_dict", "paper_demo_reference"]


class Reference:
    """Base: subclasses define ``kind`` and ``__call__(t)``."""

    kind = ""

    def __call__(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def to_dict(self) -> dict:
        """The reference as a TOML-ready table (``kind`` and its fields); :func:`reference_from_dict` reads it back."""
        d = {"kind": self.kind}
        for f in fields(self):
            val = getattr(self, f.name)
            if isinstance(val, tuple):
                val = [x.to_dict() if isinstance(x, Reference) else x for x in val]
            d[f.name] = val
        return d


def _t(t):
    return np.asarray(t, float)


@dataclass(frozen=True)
class Step(Reference):
    """r = initial for t < time_s, initial + amplitude after."""

    amplitude: float
    time_s: float = 0.0
    initial: float = 0.0
    kind = "step"

    def __post_init__(self):
        object.__setattr__(self, "amplitude", v.real("reference.amplitude", self.amplitude))
        object.__setattr__(self, "time_s", v.nonnegative("reference.time_s", self.time_s))
        object.__setattr__(self, "initial", v.real("reference.initial", self.initial))

    def __call__(self, t):
        return np.where(_t(t) >= self.time_s, self.initial + self.amplitude, self.initial)


@dataclass(frozen=True)
class Ramp(Reference):
    """From ``initial`` at start_s to ``final`` at end_s, held outside."""

    final: float
    end_s: float
    start_s: float = 0.0
    initial: float = 0.0
    kind = "ramp"

    def __post_init__(self):
        for name in ("final", "initial"):
            object.__setattr__(self, name, v.real(f"reference.{name}", getattr(self, name)))
        object.__setattr__(self, "start_s", v.nonnegative("reference.start_s", self.start_s))
        object.__setattr__(self, "end_s", v.real("reference.end_s", self.end_s))
        if not self.end_s > self.start_s:
            raise ValueError(f"reference.end_s must be > start_s ({self.start_s}), got {self.end_s}")

    def __call__(self, t):
        s = np.clip((_t(t) - self.start_s) / (self.end_s - self.start_s), 0.0, 1.0)
        return self.initial + (self.final - self.initial) * s


@dataclass(frozen=True)
class Sine(Reference):
    """offset + amplitude sin(2 pi frequency (t - start_s) + phase), zero before start_s."""

    amplitude: float
    frequency_Hz: float
    offset: float = 0.0
    phase_rad: float = 0.0
    start_s: float = 0.0
    kind = "sine"

    def __post_init__(self):
        for name in ("amplitude", "offset", "phase_rad"):
            object.__setattr__(self, name, v.real(f"reference.{name}", getattr(self, name)))
        object.__setattr__(self, "frequency_Hz", v.positive("reference.frequency_Hz",
                                                            self.frequency_Hz))
        object.__setattr__(self, "start_s", v.nonnegative("reference.start_s", self.start_s))

    def __call__(self, t):
        t = _t(t)
        val = self.offset + self.amplitude * np.sin(
            2 * math.pi * self.frequency_Hz * (t - self.start_s) + self.phase_rad)
        return np.where(t >= self.start_s, val, 0.0)


@dataclass(frozen=True)
class MultiSine(Reference):
    """offset + sum_j amplitudes[j] sin(2 pi frequencies[j] t + phases[j])."""

    amplitudes: tuple[float, ...]
    frequencies_Hz: tuple[float, ...]
    phases_rad: tuple[float, ...] = ()
    offset: float = 0.0
    kind = "multisine"

    def __post_init__(self):
        a = tuple(v.real(f"reference.amplitudes[{j}]", x) for j, x in enumerate(self.amplitudes))
        fr = tuple(v.positive(f"reference.frequencies_Hz[{j}]", x)
                   for j, x in enumerate(self.frequencies_Hz))
        ph = tuple(v.real(f"reference.phases_rad[{j}]", x) for j, x in enumerate(self.phases_rad))
        if not a or len(a) != len(fr) or (ph and len(ph) != len(a)):
            raise ValueError(f"reference.amplitudes, frequencies_Hz (and phases_rad) must have the "
                             f"same non-zero length, got {len(a)}, {len(fr)}, {len(ph)}")
        object.__setattr__(self, "amplitudes", a)
        object.__setattr__(self, "frequencies_Hz", fr)
        object.__setattr__(self, "phases_rad", ph or (0.0,) * len(a))
        object.__setattr__(self, "offset", v.real("reference.offset", self.offset))

    def __call__(self, t):
        t = _t(t)
        out = np.full_like(t, self.offset)
        for a, fr, ph in zip(self.amplitudes, self.frequencies_Hz, self.phases_rad, strict=True):
            out = out + a * np.sin(2 * math.pi * fr * t + ph)
        return out


@dataclass(frozen=True)
class Chirp(Reference):
    """Linear chirp from f0 to f1 over duration_s: offset + amplitude sin(phase(t))."""

    amplitude: float
    f0_Hz: float
    f1_Hz: float
    duration_s: float
    offset: float = 0.0
    kind = "chirp"

    def __post_init__(self):
        for name in ("amplitude", "offset"):
            object.__setattr__(self, name, v.real(f"reference.{name}", getattr(self, name)))
        for name in ("f0_Hz", "f1_Hz", "duration_s"):
            object.__setattr__(self, name, v.positive(f"reference.{name}", getattr(self, name)))

    def __call__(self, t):
        t = np.clip(_t(t), 0.0, self.duration_s)
        rate = (self.f1_Hz - self.f0_Hz) / self.duration_s
        return self.offset + self.amplitude * np.sin(2 * math.pi * (self.f0_Hz * t + 0.5 * rate * t * t))


@dataclass(frozen=True)
class PiecewiseLinear(Reference):
    """Linear interpolation through (times_s, values); held constant outside."""

    times_s: tuple[float, ...]
    values: tuple[float, ...]
    kind = "piecewise_linear"

    def __post_init__(self):
        t = tuple(v.real(f"reference.times_s[{j}]", x) for j, x in enumerate(self.times_s))
        y = tuple(v.real(f"reference.values[{j}]", x) for j, x in enumerate(self.values))
        if len(t) < 1 or len(t) != len(y):
            raise ValueError(f"reference.times_s and values must have the same non-zero length, "
                             f"got {len(t)} and {len(y)}")
        if any(b <= a for a, b in zip(t, t[1:], strict=False)):
            raise ValueError(f"reference.times_s must be strictly increasing, got {list(t)}")
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "values", y)

    def __call__(self, t):
        return np.interp(_t(t), self.times_s, self.values)


@dataclass(frozen=True)
class CsvReference(Reference):
    """A signal from a CSV file with a header: columns ``time_s`` and ``column``
    (default ``reference_N``), linearly interpolated."""

    path: str
    column: str = "reference_N"
    kind = "csv"

    def __post_init__(self):
        path = Path(self.path)
        if not path.is_file():
            raise ValueError(f"reference.path must be an existing CSV file, got {self.path!r}")
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            cols = reader.fieldnames or []
            for need in ("time_s", self.column):
                if need not in cols:
                    raise ValueError(f"reference.path: {path} has no column {need!r} "
                                     f"(columns: {cols})")
            rows = [(float(r["time_s"]), float(r[self.column])) for r in reader]
        inner = PiecewiseLinear(tuple(r[0] for r in rows), tuple(r[1] for r in rows))
        object.__setattr__(self, "_inner", inner)

    def __call__(self, t):
        return self._inner(t)

    def to_dict(self):
        """The reference as a TOML-ready table: ``kind``, ``path`` and ``column``."""
        return {"kind": self.kind, "path": self.path, "column": self.column}


@dataclass(frozen=True)
class Sum(Reference):
    """The sum of several references."""

    parts: tuple[Reference, ...]
    kind = "sum"

    def __post_init__(self):
        parts = tuple(reference_from_dict(p) if isinstance(p, dict) else p for p in self.parts)
        if not parts or not all(isinstance(p, Reference) for p in parts):
            raise ValueError(f"reference.parts must be a non-empty list of references, got {self.parts!r}")
        object.__setattr__(self, "parts", parts)

    def __call__(self, t):
        return sum(p(t) for p in self.parts)


KINDS = {c.kind: c for c in (Step, Ramp, Sine, MultiSine, Chirp, PiecewiseLinear, CsvReference, Sum)}


def reference_from_dict(d: dict) -> Reference:
    """Build a reference from a config table with a ``kind`` key."""
    if not isinstance(d, dict) or "kind" not in d:
        raise ValueError(f"reference must be a table with a 'kind' key, got {d!r}")
    kind = d["kind"]
    if kind not in KINDS:
        raise ValueError(f"reference.kind must be one of {', '.join(KINDS)}, got {kind!r}")
    cls = KINDS[kind]
    names = [f.name for f in fields(cls)]
    args = {key: val for key, val in d.items() if key != "kind"}
    unknown = sorted(set(args) - set(names))
    if unknown:
        raise ValueError(f"unknown key reference.{unknown[0]} for kind {kind!r} "
                         f"(allowed: {', '.join(names)})")
    for key, val in args.items():
        if isinstance(val, list):
            args[key] = tuple(val)
    try:
        return cls(**args)
    except TypeError as exc:
        raise ValueError(f"reference of kind {kind!r}: {exc}") from None


def paper_demo_reference() -> Sum:
    """tsmdob's default for reproducing Figure 4 (the paper gives no r(t)): a 0.1 s ramp
    0 -> 5 N, hold to 0.2 s, then 5 + 3 sin(2 pi 5 (t - 0.2)) N. It pulls and loosens."""
    return Sum((Ramp(final=5.0, end_s=0.1), Sine(amplitude=3.0, frequency_Hz=5.0, start_s=0.2)))
