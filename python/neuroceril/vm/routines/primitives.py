"""The primitives on lists, atoms and hash tables, print, halt and eval; the printer
(`print_value`), `evlis` and `make_cons`.

Each `prim_<name>` routine starts with ex = the whole form and gives back the value in
mem; `print_value` prints the value in mem as tokens on lex; `make_cons` takes val = car
and mem = cdr and gives back a new cons cell.
"""

from __future__ import annotations

from ..coder import DEREF, Coder, check_kind, cp, eval_args, own, truth
from ..language import LATER_TYPES, NAME_TYPES, OPAQUE
from ..micro import Microcode, Op, Routine, act, bias, conv, learn, noise, prt, stash


def primitives(m: Microcode, k: Coder) -> None:
    """The primitives on lists and atoms, print, halt, eval, and evlis."""
    _list_prims(m, k)
    _io_prims(m, k)
    _longer(m, k)


_CTX = {"a": "car", "d": "cdr"}


def _list_prims(m: Microcode, k: Coder) -> None:
    """Primitives c[ad]+r, cons, list, eq and the type predicates."""
    # Each starts with ex = the whole form.
    # c[ad]+r: the path read right to left, as in Common LISP.
    for name, path in (
        ("car", "a"),
        ("cdr", "d"),
        ("caar", "aa"),
        ("cdar", "ad"),
        ("cadr", "da"),
        ("cddr", "dd"),
        ("caddr", "dda"),
        ("cdddr", "ddd"),
        ("cadddr", "ddda"),
    ):
        r = m.routine(f"prim_{name}")
        r.label("start")
        # eval_args(k, r, 1), whose last step (the call's continuation, mem = the
        # argument) also looks up the argument's type, so that the walk's first step
        # can branch on it: a list or NIL goes on, anything else raises
        # error:not-a-list. No timestep more for a list.
        k.walk(r, "da", cp("ex", "mem"))
        k.call(r, "eval", (), act("mem_type"))
        check_kind(k, r, ("cons", "nil"), "error:not-a-list", bias("mctx", _CTX[path[0]]))
        k.walk_from(r, path, last=(act("stk_ret"),))
        r.ret()

    r = m.routine("prim_cons")
    r.label("start")
    eval_args(k, r, 2)
    r.jump("make_cons.start")

    r = m.routine("prim_list")
    r.label("start")
    k.walk(r, "d", cp("ex", "mem"))
    r.jump("evlis.start")

    r = m.routine("prim_eq")
    r.label("start")
    eval_args(k, r, 2)
    r.step(act("mem_match"))
    r.branch("cmp", {"true": "yes"}, "no")
    truth(k, r, "yes", "no")

    for name, true_types in (
        ("atom", ("symbol", "number", "string", "nil", "true", "false")),
        ("listp", ("cons", "nil")),
        ("not", ("nil", "false")),
    ):
        r = m.routine(f"prim_{name}")
        r.label("start")
        eval_args(k, r, 1)
        r.step(act("mem_type"))
        r.branch("type", {t: "yes" for t in true_types}, "no")
        truth(k, r, "yes", "no")


def _io_prims(m: Microcode, k: Coder) -> None:
    """Primitives print, halt and eval."""
    # (print a b ...): each value in turn on one line; the value is the last one.
    r = m.routine("prim_print")
    r.label("start")
    r.step(cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF)  # mem = the arguments
    r.step(*DEREF, cp("mem", "ex"))  # mem = the arguments after the first
    r.step(act("mem_type"), cp("ex", "mem"), bias("mctx", "car"))
    r.branch("type", {"nil": "single"}, "one", *DEREF)
    r.label("single")  # (print a), as often as not: one value
    k.call(r, "eval", (), cp("mem", "tmp"))
    k.call(r, "print_value", ("tmp",))
    k.give_back(r, cp("tmp", "mem"), bias("lex", "<nl>"), prt("lex"))
    r.label("one")  # mem = an argument, ex = the arguments from it on
    k.call(r, "eval", ("ex",), cp("mem", "tmp"))
    k.call(r, "print_value", ("ex", "tmp"), bias("mctx", "cdr"))
    r.step(cp("ex", "mem"))
    r.step(*DEREF)
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "end"}, "one", *DEREF)
    r.label("end")
    k.give_back(r, cp("tmp", "mem"), bias("lex", "<nl>"), prt("lex"))

    r = m.routine("prim_halt")
    r.label("start")
    r.halt()

    r = m.routine("prim_eval")
    r.label("start")
    eval_args(k, r, 1)
    r.jump("eval")


