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

and ``two_hands(8)`` at windows 2 to 12: the window, more than the degree, sets how
many configurations the machine keeps. The two-handed demonstrations run from 12 to
1,002 actions (--quick: 12 to 192, windows 2 to 8).

Each demonstration runs on the emulator in the interleaved order (and the fixed order,
as a baseline measured in the same run: it cannot group interleaved steps, so it leaves
every action at the top level). Reported: timesteps and learned attractors per action
(the cost), the top-level intentions found against those the generator made, and CPU
milliseconds per action beside (context, one run).

    python3 benchmarks/interleaving.py [--quick] [--out DIR]

writes OUT/interleaving.md and OUT/interleaving.png.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from neuroceril.formats.demo import Action, Change, Demo  # noqa: E402
from neuroceril.formats.kb import KB, load_kb, parse_kb  # noqa: E402

NAME = "interleaving"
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


def run(demo: Demo, kb: KB, window: int, expected_top: int | None) -> dict[str, Any]:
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
    argv = sys.argv[1:] if argv is None else argv
    p = common.parser(__doc__, NAME, quick="fewer and shorter demonstrations")
    args = p.parse_args(argv)
    report = common.Report(
        NAME,
        "Cost of the interleaved order",
        argv,
        settings="--quick: fewer and shorter demonstrations." if args.quick else "",
    )
    root = Path(__file__).resolve().parents[1]
    il = load_kb(root / "kb" / "il.kb")
    braid_kb = parse_kb(BRAIDED_KB, "<braided>")
    rounds = (2, 8, 32) if args.quick else (2, 8, 32, 64, 167)
    degrees = (1, 2, 3) if args.quick else (1, 2, 3, 4, 5, 6)
    jobs: list[tuple[str, Demo, KB, int, int | None, int]] = [
        ("length", two_hands(r), il, 6, 2 * r, 2) for r in rounds
    ]
    tasks = 12 if args.quick else 60
    jobs += [("degree", braided(d, tasks), braid_kb, max(6, d), tasks, d) for d in degrees]
    # the cost grows steeply with the window (docs/experiments/interleaving.md): W = 12
    # takes minutes of the emulator's time
    windows = (2, 4, 6, 8) if args.quick else (2, 4, 6, 8, 10, 12)
    # below W = 4 the generator's intentions do not fit (put_down ends 4 actions after
    # its grasp): the minimum cover has more, and nothing is expected
    jobs += [("window", two_hands(8), il, w, 16 if w >= 4 else None, 2) for w in windows]
    results = []
    for family, demo, kb, window, top, degree in common.progress(
        jobs, desc="interleaving", unit="demo"
    ):
        r = run(demo, kb, window, top)
        r.update(family=family, degree=degree, load=common.load_average())
        results.append(r)
    path = report.write(args.out, markdown(results), summary(results), plot(results))
    print(path.read_text())
    return 0 if all(r["interleaved"]["ok"] for r in results) else 1


def markdown(results: list[dict[str, Any]]) -> list[str]:
    """The result's body: a row per demonstration, both orders."""
    return [
        "Interleaved order on the emulator; the fixed order in the same run. Top level: "
        "the intentions found (the generator's). CPU ms: one run (context).",
        "",
        *common.table(
            [
                "family",
                "demo",
                "degree",
                "actions",
                "W",
                "top level (made)",
                "interleaved timesteps/action",
                "attractors/action",
                "CPU ms/action",
                "fixed: top level, timesteps/action",
                "load",
            ],
            (
                [
                    r["family"],
                    r["demo"],
                    r["degree"],
                    r["actions"],
                    r["window"],
                    f"{r['interleaved']['top_level']} ({r['expected_top_level'] or '-'})",
                    f"{r['interleaved']['timesteps_per_action']:,.0f}",
                    f"{r['interleaved']['attractors_per_action']:.0f}",
                    f"{r['interleaved']['cpu_ms_per_action']:.1f}",
                    f"{r['fixed']['top_level']}, {r['fixed']['timesteps_per_action']:,.0f}",
                    f"{r['load']:.1f}",
                ]
                for r in results
            ),
            "llrrrrrrrrr",
        ),
    ]


def summary(results: list[dict[str, Any]]) -> str:
    """The paragraph under the picture: what the counts show, and what is weak."""
    expected = [r for r in results if r["expected_top_level"] is not None]
    found = sum(r["interleaved"]["top_level"] == r["expected_top_level"] for r in expected)

    def ratio(family: str, key: str, first: int = 0) -> str:
        rs = [r for r in results if r["family"] == family]
        if len(rs) < 2:
            return "-"
        return f"{rs[-1]['interleaved'][key] / rs[first]['interleaved'][key]:.2f}x"

    def at(window: int) -> float | None:
        rs = [r for r in results if r["family"] == "window" and r["window"] == window]
        return rs[0]["interleaved"]["timesteps_per_action"] if rs else None

    w4, w8 = at(4), at(8)
    eight = f"; W = 8 costs {w8 / w4:.1f}x W = 4" if w4 and w8 else ""
    over = [
        r["interleaved"]["timesteps_per_action"] / r["fixed"]["timesteps_per_action"]
        for r in results
        if r["window"] == 6
    ]
    return (
        f"The interleaved order finds the generator's top-level intentions in {found} of "
        f"{len(expected)} demonstrations where they fit the window. Timesteps per action "
        "from the shortest to the longest two-handed demonstration: "
        f"{ratio('length', 'timesteps_per_action')} "
        f"(between the two longest: {ratio('length', 'timesteps_per_action', -2)}); "
        f"from degree 1 to the highest braided: {ratio('degree', 'timesteps_per_action')}; "
        f"from the smallest window to the largest: {ratio('window', 'timesteps_per_action')}"
        f"{eight} (the window, more than the degree, sets how many configurations the "
        f"machine keeps). At W = 6 the interleaved order costs {min(over):.0f}-"
        f"{max(over):.0f}x the fixed order's timesteps per action. Weak: the "
        "demonstrations are synthetic, on the emulator only (the network takes the same "
        "timesteps), and the CPU times are one run each on a shared machine."
    )


def plot(results: list[dict[str, Any]]) -> Any:
    """Timesteps per action against length (two hands), degree (braided) and window."""
    fig, axes = common.figure(14, 4, 1, 3)
    for k, (family, xkey, xlabel) in enumerate(
        (
            ("length", "actions", "actions (two hands, degree 2)"),
            ("degree", "degree", "interleaving degree (braided)"),
            ("window", "window", "window W (two hands, 48 actions)"),
        )
    ):
        ax = axes[k]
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
            from matplotlib.ticker import NullFormatter

            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels overlap
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
    return fig


if __name__ == "__main__":
    raise SystemExit(main())
