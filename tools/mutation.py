"""Mutation testing of one core module with mutmut, against the tests that cover it.

    python tools/mutation.py capstan            # src/tsmdob/capstan.py
    python tools/mutation.py sim/metrics        # src/tsmdob/sim/metrics.py
    python tools/mutation.py capstan --tests tests/test_capstan.py tests/test_params.py

What it does:

1. a virtual environment of its own (``.mutation-venv``, made once): the project's test
   dependencies and mutmut, with tsmdob itself *uninstalled*, so the tests import the
   mutated copy mutmut puts on ``sys.path`` and never an installed tsmdob;
2. a copy of ``src/``, ``tests/`` and ``pyproject.toml`` in ``.mutation-work/MODULE``
   whose ``[tool.mutmut]`` mutates only MODULE and selects its covering tests
   (:data:`COVERING_TESTS`, or ``--tests``); it is kept, so ``mutmut show NAME`` and
   ``mutmut browse`` work there afterwards and a re-run only re-tests what changed;
3. ``mutmut run``, then ``mutmut results``: it prints killed / survived / not reached
   and the score, killed / (mutants - equivalent), where the equivalent mutants are the
   ones listed in ``tools/mutation_equivalents.toml`` with one line on why each cannot be
   told apart from the original.

numba kernels (``src/tsmdob/kernels``) cannot run under mutmut's trampolines and are
not mutated; their guard is the numpy reference each kernel is tested against.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".mutation-venv"
WORK = ROOT / ".mutation-work"
EQUIVALENTS = ROOT / "tools" / "mutation_equivalents.toml"

#: module (under src/tsmdob, without .py) -> the test files that cover it
COVERING_TESTS = {
    # stall_check and required_motor_torque are exercised by tests/test_params.py
    "capstan": ["tests/test_capstan.py", "tests/test_capstan_closed_forms.py", "tests/test_params.py"],
    "sim/metrics": ["tests/sim/test_metrics.py"],
    "params/validate": ["tests/test_params.py"],
    "control/qfilter": ["tests/control", "tests/robust/test_theorem1.py"],
    "robust/polynomials": ["tests/robust/test_polynomials.py"],
    "robust/theorem1": ["tests/robust/test_theorem1.py"],
    "design/objectives": ["tests/test_design_objectives.py::test_pareto_front_is_the_brute_force_front",
                          "tests/test_design_objectives.py::test_weights_by_name_and_the_default_score_is_the_tracking_error"],
}


def _venv_python() -> Path:
    py = VENV / "bin" / "python"
    if not py.exists():
        print(f"making {VENV} (once): the test dependencies and mutmut, without tsmdob", flush=True)
        subprocess.run([sys.executable, "-m", "venv", str(VENV)], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "-q", "-e", f"{ROOT}[test]", "mutmut>=3.3"], check=True)
        subprocess.run([str(py), "-m", "pip", "uninstall", "-q", "-y", "tsmdob"], check=True)
    return py


def equivalents(module: str) -> dict:
    """mutant name -> why it is equivalent, for ``module``, from the equivalents file."""
    if not EQUIVALENTS.exists():
        return {}
    data = tomllib.loads(EQUIVALENTS.read_text())
    return dict(data.get(module, {}))


def scratch_copy(module: str, tests: list[str], where: Path) -> Path:
    """A copy of the project in ``where`` whose [tool.mutmut] mutates ``module`` alone."""
    where.mkdir(parents=True, exist_ok=True)
    for name in ("src", "tests"):
        shutil.rmtree(where / name, ignore_errors=True)
        shutil.copytree(ROOT / name, where / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    text = (ROOT / "pyproject.toml").read_text()
    text = re.sub(r"\n\[tool\.mutmut\].*?(?=\n\[|\Z)", "", text, flags=re.S)
    text += ("\n[tool.mutmut]\n"
             'source_paths = ["src/"]\n'
             f'only_mutate = ["src/tsmdob/{module}.py"]\n'
             f"pytest_add_cli_args_test_selection = {tests!r}\n"
             'pytest_add_cli_args = ["-p", "no:cacheprovider", "-q"]\n').replace("'", '"')
    (where / "pyproject.toml").write_text(text)
    return where


def parse_results(text: str) -> dict:
    """mutant name -> status from ``mutmut results --all true``."""
    out = {}
    for line in text.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and name.startswith("tsmdob"):
            out[name] = status.strip()
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("module", help=f"a module under src/tsmdob, e.g. {', '.join(COVERING_TESTS)}")
    ap.add_argument("--tests", nargs="+", default=None, help="test files or node ids (default: COVERING_TESTS)")
    ap.add_argument("--max-children", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--only", nargs="+", default=(), metavar="MUTANT",
                    help="mutant names or globs to run, e.g. 'tsmdob.capstan.x_output_tension*'")
    args = ap.parse_args(argv)
    module = args.module.removesuffix(".py").removeprefix("src/tsmdob/").removeprefix("tsmdob/")
    if not (ROOT / "src" / "tsmdob" / f"{module}.py").exists():
        ap.error(f"module {args.module!r}: src/tsmdob/{module}.py does not exist")
    if module.startswith("kernels/"):
        ap.error(f"module {args.module!r}: numba kernels cannot run under mutmut (see this script's docstring)")
    tests = args.tests or COVERING_TESTS.get(module)
    if not tests:
        ap.error(f"module {args.module!r} has no covering tests in COVERING_TESTS; give --tests")
    py = _venv_python()
    mutmut = [str(py), "-m", "mutmut"]
    work = scratch_copy(module, tests, WORK / module.replace("/", "."))
    env = {k: val for k, val in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    subprocess.run([*mutmut, "run", "--max-children", str(args.max_children), *args.only], cwd=work, env=env,
                   check=False)
    res = subprocess.run([*mutmut, "results", "--all", "true"], cwd=work, env=env, capture_output=True,
                         text=True, check=False)
    statuses = parse_results(res.stdout)
    eq = equivalents(module)
    counts = {}
    for status in statuses.values():
        counts[status] = counts.get(status, 0) + 1
    killed = counts.get("killed", 0)
    survivors = sorted(n for n, s in statuses.items() if s == "survived" and n not in eq)
    denominator = len(statuses) - len([n for n in statuses if n in eq])
    print(f"\n{module}: {len(statuses)} mutants; " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"equivalent (tools/mutation_equivalents.toml): {len([n for n in statuses if n in eq])}")
    score = killed / denominator if denominator else float("nan")
    print(f"score: killed / (mutants - equivalent) = {killed} / {denominator} = {score:.1%}")
    for name in survivors:
        print(f"  survived: {name}")
    if survivors:
        print(f"see one: cd {work} && {VENV}/bin/python -m mutmut show NAME")
    return 0


if __name__ == "__main__":
    sys.exit(main())
