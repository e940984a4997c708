"""Publish latency of the ROS bridge: for each streamed action, the time from publishing it
to receiving the updated explanation (a private roscore on loopback, the bridge started
with rosrun in /neuroceril with its journal on -- each acknowledged action is fsync'd to
disk first -- and this process streaming the battery).  The emulated backend runs the
whole battery; the neural backend only the demos given with --neural (none by default).

    build/ros/venv/bin/python benchmarks/ros_bench.py --out out/ros_bench

Needs what scripts/install.sh sets up (ROS 1, build/ros/venv, build/ros/ws).  Writes
results.json (every latency) and results.md (the table) to --out.
"""

from __future__ import annotations

import argparse
import json
import os
import pkgutil
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SETUP = REPO / "build" / "ros" / "ws" / "devel" / "setup.bash"
BUDGET_MS = 100.0
NS = "/neuroceril"

try:
    import rospy
except ImportError:
    sys.exit(
        f"rospy is not importable by {sys.executable}: run this with "
        "build/ros/venv/bin/python (scripts/install.sh sets it up)"
    )
if not SETUP.is_file():
    sys.exit(f"{SETUP} missing: run scripts/install.sh")

sys.path.insert(0, str(REPO / "python"))
import neuroceril  # noqa: E402

neuroceril.__path__.append(str(REPO / "ros" / "src" / "neuroceril"))
from neuroceril.ros.harness import RosGraph, sourced_env  # noqa: E402

for _p in reversed(sourced_env(SETUP).get("PYTHONPATH", "").split(os.pathsep)):
    if _p and _p not in sys.path:
        sys.path.insert(1, _p)
neuroceril.__path__ = pkgutil.extend_path(neuroceril.__path__, "neuroceril")

from neuroceril.formats.data import demo_path, list_demos  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.ros.streamer import DemoStreamer, StreamError  # noqa: E402


def run_backend(
    graph: RosGraph,
    streamer: DemoStreamer,
    backend: str,
    demos: list[str],
    repeats: int,
    sizes: str,
    journal: bool = True,
) -> dict[str, dict]:
    """Start a bridge with this backend; stream each demo `repeats` times; stop it."""
    name = f"bridge_{backend}"
    params: dict[str, object] = {"backend": backend}
    if not journal:
        params["journal"] = "off"
    if sizes:
        params["sizes"] = sizes
    graph.node(name, "bridge.py", ns=NS, node_name=name, **params)
    try:
        streamer.wait_connected(120.0)
        out: dict[str, dict] = {}
        for demo_name in demos:
            demo = load_demo(demo_path(demo_name))
            lat: list[float] = []
            inf: list[float] = []
            error = None
            for _ in range(repeats):
                try:
                    res = streamer.stream(demo)
                except StreamError as err:
                    res, error = err.streamed, str(err)
                lat += [t * 1000 for t in res.latencies]
                inf += [e.inference_time * 1000 for e in res.explanations]
                if error:
                    break
            out[demo_name] = {
                "actions": len(demo.actions),
                "latency_ms": lat,
                "inference_ms": inf,
                "error": error,
            }
            shown = (
                f"median {statistics.median(lat):8.1f} ms  worst {max(lat):8.1f} ms"
                if lat
                else "no explanation"
            )
            print(
                f"{backend:8s} {demo_name:26s} {shown}" + (f"  ERROR {error}" if error else ""),
                flush=True,
            )
        return out
    finally:
        graph.stop(name)


def summary(rows: dict[str, dict]) -> dict[str, float]:
    allv = [v for r in rows.values() for v in r["latency_ms"]] or [float("nan")]
    return {
        "actions": len(allv),
        "median_ms": statistics.median(allv),
        "worst_ms": max(allv),
        "p95_ms": sorted(allv)[int(0.95 * (len(allv) - 1))],
        "errors": sum(1 for r in rows.values() if r.get("error")),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/ros_bench")
    ap.add_argument("--demos", nargs="*", default=None, help="emulated: these (default all)")
    ap.add_argument(
        "--neural",
        nargs="*",
        default=[],
        help="demos for the neural backend (default none: skip it)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="streams of each demo (emulated)")
    ap.add_argument("--neural-sizes", default="", help="~sizes for the neural bridge")
    ap.add_argument("--no-journal", action="store_true", help="run the bridge with ~journal off")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    graph = RosGraph(SETUP, out / "logs")
    results: dict = {
        "machine": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
        "python": sys.version.split()[0],
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "budget_ms": BUDGET_MS,
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "backends": {},
    }
    try:
        graph.start_master()
        rospy.init_node("ros_bench", anonymous=True, disable_signals=True)
        streamer = DemoStreamer(NS, timeout=1800.0, resend_after=60.0)
        emulated = run_backend(
            graph,
            streamer,
            "emulated",
            args.demos or list_demos(),
            args.repeats,
            "",
            journal=not args.no_journal,
        )
        results["journal"] = not args.no_journal
        results["backends"]["emulated"] = {"demos": emulated, "summary": summary(emulated)}
        if args.neural:
            neural = run_backend(graph, streamer, "neural", args.neural, 1, args.neural_sizes)
            results["backends"]["neural"] = {"demos": neural, "summary": summary(neural)}
    finally:
        rospy.signal_shutdown("benchmark done")
        graph.close()
    (out / "results.json").write_text(json.dumps(results, indent=1))
    lines = [
        "| backend | demo | actions | median (ms) | worst (ms) | machine time, median (ms) |",
        "|---|---|---|---|---|---|",
    ]
    for backend, b in results["backends"].items():
        for name, r in b["demos"].items():
            if not r["latency_ms"]:
                lines.append(f"| {backend} | {name} | {r['actions']} | - | - | {r['error']} |")
                continue
            note = f" (then: {r['error']})" if r.get("error") else ""
            lines.append(
                f"| {backend} | {name} | {r['actions']} | "
                f"{statistics.median(r['latency_ms']):.1f} | {max(r['latency_ms']):.1f} "
                f"| {statistics.median(r['inference_ms']):.1f}{note} |"
            )
        s = b["summary"]
        lines.append(
            f"| {backend} | **all** | {s['actions']} | **{s['median_ms']:.1f}** | "
            f"**{s['worst_ms']:.1f}** | (p95 {s['p95_ms']:.1f}) |"
        )
    (out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    em = results["backends"]["emulated"]["summary"]
    ok = em["worst_ms"] <= BUDGET_MS and not em["errors"]
    print(
        f"emulated: median {em['median_ms']:.1f} ms, worst {em['worst_ms']:.1f} ms "
        f"({'within' if ok else 'OVER'} the {BUDGET_MS:.0f} ms budget)"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
