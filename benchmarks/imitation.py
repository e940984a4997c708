#!/usr/bin/env python3
"""Imitation on changed worlds: plan.py and the machine against GTPyhop, judged by the World
simulator (issue #36).

Every battery demo and every ``demos/beyond/`` demo, each in ``--per-demo`` worlds of
:mod:`neuroceril.robot.variations` (the demonstrated world and changed ones: objects
moved, distractors, the goal partly achieved, an object already held, a needed object
missing, the drawer or a switch in the other state, an arm busy, two changes at once),
all drawn from ``--seed``. On each, :func:`neuroceril.robot.plan.plan` and the GTPyhop
translation of the KB (:mod:`neuroceril.robot.htn`) plan the demonstration's intentions;
both plans run in the World simulator against the demonstration's goal
(``world.goal_of``). The verdicts are counts: worlds by outcome (both plan, only ours --
two-handed or serial --, only GTPyhop, neither, GTPyhop stopped at its node budget), the
worlds where plan.py's plan misses the goal, plan lengths against GTPyhop's, and
GTPyhop's planning count (method and action calls). plan.py reports no count of its own.

The machine's planner (:func:`neuroceril.robot.machine_plan.imitate`: one machine
explains the demonstration, fixed order, paper accounting, then plans on the same
machine) runs on every world too, and its first plan is judged the same way: executed
in the World simulator from the world, unmet goals a miss. Its verdicts: worlds it
reaches the goal in, its named no-plan errors, its misses, the worlds where GTPyhop
plans and it does not (counted apart where its explanation holds, at its top level,
primitives that the demonstration's explanation covers by intentions: the fixed order
explains interleaved demonstrations so, and the machine plans what it explained), plan
lengths against GTPyhop's, and its planning counts (timesteps, attractors) with and
without a plan.

    python3 benchmarks/imitation.py [--seed 0] [--per-demo 16] [--quick] [--out DIR]

Writes OUT/imitation.md and OUT/imitation.png.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from neuroceril.formats.reader import SList, Symbol, read_all  # noqa: E402
from neuroceril.robot.htn import MAX_NODES, OUTCOMES, Comparison, compare  # noqa: E402
from neuroceril.robot.machine_plan import NODES_PER_INTENTION, imitate  # noqa: E402
from neuroceril.robot.primitives import PRIMITIVES, Rejected  # noqa: E402
from neuroceril.robot.variations import (  # noqa: E402
    KINDS,
    PER_DEMO,
    ChangedWorld,
    DemoCase,
    all_variations,
)
from neuroceril.robot.world import simulate, unmet_goals  # noqa: E402
from neuroceril.vm.machine import MachineError  # noqa: E402

NAME = "imitation"


#: what the machine's planner did on a world, as the simulator judges its first plan
REACHED, NO_PLAN, MISS = "reached", "no plan", "miss"


@dataclass
class MachineRun:
    """The machine's planner on one world: ``status`` (:data:`REACHED`: its plan reaches
    the goal in the simulator; :data:`NO_PLAN`: it named the intention that has none;
    :data:`MISS`: a plan the simulator refuses or that ends short of the goal, or any
    other stop), its first plan, its error, the unmet goals, the planning and inference
    counts, the replans (0 without faults) and whether its explanation's top level holds
    primitives that the demonstration's explanation covers by intentions (``bare``,
    :func:`bare_top_level`)."""

    status: str
    steps: list[tuple[str, tuple[Any, ...]]]
    error: str | None
    unmet: list[str]
    planning: dict[str, int]
    inference: dict[str, int]
    replans: int
    bare: bool


def _unmet(world: Any, steps: list[tuple[str, tuple[Any, ...]]], goal: Any) -> list[str]:
    """Run `steps` from `world` in the World simulator; return the unmet goals (a refused
    step is the only line), as plan.py's plans are judged."""
    try:
        end = simulate(world, steps)
    except Rejected as r:
        return [f"refused: {r}"]
    return unmet_goals(end, goal)


def bare_top_level(explanation: str, trees: list[Any]) -> bool:
    """Whether the machine's explanation (``<explanation> record ... <end>``) holds more
    primitives of a kind at its top level than the demonstration's explanation `trees`
    do (a press of a switch can be an intention's whole): actions that the interleaved
    explanation covers by intentions and the fixed order left uncovered."""
    forms = read_all(explanation) if explanation.strip() else []
    machine = Counter(
        f[0].name
        for f in forms
        if isinstance(f, (list, SList))
        and len(f) > 0
        and isinstance(f[0], Symbol)
        and f[0].name in PRIMITIVES
    )
    written = Counter(t.type for t in trees if t.type in PRIMITIVES)
    return any(n > written.get(p, 0) for p, n in machine.items())


