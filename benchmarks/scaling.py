#!/usr/bin/env python3
"""Cost against demonstration length, from 10 to 1,000 actions, judged by counts.

    python3 benchmarks/scaling.py [--lengths 10,30,100,300,1000]
        [--shapes discards,towers,drawers] [--accountings paper,lean]
        [--backends emulated,neural] [--neural-max 1000] [--online-neural-max 1000]
        [--repeats 3] [--no-online] [--max-covers 100000] [--quick] [--out DIR]

Does an action cost the same at the thousandth action as at the tenth? The counts say:
timesteps per action and attractors learned per action (memory: flat means linear), net
of the same world with no action (the run's fixed part: reading the world, `begin`, an
empty TRACE), each within 10% (common.FLAT) from the shortest length to the longest;
batch and online (OnlineInference, each action as it comes: the mean over the actions
so far). The peak RSS of each run (a fresh process each) is reported beside. Wall time
per action is the median of --repeats runs with the load average beside it: context, not
the verdict (benchmarks/instructions.py counts instructions per action, the host-free
measure of time).

Long synthetic demonstrations of three shapes, made with the actions and change records
of the battery (demos/, explained by kb/il.kb):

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

Each batch explanation is checked against the exhaustive baseline's
(neuroceril.inference.baseline), each online one against the batch's, and the network's
counts against the emulator's (the same program: the same timesteps). The baseline's own
chart size and cover counts (exact, by dynamic programming) are reported beside, with
its enumeration of covers stopped at --max-covers (their number grows exponentially).
"""

from __future__ import annotations

import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402
from common import FLAT  # noqa: E402
from neuroceril.formats.demo import Action, Change, Demo  # noqa: E402

NAME = "scaling"
BACKENDS = ("emulated", "neural")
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
    """A demonstration of a shape and about `length` actions; length 0 gives the shape's
    world with no action at all (what a run costs before its first action)."""
    if length == 0:
        demo = MAKERS[shape](1)
        return Demo(f"{shape}_0", f"{shape} (no action)", demo.objects, [])
    return MAKERS[shape](length)


# ------------------------------------------------------------------ measurements
def _kb() -> Any:
    from neuroceril.formats.data import kb_path
    from neuroceril.formats.kb import load_kb

    return load_kb(kb_path("il"))


_COUNTS = ("timesteps", "setup_timesteps", "attractors", "transitions", "bindings", "namespaces")


def batch_task(task: tuple[str, int, str, str, int]) -> dict[str, Any]:
    """Batch runs in this (fresh) process: (shape, length, accounting, backend, repeats)
    -> the run's counts, whether its explanation is the exhaustive baseline's, the
    median wall time of the inference window over `repeats` runs (the build, the setup
    and the presentation apart), the load, and the peak RSS. The runs must agree in
    their counts (RuntimeError otherwise: the machine is deterministic)."""
    shape, length, accounting, backend, repeats = task
    from neuroceril.inference.baseline import explain as baseline
    from neuroceril.inference.infer import explain
    from neuroceril.vm.machine import MachineError

    kb, demo = _kb(), make(shape, length)
    row: dict[str, Any] = {
        "kind": "batch",
        "shape": shape,
        "backend": backend,
        "accounting": accounting,
        "act": len(demo.actions),
    }
    load0 = common.load_average()
    walls, counts, inf = [], None, None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        try:
            inf = explain(demo, kb, backend, accounting=accounting)
        except MachineError as err:  # e.g. a pattern space full on the network
            return {**row, "ok": False, "error": str(err), "wall_s": time.perf_counter() - t0}
        walls.append(inf.seconds.get("inference", time.perf_counter() - t0))
        mine = {k: int(inf.run.metrics.get(k, 0)) for k in _COUNTS}
        if counts is not None and mine != counts:
            raise RuntimeError(f"batch {shape} {length} on {backend}: repeats differ in counts")
        counts = mine
    assert inf is not None and counts is not None
    return {
        **row,
        "ok": inf.ok,
        "error": inf.error,
        "agrees_with_baseline": inf.ok and inf.trees == baseline(demo, kb, max_covers=1).trees(),
        **counts,
        "runs": len(walls),
        "wall_s": statistics.median(walls),
        "load": max(load0, common.load_average()),
        "ns_units": inf.run.sizes.get("ns", 0),
        "rss_mb": common.rss_mb(),
    }


