"""lisp/ceril.lisp's sections: Algorithm 1 written once (`fixed`) for both accountings,
each accounting's section defining what `fixed` asks of it, and the assembly of the
programs from the sections (infer.PROGRAM_SECTIONS)."""

from __future__ import annotations

import re
from typing import Any

import pytest
from neuroceril.formats.kb import parse_kb
from neuroceril.formats.reader import SList, Symbol, read_all
from neuroceril.inference.infer import (
    ACCOUNTINGS,
    PROGRAM_SECTIONS,
    ceril_sections,
    program_source,
)
from neuroceril.vm.language import PRIMITIVES, SPECIAL_FORMS

BUILTIN = set(SPECIAL_FORMS) | set(PRIMITIVES)


def _defined(exprs: list[Any]) -> set[str]:
    """The names a section's top-level forms define: (defun name ...) and (var name ...)."""
    return {
        e[1].name
        for e in exprs
        if isinstance(e, (list, SList))
        and len(e) > 1
        and isinstance(e[0], Symbol)
        and e[0].name in ("defun", "var")
    }


def _called(exprs: list[Any]) -> set[str]:
    """The names in call position in forms: the heads of applications, not the names a
    let, dolist, defun or lambda binds, nor anything quoted."""
    out: set[str] = set()
    todo = list(exprs)
    while todo:
        x = todo.pop()
        if not isinstance(x, (list, SList)) or not x:
            continue
        head = x[0]
        op = head.name if isinstance(head, Symbol) else None
        if op == "quote":
            continue
        if op == "let":  # (let ((name value) ...) body ...)
            todo += [b[1] for b in x[1] if len(b) > 1] + list(x[2:])
        elif op == "dolist":  # (dolist (name list) body ...)
            todo += [x[1][1], *x[2:]]
        elif op == "defun":  # (defun name (params) body ...)
            todo += x[3:]
        elif op == "lambda":  # (lambda (params) body ...)
            todo += x[2:]
        elif op == "cond":  # (cond (test body ...) ...): clauses are not calls
            todo += [y for clause in x[1:] for y in clause]
        else:
            if op is not None:
                out.add(op)
            todo += x[1:] if op is not None else list(x)
    return out


@pytest.fixture(scope="module")
def sections() -> dict[str, list[Any]]:
    return {
        name: read_all(text, f"ceril.lisp:{name}")
        for name, text in ceril_sections().items()
        if name != "header"
    }


def test_every_program_takes_sections_the_file_has(sections):
    assert set(PROGRAM_SECTIONS) == {*ACCOUNTINGS, "interleaved"}
    for program, names in PROGRAM_SECTIONS.items():
        assert set(names) <= set(sections), program
    # Algorithm 1 on the fixed order is one section that both accountings take, last;
    # the interleaved program has its own.
    for acc in ACCOUNTINGS:
        assert PROGRAM_SECTIONS[acc][-1] == "fixed" and acc in PROGRAM_SECTIONS[acc]
    assert "fixed" not in PROGRAM_SECTIONS["interleaved"]


@pytest.mark.parametrize("accounting", ACCOUNTINGS)
def test_each_accounting_defines_what_the_fixed_section_calls(sections, accounting):
    # Every function `fixed` calls is a form, a primitive, or defined by a section of
    # the accounting's program; an accounting that lacked one (or named it otherwise)
    # would stop at run time with an unbound name.
    program = PROGRAM_SECTIONS[accounting]
    defined = set().union(*(_defined(sections[s]) for s in program))
    missing = _called(sections["fixed"]) - BUILTIN - defined
    assert not missing, f"{accounting} lacks {sorted(missing)}"


def test_lean_and_paper_define_what_fixed_asks_and_keep_no_copy_of_it(sections):
    # What `fixed` asks of an accounting (the names it calls that neither it nor common
    # defines), lean and paper each define. And no other section keeps a copy of what
    # `fixed` defines: a stale copy would be overridden unseen, as fixed comes last.
    fixed = _defined(sections["fixed"])
    asked = _called(sections["fixed"]) - BUILTIN - fixed - _defined(sections["common"])
    assert {"observation", "intention", "parsimony", "waiting", "wait", "cite"} <= asked
    for acc in ACCOUNTINGS:
        assert asked <= _defined(sections[acc]), acc
    for name, exprs in sections.items():
        if name not in ("fixed", "interleaved"):
            assert not fixed & _defined(exprs), name


def test_a_file_without_a_section_a_program_takes_is_named(tmp_path, monkeypatch):
    from neuroceril.formats.data import data_dir

    text = (data_dir("lisp") / "ceril.lisp").read_text()
    (tmp_path / "lisp").mkdir()
    (tmp_path / "lisp" / "ceril.lisp").write_text(text.replace(";;;; fixed", ";;;; fix"))
    monkeypatch.setenv("NEUROCERIL_DATA", str(tmp_path))
    kb = parse_kb("(schema (grab obj) (effect (move_arm_and_grasp g obj)))")
    where = str(tmp_path / "lisp" / "ceril.lisp")
    with pytest.raises(ValueError, match=rf"^{re.escape(where)} lacks the section\(s\) fixed$"):
        program_source(kb, 3, "paper")


def test_the_lean_program_and_a_battery_input_fit_the_network_s_256_name_blocks():
    # Every name of the program and every atom its input brings is a symbol a binding
    # can be made under: a block of the network's namespace registers, a power of two
    # of them. The lean program sits near 256 with the battery's inputs; past it the
    # registers double (and a machine sized for fewer stops with `bctx` full), so a
    # name added to the sections counts.
    from neuroceril.formats.data import demo_path, kb_path, list_demos
    from neuroceril.formats.demo import load_demo
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import demo_inputs
    from neuroceril.vm.build import lexicon_of
    from neuroceril.vm.image import symbol_text
    from neuroceril.vm.machine import load

    def atoms(x: Any) -> set[str]:
        if isinstance(x, (list, SList)):
            return set().union(*map(atoms, x)) if x else set()
        return {symbol_text(x)}

    kb = load_kb(kb_path("il"))
    for name in list_demos():
        demo = load_demo(demo_path(name))
        image, _ = load(read_all(program_source(kb, len(demo.actions), "lean")))
        lexicon = set(lexicon_of(image))
        names = len(lexicon) + 1 + len(atoms(demo_inputs(demo)) - lexicon)  # 1: ^parent
        assert names <= 256, (name, names)