def run_machine(case: DemoCase, cw: ChangedWorld, goal: Any, order: str = "fixed") -> MachineRun:
    """Explain `case`'s demonstration in `order` and plan for `cw`'s world on the machine
    (emulated, no faults); judge the first plan in the World simulator."""
    zero = {"timesteps": 0, "attractors": 0}
    try:
        out = imitate(case.demo, case.kb, cw.world, goal=goal, order=order)
    except MachineError as e:  # a stop of the machine is no plan it can name: a miss
        return MachineRun(MISS, [], f"the machine stopped: {e}", [str(e)], zero, zero, 0, False)
    steps = [(s.primitive, tuple(s.args)) for s in out.first_plan]
    unmet: list[str] = []
    if out.error is None:
        unmet = _unmet(cw.world, steps, goal)
        status = REACHED if not unmet else MISS
    elif out.error.startswith("no plan for "):
        status = NO_PLAN
    else:
        status, unmet = MISS, [out.error]
    return MachineRun(
        status,
        steps,
        out.error,
        unmet,
        dict(out.counts.get("planning") or zero),
        dict(out.counts.get("inference") or zero),
        len(out.replans),
        bare_top_level(out.explanation, case.trees()),
    )


@dataclass
class Row:
    """One world's result: the world (demo, kind, label), the comparison of plan.py with
    GTPyhop, and the machine's planner."""

    world: ChangedWorld
    cmp: Comparison
    machine: MachineRun
    # the same world planned again from the interleaved explanation, where the fixed
    # order's leaves bare primitives on top (None: not run)
    interleaved: MachineRun | None = None

    @property
    def reference_plans(self) -> bool:
        """GTPyhop returned a plan (every one reaches the goal: see its own table)."""
        return self.cmp.reference.steps is not None

    @property
    def disagrees(self) -> bool:
        """GTPyhop plans and the machine has no plan or misses."""
        return self.reference_plans and self.machine.status != REACHED

    @property
    def known_limit(self) -> bool:
        """A disagreement where the machine's explanation leaves bare primitives on top."""
        return self.disagrees and self.machine.bare


def run(
    cases: list[tuple[DemoCase, list[ChangedWorld]]],
    max_nodes: int,
    bar: Any,
    interleaved: int | None = None,
) -> list[Row]:
    """Take the demonstrations with their worlds, GTPyhop's node budget, a progress bar
    and how many of a known-limit demonstration's worlds to plan again from the
    interleaved explanation (None: all); return every world's Row (GTPyhop, plan.py and
    the machine on each)."""
    rows = []
    for case, worlds in cases:
        trees, kb, goal = case.trees(), case.kb, case.goal()
        for cw in worlds:
            cmp = compare(trees, kb, cw.world, goal, max_nodes=max_nodes)
            row = Row(cw, cmp, run_machine(case, cw, goal))
            if row.machine.bare and (interleaved is None or cw.index < interleaved):
                row.interleaved = run_machine(case, cw, goal, "interleaved")
            rows.append(row)
            bar.update(1)
    return rows


# ---------------------------------------------------------------------------- tables

SHORT = {
    "both": "both",
    "only ours, two-handed": "only ours (2 hands)",
    "only ours, serial": "only ours (serial)",
    "only GTPyhop": "only GTPyhop",
    "neither": "neither",
    "GTPyhop undecided": "GTPyhop undecided",
}


def _outcome_rows(rows: list[Row], key: Any, keys: list[str]) -> list[list[Any]]:
    out = []
    for k in keys:
        sel = [r for r in rows if key(r) == k]
        if not sel:
            continue
        c = Counter(r.cmp.outcome for r in sel)
        misses = sum(1 for r in sel if r.cmp.ours_unmet)
        out.append([k, len(sel), *(c.get(o, 0) for o in OUTCOMES), misses])
    c = Counter(r.cmp.outcome for r in rows)
    out.append(
        [
            "**all**",
            len(rows),
            *(c.get(o, 0) for o in OUTCOMES),
            sum(1 for r in rows if r.cmp.ours_unmet),
        ]
    )
    return out


def _idle_pairs(steps: list[tuple[str, tuple[Any, ...]]]) -> int:
    """How many grasps a plan releases at once, the gripper doing nothing in between (a
    sub-intention redone whose object is already in place: the world is as before)."""
    return sum(
        1
        for (p, a), (q, b) in zip(steps, steps[1:])
        if p == "move_arm_and_grasp" and q == "release" and a[0] == b[0]
    )


def _lengths(rows: list[Row]) -> dict[str, Any]:
    both = [r for r in rows if r.cmp.outcome == "both"]
    ours = [len(r.cmp.ours or []) for r in both]
    ref = [len(r.cmp.reference.steps or []) for r in both]
    shorter = [r for r, a, b in zip(both, ours, ref) if a < b]
    return {
        "n": len(both),
        "equal": sum(a == b for a, b in zip(ours, ref)),
        "ours shorter": len(shorter),
        # the difference is exactly GTPyhop's idle grasp-release pairs
        "idle explains": sum(
            1
            for r in shorter
            if len(r.cmp.reference.steps or []) - 2 * _idle_pairs(r.cmp.reference.steps or [])
            == len(r.cmp.ours or [])
        ),
        "GTPyhop shorter": sum(a > b for a, b in zip(ours, ref)),
        "ours": ours,
        "ref": ref,
    }


