"""The special forms: quote, if, progn, lambda, defun, var, setq, let, and, or, cond,
label and repl.

Each `form_<name>` routine starts with ex = the whole form and env = the environment,
and gives back the form's value in mem (or jumps to eval or body, a tail call).
"""

from __future__ import annotations

from ..coder import DEREF, Coder, check_kind, cp, pair_value, pairs_first, pairs_next
from ..language import SPECIAL_FORMS
from ..micro import Microcode, act, bias, conv, learn, noise, stash


def special_forms(m: Microcode, k: Coder) -> None:
    """The special forms, in groups."""
    _quote_if_progn(m, k)
    _closures(m, k)
    _bindings(m, k)
    _logic(m, k)


def _quote_if_progn(m: Microcode, k: Coder) -> None:
    """Forms quote, if and progn: choosing what to evaluate next."""
    # Each starts with ex = the whole form, env = the environment.
    r = m.routine("form_quote")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"), last=(act("stk_ret"),))
    r.ret()

    r = m.routine("form_if")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"nil": "else", "false": "else"}, "then")
    r.label("then")
    k.walk(r, "dda", cp("ex", "mem"))
    r.jump("eval")
    r.label("else")
    k.walk(r, "ddd", cp("ex", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "none"}, "some")
    r.label("none")
    k.give_back(r)  # mem = NIL
    r.label("some")
    r.step(bias("mctx", "car"))
    r.step(*DEREF)
    r.jump("eval")

    r = m.routine("form_progn")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("body")


def _closures(m: Microcode, k: Coder) -> None:
    """Forms lambda and defun, and the cells that hold a function (closure or ctor)."""
    # (lambda params body...) -> a closure: car -> (params . body), ns -> env
    r = m.routine("form_lambda")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("make_closure.start")
    # make_closure / make_ctor: mem = (params . body) -> a function cell of that type.
    for name, kind in (("make_closure", "closure"), ("make_ctor", "ctor")):
        c = m.routine(name)
        c.label("start")
        c.step(stash("mem"), noise("mem"), bias("type", kind), bias("mctx", "car"), cp("env", "ns"))
        c.step(
            learn("mem_auto"),
            learn("mem_type"),
            learn("mem_mem", "mctx", tgt_stash=True),
            learn("mem_ns"),
            act("stk_ret"),
        )
        c.ret()

    # (defun name params body...) binds name to a closure in env
    r = m.routine("form_defun")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))  # mem = (name params . body)
    r.step(cp("mem", "val"), bias("mctx", "cdr"))
    r.step(*DEREF)  # mem = (params . body)
    k.call(r, "make_closure.start", ("val",))
    k.walk(r, "a", cp("val", "mem"), cp("mem", "tmp"))
    r.step(act("mem_lex"), conv("lex_auto"), cp("tmp", "mem"))
    # A function named like a special form could never be called: refuse it.
    r.branch("lex", {f: "reserved" for f in SPECIAL_FORMS}, "named")
    r.label("reserved")
    k.error(r, "error:reserved-name")
    r.label("named")
    k.define(r)
    k.give_back(r)


