"""The mutation scores of the core modules are kept (issue 29), in the fast tier.

mutmut itself is too slow for a normal test run (minutes per module), so the scores are
measured by ``python tools/mutation.py MODULE --record`` and committed in
``tools/mutation_scores.toml`` with the fingerprint of the code they were measured on.
This test, which takes well under a second, fails when

* a core module has no recorded score, or one below the target without a stated reason;
* a core module's code changed since its score was recorded (its fingerprint, the AST
  without docstrings and comments, differs): re-run the command the message gives;
* a recorded entry does not add up, or an equivalent mutant has no reason.
"""

import importlib.util
import math
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("tsmdob_mutation_tool", ROOT / "tools" / "mutation.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


TOOL = _tool()
SCORES = TOOL.load_scores()
EQUIVALENTS = tomllib.loads((ROOT / "tools" / "mutation_equivalents.toml").read_text())


@pytest.mark.parametrize("module", TOOL.CORE_MODULES)
def test_core_module_keeps_its_mutation_score(module):
    entry = SCORES.get(module)
    assert entry is not None, (f"{module} has no mutation score: run python tools/mutation.py {module} --record")
    assert entry["fingerprint"] == TOOL.fingerprint(module), (
        f"src/tsmdob/{module}.py changed since its mutation score ({entry['score']:.1%}) was recorded: run "
        f"python tools/mutation.py {module} --record (and kill the new survivors, or list the equivalent "
        f"ones in tools/mutation_equivalents.toml)")
    assert entry["score"] >= TOOL.TARGET or entry.get("reason"), (
        f"{module}: score {entry['score']:.1%} is below {TOOL.TARGET:.0%} and gives no reason")


@pytest.mark.parametrize("module", sorted(SCORES))
def test_recorded_entries_add_up(module):
    e = SCORES[module]
    assert e["killed"] + e["survived"] + e["no_tests"] + e["other"] == e["mutants"]
    assert math.isclose(e["score"], e["killed"] / (e["mutants"] - e["equivalent"]), abs_tol=5e-5)
    assert e["equivalent"] <= len(EQUIVALENTS.get(module, {}))
    assert module in TOOL.COVERING_TESTS and e["tests"]
    for path in e["tests"]:
        assert (ROOT / path.split("::")[0]).exists(), f"{module}: covering test {path} does not exist"


def test_every_equivalent_mutant_has_a_reason_and_belongs_to_its_module():
    for module, mutants in EQUIVALENTS.items():
        dotted = "tsmdob." + module.replace("/", ".") + "."
        for name, why in mutants.items():
            assert name.startswith(dotted) and "__mutmut_" in name, f"[{module}] {name}"
            assert isinstance(why, str) and len(why.split()) >= 3, f"[{module}] {name}: say why it is equivalent"


def test_fingerprint_ignores_docstrings_and_comments_but_not_code(tmp_path):
    src = tmp_path / "src" / "tsmdob"
    src.mkdir(parents=True)
    base = 'def f(x):\n    """Doc."""\n    return x + 1\n'
    (src / "m.py").write_text(base)
    fp = TOOL.fingerprint("m", tmp_path)
    (src / "m.py").write_text('def f(x):\n    """Another doc."""\n    # a comment\n    return x  +  1\n')
    assert TOOL.fingerprint("m", tmp_path) == fp
    (src / "m.py").write_text('def f(x):\n    """Doc."""\n    return x - 1\n')
    assert TOOL.fingerprint("m", tmp_path) != fp


def test_scores_file_round_trips(tmp_path):
    path = tmp_path / "scores.toml"
    TOOL.dump_scores(SCORES, path)
    assert TOOL.load_scores(path) == SCORES


def test_parse_results_reads_mutmut_lines():
    text = ("    tsmdob.capstan.x_f__mutmut_1: killed\n    tsmdob.capstan.x_f__mutmut_2: no tests\n"
            "some other line\n")
    assert TOOL.parse_results(text) == {"tsmdob.capstan.x_f__mutmut_1": "killed",
                                        "tsmdob.capstan.x_f__mutmut_2": "no tests"}