def _markdown(rows: list[Row], settings: dict[str, Any]) -> list[str]:
    head = ["", "worlds", *(SHORT[o] for o in OUTCOMES), "ours misses the goal"]
    demos = list(dict.fromkeys(r.world.demo for r in rows))
    lines = [
        "## Worlds by outcome",
        "",
        "GTPyhop plans each intention whole, one after another (in any order); where only "
        "a two-handed plan exists it has none, and the World simulator judges plan.py's. "
        "*ours misses the goal*: plan.py returned a plan that the simulator refuses or "
        "that ends short of the demonstration's goal.",
        "",
        "### By kind of change",
        "",
        *common.table(
            ["kind", *head[1:]],
            _outcome_rows(rows, lambda r: r.world.kind, ["original", *KINDS]),
        ),
        "",
        "### By demonstration",
        "",
        *common.table(["demo", *head[1:]], _outcome_rows(rows, lambda r: r.world.demo, demos)),
        "",
    ]
    ln = _lengths(rows)
    lines += [
        "## Plan lengths where both plan",
        "",
        *common.table(
            [
                "worlds",
                "equal",
                "ours shorter",
                "of which GTPyhop's idle grasp-release pairs",
                "GTPyhop shorter",
                "ours (mean)",
                "GTPyhop (mean)",
            ],
            [
                [
                    ln["n"],
                    ln["equal"],
                    ln["ours shorter"],
                    ln["idle explains"],
                    ln["GTPyhop shorter"],
                    f"{statistics.mean(ln['ours']):.2f}" if ln["ours"] else None,
                    f"{statistics.mean(ln['ref']):.2f}" if ln["ref"] else None,
                ]
            ],
        ),
        "",
        "## GTPyhop's planning count",
        "",
        "Nodes: the method and action calls of every `find_plan` a world took (the "
        "suffixes of the intentions tried, shortest first, then all of them); the budget "
        f"is {settings['max_nodes']:,} nodes a search.",
        "",
    ]
    count_rows = []
    for o in OUTCOMES:
        sel = [r.cmp.reference.nodes for r in rows if r.cmp.outcome == o]
        if sel:
            count_rows.append([SHORT[o], len(sel), int(statistics.median(sel)), max(sel), sum(sel)])
    lines += [
        *common.table(["outcome", "worlds", "median nodes", "max nodes", "total"], count_rows),
        "",
    ]
    lines += ["## Disagreements", ""]
    bad = [r for r in rows if r.cmp.disagreement]
    if not bad:
        lines += ["None.", ""]
    else:
        lines += [
            *common.table(
                ["world", "change", "outcome", "what"],
                [
                    [f"`{r.world.name}`", r.world.label, SHORT[r.cmp.outcome], r.cmp.disagreement]
                    for r in bad
                ],
                "llll",
            ),
            "",
        ]
        for r in bad:
            if r.cmp.ours:
                shown = ", ".join(
                    f"{p}({', '.join(str(a) for a in args)})" for p, args in r.cmp.ours
                )
                lines += [f"* `{r.world.name}` ({r.world.label}): plan.py's plan: {shown}"]
        lines += [""]
    wrong = [r for r in rows if r.cmp.reference_unmet]
    lines += [
        "## GTPyhop's own plans in the simulator",
        "",
        f"{sum(1 for r in rows if r.cmp.reference.steps is not None)} plans, "
        f"{len(wrong)} of them refused or short of the goal"
        + (": " + ", ".join(f"`{r.world.name}`" for r in wrong) if wrong else "")
        + ".",
        "",
    ]
    return lines


# ------------------------------------------------------------- the machine's planner


def _machine_rows(rows: list[Row], key: Any, keys: list[str], demo: bool) -> list[list[Any]]:
    def cells(sel: list[Row]) -> list[Any]:
        c = Counter(r.machine.status for r in sel)
        return [
            len(sel),
            c.get(REACHED, 0),
            c.get(NO_PLAN, 0),
            c.get(MISS, 0),
            sum(r.disagrees for r in sel),
            sum(r.known_limit for r in sel),
            sum(1 for r in sel if r.machine.status == REACHED and not r.reference_plans),
        ]

    out = []
    for k in keys:
        sel = [r for r in rows if key(r) == k]
        if sel:
            extra = [any(r.machine.bare for r in sel)] if demo else []
            out.append([k, *cells(sel), *extra])
    out.append(["**all**", *cells(rows), *([None] if demo else [])])
    return out


