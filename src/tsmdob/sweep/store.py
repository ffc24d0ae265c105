"""The sweep's folder: ``sweep.json`` (the settings) at the top and one Parquet file per
chunk in its ``data/`` subfolder, each written under a temporary name and renamed.

The chunks have a folder of their own so that ``pandas.read_parquet("<out>/data")`` and
``dask.dataframe.read_parquet("<out>/data")`` read them directly: the figures, JSON and
text at the top are not Parquet files. The temporary name starts with a dot, which
pyarrow's dataset discovery skips."""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["chunk_path", "chunk_files", "write_chunk", "has_chunks", "load_sweep", "write_spec", "read_spec",
           "SPEC_NAME", "DATA_DIR"]

SPEC_NAME = "sweep.json"
#: the subfolder of the Parquet chunks (``pandas.read_parquet("<out>/data")``)
DATA_DIR = "data"


def chunk_path(out_dir, chunk: int) -> Path:
    """The path of chunk number ``chunk`` in the sweep folder ``out_dir``."""
    return Path(out_dir) / DATA_DIR / f"chunk-{chunk:05d}.parquet"


def chunk_files(out_dir) -> list[Path]:
    """The stored chunks of the sweep folder ``out_dir``, in chunk order (a folder written
    before chunks moved to ``data/`` has them at the top, and is read too)."""
    out_dir = Path(out_dir)
    return sorted((out_dir / DATA_DIR).glob("chunk-*.parquet")) or sorted(out_dir.glob("chunk-*.parquet"))


def write_chunk(out_dir, chunk: int, rows: list[dict]) -> Path:
    """Write ``rows`` as chunk ``chunk`` (Parquet, through a temporary file) and return its path."""
    import pandas as pd

    path = chunk_path(out_dir, chunk)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".chunk-{chunk:05d}.parquet.tmp"
    pd.DataFrame(rows).to_parquet(tmp, index=False)
    os.replace(tmp, path)
    return path


def has_chunks(out_dir) -> bool:
    """True if ``out_dir`` exists and holds at least one chunk."""
    return bool(chunk_files(out_dir))


def write_spec(out_dir, spec: dict):
    """Write the sweep's settings ``spec`` to ``sweep.json`` in ``out_dir`` (created if needed)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / (SPEC_NAME + ".tmp")
    tmp.write_text(json.dumps(spec, indent=1))
    os.replace(tmp, out_dir / SPEC_NAME)


def read_spec(out_dir) -> dict:
    """The sweep's settings, read from ``sweep.json`` in ``out_dir``."""
    return json.loads((Path(out_dir) / SPEC_NAME).read_text())


def load_sweep(out_dir):
    """All rows of a sweep folder as one pandas DataFrame, by sample id."""
    import pandas as pd

    files = chunk_files(out_dir)
    if not files:
        raise ValueError(f"no sweep results in {str(out_dir)!r}")
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True).sort_values(
        "sample_id", ignore_index=True)
