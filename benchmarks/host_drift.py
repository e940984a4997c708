#!/usr/bin/env python3
"""How this host's speed drifts: per core, over time, and across workloads.

    python3 benchmarks/host_drift.py [--seconds 90] [--out out/host-drift]

Two measurements, each with nothing else running:

* cores: one process pinned to each core runs host_probe's probe (a fixed 0.3 ms loop)
  over and over for --seconds; per quarter second, its median. Per core: the probe's
  nominal time (the 10th percentile), the share of the time it ran slower than
  host_probe.CLEAN times that, and how much slower; and the correlation of the two
  cores' (log) times: whether a spell slows one core or the machine.
* workloads: one process runs, in turn, the same 10-action batch run on the network
  and on the emulator (scaling.make, discards and drawers), a matrix product, the
  probe's loop repeated and a memory gather, for --seconds; their times' range and
  the correlation of their logs: whether one workload's slow spell is every one's.

This is what benchmarks/host_probe.py rests on: the probe can tell that the work it
sits between ran slow only if the spells slow all of it together, on the core it runs
on (and a probe on the other core could not: the cores' spells are apart).
Writes OUT/host-drift.md, OUT/host-drift.json and OUT/host-drift.png.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import host_probe  # noqa: E402
import scaling  # noqa: E402

BIN_S = 0.25


def _core_trace(core: int, seconds: float) -> list[tuple[float, float]]:
    """The probe's (time, seconds) on one core, back to back for `seconds`."""
    os.sched_setaffinity(0, {core})
    out, end = [], time.perf_counter() + seconds
    while (t := time.perf_counter()) < end:
        out.append((t, host_probe.probe()))
    return out


def cores(seconds: float) -> dict[str, Any]:
    """Both cores probed at once, one process each; binned, summarised, correlated."""
    import numpy as np

    n = min(2, os.cpu_count() or 1)
    with mp.get_context("spawn").Pool(n) as pool:
        traces = pool.starmap(_core_trace, [(c, seconds) for c in range(n)])
    t0 = max(tr[0][0] for tr in traces)
    t1 = min(tr[-1][0] for tr in traces)
    edges = np.arange(t0, t1, BIN_S)
    binned = []
    for tr in traces:
        a = np.array(tr)
        idx = np.digitize(a[:, 0], edges)
        binned.append([float(np.median(a[idx == i, 1])) for i in range(1, len(edges))])
    per_core = [summary(b) for b in binned]
    corr = float(np.corrcoef(np.log(binned[0]), np.log(binned[1]))[0, 1]) if n > 1 else 1.0
    return {"per_core": per_core, "correlation": corr, "binned_ms": binned, "bin_s": BIN_S}


def summary(times: list[float]) -> dict[str, float]:
    """A core's binned probe times -> its nominal (10th percentile, in ms), the share of
    the bins slower than host_probe.CLEAN times that, and their median over it."""
    import numpy as np

    v = np.array(times)
    nominal = float(np.percentile(v, 10))
    slow = v > host_probe.CLEAN * nominal
    return {
        "nominal_ms": 1e3 * nominal,
        "slow_share": float(slow.mean()),
        "slow_factor": float(np.median(v[slow]) / nominal) if slow.any() else 1.0,
    }