def _machine_lengths(rows: list[Row]) -> dict[str, Any]:
    both = [r for r in rows if r.reference_plans and r.machine.status == REACHED]
    ours = [len(r.machine.steps) for r in both]
    ref = [len(r.cmp.reference.steps or []) for r in both]
    shorter = [r for r, a, b in zip(both, ours, ref) if a < b]
    return {
        "n": len(both),
        "equal": sum(a == b for a, b in zip(ours, ref)),
        "machine shorter": len(shorter),
        "idle explains": sum(
            1
            for r in shorter
            if len(r.cmp.reference.steps or []) - 2 * _idle_pairs(r.cmp.reference.steps or [])
            == len(r.machine.steps)
        ),
        "GTPyhop shorter": sum(a > b for a, b in zip(ours, ref)),
        # plan.py prefers the demonstrated choices too: the same commands are expected
        "same as plan.py": sum(1 for r in both if r.cmp.ours == r.machine.steps),
        "machine": ours,
        "ref": ref,
    }


def _median_max(values: list[int]) -> tuple[int | None, int | None]:
    return (int(statistics.median(values)), max(values)) if values else (None, None)


def _machine_counts(rows: list[Row]) -> dict[str, Any]:
    """The machine's planning counts by status, timesteps per command where a plan has
    commands, and the no-plan median over the with-plan median."""
    by: dict[str, dict[str, list[int]]] = {}
    for st in (REACHED, NO_PLAN, MISS):
        sel = [r.machine for r in rows if r.machine.status == st]
        by[st] = {k: [m.planning.get(k, 0) for m in sel] for k in ("timesteps", "attractors")}
    per = [
        r.machine.planning.get("timesteps", 0) / len(r.machine.steps)
        for r in rows
        if r.machine.status == REACHED and r.machine.steps
    ]
    with_plan = by[REACHED]["timesteps"]
    none = [
        r.machine.planning.get("timesteps", 0)
        for r in rows
        if r.machine.status == NO_PLAN and r.cmp.outcome == "neither"
    ]

    def ratio(without: list[int]) -> float | None:
        if with_plan and without and statistics.median(with_plan) > 0:
            return statistics.median(without) / statistics.median(with_plan)
        return None

    return {
        "by": by,
        "per_command": per,
        "ratio": ratio(by[NO_PLAN]["timesteps"]),
        # only the worlds where GTPyhop and plan.py find no plan either
        "ratio_none": ratio(none),
    }


def _length(steps: list[Any] | None) -> int | str:
    """A plan's length in commands, or "none" when there is no plan."""
    return "none" if steps is None else len(steps)


def _ratio(a: dict[str, int], b: dict[str, int]) -> str | None:
    """a's timesteps over b's, two decimals (None when b has none)."""
    return f"{a.get('timesteps', 0) / b['timesteps']:.2f}" if b.get("timesteps") else None


def _interleaved_markdown(rows: list[Row]) -> list[str]:
    """The known limit's worlds planned again from the interleaved explanation."""
    again = [r for r in rows if r.interleaved is not None]
    if not again:
        return []

    def cells(sel: list[Row]) -> list[Any]:
        ms = [r.interleaved for r in sel if r.interleaved is not None]
        c = Counter(m.status for m in ms)
        return [
            len(ms),
            c.get(REACHED, 0),
            c.get(NO_PLAN, 0),
            c.get(MISS, 0),
            sum(1 for r, m in zip(sel, ms) if r.reference_plans and m.status != REACHED),
            sum(1 for r, m in zip(sel, ms) if r.cmp.ours_unmet == [] and m.status != REACHED),
            _median_max([m.inference.get("timesteps", 0) for m in ms])[0],
            _median_max([m.planning.get("timesteps", 0) for m in ms])[0],
        ]

    demos = list(dict.fromkeys(r.world.demo for r in again))
    body = [[d, *cells([r for r in again if r.world.demo == d])] for d in demos]
    body.append(["**all**", *cells(again)])
    stops = [r for r in again if r.interleaved is not None and r.interleaved.status == MISS]
    return [
        "#### The same worlds from the interleaved explanation",
        "",
        "The known limit's worlds planned again on a machine that explains the "
        'demonstration in the interleaved order (`imitate(..., order="interleaved")`) '
        "and plans from that cover in its memory; judged as above. *explaining*: the "
        "inference's timesteps (median), *planning*: the planning phase's.",
        "",
        *common.table(
            [
                "demo",
                "worlds",
                "machine reaches the goal",
                "machine: named no plan",
                "machine misses",
                "GTPyhop plans, machine not",
                "plan.py plans, machine not",
                "explaining (timesteps)",
                "planning (timesteps)",
            ],
            body,
        ),
        "",
        *(
            [
                f"Misses from the interleaved explanation ({len(stops)}): "
                + "; ".join(
                    f"`{r.world.name}`: {(r.interleaved.unmet or [r.interleaved.error])[0]}"
                    for r in stops[:3]
                    if r.interleaved is not None
                )
                + (f"; and {len(stops) - 3} more." if len(stops) > 3 else "."),
                "",
            ]
            if stops
            else []
        ),
    ]


