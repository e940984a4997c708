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
        ("(print (+ 20 (+ 20 1)))", "error:out-of-range"),  # the table ends at 40
        ("(print (- (- (- 0 20) 20) 1))", "error:out-of-range"),  # ... and begins at -40
        ("(print (+ 'a 1))", "error:not-an-integer"),
        ("(print (< 1.5 2))", "error:not-an-integer"),
        ("(print (<= 1 '(1)))", "error:not-an-integer"),
        ("(print (hashkeys (makehash)))", "error:not-an-ordered-hash"),
        ("(print (hashkeys 'h))", "error:not-a-hash"),
        ("(sethash NIL 1 (makeorderedhash))", "error:bad-name"),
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


# -- the extensions: arithmetic and ordered hash tables --------------------------------
def _timesteps(source: str, **kw) -> int:
    """Take a program that must run clean on the emulator; return its timesteps."""
    res = run_source(source, backend="emulated", **kw)
    assert res.error is None and res.reason == "halted", (source, res.output)
    return res.timesteps


@pytest.mark.parametrize("op", ["+", "-"])
def test_a_sum_costs_ten_timesteps_a_unit_of_its_second_argument(op):
    # (+ a b) steps a once through the table for each unit of b: 10 timesteps a unit of
    # |b| on top of a constant, whatever a is.
    cost = {b: _timesteps(f"(print ({op} 5 {b}))") for b in (1, 2, 3, 4, 7, -1, -2, -5)}
    assert [cost[b] - cost[1] for b in (2, 3, 4, 7)] == [10, 20, 30, 60]
    assert [cost[b] - cost[-1] for b in (-2, -5)] == [10, 40]
    assert cost[-1] == cost[1]
    assert _timesteps(f"(print ({op} 30 3))") == _timesteps(f"(print ({op} -2 3))") == cost[3]
    assert _timesteps(f"(print ({op} 5 0))") < cost[1]


@pytest.mark.parametrize("op", ["<", "<="])
def test_a_comparison_costs_ten_timesteps_a_unit_of_the_smaller_magnitude(op):
    # Of one sign, both step towards 0 until one is there; of two, the signs decide.
    up = [_timesteps(f"(print ({op} {a} 9))") for a in (1, 2, 3, 6)]
    assert [t - up[0] for t in up] == [0, 10, 20, 50]
    # the smaller magnitude on either side (half a round apart: one is checked first)
    other = [_timesteps(f"(print ({op} 9 {b}))") for b in (1, 2, 5)]
    assert [t - other[0] for t in other] == [0, 10, 40]
    assert abs(other[1] - up[1]) == 5
    down = [_timesteps(f"(print ({op} {a} -9))") for a in (-1, -2, -5)]
    assert [t - down[0] for t in down] == [0, 10, 40]
    mixed = {_timesteps(f"(print ({op} {a} {b}))") for a, b in [(-30, 30), (0, 3), (3, 0), (0, 0)]}
    assert len(mixed) == 1 and mixed.pop() < up[0]


def _table(n: int, maker: str = "makeorderedhash") -> str:
    """A program that fills a table h with the keys k0 .. k<n-1>."""
    return f"(var h ({maker}))" + "".join(f" (sethash 'k{i} {i} h)" for i in range(n))


def test_an_ordered_tables_operations_cost_the_same_however_full_it_is():
    # The ring of keys is linked both ways: setting and removing a key take a fixed
    # number of timesteps; listing the keys takes 15 a key.
    def cost(n: int, then: str, maker: str = "makeorderedhash") -> int:
        return _timesteps(_table(n, maker) + then) - _timesteps(_table(n, maker))

    for then in (" (sethash 'new 1 h)", " (sethash 'k0 1 h)", " (remhash 'k0 h)"):
        assert cost(1, then) == cost(4, then) == cost(9, then), then
    keys = [cost(n, " (hashkeys h)") for n in (1, 2, 5)]
    assert [k - keys[0] for k in keys] == [0, 15, 60]
    # gethash and checkhash read both kinds of table in the same steps
    for then in (" (gethash 'k0 h)", " (checkhash 'k3 h)", " (gethash 'none h)"):
        assert cost(4, then) == cost(4, then, "makehash"), then


def test_a_program_without_the_extensions_gets_the_machine_it_always_had():
    # Its lexicon, memories, namespaces and primitives are the interpreter's and its own:
    # no name of the extensions, no integer table (tests/test_battery.py pins the counts).
    from neuroceril.vm.build import _plan, extensions_used, integer_table, lexicon_of
    from neuroceril.vm.image import load
    from neuroceril.vm.interpreter import EXTENSION_PRIMITIVES, extension_vocabulary, vocabulary

    source, _ = BY_NAME["hash"]
    image, _ = load(read_all(source))
    assert not extensions_used(image) and integer_table(image) is None
    assert lexicon_of(image) == list(dict.fromkeys([*vocabulary(), *image.symbols()]))
    plan = _plan(image, Sizes.for_program(image), 64)
    assert not set(extension_vocabulary()) & set(plan.named)
    assert not {f"p:{p}" for p in EXTENSION_PRIMITIVES} & set(plan.prim_cells)
    # One of their names written anywhere in a list brings them all, and the table.
    image, _ = load(read_all("(print '(a hashkeys))"))
    assert extensions_used(image) and integer_table(image) is None
    assert set(extension_vocabulary()) <= set(lexicon_of(image))
    image, _ = load(read_all("(print (- 3 1))"))
    table = integer_table(image)
    assert (table.low, table.high) == (-16, 16)


