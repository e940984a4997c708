#!/usr/bin/env python3
"""The battery on the neural machine, side by side with the representation it replaced.

    python3 benchmarks/neural_battery.py [DEMO ...] [--baseline-steps 5000] [--out out/neural]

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

Every figure records the load (cores used by other processes while it ran). Writes
DIR/neural.json and DIR/neural.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core: the targets are per core
ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "python"))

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
from tqdm import tqdm  # noqa: E402


def _busy() -> tuple[float, float]:
    """(all CPU seconds used on the machine, this process's CPU seconds) so far."""
    with open("/proc/stat") as f:
        fields = [float(v) for v in f.readline().split()[1:]]
    tick = os.sysconf("SC_CLK_TCK")
    idle = fields[3] + fields[4]
    me = resource.getrusage(resource.RUSAGE_SELF)
    return (sum(fields) - idle) / tick, me.ru_utime + me.ru_stime


def _load(before: tuple[float, float], after: tuple[float, float], wall: float) -> float:
    """Cores other processes kept busy between two _busy() readings over `wall` s."""
    return max(0.0, ((after[0] - before[0]) - (after[1] - before[1])) / max(wall, 1e-9))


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
    before = _busy()
    t0 = time.perf_counter()
    out = net.run(steps if steps is not None else machine.max_steps)
    wall = time.perf_counter() - t0
    return {
        "timesteps": out["steps"],
        "wall_s": wall,
        "bytes": nc.bytes_read(),
        "load": _load(before, _busy(), wall),
        "reason": out["reason"],
        "printed": render([sym for _, sym, _ in out["outputs"]]),
    }


def measure(name: str, kb: Any, baseline_steps: int, bandwidth: float) -> list[dict[str, Any]]:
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
        t0 = time.perf_counter()
        # The baseline is the machine as it was: no self-check (it had none).
        machine = Machine(program, "neural", sizes=sizes, self_check=sizes.codes != "random")
        build_s = time.perf_counter() - t0
        r = timed_run(machine, tokens, steps)
        printed = r.pop("printed")
        row = {
            "demo": name,
            "representation": label,
            "mem": machine.built.net.region("mem").size,
            "ns": machine.built.net.region("ns").size,
            "units": sum(machine.built.net.region(n).size for n in machine.built.net.regions),
            "build_s": round(build_s, 2),
            **r,
        }
        row["timesteps_per_s"] = r["timesteps"] / r["wall_s"]
        row["bytes_per_timestep"] = r["bytes"] / max(r["timesteps"], 1)
        row["bound_us"] = 1e6 * row["bytes_per_timestep"] / bandwidth
        row["measured_us"] = 1e6 * r["wall_s"] / max(r["timesteps"], 1)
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
        print(
            json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in row.items()}),
            flush=True,
        )
    return rows


def markdown(rows: list[dict[str, Any]], bandwidth: float) -> str:
    head = (
        f"One core (OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}); streaming read bandwidth "
        f"{bandwidth / 1e9:.1f} GB/s (measured in this run). Load: cores used by other processes "
        "while the figure was measured.\n\n"
        "| demo | representation | mem / ns units | timesteps | ts/s | bytes/ts | bound µs/ts | "
        "measured µs/ts | of bound | same tree | load |\n|" + "---|" * 11 + "\n"
    )
    lines = []
    for r in rows:
        steps = f"{r['timesteps']:,}" + ("" if r["whole_run"] else " (first)")
        same = {True: "yes", False: "NO", None: "—"}[r["same_explanation"]]
        lines.append(
            f"| {r['demo']} | {r['representation']} | {r['mem']:,} / {r['ns']:,} | {steps} | "
            f"{r['timesteps_per_s']:,.0f} | {r['bytes_per_timestep'] / 1e3:,.1f} kB | "
            f"{r['bound_us']:,.2f} | {r['measured_us']:,.1f} | "
            f"{100 * r['fraction_of_bound']:.1f}% | "
            f"{same} | {r['load']:.2f} |"
        )
    new = [r for r in rows if r["representation"] == "orthogonal"]
    base = [r for r in rows if r["representation"] == "random (baseline)"]
    tail = ""
    if new and base:
        pairs = list(zip(new, base))
        speed = [n["timesteps_per_s"] / b["timesteps_per_s"] for n, b in pairs]
        fewer = min(b["bytes_per_timestep"] / n["bytes_per_timestep"] for n, b in pairs)
        tail = (
            f"\n\nOrthogonal over baseline: {min(speed):,.0f}x to {max(speed):,.0f}x timesteps/s; "
            f"at least {fewer:,.0f}x fewer bytes per timestep.\n"
        )
    return head + "\n".join(lines) + tail


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("demos", nargs="*")
    ap.add_argument("--baseline-steps", type=int, default=5000)
    ap.add_argument("--out", default="out/neural")
    args = ap.parse_args(argv)
    kb = load_kb(kb_path("il"))
    demos = args.demos or list_demos()
    bandwidth = streaming_bandwidth()
    rows: list[dict[str, Any]] = []
    for name in tqdm(demos, desc="neural battery", unit="demo"):
        rows += measure(name, kb, args.baseline_steps, bandwidth)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "neural.json").write_text(
        json.dumps({"bandwidth": bandwidth, "rows": rows}, indent=1) + "\n"
    )
    text = markdown(rows, bandwidth)
    (out / "neural.md").write_text(text + "\n")
    print(text)
    new = [r for r in rows if r["representation"] == "orthogonal"]
    return 0 if all(r["same_explanation"] for r in new) else 1


if __name__ == "__main__":
    sys.exit(main())
