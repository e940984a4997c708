#!/usr/bin/env python3
"""Cost against length, each run timed against a reference run that shares its core turn
by turn: the host's speed measured at the same moments as the run.

    python3 benchmarks/paired.py [--lengths 10,30,100,300,1000] [--shapes discards,towers,drawers]
        [--accountings paper,lean] [--backends emulated,neural] [--modes batch,online]
        [--rounds 2] [--core 0] [--out out/paired]

This host's cores slow by 1.6-2.1x for seconds to minutes, one at a time
(benchmarks/host_probe.py, host_drift.py), and every workload on the core slows with
them. benchmarks/scaling.py times a run's segments at their fastest of several rounds
among those a probe found the core at its nominal speed in; a spell that outlasts the
rounds, or one of under 1.3x, which the probe does not see, still decides verdicts
against a 10% bound. Here each run (the subject) shares one core with a reference run
(the same backend, shape and accounting, at the shortest length, explained again and
again): two threads of one process pinned to that core, taking turns of about 20 ms
(`TURN`: batches of the machine's progress, or online actions), one at a time. A spell
then slows the subject's turns and the reference's around them alike. The reference
does the same work in every repetition, so its turn j has a nominal time (`NOMINAL_Q`,
a low quantile of that turn's times over every process of the phase), and the host's
factor over a subject's window is the reference's time in the turns interleaved with
it over their nominal times (a ratio of sums). The subject's time over that factor is
its time at the nominal speed, `corrected`; its raw time is beside. The rounds (each
measurement again, in a fresh process) show whether it worked: a run's corrected time
should agree between rounds where its raw time does not.

What it does not remove: the two runs share the core's caches, so each turn starts with
some of the other's lines evicted (a turn of 20 ms against a refill of some tens of µs);
and a spell that slows one workload more than another (host_drift: the logs of five
workloads' times correlated at 0.52-0.96 on one core) leaves the difference.

The subject's window is scaling.py's: a batch run's inference (from `begin` to the end
of its TRACE, its setup and the reference's turns apart), an online run's actions; a
batch length's cost is net of the same world with no action (length 0). Every length
runs in its own process; short lengths repeat (in that process) while the subject's
windows add up to less than MIN_SUBJECT_S.

Writes OUT/paired.json, .md and .png.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import scaling  # noqa: E402

TURN = {"emulated": 16, "neural": 1}  # progress batches (10,000 timesteps) a batch turn
ONLINE_TURN = {"emulated": 10, "neural": 1}  # actions an online turn (about 20 ms)
NOMINAL_Q = 0.2  # a reference turn's nominal time: this quantile of its times
MIN_SUBJECT_S = 1.0  # a length repeats while its windows add up to less
MAX_RUNS = 40  # ... but no more often (the world with no action: a window of 5 ms)
FLAT = scaling.FLAT


class Baton:
    """Two threads' turns: exactly one of them runs; `hand(me)` passes the turn to the
    other and waits for it back (at once if the other has finished). Wait times are
    kept out of the turns by the callers."""

    def __init__(self) -> None:
        self._go = {"subject": threading.Event(), "reference": threading.Event()}
        self._go["subject"].set()
        self.finished: set[str] = set()

    def wait(self, me: str) -> None:
        self._go[me].wait()
        self._go[me].clear()

    def hand(self, me: str) -> None:
        other = "reference" if me == "subject" else "subject"
        if other in self.finished:
            return
        self._go[other].set()
        self.wait(me)

    def finish(self, me: str) -> None:
        self.finished.add(me)
        other = "reference" if me == "subject" else "subject"
        self._go[other].set()


class Turns:
    """A thread's progress callback: every `every` calls (and at a call with 0
    timesteps, where `explain`'s inference clock starts) it ends a turn, records the
    turn's wall and CPU time (this thread's) and hands over; the handing over and the
    other's turn are counted apart (`paused_cpu`, `paused_wall`: process CPU and wall
    time, as `explain`'s clocks count them)."""

    def __init__(self, baton: Baton, me: str, every: int) -> None:
        self.baton, self.me, self.every = baton, me, every
        self.turns: list[dict[str, Any]] = []
        self.paused_cpu = self.paused_wall = 0.0
        self._calls = 0
        self._index = 0  # the turn's place in the current run
        self._restart()

    def _restart(self) -> None:
        self._w0, self._c0 = time.perf_counter(), time.thread_time()

    def new_run(self) -> None:
        self._index, self._calls = 0, 0
        self._restart()

    def end_turn(self, **tags: Any) -> None:
        w, c = time.perf_counter(), time.thread_time()
        self.turns.append(
            {
                "j": self._index,
                "wall": w - self._w0,
                "cpu": c - self._c0,
                "t": w,
                "paused": (self.paused_cpu, self.paused_wall),  # before this turn's pause
                **tags,
            }
        )
        self._index += 1
        pc, pw = time.process_time(), time.perf_counter()
        self.baton.hand(self.me)
        self.paused_cpu += time.process_time() - pc
        self.paused_wall += time.perf_counter() - pw
        self._restart()

    def __call__(self, steps: int) -> None:
        self._calls += 1
        if steps == 0:
            self.end_turn(zero=True)
        elif self._calls % self.every == 0:
            self.end_turn()