def _online_run(
    kb: Any, demo: Demo, accounting: str, backend: str, keep: bool, upto: int | None = None
) -> dict[str, Any]:
    """One OnlineInference over the demonstration's first `upto` actions (all if None):
    its build time, each action's wall time, timesteps, attractors and the peak RSS after
    it, and (if `keep`) the inference itself."""
    from neuroceril.inference.infer import OnlineInference

    w0 = time.perf_counter()
    # The bridge's machine: no cap on the paper accounting, memories for 4,096 actions.
    online = OnlineInference(kb, demo.objects, backend, accounting=accounting)
    run: dict[str, Any] = {"build_s": time.perf_counter() - w0}
    run["wall"], run["steps"], run["attractors"], run["rss"] = [], [], [], []
    for a in demo.actions[:upto]:
        w0 = time.perf_counter()
        online.observe(a)
        run["wall"].append(time.perf_counter() - w0)
        run["steps"].append(online.step_metrics["timesteps"])
        run["attractors"].append(online.step_metrics["attractors"])
        run["rss"].append(common.rss_mb())  # the process's peak so far, after this action
    if keep:
        run["online"] = online
    return run


def whole_lengths(shape: str, lengths: tuple[int, ...], demo: Demo) -> list[int]:
    """Where an online run over `demo` is summarised: at each length, after the actions
    of the batch run's demonstration of that length (make(shape, n)), a whole number of
    the shape's tasks (discards: 9, 30, 99, 300, 999; drawers: 14, 38, 96, 302, 998).
    A mean over a task cut short weighs its first actions more: at 10 actions of
    discards, the grasp that starts a fourth discard (lean: 13,000 of a discard's 59,000
    timesteps) is a tenth of the mean, and a cut drawer task moved the mean by up to 8%.
    So online is judged at the lengths batch is, each a prefix of `demo` (else
    ValueError: the makers grow a demonstration by appending tasks); a length given
    twice, or two that end after the same task, once."""
    stops = []
    for n in lengths:
        part = make(shape, min(n, len(demo.actions))).actions
        if part != demo.actions[: len(part)]:
            raise ValueError(f"{shape}: the demonstration of {n} actions is not a prefix")
        if len(part) not in stops:
            stops.append(len(part))
    return stops


