"""The primitives on objects: get_attr (and (obj key)), has_attr, set_attr, type,
type-of, instance_of and chain.

Each `prim_<name>` routine starts with ex = the whole form and gives back its value in
mem; a value that is not an object where one is needed raises error:not-an-object.
"""

from __future__ import annotations

from ..coder import DEREF, Coder, check_kind, cp, eval_args, own, pairs_next, truth
from ..language import LATER_TYPES, NAME_TYPES, PARENT, TYPES
from ..micro import Microcode, act, bias, conv, learn, stash
from .classes import class_ns, object_ns, parent_class

# Moves ex to mem and mem to its cdr: from a form to its arguments, in the error path too.
_FOLD = (cp("ex", "mem"), bias("mctx", "cdr"))


def attributes(m: Microcode, k: Coder) -> None:
    """Objects: attributes and types, in groups."""
    _get_attr(m, k)
    _set_attr(m, k)
    _types(m, k)
    _chain(m, k)


def _get_attr(m: Microcode, k: Coder) -> None:
    """Primitives get_attr and has_attr: reading an object's attributes."""
    # (get_attr obj key), (obj key): key's value names the attribute, found through the
    # object's chain; a list is an expression, evaluated inside the object (the authors'
    # (subs (cons 'list args)) and (env '(list a b))).
    r = m.routine("prim_get_attr")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    check_kind(k, r, ("object", "class"), "error:not-an-object", *_FOLD)
    r.step(*DEREF)
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)
    k.call(r, "eval", ("val",), act("mem_type"))
    r.label("have")  # val = object, mem = the key, type = its type
    names = {t: "name" for t in NAME_TYPES}
    key = (act("mem_lex"), cp("mem", "tmp"), cp("val", "mem"))
    r.branch("type", {"cons": "expr", **names}, "bad_key", *key)
    r.label("bad_key")
    k.error(r, "error:bad-name")
    r.label("name")  # mem = the object, lex = the name (converging)
    object_ns(r, conv("lex_auto"))
    k.call(r, "find.start")
    r.branch("cmp", {"true": "found"}, "missing")
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.error(r, "error:unknown-attribute")
    r.label("expr")  # tmp = the expression, mem = the object
    object_ns(r, cp("tmp", "mem"))
    k.call(r, "eval_in_ns", ("env",))
    k.give_back(r)
    r = m.routine("eval_in_ns")  # mem = an expression, ns = where to evaluate it
    r.jump("eval", cp("ns", "env"))

    # (has_attr obj key): does the object's own namespace bind key? (Not its class's:
    # a method or a global of that name is not an attribute.)
    r = m.routine("prim_has_attr")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    check_kind(k, r, ("object", "class"), "error:not-an-object", *_FOLD)
    r.step(*DEREF)
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)
    k.call(r, "eval", ("val",), act("mem_type"))
    check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"), cp("val", "mem"))
    object_ns(r, conv("lex_auto"))
    own(k, r, "yes", "no")
    truth(k, r, "yes", "no")


def _set_attr(m: Microcode, k: Coder) -> None:
    """Primitive set_attr: binding attributes in the object's own namespace."""
    # (set_attr obj key value key value ...): binds each attribute in the object's own
    # namespace; the value is the last one.
    r = m.routine("prim_set_attr")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    check_kind(k, r, ("object", "class"), "error:not-an-object", *_FOLD)
    r.step(*DEREF)
    r.step(*DEREF)  # mem = the pairs
    r.step(act("mem_type"), cp("mem", "ex"), bias("mctx", "car"))
    r.branch("type", {"nil": "none"}, "pair", *DEREF)
    r.label("pair")  # mem = a key expression, ex = the pairs from it on, val = the object
    k.call(r, "eval", ("ex", "val"), act("mem_type"))
    check_kind(k, r, NAME_TYPES, "error:bad-name", act("mem_lex"))
    r.step(conv("lex_auto"), cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)  # mem = the value expression
    k.call(r, "eval", ("ex", "val", "lex"), cp("mem", "tmp"))
    r.step(cp("val", "mem"))
    object_ns(r, cp("tmp", "mem"))
    k.define(r, None, last=(cp("ex", "mem"), bias("mctx", "cdr")))
    pairs_next(k, r, "pair", "done")
    r.label("done")
    k.give_back(r, cp("tmp", "mem"))
    r.label("none")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()