def _reference(
    baton: Baton, backend: str, shape: str, accounting: str, every: int
) -> list[dict[str, Any]]:
    """The reference thread: the shortest length of the subject's shape explained again
    and again, turn by turn, until the subject has finished (its last run to the end);
    its turns (j: the turn's place in its run: every turn ends at the same place in
    every run, so turn j is the same work in each)."""
    from neuroceril.inference.infer import explain

    kb, demo = scaling._kb(), scaling.make(shape, 10)
    turns = Turns(baton, "reference", every)
    baton.wait("reference")
    while "subject" not in baton.finished:
        turns.new_run()
        explain(demo, kb, backend, accounting=accounting, progress=turns)
        turns.end_turn()
    baton.finish("reference")
    return turns.turns


def _subject_batch(
    turns: Turns, backend: str, shape: str, length: int, accounting: str
) -> dict[str, Any]:
    """Batch runs of one length, the reference between their turns: each run's
    inference window (CPU and wall, the reference's turns apart) and its place among
    the turns."""
    from neuroceril.inference.infer import explain

    kb, demo = scaling._kb(), scaling.make(shape, length)
    runs, measured = [], 0.0
    while not runs or (measured < MIN_SUBJECT_S and len(runs) < MAX_RUNS):
        turns.new_run()
        first = len(turns.turns)
        inf = explain(demo, kb, backend, accounting=accounting, progress=turns)
        # The inference window starts at the turn that explain's progress(0) ended (its
        # clock is running by then): the pauses from that turn's on are in the window.
        zero = next(t for t in turns.turns[first:] if t.get("zero"))
        pc, pw = zero["paused"]
        runs.append(
            {
                "cpu_s": inf.cpu_seconds["inference"] - (turns.paused_cpu - pc),
                "wall_s": inf.seconds["inference"] - (turns.paused_wall - pw),
                "from_t": zero["t"],
                "to_t": time.perf_counter(),
                "timesteps": int(inf.run.metrics["timesteps"]),
            }
        )
        measured += runs[-1]["cpu_s"]
        turns.end_turn()
    return {"act": len(demo.actions), "runs": runs, "ok": all(r["timesteps"] > 0 for r in runs)}


def _subject_online(
    turns: Turns, backend: str, shape: str, length: int, accounting: str
) -> dict[str, Any]:
    """Online runs of one length (OnlineInference, as the bridge's), the reference
    between every ONLINE_TURN actions: each run's actions' CPU and wall time and its
    span."""
    from neuroceril.inference.infer import OnlineInference

    kb, demo = scaling._kb(), scaling.make(shape, length)
    runs, measured = [], 0.0
    while not runs or (measured < MIN_SUBJECT_S and len(runs) < MAX_RUNS):
        online = OnlineInference(kb, demo.objects, backend, accounting=accounting)
        turns.end_turn()  # the build apart
        cpu = wall = 0.0
        t0 = time.perf_counter()
        steps = 0
        for k, a in enumerate(demo.actions, 1):
            w, c = time.perf_counter(), time.thread_time()
            online.observe(a)
            wall += time.perf_counter() - w
            cpu += time.thread_time() - c
            steps += online.step_metrics["timesteps"]
            if k % turns.every == 0 or k == len(demo.actions):
                turns.end_turn()  # the last in the window, for a run shorter than a turn
        runs.append(
            {
                "cpu_s": cpu,
                "wall_s": wall,
                "from_t": t0,
                "to_t": time.perf_counter(),
                "timesteps": steps,
            }
        )
        measured += cpu
    return {"act": len(demo.actions), "runs": runs, "ok": True}


