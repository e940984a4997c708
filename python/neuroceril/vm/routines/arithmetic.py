"""Arithmetic on the machine's integers: the primitives +, -, < and <=.

The machine has no adder. Its integers are atoms named by their text, and the builder
learns a table of associations between those names (`neuroceril.vm.build.integer_table`):
four namespaces that the global one links to under the names of TABLE_LINKS, each
binding every integer's name -- #sign to true, NIL or false (positive, zero, negative),
#succ to the integer after it, #pred to the one before it, #down to the next one towards
zero (0 binds nothing there). Arithmetic walks them, one lookup at a time, as a child
counts on its fingers: (+ a b) steps a up |b| times while b steps down to zero, so its
cost grows with |b|, not with a.

Each `prim_<name>` starts with ex = the whole form, which stays there for the errors: an
argument that is not an integer of the table (a float, a symbol, a list, an integer read
at run time past the table) raises error:not-an-integer; a result past the table raises
error:out-of-range. Timesteps (emulated and neural alike; tests/test_vm.py counts them):
(+ a b) and (- a b) cost 10 per unit of |b| on top of a constant, (< a b) and (<= a b) 10
per unit of the smaller magnitude when both have one sign, a constant otherwise.
"""

from __future__ import annotations

from ..coder import Coder, cp, eval_args, truth
from ..language import DOWN_LINK, GLOBAL_NS, PRED_LINK, SIGN_LINK, SUCC_LINK
from ..micro import Microcode, Op, Routine, act, bias, conv

_NOT_INTEGER = "error:not-an-integer"


def arithmetic(m: Microcode, k: Coder) -> None:
    """Primitives +, -, < and <=, and the walk that + and - share."""
    for name, up in (("+", SUCC_LINK), ("-", PRED_LINK)):
        _sum(m, k, name, up)
    _walk(m, k)
    _less(m, k, "<", swap=False)
    _less(m, k, "<=", swap=True)


def _table(k: Coder, r: Routine, *first: Op) -> None:
    """Check that the machine has an integer table: continue with ns = the global
    namespace and bctx = SIGN_LINK, or raise error:not-an-integer (a machine built without
    one: no arithmetic in its program and no Sizes.integers). 4 steps; the first runs
    `first` too."""
    have, none = k.fresh("table"), k.fresh("no_table")
    r.step(*first, bias("ns", GLOBAL_NS), bias("bctx", SIGN_LINK))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": have}, none)
    r.label(none)
    k.error(r, _NOT_INTEGER)
    r.label(have)


def _follow(r: Routine, link: str, *first: Op, last: tuple[Op, ...] = ()) -> None:
    """ns <- the table the global namespace links to under `link` (2 steps; the first
    runs `first`, the second `last`)."""
    r.step(*first, bias("ns", GLOBAL_NS), bias("bctx", link))
    r.step(act("ns_up", "bctx"), conv("ns_auto"), *last)


def _sign(k: Coder, r: Routine, neg: str, zero: str, pos: str, *after: Op) -> None:
    """mem = a value whose type the step before read, ns = #sign: continue at `neg`,
    `zero` or `pos` by the integer's sign (mem = true, NIL or false), or raise
    error:not-an-integer. 6 steps; the last (a branch) runs `after`."""
    number, known, bad = k.fresh("number"), k.fresh("integer"), k.fresh("not_integer")
    r.branch("type", {"number": number}, bad, act("mem_lex"))
    r.label(number)
    r.step(conv("lex_auto"))
    r.step(act("lex_bctx"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"), act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": known}, bad, act("mem_type"))
    r.label(bad)
    k.error(r, _NOT_INTEGER)
    r.label(known)
    r.branch("type", {"false": neg, "nil": zero, "true": pos}, bad, *after)


