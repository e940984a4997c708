"""Writing microcode: :class:`Coder` and the idioms the interpreter's routines share.

A :class:`Coder` takes the :class:`~neuroceril.vm.micro.Microcode` being written; it and
the functions here take a :class:`~neuroceril.vm.micro.Routine` and append steps to it
(returning nothing); each docstring says how many steps it takes, what it expects of
the registers and where it leaves them. `cp` and `DEREF` are the operations most steps
are made of.

Calls: ``call(r, target, save)`` pushes a frame holding the continuation and the saved
registers, jumps, and on return restores them and pops. The callee returns with
``give_back(r)``. A jump to `eval` is a tail call: it reuses the current frame.

Namespaces are born in ``nns`` only: noise draws a region's own new ids, so a namespace
made in another register could share an id with one made in nns.
"""

from __future__ import annotations

from .language import PARENT
from .micro import Microcode, Op, Routine, act, bias, conv, learn, noise, stash


def cp(a: str, b: str) -> Op:
    """Copy register a into register b."""
    return act(f"{a}>{b}")


DEREF = (act("mem_mem", "mctx"), conv("mem_auto"))


class Coder:
    """Emits steps into routines; makes fresh labels for call continuations."""

    def __init__(self, m: Microcode) -> None:
        self.m = m
        self.count = 0

    def fresh(self, stem: str) -> str:
        """A label no other call made: `stem` and a number."""
        self.count += 1
        return f"{stem}_{self.count}"

    def walk(self, r: Routine, path: str, *first: Op, last: tuple[Op, ...] = ()) -> None:
        """Dereference mem along `path` (a string of 'a' = car, 'd' = cdr). The first
        step runs `first` too (e.g. the copy that brings the list into mem); the final
        dereference step runs `last`, which must not read mem (it still holds the
        previous cell when that step begins)."""
        ctx = {"a": "car", "d": "cdr"}
        r.step(*first, bias("mctx", ctx[path[0]]))
        self.walk_from(r, path, last=last)

    @staticmethod
    def walk_from(r: Routine, path: str, last: tuple[Op, ...] = ()) -> None:
        """The dereference steps of walk, after a step that set mctx to path[0]'s
        context (walk's first step, or one that does more)."""
        ctx = {"a": "car", "d": "cdr"}
        for i in range(len(path)):
            ops = list(DEREF)
            if i + 1 < len(path):
                ops.append(bias("mctx", ctx[path[i + 1]]))
            else:
                ops.extend(last)
            r.step(*ops)

    def call(self, r: Routine, target: str, save: tuple[str, ...] = (), *after: Op) -> None:
        """Call `target` (it returns with give_back); restore `save` and pop in the
        continuation step, which also runs `after`."""
        cont = self.fresh("k")
        if "env" not in save:
            save = (*save, "env")
        r.step(act("stk_push"), bias("ret", f"->{r.name}.{cont}"))
        r.jump(target, learn("stk_ret"), *[learn(f"stk_{s}") for s in save])
        r.label(cont)
        r.step(*[act(f"stk_{s}") for s in save], act("stk_pop"), *after)

    @staticmethod
    def give_back(r: Routine, *ops: Op) -> None:
        """Return to the continuation saved in the current frame (2 steps)."""
        r.step(*ops, act("stk_ret"))
        r.ret()

    @staticmethod
    def constant(r: Routine, symbol: str, *ops: Op, last: tuple[Op, ...] = ()) -> None:
        """mem <- the atom cell of `symbol` (2 steps)."""
        r.step(*ops, bias("lex", symbol))
        r.step(act("lex_mem"), conv("mem_auto"), *last)

    @staticmethod
    def define(
        r: Routine, space: str | None = "env", *first: Op, last: tuple[Op, ...] = ()
    ) -> None:
        """Bind lex -> mem in the namespace held by `space` (env or nns; None: the one
        already in ns): the value, and the binding's key (which lookups retrieve and
        match to know it exists). 3 steps."""
        r.step(*first, act("lex_bctx"), *([cp(space, "ns")] if space else []))
        r.step(learn("ns_val", "bctx"), act(f"{space or 'ns'}>nschk", "bctx"))
        r.step(learn("ns_chk", "bctx"), *last)

    @staticmethod
    def error(r: Routine, name: str) -> None:
        """Raise the error `name`: unwind to the innermost try (or halt, uncaught)."""
        r.jump("unwind", bias("lex", name))

    def chain_search(self, r: Routine, found: str, missing: str, retrieve: bool = True) -> None:
        """Walk the namespace chain from ns for the name whose mask is in bctx: continue
        at `found` (mem = the value, if `retrieve`; ns = where it is bound) or at
        `missing` when no namespace up the chain binds it."""
        again, up, climb = self.fresh("try"), self.fresh("up"), self.fresh("climb")
        r.label(again)
        value = (act("ns_val", "bctx"), conv("mem_auto")) if retrieve else ()
        r.step(*value, act("ns_chk", "bctx"))
        r.step(act("ns_match", "bctx"))
        r.branch("cmp", {"true": found}, up)
        r.label(up)
        r.step(bias("bctx", PARENT))
        r.step(act("ns_chk", "bctx"))
        r.step(act("ns_match", "bctx"))
        r.branch("cmp", {"true": climb}, missing)
        r.label(climb)
        r.jump(again, act("ns_up", "bctx"), act("lex_bctx"), conv("ns_auto"))

    def new_namespace(self, r: Routine, parent: str, *first: Op) -> None:
        """nns <- a fresh namespace whose parent is the namespace in `parent` (ns-space
        register, not nns). 4 steps; leaves ns = nns."""
        r.step(*first, noise("nns"), *([cp(parent, "ns")] if parent != "ns" else []))
        r.step(stash("ns"), cp("nns", "ns"), bias("bctx", PARENT))
        r.step(act("ns>nschk", "bctx"), learn("ns_auto"), learn("ns_up", "bctx", tgt_stash=True))
        r.step(learn("ns_chk", "bctx"))