def _machine_markdown(rows: list[Row]) -> list[str]:
    demos = list(dict.fromkeys(r.world.demo for r in rows))
    head = [
        "worlds",
        "machine reaches the goal",
        "machine: named no plan",
        "machine misses",
        "GTPyhop plans, machine not",
        "of which bare primitives on top",
        "machine plans, GTPyhop not",
    ]
    lines = [
        "## The machine's planner",
        "",
        "`neuroceril.robot.machine_plan.imitate` on every world (emulated backend, no "
        f"faults, {NODES_PER_INTENTION} agenda items an intention): one machine explains "
        "the demonstration (fixed order, paper accounting) and then plans on the same "
        "machine from the explanation in its memory. Its first plan is executed in the "
        "World simulator from the world, as plan.py's is. *named no plan*: the machine's "
        "error `no plan for INTENTION: WHY`; *misses*: a plan the simulator refuses or "
        "that ends short of the demonstration's goal, or any other stop of the machine; "
        "*GTPyhop plans, machine not*: the disagreements (every plan GTPyhop returns "
        "reaches the goal: see its own table below); *bare primitives on top*: of "
        "those, the worlds whose explanation on the fixed order holds at its top level "
        "primitives that the demonstration's explanation (its `.tree` file, or the "
        "baseline's cover) covers by intentions (the known limit below); *machine plans, "
        "GTPyhop not*: GTPyhop has no plan or stopped at its budget, and the simulator "
        "says the machine's plan reaches the goal.",
        "",
        "### By kind of change",
        "",
        *common.table(
            ["kind", *head],
            _machine_rows(rows, lambda r: r.world.kind, ["original", *KINDS], False),
        ),
        "",
        "### By demonstration",
        "",
        *common.table(
            ["demo", *head, "bare primitives on top"],
            _machine_rows(rows, lambda r: r.world.demo, demos, True),
        ),
        "",
    ]
    limit = [r for r in rows if r.known_limit]
    limit_demos = list(dict.fromkeys(r.world.demo for r in rows if r.machine.bare))
    only_plan_py = [
        r for r in rows if r.machine.bare and r.machine.status != REACHED and r.cmp.ours_unmet == []
    ]
    lines += [
        "### Known limit: interleaved demonstrations explained on the fixed order",
        "",
        f"{len(limit)} of the {sum(r.disagrees for r in rows)} disagreements are in "
        "demonstrations whose explanation on the fixed order holds bare primitives at "
        f"its top level ({', '.join(f'`{d}`' for d in limit_demos) or 'none'}). Where "
        "the actions of two intentions interleave (two hands at once, an unordered "
        "group), the fixed order covers what it can with intentions and leaves the rest "
        "as primitives; the machine plans the top-level records it finds in its memory, "
        "and with a bare primitive among them its named error names that primitive. "
        "The machine cannot plan these demonstrations until the interleaved explanation "
        "is in its memory (planned again from it below); reported here, not fixed. In the "
        "same demonstrations plan.py, "
        "which plans the interleaved explanation's trees, reaches the goal in "
        f"{len(only_plan_py)} "
        "worlds where the machine does not.",
        "",
    ]
    lines += _interleaved_markdown(rows)
    lines += [
        "### Other disagreements and misses",
        "",
        "The machine's misses, its disagreements with GTPyhop outside the known limit, "
        "and the worlds outside it where plan.py's plan reaches the goal and the "
        "machine has none (plan lengths in commands; *none*: no plan).",
        "",
    ]
    shown = [
        r
        for r in rows
        if r.machine.status == MISS
        or (r.disagrees and not r.known_limit)
        or (r.machine.status != REACHED and not r.machine.bare and r.cmp.ours_unmet == [])
    ]
    if not shown:
        lines += ["None.", ""]
    else:
        lines += [
            *common.table(
                ["world", "change", "machine", "GTPyhop's plan", "plan.py's plan", "what"],
                [
                    [
                        f"`{r.world.name}`",
                        r.world.label,
                        r.machine.status,
                        _length(r.cmp.reference.steps),
                        _length(r.cmp.ours if r.cmp.ours_unmet == [] else None),
                        "; ".join(r.machine.unmet[:3]) or r.machine.error or "",
                    ]
                    for r in shown
                ],
                "lllrrl",
            ),
            "",
        ]
    ln = _machine_lengths(rows)
    lines += [
        "### Plan lengths where both plan",
        "",
        *common.table(
            [
                "worlds",
                "equal",
                "machine shorter",
                "of which GTPyhop's idle grasp-release pairs",
                "GTPyhop shorter",
                "same commands as plan.py",
                "machine (mean)",
                "GTPyhop (mean)",
            ],
            [
                [
                    ln["n"],
                    ln["equal"],
                    ln["machine shorter"],
                    ln["idle explains"],
                    ln["GTPyhop shorter"],
                    ln["same as plan.py"],
                    f"{statistics.mean(ln['machine']):.2f}" if ln["machine"] else None,
                    f"{statistics.mean(ln['ref']):.2f}" if ln["ref"] else None,
                ]
            ],
        ),
        "",
    ]
    longer = [
        r
        for r in rows
        if r.reference_plans
        and r.machine.status == REACHED
        and len(r.machine.steps) > len(r.cmp.reference.steps or [])
    ]
    if longer:
        lines += [
            "Where GTPyhop's plan is shorter than the machine's (commands):",
            "",
            *common.table(
                ["world", "change", "machine", "GTPyhop", "plan.py"],
                [
                    [
                        f"`{r.world.name}`",
                        r.world.label,
                        len(r.machine.steps),
                        _length(r.cmp.reference.steps),
                        _length(r.cmp.ours if r.cmp.ours_unmet == [] else None),
                    ]
                    for r in longer
                ],
                "llrrr",
            ),
            "",
        ]
    cs = _machine_counts(rows)
    count_rows = []
    for st, label in ((REACHED, "with a plan"), (NO_PLAN, "named no plan"), (MISS, "misses")):
        ts, at = cs["by"][st]["timesteps"], cs["by"][st]["attractors"]
        if ts:
            count_rows.append([label, len(ts), *_median_max(ts), *_median_max(at)])
    # the no-plan worlds split: none of the three planners plans (no plan exists as far
    # as the references know), and the known limit's (the other planners plan)
    for label, keep in (
        ("named no plan, no planner plans", lambda r: r.cmp.outcome == "neither"),
        ("named no plan, the known limit", lambda r: r.machine.bare and r.cmp.outcome != "neither"),
    ):
        sel = [r.machine.planning for r in rows if r.machine.status == NO_PLAN and keep(r)]
        if sel:
            ts = [c.get("timesteps", 0) for c in sel]
            at = [c.get("attractors", 0) for c in sel]
            count_rows.append([f"- {label}", len(sel), *_median_max(ts), *_median_max(at)])
    per = cs["per_command"]
    lines += [
        "### The machine's planning counts",
        "",
        "The planning phase only (the world written in, the plan printed), paper "
        "accounting; the explanation before it and the watching after each command are "
        "counted apart.",
        "",
        *common.table(
            [
                "worlds",
                "n",
                "median timesteps",
                "max timesteps",
                "median attractors",
                "max attractors",
            ],
            count_rows,
        ),
        "",
        "Planning timesteps per command (worlds with a plan of at least one command): "
        + (
            f"median {statistics.median(per):,.0f}, from {min(per):,.0f} to "
            f"{max(per):,.0f} over {len(per)} worlds."
            if per
            else "none."
        ),
        "",
        "A world with no plan against a world with one (median planning timesteps): "
        + (
            f"{cs['ratio']:.2f}x ({'within' if cs['ratio'] <= 10 else 'NOT within'} the "
            "issue's 10x)"
            if cs["ratio"] is not None
            else "not measured (no world of one of the two)"
        )
        + (
            f"; {cs['ratio_none']:.2f}x for the worlds where no planner plans."
            if cs["ratio_none"] is not None
            else "."
        ),
        "",
        # no fault is injected: a replan means the machine's predicted world and the
        # simulator's differ
        "Replans with no fault injected (the machine's prediction and the simulator "
        f"differ): {sum(1 for r in rows if r.machine.replans)} worlds.",
        "",
    ]
    own = [r for r in rows if r.world.kind == "original"]
    lines += [
        "### Explaining and planning the demonstrated world",
        "",
        *common.table(
            [
                "demo",
                "explaining (timesteps)",
                "planning (timesteps)",
                "planning / explaining",
                "commands",
                "machine",
            ],
            [
                [
                    r.world.demo,
                    r.machine.inference.get("timesteps", 0),
                    r.machine.planning.get("timesteps", 0),
                    _ratio(r.machine.planning, r.machine.inference),
                    len(r.machine.steps),
                    r.machine.status,
                ]
                for r in own
            ],
        ),
        "",
    ]
    return lines


