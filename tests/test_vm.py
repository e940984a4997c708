"""The neural LISP machine: programs with expected output on each backend."""

from __future__ import annotations

import pytest

pytest.importorskip("neuroceril_cpp")

from pathlib import Path  # noqa: E402

from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.vm.build import Sizes  # noqa: E402
from neuroceril.vm.machine import run_source  # noqa: E402

SUITE = Path(__file__).parent / "lisp"
PROGRAMS = [
    (path.stem, path.read_text(), path.with_suffix(".out").read_text())
    for path in sorted(SUITE.glob("*.lisp"))
]
# Programs that (read) take their input expressions from NAME.in.
INPUTS = {p.stem: read_all(p.read_text(), str(p)) for p in SUITE.glob("*.in")}
BY_NAME = {name: (source, out) for name, source, out in PROGRAMS}

# The default sizes (Sizes.for_program) hold every suite program's run exactly (the
# largest, y_combinator, makes 16 namespaces and 15 attractors).
SMALL = None
# The machine on random codes, as the first releases built it.
RANDOM = Sizes(mem=1024, ns=2048, codes="random")  # namespaces need the room: every call makes one


@pytest.mark.parametrize("name, source, expected", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_emulated(name, source, expected):
    res = run_source(source, backend="emulated", inputs=INPUTS.get(name))
    assert res.reason == "halted"
    assert res.output == expected


@pytest.mark.parametrize("name, source, expected", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_check_neural_matches_emulator(name, source, expected):
    res = run_source(source, backend="check", sizes=SMALL, inputs=INPUTS.get(name))
    assert res.mismatch is None, str(res.mismatch)
    assert res.output == expected
    emu = run_source(source, backend="emulated", sizes=SMALL, inputs=INPUTS.get(name))
    assert res.timesteps == emu.timesteps
    assert res.metrics == emu.metrics


@pytest.mark.parametrize("name", ["reverse", "closure", "class_inheritance_super", "nested_try"])
def test_check_on_random_codes_matches_emulator(name):
    source, expected = BY_NAME[name]
    res = run_source(source, backend="check", sizes=RANDOM, inputs=INPUTS.get(name))
    assert res.mismatch is None, str(res.mismatch)
    assert res.output == expected


@pytest.mark.parametrize("name, source, expected", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_neural_backend_alone_prints_the_same(name, source, expected):
    res = run_source(source, backend="neural", sizes=SMALL, inputs=INPUTS.get(name))
    assert res.output == expected
    emulated = run_source(source, backend="emulated", sizes=SMALL, inputs=INPUTS.get(name))
    assert res.timesteps == emulated.timesteps


@pytest.mark.parametrize(
    "source, error",
    [
        ("(print y)", "error:unbound-variable"),
        ("(raise)", "error:raise"),
        ("('a 'b)", "error:not-a-function"),
        ("(defun loop () (quote x))", "error:reserved-name"),
    ],
)
def test_uncaught_errors_halt_with_a_clear_error(source, error):
    res = run_source(source, backend="emulated")
    assert res.error == error
    assert res.reason == "halted"


def test_suite_covers_every_construct():
    text = " ".join(source for _, source, _ in PROGRAMS)
    from neuroceril.vm.interpreter import PRIMITIVES, SPECIAL_FORMS

    for construct in (*SPECIAL_FORMS, *PRIMITIVES):
        assert f"({construct} " in text or f"({construct})" in text, construct


def test_memory_metrics_count_run_time_associations_only():
    res = run_source("(print (cons 'x '(y)))", backend="emulated")
    # One new cons cell: one attractor, its car and cdr transitions, no bindings.
    assert res.metrics["attractors"] == 1
    assert res.metrics["transitions"] == 2
    assert res.metrics["bindings"] == 0
    quoted = run_source("(print '(x y))", backend="emulated")
    assert quoted.metrics["attractors"] == 0  # program cells are flashed, not counted


def test_check_catches_a_random_code_network_beyond_its_capacity():
    source, _ = BY_NAME["reverse"]
    small = Sizes(mem=128, ns=128, codes="random")
    too_small = run_source(source, backend="check", sizes=small, max_steps=20000)
    assert too_small.mismatch is not None
    assert too_small.reason == "mismatch"
    roomy = run_source(source, backend="check", sizes=RANDOM)
    assert roomy.mismatch is None


def test_orthogonal_network_too_small_for_its_run_stops_on_its_own():
    # reverse makes 5 namespaces; 4 rows (3 patterns and G) cannot hold them. The neural
    # backend alone names where it ran out, with no emulator to compare against.
    from neuroceril.vm.build import name_blocks
    from neuroceril.vm.machine import MachineError, load
    from neuroceril_cpp import CapacityError

    source, expected = BY_NAME["reverse"]
    names = name_blocks(load(read_all(source))[0])
    with pytest.raises(MachineError) as err:
        run_source(source, backend="neural", sizes=Sizes(mem=1024, ns=4 * names))
    assert isinstance(err.value.__cause__, CapacityError)
    assert err.value.__cause__.region == "nns" and err.value.__cause__.timestep > 0
    assert "pattern space 'ns' is full" in str(err.value)
    assert (
        run_source(source, backend="neural", sizes=Sizes(mem=1024, ns=8 * names)).output == expected
    )


def test_random_code_network_too_small_stops_on_its_own():
    # Without an emulator to compare against, the neural backend notices that a 256-unit
    # random-code memory is too small: its binding check is neither a match nor not.
    from neuroceril.vm.machine import Machine, MachineError
    from neuroceril_cpp import SelfCheckError

    source, expected = BY_NAME["reverse"]
    small = Sizes(mem=256, ns=256, codes="random")
    with pytest.raises(MachineError) as err:
        run_source(source, backend="neural", sizes=small)
    cause = err.value.__cause__
    assert isinstance(cause, SelfCheckError)
    assert cause.region and cause.timestep > 0
    assert f"timestep {cause.timestep}" in str(err.value)
    # Unchecked, the same network computes garbage: the check is what stops it.
    unchecked = Machine(read_all(source), "neural", sizes=small, self_check=False).feed([])
    assert unchecked.output != expected
    assert run_source(source, backend="neural", sizes=RANDOM).output == expected


def test_sizes_follow_the_program_unless_given():
    small = run_source("(print 'a)", backend="emulated")
    big_src = "(print '(" + " ".join(f"s{i}" for i in range(400)) + "))"
    big = run_source(big_src, backend="emulated")
    assert big.sizes["mem"] > small.sizes["mem"]
    given = run_source(
        "(print 'a)", backend="emulated", sizes=Sizes(mem=2048, ns=1024, codes="random")
    )
    assert given.sizes["mem"] == 2048 and given.sizes["ns"] == 1024


def test_run_reports_gate_counts_and_lifespans():
    source, _ = BY_NAME["reverse"]
    res = run_source(source, backend="emulated")
    assert res.gates["activate:ctrl_next"] > 0
    assert sum(res.gates.values()) >= res.timesteps
    assert len(res.lifespans) == res.metrics["attractors"]
    assert all(born <= last <= res.timesteps for born, last in res.lifespans)


@pytest.mark.parametrize("backend", ["emulated", "check"])
def test_read_builds_expressions_from_input_and_interns_new_symbols(backend):
    from neuroceril.formats.reader import read_all

    src = "(print (read)) (print (car (read))) (var e (read)) (print (eval e))"
    inputs = read_all("foo (a (b c) d) (cons 'never-seen '(x))")
    res = run_source(src, backend=backend, inputs=inputs, sizes=SMALL)
    assert res.mismatch is None
    assert res.output == "foo\na\n(never-seen x)\n"
    # Reading built the lists as new cells: attractors learned during the run.
    assert res.metrics["attractors"] > 0


@pytest.mark.parametrize("backend", ["emulated", "check"])
def test_session_is_one_machine_whose_definitions_persist(backend):
    from neuroceril.formats.reader import read_all
    from neuroceril.vm.machine import Session

    s = Session(backend, sizes=SMALL)
    assert s.feed(read_all("(defun twice (x) (list x x))")).output == "#FUNCTION\n"
    assert s.feed(read_all("(var z 'brand-new)")).output == "brand-new\n"
    res = s.feed(read_all("(twice z)"))
    assert res.output == "(brand-new brand-new)\n"
    assert res.mismatch is None
    assert s.feed(read_all("(car undefined)")).error == "error:unbound-variable"
