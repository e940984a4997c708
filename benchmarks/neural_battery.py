#!/usr/bin/env python3
"""The battery on the neural machine, side by side with the representation it replaced.

    python3 benchmarks/neural_battery.py [DEMO ...] [--baseline-steps 5000] [--repeats 3]
        [--quick] [--out DIR]

For each demo (default: all 11), in one run on one core (OMP_NUM_THREADS=1):

* ``orthogonal``: the machine as built now -- orthogonal codes on code coefficients,
  sized by the rule (infer.sizes_for, no rehearsal), the neural backend alone with its
  self-check. Timesteps per second, bytes its kernels read per timestep
  (neuroceril_cpp.bytes_read), the time those bytes take at this core's streaming
  bandwidth (measured at the start of the run: the bound), the fraction of that bound
  reached, and whether the explanation equals the emulator's.
* ``orthogonal, mem 65,536``: the same with the memory registers at the old battery's
  sizes or above (65,536 units; the namespace registers as the rule says).
* ``random (baseline)``: today's representation until this change -- random codes, dense
  or low-rank weights, sized from an emulated rehearsal (Sizes.for_run x 1.5: 33-65k
  units) -- on the same demo for its first ``--baseline-steps`` timesteps (a whole run
  takes 15-70 minutes). Its first steps are its cheapest (its weights grow with the
  run), so its figure is, if anything, flattering.

The verdicts are counts: the same explanation as the emulator's, and the bytes the
kernels read per timestep (what a timestep costs the memory bus, the bound on a core).
Timesteps per second and the fraction of the bound reached are the median of --repeats
runs, each figure with the cores other processes used while it ran beside: context.
Writes OUT/neural_battery.md and OUT/neural_battery.png.
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core: the targets are per core
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402
import neuroceril_cpp as nc  # noqa: E402
import numpy as np  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path, list_demos  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.kb import load_kb  # noqa: E402
from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.inference.infer import (  # noqa: E402
    EXPLAIN,
    TREES,
    demo_facts,
    explain,
    parse_explanation,
    program_source,
    sizes_for,
    step_exprs,
    world_exprs,
)
from neuroceril.vm.build import Sizes  # noqa: E402
from neuroceril.vm.machine import Machine, _offer, load, render, tokens_of  # noqa: E402

NAME = "neural_battery"
# The CI demo and a toy demo: short runs of the battery, for --quick.
QUICK_DEMOS = ("remove_red_drive_1", "il")


def streaming_bandwidth() -> float:
    """This core's streaming read bandwidth, bytes/s: the fastest of three reading
    kernels over 512 MB (float sum, dot product, integer sum), best of 5 each."""
    a = np.ones(128 * 2**20, np.float32)
    kernels = (lambda: a.sum(), lambda: np.dot(a, a), lambda: a.view(np.int64).sum())
    best = float("inf")
    for kernel in kernels:
        for _ in range(5):
            t0 = time.perf_counter()
            kernel()
            best = min(best, time.perf_counter() - t0)
    return a.nbytes / best


def timed_run(machine: Machine, tokens: list[str], steps: int | None) -> dict[str, Any]:
    """Run a built machine on its input (all of it, or its first `steps` timesteps);
    return timesteps, wall seconds, bytes read and the load."""
    net = machine.built.net
    _offer(machine.built, tokens)  # the symbol I/O service, before the clock starts
    net.feed(tokens)
    nc.reset_bytes_read()
    before = common.busy()
    t0 = time.perf_counter()
    out = net.run(steps if steps is not None else machine.max_steps)
    wall = time.perf_counter() - t0
    return {
        "timesteps": out["steps"],
        "wall_s": wall,
        "bytes": nc.bytes_read(),
        "load": common.others(before, common.busy(), wall),
        "reason": out["reason"],
        "printed": render([sym for _, sym, _ in out["outputs"]]),
    }


def measure(
    name: str, kb: Any, baseline_steps: int, bandwidth: float, repeats: int = 1
) -> list[dict[str, Any]]:
    """One demo in each representation: build and run it `repeats` times (at least once)
    -> a row each: sizes, timesteps and bytes read (counts, the same every run: else
    RuntimeError), the median wall time and what follows from it, the cores other
    processes used, and (whole runs) whether the explanation is the emulator's."""
    demo = load_demo(demo_path(name))
    program = read_all(program_source(kb, len(demo.actions)))
    tokens = tokens_of(
        [*world_exprs(demo.objects), *(x for a in demo.actions for x in step_exprs(a)), EXPLAIN]
    )
    reference = explain(demo, kb, "emulated")
    rule = sizes_for(program, len(demo.actions), demo_facts(demo))
    image, _ = load(program)
    old = Sizes.for_run(image, reference.run.metrics, capacity=1.5, codes="random")
    rows = []
    for label, sizes, steps in (
        ("orthogonal", rule, None),
        ("orthogonal, mem 65,536", Sizes(mem=max(65536, rule.mem), ns=rule.ns), None),
        ("random (baseline)", old, baseline_steps),
    ):
        runs = []
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            # The baseline is the machine as it was: no self-check (it had none).
            machine = Machine(program, "neural", sizes=sizes, self_check=sizes.codes != "random")
            build_s = time.perf_counter() - t0
            r = timed_run(machine, tokens, steps)
            r["build_s"] = build_s
            runs.append(r)
            if (r["timesteps"], r["bytes"]) != (runs[0]["timesteps"], runs[0]["bytes"]):
                raise RuntimeError(f"{name}, {label}: repeats differ in timesteps or bytes read")
        r = runs[-1]
        printed = r.pop("printed")
        row = {
            "demo": name,
            "representation": label,
            "mem": machine.built.net.region("mem").size,
            "ns": machine.built.net.region("ns").size,
            "units": sum(machine.built.net.region(n).size for n in machine.built.net.regions),
            "build_s": round(statistics.median(x["build_s"] for x in runs), 2),
            "timesteps": r["timesteps"],
            "bytes": r["bytes"],
            "reason": r["reason"],
            "runs": len(runs),
            "wall_s": statistics.median(x["wall_s"] for x in runs),
            "load": max(x["load"] for x in runs),
        }
        row["timesteps_per_s"] = row["timesteps"] / row["wall_s"]
        row["bytes_per_timestep"] = row["bytes"] / max(row["timesteps"], 1)
        row["bound_us"] = 1e6 * row["bytes_per_timestep"] / bandwidth
        row["measured_us"] = 1e6 * row["wall_s"] / max(row["timesteps"], 1)
        row["fraction_of_bound"] = row["bound_us"] / row["measured_us"]
        if steps is None:
            ok = r["reason"] == "input_exhausted" and "error:" not in printed
            if ok:
                # The paper machine prints its trees when asked, after the timed run.
                shown = machine.feed([TREES])
                printed += "\n" + shown.output
                ok = shown.reason == "input_exhausted" and "error:" not in shown.output
            trees = parse_explanation(read_all(printed), demo.actions) if ok else None
            row["same_explanation"] = trees == reference.trees
            row["whole_run"] = True
        else:
            row["same_explanation"] = None
            row["whole_run"] = r["reason"] != "max_steps"
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]], bandwidth: float) -> list[str]:
    """The result's body: a row per demo and representation."""
    table = common.table(
        [
            "demo",
            "representation",
            "mem / ns units",
            "timesteps",
            "same tree",
            "bytes/timestep",
            "bound µs/timestep",
            "measured µs/timestep",
            "of bound",
            "timesteps/s",
            "runs",
            "others' cores",
        ],
        (
            [
                r["demo"],
                r["representation"],
                f"{r['mem']:,} / {r['ns']:,}",
                f"{r['timesteps']:,}" + ("" if r["whole_run"] else " (first)"),
                {True: "yes", False: "NO", None: "-"}[r["same_explanation"]],
                f"{r['bytes_per_timestep'] / 1e3:,.1f} kB",
                f"{r['bound_us']:,.2f}",
                f"{r['measured_us']:,.1f}",
                f"{100 * r['fraction_of_bound']:.1f}%",
                f"{r['timesteps_per_s']:,.0f}",
                r["runs"],
                f"{r['load']:.2f}",
            ]
            for r in rows
        ),
        "llrrlrrrrrrr",
    )
    return [
        f"One core (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}); streaming read "
        f"bandwidth {bandwidth / 1e9:.1f} GB/s (measured in this run): the bound is the "
        "bytes a timestep reads at that bandwidth. Times: the median of the runs; others' "
        "cores: the most that other processes kept busy during a run.",
        "",
        *table,
    ]