def _types(m: Microcode, k: Coder) -> None:
    """Primitives type, type-of and instance_of: what a value is."""
    # (type x): an object's class, as the authors' machines answer; NIL for anything
    # else. (type-of x): our reading: an object's or class's class name, else the
    # machine type as a symbol.
    r = m.routine("prim_type")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", (), act("mem_type"))
    r.branch("type", {"object": "object"}, "other")
    r.label("object")
    class_ns(k, r)
    r.step(bias("bctx", "^self"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    k.give_back(r)
    r.label("other")
    k.constant(r, "NIL", last=(act("stk_ret"),))
    r.ret()

    r = m.routine("prim_type-of")
    r.label("start")
    eval_args(k, r, 1)
    r.step(act("mem_type"))
    plain = {t: t for t in TYPES if t not in ("object", "class", *LATER_TYPES)}
    plain["ctor"] = "closure"  # an init is a function like any other
    cases = {"object": "object", "class": "class", **{t: f"is_{t}" for t in plain}}
    cases["ordered-hash"] = "type_of_ordered.start"  # routines/ordered.py
    r.branch("type", cases, None)
    r.label("object")
    class_ns(k, r)
    r.jump("named", bias("bctx", "^name"))
    r.label("class")
    object_ns(r, bias("bctx", "^name"))
    r.label("named")  # ns = the class's namespace, bctx = ^name
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    k.give_back(r)
    for t, shown in plain.items():
        r.label(f"is_{t}")
        k.constant(r, shown, last=(act("stk_ret"),))
        r.ret()

    # (instance_of obj Class) (ours) or (instance_of Class obj) (the authors'): is the
    # class on the object's class chain? The order is told by which one is a class; a
    # value that is not an object is an instance of nothing.
    r = m.routine("prim_instance_of")
    r.label("start")
    eval_args(k, r, 2)  # val = the first, mem = the second
    r.step(act("mem_type"), cp("mem", "tmp"))
    r.branch("type", {"class": "second_class"}, "second_other", cp("val", "mem"))
    r.label("second_class")  # mem = the first = the candidate, tmp = the class
    r.step(act("mem_type"), cp("tmp", "val"))
    r.branch("type", {"object": "climb_from"}, "no")
    r.label("second_other")  # the authors' order: mem = val = the first, tmp = the second
    r.step(act("mem_type"))
    r.branch("type", {"class": "first_class"}, "not_class", cp("tmp", "mem"))
    r.label("not_class")
    k.error(r, "error:not-a-class")
    r.label("first_class")  # val = the class, mem = the candidate
    r.step(act("mem_type"))
    r.branch("type", {"object": "climb_from"}, "no")
    r.label("climb_from")  # mem = the object, val = the class
    class_ns(k, r)
    r.step(bias("bctx", "^self"))
    r.label("compare")  # ns = a class's namespace, bctx = ^self
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    r.step(act("mem_match"), bias("bctx", PARENT))
    r.branch("cmp", {"true": "yes"}, "up")
    r.label("up")
    parent_class(r, "compare", "no")
    truth(k, r, "yes", "no")


def _chain(m: Microcode, k: Coder) -> None:
    """Primitive chain: the authors' namespace link from one object to another."""
    # (chain obj other): the authors' namespace link. Names that obj's own namespace
    # does not bind are looked up in other's from then on; obj's class is kept under
    # ^class, so its methods and type do not change. The value is obj.
    r = m.routine("prim_chain")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    check_kind(k, r, ("object",), "error:not-an-object")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("val",), act("mem_type"))
    check_kind(k, r, ("object", "class"), "error:not-an-object")
    r.step(act("mem_ns"), conv("ns_auto"), cp("val", "mem"))  # ns = other's, mem = obj
    r.step(cp("ns", "nns"))
    class_ns(k, r)
    r.step(stash("ns"), act("mem_ns"), conv("ns_auto"), bias("bctx", "^class"))
    r.step(act("ns>nschk", "bctx"), learn("ns_up", "bctx", tgt_stash=True))
    r.step(learn("ns_chk", "bctx"), cp("nns", "ns"))  # obj.^class = its class
    r.step(stash("ns"), act("mem_ns"), conv("ns_auto"), bias("bctx", PARENT))
    k.give_back(r, learn("ns_up", "bctx", tgt_stash=True))  # obj.^parent = other's