def _longer(m: Microcode, k: Coder) -> None:
    """Primitive longer?, and evlis (a list of values)."""
    # (longer? a b): is list a longer than list b? False if a is not a list, or b is
    # neither a list nor NIL (the authors' meaning; walking an atom's cdr is junk).
    r = m.routine("prim_longer?")
    r.label("start")
    eval_args(k, r, 2)
    r.step(cp("mem", "tmp"))
    r.label("loop")
    r.step(cp("val", "mem"))
    r.step(act("mem_type"), cp("tmp", "mem"))
    r.branch("type", {"cons": "a_left"}, "no")
    r.label("a_left")
    r.step(act("mem_type"))
    r.branch("type", {"nil": "yes", "cons": "both"}, "no")
    r.label("both")
    k.walk(r, "d", cp("val", "mem"))
    r.step(cp("mem", "val"), cp("tmp", "mem"))
    r.step(*DEREF)
    r.jump("loop", cp("mem", "tmp"))
    truth(k, r, "yes", "no")

    # evlis: mem = list of expressions -> a fresh list of their values
    r = m.routine("evlis")
    r.label("start")
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "empty"}, "one")
    r.label("empty")
    k.give_back(r)
    r.label("one")
    r.step(*DEREF)
    k.call(r, "eval", ("ex",), bias("mctx", "cdr"))
    r.step(cp("ex", "mem"), cp("mem", "val"))
    r.step(*DEREF)
    k.call(r, "evlis.start", ("val",))
    r.jump("make_cons.start")


def cons(m: Microcode, k: Coder) -> None:
    """Routine make_cons: a new cons cell of val and mem."""
    # val = car, mem = cdr -> mem = a new cons cell (gives back to the caller).
    r = m.routine("make_cons")
    r.label("start")
    r.step(stash("mem"), noise("mem"), bias("mctx", "cdr"), bias("type", "cons"))
    r.step(
        learn("mem_mem", "mctx", tgt_stash=True),
        learn("mem_auto"),
        learn("mem_type"),
        cp("mem", "tmp"),
        cp("val", "mem"),
        bias("mctx", "car"),
    )
    r.step(stash("mem"), cp("tmp", "mem"))
    k.give_back(r, learn("mem_mem", "mctx", tgt_stash=True))


def printer(m: Microcode, k: Coder) -> None:
    """Routine print_value: print the value in mem as lexicon tokens."""
    # print_value: mem = value; prints it as tokens on lex. A primitive prints as its
    # name; functions, objects, classes and hash tables as the authors' printer names
    # them (#FUNCTION ...). A dotted pair keeps its dot: the authors' printer drops it,
    # which prints (a . b) and (a b) alike.
    r = m.routine("print_value")
    r.step(act("mem_type"))
    # An ordered hash prints as a hash does, through its step.
    opaque = {t: token for t, token in OPAQUE.items() if t not in LATER_TYPES}
    later = {"ordered-hash": "opaque_hash"}
    r.branch("type", {"cons": "list", **{t: f"opaque_{t}" for t in opaque}, **later}, "atom")
    r.label("atom")
    r.step(act("mem_lex"), conv("lex_auto"))
    k.give_back(r, prt("lex"))
    for t, token in opaque.items():
        r.label(f"opaque_{t}")
        k.give_back(r, bias("lex", token), prt("lex"))
    r.label("list")
    r.step(bias("lex", "("), prt("lex"), cp("mem", "val"))
    r.label("item")
    k.walk(r, "a", cp("val", "mem"))
    k.call(r, "print_value", ("val",))
    k.walk(r, "d", cp("val", "mem"))
    r.step(act("mem_type"))
    r.branch("type", {"nil": "close", "cons": "more"}, "dotted")
    r.label("more")
    r.jump("item", cp("mem", "val"))
    r.label("dotted")
    r.step(bias("lex", "."), prt("lex"), cp("mem", "val"))
    k.call(r, "print_value")
    r.label("close")
    k.give_back(r, bias("lex", ")"), prt("lex"))