def _figure(rows: list[Row]) -> Any:
    fig, (ax, ax2, ax3) = common.figure(18, 4.6, 1, 3)
    kinds = [k for k in ["original", *KINDS] if any(r.world.kind == k for r in rows)]
    bottom = [0] * len(kinds)
    colours = ["#4c72b0", "#8172b2", "#ccb974", "#c44e52", "#8c8c8c", "#dd8452"]
    for o, colour in zip(OUTCOMES, colours):
        vals = [sum(1 for r in rows if r.world.kind == k and r.cmp.outcome == o) for k in kinds]
        ax.bar(kinds, vals, bottom=bottom, label=SHORT[o], color=colour)
        bottom = [b + v for b, v in zip(bottom, vals)]
    for x, k in enumerate(kinds):
        misses = sum(1 for r in rows if r.world.kind == k and r.cmp.ours_unmet)
        if misses:
            ax.annotate(
                f"plan.py misses\nthe goal: {misses}",
                (x, bottom[x]),
                textcoords="offset points",
                xytext=(0, 4),
                ha="center",
                fontsize=7,
                color="#c44e52",
            )
    ax.set_ylim(0, 1.2 * max(bottom))
    ax.set_ylabel("worlds")
    ax.set_title(f"{len(rows)} worlds by kind of change and outcome")
    ax.tick_params(axis="x", rotation=30)
    ax.legend(fontsize=8)
    ln = _lengths(rows)
    pairs = Counter(zip(ln["ref"], ln["ours"]))
    if pairs:
        xs, ys, ss = zip(*[(x, y, n) for (x, y), n in pairs.items()])
        ax2.scatter(xs, ys, s=[12 + 10 * n for n in ss], alpha=0.6, color="#4c72b0")
        top = max(max(xs), max(ys)) + 1
        ax2.plot([0, top], [0, top], color="#8c8c8c", lw=0.8, ls="--")
    ax2.set_xlabel("GTPyhop's plan (steps)")
    ax2.set_ylabel("plan.py's plan (steps)")
    ax2.set_title("plan lengths where both plan (area: worlds)")
    # the machine's planning cost against the commands it planned; no plan at 0 commands
    for st, colour, marker in (
        (REACHED, "#4c72b0", "o"),
        (NO_PLAN, "#dd8452", "x"),
        (MISS, "#c44e52", "s"),
    ):
        sel = [r.machine for r in rows if r.machine.status == st]
        if sel:
            ax3.scatter(
                [len(m.steps) for m in sel],
                [m.planning.get("timesteps", 0) for m in sel],
                s=14,
                alpha=0.6,
                color=colour,
                marker=marker,
                label={REACHED: "reaches the goal", NO_PLAN: "named no plan", MISS: "misses"}[st],
            )
    ax3.set_xlabel("commands the machine planned")
    ax3.set_ylabel("planning timesteps (paper accounting)")
    ax3.set_title("the machine's planner: cost per world")
    ax3.legend(fontsize=8)
    return fig