def _sum(m: Microcode, k: Coder, name: str, up: str) -> None:
    """(+ a b) or (- a b): a's integer check, b's sign, then `int_walk` moves a through
    the table under `up` (#succ's link for +) while b is above zero, the other way while it is
    below."""
    down = PRED_LINK if up == SUCC_LINK else SUCC_LINK
    r = m.routine(f"prim_{name}")
    r.label("start")
    eval_args(k, r, 2)  # val = a, mem = b
    _table(k, r, cp("mem", "tmp"))
    r.step(act("ns_up", "bctx"), conv("ns_auto"), cp("val", "mem"))  # ns = #sign, mem = a
    r.step(act("mem_type"))
    _sign(k, r, "a", "a", "a", cp("tmp", "mem"))
    r.label("a")
    r.step(act("mem_type"))
    _sign(k, r, "below", "zero", "above")
    r.label("zero")
    k.give_back(r, cp("val", "mem"))
    for label, link in (("above", up), ("below", down)):
        r.label(label)
        _follow(r, DOWN_LINK)
        _follow(r, link, cp("ns", "nns"))  # nns = #down
        r.jump("int_walk.start", cp("ns", "env"))  # env = the table a moves through


def _walk(m: Microcode, k: Coder) -> None:
    """Routine int_walk: val = a, tmp = b (not 0), env = the table a moves through, nns =
    #down. Until b is 0: b moves one towards 0 and a one through env's table; gives back
    a, or raises error:out-of-range when a has no next integer there. 10 steps a round."""
    r = m.routine("int_walk")
    r.label("start")
    r.step(cp("tmp", "mem"), cp("nns", "ns"))
    r.label("count")  # mem = b, ns = #down
    _lookup(r, cp("mem", "tmp"))
    r.branch("cmp", {"true": "move"}, "done", cp("val", "mem"), cp("env", "ns"))
    r.label("move")  # mem = a, ns = its table
    _lookup(r, cp("mem", "val"))
    r.branch("cmp", {"true": "count"}, "out", cp("tmp", "mem"), cp("nns", "ns"))
    r.label("out")
    k.error(r, "error:out-of-range")
    r.label("done")
    k.give_back(r)


def _lookup(r: Routine, *last: Op) -> None:
    """mem = an integer's atom, ns = a table: mem = what the table binds it to, and cmp
    (in the step after these) = whether it binds it. 4 steps; the last runs `last`,
    which may copy mem (the value) away."""
    r.step(act("mem_lex"), conv("lex_auto"))
    r.step(act("lex_bctx"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"), act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"), *last)


def _less(m: Microcode, k: Coder, name: str, swap: bool) -> None:
    """(< a b), or with `swap` (<= a b) as (not (< b a)). By the signs when they differ;
    when both are positive both step down towards zero until one is there (b first: a
    tie is not less), when both are negative both step up (a first)."""
    yes, no = ("no", "yes") if swap else ("yes", "no")
    r = m.routine(f"prim_{name}")
    r.label("start")
    eval_args(k, r, 2)  # val = a, mem = b
    if swap:  # x = b, y = a: val = x, tmp = y
        r.step(cp("val", "mem"), cp("mem", "tmp"))
        _table(k, r, cp("tmp", "val"), cp("mem", "tmp"))
    else:  # x = a, y = b
        _table(k, r, cp("mem", "tmp"))
    r.step(act("ns_up", "bctx"), conv("ns_auto"), cp("val", "mem"))  # ns = #sign, mem = x
    r.step(act("mem_type"))
    _sign(k, r, "x_neg", "x_zero", "x_pos", cp("tmp", "mem"))
    for x, cases in (
        ("x_neg", ("both_neg", yes, yes)),
        ("x_zero", (no, no, yes)),
        ("x_pos", (no, no, "both_pos")),
    ):
        r.label(x)
        r.step(act("mem_type"))
        _sign(k, r, *cases)
    # Both of one sign: walk both towards 0 through #down; whichever gets there first
    # is the nearer to it.
    for same, first, second, first_zero, second_zero in (
        ("both_pos", "tmp", "val", no, yes),  # y at 0 first: x >= y; x at 0 first: x < y
        ("both_neg", "val", "tmp", no, yes),  # x at 0 first: x >= y; y at 0 first: x < y
    ):
        r.label(same)
        _follow(r, DOWN_LINK, last=(cp(first, "mem"),))
        r.label(f"{same}_first")
        _lookup(r, cp("mem", first))
        r.branch("cmp", {"true": f"{same}_second"}, first_zero, cp(second, "mem"))
        r.label(f"{same}_second")
        _lookup(r, cp("mem", second))
        r.branch("cmp", {"true": f"{same}_first"}, second_zero, cp(first, "mem"))
    truth(k, r, "yes", "no")
