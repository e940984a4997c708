#!/usr/bin/env python3
"""Cost against demonstration length, from 10 to 1,000 actions and past.

    python3 benchmarks/scaling.py [--lengths 10,30,100,300,1000] [--shapes discards,towers,drawers]
        [--accountings paper,lean] [--repeat 3] [--neural paper:300,lean:100] [--no-online]
        [--max-covers 100000] [--out out/scaling]

Long synthetic demonstrations of three shapes, made with the actions and change records
of the battery (demos/, explained by kb/il.kb), written to OUT/demos/:

* ``discards``: cartridges taken one after another and dropped in the discard bin
  (3 actions each: discard_object);
* ``towers``: a tower of six toy blocks built on the table and taken down again, over
  and over (3 actions per block moved: move_object);
* ``drawers``: two dock tasks in turn, replacing the cartridge in a drawer's slot (14
  actions) and removing it (10): open_dock_drawer, press_dock_toggle, discard_object,
  move_object, close_dock_drawer.

The objects come from a fixed pool (16 cartridges, 6 blocks, 8 cartridges), cycled: the
KB tracks no locations, so this changes no explanation, and a long run's lexicon stays
that of a short one (the neural machine's lexicon has room for 64 symbols first seen in
its input).

For each shape, length and accounting (infer.ACCOUNTINGS) it measures, each in a fresh
process (its peak RSS is the run's):

* batch, emulated: timesteps of the inference window (from `begin`), setup apart,
  attractors, transitions, bindings, namespaces, CPU and wall time (the fastest of
  --repeat runs; the machine is shared, so the load is recorded) and peak RSS; the
  explanation is checked against the baseline's;
* online, emulated (OnlineInference, no action cap on the paper accounting): each
  action's latency (CPU and wall) and timesteps, summarised at each length as the
  median over the last tenth of the actions before it;
* batch, neural, up to the lengths --neural gives each accounting: the same counts
  (which must equal the emulator's), CPU time per action and the namespace space's
  size (sized by infer.sizes_for: it grows with the run, about 30-36 namespaces an
  action, times the names a binding can be made under);
* the exhaustive CERIL-style baseline (neuroceril.baseline) on the same demonstrations:
  the time to derive every intention and count the covers (exact, by dynamic
  programming), and the time to enumerate every cover, as CERIL does, stopped at
  --max-covers covers (the number of covers grows exponentially with the length: the
  cap is where the enumeration stops, and the table says where it was reached).

Writes OUT/scaling.csv, OUT/scaling.json, OUT/scaling.md and OUT/scaling.png (timesteps,
attractors, time per action, online latency and the baseline, against length).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))

from neuroceril.demo import Action, Change, Demo, write_demo  # noqa: E402

DEFAULT_LENGTHS = (10, 30, 100, 300, 1000)
SHAPES = ("discards", "towers", "drawers")
RG = "right_gripper"


def _grippers() -> dict[str, dict[str, Any]]:
    return {"left_gripper": {"gripping": "none"}, RG: {"gripping": "none"}}


def _move(obj: str, dest: str, offset: str) -> list[Action]:
    """move_object(obj, dest, offset) done with the right gripper: 3 actions."""
    return [
        Action("move_arm_and_grasp", (RG, obj), [Change(RG, "gripping", obj)]),
        Action("move_grasped_object", (RG, dest, offset)),
        Action("release", (RG,), [Change(RG, "gripping", "none")]),
    ]


def discards(length: int, pool: int = 16) -> Demo:
    """About `length` actions of discard_object: cartridges into the discard bin."""
    objects = {**_grippers(), "discard-bin": {"identity": "Block"}}
    for i in range(pool):
        objects[f"c{i}"] = {"identity": "Cartridge"}
    actions: list[Action] = []
    for i in range(max(1, round(length / 3))):
        actions += _move(f"c{i % pool}", "discard-bin", "true")
    return Demo(f"discards_{len(actions)}", f"Discards ({len(actions)})", objects, actions)


def towers(length: int, blocks: int = 6) -> Demo:
    """About `length` actions of move_object: a tower built on the table, then taken
    down block by block onto the table, again and again."""
    names = [f"blk{i}" for i in range(blocks)]
    objects = {**_grippers(), "table": {"identity": "Block"}}
    objects.update({b: {"identity": "Block"} for b in names})
    cycle = [(names[0], "table", "true")]
    cycle += [(names[i], names[i - 1], "false") for i in range(1, blocks)]
    cycle += [(names[i], "table", "true") for i in range(blocks - 1, 0, -1)]
    actions: list[Action] = []
    for i in range(max(1, round(length / 3))):
        actions += _move(*cycle[i % len(cycle)])
    return Demo(f"towers_{len(actions)}", f"Towers ({len(actions)})", objects, actions)


def drawers(length: int, cartridges: int = 8) -> Demo:
    """About `length` actions of two dock tasks in turn: replace the cartridge in the
    drawer's slot (14 actions), remove it (10)."""
    objects = {
        **_grippers(),
        "dock-case": {"identity": "DockCase"},
        "dock-body": {"identity": "DockDrawer"},
        "dock-slot": {"identity": "DockSlot"},
        "dock-switch": {"identity": "DockSwitch"},
        "discard-bin": {"identity": "Block"},
    }
    for i in range(cartridges):
        objects[f"k{i}"] = {"identity": "Cartridge"}

    def drawer(offset: str) -> list[Action]:
        return _move("dock-body", "dock-case", offset)

    def toggle(v: float) -> Action:
        return Action("press_dock_toggle", (RG, "dock-switch", v))

    actions: list[Action] = []
    k = 0
    while len(actions) < max(1, length - 5):
        old, new = f"k{k % cartridges}", f"k{(k + 1) % cartridges}"
        task = [*drawer("true"), toggle(2.0), *_move(old, "discard-bin", "true")]
        if k % 2 == 0:  # replace: a fresh cartridge into the slot
            task += [*_move(new, "dock-slot", "false"), toggle(1.0)]
        actions += [*task, *drawer("false")]
        k += 1
    return Demo(f"drawers_{len(actions)}", f"Drawers ({len(actions)})", objects, actions)


