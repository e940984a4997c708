#!/usr/bin/env python3
"""The exhaustive baseline in the fixed and the interleaved order (issue #13).

Three parts; the verdicts are counts (minimum cost, forests, records, states searched),
and each case's CPU time (the median of `--repeats` runs) stands beside them with the
machine's load average, as context:

* **battery**: the 11 Table 1 demos with ``kb/il.kb``, fixed order against the
  interleaved order at windows 1, 2, 3, 12 and 50: minimum cost, number of minimum
  forests, whether the minimum forests are the fixed order's, records, forests of any
  cost, sets of covered actions searched, CPU time.
* **hands**: k grippers (k = 1..4) discarding cartridges round robin (every gripper
  grasps, then every gripper moves, then every one releases), 24 to 192 actions: the
  interleaving degree of the minimum forest is k; CPU time, records and states per
  action against the fixed order on the same demonstration (k = 1 only: with k >= 2
  the fixed order explains nothing above the actions).
* **worst**: a KB whose schemas have no parameters, ``X = A B`` and ``Z = X X``, on
  ``(A B)^n``: any A pairs with any later B within the window, so records and states
  grow exponentially until the window bounds them -- the baseline's limit.

    python3 benchmarks/baseline_orders.py [--repeats 3] [--quick] [--out DIR]

Writes OUT/baseline_orders.md and OUT/baseline_orders.png.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import Action, Change, Demo, load_demo  # noqa: E402
from neuroceril.formats.kb import KB, load_kb, parse_kb  # noqa: E402
from neuroceril.formats.paper import TABLE1  # noqa: E402
from neuroceril.inference.baseline import explain, interleaving_degree, node_to_tree  # noqa: E402

NAME = "baseline_orders"
WINDOWS = (1, 2, 3, 12, 50)
_load = common.load_average


def _timed(fn: Any, repeats: int) -> tuple[Any, float]:
    """Run fn `repeats` times (at least once); return its last result and the median CPU
    time (context beside the counts, not a verdict)."""
    times, out = [], None
    for _ in range(max(1, repeats)):
        t = time.process_time()
        out = fn()
        times.append(time.process_time() - t)
    return out, statistics.median(times)


def _key(cover: tuple[Any, ...]) -> frozenset[Any]:
    return frozenset((n.actions(), node_to_tree(n)) for n in cover)


def hands_demo(k: int, length: int) -> Demo:
    """k grippers discarding cartridges round robin; about `length` actions."""
    objs: dict[str, dict[str, Any]] = {f"g{h}": {"gripping": "none"} for h in range(k)}
    objs["discard-bin"] = {"identity": "Block"}
    acts: list[Action] = []
    c = 0
    while len(acts) < length:
        cs = [f"c{c + h}" for h in range(k)]
        c += k
        for name in cs:
            objs[name] = {"identity": "Cartridge"}
        acts += [
            Action("move_arm_and_grasp", (f"g{h}", cs[h]), [Change(f"g{h}", "gripping", cs[h])])
            for h in range(k)
        ]
        acts += [Action("move_grasped_object", (f"g{h}", "discard-bin", "true")) for h in range(k)]
        acts += [
            Action("release", (f"g{h}",), [Change(f"g{h}", "gripping", "none")]) for h in range(k)
        ]
    return Demo(f"hands{k}_{len(acts)}", f"{k} hands", objs, acts)


def battery(kb: KB, repeats: int, bar: Any) -> list[dict[str, Any]]:
    rows = []
    for row in TABLE1:
        demo = load_demo(demo_path(row.demo))
        fixed, t_fixed = _timed(lambda d=demo: explain(d, kb), repeats)
        mine = set(map(_key, fixed.covers))
        rec: dict[str, Any] = {
            "demo": row.demo,
            "act": len(demo.actions),
            "fixed_cost": fixed.min_cardinality,
            "fixed_min": fixed.min_covers,
            "fixed_records": len(fixed.chart),
            "fixed_forests": fixed.total_covers,
            "fixed_ms": 1000 * t_fixed,
        }
        for w in WINDOWS:
            r, t = _timed(
                lambda d=demo, w=w: explain(d, kb, order="interleaved", window=w), repeats
            )
            rec[f"W{w}_cost"] = r.min_cardinality
            rec[f"W{w}_min"] = r.min_covers
            rec[f"W{w}_same"] = set(map(_key, r.covers)) == mine
            rec[f"W{w}_records"] = len(r.chart)
            rec[f"W{w}_forests"] = r.total_covers
            rec[f"W{w}_states"] = len(r.forests.best)
            rec[f"W{w}_degree"] = max(interleaving_degree(c) for c in r.covers)
            rec[f"W{w}_ms"] = 1000 * t
        rec["load"] = _load()
        rows.append(rec)
        bar.update()
    return rows


def hands(kb: KB, repeats: int, lengths: list[int], bar: Any) -> list[dict[str, Any]]:
    rows = []
    for k in (1, 2, 3, 4):
        for n in lengths:
            demo = hands_demo(k, n)
            r, t = _timed(lambda d=demo: explain(d, kb, order="interleaved", max_covers=1), repeats)
            f, tf = _timed(lambda d=demo: explain(d, kb, max_covers=1), repeats)
            act = len(demo.actions)
            rows.append(
                {
                    "hands": k,
                    "act": act,
                    "cost": r.min_cardinality,
                    "fixed_cost": f.min_cardinality,
                    "min_forests": r.min_covers,
                    "degree": interleaving_degree(r.covers[0]),
                    "records_per_action": len(r.chart) / act,
                    "states_per_action": len(r.forests.best) / act,
                    "us_per_action": 1e6 * t / act,
                    "fixed_us_per_action": 1e6 * tf / act,
                    "load": _load(),
                }
            )
            bar.update()
    return rows


def worst(repeats: int, sizes: list[int], bar: Any) -> list[dict[str, Any]]:
    kb = parse_kb("(schema (X) (effect (A)) (effect (B))) (schema (Z) (effect (X)) (effect (X)))")
    rows = []
    for n in sizes:
        demo = Demo("ab", "ab", {}, [Action(c, ()) for c in "AB" * (n // 2)])
        r, t = _timed(lambda d=demo: explain(d, kb, order="interleaved", max_covers=1), repeats)
        rows.append(
            {
                "act": n,
                "cost": r.min_cardinality,
                "min_forests": r.min_covers,
                "forests": r.total_covers,
                "records": len(r.chart),
                "states": len(r.forests.best),
                "s": t,
                "load": _load(),
            }
        )
        bar.update()
    return rows


def _markdown(res: dict[str, Any]) -> list[str]:
    """The result's body: the battery, k hands and the worst case, each a table."""
    out = [f"CPU times: the median of {res['repeats']} run(s) in one process.", ""]
    out += ["## Battery (kb/il.kb)", ""]
    head = "| demo | act | fixed cost/min | " + " | ".join(f"W={w}" for w in WINDOWS)
    out += [
        head + " | records fixed→W12→W50 | states W12, W50 | forests fixed→W12 | "
        "ms fixed / W12 / W50 | load |"
    ]
    out += ["|" + "---|" * (len(WINDOWS) + 8)]
    for r in res["battery"]:
        cells = [
            f"{r[f'W{w}_cost']}/{r[f'W{w}_min']}{'' if r[f'W{w}_same'] else ' ≠'}" for w in WINDOWS
        ]
        out.append(
            f"| {r['demo']} | {r['act']} | {r['fixed_cost']}/{r['fixed_min']} | "
            + " | ".join(cells)
            + f" | {r['fixed_records']}→{r['W12_records']}→{r['W50_records']} | "
            f"{r['W12_states']:,}, {r['W50_states']:,} | "
            f"{r['fixed_forests']:,}→{r['W12_forests']:,} | "
            f"{r['fixed_ms']:.2f} / {r['W12_ms']:.2f} / {r['W50_ms']:.1f} | {r['load']:.2f} |"
        )
    out += [
        "",
        "cost/min: minimum cost / number of minimum forests; ≠: the minimum forests differ",
        "from the fixed order's.",
        "",
        "## k hands, round robin (interleaved, W=12)",
        "",
        "| hands | act | cost (fixed) | degree | min forests | records/act | states/act | "
        "µs/act (fixed) | load |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["hands"]:
        out.append(
            f"| {r['hands']} | {r['act']} | {r['cost']} ({r['fixed_cost']}) | {r['degree']} | "
            f"{r['min_forests']:.3g} | {r['records_per_action']:.2f} | "
            f"{r['states_per_action']:.1f} | {r['us_per_action']:.0f} "
            f"({r['fixed_us_per_action']:.0f}) | {r['load']:.2f} |"
        )
    out += [
        "",
        "## Worst case: X = A B, Z = X X (no parameters) on (A B)^n, W=12",
        "",
        "| act | cost | min forests | forests | records | states | s | load |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in res["worst"]:
        out.append(
            f"| {r['act']} | {r['cost']} | {r['min_forests']:,} | {r['forests']:.3g} | "
            f"{r['records']:,} | {r['states']:,} | {r['s']:.2f} | {r['load']:.2f} |"
        )
    return out


def _summary(res: dict[str, Any]) -> str:
    """The paragraph under the picture: what the counts show, and what is weak."""
    wide = [w for w in WINDOWS if w > 1]
    same = sum(all(r[f"W{w}_same"] for w in wide) for r in res["battery"])
    narrow = sum(r["W1_cost"] > r["fixed_cost"] for r in res["battery"])
    grow = [r["records_per_action"] for r in res["hands"] if r["hands"] == 4]
    worst = res["worst"][-1]
    return (
        f"On {same} of {len(res['battery'])} battery demos the interleaved order finds the "
        f"fixed order's minimum forests at every window from {min(wide)} on, at the price of "
        f"more records and states searched; at W=1 its minimum costs more than the fixed "
        f"order's on {narrow}. With k hands round robin the minimum forest's interleaving "
        "degree is k, and records per action stay "
        + (f"{min(grow):.1f}-{max(grow):.1f} at 4 hands" if grow else "bounded")
        + f"; the parameterless worst case reaches {worst['states']:,} states at "
        f"{worst['act']} actions, growing by a bounded amount per action once the window "
        "bounds it. Weak: the hands and worst-case "
        "demonstrations are synthetic, the CPU times are one process's on a shared "
        "machine (context), and the exhaustive baseline is Python, not the machine."
    )


def _figure(res: dict[str, Any]) -> Any:
    """Records per demo, CPU time per action of k hands, and the worst case's growth."""
    fig, axes = common.figure(15, 4.2, 1, 3)
    ax = axes[0]
    names = [r["demo"] for r in res["battery"]]
    x = range(len(names))
    ax.bar([i - 0.2 for i in x], [r["fixed_records"] for r in res["battery"]], 0.4, label="fixed")
    ax.bar([i + 0.2 for i in x], [r["W12_records"] for r in res["battery"]], 0.4, label="W=12")
    ax.set_xticks(list(x), names, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("records (actions and intentions)")
    ax.set_title("battery: same minimum forests, more records")
    ax.legend()
    ax = axes[1]
    for k in (1, 2, 3, 4):
        rows = [r for r in res["hands"] if r["hands"] == k]
        ax.plot([r["act"] for r in rows], [r["us_per_action"] for r in rows], "o-", label=f"{k}")
    rows = [r for r in res["hands"] if r["hands"] == 1]
    ax.plot(
        [r["act"] for r in rows], [r["fixed_us_per_action"] for r in rows], "k--", label="fixed"
    )
    ax.set_xscale("log")
    ax.set_xlabel("actions")
    ax.set_ylabel("CPU µs per action")
    ax.set_title("k hands round robin (degree k), W=12")
    ax.legend(title="hands", fontsize=8)
    ax = axes[2]
    rows = res["worst"]
    ax.semilogy([r["act"] for r in rows], [r["states"] for r in rows], "o-", label="states")
    ax.semilogy([r["act"] for r in rows], [r["records"] for r in rows], "s-", label="records")
    ax.set_xlabel("actions")
    ax.set_title("worst case: (A B)^n, no parameters")
    ax.legend()
    return fig


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = common.parser(
        __doc__, NAME, quick="small sizes only (about 20 s: the battery at W=50 stays)"
    )
    p.add_argument("--repeats", type=int, default=3, help="timings: the median of N (default 3)")
    args = p.parse_args(argv)
    lengths = [24, 48] if args.quick else [24, 48, 96, 192]
    sizes = [8, 16] if args.quick else [8, 16, 24, 32]
    report = common.Report(
        NAME,
        "The exhaustive baseline: fixed and interleaved orders",
        argv,
        settings=f"k hands at {', '.join(map(str, lengths))} actions; worst case at "
        f"{', '.join(map(str, sizes))}; {args.repeats} repeat(s)"
        + (" (--quick)" if args.quick else "")
        + ".",
    )
    kb = load_kb(kb_path("il"))
    res: dict[str, Any] = {"repeats": args.repeats}
    total = len(TABLE1) + 4 * len(lengths) + len(sizes)
    with common.progress(total=total, desc="baseline orders", unit="case") as bar:
        res["battery"] = battery(kb, args.repeats, bar)
        res["hands"] = hands(kb, args.repeats, lengths, bar)
        res["worst"] = worst(1, sizes, bar)  # seconds each: one run is enough
    path = report.write(args.out, _markdown(res), _summary(res), _figure(res))
    print(path.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
