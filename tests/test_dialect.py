"""The one dialect: the rules checked before a run (file:line:col), the errors the
machine raises at run time, and `neuroceril run --input / --repl`.

The programs of tests/lisp show each construct working (test_vm runs them on every
backend); these tests show what happens when a program breaks a rule.
"""

from __future__ import annotations

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.cli import main  # noqa: E402
from neuroceril.formats.reader import Pos, read_all  # noqa: E402
from neuroceril.vm.build import Sizes  # noqa: E402
from neuroceril.vm.cli_run import run_exprs  # noqa: E402
from neuroceril.vm.image import Image  # noqa: E402
from neuroceril.vm.machine import run_source  # noqa: E402
from neuroceril.vm.syntax import check_program  # noqa: E402


def problems(text: str, session: bool = False) -> list[str]:
    """Take source text; return the checker's messages, 't.lisp:line:col: ...'."""
    return [str(p) for p in check_program(read_all(text, "t.lisp"), session=session)]


def write(tmp_path, text: str, name: str = "prog.lisp") -> str:
    """Take text; write it to tmp_path/name and return the path."""
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# -- the checker ------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, expected",
    [
        ("(car '(a) '(b))", "t.lisp:1:11: car takes 1 argument, given 2"),
        ("(if)", "t.lisp:1:1: if takes 2 to 3 arguments, given 0"),
        ("(cons 'a)", "t.lisp:1:1: cons takes 2 arguments, given 1"),
        ("(read 'x)", "t.lisp:1:7: read takes 0 arguments, given 1"),
        ("(print)", "t.lisp:1:1: print takes at least 1 argument, given 0"),
        ("(try a b c)", "t.lisp:1:10: try takes 1 to 2 arguments, given 3"),
        ("(set_attr o 'a 1 'b)", "t.lisp:1:18: set_attr takes an object, then key value"),
        ("(car 'a)", "t.lisp:1:6: car of an atom: it needs a list"),
        ("(cadr 5)", "t.lisp:1:7: cadr of an atom"),
        ("(send 'x m)", "t.lisp:1:7: send needs an object, not an atom"),
        ("(get_attr NIL 'a)", "t.lisp:1:11: get_attr needs an object"),
        ("(gethash 'k 'h)", "t.lisp:1:13: gethash needs a hash table"),
        ("(new 'Point)", "t.lisp:1:6: new needs a class, not an atom"),
        ("(true 'x)", "t.lisp:1:2: true is not a function"),
        ("('a 'b)", "t.lisp:1:2: 'a is not a function"),
        ("(defun if (x) x)", "t.lisp:1:8: defun: the function's name if is a special form"),
        ("(defun f x x)", "t.lisp:1:10: defun f: the parameters must be a list of names"),
        ("(lambda (a 1) a)", "t.lisp:1:12: lambda: a parameter must be a name"),
        ("(let (a) a)", "t.lisp:1:7: let: a binding must be (name value)"),
        ("(let x x)", "t.lisp:1:6: let: the bindings must be a list"),
        ("(var 'a 1)", "t.lisp:1:6: var: "),
        ("(cond x)", "t.lisp:1:7: cond: a clause must be (test form...)"),
        ("(dolist (x) x)", "t.lisp:1:9: dolist: the spec must be (name list [result])"),
        ("(label 1 (lambda () 1))", "t.lisp:1:8: label: the function's name must be a name"),
        ("(send o 5)", "t.lisp:1:9: send: the method must be a name or an expression"),
    ],
)
def test_a_broken_rule_is_named_with_its_place(text, expected):
    found = problems(text)
    assert len(found) == 1, found
    assert found[0].startswith(expected), found


