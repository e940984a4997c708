"""Battery demonstrations on the neural machine, checked step by step against the
emulator (the check backend), or on the neural machine alone.

    python3 benchmarks/neural_battery.py remove_red_drive_1 remove_red_drive_2 \
        [--backend check|neural] [--capacity 1.5] [--out out/neural]

For each demo it reports whether the run was clean (no region of the neural machine
decoded to a symbol other than the emulator's), whether the explanation equals the
emulated one, the sizes, timesteps and wall time, and writes DIR/neural.json and
DIR/neural.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

from neuroceril.data import demo_path, kb_path
from neuroceril.demo import load_demo
from neuroceril.infer import explain, program_source
from neuroceril.kb import load_kb
from neuroceril.reader import read_all
from neuroceril.vm.build import Sizes
from neuroceril.vm.machine import load
from tqdm import tqdm


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("demos", nargs="+")
    ap.add_argument("--backend", choices=("check", "neural"), default="check")
    ap.add_argument("--capacity", type=float, default=1.5, help="Sizes.for_run capacity")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="out/neural")
    args = ap.parse_args(argv)
    kb = load_kb(kb_path("il"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in args.demos:
        demo = load_demo(demo_path(name))
        image, _ = load(read_all(program_source(kb, len(demo.actions))))
        reference = explain(demo, kb, "emulated")
        # The emulator's rehearsal says how much the run learns (after its setup, which
        # learns less: `capacity` leaves room for it); size for that.
        sizes = Sizes.for_run(image, reference.run.metrics, capacity=args.capacity)
        total = reference.run.timesteps
        desc = f"{name} {args.backend} mem={sizes.mem} ns={sizes.ns}"
        with tqdm(total=total, desc=desc, unit="ts", unit_scale=True) as bar:
            t0 = time.perf_counter()
            inf = explain(demo, kb, args.backend, seed=args.seed, sizes=sizes, progress=bar.update)
            wall = time.perf_counter() - t0
        mm = inf.run.mismatch
        row = {
            "demo": name,
            "backend": args.backend,
            "mem": sizes.mem,
            "ns": sizes.ns,
            "cells": len(image.cells),
            "reason": inf.run.reason,
            "clean": inf.ok,
            "mismatch": None if mm is None else str(mm),
            "same_explanation": inf.trees == reference.trees,
            "timesteps": inf.run.timesteps,
            "wall_s": round(wall, 1),
            "timesteps_per_s": round(inf.run.timesteps / wall),
            "emulated_wall_s": None,
            "peak_rss_gb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20, 2),
        }
        t0 = time.perf_counter()
        explain(demo, kb, "emulated")
        row["emulated_wall_s"] = round(time.perf_counter() - t0, 3)
        print(json.dumps(row), flush=True)
        rows.append(row)
    (out / "neural.json").write_text(json.dumps(rows, indent=1) + "\n")
    head = "| demo | backend | mem | ns | clean | same tree | timesteps | wall s | ts/s | RSS GB |"
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        lines.append(
            f"| {r['demo']} | {r['backend']} | {r['mem']} | {r['ns']} | {r['clean']} | "
            f"{r['same_explanation']} | {r['timesteps']} | {r['wall_s']} | "
            f"{r['timesteps_per_s']} | {r['peak_rss_gb']} |"
        )
    env = f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}"
    (out / "neural.md").write_text("\n".join(lines) + f"\n\n{env}\n")
    print("\n".join(lines))
    return 0 if all(r["clean"] and r["same_explanation"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
