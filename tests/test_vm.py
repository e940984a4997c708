"""The neural LISP machine: programs with expected output on each backend."""

from __future__ import annotations

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.vm.build import Sizes  # noqa: E402
from neuroceril.vm.machine import run_source  # noqa: E402

PROGRAMS = [
    ("quote", "(print (quote hello))", "hello\n"),
    ("list", "(print '(a b c))", "(a b c)\n"),
    ("car", "(print (car '(a b)))", "a\n"),
    ("cons", "(print (cons 'x '(y)))", "(x y)\n"),
    ("defun", "(defun f (x) (cons x x)) (print (f 'a))", "(a . a)\n"),
    ("var_setq", "(var x 'q) (print x) (setq x 'r) (print x)", "q\nr\n"),
    ("if_eq", "(print (if (eq 'a 'a) 'yes 'no)) (print (if (eq 'a 'b) 'yes 'no))", "yes\nno\n"),
    ("let", "(let ((a 'p) (b 'q)) (print (list a b)))", "(p q)\n"),
    (
        "append",
        "(defun app (a b) (if a (cons (car a) (app (cdr a) b)) b)) (print (app '(1 2 3) '(4 5)))",
        "(1 2 3 4 5)\n",
    ),
    (
        "reverse",
        "(defun rev (l acc) (if l (rev (cdr l) (cons (car l) acc)) acc))"
        " (print (rev '(a b c d) NIL))",
        "(d c b a)\n",
    ),
    (
        "closure",
        "(var mk (lambda (x) (lambda (y) (list x y)))) (var g (mk 'one)) (print (g 'two))",
        "(one two)\n",
    ),
    (
        "and_or",
        "(print (and 'a 'b)) (print (and 'a NIL)) (print (or NIL 'c)) (print (or NIL false))",
        "b\nNIL\nc\nfalse\n",
    ),
    ("cond", "(print (cond ((eq 'a 'b) 'first) ((eq 'a 'a) 'second) (true 'third)))", "second\n"),
    (
        "predicates",
        "(print (atom 'a)) (print (atom '(a))) (print (listp NIL)) (print (not NIL))",
        "true\nfalse\ntrue\ntrue\n",
    ),
    ("eval", "(print (eval '(car '(z w))))", "z\n"),
    ("progn", "(print (progn 'a 'b))", "b\n"),
    ("setq_outer", "(var x 'a) (defun set-x (v) (setq x v)) (set-x 'b) (print x)", "b\n"),
    ("shadowing", "(var x 'outer) (defun f (x) x) (print (f 'inner)) (print x)", "inner\nouter\n"),
]

PROGRAMS += [
    ("try_raise", "(print (try (raise) 'caught))", "caught\n"),
    ("try_no_error", "(print (try 'fine 'caught))", "fine\n"),
    ("try_without_handler", "(print (try (car (raise))))", "NIL\n"),
    ("unbound_is_catchable", "(print (try undefined-var 'handled))", "handled\n"),
    ("nested_try", "(print (try (try (raise) (raise)) 'outer))", "outer\n"),
    (
        "raise_from_function",
        "(defun f (x) (if x (raise) 'ok)) (print (try (f 'a) 'err)) (print (f NIL))",
        "err\nok\n",
    ),
    ("dolist", "(dolist (x '(a b c)) (print x))", "a\nb\nc\n"),
    (
        "loop_exit_by_raise",
        "(var n '(1 2 3)) (print (try (loop (print (car n)) (setq n (cdr n))"
        " (if n NIL (raise))) 'done))",
        "1\n2\n3\ndone\n",
    ),
    ("longer", "(print (longer? '(a b c) '(d e))) (print (longer? '(a) '(d e)))", "true\nfalse\n"),
    (
        "y_combinator",
        "(var Y (lambda (f) ((lambda (x) (f (lambda (v) ((x x) v))))"
        " (lambda (x) (f (lambda (v) ((x x) v)))))))"
        " (var len (Y (lambda (self) (lambda (l) (if l (cons 'i (self (cdr l))) NIL)))))"
        " (print (len '(a b c)))",
        "(i i i)\n",
    ),
]

SMALL = Sizes(mem=1024, ns=1024)


@pytest.mark.parametrize("name, source, expected", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_emulated(name, source, expected):
    res = run_source(source, backend="emulated")
    assert res.reason == "halted"
    assert res.output == expected


@pytest.mark.parametrize("name, source, expected", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_check_neural_matches_emulator(name, source, expected):
    res = run_source(source, backend="check", sizes=SMALL)
    assert res.mismatch is None, str(res.mismatch)
    assert res.output == expected
    emu = run_source(source, backend="emulated", sizes=SMALL)
    assert res.timesteps == emu.timesteps
    assert res.metrics == emu.metrics


def test_neural_backend_alone_prints_the_same():
    src = PROGRAMS[9][1]
    res = run_source(src, backend="neural", sizes=SMALL)
    assert res.output == PROGRAMS[9][2]
    assert res.timesteps == run_source(src, backend="emulated").timesteps


@pytest.mark.parametrize(
    "source, error",
    [
        ("(print y)", "error:unbound-variable"),
        ("(raise)", "error:raise"),
        ("('a 'b)", "error:not-a-function"),
    ],
)
def test_uncaught_errors_halt_with_a_clear_error(source, error):
    res = run_source(source, backend="emulated")
    assert res.error == error
    assert res.reason == "halted"


def test_memory_metrics_count_run_time_associations_only():
    res = run_source("(print (cons 'x '(y)))", backend="emulated")
    # One new cons cell: one attractor, its car and cdr transitions, no bindings.
    assert res.metrics["attractors"] == 1
    assert res.metrics["transitions"] == 2
    assert res.metrics["bindings"] == 0
    quoted = run_source("(print '(x y))", backend="emulated")
    assert quoted.metrics["attractors"] == 0  # program cells are flashed, not counted