@pytest.mark.parametrize(
    "item, expected",
    [
        ("5", "t.lisp:2:3: defclass C: an item must be (name (params) body...)"),
        ("()", "t.lisp:2:3: defclass C: an item must be"),
        ("(m)", "t.lisp:2:3: defclass C: a method needs a name and parameters"),
        ("(defun m)", "t.lisp:2:3: defclass C: a method needs a name and parameters"),
        ("(var x 1)", "t.lisp:2:4: defclass C: the method's name var is a special form"),
        ("(defun (m) () 1)", "t.lisp:2:10: defclass C: the method's name must be a name"),
        ("(m x x)", "t.lisp:2:6: defclass C: method m: the parameters must be a list"),
    ],
)
def test_a_malformed_defclass_body_is_named_with_its_place(item, expected):
    found = problems(f"(defclass C NIL\n  {item})")
    assert len(found) == 1 and found[0].startswith(expected), found


def test_a_further_form_of_a_cond_clause_that_is_not_a_call_says_why():
    # NeuroLISP's nl_y: the clause (true x) sits inside the first clause.
    text = "(defun f (x) (cond (x (print x)\n   (true x))))"
    [msg] = problems(text)
    assert msg.startswith("t.lisp:2:5: true is not a function (it is a further form")
    assert "NeuroLISP evaluated only a clause's first form" in msg


def test_what_is_not_code_is_not_checked():
    assert problems("(print '(car a b c))") == []  # quoted data
    assert problems("(defun list (a b) a) (list 1 2)") == []  # the program's own list
    assert problems("(defun f (type) (type 1 2))") == []  # a parameter named type
    # In a session, a top-level list after a (read) may be that read's data.
    assert problems("(print (read))\n(A (if))", session=True) == []
    assert problems("(print (read))\n(A (if))") == [
        "t.lisp:2:4: if takes 2 to 3 arguments, given 0"
    ]


def test_both_dialects_pass_the_checker():
    text = """
    (defclass Double NIL (defun init (self a b)) (defun foo (a) a))
    (defclass P NIL (init (x) (set_attr self 'x x)) (get () x))
    (var o (new Double 1 2) q (new P 3))
    (print (send o foo 'z) (send q 'get) (super 'get) (instance_of Double o))
    (print (dolist (x '(a b) x)) (setq a 1 b 2))
    (var h (makehash)) (sethash 'k 'v h) (print (gethash 'k h) (checkhash 'k h))
    ((label f (lambda (x) (if x (f (cdr x))))) '(1 2))
    (chain o q) (type-of o) (halt)
    """
    assert problems(text) == []


# -- errors at run time -----------------------------------------------------------------
@pytest.mark.parametrize(
    "source, error",
    [
        ("(defun f (x) x) (f 1 2)", "error:too-many-arguments"),
        ("((lambda () 1) 2)", "error:too-many-arguments"),
        ("(defclass C NIL (defun init (self a))) (new C 1 2)", "error:too-many-arguments"),
        ("(send 'x fly)", "error:not-an-object"),
        ("(get_attr '(a) 'x)", "error:not-an-object"),
        ("(has_attr 5 'x)", "error:not-an-object"),
        ("(set_attr 'a 'k 'v)", "error:not-an-object"),
        ("(chain 'a 'b)", "error:not-an-object"),
        ("(defclass C NIL) (chain (new C) 'b)", "error:not-an-object"),
        ("(gethash 'k 'h)", "error:not-a-hash"),
        ("(sethash 'k 'v (list 1))", "error:not-a-hash"),
        ("(defclass C NIL) (send (new C) '(a b))", "error:bad-name"),
        ("(defclass C NIL) (get_attr (new C) (new C))", "error:bad-name"),
        ("(sethash '(k) 'v (makehash))", "error:bad-name"),
        ("(eval '(defclass C NIL 5))", "error:bad-defclass"),
        ("(eval '(defclass C NIL (if (x) x)))", "error:reserved-name"),
        ("(instance_of 'a 'b)", "error:not-a-class"),
        ("(defclass C NIL) (send (new C) fly)", "error:unknown-method"),
        ("(defclass C NIL (m () (super 'm))) (send (new C) m)", "error:no-super"),
        ("(defclass C NIL) (set_attr (new C) 'fly 1) (send (new C) fly)", "error:unknown-method"),
    ],
)
def test_a_wrong_kind_at_run_time_is_a_named_error(source, error):
    res = run_source(source, backend="emulated")
    assert res.error == error and res.reason == "halted"