MAKERS = {"discards": discards, "towers": towers, "drawers": drawers}


def make(shape: str, length: int) -> Demo:
    """A demonstration of a shape and about `length` actions."""
    return MAKERS[shape](length)


# ------------------------------------------------------------------ measurements
def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _kb():
    from neuroceril.data import kb_path
    from neuroceril.kb import load_kb

    return load_kb(kb_path("il"))


def batch_task(task: tuple[str, int, str, str, int]) -> dict[str, Any]:
    """One batch run in this (fresh) process: (shape, length, accounting, backend,
    repeats) -> its counts, times and peak RSS."""
    shape, length, accounting, backend, repeats = task
    from neuroceril.baseline import explain as baseline
    from neuroceril.infer import explain
    from neuroceril.vm.machine import MachineError

    kb, demo = _kb(), make(shape, length)
    best: dict[str, Any] | None = None
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        try:
            inf = explain(demo, kb, backend, accounting=accounting)
        except MachineError as err:  # e.g. a pattern space full on the network
            return {
                "kind": "batch",
                "shape": shape,
                "backend": backend,
                "accounting": accounting,
                "act": len(demo.actions),
                "ok": False,
                "error": str(err),
                "cpu_s": time.process_time() - c0,
                "wall_s": time.perf_counter() - w0,
                "rss_mb": _rss_mb(),
                "load": os.getloadavg()[0],
            }
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        # The inference's own time (the counted window) is the per-action cost; the
        # build, the program's setup and the trees read back after it are apart.
        run = {
            "cpu_s": inf.cpu_seconds.get("inference", cpu),
            "wall_s": inf.seconds.get("inference", wall),
            "total_cpu_s": cpu,
            "total_wall_s": wall,
            "build_s": inf.seconds.get("build", 0.0),
            "setup_s": inf.seconds.get("setup", 0.0),
        }
        if best is None or run["cpu_s"] < best["cpu_s"]:
            best = {**run, "inf": inf}
    assert best is not None
    inf = best.pop("inf")
    m = inf.run.metrics
    agrees = inf.ok and inf.trees == baseline(demo, kb, max_covers=1).trees()
    return {
        "kind": "batch",
        "shape": shape,
        "backend": backend,
        "accounting": accounting,
        "act": len(demo.actions),
        "ok": inf.ok,
        "error": inf.error,
        "agrees_with_baseline": agrees,
        "interp": len(inf.trees),
        **{k: int(m.get(k, 0)) for k in ("timesteps", "setup_timesteps")},
        **{k: int(m.get(k, 0)) for k in ("attractors", "transitions", "bindings", "namespaces")},
        **best,
        "ns_units": inf.run.sizes.get("ns", 0),
        "mem_units": inf.run.sizes.get("mem", 0),
        "rss_mb": _rss_mb(),
        "load": os.getloadavg()[0],
    }