def _summary(rows: list[Row], took: float) -> str:
    c = Counter(r.cmp.outcome for r in rows)
    misses = [r for r in rows if r.cmp.ours_unmet]
    only_ref = c.get("only GTPyhop", 0)
    serial = c.get("only ours, serial", 0)
    ln = _lengths(rows)
    text = (
        f"**What it shows.** Of {len(rows)} worlds, both planners plan {c.get('both', 0)} and "
        f"neither plans {c.get('neither', 0)} (plan.py raising its named `PlanError` in "
        f"{sum(1 for r in rows if r.cmp.outcome == 'neither' and r.cmp.error is not None)}); "
        f"plan.py alone plans {c.get('only ours, two-handed', 0)} with two hands "
        f"(interleaved intentions, which GTPyhop's serial refinement cannot give) and "
        f"{serial} serially; GTPyhop alone plans {only_ref}; GTPyhop stops at its budget in "
        f"{c.get('GTPyhop undecided', 0)}. Every plan GTPyhop returns reaches the goal in "
        f"the simulator "
        f"({'true' if not any(r.cmp.reference_unmet for r in rows) else 'NOT true'}), so "
        f"the translation holds. Where both plan, the lengths agree in {ln['equal']} of "
        f"{ln['n']} worlds; plan.py is shorter in {ln['ours shorter']}, in "
        f"{ln['idle explains']} of them by exactly GTPyhop's idle grasp-release pairs (plan.py "
        "skips a demonstrated sub-intention whose object is already in place; GTPyhop, "
        "which reads no sub-intention of the demonstration, redoes it: the grasp and the "
        f"release are steps, the move in place is none), and GTPyhop is shorter in "
        f"{ln['GTPyhop shorter']}. "
    )
    if misses:
        text += (
            f"plan.py returns a plan that misses the goal in {len(misses)} world(s) "
            f"({', '.join(f'`{r.world.name}`' for r in misses)}: "
            f"{misses[0].world.label}; issue #39): the plan is not checked against the goal "
            "before it is returned. "
        )
    text += (
        f"The run took {took:,.0f} s (all three planners; a wall time, context only). "
        "**What is weak.** GTPyhop is an oracle for serial plans only; the "
        "two-handed ones are judged by the simulator alone. A world is changed one or two "
        "ways at a time, from a random stream per demonstration; its kinds are not "
        "weighted by how likely a robot meets them. GTPyhop's search is exhaustive up to "
        "its budget: a world it leaves undecided is neither evidence for nor against plan.py."
    )
    return text + "\n\n" + _machine_summary(rows)


