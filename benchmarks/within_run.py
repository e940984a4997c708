#!/usr/bin/env python3
"""The cost of a timestep, batch by batch, each batch at its fastest of back-to-back runs;
or, online, the latency of each action at its fastest.

    python3 benchmarks/within_run.py [--lengths 10,100,1000] [--shapes discards,towers,drawers]
        [--accountings paper,lean] [--backend emulated] [--mode batch] [--runs 4]
        [--rounds 3] [--core 0] [--out out/within_run]

In each of --rounds rounds, every length runs in a fresh process pinned to one core (the
rounds one after the other, each later one in a shuffled order: scaling.round_order):
one untimed run, then --runs batch explanations of the same demonstration one after the
other. The machine reports progress every PROGRESS_BATCH timesteps; each full batch of
the inference window is timed, and each batch is taken at its fastest of all the runs
of all the rounds (`batch_minima`), the same number of runs at every length, so a long
run is judged on as many draws per batch as a short one. The runs do the same work
batch for batch, so the minimum removes the host's spells that miss a batch in some run,
and keeps a run's batches that are dear in every run (a table that doubles, a full
garbage collection). Back-to-back runs share a spell of some seconds; the rounds, minutes
apart, are for the spells that last a whole process.

Reported, per length: the mean cost of a timestep over the window's batches at their
minima, and, within the longest run, the same by tenth of the window (the last tenth of
a 1,000-action run against its first: the same process, the same tables, a cost that
grows with the run shows there). Timesteps per action are flat (scaling.py,
tests/test_infer.py), so a flat cost per timestep is a flat cost per action. The
verdict is the spread over the lengths against scaling.FLAT.

With --mode online each run is an OnlineInference (the bridge's machine: the same
memories at every length) fed the demonstration action by action, each `observe` timed;
each action is taken at its fastest run as a batch is, and reported is the mean latency
of an action at each length, and by tenth of the longest run: the issue's own measure,
wall time per action, with no timestep count in between. The machine reads the world
when it is built, outside the timed actions; the untimed warm-up is an online run over
the first 2 actions (as scaling.online_task's).

Writes OUT/within_run.json, .md and .png.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import scaling  # noqa: E402

MODES = ("batch", "online")
# Reported units: a batch's cost is per timestep, an online cost is per action.
UNITS = {"batch": ("µs a timestep", 1e6), "online": ("ms an action", 1e3)}


def batch_costs(marks: list[tuple[float, int]], batch: int) -> list[float]:
    """Progress marks (clock, timesteps reported) from the inference's start mark on ->
    the seconds per timestep of each full batch of `batch` timesteps, in order (the
    last, partial batch left out)."""
    return [(t1 - t0) / s for (t0, _), (t1, s) in zip(marks, marks[1:]) if s == batch]


def batch_minima(runs: list[list[float]]) -> list[float]:
    """Each batch's cost at its fastest run. ValueError if the runs differ in batches:
    they repeat one run, so a difference is a different run, not a faster one."""
    if not runs or len({len(r) for r in runs}) != 1:
        raise ValueError(f"runs differ in batches: {[len(r) for r in runs]}")
    return [min(col) for col in zip(*runs)]


def tenths(vals: list[float], k: int = 10) -> list[float]:
    """The mean of each of k consecutive parts of vals (as equal as they come)."""
    n = len(vals)
    if n < k:
        raise ValueError(f"{n} values cannot make {k} parts")
    return [statistics.mean(vals[i * n // k : (i + 1) * n // k]) for i in range(k)]


def task(t: tuple[str, int, str, str, int, int | None, str]) -> dict[str, Any]:
    """(shape, length, accounting, backend, runs, core or None, mode) -> this process's
    runs: each run's cost per timestep of each full batch (batch) or seconds per action
    (online), in order (`costs`; merge_rounds pools them with the other rounds')."""
    shape, length, accounting, backend, runs, core, mode = t
    if mode not in MODES:
        raise ValueError(f"mode {mode!r} is not one of {MODES}")
    if core is not None:
        os.sched_setaffinity(0, {core})
    kb, demo = scaling._kb(), scaling.make(shape, length)
    run = _online_runs if mode == "online" else _batch_runs
    costs, steps = run(kb, demo, accounting, backend, runs)
    return {
        "shape": shape,
        "length": length,
        "act": len(demo.actions),
        "accounting": accounting,
        "backend": backend,
        "mode": mode,
        "runs": runs,
        "timesteps": steps,
        "costs": costs,
        "load": os.getloadavg()[0],
    }


def _online_runs(
    kb: Any, demo: Any, accounting: str, backend: str, runs: int
) -> tuple[list[list[float]], int]:
    """`runs` online runs after an untimed one over 2 actions -> each run's seconds per
    action, and the last run's timesteps."""
    from neuroceril.inference.infer import OnlineInference

    def one(upto: int | None) -> tuple[list[float], Any]:
        online = OnlineInference(kb, demo.objects, backend, accounting=accounting)
        cost = []
        for a in demo.actions[:upto]:
            t0 = time.perf_counter()
            online.observe(a)
            cost.append(time.perf_counter() - t0)
        return cost, online

    one(2)
    costs, steps = [], 0
    for _ in range(runs):
        cost, online = one(None)
        costs.append(cost)
        steps = int(online.run.metrics["timesteps"])
    return costs, steps


def _batch_runs(
    kb: Any, demo: Any, accounting: str, backend: str, runs: int
) -> tuple[list[list[float]], int]:
    """`runs` batch explanations after an untimed one -> each run's seconds per timestep
    of each full batch of its inference window, and the last run's timesteps."""
    from neuroceril.inference.infer import explain
    from neuroceril.vm.machine import PROGRESS_BATCH

    explain(demo, kb, backend, accounting=accounting)  # untimed: warms the process
    costs: list[list[float]] = []
    steps = 0
    for _ in range(runs):
        marks: list[tuple[float, int]] = []

        def progress(n: int, marks: list[tuple[float, int]] = marks) -> None:
            if n == 0:  # the inference's clock starts here (infer.explain)
                marks.clear()
                marks.append((time.perf_counter(), 0))
            elif marks:
                marks.append((time.perf_counter(), n))

        inf = explain(demo, kb, backend, accounting=accounting, progress=progress)
        if not inf.ok:
            raise RuntimeError(f"{demo.name} {accounting} {backend}: {inf.error}")
        costs.append(batch_costs(marks, PROGRESS_BATCH))
        steps = int(inf.run.metrics["timesteps"])
    return costs, steps


def merge_rounds(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows of every round -> one row per (shape, length, accounting, backend, mode), its
    runs' costs pooled: each batch at its fastest run of every round (`minima`), and the
    runs' own mean costs (`run_means`)."""
    out: dict[tuple[Any, ...], dict[str, Any]] = {}
    for r in rows:
        key = (r["shape"], r["act"], r["accounting"], r["backend"], r.get("mode", "batch"))
        if key in out:
            out[key]["costs"] = out[key]["costs"] + r["costs"]
            out[key]["rounds"] += 1
        else:
            out[key] = {**r, "rounds": 1}
    for r in out.values():
        r["minima"] = batch_minima(r["costs"])
        r["run_means"] = [statistics.mean(c) for c in r.pop("costs")]
    return list(out.values())


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Merged rows -> one entry per series (shape, accounting, backend, mode): the mean
    cost at each length (a timestep's in batch, an action's online; each batch or action
    at its minimum), in `unit`, its spread and verdict, and the longest run's cost by
    tenth of its window."""

    def series(r: dict[str, Any]) -> tuple[str, str, str, str]:
        return r["shape"], r["accounting"], r["backend"], r.get("mode", "batch")

    out = []
    for key in sorted({series(r) for r in rows}):
        mine = sorted((r for r in rows if series(r) == key), key=lambda r: r["act"])
        unit, scale = UNITS[key[3]]
        means = [statistics.mean(r["minima"]) for r in mine]
        spread = scaling._spread(means)
        longest = mine[-1]["minima"]
        parts = tenths(longest) if len(longest) >= 10 else []
        out.append(
            {
                **dict(zip(("shape", "accounting", "backend", "mode"), key)),
                "unit": unit,
                "lengths": [r["act"] for r in mine],
                "cost": [scale * v for v in means],
                "spread": spread,
                "flat": spread <= scaling.FLAT,
                "tenths": [scale * v for v in parts],
                "tenths_spread": scaling._spread(parts) if parts else None,
                "last_over_first": parts[-1] / parts[0] if parts else None,
                "run_spread": [scaling._spread(r["run_means"]) for r in mine],
            }
        )
    return out


def markdown(entries: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The report: a verdict per series against the bound."""
    online = settings.get("mode", "batch") == "online"
    what = "action" if online else f"batch of {settings['batch']:,} timesteps"
    lines = [
        "# The latency of an action, each action at its fastest of back-to-back runs"
        if online
        else "# The cost of a timestep, each batch at its fastest of back-to-back runs",
        "",
        f"{settings['rounds']} rounds, each running every length in a fresh process "
        f"pinned to core {settings['core']}: {settings['runs']} "
        f"{'online ' if online else ''}runs back to back after an untimed one; each "
        f"{what} at its fastest run of all rounds; {settings['machine']}. "
        f"Tenths: the longest run's {'actions' if online else 'window'} in ten parts, "
        "each at its minima. "
        "Runs' spread: the runs' own mean costs, slowest over fastest - 1, at each "
        "length (the host, since they do the same work).",
        "",
        "| shape | accounting | backend | mode | lengths | cost | spread | flat "
        "| longest run by tenth | last / first tenth | runs' spread |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        t = e["tenths"]
        within = f"{min(t):.4f}-{max(t):.4f} ({e['tenths_spread']:.1%})" if t else "-"
        last = f"{e['last_over_first']:.3f}x" if t else "-"
        cells = [
            e["shape"],
            e["accounting"],
            e["backend"],
            e["mode"],
            ", ".join(map(str, e["lengths"])),
            ", ".join(f"{v:.4f}" for v in e["cost"]) + f" {e['unit']}",
            f"{e['spread']:.1%}",
            "yes" if e["flat"] else "no",
            within,
            last,
            ", ".join(f"{s:.0%}" for s in e["run_spread"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    flat = sum(e["flat"] for e in entries)
    lines += ["", f"Flat in {flat} of {len(entries)} series (bound {scaling.FLAT:.0%})."]
    return "\n".join(lines) + "\n"


def plot(entries: list[dict[str, Any]], path: Path) -> Path:
    """Cost against length, and the longest run's by tenth, one line a series."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for e in entries:
        label = f"{e['shape']} {e['accounting']} {e['backend']} {e['mode']}"
        base = e["cost"][0]
        a.plot(e["lengths"], [v / base for v in e["cost"]], marker="o", label=label)
        if e["tenths"]:
            first = e["tenths"][0]
            b.plot(range(1, 11), [v / first for v in e["tenths"]], marker=".", label=label)
    for ax in (a, b):
        ax.axhspan(1 - scaling.FLAT, 1 + scaling.FLAT, color="0.9", zorder=0)
    units = sorted({e["unit"].split()[0] for e in entries})
    per = " or ".join({"µs": "a timestep", "ms": "an action"}[u] for u in units)
    a.set_xscale("log")
    a.set_xlabel("actions")
    a.set_ylabel(f"cost {per} / at the shortest")
    a.set_title("each batch or action at its fastest of the runs")
    b.set_xlabel("tenth of the longest run")
    b.set_ylabel(f"cost {per} / first tenth")
    b.set_title("within the longest run")
    b.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lengths", default="10,100,1000")
    p.add_argument("--shapes", default=",".join(scaling.SHAPES))
    p.add_argument("--accountings", default="paper,lean")
    p.add_argument("--backend", default="emulated", choices=("emulated", "neural"))
    p.add_argument("--mode", default="batch", choices=MODES, help="batch or online")
    p.add_argument("--runs", type=int, default=4, help="timed runs a length a round (default 4)")
    p.add_argument("--rounds", type=int, default=3, help="rounds, minutes apart (default 3)")
    p.add_argument("--core", type=int, default=0, help="the core to pin to (-1: none)")
    p.add_argument("--out", default="out/within_run")
    args = p.parse_args(argv)
    if args.runs < 1 or args.rounds < 1:
        p.error("--runs and --rounds must be at least 1")
    from neuroceril.vm.machine import PROGRESS_BATCH

    core = None if args.core < 0 else args.core
    tasks = [
        (s, n, a, args.backend, args.runs, core, args.mode)
        for s in args.shapes.split(",")
        for a in args.accountings.split(",")
        for n in (int(x) for x in args.lengths.split(","))
    ]
    rows = [
        row
        for k in range(args.rounds)
        for row in scaling._fresh(
            task, scaling.round_order(tasks, k), f"within-run ({k + 1}/{args.rounds})"
        )
    ]
    entries = summarise(merge_rounds(rows))
    settings = {
        "mode": args.mode,
        "runs": args.runs,
        "rounds": args.rounds,
        "core": core,
        "batch": PROGRESS_BATCH,
        "machine": scaling.platform.node() + f", {os.cpu_count()} cores",
    }
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "within_run.json").write_text(
        json.dumps({"settings": settings, "rows": rows, "series": entries}, indent=1)
    )
    (out / "within_run.md").write_text(markdown(entries, settings))
    plot(entries, out / "within_run.png")
    print((out / "within_run.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