def paired_task(task: tuple[str, str, int, str, str, int | None, int]) -> dict[str, Any]:
    """One measurement in this (fresh) process, pinned to one core: (mode, shape,
    length, accounting, backend, core, turn scale: turns that many times TURN or
    ONLINE_TURN) -> the subject's runs and the reference's turns."""
    mode, shape, length, accounting, backend, core, scale = task
    if core is not None:  # None: as it is (the tests)
        os.sched_setaffinity(0, {core})
    from neuroceril.inference.infer import explain

    # Untimed: both workloads once, so that neither's first calls are timed.
    kb = scaling._kb()
    explain(scaling.make(shape, 10), kb, backend, accounting=accounting)
    baton = Baton()
    ref: dict[str, list] = {}
    thread = threading.Thread(
        target=lambda: ref.setdefault(
            "turns", _reference(baton, backend, shape, accounting, scale * TURN[backend])
        )
    )
    thread.start()
    every = scale * (TURN[backend] if mode == "batch" else ONLINE_TURN[backend])
    turns = Turns(baton, "subject", every)
    baton.wait("subject")
    run = _subject_batch if mode == "batch" else _subject_online
    try:
        out = run(turns, backend, shape, length, accounting)
    finally:
        baton.finish("subject")
        thread.join()
    return {
        "mode": mode,
        "shape": shape,
        "backend": backend,
        "accounting": accounting,
        "core": core,
        **out,
        "reference": ref.get("turns", []),
        "load": os.getloadavg()[0],
    }


# ------------------------------------------------------------------------ analysis
def _series_of(row: dict[str, Any]) -> tuple[str, str, str, str]:
    """A row's series: (mode, shape, backend, accounting)."""
    return row["mode"], row["shape"], row["backend"], row["accounting"]


def _beside(run: dict[str, Any], turn: dict[str, Any]) -> bool:
    """Whether a reference turn was interleaved with a run's window (it ended in it)."""
    return run["from_t"] < turn["t"] <= run["to_t"]


def nominal(rows: list[dict[str, Any]]) -> dict[tuple, float]:
    """Each reference turn's nominal wall time, by (mode, shape, backend, accounting,
    j): the NOMINAL_Q quantile of its times over every row."""
    times: dict[tuple, list[float]] = {}
    for r in rows:
        for t in r["reference"]:
            times.setdefault((*_series_of(r), t["j"]), []).append(t["wall"])
    out = {}
    for key, vals in times.items():
        vals.sort()
        out[key] = vals[min(len(vals) - 1, int(NOMINAL_Q * len(vals)))]
    return out


def host_factor(row: dict[str, Any], run: dict[str, Any], nom: dict[tuple, float]) -> float:
    """The host's factor over one of a row's runs: the reference's wall time in the
    turns interleaved with the run's window over their nominal times (nan if none)."""
    key = _series_of(row)
    inside = [t for t in row["reference"] if _beside(run, t)]
    num = sum(t["wall"] for t in inside)
    den = sum(nom[(*key, t["j"])] for t in inside)
    return num / den if den > 0 else math.nan


def reference_floor(row: dict[str, Any], nom: dict[tuple, float], q: float = 0.1) -> float:
    """The `q` quantile of the row's reference turns over their nominal times, of the
    turns in its runs' windows (nan if none). Near 1 where some of them ran at the
    nominal speed; above 1 at every length's quantile if the subject beside them slows
    them (their shared caches): a factor too large there, and so a cost too small."""
    key = _series_of(row)
    ratios = sorted(
        t["wall"] / nom[(*key, t["j"])]
        for t in row["reference"]
        if any(_beside(run, t) for run in row["runs"])
    )
    return ratios[int(q * len(ratios))] if ratios else math.nan