def pairs_first(k: Coder, r: Routine, one: str, none: str) -> None:
    """Start a loop over the (name expr ...) pairs after the head of the form in ex:
    continue at `one` with mem = the first name and ex = the pairs, or at `none` if
    there are none."""
    k.walk(r, "d", cp("ex", "mem"))
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": none}, one, *DEREF)


def pair_value(k: Coder, r: Routine) -> None:
    """mem = a name, ex = the pairs from it on -> lex = the name, mem = its expression
    (NIL when the pair has none). 3 steps."""
    r.step(act("mem_lex"), cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, conv("lex_auto"), bias("mctx", "car"))
    r.step(*DEREF)


def pairs_next(k: Coder, r: Routine, one: str, done: str) -> None:
    """mem = the pairs from the one just done on (mctx = cdr, set by the step before):
    continue at `one` with the next pair as pairs_first does, or at `done`."""
    r.step(*DEREF)
    r.step(*DEREF)
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": done}, one, *DEREF)


def eval_args(k: Coder, r: Routine, n: int) -> None:
    """Evaluate the first n arguments of the form in ex: with n = 1 the value is in mem;
    with n = 2 the first value ends in val and the second in mem; with n = 3 they end in
    val, tmp and mem."""
    k.walk(r, "da", cp("ex", "mem"))
    if n == 1:
        k.call(r, "eval")
        return
    k.call(r, "eval", ("ex",))
    k.walk(r, "dda", cp("ex", "mem"), cp("mem", "val"))
    if n == 2:
        k.call(r, "eval", ("val", "ex"))
        return
    k.call(r, "eval", ("val", "ex"))
    k.walk(r, "ddda", cp("ex", "mem"), cp("mem", "tmp"))
    k.call(r, "eval", ("val", "tmp", "ex"))


def truth(k: Coder, r: Routine, true_label: str, false_label: str) -> None:
    """Labels `true_label` and `false_label`: give back the atom true, or false (3 steps
    each, the last a return)."""
    r.label(true_label)
    k.constant(r, "true", last=(act("stk_ret"),))
    r.ret()
    r.label(false_label)
    k.constant(r, "false", last=(act("stk_ret"),))
    r.ret()


def check_kind(k: Coder, r: Routine, kinds: tuple[str, ...], error: str, *ops: Op) -> None:
    """Branch on the type (set by the step before): go on if it is one of `kinds`, else
    raise `error`. 1 step, which also runs `ops`."""
    ok, bad = k.fresh("kind_ok"), k.fresh("kind_bad")
    r.branch("type", {t: ok for t in kinds}, bad, *ops)
    r.label(bad)
    k.error(r, error)
    r.label(ok)


def own(k: Coder, r: Routine, yes: str, no: str) -> None:
    """Does the namespace in ns itself bind the name in lex? Continue at `yes` (mem =
    the value) or `no`. 4 steps."""
    r.step(act("lex_bctx"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"), act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": yes}, no)
