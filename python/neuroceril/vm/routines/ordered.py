"""Hash tables that know their keys: makeorderedhash and hashkeys, and the ordered
tables' sethash and remhash (gethash and checkhash are the plain tables' routines).

A table made by (makeorderedhash) is a cell of type ordered-hash whose namespace binds
its entries, as a plain hash's does, and links (NEXT_LINK, PREV_LINK) to two more
namespaces that keep its keys in insertion order: a ring through NIL, which stands for
the ring's own head (next of NIL = the first key, previous of NIL = the last; an empty
table's NIL is its own neighbour). So a table cannot have the key NIL (sethash raises
error:bad-name; gethash and checkhash find nothing; remhash does nothing).

* (sethash k v h): a new key goes in before NIL, at the end; a key already there keeps
  its place and takes the new value.
* (remhash k h): the key's entry no longer exists (as in a plain table) and its
  neighbours are linked to each other; set again, it goes in at the end.
* (hashkeys h): a fresh list of the keys in insertion order, built from the last key
  back to the first along the ring.

Costs in timesteps, whatever the table holds (tests/test_vm.py counts them): next to a
plain table's, sethash of a new key takes 17 more, of a key there 5 more, remhash 15 more
(2 if the key is not there), gethash and checkhash the same; hashkeys takes 15 a key on
top of a constant. The plain tables of makehash pay nothing for this: their sethash,
gethash, checkhash and remhash are the steps they always were (a branch on the table's
type that they always took has one more case), and hashkeys of one raises
error:not-an-ordered-hash.
"""

from __future__ import annotations

from ..coder import Coder, cp, own
from ..language import NAME_TYPES, NEXT_LINK, PREV_LINK
from ..micro import Microcode, act, bias, conv, learn, noise, stash

# The names a key of an ordered table may have: NIL stands for the ring's head.
_KEYS = tuple(t for t in NAME_TYPES if t != "nil")


def ordered_hashes(m: Microcode, k: Coder) -> None:
    """Primitives makeorderedhash and hashkeys; sethash and remhash on ordered tables."""
    _make(m, k)
    _set(m, k)
    _remove(m, k)
    _keys(m, k)
    r = m.routine("type_of_ordered")  # (type-of h), from prim_type-of's branch
    r.label("start")
    k.constant(r, "ordered-hash", last=(act("stk_ret"),))
    r.ret()


def _make(m: Microcode, k: Coder) -> None:
    """(makeorderedhash): the cell, its namespace and the two namespaces of its ring,
    born in nns one after the other; each ring's NIL is bound to NIL."""
    r = m.routine("prim_makeorderedhash")
    r.label("start")
    r.step(bias("lex", "NIL"), noise("nns"))  # nns = next
    r.step(act("lex_mem"), conv("mem_auto"), cp("nns", "ns"), bias("bctx", "NIL"))
    r.step(learn("ns_auto"), learn("ns_val", "bctx"), noise("nns"))  # next: NIL -> NIL
    r.step(stash("ns"), cp("nns", "ns"))  # stash = next, ns = previous
    r.step(learn("ns_auto"), learn("ns_val", "bctx"), cp("ns", "env"), noise("nns"))
    r.step(cp("nns", "ns"), bias("bctx", NEXT_LINK))  # ns = the entries; env = previous
    r.step(
        learn("ns_auto"),
        learn("ns_up", "bctx", tgt_stash=True),  # entries --NEXT_LINK--> next
        noise("mem"),
        bias("type", "ordered-hash"),
        cp("env", "ns"),
    )
    r.step(
        stash("ns"),  # stash = previous
        cp("nns", "ns"),
        learn("mem_auto"),
        learn("mem_type"),
        bias("bctx", PREV_LINK),
    )
    # entries --PREV_LINK--> previous; the cell's namespace is the entries'
    k.give_back(r, learn("ns_up", "bctx", tgt_stash=True), learn("mem_ns"))