def _bindings(m: Microcode, k: Coder) -> None:
    """Forms var, setq and let: binding names in namespaces."""
    # (var name expr name expr ...) defines each name in the current namespace, in
    # turn; (var name) binds NIL. The value is the last one.
    r = m.routine("form_var")
    r.label("start")
    pairs_first(k, r, "pair", "none")
    r.label("pair")  # mem = a name, ex = the pairs from it on
    pair_value(k, r)
    k.call(r, "eval", ("ex", "lex"))
    k.define(r, "env", last=(cp("mem", "tmp"), cp("ex", "mem"), bias("mctx", "cdr")))
    pairs_next(k, r, "pair", "done")
    r.label("done")
    k.give_back(r, cp("tmp", "mem"))
    r.label("none")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()

    # (setq name expr ...) rebinds the nearest binding of each name; a name bound
    # nowhere is bound in the global namespace (the root of the chain), as the authors'
    # machines do. The value is the last one.
    r = m.routine("form_setq")
    r.label("start")
    pairs_first(k, r, "pair", "none")
    r.label("pair")
    pair_value(k, r)
    k.call(r, "eval", ("ex", "lex"))
    r.step(act("lex_bctx"), cp("env", "ns"), cp("mem", "tmp"))
    k.chain_search(r, "here", "nowhere", retrieve=False)
    r.label("here")
    r.jump("next", learn("ns_val", "bctx"), cp("ex", "mem"), bias("mctx", "cdr"))
    r.label("nowhere")  # ns = the root: the search climbed as far as it could
    k.define(r, None, last=(cp("ex", "mem"), bias("mctx", "cdr")))
    r.label("next")
    pairs_next(k, r, "pair", "done")
    r.label("done")
    k.give_back(r, cp("tmp", "mem"))
    r.label("none")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()

    # (let ((v e) ...) body...): sequential bindings in a new namespace (like let*)
    r = m.routine("form_let")
    r.label("start")
    k.call(r, "let_inner", ("env",))
    k.give_back(r)
    r = m.routine("let_inner")
    k.new_namespace(r, "env")
    k.walk(r, "da", cp("ex", "mem"), cp("nns", "env"))
    r.label("loop")
    r.step(act("mem_type"), cp("mem", "val"), bias("mctx", "car"))
    r.branch("type", {"nil": "run_body"}, "one")
    r.label("one")
    r.step(*DEREF)  # mem = (v e)
    k.walk(r, "a", cp("mem", "tmp"))  # mem = v
    r.step(act("mem_lex"), cp("tmp", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, conv("lex_auto"), bias("mctx", "car"))
    r.step(*DEREF)  # mem = e
    k.call(r, "eval", ("val", "ex", "lex"))
    k.define(r)
    k.walk(r, "d", cp("val", "mem"))
    r.jump("loop")
    r.label("run_body")
    k.walk(r, "dd", cp("ex", "mem"))
    r.jump("body")


def _logic(m: Microcode, k: Coder) -> None:
    """Forms and, or and cond: short-circuit tests."""
    # (and a b ...) / (or a b ...): short-circuit, and the value is true or false, as
    # in the authors' machines (and of nothing is true, or of nothing false).
    for name, stop_on_false in (("and", True), ("or", False)):
        r = m.routine(f"form_{name}")
        r.label("start")
        k.walk(r, "d", cp("ex", "mem"))
        r.label("test")  # mem = the forms left
        r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
        r.branch("type", {"nil": "done"}, "one", *DEREF)
        r.label("one")  # mem = a form, ex = the forms from it on
        k.call(r, "eval", ("ex",), act("mem_type"))
        on_false, on_true = ("stop", "next") if stop_on_false else ("next", "stop")
        falsy = {"nil": on_false, "false": on_false}
        r.branch("type", falsy, on_true, cp("ex", "mem"), bias("mctx", "cdr"))
        r.label("next")
        r.jump("test", *DEREF)
        r.label("stop")
        k.constant(r, "false" if stop_on_false else "true", last=(act("stk_ret"),))
        r.ret()
        r.label("done")
        k.constant(r, "true" if stop_on_false else "false", last=(act("stk_ret"),))
        r.ret()

    # (cond (test form...) ...): the first clause whose test is true
    r = m.routine("form_cond")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.label("loop")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "none"}, "clause")
    r.label("none")
    k.give_back(r)
    r.label("clause")
    r.step(*DEREF, bias("mctx", "car"))  # mem = (test form...)
    r.step(*DEREF)  # mem = test
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"nil": "next", "false": "next"}, "chosen")
    r.label("next")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("loop")
    r.label("chosen")
    k.walk(r, "ad", cp("ex", "mem"))
    r.jump("body")


def other_forms(m: Microcode, k: Coder) -> None:
    """Forms label and repl."""
    # (label f (lambda ...)): the function, closed over a new namespace that binds f to
    # it, so that it can call itself (NeuroLISP).
    r = m.routine("form_label")
    r.label("start")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    check_kind(k, r, ("closure",), "error:not-a-function")
    r.step(act("mem_ns"), conv("ns_auto"), cp("mem", "val"))
    k.new_namespace(r, "ns")
    r.step(learn("mem_ns"))  # the function now closes over the new namespace
    k.walk(r, "da", cp("ex", "mem"))
    r.step(act("mem_lex"), conv("lex_auto"), cp("val", "mem"))
    k.define(r, "nns")
    k.give_back(r)

    # (repl): the machine's read-eval-print loop, on the rest of the input.
    r = m.routine("form_repl")
    r.label("start")
    r.jump("repl.loop")