def test_named_errors_are_catchable():
    res = run_source("(print (try (send 'x fly) 'caught) (try (gethash 1 2) 'again))")
    assert res.output == "caught again\n"


def test_an_attribute_never_stands_for_a_method_nor_a_global_for_an_attribute():
    src = """(defclass C NIL (m () 'method))
    (var o (new C) g 'global)
    (set_attr o 'm 'attribute)
    (print (send o m) (o 'm) (has_attr o 'g) (o 'g))"""
    # (o 'g) looks names up through the object's chain, as the authors' machines do.
    assert run_source(src).output == "method attribute false global\n"


@pytest.mark.parametrize("value", ["'a", "2", "2.0", '"s"', "true", "(lambda (x) x)", "(makehash)"])
@pytest.mark.parametrize("prim", ["car", "cdr", "cadr", "cddr", "caddr"])
def test_car_and_cdr_of_what_is_no_list_is_a_named_error(prim, value):
    # they printed ? (no symbol) and went on; the argument's kind is checked in a step
    # the primitive already takes, so a list costs no timestep more (the pinned counts)
    res = run_source(f"(var x {value}) (print ({prim} x)) (print 'after)", backend="emulated")
    assert res.error == "error:not-a-list" and res.reason == "halted", res.output
    assert res.output.split() == ["error:not-a-list"]


def test_car_and_cdr_of_a_list_or_NIL_cost_what_they_did():
    src = "(var n NIL l '(a b c)) (print (car n) (cdr n) (car l) (cdr l) (cadr l) (caddr l))"
    res = run_source(src, backend="check")
    assert res.output == "NIL NIL a (b c) b c\n" and res.error is None
    assert res.timesteps == 477  # as before the check
    caught = run_source("(var x 'a) (print (try (car x) 'caught))")
    assert caught.output == "caught\n"


# -- where an uncaught error happened ------------------------------------------------
def test_image_knows_where_each_cell_was_written():
    image = Image()
    exprs = read_all("(f a\n   b)\n(g b)", "w.lisp")
    cells = [image.add(e) for e in exprs]
    assert image.where[cells[0]] == [Pos("w.lisp", 1, 1)]
    tail = image.cells[image.cells[cells[0]].cdr].cdr  # (b): the tail from b on
    assert image.where[tail][0] == Pos("w.lisp", 2, 4)
    assert image.where[image.atoms["b"]] == [Pos("w.lisp", 2, 4), Pos("w.lisp", 3, 4)]


def test_an_atom_met_many_times_is_noted_once_per_place_in_linear_time(monkeypatch):
    # A long input names the same object once an action: noting each occurrence must
    # not compare it with every earlier one.
    n = 2000
    exprs = read_all("\n".join("(at cart)" for _ in range(n)), "long.demo")
    image = Image()
    for e in exprs:
        image.add(e)
    again = [image.add(e) for e in exprs[:3]]  # the same places again add nothing
    assert len(set(again)) == 1
    places = image.where[image.atoms["cart"]]
    assert places == [Pos("long.demo", line, 5) for line in range(1, n + 1)]
    calls = 0
    real_eq = Pos.__eq__

    def counting_eq(self, other):
        nonlocal calls
        calls += 1
        return real_eq(self, other)

    monkeypatch.setattr(Pos, "__eq__", counting_eq)
    image = Image()
    for e in exprs:
        image.add(e)
    assert calls < 4 * n  # a scan of each atom's places would be about n * n / 2


@pytest.mark.parametrize(
    "source, message",
    [
        ("(print 'a)\n(print (car y))", "prog.lisp:2:13: uncaught error:unbound-variable y"),
        ("(defun f (x) x)\n(f 1\n   2)", "prog.lisp:3:4: uncaught error:too-many-arguments"),
        ("(defclass C NIL)\n  (send (new C) fly)", "prog.lisp:2:3: uncaught error:unknown-method"),
        (
            "(print (car x))\n(print (car x))",
            "prog.lisp:1:13: uncaught error:unbound-variable x "
            "(the same expression is also at 2:13)",
        ),
    ],
)
def test_an_uncaught_error_is_reported_at_its_place(tmp_path, capsys, source, message):
    path = write(tmp_path, source)
    assert main(["run", path]) == 1
    err = capsys.readouterr().err
    assert err.startswith(str(tmp_path / message)), err


