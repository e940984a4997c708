"""The class system: namespace search, classes, objects and method calls.

`find` takes a name in lex and a namespace in ns and gives back cmp = true and the value
in mem, or cmp = false; the forms defclass, new, send and super start with ex = the
whole form and give back the class, the object or the method's value in mem. The
helpers (`object_ns`, `class_ns`, `parent_class`) move ns about the class chain for the
primitives on objects (:mod:`neuroceril.vm.routines.attributes`) too.

Objects: an object's namespace sits under its class's, which sits under its parent
class's (a root class's under the namespace it is defined in); ``^self`` and ``^name``
name a class in its namespace, ``^method`` the running method in a call's, ``^class`` an
object's class once `chain` has given its namespace another parent.
"""

from __future__ import annotations

from ..coder import DEREF, Coder, check_kind, cp
from ..language import PARENT, SPECIAL_FORMS
from ..micro import Microcode, Op, Routine, act, bias, conv, learn, noise


def find(m: Microcode, k: Coder) -> None:
    """Routine find: a name's value up the namespace chain, and whether it has one."""
    # find: lex = name, ns = first namespace -> cmp = true and mem = value, or cmp = false.
    r = m.routine("find")
    r.label("start")
    r.step(act("lex_bctx"))
    k.chain_search(r, "found", "missing")
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.give_back(r)


def object_ns(r: Routine, *first: Op) -> None:
    """ns <- the namespace of the object or class cell in mem (1 step)."""
    r.step(*first, act("mem_ns"), conv("ns_auto"))


def class_ns(k: Coder, r: Routine, *first: Op) -> None:
    """ns <- the namespace of the class of the object in mem: the one above the object's,
    or, once `chain` has put another namespace there, the one it kept under ^class.
    3 or 5 steps; the caller's next step follows."""
    via, parent, have = k.fresh("via_class"), k.fresh("via_parent"), k.fresh("have_class")
    r.step(*first, act("mem_ns"), conv("ns_auto"), bias("bctx", "^class"))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": via}, parent)
    r.label(via)
    r.jump(have, act("ns_up", "bctx"), conv("ns_auto"))
    r.label(parent)
    r.step(bias("bctx", PARENT))
    r.step(act("ns_up", "bctx"), conv("ns_auto"))
    r.label(have)


def _make_object(k: Coder, r: Routine, *last: Op) -> None:
    """val = a class -> a new object: mem = val = its cell, nns = ns = its namespace,
    under the class's. 8 steps; the last also runs `last`."""
    r.step(cp("val", "mem"))
    object_ns(r)
    k.new_namespace(r, "ns")
    r.step(noise("mem"), bias("type", "object"))
    r.step(learn("mem_auto"), learn("mem_type"), learn("mem_ns"), cp("mem", "val"), *last)


def parent_class(r: Routine, found: str, missing: str) -> None:
    """ns = a class's namespace, bctx = ^parent: climb to the namespace it links to and
    continue at `found` (bctx = ^self) if that is a class's, else at `missing`. 3 or 7 steps."""
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "climb"}, missing)
    r.label("climb")
    r.step(act("ns_up", "bctx"), conv("ns_auto"), bias("bctx", "^self"))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": found}, missing)


def classes(m: Microcode, k: Coder) -> None:
    """The class system, in groups."""
    _defclass(m, k)
    _new(m, k)
    _send(m, k)
    _super(m, k)


