"""Output folders and files that never lie: the one place every command writes through.

A run writes into a temporary folder next to its target (``.<name>.<random>.tmp``) and
moves its files into place only when it has finished, so a failure or Ctrl-C leaves the
target as it was and no partial folder behind. A target that holds another run's
outputs is refused before any work unless ``overwrite`` is given; it is then cleared
(only if tsmdob made it: each run leaves a ``.tsmdob-run.json`` listing its files, and
a folder without one is never cleared). ``files`` lists only this run's files.

Resumable runs (sweeps, comparisons) stage in ``.<name>.partial`` instead, which a
failure or Ctrl-C keeps when it holds finished work, so ``resume`` can finish it; the
target itself still only ever holds a finished run.

Single files (``tsmdob identify --out``, ``--plan``) go through :func:`write_file`: refused
if the file exists, unless ``overwrite``; written to a temporary name and renamed.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path

__all__ = ["OutputFolder", "staged", "write_file", "check_file", "MARKER"]

#: the file naming the run that made a folder (and its files); a folder without it is never cleared
MARKER = ".tsmdob-run.json"


def _where(option: str, target: Path) -> str:
    return f"{option} {str(target)!r}"


def _contents(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.is_dir() else []


class OutputFolder:
    """A run's output folder, as a context manager: ``path`` is where the run writes;
    leaving the block without an error moves the files to ``target`` (clearing it first
    with ``overwrite``); an error or Ctrl-C removes the temporary folder.

    Parameters
    ----------
    target : str or path-like
        The folder the run's outputs end up in.
    option : str, default "--out"
        The command-line option (or Python argument) named in error messages.
    overwrite : bool, default False
        Replace the outputs of another run in ``target`` (without it such a folder is refused).
    command : str, optional
        The command recorded in the folder's ``.tsmdob-run.json``.
    resumable : bool, default False
        Stage in ``.<name>.partial``, kept after a failure when ``keep(path)`` says it
        holds finished work, so the run can be resumed.
    resume : bool, default False
        With ``resumable``: continue the kept ``.<name>.partial``, or the finished run in
        ``target`` (which is moved back to the staging folder until the run ends).
    keep : callable, optional
        ``keep(path) -> bool``: whether a failed resumable run's folder is worth keeping.

    Raises
    ------
    ValueError
        Before any work: ``target`` is a file, its folder cannot be made, it holds files
        of another run (without ``overwrite``) or files tsmdob did not write, or an
        unfinished resumable run is waiting (without ``resume`` or ``overwrite``).
    """

    def __init__(self, target, *, option: str = "--out", overwrite: bool = False, command: str = "",
                 resumable: bool = False, resume: bool = False, keep: Callable[[Path], bool] | None = None):
        self.target = Path(target)
        self._abs = self.target.absolute()  # staging goes beside it, also for "." or "out/.."
        if self._abs.resolve().name:
            self._abs = self._abs.resolve()
        self.option, self.overwrite, self.command = option, bool(overwrite), command
        self.resumable, self.resume, self.keep = resumable, bool(resume), keep
        self.path: Path | None = None
        self.files: list[Path] = []
        #: set by a run that stopped before its end: the target is left as it was (a resumable run's
        #: staging folder is kept to resume)
        self.incomplete = False
        self._entered = False
        self._from_target = False

    @property
    def partial_path(self) -> Path:
        """The staging folder of a resumable run: ``.<name>.partial`` next to the target."""
        return self._abs.parent / f".{self._abs.name}.partial"

    def check(self) -> None:
        """Refuse the target before any work (see the class's Raises)."""
        t, where = self.target, _where(self.option, self.target)
        if not self._abs.name:
            raise ValueError(f"{where} is the root folder; choose a folder for the outputs")
        if t.exists() and not t.is_dir():
            raise ValueError(f"{where} exists and is not a folder (a file); choose a folder")
        resuming = self.resumable and self.resume
        if self.resumable and self.partial_path.exists() and not (self.resume or self.overwrite):
            raise ValueError(f"{where}: an unfinished run is kept in {str(self.partial_path)!r}; finish it with "
                             "--resume (resume=True), or pass --overwrite (overwrite=True) to start again")
        held = [n for n in _contents(t) if n != MARKER]
        ours = (t / MARKER).exists() or (t / "sweep.json").exists()
        if held and not (resuming and ours):
            if not self.overwrite:
                listed = ", ".join(held[:4]) + (", ..." if len(held) > 4 else "")
                raise ValueError(f"{where} already holds the outputs of another run ({listed}); pass --overwrite "
                                 "(overwrite=True) to replace them, or choose another folder")
            if not (t / MARKER).exists():
                raise ValueError(f"{where} holds files tsmdob did not write (no {MARKER}); it is not cleared even "
                                 "with --overwrite: empty it or choose another folder")

    def __enter__(self) -> OutputFolder:
        if self._entered:
            raise RuntimeError("an OutputFolder is used once")
        self._entered = True
        self.check()
        t, where = self._abs, _where(self.option, self.target)
        try:
            t.parent.mkdir(parents=True, exist_ok=True)
            if self.resumable:
                p = self.partial_path
                if p.exists() and not self.resume:
                    shutil.rmtree(p)  # --overwrite: start again
                if self.resume and not p.exists() and _contents(t) and ((t / MARKER).exists()
                                                                         or (t / "sweep.json").exists()):
                    os.rename(t, p)  # a finished run to resume: it is moved back at the end
                    self._from_target = True
                p.mkdir(exist_ok=True)
                self.path = p
            else:
                self.path = Path(tempfile.mkdtemp(prefix=f".{t.name}.", suffix=".tmp", dir=t.parent))
        except OSError as exc:
            raise ValueError(f"{where}: cannot make a folder there ({exc.strerror or exc})") from None
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            if self._from_target:  # a finished run that could not be resumed: back where it was
                os.rename(self.path, self._abs)
            elif not (self.resumable and self.keep is not None and self.keep(self.path)):
                shutil.rmtree(self.path, ignore_errors=True)
            return False
        if self.incomplete:  # nothing to move: a resumable run keeps its folder to resume, another drops it
            if not self.resumable:
                shutil.rmtree(self.path, ignore_errors=True)
            return False
        self._commit()
        return False

    def _commit(self) -> None:
        src, t = self.path, self._abs
        rel = sorted(p.relative_to(src) for p in src.rglob("*") if p.is_file() and p.name != MARKER)
        (src / MARKER).write_text(json.dumps({"command": self.command, "files": [str(r) for r in rel]}, indent=1))
        if t.exists():
            for p in t.iterdir():  # another run's outputs: check() allowed this (overwrite, or only a marker)
                shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
            for p in src.iterdir():
                os.replace(p, t / p.name)
            src.rmdir()
        else:
            os.rename(src, t)
        self.path = self.target
        self.files = [self.target / r for r in rel]

    def __truediv__(self, name) -> Path:
        return self.path / name


def staged(out, **kwargs):
    """A context manager for ``out``: an :class:`OutputFolder` already open (a command that
    opened it before its work) is used as is; a path gets a new one (``kwargs``)."""
    if isinstance(out, OutputFolder):
        return nullcontext(out)
    return OutputFolder(out, **kwargs)


def check_file(path, *, option: str = "--out", overwrite: bool = False, suffix: str | None = None) -> Path:
    """An output file checked before any work: the suffix, an existing folder, not a folder
    itself, and not an existing file unless ``overwrite``."""
    out = Path(path)
    where = _where(option, out)
    if suffix is not None and out.suffix != suffix:
        raise ValueError(f"{option} must end in {suffix}, got {str(path)!r}")
    if out.is_dir():
        raise ValueError(f"{where} is a folder; give a file name")
    if not out.parent.is_dir():
        raise ValueError(f"{where}: the folder {str(out.parent)!r} does not exist")
    if out.exists() and not overwrite:
        raise ValueError(f"{where} already exists; pass --overwrite (overwrite=True) to replace it, or choose "
                         "another name")
    return out


def write_file(path, write: Callable[[Path], object] | str, *, option: str = "--out", overwrite: bool = False,
               suffix: str | None = None) -> Path:
    """Write one file through a temporary name and a rename: ``write(tmp_path)`` or a text;
    refused (see :func:`check_file`) if it exists unless ``overwrite``. Returns the path."""
    out = check_file(path, option=option, overwrite=overwrite, suffix=suffix)
    fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp" + out.suffix, dir=out.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        if isinstance(write, str):
            tmp.write_text(write)
        else:
            write(tmp)
        if out.exists() and not overwrite:  # made by someone else while this run worked
            raise ValueError(f"{_where(option, out)} appeared while this run worked; not replaced")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return out