def _machine_summary(rows: list[Row]) -> str:
    c = Counter(r.machine.status for r in rows)
    dis = [r for r in rows if r.disagrees]
    limit = [r for r in dis if r.known_limit]
    ln, cs = _machine_lengths(rows), _machine_counts(rows)
    by = cs["by"]
    med = {st: _median_max(by[st]["timesteps"])[0] for st in (REACHED, NO_PLAN)}
    text = (
        f"**The machine's planner.** Of {len(rows)} worlds, the machine's plan reaches "
        f"the goal in the simulator in {c.get(REACHED, 0)}, it names the intention with "
        f"no plan in {c.get(NO_PLAN, 0)}, and it misses in {c.get(MISS, 0)}"
        + (" (no plan it returns is refused or short of the goal)" if not c.get(MISS) else "")
        + f". GTPyhop plans and the machine does not in {len(dis)} worlds: {len(limit)} of "
        "them in demonstrations whose fixed-order explanation holds bare primitives on "
        f"top (the known limit), {len(dis) - len(limit)} otherwise. Where both plan, the "
        f"lengths agree in {ln['equal']} of {ln['n']} worlds (the machine shorter in "
        f"{ln['machine shorter']}, {ln['idle explains']} of them by GTPyhop's idle "
        f"grasp-release pairs; GTPyhop shorter in {ln['GTPyhop shorter']}), and the "
        f"machine's commands are plan.py's in {ln['same as plan.py']}. "
    )
    if med[REACHED] is not None:
        text += f"Planning takes a median {med[REACHED]:,} timesteps with a plan"
        if med[NO_PLAN] is not None and cs["ratio"] is not None:
            text += (
                f" and {med[NO_PLAN]:,} without one, {cs['ratio']:.2f}x "
                f"({'within' if cs['ratio'] <= 10 else 'NOT within'} the issue's 10x)"
            )
        per = cs["per_command"]
        if per:
            text += (
                f"; {statistics.median(per):,.0f} timesteps a command (median, "
                f"{min(per):,.0f} to {max(per):,.0f})"
            )
        text += ". "
    again = [r.interleaved for r in rows if r.interleaved is not None]
    if again:
        ca = Counter(m.status for m in again)
        text += (
            f"Planned again from the interleaved explanation, {len(again)} worlds of the "
            f"known limit's demonstrations: the machine reaches the goal in "
            f"{ca.get(REACHED, 0)}, names no plan in {ca.get(NO_PLAN, 0)} and misses in "
            f"{ca.get(MISS, 0)}. "
        )
    text += (
        "**What is weak.** The machine runs emulated only here (the check backend agrees "
        "with it step by step elsewhere); no faults are injected, so the watching and "
        "replanning are not exercised by this table; the disagreements of the known limit "
        "say nothing for or against the planner itself, only that its input is the "
        "fixed-order explanation."
    )
    return text


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = common.parser(__doc__, NAME, quick="4 worlds a demo (80 worlds, a few minutes)")
    p.add_argument("--seed", type=int, default=0, help="the worlds' seed (default 0)")
    p.add_argument(
        "--per-demo",
        type=int,
        default=PER_DEMO,
        help=f"worlds per demonstration, the demonstrated one included (default {PER_DEMO})",
    )
    p.add_argument(
        "--max-nodes",
        type=int,
        default=MAX_NODES,
        help=f"GTPyhop's budget, nodes a search (default {MAX_NODES:,})",
    )
    p.add_argument(
        "--interleaved",
        type=int,
        default=None,
        help="how many worlds of each demonstration whose fixed-order explanation leaves "
        "bare primitives on top to plan again from the interleaved explanation (default "
        "all; --quick: 1; 0: none)",
    )
    args = p.parse_args(argv)
    per_demo = 4 if args.quick else args.per_demo
    interleaved = 1 if args.quick and args.interleaved is None else args.interleaved
    if interleaved is not None and interleaved < 0:
        p.error("--interleaved must not be negative")
    if per_demo < 1 or args.max_nodes < 1:
        p.error("--per-demo and --max-nodes must be positive")
    settings = {"seed": args.seed, "per_demo": per_demo, "max_nodes": args.max_nodes}
    report = common.Report(
        NAME,
        "Imitation on changed worlds: plan.py and the machine against GTPyhop",
        argv,
        settings=f"seed {args.seed}; {per_demo} worlds a demonstration; GTPyhop budget "
        f"{args.max_nodes:,} nodes a search; the machine's planner emulated, "
        f"{NODES_PER_INTENTION} agenda items an intention; the known limit's worlds "
        + ("all" if interleaved is None else f"{interleaved} a demonstration")
        + " planned again from the interleaved explanation"
        + (" (--quick)" if args.quick else "")
        + ".",
    )
    t0 = time.time()
    cases = all_variations(args.seed, per_demo)
    total = sum(len(ws) for _, ws in cases)
    with common.progress(total=total, desc="imitation", unit="world") as bar:
        rows = run(cases, args.max_nodes, bar, interleaved)
    path = report.write(
        args.out,
        _markdown(rows, settings) + _machine_markdown(rows),
        _summary(rows, time.time() - t0),
        _figure(rows),
    )
    print(path.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
