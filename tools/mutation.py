"""Mutation testing of one core module with mutmut, against the tests that cover it.

    python tools/mutation.py capstan            # src/tsmdob/capstan.py
    python tools/mutation.py sim/metrics        # src/tsmdob/sim/metrics.py
    python tools/mutation.py capstan --tests tests/capstan/test_capstan.py tests/params/test_params.py
    python tools/mutation.py capstan --record    # a fresh full run, its score into tools/mutation_scores.toml
    python tools/mutation.py capstan --no-run --record   # rescore the kept copy after listing equivalents

The core modules (:data:`CORE_MODULES`) keep their recorded score: tests/project/test_mutation_scores.py,
in the fast tier and without mutmut, fails when one's code changed since its score was
recorded (:func:`fingerprint`) or its score is below :data:`TARGET` without a ``reason``.

What it does:

1. a virtual environment of its own (``.mutation-venv``, made once): the project's test
   dependencies and mutmut, with tsmdob itself *uninstalled*, so the tests import the
   mutated copy mutmut puts on ``sys.path`` and never an installed tsmdob;
2. a copy of ``src/``, ``tests/`` and ``pyproject.toml`` in ``.mutation-work/MODULE``
   whose ``[tool.mutmut]`` mutates only MODULE and selects its covering tests
   (:data:`COVERING_TESTS`, or ``--tests``); it is kept, so ``mutmut show NAME`` and
   ``mutmut browse`` work there afterwards and a re-run only re-tests what changed;
3. ``mutmut run``, then ``mutmut results``: it prints killed / survived / not reached
   and the score, killed / (mutants - equivalent) (a timeout counts as killed: the tests
   caught the mutant by hanging), where the equivalent mutants are the
   ones listed in ``tools/mutation_equivalents.toml`` with one line on why each cannot be
   told apart from the original.

numba kernels (``src/tsmdob/kernels``) cannot run under mutmut's trampolines and are
not mutated; their guard is the numpy reference each kernel is tested against.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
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
SCORES = ROOT / "tools" / "mutation_scores.toml"

#: the core modules of issue 29, whose scores tools/mutation_scores.toml records and
#: tests/project/test_mutation_scores.py checks in the fast tier
CORE_MODULES = ("capstan", "control/qfilter", "control/loop", "robust/polynomials", "robust/theorem1",
                "robust/certify", "params/validate", "sim/metrics")
#: the share of the non-equivalent mutants a core module's tests must kill
TARGET = 0.90

#: the fast tests of tests/design/test_design.py that call robust.certify
CERTIFY_IN_DESIGN = [
    "tests/design/test_design.py::test_pi_certificate_on_the_dynamic_model_agrees_with_python_control",
    "tests/design/test_design.py::test_pi_certificate_on_the_first_order_box_is_the_closed_form",
    "tests/design/test_design.py::test_dob_certificate_needs_q_of_the_plants_relative_degree",
]

#: module (under src/tsmdob, without .py) -> the test files that cover it
COVERING_TESTS = {
    # stall_check and required_motor_torque are exercised by tests/params/test_params.py
    "capstan": ["tests/capstan/test_capstan.py", "tests/capstan/test_capstan_closed_forms.py", "tests/capstan/test_capstan_edges.py",
                "tests/params/test_params.py"],
    "sim/metrics": ["tests/sim/test_metrics.py", "tests/sim/test_metrics_values.py"],
    "params/validate": ["tests/params/test_params.py", "tests/params/test_validate.py"],
    # the Q-filter and PI closed forms; tests/control's cascade and sensor tests (the before
    # run's) reach QFilter too but take minutes per mutant and add no kill
    "control/qfilter": ["tests/control/test_qfilter_loop.py", "tests/robust/test_theorem1.py",
                        "tests/robust/test_theorem1_values.py"],
    "control/loop": ["tests/robust/test_theorem1.py", "tests/control/test_qfilter_loop.py"],
    "robust/certify": ["tests/robust/test_certify.py", *CERTIFY_IN_DESIGN],
    "robust/polynomials": ["tests/robust/test_polynomials.py", "tests/robust/test_polynomial_values.py"],
    "robust/theorem1": ["tests/robust/test_theorem1.py", "tests/robust/test_theorem1_values.py"],
    "design/objectives": ["tests/design/test_design_objectives.py::test_pareto_front_is_the_brute_force_front",
                          "tests/design/test_design_objectives.py::test_weights_by_name_and_the_default_score_is_the_tracking_error"],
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


def fingerprint(module: str, root: Path = ROOT) -> str:
    """A hash of ``module``'s code with docstrings, comments and layout left out (the AST
    without positions): what a recorded score was measured on. A docstring edit keeps it;
    any change mutmut could mutate changes it."""
    tree = ast.parse((root / "src" / "tsmdob" / f"{module}.py").read_text())
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return hashlib.sha256(ast.dump(tree).encode()).hexdigest()[:16]


def load_scores(path: Path = SCORES) -> dict:
    """module -> its recorded entry, from tools/mutation_scores.toml."""
    return tomllib.loads(path.read_text()) if path.exists() else {}


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in value) + "]"
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'


SCORES_HEADER = """\
# Mutation scores of the core modules, written by `python tools/mutation.py MODULE --record`.
# score = killed / (mutants - equivalent), the equivalent mutants being those listed in
# tools/mutation_equivalents.toml; `before` is the score before issue 29's tests.
# fingerprint: the module's code (docstrings and comments left out) the score was measured
# on; tests/project/test_mutation_scores.py fails when it no longer matches, or a score is below
# the target without a stated `reason`.
"""


def dump_scores(scores: dict, path: Path = SCORES) -> None:
    """Write ``scores`` (module -> entry) to tools/mutation_scores.toml, modules sorted."""
    parts = [SCORES_HEADER]
    for module in sorted(scores):
        parts.append(f'\n["{module}"]\n' + "".join(f"{k} = {_toml_value(val)}\n" for k, val in scores[module].items()))
    path.write_text("".join(parts))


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
    ap.add_argument("--scratch", default=None, metavar="NAME",
                    help="the work copy's name under .mutation-work (default: the module's), e.g. to measure "
                         "older tests beside the current ones")
    ap.add_argument("--no-run", action="store_true",
                    help="do not run mutmut: score the kept work copy's results again (after listing equivalents); "
                         "with --record, only if the work copy holds the current code")
    ap.add_argument("--record", action="store_true",
                    help="a fresh full run (the kept work copy deleted first) whose score is written to "
                         "tools/mutation_scores.toml; not with --only")
    args = ap.parse_args(argv)
    module = args.module.removesuffix(".py").removeprefix("src/tsmdob/").removeprefix("tsmdob/")
    if not (ROOT / "src" / "tsmdob" / f"{module}.py").exists():
        ap.error(f"module {args.module!r}: src/tsmdob/{module}.py does not exist")
    if module.startswith("kernels/"):
        ap.error(f"module {args.module!r}: numba kernels cannot run under mutmut (see this script's docstring)")
    tests = args.tests or COVERING_TESTS.get(module)
    if not tests:
        ap.error(f"module {args.module!r} has no covering tests in COVERING_TESTS; give --tests")
    if args.record and args.only:
        ap.error("--record needs a full run: leave out --only")
    if args.record and args.no_run:
        tests = load_scores().get(module, {}).get("tests", tests)  # the tests that run measured
    py = _venv_python()
    mutmut = [str(py), "-m", "mutmut"]
    work = WORK / (args.scratch or module.replace("/", "."))
    env = {k: val for k, val in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    if args.no_run:
        if args.record and (not (work / "src").exists() or fingerprint(module, work) != fingerprint(module)):
            ap.error(f"--no-run --record: {work} does not hold the current src/tsmdob/{module}.py; run it again")
    else:
        if args.record:  # no verdict cached from older tests or code counts
            shutil.rmtree(work, ignore_errors=True)
        scratch_copy(module, tests, work)
        subprocess.run([*mutmut, "run", "--max-children", str(args.max_children), *args.only], cwd=work, env=env,
                       check=False)
    res = subprocess.run([*mutmut, "results", "--all", "true"], cwd=work, env=env, capture_output=True,
                         text=True, check=False)
    statuses = parse_results(res.stdout)
    eq = equivalents(module)
    counts = {}
    for status in statuses.values():
        counts[status] = counts.get(status, 0) + 1
    killed = counts.get("killed", 0) + counts.get("timeout", 0)  # a mutant that hangs the tests is caught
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
    if args.record:
        return record(module, statuses, eq, tests)
    return 0


def record(module: str, statuses: dict, eq: dict, tests: list[str]) -> int:
    """Write ``module``'s score to tools/mutation_scores.toml, keeping the fields this script
    does not own (``before``, ``reason``) and the other modules' entries."""
    unrun = sorted(n for n, s in statuses.items() if s in ("not checked", "running"))
    if not statuses or unrun:
        print(f"not recorded: {len(unrun)} of {len(statuses)} mutants have not been run (run without --only)")
        return 1
    counts = {}
    for status in statuses.values():
        counts[status] = counts.get(status, 0) + 1
    n_eq = len([n for n in statuses if n in eq])
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    scores = load_scores()
    entry = dict(scores.get(module, {}))
    entry.update({"fingerprint": fingerprint(module), "mutants": len(statuses), "killed": killed,
                  "survived": counts.get("survived", 0), "no_tests": counts.get("no tests", 0),
                  "other": len(statuses) - killed - counts.get("survived", 0) - counts.get("no tests", 0),
                  "timeout": counts.get("timeout", 0),
                  "equivalent": n_eq, "score": round(killed / (len(statuses) - n_eq), 4), "tests": list(tests)})
    scores[module] = entry
    dump_scores(scores)
    print(f"recorded {module} in {SCORES.relative_to(ROOT)}: score {entry['score']:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