def test_an_error_in_a_shared_expression_names_every_place(tmp_path, capsys):
    # Identical expressions are one cell: the machine cannot tell which one failed.
    path = write(tmp_path, "(print 'a)\n(defun f () (g 1))\n(defun h () (g 1))\n(h)")
    assert main(["run", path]) == 1
    err = capsys.readouterr().err
    assert "uncaught error:unbound-variable g" in err
    assert "(the same expression is also at 3:14)" in err


def test_a_broken_rule_stops_the_run_before_it_starts(tmp_path, capsys):
    path = write(tmp_path, "(print 'never)\n(print (car '(a) '(b)))")
    assert main(["run", path]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err == f"{path}:2:18: car takes 1 argument, given 2\n"


# -- run --input and run --repl ---------------------------------------------------------
def test_run_input_serves_each_expression_then_nil(tmp_path, capsys):
    prog = write(tmp_path, "(print (read)) (print (read) (read)) (print (read))")
    data = write(tmp_path, '(a \'b)  # a comment\n  2.0 "s"\n', "data.lisp")
    assert main(["run", prog, "--input", data]) == 0
    assert capsys.readouterr().out == '(a (quote b))\n2.0 "s"\nNIL\n'


def test_run_input_until_nil_ends_a_reading_loop(tmp_path, capsys):
    prog = write(tmp_path, "(defun all (x) (if x (cons x (all (read))) NIL))\n(print (all (read)))")
    data = write(tmp_path, "p q r", "data.lisp")
    assert main(["run", prog, "--input", data]) == 0
    assert capsys.readouterr().out == "(p q r)\n"


def test_run_input_file_errors_exit_2(tmp_path, capsys):
    prog = write(tmp_path, "(print (read))")
    assert main(["run", prog, "--input", str(tmp_path / "none")]) == 2
    assert "no such file" in capsys.readouterr().err
    bad = write(tmp_path, "(a\n (b", "bad.lisp")
    assert main(["run", prog, "--input", bad]) == 2
    assert capsys.readouterr().err == f"{bad}:2:2: unclosed '('\n"


def test_run_repl_prints_each_value_after_what_the_form_prints(tmp_path, capsys):
    path = write(tmp_path, "(defun f (x) (print x) (list x x))\n(f 'a)\n'done\n")
    assert main(["run", path, "--repl"]) == 0
    assert capsys.readouterr().out == "#FUNCTION\na\n(a a)\ndone\n"


def test_run_repl_read_takes_the_next_form_of_the_file(tmp_path, capsys):
    path = write(tmp_path, "(print (list (read) (read)))\nA\n(B C)\n(halt)\n'never")
    assert main(["run", path, "--repl"]) == 0
    assert capsys.readouterr().out == "(A (B C))\n(A (B C))\n"


def test_run_repl_reports_an_error_and_goes_on(tmp_path, capsys):
    path = write(tmp_path, "(car nope)\n'after\n")
    assert main(["run", path, "--repl"]) == 1
    cap = capsys.readouterr()
    assert cap.out == "after\n" and "uncaught error:unbound-variable" in cap.err


def test_run_exprs_counts_from_a_printed_marker():
    out = run_exprs(read_all("(cons 'a 'b) (print 'go) (cons 'c 'd)"))
    whole, after = out.metrics(), out.metrics("go")
    assert whole["attractors"] == 2 and after["attractors"] == 1
    assert after["timesteps"] < whole["timesteps"] == out.timesteps


def test_run_exprs_sizes_the_neural_machine_from_a_rehearsal():
    exprs = read_all("(print (read)) A")
    out = run_exprs(exprs, mode="repl", backend="check")
    assert out.mismatch is None and out.printed == ["A", "A"]
    rehearsal = run_exprs(exprs, mode="repl")
    assert out.sizes == Sizes.for_run(rehearsal.machine.built.image, rehearsal.metrics())
