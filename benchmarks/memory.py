#!/usr/bin/env python3
"""Short- and long-term memory, measured: unified vs separated layout (issue #15).

    python3 benchmarks/memory.py [--out out/memory] [--quick] [--workers 2]
                                 [--parts layouts,interference,capacity,lifetime,degradation]
                                 [--noise 0,1e-5] [--lesion 0,0.02] [--seeds 0,1] [--budget S]

Five parts, each a table (DIR/<part>.md, DIR/<part>.json) and, but for the first, a
figure (DIR/<part>.png); DIR/memory.md puts together every part found in DIR, so a part
can be run again alone (``--parts``) without losing the others.

* layouts -- every battery demo in both layouts on the check backend (the network
  compared with the emulator at every timestep): same explanation, check clean.
* interference -- remove_red_drive_1 on machines with random cell codes (``mixed``; on
  orthogonal codes cells do not interfere until the space is full) of 4,096 units per
  cell register (2,048 do not hold the program's 1,155 cells): the fraction of program
  cells that recall exactly from a cue with 10% of its units flipped, probed every
  10,000 timesteps, through both stores and through long-term memory alone.
* capacity -- a sweep (neuroceril.experiments.sweep, on the distributed runner) of the sizing
  rule's factor: the smallest network (all units) at which each demo runs clean.
* lifetime -- 20 demonstrations in a row on one machine (remove_red_drive_1 and the toy
  demos, in turn), restarted between them, clearing short-term memory when separated.
* degradation -- remove_red_drive_1 under unit noise (mem's units flip at random after
  every timestep) and under synapses removed at random from the memory
  connections: the share of runs with the right explanation, over seeds.

``--quick`` runs each part at its smallest (one demo, a few points, one seed: a few
minutes) to check that the pipeline works; the numbers in the README come from a full
run. Every part records its wall time and the load (cores other processes kept busy
while it ran), since the 2 cores it was measured on are shared.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))

from neuroceril.experiments.memory import (  # noqa: E402
    ACCOUNTING,
    NOISE_REGIONS,
    run_degradation,
    run_interference,
    run_layouts,
    run_lifetime,
)
from neuroceril.experiments.sweep import run_sweep  # noqa: E402
from neuroceril.formats.data import list_demos  # noqa: E402
from neuroceril.vm.build import LAYOUTS  # noqa: E402

PARTS = ("layouts", "interference", "capacity", "lifetime", "degradation")
SMALL = "remove_red_drive_1"  # the CI demo, and the battery's shortest run
TOYS = ("il", "ai", "um")
COLOURS = {"unified": "#d62728", "separated": "#1f77b4"}

FULL: dict[str, Any] = {
    "layouts": {"demos": None},  # None: all 11
    "interference": {"mems": (4096,), "cells": 0, "every": 10_000},
    "capacity": {"demos": None, "factors": (0.25, 0.5, 1.0)},
    "lifetime": {"demos": tuple((SMALL, *TOYS) * 5), "cells": 300},
    "degradation": {
        "noise": (0.0, 1e-5, 3e-5, 1e-4, 1e-3),
        "lesion": (0.0, 0.005, 0.01, 0.02, 0.05),
        "seeds": (0, 1),
        # Under noise the separated machine runs slower, not wrong: 60 s cut its runs
        # at every rate, 300 s decided them at 1e-5 and 3e-5. A lesioned run of the
        # exact engine took 337-517 s at 2% (108,028 timesteps), so 300 s cut it.
        "budget_s": 1200.0,
    },
}
QUICK: dict[str, Any] = {
    "layouts": {"demos": (SMALL,)},
    "interference": {"mems": (2048,), "cells": 48, "every": 30_000},
    "capacity": {"demos": (SMALL,), "factors": (0.125, 1.0)},
    "lifetime": {"demos": (SMALL, SMALL, SMALL), "cells": 24},
    "degradation": {"noise": (0.0, 1e-3), "lesion": (0.0, 0.02), "seeds": (0,), "budget_s": 20.0},
}


def _busy() -> float:
    """CPU seconds the whole machine has been busy so far (all processes)."""
    with open("/proc/stat") as f:
        fields = [float(v) for v in f.readline().split()[1:]]
    return (sum(fields) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")


def timed(fn: Callable[[], Any]) -> tuple[Any, dict[str, float]]:
    """Call fn; return its result and {wall_s, load}: load is the cores the whole machine
    kept busy meanwhile, ours included (Dask workers run in other processes, so what is
    ours cannot be told apart from the rest; ours is at most the worker count)."""
    before, t0 = _busy(), time.perf_counter()
    result = fn()
    wall = time.perf_counter() - t0
    load = max(0.0, (_busy() - before) / max(wall, 1e-9))
    return result, {"wall_s": round(wall, 1), "load": round(load, 2)}


def _figure(width: float, height: float, cols: int = 1) -> tuple[Any, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(1, cols, i + 1) for i in range(cols)]


def _stamp(meta: dict[str, Any]) -> str:
    return (
        f"Measured in {meta['wall_s']:,} s wall with {meta['workers']} worker(s); "
        f"cores busy on the machine meanwhile (ours included, at most {meta['workers']}): "
        f"{meta['load']} of {os.cpu_count()}.\n\n"
    )


# -- layouts -------------------------------------------------------------------------


def part_layouts(cfg: dict[str, Any], workers: int, progress: bool) -> list[dict[str, Any]]:
    demos = cfg["demos"] or list_demos()
    return [asdict(r) for r in run_layouts(demos, workers=workers, progress=progress)]


def md_layouts(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    by = {(r["demo"], r["layout"]): r for r in rows}
    demos = list(dict.fromkeys(r["demo"] for r in rows))
    lines = [
        "## Layouts: the battery in both, on the check backend\n",
        _stamp(meta),
        "| demo | timesteps | attractors | units | unified | separated | wall u / s (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for d in demos:
        u, s = by[(d, "unified")], by[(d, "separated")]

        def cell(r: dict[str, Any]) -> str:
            if r["outcome"] == "right":
                return "same explanation, check clean"
            return f"**{r['outcome']}**: {r['detail'][:80]}"

        lines.append(
            f"| {d} | {u['timesteps']:,} | {u['attractors']:,} | {u['units']:,} | {cell(u)} | "
            f"{cell(s)} | {u['wall']:.1f} / {s['wall']:.1f} |"
        )
    same = sum(
        by[(d, "unified")]["outcome"] == by[(d, "separated")]["outcome"] == "right"
        and by[(d, "unified")]["timesteps"] == by[(d, "separated")]["timesteps"]
        for d in demos
    )
    lines.append(
        f"\n{same} of {len(demos)} demos: the emulator's explanation in both layouts, no "
        "mismatch at any timestep, the same timesteps.\n"
    )
    return "\n".join(lines)


# -- interference --------------------------------------------------------------------


def part_interference(cfg: dict[str, Any], workers: int, progress: bool) -> list[dict[str, Any]]:
    runs = run_interference(
        SMALL,
        cfg["mems"],
        cells=cfg["cells"],
        every=cfg["every"],
        workers=workers,
        progress=progress,
    )
    return [asdict(r) for r in runs]


def md_interference(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    lines = [
        f"## Interference: program cells recalled from a 10%-flipped cue ({SMALL}, mixed codes)\n",
        _stamp(meta),
        "One run per row (seed 0); recall probed through mem_auto (both stores, as the "
        "interpreter reads them) every few thousand timesteps.\n",
        "| mem units | layout | cells probed | recall at build | lowest | at the end | "
        "long-term store alone, at the end | memories stored (build -> end) | how the run "
        "ended |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        s = r["samples"]
        o = r["outcome"]
        lt = f"{100 * s[-1]['long_term']:.1f}%" if r["layout"] == "separated" else "—"
        end = o["outcome"] + (
            f" at t={o['timestep']} ({o['region']})" if o["timestep"] >= 0 else ""
        )
        lines.append(
            f"| {r['mem']:,} | {r['layout']} | {r['cells']} | {100 * s[0]['recall']:.1f}% | "
            f"{100 * min(x['recall'] for x in s):.1f}% | {100 * s[-1]['recall']:.1f}% | "
            f"{lt} | {s[0]['stored']:,} -> {s[-1]['stored']:,} | {end} |"
        )
    return "\n".join(lines) + "\n"


def fig_interference(rows: list[dict[str, Any]], path: Path) -> None:
    fig, (ax,) = _figure(7.5, 4.2)
    styles = {m: st for m, st in zip(sorted({r["mem"] for r in rows}), ("-", "--", ":", "-."))}
    for r in rows:
        t = [x["timestep"] for x in r["samples"]]
        y = [100 * x["recall"] for x in r["samples"]]
        ax.plot(
            t,
            y,
            styles[r["mem"]],
            marker="o",
            ms=3,
            color=COLOURS[r["layout"]],
            label=f"{r['layout']}, mem {r['mem']:,}",
        )
        if r["layout"] == "separated":
            ax.plot(
                t,
                [100 * x["long_term"] for x in r["samples"]],
                styles[r["mem"]],
                color="#2ca02c",
                lw=1,
                label=f"separated, long-term store alone, mem {r['mem']:,}",
            )
        if r["outcome"]["outcome"] != "right":
            ax.plot(t[-1], y[-1], "x", color="black", ms=9, mew=2)
    ax.set_xlabel("timestep (run-time memories accumulate)")
    ax.set_ylabel("program cells recalled exactly (%)")
    ax.set_ylim(-2, 102)
    ax.set_title(
        f"{SMALL}, mixed codes: recall from a 10%-flipped cue (x: the run failed)", fontsize=9
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


# -- capacity ------------------------------------------------------------------------


def part_capacity(cfg: dict[str, Any], workers: int, progress: bool) -> list[dict[str, Any]]:
    demos = cfg["demos"] or list_demos()
    rows = []
    for layout in LAYOUTS:
        runs = run_sweep(
            demos,
            cfg["factors"],
            (0,),
            workers=workers,
            progress=progress,
            layout=layout,
            accounting=ACCOUNTING,
        )
        rows += [asdict(r) for r in runs]
    return rows


def _smallest(rows: list[dict[str, Any]]) -> dict[tuple[str, str], dict[str, Any] | None]:
    out: dict[tuple[str, str], dict[str, Any] | None] = {}
    for r in rows:
        key = (r["demo"], r["layout"])
        best = out.get(key)
        if r["outcome"] == "clean" and (best is None or r["units"] < best["units"]):
            out[key] = r
        else:
            out.setdefault(key, None)
    return out


def md_capacity(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    small = _smallest(rows)
    demos = list(dict.fromkeys(r["demo"] for r in rows))
    factors = sorted({r["factor"] for r in rows})
    lines = [
        "## Capacity: the smallest network at which each demo runs clean (orthogonal codes)\n",
        _stamp(meta),
        f"Sizing-rule factors {', '.join(f'x{f:g}' for f in factors)}, seed 0, neural backend "
        "with its self-check (neuroceril.experiments.sweep on neuroceril.experiments.runner).\n",
        "| demo | unified: units (factor) | separated: units (factor) | below it, unified "
        "stopped at |",
        "|---|---|---|---|",
    ]
    for d in demos:
        cells = []
        for lay in LAYOUTS:
            b = small[(d, lay)]
            cells.append(f"{b['units']:,} (x{b['factor']:g})" if b else "none clean")
        fails = [r for r in rows if r["demo"] == d and r["layout"] == "unified"]
        fails = [r for r in fails if r["outcome"] != "clean"]
        where = (
            f"t={fails[-1]['timestep']} ({fails[-1]['region']}), x{fails[-1]['factor']:g}"
            if fails
            else "—"
        )
        lines.append(f"| {d} | {cells[0]} | {cells[1]} | {where} |")
    return "\n".join(lines) + "\n"


def fig_capacity(rows: list[dict[str, Any]], path: Path) -> None:
    import numpy as np

    small = _smallest(rows)
    demos = list(dict.fromkeys(r["demo"] for r in rows))
    fig, (ax,) = _figure(7.5, 1.2 + 0.35 * len(demos))
    y = np.arange(len(demos))
    for k, lay in enumerate(LAYOUTS):
        vals = [(small[(d, lay)] or {}).get("units", 0) / 1e6 for d in demos]
        ax.barh(y + (k - 0.5) * 0.38, vals, 0.38, color=COLOURS[lay], label=lay)
    ax.set_yticks(y, demos, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("smallest network that runs clean (million units, all regions)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


# -- lifetime ------------------------------------------------------------------------


def part_lifetime(cfg: dict[str, Any], workers: int, progress: bool) -> list[dict[str, Any]]:
    steps = run_lifetime(cfg["demos"], cells=cfg["cells"], workers=workers, progress=progress)
    return [asdict(s) for s in steps]


def md_lifetime(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    n = max(r["index"] for r in rows)
    lines = [
        f"## Lifetime: {n} demonstrations in a row on one machine (orthogonal codes)\n",
        _stamp(meta),
        "Sized by the rule for the largest single demonstration; restarted between "
        "demonstrations, clearing short-term memory when separated. Recall: program and "
        "KB cells recalled exactly from a 10%-flipped cue through both stores / through "
        "long-term memory alone / still fixed points (their own pattern as the cue). "
        "#0 is the machine as built.\n",
        "| # | demo | unified | recall | separated | recall |",
        "|---|---|---|---|---|---|",
    ]
    by = {(r["layout"], r["index"]): r for r in rows}
    for i in range(0, n + 1):
        u, s = by[("unified", i)], by[("separated", i)]

        def cell(r: dict[str, Any]) -> str:
            o = r["outcome"]
            if o["outcome"] in ("right", "built"):
                return o["outcome"]
            where = f" at t={o['timestep']} ({o['region']})" if o["timestep"] >= 0 else ""
            return f"**{o['outcome']}**{where}"

        def rec(r: dict[str, Any]) -> str:
            return (
                f"{100 * r['recall']:.1f}% / {100 * r['long_term']:.1f}% / {100 * r['fixed']:.1f}%"
            )

        lines.append(f"| {i} | {u['demo']} | {cell(u)} | {rec(u)} | {cell(s)} | {rec(s)} |")
    for lay in LAYOUTS:
        mine = [r for r in rows if r["layout"] == lay and r["index"] > 0]
        right = sum(r["outcome"]["outcome"] == "right" for r in mine)
        first = next((r for r in mine if r["outcome"]["outcome"] != "right"), None)
        tail = f"; first failure at #{first['index']} ({first['demo']})" if first else ""
        lines.append(f"\n{lay}: {right} of {len(mine)} explanations right{tail}.")
    return "\n".join(lines) + "\n"


def fig_lifetime(rows: list[dict[str, Any]], path: Path) -> None:
    fig, (ax,) = _figure(7.5, 3.8)
    for lay in LAYOUTS:
        mine = sorted((r for r in rows if r["layout"] == lay), key=lambda r: r["index"])
        x = [r["index"] for r in mine]
        ax.plot(x, [100 * r["recall"] for r in mine], "-", color=COLOURS[lay], label=lay)
        ax.plot(
            x,
            [100 * r["long_term"] for r in mine],
            ":",
            color=COLOURS[lay],
            label=f"{lay}, long-term store alone",
        )
        for r in mine:
            ok = r["outcome"]["outcome"] in ("right", "built")
            ax.plot(
                r["index"],
                100 * r["recall"],
                "o" if ok else "x",
                color=COLOURS[lay] if ok else "black",
                ms=5 if ok else 8,
            )
    ax.set_xlabel("demonstration on the same machine (0: as built; o: right, x: not)")
    ax.set_ylabel("program cells recalled (%)\n(10%-flipped cue)")
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)


# -- degradation ---------------------------------------------------------------------


def part_degradation(cfg: dict[str, Any], workers: int, progress: bool) -> list[dict[str, Any]]:
    runs = run_degradation(
        SMALL,
        cfg["noise"],
        cfg["lesion"],
        cfg["seeds"],
        budget_s=cfg["budget_s"],
        workers=workers,
        progress=progress,
    )
    return [asdict(r) for r in runs]


def _curves(rows: list[dict[str, Any]], kind: str) -> dict[str, list[tuple[float, int, int, int]]]:
    """Per layout: (level, right, decided runs, runs cut by the wall budget), by level. A
    run cut by its wall budget (``runaway`` on time, not on timesteps) is undecided: a
    slower machine is not a wrong one, so it is left out of the fraction and counted
    apart."""
    out: dict[str, list[tuple[float, int, int, int]]] = {}
    for lay in LAYOUTS:
        mine = [r for r in rows if r["kind"] == kind and r["layout"] == lay]
        points = []
        for lv in sorted({r["level"] for r in mine}):
            here = [r["outcome"] for r in mine if r["level"] == lv]
            cut = sum(_cut_by_time(o) for o in here)
            right = sum(o["outcome"] == "right" for o in here)
            points.append((lv, right, len(here) - cut, cut))
        out[lay] = points
    return out


def _cut_by_time(outcome: dict[str, Any]) -> bool:
    """Did the wall budget, not the timestep budget, end this run?"""
    return outcome["outcome"] == "runaway" and "still running after" in outcome["detail"]


def md_degradation(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    lines = [
        f"## Graceful degradation ({SMALL}, orthogonal codes, sized by the rule)\n",
        _stamp(meta),
        f"Unit noise: every unit of {', '.join(NOISE_REGIONS)} flips with that probability "
        "after every timestep. Lesion: that fraction of the synapses of the memory "
        "connections removed at random. Each cell: runs with the right explanation / decided "
        "runs (one per seed); a run stopped by the self-check, or still running after 3x "
        "the undamaged run's timesteps, counts as not right. A run still going when its wall "
        f"budget ({meta.get('budget_s', '?')} s) ran out is undecided, counted apart "
        '("+k cut"): slower is not wrong.\n',
    ]
    for kind, label in (("noise", "flip probability"), ("lesion", "synapses removed")):
        if not any(r["kind"] == kind for r in rows):
            continue
        curves = _curves(rows, kind)
        levels = [pt[0] for pt in curves["unified"]]
        lines.append(f"| {label} | " + " | ".join(f"{lv:g}" for lv in levels) + " |")
        lines.append("|---|" + "---|" * len(levels))
        for lay in LAYOUTS:
            cells = [f"{ok}/{n}" + (f" +{c} cut" if c else "") for _, ok, n, c in curves[lay]]
            lines.append(f"| {lay} | " + " | ".join(cells) + " |")
        lines.append("")
        # How each run ended and after how many timesteps (the network's clock).
        lines.append(f"Runs under {label}: outcome, timesteps (region where stopped), per seed.\n")
        lines.append(f"| {label} | layout | seed | outcome | timesteps | wall s |")
        lines.append("|---|---|---|---|---|---|")
        for r in sorted(
            (r for r in rows if r["kind"] == kind),
            key=lambda r: (r["level"], r["layout"], r.get("seed", 0)),
        ):
            o = r["outcome"]
            where = f" ({o['region']})" if o.get("region") else ""
            lines.append(
                f"| {r['level']:g} | {r['layout']} | {r.get('seed', '?')} | "
                f"{o['outcome']}{where} | "
                f"{o.get('timesteps', 0):,} | {o.get('wall', 0.0):.0f} |"
            )
        lines.append("")
    return "\n".join(lines)


def fig_degradation(rows: list[dict[str, Any]], path: Path) -> None:
    fig, axes = _figure(9.5, 3.8, cols=2)
    for ax, kind, label in (
        (axes[0], "noise", "unit flip probability per timestep"),
        (axes[1], "lesion", "fraction of memory synapses removed"),
    ):
        if not any(r["kind"] == kind for r in rows):
            ax.set_axis_off()
            continue
        for k, (lay, pts) in enumerate(_curves(rows, kind).items()):
            # Level 0 sits at the left edge on the symlog axis; a level with no decided
            # run has no point, only its label.
            pts = [p for p in pts if p[2] > 0] + [p for p in pts if p[2] == 0]
            decided = [p for p in pts if p[2] > 0]
            x = [lv for lv, _, _, _ in decided]
            y = [100 * ok / n for _, ok, n, _ in decided]
            ax.plot(x, y, "-o", color=COLOURS[lay], label=lay, ms=4, alpha=0.85)
            for lv, ok, n, cut in pts:
                yy = 100 * ok / n if n else 105
                ax.annotate(
                    f"n={n}" + (f"+{cut} cut" if cut else ""),
                    (lv, yy),
                    textcoords="offset points",
                    xytext=(0, 6 + 9 * k),
                    fontsize=6,
                    color=COLOURS[lay],
                    ha="center",
                )
        positive = [pt[0] for pt in _curves(rows, kind)["unified"] if pt[0] > 0]
        ax.set_xscale("symlog", linthresh=min(positive) if positive else 1e-6)
        ax.set_xlabel(label)
        ax.set_ylabel("explanations right (%)")
        ax.set_ylim(-5, 115)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"{SMALL}: explanations right under damage (n = decided runs per point; cut = "
        "still running at the wall budget)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=130)


RUNNERS = {
    "layouts": (part_layouts, md_layouts, None),
    "interference": (part_interference, md_interference, fig_interference),
    "capacity": (part_capacity, md_capacity, fig_capacity),
    "lifetime": (part_lifetime, md_lifetime, fig_lifetime),
    "degradation": (part_degradation, md_degradation, fig_degradation),
}


def write_part(out: Path, part: str, rows: list[dict[str, Any]], meta: dict[str, Any]) -> None:
    """Write DIR/<part>.json, .md and (if the part has one) .png."""
    _, md, fig = RUNNERS[part]
    (out / f"{part}.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    (out / f"{part}.md").write_text(md(rows, meta))
    if fig is not None:
        fig(rows, out / f"{part}.png")


def summary(out: Path) -> str:
    """DIR/memory.md: every part's table found in DIR, in PARTS order, with its figure."""
    chunks = ["# Short- and long-term memory: unified vs separated layout\n"]
    for part in PARTS:
        md = out / f"{part}.md"
        if md.exists():
            chunks.append(md.read_text())
            if (out / f"{part}.png").exists():
                chunks.append(f"![{part}]({part}.png)\n")
    text = "\n".join(chunks)
    (out / "memory.md").write_text(text)
    return text