def summary(rows: list[dict[str, Any]]) -> str:
    """The paragraph under the picture: the counts' verdict, the times beside, and what
    is weak."""
    new = [r for r in rows if r["representation"] == "orthogonal"]
    base = {r["demo"]: r for r in rows if r["representation"] == "random (baseline)"}
    same = sum(bool(r["same_explanation"]) for r in new)
    pairs = [(n, base[n["demo"]]) for n in new if n["demo"] in base]
    fewer = [b["bytes_per_timestep"] / n["bytes_per_timestep"] for n, b in pairs]
    speed = [n["timesteps_per_s"] / b["timesteps_per_s"] for n, b in pairs]
    counts = (
        f"it reads {min(fewer):,.0f}x to {max(fewer):,.0f}x fewer bytes per timestep than the "
        f"random-code baseline (counted), and runs {min(speed):,.0f}x to {max(speed):,.0f}x "
        "more timesteps per second (timed, context)"
        if pairs
        else "no baseline was run"
    )
    return (
        f"The orthogonal machine gives the emulator's explanation on {same} of {len(new)} "
        f"demos; {counts}. Weak: the baseline runs only its first timesteps (its cheapest: "
        "its weights grow with the run), so its figures flatter it; the bound assumes every "
        "byte read streams from memory at the bandwidth measured once at the start; the "
        "times are medians on a shared 2-core machine."
    )


