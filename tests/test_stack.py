"""The machine's stacks have a fixed depth; a run that needs more stops with a clear error.

The call stack `stk` is a chain of patterns s0 .. s<stack_depth>, the exception stack
`estk` one of e0 .. e<handler_depth>. A push from the top has no learned successor; the
engine's guard on both regions turns that into a CapacityError naming the timestep and
the region, on every backend, where the run used to go on until max_steps (a hang).
"""

from __future__ import annotations

import pytest
from neuroceril.formats.reader import read_all
from neuroceril.vm.build import Sizes
from neuroceril.vm.machine import MachineError, run_program

READ_FIRST = "(var KEYS (read)) (print (car KEYS))"
# A recursion that is not a tail call keeps a frame per level: n elements need n + 5.
DEEP = (
    "(defun deep (xs) (if xs (cons (car xs) (deep (cdr xs))) NIL)) "
    "(print (car (deep '({})))) (print 'done)"
)
# A tail call keeps none: the walk runs over any length.
WALK = "(defun walk (xs) (if xs (progn (car xs) (walk (cdr xs))) NIL)) (walk '({})) (print 'done)"
NEST = "(defun nest (l) (try (if l (nest (cdr l)) 'bottom) 'caught)) (print (nest '({})))"


def _walk(n: int) -> list:
    return read_all(WALK.format(" ".join("a" for _ in range(n))))


def _deep(n: int) -> list:
    return read_all(DEEP.format(" ".join("a" for _ in range(n))))


def _overflow(err: pytest.ExceptionInfo, region: str) -> None:
    """The error names the stack, its depth's field and the timestep, as the engine's
    CapacityError (its cause) does."""
    import neuroceril_cpp as nc

    cause = err.value.__cause__
    assert isinstance(cause, nc.CapacityError)
    assert cause.region == region and cause.timestep > 0
    assert f"timestep {cause.timestep}" in str(err.value)
    assert f"region '{region}'" in str(err.value)


@pytest.mark.parametrize("backend", ["emulated", "neural", "check"])
def test_reading_a_list_deeper_than_the_stack_stops_with_an_overflow(backend):
    # The reader recurses once per element: a list of n elements needs n + 2 frames.
    sizes = Sizes(mem=8192)
    fits = run_program(read_all(READ_FIRST), backend, sizes=sizes, inputs=[["a"] * 508])
    assert (fits.reason, fits.output, fits.mismatch) == ("halted", "a\n", None)
    with pytest.raises(MachineError, match="stack overflow: the machine's call stack holds 510 "):
        run_program(read_all(READ_FIRST), backend, sizes=sizes, inputs=[["a"] * 509])
    with pytest.raises(MachineError) as err:
        run_program(read_all(READ_FIRST), backend, sizes=sizes, inputs=[["a"] * 511])
    _overflow(err, "stk")
    assert "Sizes.stack_depth" in str(err.value)


@pytest.mark.parametrize("depth", [510, 40])
def test_the_stack_holds_exactly_stack_depth_frames(depth):
    # A recursion over n elements needs n + 5 frames, whatever the depth: the last one
    # that fits uses every frame, one more element overflows.
    sizes = Sizes(mem=8192, stack_depth=depth)
    res = run_program(_deep(depth - 5), "emulated", sizes=sizes)
    assert (res.reason, res.output) == ("halted", "a\ndone\n")
    with pytest.raises(MachineError, match=f"call stack holds {depth} frames") as err:
        run_program(_deep(depth - 4), "emulated", sizes=sizes, max_steps=10**7)
    _overflow(err, "stk")


@pytest.mark.parametrize(("backend", "n"), [("emulated", 3000), ("check", 300)])
def test_a_tail_call_keeps_no_frame(backend, n):
    # n tail calls on a stack of 40 frames (each call still makes a namespace)
    sizes = Sizes(mem=16384, ns=1 << 17, stack_depth=40)
    res = run_program(_walk(n), backend, sizes=sizes, max_steps=10**8)
    assert (res.reason, res.output, res.mismatch) == ("halted", "done\n", None)


def test_the_guard_stops_the_neural_network_without_its_self_check():
    from neuroceril.vm.machine import Machine

    sizes = Sizes(mem=8192, ns=1 << 16, stack_depth=40)
    machine = Machine(_deep(37), "neural", sizes=sizes, self_check=False)
    with pytest.raises(MachineError) as err:
        machine.feed([])
    _overflow(err, "stk")


@pytest.mark.parametrize("backend", ["emulated", "neural"])
def test_nested_handlers_past_the_exception_stack_stop_with_an_overflow(backend):
    # nest over n elements opens n + 1 nested try handlers.
    sizes = Sizes(mem=8192, handler_depth=20)
    items = " ".join("a" for _ in range(19))
    res = run_program(read_all(NEST.format(items)), backend, sizes=sizes)
    assert (res.reason, res.output) == ("halted", "bottom\n")
    with pytest.raises(MachineError, match="holds 20 nested try handlers") as err:
        run_program(read_all(NEST.format(items + " a")), backend, sizes=sizes)
    _overflow(err, "estk")


def test_the_default_exception_stack_holds_62_handlers():
    items = " ".join("a" for _ in range(61))
    res = run_program(read_all(NEST.format(items)), "emulated", sizes=Sizes(mem=8192))
    assert res.output == "bottom\n"
    with pytest.raises(MachineError, match="Sizes.handler_depth"):
        run_program(read_all(NEST.format(items + " a")), "emulated", sizes=Sizes(mem=8192))


def test_a_stack_of_no_frames_is_refused():
    with pytest.raises(ValueError, match="Sizes.stack_depth must be at least 1"):
        run_program(read_all("(print 'a)"), "emulated", sizes=Sizes(stack_depth=0))


def test_the_cli_reports_an_overflow_and_exits_with_an_error(tmp_path):
    from neuroceril.cli import main

    program = tmp_path / "deep.lisp"
    program.write_text(READ_FIRST)
    feed = tmp_path / "keys.lisp"
    feed.write_text("(" + " a" * 600 + ")")
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["run", str(program), "--input", str(feed)])
    assert code != 0
    assert "stack overflow" in err.getvalue() and "region 'stk'" in err.getvalue()
