"""Cost of the interleaved order against length and against interleaving degree.

Two families of synthetic demonstrations, built here:

* ``two_hands(rounds)``: with kb/il.kb, round after round the left hand discards a
  cartridge while the right hand opens (odd rounds) or closes (even rounds) the dock
  drawer, their steps alternating: 6 actions and 2 top-level intentions a round,
  interleaving degree 2;
* ``braided(degree, tasks)``: with a three-step schema (task x) = (a x) (b x) (c x),
  `degree` tasks at a time, their steps round robin (a1 a2 .. b1 b2 .. c1 c2 ..), so
  `degree` intentions are open at once and each next effect ends `degree` actions after
  the one before it (the window is set to max(6, degree)).

and ``two_hands(8)`` at windows 4 to 12: the window, more than the degree, sets how
many configurations the machine keeps.

Each demonstration runs on the emulator in the interleaved order (and the fixed order,
as a baseline measured in the same run: it cannot group interleaved steps, so it leaves
every action at the top level). Reported: timesteps, CPU seconds and learned attractors
per action, and the top-level intentions found against those the generator made.

    python3 benchmarks/interleaving.py [--quick] [--out out/interleaving]

writes interleaving.json, interleaving.md and interleaving.png.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

from neuroceril.formats.demo import Action, Change, Demo  # noqa: E402
from neuroceril.formats.kb import KB, load_kb, parse_kb  # noqa: E402

BRAIDED_KB = """
; A task is three steps on one object, in order.
(schema (task x) (effect (a x)) (effect (b x)) (effect (c x)))
"""


def _grip(g: str, obj: str) -> Change:
    return Change(g, "gripping", obj)


def two_hands(rounds: int) -> Demo:
    """`rounds` rounds of: the left hand discards cartridge c<k> while the right opens or
    closes the drawer, their steps alternating (6 actions a round)."""
    objects: dict[str, dict[str, Any]] = {
        "left_gripper": {"gripping": "none"},
        "right_gripper": {"gripping": "none"},
        "discard-bin": {"identity": "Bin"},
        "drawer": {"identity": "DockDrawer"},
    }
    actions: list[Action] = []
    for k in range(1, rounds + 1):
        c = f"c{k}"
        objects[c] = {"identity": "Cartridge"}
        opening = "true" if k % 2 else "false"
        actions += [
            Action("move_arm_and_grasp", ("left_gripper", c), [_grip("left_gripper", c)]),
            Action(
                "move_arm_and_grasp",
                ("right_gripper", "drawer"),
                [_grip("right_gripper", "drawer")],
            ),
            Action("move_grasped_object", ("left_gripper", "discard-bin", "false")),
            Action("move_grasped_object", ("right_gripper", "drawer", opening)),
            Action("release", ("left_gripper",), [_grip("left_gripper", "none")]),
            Action("release", ("right_gripper",), [_grip("right_gripper", "none")]),
        ]
    return Demo(f"two_hands_{rounds}", f"Two hands, {rounds} rounds", objects, actions)


def braided(degree: int, tasks: int) -> Demo:
    """`tasks` three-step tasks, `degree` at a time, their steps round robin."""
    objects = {f"o{k}": {"kind": "thing"} for k in range(1, tasks + 1)}
    actions: list[Action] = []
    for first in range(1, tasks + 1, degree):
        group = [f"o{k}" for k in range(first, min(first + degree, tasks + 1))]
        for step in ("a", "b", "c"):
            actions += [Action(step, (o,)) for o in group]
    return Demo(f"braided_{degree}_{tasks}", f"Braided, degree {degree}", objects, actions)


def run(demo: Demo, kb: KB, window: int, expected_top: int) -> dict[str, Any]:
    """Explain `demo` in both orders on the emulator; return the measurements."""
    from neuroceril.inference.infer import explain

    out: dict[str, Any] = {"demo": demo.name, "actions": len(demo.actions), "window": window}
    for order in ("interleaved", "fixed"):
        t = time.process_time()
        inf = explain(demo, kb, order=order, window=window)
        cpu = time.process_time() - t
        n = len(demo.actions)
        out[order] = {
            "ok": inf.ok,
            "top_level": len(inf.trees),
            "timesteps_per_action": inf.run.timesteps / n,
            "cpu_ms_per_action": 1000 * cpu / n,
            "attractors_per_action": inf.run.metrics["attractors"] / n,
        }
    out["expected_top_level"] = expected_top
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer and shorter demonstrations")
    ap.add_argument("--out", default="out/interleaving", help="output directory")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    root = Path(__file__).resolve().parents[1]
    il = load_kb(root / "kb" / "il.kb")
    braid_kb = parse_kb(BRAIDED_KB, "<braided>")
    rounds = (2, 8, 32) if args.quick else (2, 8, 32, 64, 128)
    degrees = (1, 2, 3) if args.quick else (1, 2, 3, 4, 5, 6)
    jobs: list[tuple[str, Demo, KB, int, int, int]] = [
        ("length", two_hands(r), il, 6, 2 * r, 2) for r in rounds
    ]
    tasks = 12 if args.quick else 60
    jobs += [("degree", braided(d, tasks), braid_kb, max(6, d), tasks, d) for d in degrees]
    windows = (4, 6) if args.quick else (4, 6, 8)  # past 8 the cost explodes (README)
    jobs += [("window", two_hands(8), il, w, 16, 2) for w in windows]
    results = []
    for family, demo, kb, window, top, degree in tqdm(jobs, desc="interleaving", unit="demo"):
        r = run(demo, kb, window, top)
        r.update(family=family, degree=degree)
        results.append(r)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"load": os.getloadavg(), "quick": args.quick}
    (out / "interleaving.json").write_text(json.dumps({"settings": settings, "results": results}))
    md = markdown(results, settings)
    (out / "interleaving.md").write_text(md)
    plot(results, out / "interleaving.png")
    sys.stdout.write(md)
    return 0 if all(r["interleaved"]["ok"] for r in results) else 1


def markdown(results: list[dict[str, Any]], settings: dict[str, Any]) -> str:
    """The results as a markdown table, with the load they were measured at."""
    load = ", ".join(f"{x:.2f}" for x in settings["load"])
    lines = [
        f"Interleaved order on the emulator (load {load}); the fixed order in the same run.",
        "",
        "| demo | degree | actions | W | top level (made) | interleaved ts/action | "
        "CPU ms/action | attractors/action | fixed: top level, ts/action |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        i, f = r["interleaved"], r["fixed"]
        lines.append(
            f"| {r['demo']} | {r['degree']} | {r['actions']} | {r['window']} | "
            f"{i['top_level']} ({r['expected_top_level']}) | {i['timesteps_per_action']:,.0f} | "
            f"{i['cpu_ms_per_action']:.1f} | {i['attractors_per_action']:.0f} | "
            f"{f['top_level']}, {f['timesteps_per_action']:,.0f} |"
        )
    return "\n".join(lines) + "\n"


def plot(results: list[dict[str, Any]], path: Path) -> Path:
    """Timesteps per action against length (two hands) and against degree (braided)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(14, 4))
    FigureCanvasAgg(fig)
    for k, (family, xkey, xlabel) in enumerate(
        (
            ("length", "actions", "actions (two hands, degree 2)"),
            ("degree", "degree", "interleaving degree (braided)"),
            ("window", "window", "window W (two hands, 48 actions)"),
        )
    ):
        ax = fig.add_subplot(1, 3, k + 1)
        rs = [r for r in results if r["family"] == family]
        for order, style in (("interleaved", "o-"), ("fixed", "s--")):
            ax.plot(
                [r[xkey] for r in rs],
                [r[order]["timesteps_per_action"] for r in rs],
                style,
                label=order,
            )
        ax.set_xlabel(xlabel)
        ax.set_ylabel("timesteps per action")
        if family == "length":
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


if __name__ == "__main__":
    raise SystemExit(main())
