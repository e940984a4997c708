"""The authors' programs, unmodified, on our machine: each prints what the authors'
interpreter printed (../shared/reference/authors-programs, read where it is; the tests
skip without it). All run on the emulated backend, the small ones (all but the whole
inference program) on the neural and check backends too, and the inference program on
one demo on check. `benchmarks/authors_programs.py --network` runs every program on
every backend.
"""

from __future__ import annotations

import pytest

pytest.importorskip("neuroceril_cpp")

from conftest import SHARED  # noqa: E402
from neuroceril.vm import authors  # noqa: E402
from neuroceril.vm.syntax import check_program  # noqa: E402

DIRECTORY = SHARED / "reference" / "authors-programs"
NAMES = authors.names(DIRECTORY) if (DIRECTORY / "manifest.json").exists() else ["(absent)"]
SMALL = [n for n in NAMES if not n.startswith(authors.LARGE)]


@pytest.fixture
def programs(shared):
    """Return the directory of the authors' programs (skips without ../shared)."""
    return shared / "reference" / "authors-programs"


def test_the_reference_set_is_whole(programs):
    assert len(authors.names(programs)) == 81
    large = [n for n in authors.names(programs) if authors.load(programs, n).large]
    assert len(large) == 27  # 13 demos twice, and nc_imitate


@pytest.mark.parametrize("name", NAMES)
def test_each_program_prints_the_authors_tokens_on_the_emulator(programs, name):
    program = authors.load(programs, name)
    outcome = authors.run(program)
    verdict = authors.verdict(program, outcome)
    if name in authors.NEUROLISP_COND:
        assert verdict == "neuroceril-cond", verdict
    else:
        assert verdict == "pass", verdict
        # A program halts at its end; a REPL session ends with its input, or at (halt).
        ends = ("halted", "input_exhausted") if program.mode == "repl" else ("halted",)
        assert outcome.reason in ends


@pytest.mark.parametrize("name", NAMES)
def test_each_program_keeps_the_rules(programs, name):
    program = authors.load(programs, name)
    found = check_program(program.exprs, session=program.mode == "repl")
    if name in authors.NEUROLISP_COND:
        [problem] = found
        assert "true is not a function (it is a further form of a cond clause" in str(problem)
    else:
        assert found == []


@pytest.mark.parametrize("backend", ["check", "neural"])
@pytest.mark.parametrize("name", SMALL)
def test_small_programs_on_the_network(programs, name, backend):
    program = authors.load(programs, name)
    outcome = authors.run(program, backend)
    verdict = authors.verdict(program, outcome)
    assert verdict == ("neuroceril-cond" if name in authors.NEUROLISP_COND else "pass")
    emulated = authors.run(program, sizes=outcome.sizes)
    assert outcome.timesteps == emulated.timesteps
    if backend == "check":
        assert outcome.mismatch is None


def test_the_inference_program_on_the_check_backend(programs):
    program = authors.load(programs, "imitA_demo_remove_red_drive_1")
    outcome = authors.run(program, "check")
    assert outcome.mismatch is None
    assert authors.verdict(program, outcome) == "pass"


def test_the_inference_program_explains_a_demo(programs):
    """The authors' whole program, their KB and a demo: their explanation, and their
    trace form (imitB) too."""
    for name in ("imitA_demo_remove_red_drive_1", "imitB_demo_remove_red_drive_1"):
        program = authors.load(programs, name)
        outcome = authors.run(program)
        assert authors.verdict(program, outcome) == "pass"
        got = outcome.printed
        explanation = got[got.index("EXPLANATION") + 2 : got.index("done")]
        assert explanation[:4] == ["discard_object", "(", "c4", ")"] or "+-->" in explanation
        # The counts from the demonstration's start on are the run's.
        counts = outcome.metrics("BEGIN_DEMO")
        assert 0 < counts["timesteps"] < outcome.timesteps
        assert counts["attractors"] > 0 and counts["bindings"] > counts["attractors"]