def _set(m: Microcode, k: Coder) -> None:
    """sethash on an ordered table, from prim_sethash's kind check: ns = the entries
    (converging), mem = val = the key, tmp = the value, ex = the table."""
    r = m.routine("prim_sethash_ordered")
    r.label("start")
    r.step(conv("ns_auto"), act("mem_type"))
    r.branch("type", {t: "key" for t in _KEYS}, "bad", act("mem_lex"))
    r.label("bad")
    k.error(r, "error:bad-name")
    r.label("key")
    r.step(conv("lex_auto"))
    own(k, r, "there", "new")
    r.label("there")  # the key keeps its place
    k.define(r, None, cp("tmp", "mem"))
    k.give_back(r, cp("ex", "mem"))
    r.label("new")  # bind it, then put it in the ring before NIL
    k.define(r, None, cp("tmp", "mem"), last=(bias("bctx", PREV_LINK),))
    r.step(act("ns_up", "bctx"), conv("ns_auto"), bias("bctx", "NIL"))  # ns = previous
    r.step(act("ns_val", "bctx"), conv("mem_auto"))  # mem = the last key (or NIL)
    r.step(cp("mem", "tmp"), act("lex_bctx"))
    r.step(learn("ns_val", "bctx"), cp("val", "mem"), bias("bctx", "NIL"))  # key -> last
    r.step(learn("ns_val", "bctx"), cp("ex", "mem"))  # NIL -> key
    r.step(act("mem_ns"), conv("ns_auto"), bias("bctx", NEXT_LINK))  # ns = the entries
    r.step(act("ns_up", "bctx"), conv("ns_auto"), cp("tmp", "mem"))  # ns = next
    r.step(act("mem_lex"), conv("lex_auto"))
    r.step(act("lex_bctx"), cp("val", "mem"))
    r.step(learn("ns_val", "bctx"), act("mem_lex"), conv("lex_auto"))  # last -> key
    r.step(act("lex_bctx"), bias("lex", "NIL"))
    r.step(act("lex_mem"), conv("mem_auto"))
    k.give_back(r, learn("ns_val", "bctx"), cp("ex", "mem"))  # key -> NIL


def _remove(m: Microcode, k: Coder) -> None:
    """remhash on an ordered table, from prim_remhash's kind check: ns = the entries
    (converging), mem = the key, ex = the table. The entry's key stops existing as in a
    plain table; the key's neighbours in the ring are linked to each other."""
    r = m.routine("prim_remhash_ordered")
    r.label("start")
    r.step(conv("ns_auto"), act("mem_type"))
    r.branch("type", {"nil": "absent", **{t: "key" for t in _KEYS}}, "bad", act("mem_lex"))
    r.label("bad")
    k.error(r, "error:bad-name")
    r.label("key")
    r.step(conv("lex_auto"))
    own(k, r, "there", "absent")
    r.label("absent")
    k.give_back(r, cp("ex", "mem"))
    r.label("there")  # bctx = the key's mask; env is the caller's, never a table
    r.step(act("env>nschk", "bctx"))
    r.step(learn("ns_chk", "bctx"), bias("bctx", PREV_LINK))
    r.step(act("ns_up", "bctx"), conv("ns_auto"), act("lex_bctx"))  # ns = previous
    r.step(act("ns_val", "bctx"), conv("mem_auto"), cp("ns", "env"))  # mem = p
    r.step(cp("mem", "tmp"), cp("ex", "mem"))
    r.step(act("mem_ns"), conv("ns_auto"), bias("bctx", NEXT_LINK))  # ns = the entries
    r.step(act("ns_up", "bctx"), conv("ns_auto"), act("lex_bctx"))  # ns = next
    r.step(act("ns_val", "bctx"), conv("mem_auto"))  # mem = n
    r.step(cp("mem", "val"), cp("tmp", "mem"))
    r.step(act("mem_lex"), conv("lex_auto"))
    r.step(act("lex_bctx"), cp("val", "mem"))
    r.step(learn("ns_val", "bctx"), act("mem_lex"), conv("lex_auto"), cp("env", "ns"))  # p -> n
    r.step(act("lex_bctx"), cp("tmp", "mem"))
    k.give_back(r, learn("ns_val", "bctx"), cp("ex", "mem"))  # n -> p


def _keys(m: Microcode, k: Coder) -> None:
    """(hashkeys h): walk the ring backwards from NIL, consing each key onto the keys
    after it."""
    r = m.routine("prim_hashkeys")
    r.label("start")
    k.walk(r, "da", cp("ex", "mem"))
    k.call(r, "eval", ("ex",), act("mem_type"))
    r.branch("type", {"ordered-hash": "ordered", "hash": "plain"}, "bad", act("mem_ns"))
    r.label("bad")
    k.error(r, "error:not-a-hash")
    r.label("plain")
    k.error(r, "error:not-an-ordered-hash")
    r.label("ordered")
    r.step(conv("ns_auto"), bias("bctx", PREV_LINK), bias("lex", "NIL"))
    r.step(
        act("ns_up", "bctx"), conv("ns_auto"), act("lex_mem"), conv("mem_auto"), bias("bctx", "NIL")
    )  # ns = previous, mem = NIL
    r.step(act("ns_val", "bctx"), conv("mem_auto"), cp("mem", "val"))  # mem = the last key
    r.label("loop")  # mem = a key, or NIL at the head; val = the keys after it
    r.step(act("mem_type"), cp("mem", "tmp"))
    r.branch("type", {"nil": "done"}, "one", act("mem_lex"))
    r.label("one")
    r.step(conv("lex_auto"))
    r.step(act("lex_bctx"))
    r.step(act("ns_val", "bctx"), conv("mem_auto"))  # mem = the key before
    r.step(cp("mem", "ex"), cp("val", "mem"), cp("tmp", "val"))
    k.call(r, "make_cons.start", ("ex",), cp("mem", "val"))
    r.jump("loop", cp("ex", "mem"))
    r.label("done")
    k.give_back(r, cp("val", "mem"))
