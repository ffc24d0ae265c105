"""The rig log format: a CSV file of time series with SI units in the column names.

A log is a CSV file with a header line and one row per sample::

    time_s,voltage_V,current_A,force_N
    0.0,0.0,0.0,0.0
    2e-05,3.0,0.02,0.0012
    ...

``time_s`` is required; any of the other columns of :data:`LOG_COLUMNS` may be
present. Lines starting with ``#`` are comments. Every value must be a finite number,
``time_s`` strictly increasing, and a log at least :data:`MIN_SAMPLES` rows long.
Several files are several experiments (or several sheath configurations): each is read
on its own. Only numpy and the :mod:`csv` module are used, so pandas stays optional.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..outputs import write_file

__all__ = ["LOG_COLUMNS", "MIN_SAMPLES", "RigLog", "LogError", "read_log", "write_log"]

#: The columns a log may hold, with what each one is (SI units in the names).
LOG_COLUMNS = {
    "time_s": "sample time, s (required, strictly increasing)",
    "voltage_V": "motor voltage v_m, V (the input of P(s), eq. (8))",
    "current_A": "armature current i_a, A",
    "force_N": "distal contact force F_ext = rho_r T_out / h, N (eq. (3) at rest)",
    "tension_in_N": "proximal tendon tension T_in, N",
    "tension_out_N": "distal tendon tension T_out, N",
    "motor_angle_rad": "motor pulley angle theta_l, rad, positive when pulling (the tendon moves toward the motor)",
    "proximal_displacement_m": "tendon displacement at the motor end, m, positive toward the motor "
                               "(the elongation delta(l) against a fixed distal end)",
}
#: The fewest samples a log may have.
MIN_SAMPLES = 20


class LogError(ValueError):
    """A log that cannot be used; the message names the file, the column, the value and the rule."""


def _frozen(a):
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class RigLog:
    """One experiment: named columns (1-D float arrays over ``time_s``) from one file.

    Parameters
    ----------
    columns : mapping of column name (a key of :data:`LOG_COLUMNS`) to a 1-D array;
        ``time_s`` is required.
    source : where the log came from (a path), used in error messages.

    Raises
    ------
    LogError
        If a column is unknown, ``time_s`` is missing or not strictly increasing, a value
        is not finite, the columns differ in length or there are fewer than
        :data:`MIN_SAMPLES` rows.
    """

    columns: Mapping[str, np.ndarray]
    source: str = field(default="log")

    def __post_init__(self):
        src = self.source
        cols = dict(self.columns)
        unknown = [c for c in cols if c not in LOG_COLUMNS]
        if unknown:
            raise LogError(f"{src}: unknown column {unknown[0]!r} (allowed: {', '.join(LOG_COLUMNS)})")
        if "time_s" not in cols:
            raise LogError(f"{src}: missing column 'time_s' (every log needs the sample times)")
        if len(cols) < 2:
            raise LogError(f"{src}: has only 'time_s'; a log needs at least one signal of "
                           f"{', '.join(c for c in LOG_COLUMNS if c != 'time_s')}")
        out = {}
        n = None
        for name, data in cols.items():
            a = np.asarray(data, dtype=float)
            if a.ndim != 1:
                raise LogError(f"{src}: column {name!r} must be 1-D, got shape {a.shape}")
            if n is None:
                n = a.size
            elif a.size != n:
                raise LogError(f"{src}: column {name!r} has {a.size} rows, 'time_s' has {n}")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise LogError(f"{src}: column {name!r} row {bad[0] + 1} must be a finite number, "
                               f"got {float(a[bad[0]])!r}")
            out[name] = _frozen(a)
        t = out["time_s"]
        if t.size < MIN_SAMPLES:
            raise LogError(f"{src}: must have at least {MIN_SAMPLES} rows, got {t.size}")
        steps = np.diff(t)
        bad = np.flatnonzero(steps <= 0.0)
        if bad.size:
            k = bad[0] + 1
            raise LogError(f"{src}: column 'time_s' must be strictly increasing, got {float(t[k])!r} at row {k + 1} "
                           f"after {float(t[k - 1])!r}")
        ordered = {c: out[c] for c in LOG_COLUMNS if c in out}
        object.__setattr__(self, "columns", MappingProxyType(ordered))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name) -> bool:
        return name in self.columns

    @property
    def time(self) -> np.ndarray:
        """``time_s``, s."""
        return self.columns["time_s"]

    @property
    def duration_s(self) -> float:
        """Last minus first sample time, s."""
        return float(self.time[-1] - self.time[0])

    def require(self, *names: str, purpose: str) -> None:
        """Check that the log has the named columns.

        Parameters
        ----------
        *names : column names, each a key of :data:`LOG_COLUMNS`; a tuple of names
            means "any one of these".
        purpose : what the columns are for, shown in the error.

        Raises
        ------
        LogError
            Naming the first missing column (or group) and the columns the log has.
        """
        for name in names:
            group = name if isinstance(name, tuple) else (name,)
            if not any(g in self.columns for g in group):
                want = " or ".join(repr(g) for g in group)
                raise LogError(f"{self.source}: {purpose} needs the column {want}, which is missing "
                               f"(the log has {', '.join(self.columns)})")


def _number(text: str, src: str, column: str, row: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise LogError(f"{src}: column {column!r} row {row} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise LogError(f"{src}: column {column!r} row {row} must be a finite number, got {text!r}")
    return value


def read_log(path) -> RigLog:
    """Read a rig log (the format of :mod:`tsmdob.identify.log`) with strict checks.

    Parameters
    ----------
    path : str or os.PathLike
        A CSV file with a header line naming columns of :data:`LOG_COLUMNS`.

    Returns
    -------
    RigLog
        The columns as read-only float arrays, in the order of :data:`LOG_COLUMNS`.

    Raises
    ------
    LogError
        One line naming the file and what is wrong with it: no such file, an unknown or
        repeated column, a missing ``time_s``, a row of the wrong length, a value that is
        not a finite number, times not strictly increasing, too few rows.
    """
    path = Path(path)
    src = str(path)
    try:
        with path.open(newline="") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except FileNotFoundError:
        raise LogError(f"{src}: no such file") from None
    except IsADirectoryError:
        raise LogError(f"{src}: is a directory, not a CSV log") from None
    except UnicodeDecodeError:
        raise LogError(f"{src}: not a text file (a log is CSV text)") from None
    if not lines:
        raise LogError(f"{src}: is empty (a log needs a header line and at least {MIN_SAMPLES} rows)")
    rows = list(csv.reader(lines))
    header = [h.strip() for h in rows[0]]
    seen = set()
    for h in header:
        if h not in LOG_COLUMNS:
            raise LogError(f"{src}: unknown column {h!r} (allowed: {', '.join(LOG_COLUMNS)})")
        if h in seen:
            raise LogError(f"{src}: column {h!r} appears twice")
        seen.add(h)
    data = np.empty((len(rows) - 1, len(header)))
    for j, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise LogError(f"{src}: row {j + 1} has {len(row)} values, the header names {len(header)} columns")
        for c, text in enumerate(row):
            data[j, c] = _number(text.strip(), src, header[c], j + 1)
    return RigLog({h: data[:, c] for c, h in enumerate(header)}, source=src)


def write_log(log: RigLog | Mapping[str, np.ndarray], path, *, overwrite: bool = False) -> Path:
    """Write a log as CSV (the format :func:`read_log` reads); written to a temporary
    file first, so a failure leaves nothing half-written, and never over an existing file
    unless ``overwrite`` (a rig log is not replaced by mistake).

    Parameters
    ----------
    log : RigLog or mapping of column name to 1-D array (checked as a :class:`RigLog`).
    path : str or os.PathLike
        The CSV file to write.
    overwrite : bool, default False
        Replace ``path`` if it exists.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    LogError
        If ``log`` is not a valid log.
    ValueError
        If ``path`` exists and ``overwrite`` is False, or is a folder, or its folder does not exist.
    """
    if not isinstance(log, RigLog):
        log = RigLog(log, source=str(path))
    path = Path(path)
    names = list(log.columns)
    data = np.column_stack([log[c] for c in names])

    def write(tmp):
        with tmp.open("w") as fh:
            np.savetxt(fh, data, delimiter=",", header=",".join(names), comments="", fmt="%.12g")

    return write_file(path, write, option="path", overwrite=overwrite)