def _add_runs(
    path: Path, rows: list[dict[str, Any]], meta: dict[str, Any]
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The degradation runs of an earlier DIR/degradation.json whose point (kind, level,
    layout, seed) was not run now, then the new ones; the wall times add up, the load is
    the wall-weighted mean."""
    if not path.exists():
        return rows, meta
    old = json.loads(path.read_text())

    def point(r: dict[str, Any]) -> tuple[Any, ...]:
        return (r["kind"], r["level"], r["layout"], r["seed"])

    new = {point(r) for r in rows}
    kept = [r for r in old["rows"] if point(r) not in new]
    m, w = old["meta"], meta["wall_s"] + old["meta"]["wall_s"]
    load = (meta["load"] * meta["wall_s"] + m["load"] * m["wall_s"]) / w if w else meta["load"]
    merged = dict(meta, wall_s=round(w, 1), load=round(load, 2))
    for key in ("noise", "lesion", "seeds"):
        merged[key] = sorted({*m.get(key, ()), *meta.get(key, ())})
    return kept + rows, merged


def publish(out: Path) -> None:
    """benchmarks/results/memory.md (every part found in DIR, as DIR/memory.md) and
    memory.png (the degradation figure, the part the docs quote)."""
    results = ROOT / "benchmarks" / "results"
    text = (out / "memory.md").read_text()
    for part in PARTS:
        text = text.replace(
            f"![{part}]({part}.png)", "![memory](memory.png)" if part == "degradation" else ""
        )
    (results / "memory.md").write_text(text)
    if (out / "degradation.png").exists():
        (results / "memory.png").write_bytes((out / "degradation.png").read_bytes())
    print(f"wrote {results}/memory.md and memory.png", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/memory", help="output directory (default out/memory)")
    ap.add_argument("--quick", action="store_true", help="smallest sizes: checks the pipeline")
    ap.add_argument("--workers", type=int, default=2, help="Dask worker processes (default 2)")
    ap.add_argument(
        "--parts",
        default=",".join(PARTS),
        help=f"comma-separated parts to run (default all: {','.join(PARTS)})",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    # The degradation part's points, to run some of them (a lesioned run takes minutes).
    ap.add_argument("--noise", help="degradation: comma-separated flip probabilities ('' for none)")
    ap.add_argument("--lesion", help="degradation: comma-separated lesion fractions ('' for none)")
    ap.add_argument("--seeds", help="degradation: comma-separated seeds")
    ap.add_argument("--budget", type=float, help="degradation: wall budget of a run in s")
    ap.add_argument(
        "--add",
        action="store_true",
        help="degradation: keep DIR's earlier runs of other points (one run of a point at a time)",
    )
    ap.add_argument(
        "--publish",
        action="store_true",
        help="also write benchmarks/results/memory.md and .png (the docs show them)",
    )
    args = ap.parse_args(argv)
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        ap.error(f"--parts: unknown part(s) {', '.join(unknown)}; expected some of {PARTS}")
    if args.workers < 1:
        ap.error(f"--workers: at least 1, not {args.workers}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = {k: dict(v) for k, v in (QUICK if args.quick else FULL).items()}
    deg = config["degradation"]
    for opt, key, conv in (
        ("noise", "noise", float),
        ("lesion", "lesion", float),
        ("seeds", "seeds", int),
    ):
        text = getattr(args, opt)
        if text is None:
            continue
        try:
            deg[key] = tuple(conv(v) for v in text.split(",") if v.strip())
        except ValueError:
            ap.error(f"--{opt}: comma-separated numbers, not {text!r}")
    if args.budget is not None:
        if not args.budget > 0:
            ap.error(f"--budget: a positive number of seconds, not {args.budget}")
        deg["budget_s"] = args.budget
    for part in parts:
        run = RUNNERS[part][0]
        print(f"[memory] {part} ...", file=sys.stderr, flush=True)
        rows, meta = timed(
            lambda run=run, part=part: run(config[part], args.workers, not args.no_progress)
        )
        meta.update(workers=args.workers, quick=args.quick, **config[part])
        if args.add and part == "degradation":
            rows, meta = _add_runs(out / f"{part}.json", rows, meta)
        write_part(out, part, rows, meta)
        print(f"[memory] {part}: {meta['wall_s']} s, load {meta['load']}", file=sys.stderr)
    sys.stdout.write(summary(out))
    if args.publish:
        publish(out)
    print(f"\nwrote {out}/memory.md and the parts' .md/.json/.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
