"""Publish latency of the ROS bridge: for each streamed action, the time from publishing it
to receiving the updated explanation (a private roscore on loopback, the bridge started
with rosrun in /neuroceril with its journal on -- each acknowledged action is fsync'd to
disk first -- and this process streaming the battery).  The emulated backend runs the
whole battery; the neural backend only the demos given with --neural (none by default).

    build/ros/venv/bin/python benchmarks/ros_bench.py --out out/ros_bench

Needs what scripts/install.sh sets up (ROS 1, build/ros/venv, build/ros/ws).  The
verdict is that every streamed action got its explanation; the latencies (median and
worst of --repeats streams of each demo) are wall times on a shared machine, set against
the 100 ms budget as context.  Writes OUT/ros_bench.md and OUT/ros_bench.png (the bridge's
logs go to out/ros_bench/logs).
"""

from __future__ import annotations

import os
import pkgutil
import statistics
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SETUP = REPO / "build" / "ros" / "ws" / "devel" / "setup.bash"
NAME = "ros_bench"
BUDGET_MS = 100.0
LOGS = REPO / "out" / "ros_bench" / "logs"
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
sys.path.insert(0, str(REPO / "benchmarks"))
import common  # noqa: E402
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
    """One backend's demos -> the latencies of all their actions: count, median, worst,
    95th percentile, and how many demos stopped with an error."""
    allv = [v for r in rows.values() for v in r["latency_ms"]] or [float("nan")]
    return {
        "actions": len(allv),
        "median_ms": statistics.median(allv),
        "worst_ms": max(allv),
        "p95_ms": sorted(allv)[int(0.95 * (len(allv) - 1))],
        "errors": sum(1 for r in rows.values() if r.get("error")),
    }


def markdown(results: dict) -> list[str]:
    """The result's body: a row per backend and demo, and one for all of a backend's."""
    rows = []
    for backend, b in results["backends"].items():
        for name, r in b["demos"].items():
            lat, inf = r["latency_ms"], r["inference_ms"]
            rows.append(
                [
                    backend,
                    name,
                    r["actions"],
                    len(lat),
                    f"{statistics.median(lat):.1f}" if lat else "-",
                    f"{max(lat):.1f}" if lat else "-",
                    f"{statistics.median(inf):.1f}" if inf else "-",
                    r.get("error") or "",
                ]
            )
        s = b["summary"]
        rows.append(
            [
                backend,
                "**all**",
                "",
                s["actions"],
                f"**{s['median_ms']:.1f}**",
                f"**{s['worst_ms']:.1f}** (p95 {s['p95_ms']:.1f})",
                "",
                f"{s['errors']} demo(s) stopped" if s["errors"] else "",
            ]
        )
    return [
        f"Journal {'on' if results['journal'] else 'off'}; latency: publishing an action "
        "to receiving its explanation, wall ms; machine time: the inference's own, as the "
        f"bridge reports it. Budget {BUDGET_MS:.0f} ms (context).",
        "",
        *common.table(
            [
                "backend",
                "demo",
                "actions",
                "latencies",
                "median ms",
                "worst ms",
                "machine time, median ms",
                "error",
            ],
            rows,
            "llrrrrrl",
        ),
    ]


def plot(results: dict) -> object:
    """Every action's latency per demo (emulated; and the network's if run), with the
    budget."""
    fig, (ax,) = common.figure(12, 4.5)
    labels, data = [], []
    for backend, b in results["backends"].items():
        for name, r in b["demos"].items():
            labels.append(f"{name} ({backend})")
            data.append(r["latency_ms"] or [float("nan")])
    ax.boxplot(data)
    ax.set_xticks(range(1, len(labels) + 1), labels)
    ax.axhline(BUDGET_MS, color="C3", ls="--", label=f"{BUDGET_MS:.0f} ms budget")
    ax.set(ylabel="publish to explanation (ms)", yscale="log", title="ROS bridge latency")
    ax.tick_params(axis="x", rotation=60, labelsize=7)
    ax.legend()
    return fig


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = common.parser(__doc__, NAME)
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
    args = ap.parse_args(argv)
    known = list_demos()
    unknown = [d for d in [*(args.demos or []), *args.neural] if d not in known]
    if unknown:
        ap.error(f"unknown demo(s) {', '.join(unknown)}; expected some of {', '.join(known)}")
    report = common.Report(
        NAME,
        "ROS bridge: publish-to-explanation latency",
        argv,
        settings=f"{args.repeats} stream(s) of each demo on the emulated bridge"
        + (f"; the network on {', '.join(args.neural)}" if args.neural else "")
        + f"; journal {'off' if args.no_journal else 'on'}.",
        python="build/ros/venv/bin/python",
    )
    LOGS.mkdir(parents=True, exist_ok=True)
    graph = RosGraph(SETUP, LOGS)
    results: dict = {"journal": not args.no_journal, "backends": {}}
    try:
        graph.start_master()
        rospy.init_node("ros_bench", anonymous=True, disable_signals=True)
        streamer = DemoStreamer(NS, timeout=1800.0, resend_after=60.0)
        emulated = run_backend(
            graph,
            streamer,
            "emulated",
            args.demos or known,
            args.repeats,
            "",
            journal=not args.no_journal,
        )
        results["backends"]["emulated"] = {"demos": emulated, "summary": summary(emulated)}
        if args.neural:
            neural = run_backend(graph, streamer, "neural", args.neural, 1, args.neural_sizes)
            results["backends"]["neural"] = {"demos": neural, "summary": summary(neural)}
    finally:
        rospy.signal_shutdown("benchmark done")
        graph.close()
    em = results["backends"]["emulated"]["summary"]
    errors = sum(b["summary"]["errors"] for b in results["backends"].values())
    said = (
        f"On the emulated bridge the median action was explained {em['median_ms']:.1f} ms "
        f"after it was published and the worst {em['worst_ms']:.1f} ms "
        f"({'within' if em['worst_ms'] <= BUDGET_MS else 'over'} the {BUDGET_MS:.0f} ms "
        f"budget, as context); {errors} demo(s) stopped with an error. Weak: the latency is "
        "wall time on loopback on a shared 2-core machine (the bridge, roscore and this "
        "process share it with other work), the journal's fsync depends on the disk, and "
        "the network's bridge runs only the demos --neural names."
    )
    path = report.write(args.out, markdown(results), said, plot(results))
    print(path.read_text())
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