def measure(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per row: its runs' mean window time, raw and corrected (each run over the host's
    factor in its window; `unpaired`: runs with no reference turn in it, left out of
    the corrected mean), and the mean factor."""
    nom = nominal(rows)
    out = []
    for r in rows:
        factors = [host_factor(r, run, nom) for run in r["runs"]]
        paired_runs = [(run, f) for run, f in zip(r["runs"], factors) if math.isfinite(f)]
        n = len(r["runs"])
        out.append(
            {
                **{k: r[k] for k in ("mode", "shape", "backend", "accounting", "act", "ok")},
                "round": r["round"],
                "runs": n,
                "unpaired": n - len(paired_runs),
                "wall_s": sum(run["wall_s"] for run in r["runs"]) / n,
                "cpu_s": sum(run["cpu_s"] for run in r["runs"]) / n,
                "corrected_s": (
                    statistics.mean(run["wall_s"] / f for run, f in paired_runs)
                    if paired_runs
                    else math.nan
                ),
                "factor": statistics.mean(f for _, f in paired_runs) if paired_runs else math.nan,
                "timesteps": r["runs"][0]["timesteps"],
                "ref_turns": len(r["reference"]),
                "ref_floor": reference_floor(r, nom),
                "load": r["load"],
            }
        )
    return out


def series(measured: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per series (mode, shape, backend, accounting): each length's per-action wall time,
    raw and corrected, each the mean of its rounds (batch: net of length 0), their
    spreads over the lengths, and the rounds' spread at each length."""
    out = []
    for key in sorted({_series_of(m) for m in measured}):
        mine = [m for m in measured if _series_of(m) == key]
        lengths = sorted({m["act"] for m in mine})
        by = {n: [m for m in mine if m["act"] == n] for n in lengths}

        def mean(n: int, k: str, by: dict[int, list[dict[str, Any]]] = by) -> float:
            return statistics.mean(m[k] for m in by[n])

        acts = [n for n in lengths if n > 0]
        base = key[0] == "batch" and 0 in by
        entry: dict[str, Any] = {
            "mode": key[0],
            "shape": key[1],
            "backend": key[2],
            "accounting": key[3],
            "lengths": acts,
        }
        for k in ("wall_s", "corrected_s"):
            zero = mean(0, k) if base else 0.0
            entry[k] = [(mean(n, k) - zero) / n for n in acts]
            entry[f"{k}_spread"] = scaling._spread(entry[k])
            entry[f"{k}_rounds"] = max(scaling._spread([m[k] for m in by[n]]) for n in lengths)
        entry["factor"] = [mean(n, "factor") for n in acts]
        entry["floor"] = [mean(n, "ref_floor") for n in acts]
        entry["flat"] = entry["corrected_s_spread"] <= FLAT and len(acts) > 1
        out.append(entry)
    return out