def online_task(task: tuple[str, int, str, tuple[int, ...], str, int]) -> list[dict[str, Any]]:
    """Online runs to the longest length, on a backend (shape, length, accounting,
    lengths, backend, repeats) -> a row per length: the mean timesteps and attractors of
    an action so far and of the last tenth of the actions before it, the median over the
    `repeats` runs of the mean wall time of an action and of the last tenth's median
    latency (and its worst), the machine's build time, the load and the peak RSS after
    the n-th action of the first run.
    RuntimeError if the runs differ in timesteps (the machine is deterministic)."""
    shape, length, accounting, lengths, backend, repeats = task
    from neuroceril.inference.infer import explain

    kb, demo = _kb(), make(shape, length)
    stops = whole_lengths(shape, lengths, demo)
    # Untimed: a fresh process's first actions warm Python's and the engine's caches.
    _online_run(kb, demo, accounting, backend, False, upto=2)
    load0 = common.load_average()
    runs = [_online_run(kb, demo, accounting, backend, i == 0) for i in range(max(1, repeats))]
    if any(r["steps"] != runs[0]["steps"] for r in runs):
        raise RuntimeError(f"online {shape} on {backend}: repeats differ in timesteps")
    online = runs[0]["online"]
    agrees = online.trees == explain(demo, kb, accounting=accounting).trees
    steps, attractors = runs[0]["steps"], runs[0]["attractors"]
    out = []
    for n in stops:
        lo = max(0, n - max(1, n // 10))
        out.append(
            {
                "kind": "online",
                "shape": shape,
                "backend": backend,
                "accounting": accounting,
                "act": n,
                "ok": True,
                "agrees_with_batch": agrees,
                "repeats": len(runs),
                "mean_timesteps": sum(steps[:n]) / n,
                "mean_attractors": sum(attractors[:n]) / n,
                "step_timesteps": statistics.mean(steps[lo:n]),
                "mean_wall_ms": statistics.median(1e3 * sum(r["wall"][:n]) / n for r in runs),
                "latency_wall_ms": statistics.median(
                    1e3 * statistics.median(r["wall"][lo:n]) for r in runs
                ),
                "latency_max_ms": max(1e3 * max(r["wall"][lo:n]) for r in runs),
                "build_s": statistics.median(r["build_s"] for r in runs),
                "ns_units": online.run.sizes.get("ns", 0),
                "load": max(load0, common.load_average()),
                # The first timed run's peak after action n (the untimed warm-up's is
                # below it: two actions).
                "rss_mb": runs[0]["rss"][n - 1],
            }
        )
    return out


def baseline_task(task: tuple[str, int, int]) -> dict[str, Any]:
    """The exhaustive baseline on one demonstration: its chart's size and exact cover
    counts, then its covers enumerated up to `max_covers` (CPU times beside)."""
    shape, length, max_covers = task
    from neuroceril.inference.baseline import build_chart, explain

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
        "enumerate_cpu_s": time.process_time() - c0,
        "rss_mb": common.rss_mb(),
    }


def _fresh(fn: Any, tasks: list[Any], desc: str) -> list[Any]:
    """Run each task in a fresh process, one at a time (so that each peak RSS is its
    own and runs do not share the CPU), under a progress bar. A task that raises gives
    a row that says so (ok False, its error), and the others still run."""
    ctx = mp.get_context("spawn")
    out = []
    with common.progress(tasks, desc=desc) as bar:
        for t in bar:
            bar.set_postfix_str(" ".join(map(str, t[:4])))
            with ctx.Pool(1, maxtasksperchild=1) as pool:
                try:
                    out.append(pool.apply(fn, (t,)))
                except Exception as err:  # noqa: BLE001 - reported in the result
                    kind = {batch_task: "batch", online_task: "online"}.get(fn, "baseline")
                    backend = t[4] if kind == "online" else (t[3] if kind == "batch" else "")
                    out.append(
                        {
                            "kind": kind,
                            "shape": t[0],
                            "backend": backend,
                            "accounting": t[2] if kind != "baseline" else "",
                            "act": t[1],
                            "ok": False,
                            "error": f"{type(err).__name__}: {err}",
                        }
                    )
    return out


# ------------------------------------------------------------------------ report
def flatness(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per shape, backend, accounting and mode (batch, online): each per-action count at
    each length. Batch: timesteps and attractors per action net of the same world with
    no action (`*_net`, what an action adds) and whole (`*_whole`), the wall time per
    action net likewise (context), the peak RSS and its growth per action; online: the
    mean timesteps and attractors of an action so far and its mean wall time."""
    out = []
    batch = [r for r in results if r["kind"] == "batch" and r["ok"]]
    for key in sorted({(r["shape"], r["backend"], r["accounting"]) for r in batch}):
        mine = sorted(
            (r for r in batch if (r["shape"], r["backend"], r["accounting"]) == key),
            key=lambda r: r["act"],
        )
        zero = next((r for r in mine if r["act"] == 0), None)
        rows = [r for r in mine if r["act"] > 0]
        if not rows:
            continue

        def per(k: str, net: bool, rows: list[dict[str, Any]] = rows, zero: Any = zero):
            base = zero[k] if (net and zero is not None) else 0
            return [(r[k] - base) / r["act"] for r in rows]

        entry = {"shape": key[0], "backend": key[1], "accounting": key[2], "mode": "batch"}
        entry["lengths"] = [r["act"] for r in rows]
        for k in ("timesteps", "attractors", "wall_s"):
            entry[f"{k}_whole"] = per(k, False)
            entry[f"{k}_net"] = per(k, True)
        rss = [r["rss_mb"] for r in rows]
        entry["rss_mb"] = rss
        entry["rss_mb_per_action"] = (rss[-1] - rss[0]) / max(1, rows[-1]["act"] - rows[0]["act"])
        entry["load"] = max(r["load"] for r in mine)
        out.append(entry)
    online = [r for r in results if r["kind"] == "online" and r["ok"]]
    for key in sorted({(r["shape"], r["backend"], r["accounting"]) for r in online}):
        rows = sorted(
            (r for r in online if (r["shape"], r["backend"], r["accounting"]) == key),
            key=lambda r: r["act"],
        )
        entry = {"shape": key[0], "backend": key[1], "accounting": key[2], "mode": "online"}
        entry["lengths"] = [r["act"] for r in rows]
        entry["timesteps_net"] = [r["mean_timesteps"] for r in rows]
        entry["attractors_net"] = [r["mean_attractors"] for r in rows]
        entry["wall_s_net"] = [r["mean_wall_ms"] / 1e3 for r in rows]
        entry["rss_mb"] = [r["rss_mb"] for r in rows]
        entry["rss_mb_per_action"] = (entry["rss_mb"][-1] - entry["rss_mb"][0]) / max(
            1, rows[-1]["act"] - rows[0]["act"]
        )
        entry["build_s"] = rows[0]["build_s"]
        entry["load"] = max(r["load"] for r in rows)
        out.append(entry)
    return out


def verdict(e: dict[str, Any]) -> tuple[bool, float, str]:
    """A flatness entry's verdict on its counts: (flat, worst spread, the count worst
    spread): timesteps and attractors per action (net), each within FLAT. One length
    shows no trend, so it is no evidence of flatness."""
    keys = ["timesteps_net", "attractors_net"]
    worst_key = max(keys, key=lambda k: common.spread(e[k]))
    worst = common.spread(e[worst_key])
    return worst <= FLAT and len(e["lengths"]) > 1, worst, worst_key.replace("_net", "")


def _flatness_section(results: list[dict[str, Any]]) -> tuple[list[str], int, int]:
    """The flatness table (counts judged, RSS and wall time beside) and how many series
    of how many are flat."""
    rows, flat = [], 0
    entries = flatness(results)
    for e in entries:
        ok, worst, what = verdict(e)
        flat += ok
        said = "yes" if ok else (f"no ({what} {worst:.0%})" if len(e["lengths"]) > 1 else "-")
        rss = f"{1e3 * e['rss_mb_per_action']:,.0f}"
        rows.append(
            [
                e["mode"],
                e["shape"],
                e["backend"],
                e["accounting"],
                f"{e['lengths'][0]}-{e['lengths'][-1]}",
                common.value_range(e["timesteps_net"]),
                common.value_range(e["attractors_net"], fmt="{:,.2f}"),
                said,
                rss,
                common.value_range(e["wall_s_net"], 1e3, "{:,.2f}"),
                f"{e['load']:.1f}",
            ]
        )
    lines = [
        "## Flatness: what an action costs, from the shortest to the longest",
        "",
        "Each cell: the least-most value over the lengths and the spread (most / least "
        f"- 1); flat if timesteps and attractors per action spread at most {FLAT:.0%}. "
        "Batch: net of the same world with no action, per action; online: the mean of "
        "the actions so far. RSS kB/action: the peak RSS's growth per action from the "
        "shortest length to the longest (batch: each length's fresh process; online: the "
        "one process after each length's last action). Wall ms/action: the median of "
        "the repeated runs, net like the counts (context: the load is beside).",
        "",
        *common.table(
            [
                "mode",
                "shape",
                "backend",
                "accounting",
                "actions",
                "timesteps/action",
                "attractors/action",
                "flat",
                "RSS kB/action",
                "wall ms/action",
                "load",
            ],
            rows,
            "llllrrrlrrr",
        ),
        "",
        f"Flat by counts in {flat} of {len(entries)} series.",
        "",
    ]
    return lines, flat, len(entries)


def failures(results: list[dict[str, Any]]) -> list[str]:
    """Every run that stopped or whose explanation disagrees with its reference (the
    baseline's for batch, the batch's for online, the emulator's counts for the
    network), one line each."""
    out = []
    emulated = {
        (r["shape"], r["accounting"], r["act"]): r
        for r in results
        if r["kind"] == "batch" and r["backend"] == "emulated" and r["ok"]
    }
    for r in results:
        what = f"{r['kind']} {r['shape']} {r['backend']} {r['accounting']} {r['act']} actions"
        if not r.get("ok", True):
            out.append(f"{what}: stopped: {r.get('error')}")
        elif r.get("agrees_with_baseline") is False:
            out.append(f"{what}: its explanation is not the baseline's")
        elif r.get("agrees_with_batch") is False:
            out.append(f"{what}: its explanation is not the batch run's")
        elif r["kind"] == "batch" and r["backend"] != "emulated":
            ref = emulated.get((r["shape"], r["accounting"], r["act"]))
            if ref is not None and any(r[k] != ref[k] for k in _COUNTS):
                out.append(f"{what}: its counts are not the emulator's")
    return out


def markdown(results: list[dict[str, Any]], settings: dict[str, Any]) -> list[str]:
    """The result's body: flatness (the verdict), then every batch run, every online
    summary, the exhaustive baseline, and what failed."""
    lines, _, _ = _flatness_section(results)
    batch = sorted(
        (r for r in results if r["kind"] == "batch" and r["ok"]),
        key=lambda r: (r["shape"], r["backend"], r["accounting"], r["act"]),
    )
    lines += [
        "## Batch runs",
        "",
        "Each in a fresh process; counts of the inference window (from `begin`; setup "
        "apart), the namespace space's size (the network's, sized by infer.sizes_for), "
        f"the peak RSS, and the window's wall time per action, median of {settings['repeats']} "
        "runs.",
        "",
        *common.table(
            [
                "shape",
                "backend",
                "accounting",
                "act",
                "= baseline",
                "timesteps",
                "setup",
                "attractors",
                "transitions",
                "bindings",
                "namespaces",
                "timesteps/action",
                "ns units",
                "RSS MB",
                "wall ms/action",
                "load",
            ],
            (
                [
                    r["shape"],
                    r["backend"],
                    r["accounting"],
                    r["act"],
                    r["agrees_with_baseline"],
                    r["timesteps"],
                    r["setup_timesteps"],
                    r["attractors"],
                    r["transitions"],
                    r["bindings"],
                    r["namespaces"],
                    f"{r['timesteps'] / max(1, r['act']):,.0f}",
                    r["ns_units"],
                    f"{r['rss_mb']:,.0f}",
                    f"{1e3 * r['wall_s'] / max(1, r['act']):,.2f}",
                    f"{r['load']:.1f}",
                ]
                for r in batch
            ),
            "lllrlrrrrrrrrrrr",
        ),
        "",
    ]
    online = sorted(
        (r for r in results if r["kind"] == "online" and r["ok"]),
        key=lambda r: (r["shape"], r["backend"], r["accounting"], r["act"]),
    )
    if online:
        lines += [
            "## Online: an action at a time",
            "",
            "At the batch demonstrations' lengths (whole tasks: a task cut short weighs "
            "its first actions more): the mean over the actions so far; last tenth: the "
            "mean timesteps and the median wall time (latency) of the last tenth of the "
            "actions before the length, and its worst. Build: the machine's (sized for "
            "4,096 actions on the network). Wall times: median of the repeated runs.",
            "",
            *common.table(
                [
                    "shape",
                    "backend",
                    "accounting",
                    "act",
                    "= batch",
                    "timesteps/action",
                    "attractors/action",
                    "last tenth timesteps",
                    "wall ms/action",
                    "latency ms",
                    "worst ms",
                    "build s",
                    "RSS MB",
                    "load",
                ],
                (
                    [
                        r["shape"],
                        r["backend"],
                        r["accounting"],
                        r["act"],
                        r["agrees_with_batch"],
                        f"{r['mean_timesteps']:,.0f}",
                        f"{r['mean_attractors']:,.2f}",
                        f"{r['step_timesteps']:,.0f}",
                        f"{r['mean_wall_ms']:,.2f}",
                        f"{r['latency_wall_ms']:,.2f}",
                        f"{r['latency_max_ms']:,.1f}",
                        f"{r['build_s']:.2f}",
                        f"{r['rss_mb']:,.0f}",
                        f"{r['load']:.1f}",
                    ]
                    for r in online
                ),
                "lllrlrrrrrrrrr",
            ),
            "",
        ]
    base = sorted(
        (r for r in results if r["kind"] == "baseline"), key=lambda r: (r["shape"], r["act"])
    )
    if base:

        def big(text: str) -> str:
            return text if len(text) < 16 else f"~1e{len(text) - 1}"

        lines += [
            "## The exhaustive baseline on the same demonstrations",
            "",
            "Its chart (every intention over every span) and exact counts come by dynamic "
            "programming; CERIL enumerates the covers, whose number grows exponentially "
            f"with the length: the enumeration here stops at {settings['max_covers']:,} "
            "(`capped`).",
            "",
            *common.table(
                [
                    "shape",
                    "act",
                    "chart nodes",
                    "covers",
                    "minimum covers",
                    "chart CPU s",
                    "covers enumerated",
                    "capped",
                    "enumeration CPU s",
                ],
                (
                    [
                        r["shape"],
                        r["act"],
                        r["chart_nodes"],
                        big(r["total_covers"]),
                        big(r["min_covers"]),
                        f"{r['chart_cpu_s']:.3f}",
                        r["enumerated"],
                        r["capped"],
                        f"{r['enumerate_cpu_s']:.2f}",
                    ]
                    for r in base
                ),
                "lrrrrrrlr",
            ),
            "",
        ]
    bad = failures(results)
    lines += ["## Failures", "", *([f"- {b}" for b in bad] or ["None."]), ""]
    return lines


def summary(results: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The paragraph under the picture: what the run shows, and what is weak in it."""
    entries = flatness(results)
    flat = [e for e in entries if verdict(e)[0]]
    worst = max(entries, key=lambda e: verdict(e)[1], default=None)
    worst_s = (
        f" The widest spread: {worst['mode']} {worst['shape']} {worst['backend']} "
        f"{worst['accounting']}, {verdict(worst)[1]:.1%} in {verdict(worst)[2]}."
        if worst
        else ""
    )
    bad = failures(results)
    return (
        f"Counts per action are flat in {len(flat)} of {len(entries)} series from "
        f"{min(settings['lengths']):,} to {max(settings['lengths']):,} actions.{worst_s} "
        + (
            f"{len(bad)} run(s) failed or disagreed (see Failures). "
            if bad
            else "Every explanation agreed with its reference. "
        )
        + "Weak: the demonstrations are synthetic and periodic (three shapes cycling a "
        "small pool of objects), so a cost that grows only with the variety of a long run "
        "would not show; the network's runs are shorter than the emulator's "
        f"(batch to {settings['neural_max']} actions, online "
        + (f"to {settings['online_neural_max']}" if settings["online_neural_max"] else "not at all")
        + ") and count the same timesteps by construction, so they add RSS and "
        "the namespace space's growth rather than a second opinion on timesteps; wall "
        "times are medians on a shared 2-core machine and are context only."
    )


def plot(results: list[dict[str, Any]]) -> Any:
    """Six panels against length: timesteps and attractors per action (the verdict),
    peak RSS, batch and online wall time per action (context), the baseline's covers."""
    fig, ax = common.figure(15, 9, 2, 3)
    styles = {"paper": "-", "lean": "--"}
    colors = {s: f"C{i}" for i, s in enumerate(SHAPES)}
    marks = {"emulated": "o", "neural": "s"}
    for e in flatness(results):
        kw = dict(
            color=colors.get(e["shape"], "k"),
            ls=styles.get(e["accounting"], "-") if e["mode"] == "batch" else ":",
            marker=marks.get(e["backend"], "x"),
            ms=4,
        )
        label = f"{e['shape']}, {e['accounting']}, {e['backend']}, {e['mode']}"
        x = e["lengths"]
        ax[0].plot(x, e["timesteps_net"], label=label, **kw)
        ax[1].plot(x, e["attractors_net"], label=label, **kw)
        ax[2].plot(x, e["rss_mb"], label=label, **kw)  # batch: fresh processes; online: one
        ax[3 if e["mode"] == "batch" else 4].plot(
            x, [1e3 * v for v in e["wall_s_net"]], label=label, **kw
        )
    base = [r for r in results if r["kind"] == "baseline" and r["ok"]]
    for shape in sorted({r["shape"] for r in base}):
        rows = sorted((r for r in base if r["shape"] == shape), key=lambda r: r["act"])
        ax[5].plot(
            [r["act"] for r in rows],
            [r["log10_covers"] for r in rows],
            color=colors.get(shape, "k"),
            marker="^",
            label=shape,
        )
    titles = [
        ("Timesteps per action (batch net; online mean)", "timesteps / action"),
        ("Attractors learned per action (memory)", "attractors / action"),
        ("Peak RSS (batch: each run's process; online: after n actions)", "MB"),
        ("Batch wall time per action, median (context)", "ms / action"),
        ("Online wall time per action, median (context)", "ms / action"),
        ("Exhaustive baseline: covers", "log10 covers"),
    ]
    for a, (t, y) in zip(ax, titles):
        a.set(title=t, xlabel="demonstration length (actions)", ylabel=y, xscale="log")
        a.grid(alpha=0.3)
        a.legend(fontsize=5)
    ax[0].set(ylim=(0, None))
    ax[1].set(ylim=(0, None))
    ax[3].set(yscale="log")  # the network's actions cost some tens of the emulator's
    return fig


def distinct(shape: str, lengths: tuple[int, ...]) -> tuple[int, ...]:
    """The lengths whose demonstrations differ (a shape grows by whole tasks: drawers of
    3 and of 9 actions are both one task of 14), the first of each kept."""
    seen: dict[int, int] = {}
    for n in lengths:
        seen.setdefault(len(make(shape, n).actions), n)
    return tuple(seen.values())


def _phases(
    shapes: list[str],
    accountings: list[str],
    backends: list[str],
    lengths: tuple[int, ...],
    args: Any,
) -> list[tuple[str, Any, list]]:
    """The runs to make, phase by phase: (name, task function, tasks)."""
    # Length 0: the same world with no action, the fixed part of a batch run.
    batch_lengths = (0, *lengths)
    phases: list[tuple[str, Any, list]] = []
    for backend in backends:
        top = max(lengths) if backend == "emulated" else args.neural_max
        phases.append(
            (
                f"batch, {backend}",
                batch_task,
                [
                    (s, n, a, backend, args.repeats)
                    for s in shapes
                    for a in accountings
                    for n in distinct(s, batch_lengths)
                    if n <= top
                ],
            )
        )
    if not args.no_online:
        for backend in backends:
            top = max(lengths) if backend == "emulated" else args.online_neural_max
            mine = tuple(n for n in lengths if n <= top)
            if mine:
                phases.append(
                    (
                        f"online, {backend}",
                        online_task,
                        [
                            (s, max(mine), a, mine, backend, args.repeats)
                            for s in shapes
                            for a in accountings
                        ],
                    )
                )
    phases.append(
        (
            "baseline",
            baseline_task,
            [(s, n, args.max_covers) for s in shapes for n in distinct(s, lengths)],
        )
    )
    return phases


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = common.parser(
        __doc__,
        NAME,
        quick="lengths 10,30,100,300,1000 on the emulator, the network's batch runs to 100 "
        "actions and no online runs on it (about 10 minutes)",
    )
    p.add_argument("--lengths", default=",".join(map(str, DEFAULT_LENGTHS)))
    p.add_argument("--shapes", default=",".join(SHAPES))
    p.add_argument("--accountings", default="paper,lean")
    common.add_backends(p, BACKENDS, BACKENDS)
    p.add_argument(
        "--neural-max",
        type=int,
        default=1000,
        help="the network's batch runs up to this length (default 1000)",
    )
    p.add_argument(
        "--online-neural-max",
        type=int,
        default=1000,
        help="the network's online runs up to this length (default 1000; 0: none)",
    )
    p.add_argument(
        "--repeats", type=int, default=3, help="runs of each measurement (median wall time)"
    )
    p.add_argument("--no-online", action="store_true")
    p.add_argument("--max-covers", type=int, default=100_000)
    args = p.parse_args(argv)
    if args.quick:
        args.neural_max, args.online_neural_max = min(args.neural_max, 100), 0
    from neuroceril.inference.infer import ACCOUNTINGS

    lengths = tuple(common.listed(p, "--lengths", args.lengths, kind=int))
    if min(lengths) < 1:
        p.error("--lengths: each at least 1")
    shapes = common.listed(p, "--shapes", args.shapes, SHAPES)
    accountings = common.listed(p, "--accountings", args.accountings, tuple(ACCOUNTINGS))
    backends = common.listed(p, "--backends", args.backends, BACKENDS)
    settings = {
        "lengths": list(lengths),
        "repeats": args.repeats,
        "neural_max": args.neural_max if "neural" in backends else 0,
        "online_neural_max": args.online_neural_max if "neural" in backends else 0,
        "max_covers": args.max_covers,
    }
    report = common.Report(
        NAME,
        "Cost against demonstration length",
        argv,
        settings=f"shapes {', '.join(shapes)}; accountings {', '.join(accountings)}; "
        f"lengths {', '.join(map(str, lengths))}; the network's batch runs to "
        f"{settings['neural_max']} actions, online to {settings['online_neural_max']}; "
        f"{args.repeats} runs of each measurement" + (" (--quick)" if args.quick else "") + ".",
    )
    results: list[dict[str, Any]] = []
    for name, fn, tasks in _phases(shapes, accountings, backends, lengths, args):
        for res in _fresh(fn, tasks, name):
            results += res if isinstance(res, list) else [res]
        # After each phase, so that a run stopped later keeps what it measured.
        path = report.write(
            args.out, markdown(results, settings), summary(results, settings), plot(results)
        )
    print(path.read_text())
    return 1 if failures(results) else 0


if __name__ == "__main__":
    sys.exit(main())