def test_the_integer_table_covers_the_programs_integers_twice_over():
    from neuroceril.vm.build import integer_table
    from neuroceril.vm.image import load

    def table(source: str, integers: int | None = None) -> tuple:
        t = integer_table(load(read_all(source))[0], integers)
        return (t.low, t.high, t.aliases)

    assert table("(+ 1 2)") == (-16, 16, ())
    assert table("(+ 30 -2)") == (-60, 60, ())
    assert table("(< -25 007)") == (-50, 50, (("007", 7),))
    assert table("(+ 1 2.5)") == (-16, 16, ())  # a float is no integer
    assert table("(+ 1 2)", integers=4) == (-4, 4, ())
    assert table("(+ 9 2)", integers=4) == (-4, 9, ())  # what the program writes, always
    assert table("(print 'x)", integers=0) == (0, 0, ())
    with pytest.raises(ValueError, match="Sizes.integers must be at least 0"):
        integer_table(load(read_all("(+ 1 2)"))[0], -1)


@pytest.mark.parametrize("backend", ["emulated", "check"])
def test_integers_read_at_run_time_are_the_tables_when_it_has_them(backend):
    # Sizes.integers gives a machine its table whatever its program writes; an integer
    # read that is past the table is a new symbol, not an integer.
    src = "(print (+ (read) (read)))"
    inputs = read_all("30 12")
    res = run_source(src, backend=backend, inputs=inputs, sizes=Sizes(integers=50))
    assert res.mismatch is None and res.output == "42\n"
    assert run_source(src, backend=backend, inputs=inputs).error == "error:not-an-integer"
    # A machine with the extensions but no table (no arithmetic written, no
    # Sizes.integers) knows no integer.
    src = "(print (hashkeys (makeorderedhash)) '(1 2)) (print (eval (read)))"
    res = run_source(src, backend=backend, inputs=read_all("(+ 1 2)"))
    assert res.output == "NIL (1 2)\nerror:not-an-integer" and res.mismatch is None
    # A program that uses no extension reads their names as symbols that nothing binds.
    res = run_source("(print (eval (read)))", backend=backend, inputs=read_all("(+ 1 2)"))
    assert res.error == "error:unbound-variable" and res.mismatch is None


def test_the_checker_knows_the_extensions_arities_and_kinds():
    from neuroceril.vm.syntax import check_program

    def problems(text: str) -> list[str]:
        return [str(p) for p in check_program(read_all(text, "t.lisp"))]

    assert problems("(+ 1 2 3)") == ["t.lisp:1:8: + takes 2 arguments, given 3"]
    assert problems("(< 1)") == ["t.lisp:1:1: < takes 2 arguments, given 1"]
    assert problems("(makeorderedhash 'x)") == [
        "t.lisp:1:18: makeorderedhash takes 0 arguments, given 1"
    ]
    assert problems("(- 2.0 1)") == [
        "t.lisp:1:4: - needs integers, not 2.0 (a float: the machine's integers are "
        "written without a point)"
    ]
    assert problems('(<= \'a "s")') == [
        "t.lisp:1:5: <= needs integers, not 'a",
        't.lisp:1:8: <= needs integers, not "s" (a string)',
    ]
    assert problems("(hashkeys 'h)") == [
        "t.lisp:1:11: hashkeys needs a hash table (makeorderedhash), not an atom"
    ]
    assert problems("(+ x '5) (hashkeys (makeorderedhash)) (+ (car y) -3)") == []


def test_an_arithmetic_error_is_reported_at_its_form(tmp_path, capsys):
    from neuroceril.cli import main

    path = tmp_path / "sum.lisp"
    path.write_text("(var n (+ 20 20))\n(print n)\n(print (+ n 1))\n")
    assert main(["run", str(path)]) == 1
    captured = capsys.readouterr()
    assert captured.out == "40\n"
    assert f"{path}:3:8: uncaught error:out-of-range" in captured.err


def test_the_extensions_states_follow_the_machines_first_ones():
    # Their routines are assembled after every routine of the first groups, so the
    # controller states those had keep their numbers (and the gates theirs).
    from neuroceril.vm.interpreter import microcode

    asm = microcode().assemble()
    ours = {
        "prim_+",
        "prim_-",
        "int_walk",
        "prim_<",
        "prim_<=",
        "prim_makeorderedhash",
        "prim_sethash_ordered",
        "prim_remhash_ordered",
        "prim_hashkeys",
        "type_of_ordered",
    }
    routine = [s.split("/")[0] for s in asm.states]
    first = routine.index("prim_+")
    assert set(routine[first:]) == ours and not ours & set(routine[:first])


def test_a_machine_sized_for_a_large_table_computes_at_its_ends():
    from neuroceril.vm.image import load

    src = "(print (+ 300 99) (- 0 400) (< -399 400) (try (+ 400 1) 'past))"
    sizes = Sizes.for_program(load(read_all(src))[0], integers=400)
    res = run_source(src, backend="emulated", sizes=sizes)
    assert res.output == "399 -400 true past\n"
    assert sizes.integers == 400
