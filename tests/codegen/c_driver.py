"""Compile an exported controller with a test's stdin/stdout driver and run it on rows of
inputs: the one harness of the C-export tests (each test file has its own ``driver.c``)."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest


def run_driver(files: dict, driver: str, rows, folder: Path, *, source: str, flags) -> np.ndarray:
    """Write ``files`` and ``driver`` (as driver.c) into ``folder``, compile ``source`` with
    ``flags`` (the export's own warnings), link the driver, feed it ``rows`` (one line of
    hex floats per row) and return its output lines as floats. Skips without a host C compiler."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no host C compiler (cc or gcc) on PATH: apt-get install gcc")
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in {**files, "driver.c": driver}.items():
        (folder / name).write_text(text)
    subprocess.run([cc, *flags, "-c", source], cwd=folder, check=True)
    obj = Path(source).with_suffix(".o").name
    subprocess.run([cc, "-std=c99", "-O2", "driver.c", obj, "-o", "driver", "-lm"], cwd=folder, check=True)
    text = "".join(" ".join(float(x).hex() for x in row) + "\n" for row in rows)
    out = subprocess.run(["./driver"], cwd=folder, input=text, capture_output=True, text=True, check=True).stdout
    return np.array([[float.fromhex(x) for x in line.split()] for line in out.splitlines()])