def _defclass(m: Microcode, k: Coder) -> None:
    """Form defclass: a class cell and its namespace of methods."""
    # (defclass Name Parent item...): a class is a cell whose namespace holds its
    # methods, ^self (the cell) and ^name, under its parent's (or, for a root class, the
    # namespace it is defined in). An item is a method, in either dialect:
    #   (name (params) body...)         ours: self is implicit
    #   (defun name (params) body...)   the authors': (defun init (self p ...) ...) is an
    #                                   init whose parameters become attributes (ctor)
    # The value is the class.
    r = m.routine("form_defclass")
    r.label("start")
    k.call(r, "defclass_inner", ("env",))
    k.give_back(r)
    r = m.routine("defclass_inner")
    k.walk(r, "dda", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"nil": "root", "class": "sub"}, "bad_parent")
    r.label("bad_parent")
    k.error(r, "error:not-a-class")
    r.label("root")
    r.jump("made", cp("env", "ns"))
    r.label("sub")
    object_ns(r)
    r.label("made")
    k.new_namespace(r, "ns")
    r.step(noise("mem"), bias("type", "class"))
    r.step(
        learn("mem_auto"),
        learn("mem_type"),
        learn("mem_ns"),
        cp("mem", "val"),
        bias("lex", "^self"),
    )
    k.define(r, "nns")  # C.^self = the class cell
    k.walk(r, "da", cp("ex", "mem"))  # mem = the name
    r.step(act("mem_lex"), cp("mem", "tmp"))
    k.define(r, "env", cp("val", "mem"), conv("lex_auto"))  # Name = the class cell
    r.step(cp("tmp", "mem"), bias("lex", "^name"))
    k.define(r, "nns")  # C.^name = the name
    k.walk(r, "ddd", cp("ex", "mem"), cp("nns", "env"))  # methods close over C
    r.label("method")  # mem = the items left
    r.step(act("mem_type"), cp("mem", "val"), bias("mctx", "car"))
    r.branch("type", {"nil": "done"}, "one", *DEREF)
    r.label("one")  # mem = an item
    r.step(act("mem_type"), cp("mem", "tmp"), bias("mctx", "car"))
    r.branch("type", {"cons": "item"}, "bad", *DEREF)
    r.label("bad")
    k.error(r, "error:bad-defclass")
    r.label("item")  # mem = the item's head, tmp = the item
    r.step(act("mem_lex"), conv("lex_auto"))
    reserved = {f: "reserved" for f in SPECIAL_FORMS if f != "defun"}
    r.branch("lex", {"defun": "defun", **reserved}, "ours")
    r.label("reserved")  # (var x 1) in a class body would be a method named var
    k.error(r, "error:reserved-name")
    r.label("defun")
    k.walk(r, "d", cp("tmp", "mem"))
    r.step(cp("mem", "tmp"), bias("mctx", "car"))  # tmp = (name params . body)
    r.step(*DEREF)
    r.step(act("mem_lex"), conv("lex_auto"))
    r.branch("lex", {"init": "ctor", **reserved}, "ours")
    r.label("ours")  # tmp = (name params . body)
    k.walk(r, "d", cp("tmp", "mem"))
    k.call(r, "make_closure.start", ("val", "tmp", "nns"))
    r.jump("bind")
    r.label("ctor")
    k.walk(r, "d", cp("tmp", "mem"))
    k.call(r, "make_ctor.start", ("val", "tmp", "nns"))
    r.label("bind")  # mem = the method, tmp = (name params . body)
    k.walk(r, "a", cp("mem", "ex"), cp("tmp", "mem"))  # ex = the method; mem = its name
    r.step(act("mem_lex"), cp("ex", "mem"))
    k.define(r, "nns", conv("lex_auto"))
    k.walk(r, "d", cp("val", "mem"))
    r.jump("method")
    r.label("done")
    r.step(cp("nns", "ns"), bias("bctx", "^self"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"))
    k.give_back(r)


def _new(m: Microcode, k: Coder) -> None:
    """Form new: an object under its class, initialised by init."""
    # (new Class args...): an object cell whose namespace (self, attributes) sits under
    # the class's; init, if the class chain has one, runs on it. An init written
    # (defun init (self ...)) binds the object to its first parameter itself, so new
    # binds self only for the others.
    r = m.routine("form_new")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"class": "ok"}, "bad", cp("mem", "val"))
    r.label("bad")
    k.error(r, "error:not-a-class")
    r.label("ok")  # val = the class
    object_ns(r, bias("lex", "init"))
    k.call(r, "method_search.start", ("val", "ex"))  # a global init is not the class's
    r.branch("cmp", {"true": "init"}, "plain", cp("mem", "tmp"))
    r.label("plain")
    _make_object(k, r, bias("lex", "self"))
    k.define(r, "nns")  # O.self = the object
    k.give_back(r)
    r.label("init")  # tmp = the init
    r.step(act("mem_type"))
    r.branch("type", {"ctor": "ctor", "closure": "method"}, "not_fn")
    r.label("not_fn")
    k.error(r, "error:not-a-function")
    r.label("method")
    _make_object(k, r, bias("lex", "self"))
    k.define(r, "nns")
    k.walk(r, "dd", cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("val", "env"))
    k.give_back(r, cp("val", "mem"))
    r.label("ctor")
    _make_object(k, r)
    k.walk(r, "dd", cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke_ctor", ("val", "env"))
    k.give_back(r, cp("val", "mem"))


def _send(m: Microcode, k: Coder) -> None:
    """Method search and the form send: calling a method through the class chain."""
    # method_search: lex = a method's name, ns = a class's namespace -> cmp = true and
    # mem = the method, from the class or the nearest ancestor that defines it; cmp =
    # false if none does. Only class namespaces are searched: an attribute, or a
    # function defined outside the classes, is not a method.
    r = m.routine("method_search")
    r.label("start")
    r.step(act("lex_bctx"))
    r.label("again")
    r.step(act("ns_val", "bctx"), conv("mem_auto"), act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "found"}, "up")
    r.label("up")
    r.step(bias("bctx", PARENT))
    parent_class(r, "class", "missing")
    r.label("class")
    r.jump("again", act("lex_bctx"))
    r.label("found")
    k.give_back(r)
    r.label("missing")
    k.give_back(r)

    # (send obj method args...): method is a name, as the authors write it, or any
    # other expression (ours: 'name), whose value is the name.
    r = m.routine("form_send")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"), cp("mem", "val"))
    check_kind(k, r, ("object",), "error:not-an-object", cp("ex", "mem"), bias("mctx", "cdr"))
    r.step(*DEREF)
    r.step(*DEREF, bias("mctx", "car"))
    r.step(*DEREF)  # mem = the method expression
    r.step(act("mem_type"))
    r.branch("type", {"symbol": "named", "cons": "computed"}, "bad_name", act("mem_lex"))
    r.label("computed")
    k.call(r, "eval", ("ex", "val"), act("mem_type"))
    r.branch("type", {"symbol": "named"}, "bad_name", act("mem_lex"))
    r.label("bad_name")
    k.error(r, "error:bad-name")
    r.label("named")  # lex = the name (converging), val = the object
    r.step(cp("val", "mem"), conv("lex_auto"))
    class_ns(k, r)
    k.call(r, "method_search.start", ("val", "ex"))
    r.branch("cmp", {"true": "found"}, "missing")
    r.label("missing")
    k.error(r, "error:unknown-method")
    r.label("found")
    k.walk(r, "ddd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("env",))
    k.give_back(r)


def _super(m: Microcode, k: Coder) -> None:
    """Form super: a parent class's method or init on the same object."""
    # (super 'method args...): the method as the parent of the running method's class
    # defines it, on the same self (ours). (super obj args...): that parent's init, on
    # obj (the authors'; theirs takes the parent of obj's class, which recurses forever
    # from the third level of a class chain).
    r = m.routine("form_super")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"symbol": "named", "object": "theirs"}, "bad", cp("mem", "tmp"))
    r.label("bad")
    k.error(r, "error:bad-name")
    r.label("theirs")  # tmp = the object
    r.step(cp("tmp", "val"))
    k.constant(r, "init")
    r.jump("method", cp("mem", "tmp"), bias("lex", "^method"), cp("env", "ns"))
    r.label("named")  # tmp = the method's name
    r.step(bias("lex", "self"), cp("env", "ns"))
    k.call(r, "find.start", ("ex", "tmp"))  # mem = self
    r.step(cp("mem", "val"), bias("lex", "^method"), cp("env", "ns"))
    r.label("method")  # val = the object, tmp = the name, lex = ^method, ns = env
    k.call(r, "find.start", ("ex", "tmp", "val"))  # mem = the running method
    r.branch("cmp", {"true": "have"}, "none")
    r.label("none")
    k.error(r, "error:no-super")
    r.label("have")
    object_ns(r, bias("bctx", PARENT))  # ns = the class that defines it
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "up"}, "none")
    r.label("up")
    r.step(act("ns_up", "bctx"), conv("ns_auto"), bias("bctx", "^self"))
    r.step(act("ns_chk", "bctx"))
    r.step(act("ns_match", "bctx"))
    r.branch("cmp", {"true": "parent"}, "none", cp("tmp", "mem"))
    r.label("parent")  # ns = the parent class, mem = the name
    r.step(act("mem_lex"), conv("lex_auto"))
    k.call(r, "method_search.start", ("ex", "val"))
    r.branch("cmp", {"true": "call"}, "none")
    r.label("call")
    r.step(act("mem_type"))
    r.branch("type", {"ctor": "ctor", "closure": "plain"}, "not_fn")
    r.label("not_fn")
    k.error(r, "error:not-a-function")
    r.label("plain")
    k.walk(r, "dd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke", ("env",))
    k.give_back(r)
    r.label("ctor")
    k.walk(r, "dd", cp("mem", "tmp"), cp("ex", "mem"))
    r.step(cp("mem", "ex"), cp("tmp", "mem"))
    k.call(r, "invoke_ctor", ("env",))
    k.give_back(r)