def workloads(seconds: float) -> dict[str, Any]:
    """The workloads in turn on one core for `seconds`: their times and correlations."""
    import numpy as np
    from neuroceril.inference.infer import explain

    os.sched_setaffinity(0, {0})
    kb = scaling._kb()
    a = np.random.default_rng(0).standard_normal((96, 96))
    big = np.random.default_rng(1).standard_normal(1 << 21)  # 16 MB
    idx = np.random.default_rng(2).integers(0, big.size, 1 << 16)
    demos = {s: scaling.make(s, 10) for s in ("discards", "drawers")}

    def run(shape: str, backend: str) -> float:
        return explain(demos[shape], kb, backend).cpu_seconds["inference"]

    def timed(fn: Any) -> float:
        c = time.process_time()
        fn()
        return time.process_time() - c

    work = {
        "network, drawers": lambda: run("drawers", "neural"),
        "emulator, discards": lambda: run("discards", "emulated"),
        "matrix product": lambda: timed(lambda: [a @ a.T for _ in range(60)]),
        "probe loop x10": lambda: timed(lambda: [host_probe.probe() for _ in range(10)]),
        "memory gather": lambda: timed(lambda: [big.take(idx).sum() for _ in range(20)]),
    }
    for fn in work.values():
        fn()  # untimed: warm the caches and the machine's first build
    rows: dict[str, list[float]] = {k: [] for k in work}
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        for k, fn in work.items():
            rows[k].append(fn())
    logs = np.log(np.array([rows[k] for k in work]))
    return {"times_s": rows, "correlation": np.corrcoef(logs).tolist(), "rounds": len(logs[0])}


def report(data: dict[str, Any]) -> str:
    """The markdown of both measurements."""
    c, w = data["cores"], data["workloads"]
    lines = [
        "# How this host's speed drifts",
        "",
        f"{data['machine']}; {data['seconds']:g} s each; load before: {data['load']:.2f}.",
        "",
        f"## Cores: the probe on each, at once (medians of {c['bin_s']:g} s)",
        "",
        "| core | probe nominal ms | share of the time slow | slow by |",
        "|---:|---:|---:|---:|",
    ]
    for i, p in enumerate(c["per_core"]):
        lines.append(
            f"| {i} | {p['nominal_ms']:.3f} | {p['slow_share']:.0%} | {p['slow_factor']:.2f}x |"
        )
    lines += [
        "",
        f"Correlation of the two cores' log times: {c['correlation']:.2f} "
        "(a spell slows one core, not the machine, if it is near 0).",
        "",
        f"## Workloads, in turn on one core ({w['rounds']} rounds)",
        "",
        "| workload | fastest ms | median | slowest | " + " | ".join(w["times_s"]) + " |",
        "|:---|---:|---:|---:|" + "---:|" * len(w["times_s"]),
    ]
    for (k, v), row in zip(w["times_s"].items(), w["correlation"]):
        s = sorted(v)
        lines.append(
            f"| {k} | {1e3 * s[0]:.2f} | {1e3 * s[len(s) // 2]:.2f} | {1e3 * s[-1]:.2f} | "
            + " | ".join(f"{x:.2f}" for x in row)
            + " |"
        )
    lines += ["", "The columns on the right: the correlation of the logs of the times.", ""]
    return "\n".join(lines)


def plot(data: dict[str, Any], path: Path) -> None:
    """The cores' probe over time, and each workload's time over its fastest."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 7), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots(2, 1)
    c = data["cores"]
    for i, b in enumerate(c["binned_ms"]):
        x = [c["bin_s"] * k for k in range(len(b))]
        ax[0].plot(x, [1e3 * v for v in b], label=f"core {i}", lw=0.8)
    ax[0].set(title="The probe on each core, at once", xlabel="s", ylabel="probe ms")
    for k, v in data["workloads"]["times_s"].items():
        ax[1].plot([x / min(v) for x in v], label=k, lw=0.8)
    ax[1].set(title="Workloads in turn on one core", xlabel="round", ylabel="time / fastest")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=90.0)
    p.add_argument("--out", default="out/host-drift")
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import platform

    data: dict[str, Any] = {
        "machine": f"{platform.node()}, {os.cpu_count()} cores",
        "seconds": args.seconds,
        "load": os.getloadavg()[0],
    }
    data["cores"] = cores(args.seconds)
    data["workloads"] = workloads(args.seconds)
    (out / "host-drift.json").write_text(json.dumps(data))
    (out / "host-drift.md").write_text(report(data))
    plot(data, out / "host-drift.png")
    print((out / "host-drift.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
