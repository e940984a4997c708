"""Tests for the HDDL reader and ``neuroceril import-hddl`` (formats/hddl*.py): every
supported feature on the courier example of tests/data/hddl/, every named error at its
file:line:col, and the round trip through the demo and KB readers and the machine."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import REPO
from neuroceril.cli import main
from neuroceril.formats.demo import load_demo
from neuroceril.formats.errors import FormatError
from neuroceril.formats.hddl import (
    load_domain,
    load_plan,
    load_problem,
    parse_plan,
    read_hddl,
)
from neuroceril.formats.hddl_import import import_hddl
from neuroceril.formats.kb import format_kb, load_kb, parse_kb
from neuroceril.formats.reader import pos_of, to_source

DATA = REPO / "tests" / "data" / "hddl"
DOMAIN = DATA / "courier-domain.hddl"
PROBLEM = DATA / "courier-problem.hddl"
PLAN = DATA / "courier-plan.txt"
FILES = {"domain": DOMAIN, "problem": PROBLEM, "plan": PLAN}


def _import(domain: Path = DOMAIN, problem: Path = PROBLEM, plan: Path = PLAN):
    d = load_domain(domain)
    return import_hddl(d, load_problem(problem, d), load_plan(plan))


def _where(text: str, snippet: str) -> str:
    """line:col of the first occurrence of snippet in text."""
    i = text.index(snippet)
    line = text.count("\n", 0, i) + 1
    col = i - (text.rfind("\n", 0, i) + 1) + 1
    return f"{line}:{col}"


# ---------------------------------------------------------------------------- reader


def test_reader_keeps_positions_variables_keywords_typing_and_lower_case():
    forms = read_hddl("; a comment\n(:Method M-1\n  :parameters (?X - Truck))", "f.hddl")
    (top,) = forms
    assert [str(x) if not isinstance(x, list) else "L" for x in top] == [
        ":method",
        "m-1",
        ":parameters",
        "L",
    ]
    assert [x.name for x in top[3]] == ["?x", "-", "truck"]
    assert str(pos_of(top)) == "f.hddl:2:1"
    assert str(pos_of(top[3][2])) == "f.hddl:3:21"


def test_domain_model():
    d = load_domain(DOMAIN)
    assert d.name == "courier"
    assert d.types["truck"] == "thing" and d.types["thing"] == "object"
    assert d.types["location"] == "object"
    assert d.constants == {"depot": "location"}
    assert d.predicates["day-open"] == []
    assert [m.name for m in d.methods] == [
        "m-deliver",
        "m-drive",
        "m-drive-via",
        "m-here",
        "m-prepare",
    ]
    via = d.methods[2]
    # written t2 before t1; the ordering (< t1 t2) puts t1 first
    assert [s for s, _ in via.network.subtasks] == ["t2", "t1"]
    assert via.network.order == [1, 0]
    assert d.methods[4].network.order is None  # unordered
    assert d.methods[3].network.subtasks == []  # m-here: no subtasks
    drive = d.actions["drive"]
    assert [str(a) for a in drive.adds] == ["(truck-at ?t ?b)"]
    assert [str(a) for a in drive.deletes] == ["(truck-at ?t ?a)"]


def test_problem_and_plan_model():
    d = load_domain(DOMAIN)
    p = load_problem(PROBLEM, d)
    assert p.objects == {
        "t1": "truck",
        "p1": "package",
        "p2": "package",
        "a": "location",
        "b": "location",
    }
    assert p.htn is not None and p.htn.order == [0, 1, 2]
    assert len(p.init) == 8
    plan = load_plan(PLAN)
    assert [s.id for s in plan.steps] == list(range(10))
    assert str(plan.steps[2].atom) == "(drive t1 depot a)"  # written in parentheses
    assert plan.roots == [10, 11, 12]
    assert plan.decompositions[15].children == []  # m-here: decomposed into nothing


def test_corpus_plan_format():
    plan = parse_plan("dom.hddl\nprob.hddl\nCheck[T1];refuel[t1,depot];nop[]\n", "x.plan")
    assert [str(s.atom) for s in plan.steps] == ["(check t1)", "(refuel t1 depot)", "(nop)"]
    assert plan.roots is None


# ---------------------------------------------------------------------------- mapping


def test_world_mapping():
    demo = _import().demo
    assert demo.objects["t1"] == {"identity": "truck", "truck-at": "depot"}  # functional
    # functional too: a package is at one place or in one truck (the group {pkg-at, in})
    assert demo.objects["p1"] == {"identity": "package", "pkg-at": "a"}
    assert demo.objects["a"] == {"identity": "location", "road/b": "true", "road/depot": "true"}
    assert demo.objects["_world"] == {"day-open": "true"}  # nullary
    assert demo.objects["depot"]["identity"] == "location"  # a constant is an object too
    steps = {str(a): [tuple(c) for c in a.changes] for a in demo.actions}
    assert steps["check(t1)"] == [("t1", "checked", "true")]  # unary
    assert steps["drive(t1, depot, a)"] == [("t1", "truck-at", "a")]  # delete then add
    assert steps["load(t1, p1, a)"] == [("p1", "in", "t1"), ("p1", "pkg-at", "none")]
    assert len(demo.actions) == 10


def test_kb_mapping():
    imp = _import()
    kb = imp.kb
    text = [str(s) for s in kb.schemas]
    assert text == [
        "deliver(?p, ?to) -> get-to(?t, ?from), load(?t, ?p, ?from), get-to(?t, ?to), "
        "unload(?t, ?p, ?to)",
        "deliver(?p, ?to) -> load(?t, ?p, ?from), get-to(?t, ?to), unload(?t, ?p, ?to)",
        "deliver(?p, ?to) -> get-to(?t, ?from), load(?t, ?p, ?from), unload(?t, ?p, ?to)",
        "deliver(?p, ?to) -> load(?t, ?p, ?from), unload(?t, ?p, ?to)",
        "get-to(?t, ?to) -> drive(?t, ?from, ?to)",
        "get-to(?t, ?to) -> get-to(?t, ?mid), drive(?t, ?mid, ?to)",
        "get-to(?t, ?to) -> drive(?t, ?mid, ?to)",
        "prepare(?t) -> {refuel(?t, ?_c0), check(?t)}",
    ]
    drive = kb.schemas[4].effects[0].constraint
    assert to_source(drive) == "(and (eq (try (prop ?t 'truck-at)) ?from) (not (eq ?from ?to)))"
    prep = to_source(kb.schemas[7].effects[0].constraint)
    assert "(eq ?_c0 'depot)" in prep  # a constant in a subtask
    assert "(prop '_world 'day-open)" in prep  # nullary
    assert "(not (eq (try (prop ?t 'fueled)) 'true))" in prep  # negated unary
    # ?l is bound by no subtask: found from the functional truck-at, then read
    assert "(not (eq (try (prop (try (prop ?t 'truck-at)) 'road/depot)) 'true))" in prep
    assert kb.schemas[7].groups == ((0, 1),)  # unordered subtasks
    assert imp.kb_comments[1] == [
        "method m-deliver without _0 (get-to ?t ?from) (decomposed into nothing)"
    ]


def test_type_checks_only_where_a_subtask_does_not_imply_them(tmp_path: Path):
    text = DOMAIN.read_text().replace(
        "(:types truck package - thing", "(:types van - truck truck package - thing"
    )
    text = text.replace(
        ":parameters (?t - truck ?from ?to - location)",
        ":parameters (?t - van ?from ?to - location)",
    )
    d = tmp_path / "d.hddl"
    d.write_text(text)
    kb = _import(domain=d).kb
    cons = to_source(kb.schemas[4].effects[0].constraint)
    assert "(eq (try (prop ?t 'identity)) 'van)" in cons
    # the other schemas' variables are all typed by their subtasks' declarations
    assert sum("identity" in to_source(s.effects[0].constraint or []) for s in kb.schemas) == 1


def test_truth():
    truth = _import().truth
    assert truth["root_tasks"] == ["prepare(t1)", "deliver(p1, b)", "deliver(p2, depot)"]
    assert truth["empty_root_tasks"] == []
    second = truth["tree"][2]
    assert second["method"] == "m-deliver"
    assert second["children"][0] == {"task": "get-to(t1, b)", "method": "m-here", "children": []}
    assert second["children"][1] == {"action": "load(t1, p2, b)", "step": 6}


def test_truth_without_decomposition_comes_from_the_problem(tmp_path: Path):
    lines = PLAN.read_text().splitlines()
    cut = next(i for i, ln in enumerate(lines) if ln.startswith("root"))
    plan = tmp_path / "p.txt"
    plan.write_text("\n".join(lines[:cut] + ["<=="]) + "\n")
    truth = _import(plan=plan).truth
    assert truth["tree"] is None
    assert truth["root_tasks"] == ["prepare(t1)", "deliver(p1, b)", "deliver(p2, depot)"]


# ---------------------------------------------------------------------------- the CLI


def test_cli_writes_files_the_readers_load_and_the_machine_explains(tmp_path: Path, capsys):
    out = tmp_path / "out"
    argv = ["import-hddl", str(DOMAIN), str(PROBLEM), str(PLAN), "--out", str(out)]
    assert main(argv) == 0
    said = capsys.readouterr().out
    assert "domain.kb (8 schemas from 5 methods)" in said
    assert "plan.demo (10 actions, 7 objects)" in said
    kb = load_kb(out / "domain.kb")
    demo = load_demo(out / "plan.demo")
    assert kb.schemas == _import().kb.schemas
    assert demo.actions == _import().demo.actions and demo.objects == _import().demo.objects
    truth = json.loads((out / "truth.json").read_text())
    assert main(["explain", str(out / "plan.demo"), "--kb", str(out / "domain.kb")]) == 0
    explained = capsys.readouterr().out.splitlines()
    top = [ln for ln in explained if ln and not ln.startswith(" ")]
    assert top == truth["root_tasks"]
    # the machine's tree of the second delivery is the plan's, the empty get-to left out
    i = explained.index("deliver(p2, depot)")
    assert explained[i + 1 : i + 3] == ["  load(t1, p2, b)", "  get-to(t1, depot)"]


def test_cli_errors_exit_2(tmp_path: Path, capsys):
    argv = ["import-hddl", str(DOMAIN), str(PROBLEM), str(tmp_path / "none.txt")]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    assert "none.txt: no such file" in capsys.readouterr().err
    blocker = tmp_path / "file"
    blocker.write_text("")
    argv = ["import-hddl", str(DOMAIN), str(PROBLEM), str(PLAN), "--out", str(blocker / "o")]
    assert main(argv) == 2
    assert "cannot write" in capsys.readouterr().err


# ---------------------------------------------------------------------------- named errors

# (file, old, new, where the error points (first occurrence in the new text), field, message)
ERRORS = [
    # syntax
    (
        "domain",
        "depot - location)",
        "depot - location [)",
        "[",
        "syntax",
        "unexpected character '['",
    ),
    ("domain", "(checked ?t))))\n", "(checked ?t)))))\n", None, "syntax", "unexpected ')'"),
    ("problem", "(define (problem", "((define (problem", "((define", "syntax", "unclosed '('"),
    (
        "domain",
        ":precondition (truck-at ?t ?l)\n    :subtasks ()",
        ":precondition " + "(and " * 300 + "(truck-at ?t ?l)" + ")" * 300 + "\n    :subtasks ()",
        "(and " * 46 + "(truck-at",  # the 255th (and: define, :method and 254 above it
        "syntax",
        "nesting deeper than 256 lists",
    ),
    # unsupported HDDL
    (
        "domain",
        ":effect (and (checked ?t))",
        ":effect (and (checked ?t) (forall (?x - truck) (checked ?x)))",
        "forall",
        "domain.actions.check.:effect[1]",
        "universal effects (forall) are not supported",
    ),
    (
        "domain",
        "(and (truck-at ?t ?a) (road ?a ?b) (fueled ?t))",
        "(and (truck-at ?t ?a) (road ?a ?b) (fueled ?t) (exists (?x - location) (road ?x ?x)))",
        "plan:drive t1 depot a",
        "plan.actions[2]",
        "precondition of (drive t1 depot a) does not hold: (or (road a a) (road b b) "
        "(road depot depot))",
    ),
    (
        "domain",
        ":effect (and (checked ?t))",
        ":effect (and (checked ?t) (when (fueled ?t) (checked ?t)))",
        "when",
        "domain.actions.check.:effect[1]",
        "conditional effects (when) are not supported",
    ),
    (
        "domain",
        "  (:task deliver",
        "  (:functions (fuel ?t - truck))\n  (:task deliver",
        ":functions",
        "domain.:functions",
        "numeric fluents (:functions) are not supported",
    ),
    (
        "domain",
        "(:constants depot - location)",
        "(:constants depot - (either location thing))",
        "(either",
        "domain.:constants",
        "'either' types are not supported",
    ),
    (
        "domain",
        ":subtasks (and (t1 (drive ?t ?from ?to))))",
        ":subtasks (and (t1 (drive ?t ?from ?to))) :effect ())",
        ":effect ()",
        "domain.methods.m-drive.:effect",
        "':effect' is not supported here",
    ),
    (
        "problem",
        ":ordered-subtasks (and (task0 (prepare t1))",
        ":ordering (and (< task1 task2)) :subtasks (and (task0 (prepare t1))",
        "(and (< task1",
        "problem.:htn.:ordering",
        "partial order: no constraint orders task0 and task1",
    ),
    (
        "domain",
        ":ordering (and (< t1 t2))",
        ":ordering (and (< t1 t2) (< t2 t1))",
        "(and (< t1 t2) (<",
        "domain.methods.m-drive-via.:ordering",
        "the ordering constraints form a cycle",
    ),
    (
        "problem",
        ":parameters ()",
        ":parameters (?x - lorry)",
        "?x - lorry",
        "problem.:htn.:parameters",
        "unknown type 'lorry'",
    ),
    (
        "problem",
        "(task0 (prepare t1))",
        "(task0 (prepare ?x))",
        "(prepare ?x)",
        "problem.:htn.subtasks[0].args[0]",
        "unknown variable '?x' (not a parameter)",
    ),
    (
        "problem",
        "(day-open)",
        "(day-open) (= (fuel t1) 3)",
        "(= (fuel",
        "problem.:init[6]",
        "numeric fluents are not supported",
    ),
    # a domain that is wrong
    (
        "domain",
        "(truck-at ?t ?from) (not",
        "(truck-is ?t ?from) (not",
        "(truck-is",
        "domain.methods.m-drive.:precondition",
        "unknown predicate 'truck-is'",
    ),
    (
        "domain",
        "(not (fueled ?t))",
        "(not (fueled ?t ?l))",
        "(fueled ?t ?l)",
        "domain.methods.m-prepare.:precondition",
        "'fueled' takes 1 argument(s), got 2",
    ),
    (
        "domain",
        "(not (= ?from ?to))",
        "(not (= ?from ?nowhere))",
        "(= ?from ?nowhere)",
        "domain.methods.m-drive.:precondition",
        "unknown variable '?nowhere'",
    ),
    (
        "domain",
        "(:constants depot - location)",
        "(:constants depot - place)",
        "depot - place",
        "domain.:constants",
        "unknown type 'place'",
    ),
    # what the formats cannot express
    (
        "domain",
        "(get-to ?t ?to) (unload ?t ?p ?to)",
        "(get-to ?t ?to) " * 6 + "(unload ?t ?p ?to)",
        "(:method m-deliver",
        "domain.methods.m-deliver",
        "7 subtasks that may decompose into nothing: 128 schemas, more than 64",
    ),
    (
        "domain",
        "(b (check ?t))))",
        "(b (check ?t)) (c (check ?t)) (d (check ?t)) (e (check ?t)) (f (check ?t)) "
        "(g (check ?t))))",
        "(:method m-prepare",
        "domain.methods.m-prepare",
        "method 'm-prepare' has 7 unordered subtasks; a schema takes at most 6",
    ),
    (
        "domain",
        "(checked ?t - truck)",
        "(checked ?t - truck) (identity ?t - truck)",
        "(identity ?t - truck)",
        "domain.:predicates.identity",
        "predicate 'identity' would take the property that holds an object's type",
    ),
    (
        "problem",
        "a b - location",
        "a b none - location",
        "none",
        "problem.:objects",
        "object 'none' cannot be written in the demo/KB formats",
    ),
    # a problem that does not fit its domain
    (
        "problem",
        "(:domain courier)",
        "(:domain lorry)",
        "lorry",
        "problem.:domain",
        "the problem is for domain 'lorry', not 'courier'",
    ),
    (
        "problem",
        "(pkg-at p2 b))",
        "(pkg-at p3 b))",
        "(pkg-at p3 b)",
        "problem.:init[7].args[0]",
        "unknown constant 'p3'",
    ),
    (
        "problem",
        "(pkg-at p2 depot)",
        "(pkg-at p2 a)",
        "(and (pkg-at p1 b)",
        "problem.:goal",
        "the plan does not reach the goal: (pkg-at p2 a)",
    ),
    # a plan that is malformed or does not fit
    ("plan", "==>\n", "", None, "plan", "no '==>' line"),
    ("plan", "<==\n", "", None, "plan", "no '<==' line after the plan"),
    ("plan", "4 drive t1 a b", "4 fly t1 a b", "fly", "plan.actions[4]", "'fly': unknown action"),
    (
        "plan",
        "0 check t1",
        "0 prepare t1",
        "prepare t1\n",
        "plan.actions[0]",
        "'prepare': a compound task, not a primitive action",
    ),
    (
        "plan",
        "4 drive t1 a b",
        "4 drive t1 a",
        "drive t1 a\n",
        "plan.actions[4]",
        "'drive' takes 3 argument(s), got 2",
    ),
    (
        "plan",
        "4 drive t1 a b",
        "4 drive t1 a zz",
        "drive t1 a zz",
        "plan.actions[4].args[2]",
        "unknown object 'zz'",
    ),
    (
        "plan",
        "3 load t1 p1 a",
        "3 load t1 a a",
        "load t1 a a",
        "plan.actions[3].args[1]",
        "'a' is a location, not a package",
    ),
    (
        "plan",
        "4 drive t1 a b",
        "4 drive t1 b a",
        "drive t1 b a",
        "plan.actions[4]",
        "precondition of (drive t1 b a) does not hold: (truck-at t1 b)",
    ),
    (
        "plan",
        "4 drive t1 a b",
        "3 drive t1 a b",
        "3 drive t1 a b",
        "plan.line[7]",
        "step id 3 is used twice (first on line 6)",
    ),
    ("plan", "-> m-here", "-> m-here 99", "15 get-to", "plan.line[19]", "unknown step id 99"),
    ("plan", "-> m-here", "-> m-there", "15 get-to", "plan.step[15]", "unknown method 'm-there'"),
    (
        "plan",
        "-> m-drive 2",
        "-> m-deliver 2",
        "13 get-to",
        "plan.step[13]",
        "method 'm-deliver' decomposes 'deliver', not 'get-to'",
    ),
    (
        "plan",
        "-> m-prepare 1 0",
        "-> m-prepare 1",
        "10 prepare",
        "plan.root[10]",
        "method 'm-prepare' has 2 subtasks, the line gives 1",
    ),
    (
        "plan",
        "11 deliver p1 b",
        "11 deliver p1 a",
        "11 deliver",
        "plan.root[11]",
        "child 3 (get-to t1 b) does not match subtask (get-to ?t ?to) of method 'm-deliver' "
        "with (deliver p1 a)",
    ),
    (
        "problem",
        "(day-open)",
        "(day-open) (fueled t1)",
        "plan:10 prepare",
        "plan.root[10]",
        "the precondition of method 'm-prepare' does not hold before its first action "
        "(step 0): (not (fueled t1))",
    ),
    (
        "plan",
        "9 unload t1 p2 depot\n",
        "9 unload t1 p2 depot\n18 check t1\n",
        "check t1\nroot",
        "plan.root",
        "step 18 is under no root task",
    ),
    (
        "plan",
        "root 10 11 12\n",
        "",
        "10 prepare",
        "plan.root",
        "decomposition lines without a 'root' line",
    ),
]


@pytest.mark.parametrize("which,old,new,where,fld,message", ERRORS, ids=[e[5][:40] for e in ERRORS])
def test_named_error(tmp_path: Path, capsys, which, old, new, where, fld, message):
    paths = dict(FILES)
    text = paths[which].read_text()
    assert text.count(old) == 1, old
    changed = text.replace(old, new)
    path = tmp_path / paths[which].name
    path.write_text(changed)
    paths[which] = path
    if where is not None and where.startswith("plan:"):
        place = f"{PLAN}:{_where(PLAN.read_text(), where[5:])}"
    elif where is not None:
        place = f"{path}:{_where(changed, where)}"
    elif fld == "syntax":
        place = f"{path}:{changed.count(chr(10))}:"
    else:
        place = f"{path}:"
    with pytest.raises(FormatError) as exc:
        _import(paths["domain"], paths["problem"], paths["plan"])
    assert str(exc.value).startswith(place), str(exc.value)
    assert f": {fld}: " in str(exc.value), str(exc.value)
    assert message in str(exc.value)
    # and the command says the same, exit 2, no traceback
    argv = ["import-hddl", str(paths["domain"]), str(paths["problem"]), str(paths["plan"])]
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == str(exc.value)
    assert not (tmp_path / "out").exists()


def test_nary_functional_predicate(tmp_path: Path):
    """(p x y z) that gives each x one (y, z) is held as p.2 and p.3 of x, and finds
    the variables a method binds in no subtask."""
    text = DOMAIN.read_text().replace(
        "    (day-open))", "    (day-open)\n    (route ?t - truck ?a - location ?b - location))"
    )
    text = text.replace(
        ":parameters (?t - truck ?l - location)\n    :task (prepare ?t)",
        ":parameters (?t - truck ?l ?x ?y - location)\n    :task (prepare ?t)",
    )
    text = text.replace("(not (road ?l depot)))", "(not (road ?l depot)) (route ?t ?x ?y))")
    assert text.count("route") == 2
    d = tmp_path / "d.hddl"
    d.write_text(text)
    p = tmp_path / "p.hddl"
    p.write_text(PROBLEM.read_text().replace("(day-open)", "(day-open) (route t1 depot a)"))
    imp = _import(domain=d, problem=p)
    assert imp.demo.objects["t1"]["route.2"] == "depot"
    assert imp.demo.objects["t1"]["route.3"] == "a"
    cons = to_source(imp.kb.schemas[7].effects[0].constraint)
    assert "(and (try (prop ?t 'route.2)) (not (eq (try (prop ?t 'route.2)) 'none)))" in cons
    assert "(and (try (prop ?t 'route.3)) (not (eq (try (prop ?t 'route.3)) 'none)))" in cons
    # and the command writes it
    out = tmp_path / "out"
    assert main(["import-hddl", str(d), str(p), str(PLAN), "--out", str(out)]) == 0


def test_binary_predicate_functional_in_its_second_argument(tmp_path: Path):
    """truck-at written (truck-at PLACE TRUCK): each truck is at one place, so it is held
    on the truck as before; the world and the KB are the same."""
    swap = re.compile(r"\(truck-at (\S+) (\S+?)\)")
    text = DOMAIN.read_text().replace(
        "(truck-at ?t - truck ?l - location)", "(truck-at ?l - location ?t - truck)"
    )
    d, p = tmp_path / "d.hddl", tmp_path / "p.hddl"
    d.write_text(swap.sub(r"(truck-at \2 \1)", text))
    p.write_text(swap.sub(r"(truck-at \2 \1)", PROBLEM.read_text()))
    assert "(truck-at ?a ?t)" in d.read_text() and "(truck-at depot t1)" in p.read_text()
    imp, ref = _import(domain=d, problem=p), _import()
    assert imp.encoding.kind["truck-at"] == "inverse"
    assert imp.demo.objects == ref.demo.objects and imp.demo.actions == ref.demo.actions
    assert imp.kb.schemas == ref.kb.schemas


def test_quantifiers_are_grounded_over_the_problems_objects(tmp_path: Path):
    text = DOMAIN.read_text().replace(
        "(not (road ?l depot)))",
        "(not (road ?l depot)) (forall (?p - package) (not (pkg-at ?p depot))))",
    )
    text = text.replace(
        "(and (truck-at ?t ?a) (road ?a ?b) (fueled ?t))",
        "(and (truck-at ?t ?a) (road ?a ?b) (fueled ?t) (exists (?x - location) (road ?b ?x)))",
    )
    d, p = tmp_path / "d.hddl", tmp_path / "p.hddl"
    d.write_text(text)
    p.write_text(
        PROBLEM.read_text().replace(
            "(:goal (and", "(:goal (and (forall (?p - package) (not (in ?p t1)))"
        )
    )
    imp = _import(domain=d, problem=p)
    cons = to_source(imp.kb.schemas[7].effects[0].constraint)
    # one literal an object of the type, in the method's conjunction
    assert "(not (eq (try (prop 'p1 'pkg-at)) 'depot))" in cons
    assert "(not (eq (try (prop 'p2 'pkg-at)) 'depot))" in cons
    assert imp.demo.actions == _import().demo.actions


def test_a_compiled_top_task_is_not_a_root_task(tmp_path: Path):
    """Planners that compile the initial network into one '__top' task print it as the
    root; its children are the problem's root tasks."""
    text = PLAN.read_text().replace(
        "root 10 11 12\n", "root 20\n20 __top -> __top_method 10 11 12\n"
    )
    plan = tmp_path / "p.txt"
    plan.write_text(text)
    assert _import(plan=plan).truth == _import().truth


