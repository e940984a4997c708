"""Draw the two-handed demonstrations of demos/beyond/ as timelines (one picture).

Each demo is a row: its actions left to right, in the lane of the gripper that did them
(left above, right below), coloured by the top-level intention they belong to (the
demo's written tree), so intentions that interleave show as colours that alternate.

    python3 demos/beyond/timelines.py [--out demos/beyond/timelines.png]

Takes the demo and tree files next to this script; writes one PNG.  Needs matplotlib.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "python"))

from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.explanation import Tree, parse_explanation  # noqa: E402


def owners(trees: list[Tree], n: int, labels: list[str]) -> list[int]:
    """Take a demo's top-level trees, its number of actions and its action labels; return,
    per action, the index of the tree it belongs to (leaves matched to actions in order:
    a tree's leaves occur in the order they are listed)."""
    out = [-1] * n
    for k, tree in enumerate(trees):
        at = 0
        for leaf in tree.leaves():
            while out[at] != -1 or labels[at] != leaf.label():
                at += 1
            out[at] = k
    return out


def main(argv: list[str] | None = None) -> int:
    """Draw the timelines; return the exit status."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE / "timelines.png"))
    args = ap.parse_args(argv)
    names = sorted(p.stem for p in HERE.glob("*.demo"))
    fig, axes = plt.subplots(len(names), 1, figsize=(10, 1.25 * len(names)), squeeze=False)
    colours = plt.get_cmap("tab10").colors
    longest = max(len(load_demo(HERE / f"{n}.demo").actions) for n in names)
    for ax, name in zip(axes[:, 0], names):
        demo = load_demo(HERE / f"{name}.demo")
        trees = parse_explanation((HERE / f"{name}.tree").read_text(encoding="utf-8"))
        labels = [str(a) for a in demo.actions]
        own = owners(trees, len(labels), labels)
        for i, (a, k) in enumerate(zip(demo.actions, own)):
            lane = 1 if a.args[0] == "left_gripper" else 0
            ax.add_patch(
                plt.Rectangle((i + 0.05, lane + 0.1), 0.9, 0.8, color=colours[k % len(colours)])
            )
            ax.text(
                i + 0.5,
                lane + 0.5,
                chr(ord("A") + k),
                ha="center",
                va="center",
                fontsize=7,
                color="white",
            )
        ax.set_xlim(0, longest)
        ax.set_ylim(0, 2)
        ax.set_yticks([0.5, 1.5], ["right", "left"], fontsize=7)
        ax.set_xticks([])
        tops = ", ".join(f"{chr(ord('A') + k)} {t.type}" for k, t in enumerate(trees))
        ax.set_title(f"{name}: {tops}", fontsize=8, loc="left")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
