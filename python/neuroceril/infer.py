"""Causal inference on the machine: a demonstration and a knowledge base in, the most
parsimonious explanation out.

Takes a :class:`~neuroceril.demo.Demo` and a :class:`~neuroceril.kb.KB`; writes them as
LISP data in front of the inference program (``lisp/ceril.lisp``), runs it on a
backend, and returns the explanation trees the machine printed with the run's result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .data import data_dir
from .demo import Demo
from .explanation import Tree
from .kb import KB
from .reader import SList, Symbol, read_all, to_source
from .vm.build import Sizes
from .vm.machine import RunResult, run_source

__all__ = ["Inference", "program_source", "explain"]


def _atom(v: Any) -> str:
    return to_source(v) if not isinstance(v, str) else v


def _constraint(expr: Any, names: set[str]) -> str:
    """A constraint as an expression of the bindings `bs`: each schema variable becomes
    (val 'name bs); quoted data stays as it is."""

    def walk(x: Any) -> str:
        if isinstance(x, Symbol) and x.name in names:
            return f"(val '{x.name} bs)"
        if isinstance(x, (list, SList)):
            if x and isinstance(x[0], Symbol) and x[0].name == "quote":
                return to_source(x)
            return "(" + " ".join(walk(y) for y in x) + ")"
        return to_source(x)

    return walk(expr)


def kb_source(kb: KB) -> str:
    """The knowledge base compiled into the program: `schemas-for` returns the (quoted,
    so built with the program, not at run time) schemas whose first effect has a type."""
    by_first: dict[str, list[str]] = {}
    for s in kb.schemas:
        names = set(s.params) | {p for e in s.effects for p in e.params}
        effects = " ".join(
            f"({e.type} ({' '.join(e.params)}) "
            f"{_constraint(e.constraint, names) if e.constraint is not None else 'NIL'})"
            for e in s.effects
        )
        by_first.setdefault(s.effects[0].type, []).append(
            f"({s.type} ({' '.join(s.params)}) ({effects}))"
        )
    clauses = "\n        ".join(
        f"((eq type '{t}) '({' '.join(schemas)}))" for t, schemas in by_first.items()
    )
    return f"(defun schemas-for (type)\n  (cond {clauses}\n        (true NIL)))"


def demo_source(demo: Demo) -> str:
    """The demonstration as LISP definitions of OBJECTS and ACTIONS."""
    records = [
        f"({obj} {prop} {_atom(val)})"
        for obj, props in demo.objects.items()
        for prop, val in props.items()
    ]
    steps = []
    for a in demo.actions:
        changes = " ".join(f"({c.obj} {c.prop} {_atom(c.value)})" for c in a.changes)
        steps.append(f"(({a.type} {' '.join(_atom(x) for x in a.args)}) ({changes}))")
    return f"(var OBJECTS '({' '.join(records)}))\n(var ACTIONS '(\n  " + "\n  ".join(steps) + "))"


def program_source(demo: Demo, kb: KB) -> str:
    """The whole program the machine runs for one demonstration."""
    ceril = (data_dir("lisp") / "ceril.lisp").read_text()
    return kb_source(kb) + "\n" + demo_source(demo) + "\n" + ceril


def _tree(x: Any) -> Tree:
    args = tuple(_atom(a) for a in x[1]) if len(x) > 1 and x[1] != Symbol("NIL") else ()
    return Tree(_atom(x[0]), args, tuple(_tree(c) for c in x[2:]))


@dataclass
class Inference:
    """An explanation and the run that produced it."""

    trees: list[Tree]
    run: RunResult


def explain(
    demo: Demo, kb: KB, backend: str = "emulated", *, seed: int = 0, sizes: Sizes | None = None
) -> Inference:
    """Run the inference program on the demonstration; return its explanation."""
    res = run_source(
        program_source(demo, kb), f"<{demo.name}>", backend=backend, seed=seed, sizes=sizes
    )
    if res.error or res.mismatch or res.reason != "halted":
        return Inference([], res)
    printed = read_all(res.output)
    top = printed[0] if printed else []
    trees = [] if top == Symbol("NIL") else [_tree(t) for t in top]
    return Inference(trees, res)