def test_a_constant_in_the_task_and_a_subtask_is_one_variable(tmp_path: Path):
    """(:task (prepare depot)) with (refuel ?t depot): one pinned variable, so the
    cause's argument is bound by the subtask."""
    text = DOMAIN.read_text().replace(
        "(:task prepare :parameters (?t - truck))",
        "(:task prepare :parameters (?t - truck ?l - location))",
    )
    text = text.replace(":task (prepare ?t)", ":task (prepare ?t depot)")
    d, p = tmp_path / "d.hddl", tmp_path / "p.hddl"
    d.write_text(text)
    p.write_text(PROBLEM.read_text().replace("(task0 (prepare t1))", "(task0 (prepare t1 depot))"))
    plan = tmp_path / "plan.txt"
    plan.write_text(PLAN.read_text().replace("10 prepare t1 ->", "10 prepare t1 depot ->"))
    imp = _import(d, p, plan)
    assert str(imp.kb.schemas[7]) == "prepare(?t, ?_c0) -> {refuel(?t, ?_c0), check(?t)}"
    assert imp.truth["root_tasks"][0] == "prepare(t1, depot)"


def test_a_static_relation_read_with_variables_is_one_of_its_facts(tmp_path: Path, capsys):
    """road is in no action's effects: (road ?from ?to) is a disjunction over :init."""
    text = DOMAIN.read_text().replace(
        "(and (truck-at ?t ?from) (not (= ?from ?to)))",
        "(and (truck-at ?t ?from) (not (= ?from ?to)) (road ?from ?to))",
    )
    d = tmp_path / "d.hddl"
    d.write_text(text)
    imp = _import(domain=d)
    assert imp.encoding.static["road"] == [("a", "b"), ("a", "depot"), ("b", "a"), ("depot", "a")]
    cons = to_source(imp.kb.schemas[4].effects[0].constraint)
    assert cons.endswith(
        "(or (and (eq ?from 'a) (eq ?to 'b)) (and (eq ?from 'a) (eq ?to 'depot)) "
        "(and (eq ?from 'b) (eq ?to 'a)) (and (eq ?from 'depot) (eq ?to 'a))))"
    )
    out = tmp_path / "out"
    assert main(["import-hddl", str(d), str(PROBLEM), str(PLAN), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["explain", str(out / "plan.demo"), "--kb", str(out / "domain.kb")]) == 0
    top = [ln for ln in capsys.readouterr().out.splitlines() if not ln.startswith(" ")]
    assert top == imp.truth["root_tasks"]


def test_a_dynamic_relation_read_with_variables_is_its_fact_looked_up(tmp_path: Path, monkeypatch):
    """visited: drive adds (visited ?t ?b) and nothing deletes it, so a truck has visited
    many places; (visited ?t ?to) is the property of the fact ?to picks, for each place
    ?to may be."""
    import neuroceril.formats.hddl_import as hi

    text = DOMAIN.read_text().replace(
        "    (day-open))", "    (day-open)\n    (visited ?t - truck ?l - location))"
    )
    text = text.replace(
        "(and (not (truck-at ?t ?a)) (truck-at ?t ?b))",
        "(and (not (truck-at ?t ?a)) (truck-at ?t ?b) (visited ?t ?b))",
    )
    text = text.replace(
        ":task (deliver ?p ?to)\n",
        ":task (deliver ?p ?to)\n    :precondition (not (visited ?t ?to))\n",
    )
    d = tmp_path / "d.hddl"
    d.write_text(text)
    imp = _import(domain=d)
    deliver = next(s for s in imp.kb.schemas if s.type == "deliver")
    assert to_source(deliver.effects[0].constraint) == (
        "(not (or (and (eq ?to 'a) (eq (try (prop ?t 'visited/a)) 'true)) "
        "(and (eq ?to 'b) (eq (try (prop ?t 'visited/b)) 'true)) "
        "(and (eq ?to 'depot) (eq (try (prop ?t 'visited/depot)) 'true))))"
    )
    # the world holds it as a relation; the machine reads it, as the baseline does
    assert imp.demo.actions[2].changes == [("t1", "truck-at", "a"), ("t1", "visited/a", "true")]
    trees, problems = _explained(imp)
    assert [t.label() for t in trees] == imp.truth["root_tasks"] and problems == []
    # a relation of more facts than a constraint lists is a named error
    monkeypatch.setattr(hi, "MAX_STATIC", 2)
    with pytest.raises(FormatError) as exc:
        _import(domain=d)
    assert str(exc.value).startswith(
        f"{d}:{_where(text, '(visited ?t ?to)')}: domain.methods.m-deliver: "
    )
    assert (
        "predicate 'visited' is held as properties 'visited/...' (not functional: action "
        "'drive' adds (visited ?t ?b) without deleting another (visited ?t _); nor the other "
        "way round: action 'drive' adds (visited ?t ?b) without deleting another (visited _ "
        "?b)), and (visited ?t ?to) may be 3 of its facts; a constraint lists at most 2"
        in str(exc.value)
    )


def test_a_group_of_predicates_makes_one_functional(tmp_path: Path, capsys):
    """Blocks: stack adds (on ?x ?y) without deleting an (on ?x _), but deletes (holding
    ?x), which pick-up and unstack add deleting (ontable ?x) and (on ?x ?y): a block is
    the first argument of one of on, ontable, holding at most, so on is functional (the
    search passes over clear, which stack adds for ?x beside on)."""
    d = load_domain(DATA / "blocks-domain.hddl")
    p = load_problem(DATA / "blocks-problem.hddl", d)
    imp = import_hddl(d, p, load_plan(DATA / "blocks-plan.txt"))
    assert imp.encoding.kind["on"] == "functional"
    assert imp.demo.objects["a"] == {"identity": "block", "on": "b", "clear": "true"}
    # one block is held at a time ({holding, handempty}): holding is held on _world
    assert imp.encoding.kind["holding"] == "singleton"
    assert imp.demo.actions[0].changes == [
        ("_world", "handempty", "false"),
        ("_world", "holding", "a"),
        ("a", "clear", "false"),
        ("a", "on", "none"),
        ("b", "clear", "true"),
    ]
    assert imp.demo.actions[1].changes[1] == ("_world", "holding", "none")
    cons = to_source(imp.kb.schemas[0].effects[0].constraint)
    assert cons == "(eq (try (prop ?x 'on)) ?from)"
    out = tmp_path / "out"
    argv = ["import-hddl", *(str(DATA / f) for f in ("blocks-domain.hddl", "blocks-problem.hddl"))]
    assert main([*argv, str(DATA / "blocks-plan.txt"), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["explain", str(out / "plan.demo"), "--kb", str(out / "domain.kb")]) == 0
    top = [ln for ln in capsys.readouterr().out.splitlines() if not ln.startswith(" ")]
    assert top == ["move(a, c)", "move(b, a)"]


def test_an_empty_first_subtask_is_read_at_the_intentions_start():
    """m-deliver without its first get-to: that get-to was m-here, whose precondition
    held where the delivery starts, so the schema reads it there; a get-to left out
    later (schema 2) happened after the start and is not read (the approximation)."""
    kb = _import().kb
    assert to_source(kb.schemas[1].effects[0].constraint) == "(eq (try (prop ?t 'truck-at)) ?from)"
    assert to_source(kb.schemas[3].effects[0].constraint) == "(eq (try (prop ?t 'truck-at)) ?from)"
    assert to_source(kb.schemas[6].effects[0].constraint) == "(eq (try (prop ?t 'truck-at)) ?mid)"
    assert kb.schemas[2].effects[0].constraint is None


ROBOT = """
(define (domain rooms)
  (:types room)
  (:predicates (rloc ?r - room) (door ?a - room ?b - room) (lit ?r - room))
  (:task light-here :parameters ())
  ; ?r is bound by no subtask: the robot is in one room at a time, so rloc names it
  (:method m-light
    :parameters (?r - room)
    :task (light-here)
    :precondition (and (rloc ?r) (not (lit ?r)))
    :ordered-subtasks (switch-on))
  (:action move :parameters (?a ?b - room)
    :precondition (and (rloc ?a) (door ?a ?b))
    :effect (and (not (rloc ?a)) (rloc ?b)))
  (:action switch-on :parameters ()
    :precondition ()
    :effect ()))
"""


def test_a_unary_predicate_true_of_one_object_at_a_time(tmp_path: Path):
    d = tmp_path / "d.hddl"
    d.write_text(ROBOT)
    p = tmp_path / "p.hddl"
    p.write_text(
        "(define (problem p) (:domain rooms) (:objects k h - room)"
        " (:htn :ordered-subtasks (light-here)) (:init (rloc k) (door k h)))"
    )
    plan = tmp_path / "plan.txt"
    plan.write_text("==>\n0 move k h\n1 switch-on\n<==\n")
    imp = _import(d, p, plan)
    assert imp.encoding.kind["rloc"] == "singleton" and imp.encoding.kind["lit"] == "unary"
    assert imp.demo.objects["_world"] == {"rloc": "k"}
    assert imp.demo.actions[0].changes == [("_world", "rloc", "h")]
    assert to_source(imp.kb.schemas[0].effects[0].constraint) == (
        "(and (and (try (prop '_world 'rloc)) (not (eq (try (prop '_world 'rloc)) 'none))) "
        "(not (eq (try (prop (try (prop '_world 'rloc)) 'lit)) 'true)))"
    )


# ------------------------------------------------- variables found from the world

LAMPS = {k: DATA / f"lamps-{k}.hddl" for k in ("domain", "problem")}
LAMPS_PLAN = DATA / "lamps-plan.txt"


def _lamps(tmp_path: Path, plan: str | None = None):
    path = LAMPS_PLAN
    if plan is not None:
        path = tmp_path / "plan.txt"
        path.write_text(plan)
    return _import(LAMPS["domain"], LAMPS["problem"], path)


def _explained(imp):
    """The machine's trees of an imported plan, and what the baseline says of them."""
    from neuroceril.inference import baseline
    from neuroceril.inference.infer import explain

    inf = explain(imp.demo, imp.kb, "emulated")
    assert inf.ok, inf.stop_message
    return inf.trees, baseline.verify(imp.demo, imp.kb, inf.trees)


def test_the_importer_finds_a_task_parameter_no_subtask_binds_from_the_world(tmp_path: Path):
    imp = _lamps(tmp_path)
    light, dim = imp.kb.schemas
    # ?r (a task parameter) and ?y (read by the precondition only) are found
    assert light.finds == (("?r", ("room",)),) and dim.finds == (("?y", ("lamp",)),)
    text = format_kb(imp.kb)
    assert "(schema (light-room ?r)\n  (find ?r room)\n  (effect (switch-on ?x)" in text
    assert parse_kb(text).schemas == imp.kb.schemas
    trees, problems = _explained(imp)
    assert [t.label() for t in trees] == imp.truth["root_tasks"] == ["light-room(hall)", "dim(l3)"]
    assert problems == []
    # the interleaved program compiles the same paths
    from neuroceril.inference import baseline
    from neuroceril.inference.infer import explain

    inter = explain(imp.demo, imp.kb, "emulated", order="interleaved")
    assert inter.ok and inter.trees == trees
    assert baseline.verify(imp.demo, imp.kb, inter.trees, order="interleaved") == []


def test_several_values_are_several_hypotheses_and_none_fails(tmp_path: Path):
    from neuroceril.inference import baseline

    # l2 is in the hall and in the kitchen: switching it on lights either
    imp = _lamps(tmp_path, "==>\n0 switch-on l2\n1 switch-off l3\n<==\n")
    chart = baseline.build_chart(imp.demo, imp.kb)
    rooms = sorted(n.label() for n in chart.nodes() if n.type == "light-room")
    assert rooms == ["light-room(hall)", "light-room(kitchen)"]
    trees, problems = _explained(imp)
    assert trees[0].label() in rooms and problems == []
    # dim needs another lamp lit where it starts: before anything is switched on, none
    # is, so no dim is hypothesised; after l1 is, one is
    imp = _lamps(tmp_path, "==>\n0 switch-off l3\n1 switch-on l1\n<==\n")
    trees, problems = _explained(imp)
    assert [t.label() for t in trees] == ["switch-off(l3)", "light-room(hall)"]
    assert problems == []
    assert not [n for n in baseline.build_chart(imp.demo, imp.kb).nodes() if n.type == "dim"]


def test_find_in_a_kb_file_and_its_errors():
    kb = parse_kb(
        "(schema (go t l) (find l Place Depot) (effect (drive t x))"
        " (effect (wait t) (eq (try (prop t 'at)) l)))"
    )
    assert kb.schemas[0].finds == (("l", ("Place", "Depot")),)
    assert parse_kb(format_kb(kb)).schemas == kb.schemas
    bad = {
        "(schema (go t l) (find l) (effect (drive t x)))": (
            "1:18: schemas[0].finds[0]: expected (find VAR KIND ...)"
        ),
        "(schema (go t x) (find x A) (effect (drive t x)))": (
            "1:24: schemas[0].finds[0]: variable 'x' is bound by an effect"
        ),
        "(schema (go t l) (find l A) (find l B) (effect (drive t x)))": (
            "1:35: schemas[0].finds[1]: 'l' is found twice"
        ),
        "(schema (go t l) (effect (drive t x)))": (
            "1:15: schemas[0].cause.params[1]: cause parameter 'l' does not occur in any "
            "effect (nor is it found"
        ),
    }
    for text, message in bad.items():
        with pytest.raises(FormatError) as exc:
            parse_kb(text, "x.kb")
        assert str(exc.value).startswith(f"x.kb:{message}"), str(exc.value)


def test_too_many_ways_to_find_values_is_a_named_error(tmp_path: Path, monkeypatch):
    from neuroceril.inference import infer

    imp = _lamps(tmp_path)
    monkeypatch.setattr(infer, "MAX_GROUNDED", 2)
    with pytest.raises(
        FormatError,
        match=r"schema 'dim' finds \?y among 3 objects: 3 ways that the constraints leave; "
        "at most 2",
    ):
        infer.explain(imp.demo, imp.kb, "emulated")


def test_an_initial_network_with_parameters_leaves_root_arguments_open(tmp_path: Path):
    text = PROBLEM.read_text().replace(":parameters ()", ":parameters (?x - truck)")
    text = text.replace("(task0 (prepare t1))", "(task0 (prepare ?x))")
    problem = tmp_path / "p.hddl"
    problem.write_text(text)
    # the plan's decomposition instantiates it; without one the truth keeps it open
    assert _import(problem=problem).truth["root_tasks"][0] == "prepare(t1)"
    lines = PLAN.read_text().splitlines()
    cut = next(i for i, ln in enumerate(lines) if ln.startswith("root"))
    plan = tmp_path / "plan.txt"
    plan.write_text("\n".join(lines[:cut] + ["<=="]) + "\n")
    assert _import(problem=problem, plan=plan).truth["root_tasks"][0] == "prepare(?x)"


def test_sizes_from_a_run_add_what_it_learned_to_the_rule(tmp_path: Path):
    # The rule's per-action counts are the battery's; an IPC KB that tests many more
    # hypotheses an action outgrows them, and the network is sized from its run instead
    from neuroceril.formats.reader import read_all
    from neuroceril.inference import infer

    imp = _lamps(tmp_path)
    demo, kb = imp.demo, imp.kb
    cands = infer.find_candidates(demo.objects, demo.actions)
    program = read_all(infer.program_source(kb, 2, candidates=cands), "x", max_depth=None)
    rule = infer.sizes_for(program, 2, infer.demo_facts(demo), inputs=infer.demo_inputs(demo))
    same = infer.measured_sizes(demo, kb, {})
    more = infer.measured_sizes(demo, kb, {"attractors": 5000, "namespaces": 5000})
    assert (same.mem, same.ns) == (rule.mem, rule.ns)
    assert more.mem > rule.mem and more.ns > rule.ns