def plot(rows: list[dict[str, Any]]) -> Any:
    """Bytes per timestep (counted) and timesteps per second (timed), per demo and
    representation, on log scales."""
    fig, axes = common.figure(13, 4.5, 1, 2)
    demos = list(dict.fromkeys(r["demo"] for r in rows))
    reps = list(dict.fromkeys(r["representation"] for r in rows))
    width = 0.8 / max(1, len(reps))
    for ax, key, label in (
        (axes[0], "bytes_per_timestep", "bytes read per timestep (counted)"),
        (axes[1], "timesteps_per_s", "timesteps per second (median, context)"),
    ):
        for k, rep in enumerate(reps):
            by = {r["demo"]: r[key] for r in rows if r["representation"] == rep}
            ax.bar(
                [i + (k - (len(reps) - 1) / 2) * width for i in range(len(demos))],
                [by.get(d, 0) for d in demos],
                width,
                label=rep,
            )
        ax.set_xticks(range(len(demos)), demos, rotation=45, ha="right", fontsize=7)
        ax.set(yscale="log", title=label)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7)
    return fig


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = common.parser(
        __doc__,
        NAME,
        quick=f"{len(QUICK_DEMOS)} demos ({', '.join(QUICK_DEMOS)}), 1,000 baseline timesteps, "
        "one run of each",
    )
    p.add_argument("demos", nargs="*")
    p.add_argument("--baseline-steps", type=int, default=5000)
    p.add_argument(
        "--repeats",
        type=int,
        default=None,
        help="runs of each figure, the median time kept (default 3; 1 with --quick)",
    )
    args = p.parse_args(argv)
    known = list_demos()
    unknown = [d for d in args.demos if d not in known]
    if unknown:
        p.error(f"unknown demo(s) {', '.join(unknown)}; expected some of {', '.join(known)}")
    if args.quick:
        args.demos = args.demos or list(QUICK_DEMOS)
        args.baseline_steps = min(args.baseline_steps, 1000)
    if args.repeats is None:
        args.repeats = 1 if args.quick else 3
    demos = args.demos or known
    report = common.Report(
        NAME,
        "The battery on the neural machine, beside the representation it replaced",
        argv,
        settings=f"demos {', '.join(demos)}; the baseline's first {args.baseline_steps:,} "
        f"timesteps; {args.repeats} run(s) of each figure"
        + (" (--quick)" if args.quick else "")
        + ".",
    )
    kb = load_kb(kb_path("il"))
    bandwidth = streaming_bandwidth()
    rows: list[dict[str, Any]] = []
    for name in common.progress(demos, desc="neural battery", unit="demo"):
        rows += measure(name, kb, args.baseline_steps, bandwidth, args.repeats)
    path = report.write(args.out, markdown(rows, bandwidth), summary(rows), plot(rows))
    print(path.read_text())
    new = [r for r in rows if r["representation"] == "orthogonal"]
    return 0 if all(r["same_explanation"] for r in new) else 1


if __name__ == "__main__":
    sys.exit(main())
