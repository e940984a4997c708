"""Reading input: `read_expr`, `read_list` and `intern` (a symbol in lex -> its atom in
mem, made if new), the primitive read, and the machine's own read-eval-print loop
(`repl`), whose handler reports an uncaught error and reads on.
"""

from __future__ import annotations

from ..coder import Coder, cp
from ..language import REPL_MARKER
from ..layout import EXCEPTION_SLOTS
from ..micro import Microcode, act, bias, conv, learn, noise, prt, read, stash


def reader(m: Microcode, k: Coder) -> None:
    """Routines read_expr, read_list, intern, prim_read and repl."""
    # read_expr: the next expression from the input tokens (via the read gate) -> mem.
    r = m.routine("read_expr")
    r.label("start")
    r.step(read("lex"))
    r.branch("lex", {"(": "list", ")": "stray"}, "atom")
    r.label("stray")
    k.error(r, "error:unexpected-close")
    r.label("atom")
    r.jump("intern.start")
    r.label("list")
    r.jump("read_list.start")

    # read_list: elements up to the closing parenthesis -> a fresh list.
    r = m.routine("read_list")
    r.label("start")
    r.step(read("lex"))
    r.branch("lex", {")": "end", "(": "sub"}, "atom")
    r.label("end")
    k.constant(r, "NIL")
    k.give_back(r)
    r.label("atom")
    k.call(r, "intern.start")
    r.jump("element")
    r.label("sub")
    k.call(r, "read_list.start")
    r.label("element")
    r.step(cp("mem", "val"))
    k.call(r, "read_list.start", ("val",))
    r.jump("make_cons.start")

    # intern: lex = a symbol -> mem = its atom, made (and learned) if the symbol is new.
    # The symbol waits in lex's stash; the one-shot match tells whether the atom that
    # lex_mem retrieves names it.
    r = m.routine("intern")
    r.label("start")
    r.step(stash("lex"), learn("lex_same"), act("lex_mem"), conv("mem_auto"))
    r.step(act("mem_lex"))
    r.step(act("lex_same"))
    r.branch("cmp", {"true": "known"}, "new")
    r.label("known")
    k.give_back(r)
    r.label("new")
    r.step(noise("mem"), bias("type", "symbol"), noise("bctx"))
    k.give_back(
        r,
        learn("mem_auto"),
        learn("mem_type"),
        learn("mem_lex", tgt_stash=True),
        learn("lex_mem", src_stash=True),
        learn("lex_bctx", src_stash=True),
        learn("lex_auto", src_stash=True, tgt_stash=True),
    )

    r = m.routine("prim_read")
    r.label("start")
    r.jump("read_expr.start")

    # The machine's own read-eval-print loop.
    # Each input runs under the REPL's own handler: an uncaught error is reported and the
    # loop goes on in the global namespace.
    r = m.routine("repl")
    r.label("loop")
    k.constant(r, REPL_MARKER)
    r.step(cp("mem", "ex"), act("estk_push"))
    r.step(*[learn(f"estk_{s}") for s in EXCEPTION_SLOTS])
    k.call(r, "read_expr.start")
    k.call(r, "eval")
    k.call(r, "print_value")
    r.step(act("estk_pop"), bias("lex", "<nl>"))
    r.jump("loop", prt("lex"))