def hashes(m: Microcode, k: Coder) -> None:
    """Primitives makehash, sethash, gethash, checkhash and remhash."""
    # NeuroLISP's hash tables: a hash is a cell with a namespace of its own (no parent),
    # whose bindings are its entries. (makehash); (sethash key value hash) -> hash;
    # (gethash key hash) -> value or NIL; (checkhash key hash) -> true/false;
    # (remhash key hash) -> hash.
    r = m.routine("prim_makehash")
    r.label("start")
    # A fresh namespace is made in nns, as everywhere: noise draws a region's own new
    # ids, and nns is where namespaces are born, so two never share one.
    r.step(noise("mem"), bias("type", "hash"), noise("nns"))
    r.step(learn("mem_auto"), learn("mem_type"), cp("nns", "ns"))
    k.give_back(r, learn("ns_auto"), learn("mem_ns"))

    r = m.routine("prim_sethash")
    r.label("start")
    eval_args(k, r, 3)  # val = key, tmp = value, mem = hash
    r.step(act("mem_type"), cp("mem", "ex"))
    _hash_kind(k, r, "prim_sethash_ordered.start", act("mem_ns"), cp("val", "mem"))
    r.step(conv("ns_auto"), act("mem_type"))
    check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"), cp("tmp", "mem"))
    k.define(r, None, conv("lex_auto"))
    k.give_back(r, cp("ex", "mem"))

    for name in ("gethash", "checkhash", "remhash"):
        r = m.routine(f"prim_{name}")
        r.label("start")
        eval_args(k, r, 2)  # val = key, mem = hash
        r.step(act("mem_type"), cp("mem", "ex"))
        ordered = "prim_remhash_ordered.start" if name == "remhash" else None
        _hash_kind(k, r, ordered, act("mem_ns"), cp("val", "mem"))
        r.step(conv("ns_auto"), act("mem_type"))
        check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"))
        r.step(conv("lex_auto"))
        if name == "remhash":
            # The entry's key no longer maps to itself but to the same key in env, a
            # namespace that is never a hash's: the existence match fails. (A fresh
            # pattern would do as well but would use up one of the namespace space's.)
            r.step(act("lex_bctx"))
            r.step(act("env>nschk", "bctx"))
            k.give_back(r, learn("ns_chk", "bctx"), cp("ex", "mem"))
            continue
        own(k, r, "yes", "no")
        if name == "gethash":
            r.label("yes")
            k.give_back(r)
            r.label("no")
            k.constant(r, "NIL", last=(act("stk_ret"),))
            r.ret()
        else:
            truth(k, r, "yes", "no")


def _hash_kind(k: Coder, r: Routine, ordered: str | None, *ops: Op) -> None:
    """check_kind for a hash table (the type set by the step before): go on with one of
    makehash's, continue at `ordered` with one of makeorderedhash's (None: go on with it
    too), else raise error:not-a-hash. 1 step, which also runs `ops`, as check_kind's."""
    ok, bad = k.fresh("kind_ok"), k.fresh("kind_bad")
    r.branch("type", {"hash": ok, "ordered-hash": ordered or ok}, bad, *ops)
    r.label(bad)
    k.error(r, "error:not-a-hash")
    r.label(ok)
