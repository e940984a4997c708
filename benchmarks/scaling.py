#!/usr/bin/env python3
"""Cost against demonstration length, from 10 to 1,000 actions and past.

    python3 benchmarks/scaling.py [--lengths 10,30,100,300,1000] [--shapes discards,towers,drawers]
        [--accountings paper,lean] [--rounds 3] [--emulated-rounds 5] [--repeat 1]
        [--neural paper:1000,lean:1000] [--online-neural paper:1000,lean:1000]
        [--neural-repeat 1] [--no-online]
        [--max-covers 100000] [--out out/scaling] [--quick]

``--quick`` is the flatness check alone (10, 100 and 1,000 actions of discards, the paper
accounting). The report opens with a verdict per series: the CPU time per action at
1,000 actions over that at 10 and at 100, and the worst spread against the 10% bound.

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
  attractors, transitions, bindings, namespaces, CPU and wall time (each batch of the
  window at its fastest of every run of --rounds rounds, summed: `_segment_minima`;
  the same among the runs a probe found the core at its nominal speed in, and, judged,
  at the expected fastest of one such run drawn from each round, the same draws at
  every length: `_clean_minima` and host_probe; and the fastest whole run, see `fastest` and
  MIN_MEASURED_S; the machine is shared, so the load is recorded) and peak RSS; the
  explanation is checked against the baseline's;
* online, emulated (OnlineInference, no action cap on the paper accounting): each
  action's latency (CPU and wall) and timesteps, summarised at each of the batch
  demonstrations' lengths (whole tasks: `whole_lengths`) as the mean
  over the actions so far (each action at its fastest run of the rounds, and the
  fastest whole run) and the median
  over the last tenth of the actions before it; on the network too, up to
  --online-neural;
* batch, neural, up to the lengths --neural gives each accounting: the same counts
  (which must equal the emulator's), CPU time per action and the namespace space's
  size (sized by infer.sizes_for: it grows with the run, about 30-36 namespaces an
  action, times the names a binding can be made under);
* the exhaustive CERIL-style baseline (neuroceril.inference.baseline) on the same demonstrations:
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
import math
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
sys.path.insert(0, str(ROOT / "benchmarks"))

import host_probe  # noqa: E402
from neuroceril.formats.demo import Action, Change, Demo, write_demo  # noqa: E402

DEFAULT_LENGTHS = (10, 30, 100, 300, 1000)
# A length's runs are repeated until their measured windows add up to this much CPU
# time (at most MAX_RUNS runs), the fastest kept: one run of 10 emulated actions lasts
# about 20 ms, where a scheduler tick or a slow moment of the host is 10% or more.
MIN_MEASURED_S = 1.0
MAX_RUNS = 200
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
def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _kb():
    from neuroceril.formats.data import kb_path
    from neuroceril.formats.kb import load_kb

    return load_kb(kb_path("il"))


class _Clock:
    """A progress callback that reads the clocks after each batch of timesteps the
    machine runs (PROGRESS_BATCH, the last of a feed shorter), so that a run's window
    can be cut into segments of the same timesteps in every round (see `fastest`). It
    probes the core there when a probe is due (host_probe), and keeps the probe out of
    the segments: a mark is (steps, CPU and wall time at the batch's end, and where the
    next segment starts)."""

    def __init__(self) -> None:
        c, w = time.process_time(), time.perf_counter()
        self.marks: list[tuple[int, float, float, float, float]] = [(0, c, w, c, w)]

    def __call__(self, steps: int) -> None:
        c, w = time.process_time(), time.perf_counter()
        host_probe.tick()
        self.marks.append((steps, c, w, time.process_time(), time.perf_counter()))

    def paused(self, start: int = 0) -> tuple[float, float]:
        """The CPU and wall time spent probing from mark `start` on."""
        ms = self.marks[start:]
        return sum(m[3] - m[1] for m in ms), sum(m[4] - m[2] for m in ms)

    def window(self, cpu_s: float, wall_s: float) -> dict[str, list] | None:
        """The inference window's segments: each batch after the setup's feed (which ends
        at the program's first read, in a batch shorter than PROGRESS_BATCH), then what
        the window's CPU time `cpu_s` (wall `wall_s`, the probes out) holds besides
        (the machine's own Python before and after its engine calls) as one more
        segment, each with its span of wall time (`seg_t0`, `seg_t1`). None if no batch
        ends the setup."""
        from neuroceril.vm.machine import PROGRESS_BATCH

        ends = [i for i, m in enumerate(self.marks) if i and m[0] < PROGRESS_BATCH]
        if not ends:
            return None
        start = ends[0]
        # explain reports 0 timesteps where its inference clock starts, after the setup's
        # bookkeeping: cutting there keeps that out of the first segment (it made the
        # segments add up to more than the window).
        if start + 1 < len(self.marks) and self.marks[start + 1][0] == 0:
            start += 1
        marks = self.marks[start:]
        steps = [b[0] for b in marks[1:]]
        cpu = [b[1] - a[3] for a, b in zip(marks, marks[1:])]
        wall = [b[2] - a[4] for a, b in zip(marks, marks[1:])]
        t0 = [a[4] for a in marks[:-1]] + [marks[0][2]]
        t1 = [b[2] for b in marks[1:]] + [marks[-1][2]]
        cpu.append(max(0.0, cpu_s - sum(cpu)))
        wall.append(max(0.0, wall_s - sum(wall)))
        return {
            "seg_steps": [*steps, 0],
            "seg_cpu": cpu,
            "seg_wall": wall,
            "seg_t0": t0,
            "seg_t1": t1,
        }


def _probed(w: dict[str, list] | None) -> dict[str, list] | None:
    """A run's segments with each one's probe (`seg_probe`: host_probe.around) in place
    of its span of wall time."""
    if w is None:
        return None
    w["seg_probe"] = host_probe.current().around(list(zip(w.pop("seg_t0"), w.pop("seg_t1"))))
    return w


def _runs_record(windows: list[dict[str, list] | None], n: int | None = None) -> dict[str, Any]:
    """Every run's segments (the first `n` of each), their times and probes, for
    `fastest` to take each at its fastest clean run; the fastest probe of the task."""
    cut = [w for w in windows if w is not None]
    if not cut or any(w["seg_steps"][:n] != cut[0]["seg_steps"][:n] for w in cut):
        return {}
    return {
        "runs_cpu": [w["seg_cpu"][:n] for w in cut],
        "runs_wall": [w["seg_wall"][:n] for w in cut],
        "runs_probe": [w["seg_probe"][:n] for w in cut],
        "probe_nominal_s": host_probe.current().nominal(),
    }


def batch_task(task: tuple[str, int, str, str, int]) -> dict[str, Any]:
    """Batch runs in this (fresh) process: (shape, length, accounting, backend, repeats)
    -> the counts, the fastest run's times, the number of runs and the peak RSS. It makes
    `repeats` runs, and more while their inference windows add up to less than
    MIN_MEASURED_S of CPU time."""
    shape, length, accounting, backend, repeats = task
    from neuroceril.inference.baseline import explain as baseline
    from neuroceril.inference.infer import explain
    from neuroceril.vm.machine import MachineError

    kb, demo = _kb(), make(shape, length)
    # Untimed, so that no timed run is a fresh process's first (its first calls, warming
    # Python's and the engine's caches, cost a short run a tenth).
    explain(make(shape, 0), kb, backend, accounting=accounting)
    best: dict[str, Any] | None = None
    runs, measured = 0, 0.0
    windows: list[dict[str, list] | None] = []
    host_probe.reset().take()
    while runs < repeats or (measured < MIN_MEASURED_S and runs < MAX_RUNS):
        runs += 1
        c0, w0 = time.process_time(), time.perf_counter()
        clock = _Clock()
        try:
            inf = explain(demo, kb, backend, accounting=accounting, progress=clock)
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
        # build, the program's setup and the trees read back after it are apart, and so
        # are the probes.
        start = next((i for i, m in enumerate(clock.marks) if i and m[0] == 0), 0)
        in_cpu, in_wall = clock.paused(start)
        all_cpu, all_wall = clock.paused()
        run = {
            "cpu_s": inf.cpu_seconds.get("inference", cpu) - in_cpu,
            "wall_s": inf.seconds.get("inference", wall) - in_wall,
            "total_cpu_s": cpu - all_cpu,
            "total_wall_s": wall - all_wall,
            "build_s": inf.seconds.get("build", 0.0),
            "setup_s": inf.seconds.get("setup", 0.0),
        }
        windows.append(clock.window(run["cpu_s"], run["wall_s"]))
        host_probe.take()
        measured += run["cpu_s"]
        if best is None or run["cpu_s"] < best["cpu_s"]:
            best = {**run, "inf": inf}
    assert best is not None
    best["runs"] = runs
    windows = [_probed(w) for w in windows]
    segments = _least_segments(windows)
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
        **(segments or {}),
        **_runs_record(windows),
        "ns_units": inf.run.sizes.get("ns", 0),
        "mem_units": inf.run.sizes.get("mem", 0),
        "rss_mb": _rss_mb(),
        "load": os.getloadavg()[0],
    }


def _online_run(
    kb: Any, demo: Demo, accounting: str, backend: str, keep: bool, upto: int | None = None
) -> dict[str, Any]:
    """One OnlineInference over the demonstration's first `upto` actions (all if None):
    its build time and RSS, each action's CPU time, wall time and timesteps, and (if
    `keep`) the inference itself."""
    from neuroceril.inference.infer import OnlineInference

    w0 = time.perf_counter()
    # The bridge's machine: no cap on the paper accounting, memories for 4,096 actions.
    online = OnlineInference(kb, demo.objects, backend, accounting=accounting)
    run: dict[str, Any] = {"build_s": time.perf_counter() - w0, "build_rss_mb": _rss_mb()}
    run["cpu"], run["wall"], run["steps"], run["t0"] = [], [], [], []
    for a in demo.actions[:upto]:
        c0, w0 = time.process_time(), time.perf_counter()
        online.observe(a)
        run["cpu"].append(time.process_time() - c0)
        run["wall"].append(time.perf_counter() - w0)
        run["t0"].append(w0)
        run["steps"].append(online.step_metrics["timesteps"])
        host_probe.tick()  # between actions, out of their times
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
    ValueError: the makers grow a demonstration by appending tasks)."""
    stops = []
    for n in lengths:
        part = make(shape, min(n, len(demo.actions))).actions
        if part != demo.actions[: len(part)]:
            raise ValueError(f"{shape}: the demonstration of {n} actions is not a prefix")
        stops.append(len(part))
    return stops


def online_task(task: tuple[str, int, str, tuple[int, ...], str, int]) -> list[dict[str, Any]]:
    """Online runs to the longest length, on a backend (shape, length, accounting,
    lengths, backend, repeats): the machine's build time and RSS, then at each length the
    mean cost of an action so far (CPU, wall, timesteps), and the latency of the last
    tenth of the actions before it (median and worst). Each length takes the run whose
    mean CPU time so far is the least (as batch takes the fastest run), of `repeats` runs
    to the longest length and of more to that length alone while they add up to less than
    MIN_MEASURED_S: 10 emulated actions last about 20 ms, so one scheduler tick moves
    their mean by 10%."""
    shape, length, accounting, lengths, backend, repeats = task
    from neuroceril.inference.infer import explain

    kb, demo = _kb(), make(shape, length)
    stops = whole_lengths(shape, lengths, demo)
    _online_run(kb, demo, accounting, backend, False, upto=2)  # untimed, as batch_task's
    host_probe.reset().take()
    runs = [_online_run(kb, demo, accounting, backend, i == 0) for i in range(max(1, repeats))]
    online = runs[0]["online"]
    agrees = online.trees == explain(demo, kb, accounting=accounting).trees
    at: dict[int, list[dict[str, Any]]] = {}
    for n in stops:
        mine = list(runs)
        while sum(sum(r["cpu"][:n]) for r in mine) < MIN_MEASURED_S and len(mine) < MAX_RUNS:
            mine.append(_online_run(kb, demo, accounting, backend, False, upto=n))
        if any(r["steps"][:n] != runs[0]["steps"][:n] for r in mine):
            raise RuntimeError(f"online {shape} on {backend}: repeats differ in timesteps")
        at[n] = mine
    host_probe.take()
    cut = {
        id(r): _probed(
            {
                "seg_steps": r["steps"],
                "seg_cpu": r["cpu"],
                "seg_wall": r["wall"],
                "seg_t0": r["t0"],
                "seg_t1": [t + w for t, w in zip(r["t0"], r["wall"])],
            }
        )
        for mine in at.values()
        for r in mine
    }
    out = []
    for n in stops:
        lo = max(0, n - max(1, n // 10))
        mine = at[n]
        best = min(mine, key=lambda r: sum(r["cpu"][:n]))
        cpu, wall, steps = best["cpu"], best["wall"], best["steps"]
        # Each action a segment (see `fastest`), at its fastest run.
        windows = [cut[id(r)] for r in mine]
        segments = _least_segments([{k: v[:n] for k, v in w.items()} for w in windows])
        out.append(
            {
                "kind": "online",
                "shape": shape,
                "backend": backend,
                "accounting": accounting,
                "act": n,
                "ok": True,
                "agrees_with_batch": agrees,
                "repeats": len(mine),
                "mean_cpu_ms": 1e3 * sum(cpu[:n]) / n,
                "mean_wall_ms": 1e3 * sum(wall[:n]) / n,
                "mean_timesteps": sum(steps[:n]) / n,
                "latency_cpu_ms": 1e3 * statistics.median(cpu[lo:n]),
                "latency_wall_ms": 1e3 * statistics.median(wall[lo:n]),
                "latency_max_ms": 1e3 * max(wall[lo:n]),
                "step_timesteps": statistics.mean(steps[lo:n]),
                **(segments or {}),
                **_runs_record(windows, n),
                # The runs to the longest length come first: judged at every length on
                # their first n actions, the same runs (`_clean_minima`).
                "same_runs": len(runs),
                "build_s": min(r["build_s"] for r in runs),
                "build_rss_mb": runs[0]["build_rss_mb"],
                "ns_units": online.run.sizes.get("ns", 0),
                "rss_mb": _rss_mb(),
                "load": os.getloadavg()[0],
            }
        )
    return out


def baseline_task(task: tuple[str, int, int]) -> dict[str, Any]:
    """The exhaustive baseline on one demonstration: the chart and exact counts, then
    every cover enumerated up to `max_covers`."""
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


def _fresh(fn: Any, tasks: list[Any], desc: str) -> list[Any]:
    """Run each task in a fresh process, one at a time (so that each peak RSS is its
    own and runs do not share the CPU), under a progress bar."""
    from tqdm import tqdm

    ctx = mp.get_context("spawn")
    out = []
    with tqdm(tasks, desc=desc, unit="run", file=sys.stderr) as bar:
        for t in bar:
            bar.set_postfix_str(" ".join(map(str, t[:4])))
            with ctx.Pool(1, maxtasksperchild=1) as pool:
                out.append(pool.apply(fn, (t,)))
    return out


def round_order(tasks: list[Any], k: int) -> list[Any]:
    """Round k's order of the tasks: the given order first, then a shuffle seeded by k.
    A run's place in a round can matter on this host (on 2026-12-23 the first runs of the
    network's batch phase ran 1.4x slower in each of 3 rounds), so each later round puts
    it elsewhere and its segment minima come from other places."""
    import random

    if k == 0:
        return list(tasks)
    order = list(tasks)
    random.Random(k).shuffle(order)
    return order


def fastest(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per measurement (kind, shape, backend, accounting, length) from the
    rounds' rows: the fastest (least CPU time: a batch run's window, an online run's
    mean action), with the runs of every round counted and a failure or a disagreement
    in any round kept. The probe's nominal time is the rows' (host_probe.nominal of
    every measurement's fastest probe): one for all the rows given, a phase's."""
    nominal = host_probe.nominal([r.get("probe_nominal_s", math.inf) for r in rows])
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        key = (r["kind"], r["shape"], r.get("backend"), r.get("accounting"), r["act"])
        groups.setdefault(key, []).append(r)
    out = []
    for group in groups.values():
        failed = [r for r in group if not r.get("ok", True)]
        if failed:
            out.append(failed[0])
            continue
        time_key = "mean_cpu_ms" if group[0]["kind"] == "online" else "cpu_s"
        best = dict(min(group, key=lambda r: r.get(time_key, 0.0)))
        best.update(_segment_minima(group))
        best.update(_clean_minima(group, nominal))
        for k in ("seg_steps", "seg_cpu", "seg_wall", "runs_cpu", "runs_wall", "runs_probe"):
            best.pop(k, None)
        for count in ("runs", "repeats"):
            if count in best:
                best[count] = sum(r[count] for r in group)
        for agree in ("agrees_with_baseline", "agrees_with_batch"):
            if agree in best:
                best[agree] = all(r[agree] for r in group)
        best["rounds"] = len(group)
        out.append(best)
    return out


def _least_segments(runs: list[dict[str, Any] | None]) -> dict[str, Any] | None:
    """Runs cut into the same segments (None: not cut, skipped) -> each segment at its
    least CPU and wall time over them; None if none is cut or their cuts differ."""
    cut = [r for r in runs if r is not None]
    if not cut or any(r["seg_steps"] != cut[0]["seg_steps"] for r in cut):
        return None
    least = {k: [min(v) for v in zip(*(r[k] for r in cut))] for k in ("seg_cpu", "seg_wall")}
    return {"seg_steps": cut[0]["seg_steps"], **least}


def _segment_minima(group: list[dict[str, Any]]) -> dict[str, Any]:
    """The rounds' runs of one measurement cut into the same segments (a batch run's
    batches of timesteps, an online run's actions: the run is deterministic, so segment
    k is the same work in every run), each timed at its fastest run of every round and
    summed: `cpu_s_seg` and `wall_s_seg` (batch) or `mean_cpu_ms_seg` and
    `mean_wall_ms_seg` (online, per action). A slow spell of the host then spoils the
    segments it overlaps in one round, not a whole run, if it is shorter than the rounds
    (host_probe: some last minutes). Each segment gets a draw a round; a short length's
    get more (its runs repeated while they add up to less than MIN_MEASURED_S), which
    can only make it look cheaper than a long one. Nothing if some round has no segments
    or they differ (then the fastest run stands alone)."""
    if any("seg_steps" not in r for r in group):
        return {}
    least = _least_segments(group)
    if least is None:
        return {}
    return {"seg_rounds": len(group), **_sums(group[0], least["seg_cpu"], least["seg_wall"], "seg")}


def _sums(row: dict[str, Any], cpu: list[float], wall: list[float], tag: str) -> dict[str, float]:
    """Segment times summed: a batch run's window (`cpu_s_TAG`, `wall_s_TAG`) or an online
    run's mean per action (`mean_cpu_ms_TAG`, `mean_wall_ms_TAG`)."""
    if row["kind"] == "online":
        n = max(1, len(cpu))
        return {
            f"mean_cpu_ms_{tag}": 1e3 * sum(cpu) / n,
            f"mean_wall_ms_{tag}": 1e3 * sum(wall) / n,
        }
    return {f"cpu_s_{tag}": sum(cpu), f"wall_s_{tag}": sum(wall)}


def _clean_minima(group: list[dict[str, Any]], nominal: float) -> dict[str, Any]:
    """The rounds' runs of one measurement, each segment at its fastest clean run (run
    with the core at its nominal speed, by the probes on both sides of it:
    host_probe.fastest_clean), summed: `cpu_s_clean`, `wall_s_clean` (online
    `mean_cpu_ms_clean`, `mean_wall_ms_clean`); judged, the same at the expected fastest
    of one clean run drawn from each round (host_probe.clean_draws: the same draws at
    every length) among a round's first `same_runs` runs if it says (online: the runs
    to the longest length, the same runs at every length): `cpu_s_draw`, `wall_s_draw`
    (`mean_cpu_ms_draw`, ...);
    `unconfirmed`: the share of the fastest clean time in segments with no clean run
    (taken at their fastest run); `clean_share`: the share of the runs' segments that
    were clean; `unclean_over_clean`: the median segment's fastest unclean run over its
    fastest clean one; and, over the rounds, the spread of the window (largest /
    smallest - 1) of each round's fastest runs and of its fastest clean ones
    (`round_spread_raw`, `round_spread_clean`: the rounds do the same work, so what the
    probe leaves of the first is what it does not explain). Nothing without probes."""
    if not math.isfinite(nominal) or any("runs_cpu" not in r for r in group):
        return {}
    # (cpu, wall, probes, round, same): `same` for the runs a round has at every length,
    # the first `same_runs` (online: those to the longest length; the later, shorter
    # ones run with the process warm).
    runs = [
        (c, w, p, i, k < r.get("same_runs", math.inf))
        for i, r in enumerate(group)
        for k, (c, w, p) in enumerate(zip(r["runs_cpu"], r["runs_wall"], r["runs_probe"]))
    ]
    if any(len(run[0]) != len(runs[0][0]) for run in runs) or not runs[0][0]:
        return {}
    probes = [run[2] for run in runs]
    cpu, _ = host_probe.fastest_clean([run[0] for run in runs], probes, nominal)
    wall, _ = host_probe.fastest_clean([run[1] for run in runs], probes, nominal)
    ok = [host_probe.clean(p, nominal) for p in probes]
    lacking = [k for k in range(len(cpu)) if not any(o[k] for o in ok)]
    out: dict[str, Any] = _sums(group[0], cpu, wall, "clean")
    # Judged: the same draws at every length, one of the same runs a round.
    same = [run for run in runs if run[4]]
    rounds, same_probes = [run[3] for run in same], [run[2] for run in same]
    cpu_d, _ = host_probe.clean_draws([run[0] for run in same], same_probes, rounds, nominal)
    wall_d, _ = host_probe.clean_draws([run[1] for run in same], same_probes, rounds, nominal)
    out.update(_sums(group[0], cpu_d, wall_d, "draw"))
    out["unconfirmed"] = sum(cpu[k] for k in lacking) / sum(cpu) if sum(cpu) > 0 else 0.0
    out["clean_share"] = sum(map(sum, ok)) / sum(map(len, ok))
    # The probe's discrimination: a segment's fastest unclean run over its fastest clean
    # one, where it has both (about 1 if the probe told nothing, the spells' factor if
    # it told them apart).
    ratios = [
        min(run[0][k] for run, o in zip(runs, ok) if not o[k])
        / min(run[0][k] for run, o in zip(runs, ok) if o[k])
        for k in range(len(cpu))
        if any(o[k] for o in ok) and not all(o[k] for o in ok) and cpu[k] > 0
    ]
    if ratios:
        out["unclean_over_clean"] = statistics.median(ratios)
    out["probe_nominal_ref_s"] = nominal
    if len(group) > 1:

        def window(r: dict[str, Any], clean: bool) -> float:
            if not clean:
                return sum(min(v) for v in zip(*r["runs_cpu"]))
            return sum(host_probe.fastest_clean(r["runs_cpu"], r["runs_probe"], nominal)[0])

        out["round_spread_raw"] = _spread([window(r, False) for r in group])
        out["round_spread_clean"] = _spread([window(r, True) for r in group])
    return out


# ------------------------------------------------------------------------ report
FLAT = 0.10  # the bound: per-action costs within 10% from 10 to 1,000 actions


def _spread(vals: list[float]) -> float:
    """max / min - 1 of positive values (0 for fewer than two)."""
    vals = [v for v in vals if v > 0]
    return max(vals) / min(vals) - 1 if len(vals) > 1 else 0.0


def flatness(results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per shape, backend, accounting and mode (batch, online): each per-action cost at
    each length, and its spread over the lengths. Batch costs are given whole (a run's
    count over its actions) and net of the same world with no action (the run's fixed
    part: reading the world, `begin`, TRACE of nothing), which is what an action adds;
    online ones are the mean over the actions so far. Memory: attractors net of the
    empty run per action, and the peak RSS's growth per action."""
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
        timed = ["timesteps", "cpu_s", "wall_s", "attractors"]
        if all("cpu_s_seg" in r for r in mine):
            timed += ["cpu_s_seg", "wall_s_seg"]
        for tag in ("clean", "draw"):
            if all(f"cpu_s_{tag}" in r for r in mine):
                timed += [f"cpu_s_{tag}", f"wall_s_{tag}"]
        for k in timed:
            entry[f"{k}_whole"] = per(k, False)
            entry[f"{k}_net"] = per(k, True)
        rss = [r["rss_mb"] for r in rows]
        entry["rss_mb"] = rss
        entry["rss_mb_per_action"] = (rss[-1] - rss[0]) / max(1, rows[-1]["act"] - rows[0]["act"])
        out.append(entry)
    online = [r for r in results if r["kind"] == "online"]
    for key in sorted({(r["shape"], r["backend"], r["accounting"]) for r in online}):
        rows = sorted(
            (r for r in online if (r["shape"], r["backend"], r["accounting"]) == key),
            key=lambda r: r["act"],
        )
        entry = {"shape": key[0], "backend": key[1], "accounting": key[2], "mode": "online"}
        entry["lengths"] = [r["act"] for r in rows]
        entry["timesteps_net"] = [r["mean_timesteps"] for r in rows]
        entry["cpu_s_net"] = [r["mean_cpu_ms"] / 1e3 for r in rows]
        entry["wall_s_net"] = [r["mean_wall_ms"] / 1e3 for r in rows]
        if all("mean_cpu_ms_seg" in r for r in rows):
            entry["cpu_s_seg_net"] = [r["mean_cpu_ms_seg"] / 1e3 for r in rows]
            entry["wall_s_seg_net"] = [r["mean_wall_ms_seg"] / 1e3 for r in rows]
        for tag in ("clean", "draw"):
            if all(f"mean_cpu_ms_{tag}" in r for r in rows):
                entry[f"cpu_s_{tag}_net"] = [r[f"mean_cpu_ms_{tag}"] / 1e3 for r in rows]
                entry[f"wall_s_{tag}_net"] = [r[f"mean_wall_ms_{tag}"] / 1e3 for r in rows]
        entry["latency_ms"] = [r["latency_wall_ms"] for r in rows]
        entry["rss_mb"] = [r["rss_mb"] for r in rows]
        entry["build_s"] = rows[0]["build_s"]
        entry["build_rss_mb"] = rows[0]["build_rss_mb"]
        out.append(entry)
    return out


def _ratio(e: dict[str, Any], key: str, base: int | None = None) -> float | None:
    """The per-action cost at the longest length over that at the length nearest
    `base` actions (the demonstrations come out at about the length asked: 99 for 100),
    or at the shortest if `base` is None, in a flatness entry; None if that is the
    longest itself."""
    lengths, vals = e["lengths"], e.get(key, [])
    if len(vals) < 2:
        return None
    i = 0 if base is None else min(range(len(lengths)), key=lambda j: abs(lengths[j] - base))
    if i == len(vals) - 1 or vals[i] <= 0:
        return None
    return vals[-1] / vals[i]


# The segment times a verdict can judge, most trusted first: `draw`, each segment at
# the expected fastest of one clean run a round (the same draws at every length); `clean`,
# at its fastest clean run of all runs; `seg` (raw), at its fastest run.
JUDGED = ("_draw", "_clean", "_seg")
ALL_CLEAN = ("_clean", "_seg")
RAW = ("_seg",)


def _timed(e: dict[str, Any], what: str, tags: tuple[str, ...] = JUDGED) -> str:
    """The key of a flatness entry's per-action time `what` (cpu_s, wall_s): the first
    of `tags` that every length has, else the fastest run."""
    for tag in tags:
        if f"{what}{tag}_net" in e:
            return f"{what}{tag}_net"
    return f"{what}_net"


def _per_ms(seconds: float | None, n: float) -> str:
    """seconds over n, in ms ('-' if not measured)."""
    return "-" if seconds is None else f"{1e3 * seconds / n:.2f}"


def _fmt_ratio(r: float | None) -> str:
    return "-" if r is None else f"{r:.2f}x"


def _range(vals: list[float], scale: float = 1.0, fmt: str = "{:,.0f}") -> str:
    if not vals:
        return "-"
    lo, hi = min(vals) * scale, max(vals) * scale
    return f"{fmt.format(lo)}-{fmt.format(hi)} ({_spread(vals):.1%})"


def _verdict(e: dict[str, Any], tags: tuple[str, ...] = JUDGED) -> tuple[bool, float, str]:
    """A flatness entry's verdict on its segment times of `tags` (_timed): (flat, worst
    spread, the key of the worst). Timesteps, CPU and wall time, and (batch) attractors;
    one length shows no trend, so it is no evidence of flatness."""
    keys = ["timesteps_net", _timed(e, "cpu_s", tags), _timed(e, "wall_s", tags)]
    if e["mode"] == "batch":
        keys.append("attractors_net")
    worst_key = max(keys, key=lambda k: _spread(e[k]))
    worst = _spread(e[worst_key])
    return worst <= FLAT and len(e["lengths"]) > 1, worst, worst_key


def _flatness_section(results: list[dict[str, Any]]) -> list[str]:
    """The report's flatness table and verdicts: judged times, fastest clean and raw beside."""
    lines = [
        "## Flatness: the cost of an action, from the shortest to the longest",
        "",
        "Each cell: the smallest-largest value over the lengths, and the spread (largest / "
        f"smallest - 1; flat if at most {FLAT:.0%}). Batch, net: the run's count less that "
        "of the same world with no action (reading the world, `begin`, an empty TRACE), "
        "per action; whole: the run's count per action. Online: the mean over the actions "
        "so far. Attractors net per action stand for memory: flat means linear.",
        "",
        "Times judged: each segment at the expected fastest of one run drawn from each "
        "round among those with the core at its nominal speed, by the probes on both sides "
        "of it (see the next section), summed: the same draws at every length, though a "
        "short length has more runs a round (host_probe.clean_draws). `fastest clean`: each "
        "segment at its fastest such run of all runs (the judged times before 2026-12-24, "
        "later), which favours the lengths with more runs. `raw`: each segment at its "
        "fastest run, probes or not. CPU longest/shortest and longest/100: the judged CPU "
        "time per action (net) at the longest length over that at the shortest and at 100 "
        "actions. Flat: every spread at most the bound (timesteps, attractors, CPU and wall "
        "time).",
        "",
        "| mode | shape | backend | accounting | timesteps/action net | whole | "
        "CPU ms/action net, judged | CPU longest/shortest | CPU longest/100 | "
        "CPU ms/action net, fastest clean | CPU ms/action net, raw | "
        "wall ms/action net, judged | attractors/action net | flat | flat, fastest clean | "
        "flat raw |",
        "|:---|:---|:---|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|:---|:---|:---|",
    ]
    verdicts: list[tuple[bool, ...]] = []
    verdict_lines: list[str] = []

    def said(ok: bool, worst: float, e: dict[str, Any]) -> str:
        return "yes" if ok else f"no ({worst:.0%})" if len(e["lengths"]) > 1 else "one length"

    for e in flatness(results):
        cpu_key = _timed(e, "cpu_s")
        ok, worst, worst_key = _verdict(e, JUDGED)
        all_ok, all_worst, _ = _verdict(e, ALL_CLEAN)
        raw_ok, raw_worst, raw_key = _verdict(e, RAW)
        verdicts.append((ok, all_ok, raw_ok))
        verdict_lines.append(
            f"{'FLAT    ' if ok else 'NOT FLAT' if len(e['lengths']) > 1 else 'ONE LEN '} "
            f"{e['mode']:6} {e['shape']:8} {e['backend']:8} "
            f"{e['accounting']:5}  CPU/action {_fmt_ratio(_ratio(e, cpu_key))} longest/"
            f"shortest, {_fmt_ratio(_ratio(e, cpu_key, 100))} longest/100; worst spread "
            f"{worst:.1%} ({worst_key}; bound {FLAT:.0%}); fastest clean {all_worst:.1%}; "
            f"raw {raw_worst:.1%} ({raw_key})"
        )
        lines.append(
            f"| {e['mode']} | {e['shape']} | {e['backend']} | {e['accounting']} | "
            f"{_range(e['timesteps_net'])} | {_range(e.get('timesteps_whole', []))} | "
            f"{_range(e[cpu_key], 1e3, '{:.2f}')} | "
            f"{_fmt_ratio(_ratio(e, cpu_key))} | {_fmt_ratio(_ratio(e, cpu_key, 100))} | "
            f"{_range(e[_timed(e, 'cpu_s', ALL_CLEAN)], 1e3, '{:.2f}')} | "
            f"{_range(e[_timed(e, 'cpu_s', RAW)], 1e3, '{:.2f}')} | "
            f"{_range(e[_timed(e, 'wall_s')], 1e3, '{:.2f}')} | "
            f"{_range(e.get('attractors_net', []), 1.0, '{:.2f}')} | "
            f"{said(ok, worst, e)} | {said(all_ok, all_worst, e)} | "
            f"{said(raw_ok, raw_worst, e)} |"
        )
    n = len(verdicts)
    lines += [
        "",
        f"Flat in {sum(v[0] for v in verdicts)} of {n} series (judged); at the fastest "
        f"clean run of all runs, {sum(v[1] for v in verdicts)} of {n}; on the raw segment "
        f"times, {sum(v[2] for v in verdicts)} of {n}.",
        "",
    ]
    return lines + ["```", *verdict_lines, "```", ""]


def _probe_section(results: list[dict[str, Any]]) -> list[str]:
    """What the probe found: per mode and backend, the share of segments run at the
    core's nominal speed, the share of judged time with no such run, and the rounds'
    spread of the same measurement's window, raw and clean."""
    rows = [r for r in results if "clean_share" in r]
    if not rows:
        return []
    lines = [
        "## The probe: which segments ran at the core's nominal speed",
        "",
        "Every timed run probed its core (benchmarks/host_probe.py) every "
        f"{host_probe.PROBE_EVERY_S * 1e3:g} ms, between segments: a fixed loop of about "
        "0.3 ms, whose time is about 1.6-2.1x its nominal in a spell of the host. A segment "
        f"is clean if the probes on both sides of it are within {host_probe.CLEAN:g}x the "
        "nominal (the 10th percentile of the measurements' fastest probes, "
        "`probe nominal`). Clean: the share of all the runs' segments that were; "
        "unconfirmed: the share of the judged time in segments with no clean run (taken "
        "at their fastest run). Unclean / clean: a segment's fastest run the probe called "
        "slow over its fastest clean run, the median segment's, where it has both (near 1 "
        "if the probe tells nothing). Round spread: a measurement's window (the sum of its "
        "segments) in its slowest round over its fastest, - 1: the rounds do the same "
        "work, so this is the host, and what the clean times leave of it is what the probe "
        "does not explain.",
        "",
        "| mode | backend | measurements | probe nominal ms | clean, median | least | "
        "unconfirmed, median | most | unclean / clean, median | "
        "round spread raw, median | max | clean, median | max |",
        "|:---|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for mode, backend in sorted({(r["kind"], r["backend"]) for r in rows}):
        mine = [r for r in rows if (r["kind"], r["backend"]) == (mode, backend)]
        share = [r["clean_share"] for r in mine]
        unconf = [r["unconfirmed"] for r in mine]
        raw = [r["round_spread_raw"] for r in mine if "round_spread_raw" in r] or [0.0]
        clean = [r["round_spread_clean"] for r in mine if "round_spread_clean" in r] or [0.0]
        told = [r["unclean_over_clean"] for r in mine if "unclean_over_clean" in r]
        disc = f"{statistics.median(told):.2f}x" if told else "-"
        lines.append(
            f"| {mode} | {backend} | {len(mine)} | {1e3 * mine[0]['probe_nominal_ref_s']:.3f} | "
            f"{statistics.median(share):.0%} | {min(share):.0%} | "
            f"{statistics.median(unconf):.1%} | {max(unconf):.1%} | {disc} | "
            f"{statistics.median(raw):.1%} | {max(raw):.1%} | "
            f"{statistics.median(clean):.1%} | {max(clean):.1%} |"
        )
    return [*lines, ""]


def markdown(results: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The report: flatness per action (with a verdict against FLAT), the probe's
    account of the host, then every run."""
    lines = [
        "# Cost against demonstration length",
        "",
        f"Lengths {settings['lengths']}, shapes {settings['shapes']}, accountings "
        f"{settings['accountings']}; {settings['machine']}. Every length runs in "
        f"{settings.get('rounds', 1)} rounds on the network and "
        f"{settings.get('emulated_rounds', settings.get('rounds', 1))} on the emulator, each "
        "running every length once in a fresh process, "
        "one round after the other. Each run's window is cut "
        "into the same segments in every round (batch: the machine's batches of 10,000 "
        "timesteps; online: its actions), each segment timed at its fastest round, summed "
        "(`raw`; the host has slow spells of some seconds, at 1.6-1.8x, every few tens of "
        "seconds, so that every long run has some; every run is cut, and a short "
        "length's runs are more, which can only favour the short), the same among the "
        "runs a probe found the core at its nominal speed in (`fastest clean`: the host's "
        "spells also last minutes, which a fastest round cannot undo), and, judged, each "
        "segment at the expected fastest of one such run drawn from each round (`judged`: "
        "the same draws at every length). `fastest run`: the "
        "least whole window of the rounds, "
        f"with {settings['repeat']} run or more per round (emulated; "
        f"{settings.get('neural_repeat', 1)} or more on the network): more while their windows "
        f"add up to less than {settings.get('min_measured_s', MIN_MEASURED_S):g} s of CPU time "
        "(`runs`: all rounds'). "
        "Times are of the inference window only (the build, the setup and the probes "
        "apart). "
        "The machine is shared: each run's 1-minute load average is in its row (2 cores).",
        "",
        *_flatness_section(results),
        *_probe_section(results),
    ]
    lines += [
        "## Batch runs",
        "",
        "| shape | backend | accounting | act | ok | = baseline | timesteps | setup | attr | "
        "transit | bindings | namespaces | ts/action | CPU ms/action, judged | "
        "fastest clean | raw | CPU ms/action, fastest run | wall ms/action | ns units | "
        "runs | RSS MB | load |",
        "|:---|:---|:---|---:|:---|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    failed = [r for r in results if r["kind"] == "batch" and not r["ok"]]
    batch = [r for r in results if r["kind"] == "batch" and r["ok"]]
    for r in sorted(batch, key=lambda r: (r["shape"], r["backend"], r["accounting"], r["act"])):
        n = max(1, r["act"])
        lines.append(
            f"| {r['shape']} | {r['backend']} | {r['accounting']} | {r['act']} | {r['ok']} | "
            f"{r['agrees_with_baseline']} | {r['timesteps']:,} | {r['setup_timesteps']:,} | "
            f"{r['attractors']:,} | {r['transitions']:,} | {r['bindings']:,} | "
            f"{r['namespaces']:,} | {r['timesteps'] / n:,.0f} | "
            f"{_per_ms(r.get('cpu_s_draw'), n)} | {_per_ms(r.get('cpu_s_clean'), n)} | "
            f"{_per_ms(r.get('cpu_s_seg'), n)} | "
            f"{1e3 * r['cpu_s'] / n:.2f} | {1e3 * r['wall_s'] / n:.2f} | "
            f"{r['ns_units']:,} | {r.get('runs', '')} | {r['rss_mb']:.0f} | {r['load']:.1f} |"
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
            "## Online: the cost of an action, at each length",
            "",
            "Mean over the actions so far, at the batch demonstrations' lengths (whole "
            "tasks: a task cut short weighs its first actions more), in the run (of "
            "`runs`) where it is least; latency: the median and the worst wall time of "
            "the last tenth of the actions before the length, in that run. Build: the "
            "machine's (sized by the rule for 4,096 actions on the network).",
            "",
            "| shape | backend | accounting | act | = batch | timesteps/action | CPU ms, "
            "judged | fastest clean | raw | CPU ms, fastest run | wall ms | latency ms | "
            "worst ms | runs | build s | RSS MB | load |",
            "|:---|:---|:---|---:|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in sorted(
            online, key=lambda r: (r["shape"], r["backend"], r["accounting"], r["act"])
        ):
            lines.append(
                f"| {r['shape']} | {r['backend']} | {r['accounting']} | {r['act']} | "
                f"{r['agrees_with_batch']} | {r['mean_timesteps']:,.0f} | "
                f"{_per_ms(r.get('mean_cpu_ms_draw'), 1e3)} | "
                f"{_per_ms(r.get('mean_cpu_ms_clean'), 1e3)} | "
                f"{_per_ms(r.get('mean_cpu_ms_seg'), 1e3)} | "
                f"{r['mean_cpu_ms']:.2f} | {r['mean_wall_ms']:.2f} | "
                f"{r['latency_wall_ms']:.2f} | {r['latency_max_ms']:.1f} | "
                f"{r.get('repeats', 1)} | {r['build_s']:.2f} | {r['rss_mb']:.0f} | "
                f"{r['load']:.1f} |"
            )
    base = [r for r in results if r["kind"] == "baseline"]
    if base:
        lines += [
            "",
            "## The exhaustive baseline on the same demonstrations",
            "",
            "Its chart (every intention over every span) and exact counts come by dynamic "
            "programming; CERIL enumerates the covers, whose number grows exponentially "
            f"with the length: the enumeration here stops at {settings['max_covers']:,} "
            "(`capped`).",
            "",
            "| shape | act | chart nodes | covers | minimum covers | chart + counts CPU s | "
            "covers enumerated | capped | enumeration CPU s |",
            "|:---|---:|---:|---:|---:|---:|---:|:---|---:|",
        ]
        for r in sorted(base, key=lambda r: (r["shape"], r["act"])):
            covers = r["total_covers"]
            shown = covers if len(covers) < 16 else f"~1e{r['log10_covers']}"
            mins = (
                r["min_covers"] if len(r["min_covers"]) < 16 else f"~1e{len(r['min_covers']) - 1}"
            )
            lines.append(
                f"| {r['shape']} | {r['act']} | {r['chart_nodes']:,} | {shown} | {mins} "
                f"| {r['chart_cpu_s']:.3f} | {r['enumerated']:,} | {r['capped']} | "
                f"{r['enumerate_cpu_s']:.2f} |"
            )
    return "\n".join(lines) + "\n"


def plot(results: list[dict[str, Any]], path: Path) -> Path:
    """Six panels against length: timesteps per action, attractors, CPU time per action
    (batch), online wall time per action, the baseline's covers and time, peak RSS."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 9.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 3).ravel()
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
        label = f"{e['shape']}, {e['accounting']}, {e['backend']}"
        x = e["lengths"]
        if e["mode"] == "batch":
            ax[0].plot(x, e["timesteps_net"], label=label, **kw)
            ax[2].plot(x, [1e3 * v for v in e[_timed(e, "cpu_s")]], label=label, **kw)
            ax[5].plot(x, e["rss_mb"], label=label, **kw)
            if e["backend"] == "emulated":
                att = [v * n for v, n in zip(e["attractors_whole"], x)]
                ax[1].plot(x, att, label=label, **kw)
        else:
            ax[0].plot(x, e["timesteps_net"], label=label + ", online", **kw)
            ax[3].plot(x, [1e3 * v for v in e[_timed(e, "wall_s")]], label=label, **kw)
    base = [r for r in results if r["kind"] == "baseline"]
    ax4b = ax[4].twinx()
    for shape in sorted({r["shape"] for r in base}):
        rows = sorted((r for r in base if r["shape"] == shape), key=lambda r: r["act"])
        x = [r["act"] for r in rows]
        kw = dict(color=colors.get(shape, "k"), marker="^", ms=4)
        ax[4].plot(x, [r["log10_covers"] for r in rows], label=f"{shape}: log10 covers", **kw)
        ax4b.plot(
            x,
            [1e3 * r["chart_cpu_s"] / r["act"] for r in rows],
            ls=":",
            label=f"{shape}: chart ms/action",
            **kw,
        )
    titles = [
        ("Timesteps per action (net of the empty run; online: mean)", "timesteps / action"),
        ("Attractors learned (batch, emulated)", "attractors"),
        ("CPU time per action, batch (net)", "ms / action"),
        ("Online: wall time per action (mean so far)", "ms / action"),
        ("Exhaustive baseline: covers (left), chart time (right, dotted)", "log10 covers"),
        ("Peak RSS of the batch run", "MB"),
    ]
    for a, (t, y) in zip(ax, titles):
        a.set(title=t, xlabel="demonstration length (actions)", ylabel=y, xscale="log")
        a.grid(alpha=0.3)
        a.legend(fontsize=6)
    ax4b.set(ylabel="chart CPU ms / action")
    ax4b.legend(fontsize=6, loc="center right")
    for k in (1, 2, 3, 5):
        ax[k].set(yscale="log")
    ax[0].set(ylim=(0, None))
    fig.tight_layout()
    fig.savefig(path)
    return path


def _phases(args: argparse.Namespace, lengths: tuple[int, ...]) -> list[tuple[str, Any, list]]:
    """The runs to make, phase by phase: (name, task function, tasks)."""
    shapes = tuple(args.shapes.split(","))
    accountings = tuple(args.accountings.split(","))
    # Length 0: the same world with no action, the fixed part of a batch run.
    batch_lengths = (0, *lengths)
    phases: list[tuple[str, Any, list]] = [
        (
            "batch, emulated",
            batch_task,
            [
                (s, n, a, "emulated", args.repeat)
                for s in shapes
                for a in accountings
                for n in batch_lengths
            ],
        )
    ]
    if not args.no_online:
        phases.append(
            (
                "online, emulated",
                online_task,
                [
                    (s, max(lengths), a, lengths, "emulated", args.repeat)
                    for s in shapes
                    for a in accountings
                ],
            )
        )
    phases.append(
        (
            "baseline",
            baseline_task,
            [(s, n, args.max_covers) for s in shapes for n in lengths],
        )
    )
    neural = {a: int(m) for a, m in (x.split(":") for x in args.neural.split(",") if x)}
    if neural:
        phases.append(
            (
                "batch, neural",
                batch_task,
                [
                    (s, n, a, "neural", args.neural_repeat)
                    for s in shapes
                    for a, top in neural.items()
                    for n in batch_lengths
                    if n <= top
                ],
            )
        )
    online_neural = {
        a: int(m) for a, m in (x.split(":") for x in args.online_neural.split(",") if x)
    }
    if online_neural and not args.no_online:
        phases.append(
            (
                "online, neural",
                online_task,
                [
                    (s, top, a, tuple(n for n in lengths if n <= top), "neural", args.neural_repeat)
                    for s in shapes
                    for a, top in online_neural.items()
                ],
            )
        )
    return phases


def write_report(results: list[dict[str, Any]], settings: dict[str, Any], out: Path) -> None:
    """Write scaling.json, .csv, .md and .png into out."""
    import csv

    (out / "scaling.json").write_text(
        json.dumps({"settings": settings, "results": results}, indent=1)
    )
    fields = sorted({k for r in results for k in r})
    with open(out / "scaling.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(results)
    (out / "scaling.md").write_text(markdown(results, settings))
    plot(results, out / "scaling.png")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lengths", default=",".join(map(str, DEFAULT_LENGTHS)))
    p.add_argument("--shapes", default=",".join(SHAPES))
    p.add_argument("--accountings", default="paper,lean")
    p.add_argument(
        "--rounds",
        type=int,
        default=3,
        help="rounds of every run, each in a fresh process, one round after the other, the "
        "fastest kept (default 3: a slow minute of the host then spoils one round, not "
        "every run of a length)",
    )
    p.add_argument(
        "--emulated-rounds",
        type=int,
        default=5,
        help="rounds of the emulator's runs (default 5: they are short, and a slow minute "
        "of the host is a larger part of them)",
    )
    p.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="runs of each length in each round's process on the emulator (default 1; "
        "more while they add up to less than 1 s of CPU)",
    )
    p.add_argument(
        "--neural",
        default="paper:1000,lean:1000",
        metavar="ACCOUNTING:MAX,...",
        help="batch runs on the network, of each accounting up to a length ('' for none; "
        "default paper:1000,lean:1000)",
    )
    p.add_argument(
        "--online-neural",
        default="paper:1000,lean:1000",
        metavar="ACCOUNTING:MAX,...",
        help="online runs on the network, up to a length ('' for none; default "
        "paper:1000,lean:1000)",
    )
    p.add_argument(
        "--neural-repeat",
        type=int,
        default=1,
        help="runs of each length in each round's process on the network (default 1)",
    )
    p.add_argument("--no-online", action="store_true")
    p.add_argument(
        "--quick",
        action="store_true",
        help="the flatness check alone: lengths 10,100,1000, discards, the paper accounting, "
        "3 rounds, batch on the network to 1,000, online on the emulator only (overrides "
        "--lengths, --shapes, --accountings, --rounds, --neural and --online-neural)",
    )
    p.add_argument("--max-covers", type=int, default=100_000)
    p.add_argument("--out", default="out/scaling")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="redraw the report from OUT/scaling.json (e.g. of a run that was stopped)",
    )
    args = p.parse_args(argv)
    if args.quick:
        args.lengths, args.shapes, args.accountings = "10,100,1000", "discards", "paper"
        args.rounds, args.neural, args.online_neural = 3, "paper:1000", ""
        args.emulated_rounds = 3
    lengths = tuple(int(x) for x in args.lengths.split(","))
    out = Path(args.out)
    if args.report_only:
        data = json.loads((out / "scaling.json").read_text())
        write_report(data["results"], data["settings"], out)
        print((out / "scaling.md").read_text())
        return 0
    (out / "demos").mkdir(parents=True, exist_ok=True)
    for shape in args.shapes.split(","):
        for n in lengths:
            d = make(shape, n)
            write_demo(
                d, out / "demos" / f"{d.name}.demo", header=[d.title, "benchmarks/scaling.py"]
            )
    settings = {
        "lengths": list(lengths),
        "shapes": args.shapes.split(","),
        "accountings": args.accountings.split(","),
        "rounds": args.rounds,
        "emulated_rounds": args.emulated_rounds,
        "repeat": args.repeat,
        "neural_repeat": args.neural_repeat,
        "min_measured_s": MIN_MEASURED_S,
        "max_covers": args.max_covers,
        "machine": f"{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}",
    }
    results: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for name, fn, tasks in _phases(args, lengths):
        # The baseline's counts are exact and its times are not compared: one round.
        rounds = 1 if fn is baseline_task else args.rounds
        if "emulated" in name:
            rounds = args.emulated_rounds
        found: list[dict[str, Any]] = []
        for k in range(rounds):
            label = name if rounds == 1 else f"{name} ({k + 1}/{rounds})"
            for res in _fresh(fn, round_order(tasks, k), label):
                found += res if isinstance(res, list) else [res]
        results += fastest(found)
        settings["wall_s"] = time.perf_counter() - t0
        # After each phase, so that a stopped run keeps what it measured.
        write_report(results, settings, out)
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
