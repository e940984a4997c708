"""The exception stack: try, raise, and `unwind`, which takes the error in lex and
resumes at the innermost try's handler (or the REPL's), or halts with the error printed.
"""

from __future__ import annotations

from ..coder import DEREF, Coder, cp
from ..layout import EXCEPTION_SLOTS
from ..micro import Microcode, act, bias, learn, prt


def exceptions(m: Microcode, k: Coder) -> None:
    """Forms try and raise, and routine unwind."""
    # (try expr [handler]): the exception stack remembers where to resume -- the runtime
    # stack pointer, the environment and the try form -- and a raise restores them.
    r = m.routine("form_try")
    r.label("start")
    r.step(act("estk_push"))
    r.step(*[learn(f"estk_{s}") for s in EXCEPTION_SLOTS], cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)  # mem = expr
    k.call(r, "eval", (), act("estk_pop"))
    k.give_back(r)

    r = m.routine("form_raise")
    r.label("start")
    k.error(r, "error:raise")

    # unwind: lex = the error. Resume at the innermost try's handler, in its environment,
    # giving back to whoever evaluated the try; with no try left, report and halt.
    r = m.routine("unwind")
    r.branch("estk", {"e0": "uncaught"}, "handle")
    r.label("handle")
    r.step(*[act(f"estk_{s}") for s in EXCEPTION_SLOTS], act("estk_pop"))
    r.step(cp("ex", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"marker": "at_repl"}, "try_form")
    r.label("at_repl")  # the REPL catches it: report, and read the next input
    r.jump("repl.loop", prt("lex"))
    r.label("try_form")
    k.walk(r, "dd", cp("ex", "mem"))
    r.step(act("mem_type"), bias("mctx", "car"))
    r.branch("type", {"nil": "no_handler"}, "handler")
    r.label("no_handler")
    k.give_back(r)  # mem = NIL
    r.label("handler")
    r.step(*DEREF)
    r.jump("eval")
    r.label("uncaught")
    r.halt(prt("lex"))
