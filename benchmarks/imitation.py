#!/usr/bin/env python3
"""Imitation on changed worlds: plan.py against GTPyhop, judged by the World simulator (issue #36).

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
from neuroceril.robot.htn import MAX_NODES, OUTCOMES, Comparison, compare  # noqa: E402
from neuroceril.robot.variations import (  # noqa: E402
    KINDS,
    PER_DEMO,
    ChangedWorld,
    DemoCase,
    all_variations,
)

NAME = "imitation"


@dataclass
class Row:
    """One world's result: the world (demo, kind, label) and the comparison."""

    world: ChangedWorld
    cmp: Comparison


def run(cases: list[tuple[DemoCase, list[ChangedWorld]]], max_nodes: int, bar: Any) -> list[Row]:
    """Take the demonstrations with their worlds, GTPyhop's node budget and a progress
    bar; return every world's Row."""
    rows = []
    for case, worlds in cases:
        trees, kb, goal = case.trees(), case.kb, case.goal()
        for cw in worlds:
            rows.append(Row(cw, compare(trees, kb, cw.world, goal, max_nodes=max_nodes)))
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


def _figure(rows: list[Row]) -> Any:
    fig, (ax, ax2) = common.figure(13, 4.6, 1, 2)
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
        f"The run took {took:,.0f} s (both planners; a wall time, context only). "
        "**What is weak.** GTPyhop is an oracle for serial plans only; the "
        "two-handed ones are judged by the simulator alone. A world is changed one or two "
        "ways at a time, from a random stream per demonstration; its kinds are not "
        "weighted by how likely a robot meets them. GTPyhop's search is exhaustive up to "
        "its budget: a world it leaves undecided is neither evidence for nor against plan.py."
    )
    return text


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = common.parser(__doc__, NAME, quick="4 worlds a demo (80 worlds, about a minute)")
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
    args = p.parse_args(argv)
    per_demo = 4 if args.quick else args.per_demo
    if per_demo < 1 or args.max_nodes < 1:
        p.error("--per-demo and --max-nodes must be positive")
    settings = {"seed": args.seed, "per_demo": per_demo, "max_nodes": args.max_nodes}
    report = common.Report(
        NAME,
        "Imitation on changed worlds: plan.py against GTPyhop",
        argv,
        settings=f"seed {args.seed}; {per_demo} worlds a demonstration; GTPyhop budget "
        f"{args.max_nodes:,} nodes a search" + (" (--quick)" if args.quick else "") + ".",
    )
    t0 = time.time()
    cases = all_variations(args.seed, per_demo)
    total = sum(len(ws) for _, ws in cases)
    with common.progress(total=total, desc="imitation", unit="world") as bar:
        rows = run(cases, args.max_nodes, bar)
    path = report.write(
        args.out, _markdown(rows, settings), _summary(rows, time.time() - t0), _figure(rows)
    )
    print(path.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
