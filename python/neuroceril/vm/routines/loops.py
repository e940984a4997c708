"""Loops: (loop body...) and (dolist (x list [result]) body...). Each starts with ex =
the whole form and gives back its value in mem.
"""

from __future__ import annotations

from ..coder import DEREF, Coder, cp
from ..micro import Microcode, act, bias, conv


def loops(m: Microcode, k: Coder) -> None:
    """Forms loop and dolist."""
    # (loop body...): evaluate the body forever; leave it with raise inside a try.
    r = m.routine("form_loop")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    k.call(r, "body", ("ex",))
    r.jump("start")

    # (dolist (x list [result]) body...): x bound to each element in turn in a new
    # namespace; then the value of result (NIL without one), evaluated with x still
    # bound to the last element, as in the authors' machines.
    r = m.routine("form_dolist")
    r.label("start")
    k.call(r, "dolist_inner", ("env",))
    k.give_back(r)
    r = m.routine("dolist_inner")
    # The walk to the list passes (list [result]): tmp keeps it for the end.
    r.step(cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF, bias("mctx", "cdr"))  # mem = (x list [result])
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF, cp("mem", "tmp"))  # mem = the list's expression
    k.call(r, "eval", ("ex", "tmp"))
    k.new_namespace(r, "env", cp("mem", "val"))
    r.step(cp("nns", "env"))
    r.label("loop")  # val = elements left
    r.step(cp("val", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "done"}, "one", cp("tmp", "mem"), bias("mctx", "cdr"))
    r.label("done")
    r.step(*DEREF)  # mem = (result) or NIL
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": "no_result"}, "eval", *DEREF)
    r.label("no_result")
    k.give_back(r)  # mem = NIL
    r.label("one")
    k.walk(r, "daa", cp("ex", "mem"))  # (dolist (x ...) ...) -> x
    r.step(act("mem_lex"), conv("lex_auto"), cp("val", "mem"), bias("mctx", "car"))
    r.step(*DEREF)  # mem = element
    k.define(r, "env")
    k.walk(r, "dd", cp("ex", "mem"))
    k.call(r, "body", ("ex", "val", "tmp"))
    k.walk(r, "d", cp("val", "mem"))
    r.jump("loop", cp("mem", "val"))