def markdown(measured: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    entries = series(measured)
    flat = sum(e["flat"] for e in entries)
    raw_flat = sum(e["wall_s_spread"] <= FLAT for e in entries)
    lines = [
        "# Cost against length, timed against a reference on the same core",
        "",
        f"Lengths {settings['lengths']}, shapes {settings['shapes']}, accountings "
        f"{settings['accountings']}, {settings['rounds']} rounds, core {settings['core']}, "
        f"turns {settings.get('turn_scale', 1)}x TURN; "
        f"{settings['machine']}. Each measurement in a fresh process, its subject and the "
        "reference taking turns on one core (benchmarks/paired.py). Per action: wall time "
        "of the window (batch: net of the same world with no action), the mean of the "
        "rounds; corrected: over the host's factor (the reference's turns interleaved with "
        f"the window, over their nominal times: the {NOMINAL_Q:.0%} quantile of each turn's "
        "times). Reference floor: the 10% quantile of the reference's turns over their "
        "nominal times in the window, at the shortest and the longest length (above 1 at "
        "the longest only: the subject's caches slow the reference, and the correction "
        "favours the long). Rounds: the largest spread between the rounds of one length "
        "(the same work: what is left of it is what the correction does not explain).",
        "",
        f"Flat in {flat} of {len(entries)} series corrected (bound {FLAT:.0%}); raw, "
        f"{raw_flat} of {len(entries)}.",
        "",
        "| mode | shape | backend | accounting | ms/action, corrected | raw | host factor | "
        "reference floor, shortest-longest | rounds' spread, corrected | raw | flat |",
        "|:---|:---|:---|:---|---:|---:|---:|---:|---:|---:|:---|",
    ]
    for e in entries:
        lines.append(
            f"| {e['mode']} | {e['shape']} | {e['backend']} | {e['accounting']} | "
            f"{scaling._range(e['corrected_s'], 1e3, '{:.2f}')} | "
            f"{scaling._range(e['wall_s'], 1e3, '{:.2f}')} | "
            f"{min(e['factor']):.2f}-{max(e['factor']):.2f} | "
            f"{e['floor'][0]:.2f}-{e['floor'][-1]:.2f} | "
            f"{e['corrected_s_rounds']:.1%} | {e['wall_s_rounds']:.1%} | "
            f"{'yes' if e['flat'] else 'no (%.0f%%)' % (100 * e['corrected_s_spread'])} |"
        )
    lines += [
        "",
        "## Measurements",
        "",
        "| mode | shape | backend | accounting | act | round | runs | unpaired | wall s | "
        "corrected s | factor | timesteps | reference turns | reference floor | load |",
        "|:---|:---|:---|:---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for m in sorted(
        measured,
        key=lambda m: (m["mode"], m["shape"], m["backend"], m["accounting"], m["act"], m["round"]),
    ):
        lines.append(
            f"| {m['mode']} | {m['shape']} | {m['backend']} | {m['accounting']} | {m['act']} | "
            f"{m['round']} | {m['runs']} | {m['unpaired']} | {m['wall_s']:.3f} | "
            f"{m['corrected_s']:.3f} | "
            f"{m['factor']:.2f} | {m['timesteps']:,} | {m['ref_turns']} | "
            f"{m['ref_floor']:.2f} | {m['load']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def plot(measured: list[dict[str, Any]], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = series(measured)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    colors = plt.get_cmap("tab20").colors
    names = sorted({(e["shape"], e["backend"], e["accounting"]) for e in entries})
    for e in entries:
        ax = axes[0 if e["mode"] == "batch" else 1]
        name = (e["shape"], e["backend"], e["accounting"])
        label = " ".join(name)
        kw = {
            "color": colors[names.index(name) % len(colors)],
            "marker": "o" if e["backend"] == "neural" else "s",
        }
        corrected, raw = e["corrected_s"], e["wall_s"]
        ax.plot(e["lengths"], [v / corrected[0] for v in corrected], label=label, **kw)
        ax.plot(e["lengths"], [v / raw[0] for v in raw], ls=":", alpha=0.5, ms=2, **kw)
    for ax, mode in zip(axes, ("batch, net of the empty world", "online")):
        ax.axhspan(1 - FLAT, 1 + FLAT, color="0.9", zorder=0)
        ax.set(
            xscale="log",
            title=f"{mode}: corrected (solid), raw (dotted)",
            xlabel="demonstration length (actions)",
            ylabel="wall time per action / the shortest's",
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lengths", default="10,30,100,300,1000")
    ap.add_argument("--shapes", default="discards,towers,drawers")
    ap.add_argument("--accountings", default="paper,lean")
    ap.add_argument("--backends", default="emulated,neural")
    ap.add_argument("--modes", default="batch,online")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--core", type=int, default=0, help="the core every measurement runs on")
    ap.add_argument(
        "--turn-scale",
        type=int,
        default=1,
        help="turns this many times TURN and ONLINE_TURN (fewer handovers, so fewer "
        "refills of the caches, and fewer reference turns beside a short run)",
    )
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "paired")
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    settings = {
        "lengths": [int(x) for x in args.lengths.split(",")],
        "shapes": args.shapes.split(","),
        "accountings": args.accountings.split(","),
        "backends": args.backends.split(","),
        "modes": args.modes.split(","),
        "rounds": args.rounds,
        "core": args.core,
        "turn_scale": args.turn_scale,
        "machine": f"{os.cpu_count()} cores, Python {sys.version.split()[0]}",
    }
    path = args.out / "paired.json"
    if args.report_only:
        data = json.loads(path.read_text())
        rows, settings = data["rows"], data["settings"]
    else:
        tasks = [
            (mode, s, n, a, b, args.core, args.turn_scale)
            for mode in settings["modes"]
            for b in settings["backends"]
            for s in settings["shapes"]
            for a in settings["accountings"]
            for n in ((0, *settings["lengths"]) if mode == "batch" else settings["lengths"])
        ]
        rows = []
        for k in range(args.rounds):
            for row in scaling._fresh(paired_task, scaling.round_order(tasks, k), f"round {k + 1}"):
                rows.append({**row, "round": k})
                path.write_text(json.dumps({"settings": settings, "rows": rows}))
    measured = measure(rows)
    (args.out / "paired.md").write_text(markdown(measured, settings))
    plot(measured, args.out / "paired.png")
    print((args.out / "paired.md").read_text().split("## Measurements")[0])
    return 0


if __name__ == "__main__":
    sys.exit(main())