def online_task(task: tuple[str, int, str, tuple[int, ...]]) -> list[dict[str, Any]]:
    """One online run to the longest length: each action's latency and timesteps,
    summarised at each length (the median over the last tenth of the actions)."""
    shape, length, accounting, lengths = task
    from neuroceril.infer import OnlineInference, explain

    kb, demo = _kb(), make(shape, length)
    online = OnlineInference(
        kb, demo.objects, accounting=accounting, max_actions=len(demo.actions) + 1
    )
    cpu, wall, steps = [], [], []
    for a in demo.actions:
        c0, w0 = time.process_time(), time.perf_counter()
        online.observe(a)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        steps.append(online.step_metrics["timesteps"])
    agrees = online.trees == explain(demo, kb, accounting=accounting).trees
    out = []
    for n in lengths:
        n = min(n, len(demo.actions))
        lo = max(0, n - max(1, n // 10))
        out.append(
            {
                "kind": "online",
                "shape": shape,
                "backend": "emulated",
                "accounting": accounting,
                "act": n,
                "ok": True,
                "agrees_with_batch": agrees,
                "latency_cpu_ms": 1e3 * statistics.median(cpu[lo:n]),
                "latency_wall_ms": 1e3 * statistics.median(wall[lo:n]),
                "latency_max_ms": 1e3 * max(wall[lo:n]),
                "step_timesteps": statistics.mean(steps[lo:n]),
                "rss_mb": _rss_mb(),
                "load": os.getloadavg()[0],
            }
        )
    return out


def baseline_task(task: tuple[str, int, int]) -> dict[str, Any]:
    """The exhaustive baseline on one demonstration: the chart and exact counts, then
    every cover enumerated up to `max_covers`."""
    shape, length, max_covers = task
    from neuroceril.baseline import build_chart, explain

    kb, demo = _kb(), make(shape, length)
    c0 = time.process_time()
    result = explain(demo, kb, max_covers=1)
    chart_s = time.process_time() - c0
    c0 = time.process_time()
    enumerated = 0
    for _ in result.iter_all_covers():
        enumerated += 1
        if enumerated >= max_covers:
            break
    enum_s = time.process_time() - c0
    return {
        "kind": "baseline",
        "shape": shape,
        "backend": "python",
        "accounting": "",
        "act": len(demo.actions),
        "ok": True,
        "chart_nodes": sum(1 for _ in build_chart(demo, kb).nodes()),
        "total_covers": str(result.total_covers),
        "log10_covers": len(str(result.total_covers)) - 1,
        "min_covers": str(result.min_covers),
        "chart_cpu_s": chart_s,
        "enumerated": enumerated,
        "capped": enumerated < result.total_covers,
        "enumerate_cpu_s": enum_s,
        "rss_mb": _rss_mb(),
    }


def _fresh(fn: Any, tasks: list[Any]) -> list[Any]:
    """Run each task in a fresh process, one at a time (so that each peak RSS is its
    own and runs do not share the CPU)."""
    ctx = mp.get_context("spawn")
    out = []
    for t in tasks:
        with ctx.Pool(1, maxtasksperchild=1) as pool:
            out.append(pool.apply(fn, (t,)))
        print(f"  {fn.__name__} {t[:4]}: done", flush=True)
    return out


# ------------------------------------------------------------------------ report
def _flat(rows: list[dict[str, Any]], key: str, per_action: bool = True) -> str:
    """The spread of key (per action) over the lengths: min-max and last/first."""
    vals = [(r["act"], r[key] / (r["act"] if per_action else 1)) for r in rows]
    vals.sort()
    ys = [v for _, v in vals]
    if not ys or min(ys) <= 0:
        return "-"
    change = ys[-1] / ys[0] - 1
    return f"{min(ys):,.4g}-{max(ys):,.4g} ({change:+.1%} from {vals[0][0]} to {vals[-1][0]})"


def markdown(results: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    lines = [
        "# Cost against demonstration length",
        "",
        f"Lengths {settings['lengths']}, shapes {settings['shapes']}, accountings "
        f"{settings['accountings']}; {settings['machine']}. Times are the fastest of "
        f"{settings['repeat']} runs (batch) in a fresh process each; the machine's load "
        "average is given per run, as other work shares it.",
        "",
        "## Flatness: per action, over the lengths",
        "",
        "| shape | backend | accounting | timesteps/action | attractors/action | "
        "CPU ms/action | wall ms/action | RSS MB (total) |",
        "|:---|:---|:---|---:|---:|---:|---:|---:|",
    ]
    failed = [r for r in results if r["kind"] == "batch" and not r["ok"]]
    batch = [r for r in results if r["kind"] == "batch" and r["ok"]]
    keys = sorted({(r["shape"], r["backend"], r["accounting"]) for r in batch})
    for shape, backend, acc in keys:
        rows = [
            r for r in batch if (r["shape"], r["backend"], r["accounting"]) == (shape, backend, acc)
        ]
        cpu = [dict(r, cpu_ms=1e3 * r["cpu_s"], wall_ms=1e3 * r["wall_s"]) for r in rows]
        lines.append(
            f"| {shape} | {backend} | {acc} | {_flat(rows, 'timesteps')} | "
            f"{_flat(rows, 'attractors')} | {_flat(cpu, 'cpu_ms')} | {_flat(cpu, 'wall_ms')} | "
            f"{_flat(rows, 'rss_mb', per_action=False)} |"
        )
    lines += [
        "",
        "## Batch runs",
        "",
        "| shape | backend | accounting | act | ok | = baseline | timesteps | setup | attr | "
        "transit | bindings | namespaces | ts/action | CPU ms/action | wall ms/action | "
        "ns units | RSS MB | load |",
        "|:---|:---|:---|---:|:---|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in sorted(batch, key=lambda r: (r["shape"], r["backend"], r["accounting"], r["act"])):
        lines.append(
            f"| {r['shape']} | {r['backend']} | {r['accounting']} | {r['act']} | {r['ok']} | "
            f"{r['agrees_with_baseline']} | {r['timesteps']:,} | {r['setup_timesteps']:,} | "
            f"{r['attractors']:,} | {r['transitions']:,} | {r['bindings']:,} | "
            f"{r['namespaces']:,} | {r['timesteps'] / r['act']:,.0f} | "
            f"{1e3 * r['cpu_s'] / r['act']:.2f} | {1e3 * r['wall_s'] / r['act']:.2f} | "
            f"{r['ns_units']:,} | {r['rss_mb']:.0f} | {r['load']:.1f} |"
        )
    if failed:
        lines += ["", "Runs that stopped:", ""]
        for r in failed:
            lines.append(
                f"- {r['shape']}, {r['backend']}, {r['accounting']}, {r['act']} actions: "
                f"{r['error']} (after {r['wall_s']:.0f} s)"
            )
    online = [r for r in results if r["kind"] == "online"]
    if online:
        lines += [
            "",
            "## Online (emulated): the latency of an action, at each length",
            "",
            "Median over the last tenth of the actions before the length; the worst one too.",
            "",
            "| shape | accounting | act | = batch | timesteps/action | CPU ms | wall ms "
            "| worst wall ms |",
            "|:---|:---|---:|:---|---:|---:|---:|---:|",
        ]
        for r in sorted(online, key=lambda r: (r["shape"], r["accounting"], r["act"])):
            lines.append(
                f"| {r['shape']} | {r['accounting']} | {r['act']} | {r['agrees_with_batch']} | "
                f"{r['step_timesteps']:,.0f} | {r['latency_cpu_ms']:.2f} | "
                f"{r['latency_wall_ms']:.2f} | {r['latency_max_ms']:.1f} |"
            )
    base = [r for r in results if r["kind"] == "baseline"]
    if base:
        lines += [
            "",
            "## The exhaustive baseline on the same demonstrations",
            "",
            f"Enumerating every cover stops at {settings['max_covers']:,} (`capped`).",
            "",
            "| shape | act | chart nodes | covers | minimum covers | chart + counts CPU s | "
            "covers enumerated | capped | enumeration CPU s |",
            "|:---|---:|---:|---:|---:|---:|---:|:---|---:|",
        ]
        for r in sorted(base, key=lambda r: (r["shape"], r["act"])):
            covers = r["total_covers"]
            shown = covers if len(covers) < 16 else f"~1e{r['log10_covers']}"
            lines.append(
                f"| {r['shape']} | {r['act']} | {r['chart_nodes']:,} | {shown} | {r['min_covers']} "
                f"| {r['chart_cpu_s']:.3f} | {r['enumerated']:,} | {r['capped']} | "
                f"{r['enumerate_cpu_s']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def plot(results: list[dict[str, Any]], path: Path) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 9), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 3).ravel()
    batch = [r for r in results if r["kind"] == "batch" and r["ok"]]
    styles = {"paper": "-", "lean": "--"}
    colors = {s: f"C{i}" for i, s in enumerate(SHAPES)}
    marks = {"emulated": "o", "neural": "s"}

    def series(rows: list[dict[str, Any]], key: Any) -> tuple[list[int], list[float]]:
        rows = sorted(rows, key=lambda r: r["act"])
        return [r["act"] for r in rows], [key(r) for r in rows]

    groups = sorted({(r["shape"], r["backend"], r["accounting"]) for r in batch})
    for shape, backend, acc in groups:
        rows = [
            r for r in batch if (r["shape"], r["backend"], r["accounting"]) == (shape, backend, acc)
        ]
        kw = dict(
            color=colors.get(shape, "k"), ls=styles.get(acc, "-"), marker=marks[backend], ms=4
        )
        label = f"{shape}, {acc}, {backend}"
        if backend == "emulated":
            ax[0].plot(*series(rows, lambda r: r["timesteps"] / r["act"]), label=label, **kw)
            ax[1].plot(*series(rows, lambda r: r["attractors"]), label=label, **kw)
            ax[2].plot(*series(rows, lambda r: 1e3 * r["cpu_s"] / r["act"]), label=label, **kw)
            ax[5].plot(*series(rows, lambda r: r["rss_mb"]), label=label, **kw)
        else:
            ax[2].plot(
                *series(rows, lambda r: 1e3 * r["cpu_s"] / r["act"] / 10),
                label=label + " (/10)",
                **kw,
            )
    online = [r for r in results if r["kind"] == "online"]
    for shape, acc in sorted({(r["shape"], r["accounting"]) for r in online}):
        rows = [r for r in online if (r["shape"], r["accounting"]) == (shape, acc)]
        kw = dict(color=colors.get(shape, "k"), ls=styles.get(acc, "-"), marker="o", ms=4)
        ax[3].plot(*series(rows, lambda r: r["latency_cpu_ms"]), label=f"{shape}, {acc}", **kw)
    base = [r for r in results if r["kind"] == "baseline"]
    for shape in sorted({r["shape"] for r in base}):
        rows = [r for r in base if r["shape"] == shape]
        kw = dict(color=colors.get(shape, "k"), marker="^", ms=4)
        ax[4].plot(
            *series(rows, lambda r: max(r["log10_covers"], 0)), label=f"{shape}: log10 covers", **kw
        )
        ax4b = ax[4]
        ax4b.plot(
            *series(rows, lambda r: r["chart_cpu_s"] * 1e3 / r["act"]),
            ls=":",
            label=f"{shape}: chart ms/action",
            **kw,
        )
    titles = [
        ("Timesteps per action (batch, emulated)", "timesteps / action"),
        ("Attractors learned (batch, emulated)", "attractors"),
        ("CPU time per action (batch)", "ms / action"),
        ("Online: latency of an action (emulated)", "ms (median, CPU)"),
        ("Exhaustive baseline", "log10 covers; chart ms / action"),
        ("Peak RSS of the run (batch, emulated)", "MB"),
    ]
    for a, (t, y) in zip(ax, titles):
        a.set(title=t, xlabel="demonstration length (actions)", ylabel=y, xscale="log")
        a.grid(alpha=0.3)
        a.legend(fontsize=6)
    ax[1].set(yscale="log")
    ax[5].set(yscale="log")
    fig.tight_layout()
    fig.savefig(path)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lengths", default=",".join(map(str, DEFAULT_LENGTHS)))
    p.add_argument("--shapes", default=",".join(SHAPES))
    p.add_argument("--accountings", default="paper,lean")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument(
        "--neural",
        default="paper:300,lean:100",
        metavar="ACCOUNTING:MAX,...",
        help="neural runs of each accounting up to a length ('' for none; default "
        "paper:300,lean:100)",
    )
    p.add_argument("--no-online", action="store_true")
    p.add_argument("--max-covers", type=int, default=100_000)
    p.add_argument("--out", default="out/scaling")
    args = p.parse_args(argv)
    lengths = tuple(int(x) for x in args.lengths.split(","))
    shapes = tuple(args.shapes.split(","))
    accountings = tuple(args.accountings.split(","))
    out = Path(args.out)
    (out / "demos").mkdir(parents=True, exist_ok=True)
    for shape in shapes:
        for n in lengths:
            d = make(shape, n)
            write_demo(
                d, out / "demos" / f"{d.name}.demo", header=[d.title, "benchmarks/scaling.py"]
            )
    settings = {
        "lengths": list(lengths),
        "shapes": list(shapes),
        "accountings": list(accountings),
        "repeat": args.repeat,
        "max_covers": args.max_covers,
        "machine": f"{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }
    results: list[dict[str, Any]] = []
    t0 = time.perf_counter()

    def save() -> None:  # after each phase, so that a stopped run keeps what it measured
        data = {"settings": settings, "results": results}
        (out / "scaling.json").write_text(json.dumps(data, indent=1))

    print("batch, emulated", flush=True)
    results += _fresh(
        batch_task,
        [(s, n, a, "emulated", args.repeat) for s in shapes for a in accountings for n in lengths],
    )
    save()
    if not args.no_online:
        print("online, emulated", flush=True)
        for rows in _fresh(
            online_task, [(s, max(lengths), a, lengths) for s in shapes for a in accountings]
        ):
            results += rows
    save()
    print("baseline", flush=True)
    results += _fresh(baseline_task, [(s, n, args.max_covers) for s in shapes for n in lengths])
    save()
    neural = {a: int(m) for a, m in (x.split(":") for x in args.neural.split(",") if x)}
    if neural:
        print("batch, neural", flush=True)
        results += _fresh(
            batch_task,
            [
                (s, n, a, "neural", 1)
                for s in shapes
                for a, top in neural.items()
                for n in lengths
                if n <= top
            ],
        )
    settings["wall_s"] = time.perf_counter() - t0
    (out / "scaling.json").write_text(
        json.dumps({"settings": settings, "results": results}, indent=1)
    )
    import csv

    fields = sorted({k for r in results for k in r})
    with open(out / "scaling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(results)
    (out / "scaling.md").write_text(markdown(results, settings))
    plot(results, out / "scaling.png")
    print((out / "scaling.md").read_text())
    print(
        f"wrote {out}/: scaling.csv scaling.json scaling.md scaling.png demos/ "
        f"({settings['wall_s']:.0f} s)"
    )
    bad = [
        r
        for r in results
        if not r.get("ok", True)
        or r.get("agrees_with_baseline") is False
        or r.get("agrees_with_batch") is False
    ]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
