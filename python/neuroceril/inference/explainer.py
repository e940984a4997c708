"""Presenting an explanation: indented text, a JSON document, and a Figure 6 style picture.

All three take the :class:`~neuroceril.inference.infer.Inference` that
:func:`neuroceril.inference.infer.explain` returns (the picture also accepts bare trees).
On the fixed order each node of an explanation covers a contiguous run of observed
actions; with timepoints ``t0..tN`` delimiting the N actions, a node covering actions
i..j-1 spans timepoints ``[t_i, t_j]`` (its *span*).  On the interleaved order a node's
actions need not be consecutive (``Inference.steps`` gives them): its span runs from before
its first action to after its last, and ``steps`` lists the actions it covers.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..formats.explanation import Tree, format_explanation
from .infer import Inference

__all__ = [
    "Placed",
    "explanation_text",
    "explanation_json",
    "place",
    "explanation_picture",
]


def explanation_text(inf: Inference) -> str:
    """Take an Inference; return its explanation as indented text ("" when empty)."""
    return format_explanation(inf.trees)


def _node_json(t: Tree, steps: list[int]) -> dict[str, Any]:
    """Take a node and the 0-based indices of its actions in leaf order (consumed);
    return its JSON object: the span from before its first action to after its last, and
    the actions it covers."""
    if not t.children:
        i = steps.pop(0)
        return {"action": t.label(), "span": [i, i + 1], "steps": [i]}
    children = [_node_json(c, steps) for c in t.children]
    covered = sorted(i for c in children for i in c["steps"])
    span = [covered[0], covered[-1] + 1]
    return {"intention": t.label(), "span": span, "steps": covered, "children": children}


def _leaf_steps(inf_or_trees: Any) -> list[list[int]]:
    """Each top-level tree's actions (0-based) in leaf order: the interleaved Inference's
    own, else consecutive from 0."""
    steps = getattr(inf_or_trees, "steps", None)
    trees = getattr(inf_or_trees, "trees", inf_or_trees)
    if steps is not None:
        return [[i - 1 for i in s] for s in steps]
    out, pos = [], 0
    for t in trees:
        n = len(t.leaves())
        out.append(list(range(pos, pos + n)))
        pos += n
    return out


def explanation_json(inf: Inference) -> dict[str, Any]:
    """Take an Inference; return a JSON-ready dict.

    ``top_level``: the top-level labels, e.g. ``"open_dock_drawer(dock-body)"``;
    ``tree``: one object per top-level node -- ``{"intention", "span", "steps",
    "children"}`` for an inferred intention and ``{"action", "span", "steps"}`` for an
    observed action (the leaves); ``steps``: the 0-based actions covered;
    ``stats``: timesteps, attractors, transitions, bindings of the run; ``reason`` and
    ``error``: how the run stopped.
    """
    tree = [_node_json(t, s) for t, s in zip(inf.trees, _leaf_steps(inf))]
    stats = {"timesteps": inf.run.timesteps}
    for key in ("attractors", "transitions", "bindings"):
        stats[key] = int(inf.run.metrics.get(key, 0))
    return {
        "top_level": [t.label() for t in inf.trees],
        "tree": tree,
        "stats": stats,
        "reason": inf.run.reason,
        "error": inf.run.error,
    }


# ------------------------------------------------------------------------- the picture


@dataclass(frozen=True)
class Placed:
    """A node laid out for the picture: its timepoint span, column and top-levelness."""

    tree: Tree
    start: int
    end: int
    column: int
    top: bool
    level: int = 0  # 0 an observed action, else one more than its highest child's
    steps: tuple[int, ...] = ()  # the actions it covers (0-based)


def place(trees: list[Tree], steps: list[list[int]] | None = None) -> list[Placed]:
    """Take top-level trees (and, for an interleaved explanation, each tree's 0-based
    actions in leaf order); return every node with its span and column.

    Observed actions are column 0; an intention sits one column right of its highest
    child, so on the fixed order nodes sharing a column never overlap (same-height nodes
    are never nested). Interleaved nodes of one column may overlap.
    """
    out: list[Placed] = []

    def walk(t: Tree, todo: list[int], top: bool) -> tuple[int, tuple[int, ...]]:
        """Place t (its actions, in leaf order, taken from todo); return its level and
        the actions it covers."""
        if not t.children:
            i = todo.pop(0)
            out.append(Placed(t, i, i + 1, 0, top, 0, (i,)))
            return 0, (i,)
        placed = [walk(c, todo, False) for c in t.children]
        covered = tuple(sorted(i for _, c in placed for i in c))
        level = max(lv for lv, _ in placed) + 1
        out.append(Placed(t, covered[0], covered[-1] + 1, level, top, level, covered))
        return level, covered

    for t, s in zip(trees, steps if steps is not None else _leaf_steps(trees)):
        walk(t, list(s), True)
    return _lanes(out)


def _lanes(nodes: list[Placed]) -> list[Placed]:
    """Give overlapping nodes of one level columns of their own (only interleaved
    explanations have them): a level's nodes fill as few lanes as their spans need."""
    out, column = [], 0
    for level in sorted({p.level for p in nodes}):
        lanes: list[int] = []  # the end of the last span in each lane
        for p in sorted((p for p in nodes if p.level == level), key=lambda p: p.start):
            lane = next((k for k, end in enumerate(lanes) if end <= p.start), len(lanes))
            if lane == len(lanes):
                lanes.append(p.end)
            lanes[lane] = p.end
            out.append(Placed(p.tree, p.start, p.end, column + lane, p.top, p.level, p.steps))
        column += len(lanes)
    return out


def _box_text(t: Tree, width: int) -> str:
    """Take a node and a line width in characters; return its label wrapped as
    ``type`` on the first line and the arguments below."""
    args = ", ".join(t.args)
    body = textwrap.fill(f"({args})", width, break_on_hyphens=False) if t.args else "()"
    return f"{t.type}\n{body}"


@dataclass(frozen=True)
class _Sheet:
    """Where Figure 6 puts things, in inches (data units, y growing downwards so that
    t0 is at the top)."""

    n_points: int
    n_cols: int
    title: bool
    col_w: float = 3.1  # box width
    gap: float = 0.25  # between columns
    left: float = 1.5  # the timeline's margin
    row_h: float = 0.62  # per action
    cx: float = 0.95  # the timeline's circles

    @property
    def width(self) -> float:
        return self.left + self.n_cols * (self.col_w + self.gap) + 0.2

    @property
    def height(self) -> float:
        return max(2.0, (self.n_points - 1) * self.row_h + 1.0 + (0.4 if self.title else 0.0))

    @property
    def top(self) -> float:
        return 0.5 + (0.4 if self.title else 0.0)

    def y(self, tp: int) -> float:
        return self.top + tp * self.row_h

    def x(self, column: int) -> float:
        return self.left + column * (self.col_w + self.gap)


def explanation_picture(
    explanation: Inference | list[Tree], path: str | Path, title: str | None = None
) -> Path:
    """Take an Inference (or top-level trees), an output path and an optional title;
    draw the explanation like the paper's Figure 6 and save it as PNG; return the path.

    Timepoints t0..tN run down the left; observed actions fill the first column, each
    box spanning [t_i, t_i+1]; intentions fill further columns spanning the timepoints
    they cover; top-level boxes are bold, and bold arrows on the left trace the
    parsimony path from tN back to t0 through the top-level spans.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    trees = explanation.trees if isinstance(explanation, Inference) else list(explanation)
    nodes = place(trees, _leaf_steps(explanation))
    sheet = _Sheet(
        n_points=max((p.end for p in nodes), default=0) + 1,
        n_cols=max((p.column for p in nodes), default=0) + 1,
        title=bool(title),
    )
    fig = Figure(figsize=(sheet.width, sheet.height), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, sheet.width)
    ax.set_ylim(sheet.height, 0)
    ax.axis("off")
    if title:
        ax.text(sheet.width / 2, 0.3, title, ha="center", va="center", fontsize=12, weight="bold")
    _column_headers(ax, sheet, nodes)
    _timeline(ax, sheet)
    _parsimony_arrows(ax, sheet, nodes)
    _boxes(ax, sheet, nodes)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out


def _column_headers(ax: Any, sheet: _Sheet, nodes: list[Placed]) -> None:
    level = {p.column: p.level for p in nodes}
    labels = [
        f"Intentions ({level[c]})" if level.get(c) else "Observed actions"
        for c in range(sheet.n_cols)
    ]
    for k, label in enumerate(labels):
        ax.text(
            sheet.x(k) + sheet.col_w / 2,
            sheet.top - 0.28,
            label,
            ha="center",
            va="center",
            fontsize=8,
            style="italic",
            color="0.35",
        )


def _timeline(ax: Any, sheet: _Sheet) -> None:
    """Circles joined by arrows, with faint guides across the columns."""
    from matplotlib.patches import FancyBboxPatch

    cx = sheet.cx
    for tp in range(sheet.n_points):
        y = sheet.y(tp)
        ax.plot([cx + 0.2, sheet.width - 0.1], [y, y], color="0.88", lw=0.6, zorder=0)
        ax.add_patch(
            FancyBboxPatch(
                (cx - 0.17, y - 0.17),
                0.34,
                0.34,
                boxstyle="circle,pad=0",
                fc="white",
                ec="black",
                lw=1.0,
                zorder=3,
            )
        )
        ax.text(cx, y, f"t{tp}", ha="center", va="center", fontsize=7, zorder=4)
        if tp + 1 < sheet.n_points:
            ax.annotate(
                "",
                xy=(cx, sheet.y(tp + 1) - 0.18),
                xytext=(cx, y + 0.18),
                arrowprops=dict(arrowstyle="-|>", lw=0.8, color="black"),
            )


def _parsimony_arrows(ax: Any, sheet: _Sheet, nodes: list[Placed]) -> None:
    """From each top-level span's end back to its start (none when top-level spans
    overlap: an interleaved cover is not a path)."""
    from matplotlib.patches import FancyArrowPatch

    tops = sorted((p.start, p.end) for p in nodes if p.top)
    if any(a[1] > b[0] for a, b in zip(tops, tops[1:])):
        return
    for p in nodes:
        if not p.top:
            continue
        ax.add_patch(
            FancyArrowPatch(
                (sheet.cx - 0.18, sheet.y(p.end)),
                (sheet.cx - 0.18, sheet.y(p.start)),
                # a constant bulge (rad is relative to the arrow's length) keeps long arcs
                # inside the margin
                connectionstyle=f"arc3,rad={-0.55 / ((p.end - p.start) * sheet.row_h):.3f}",
                arrowstyle="-|>",
                mutation_scale=8,
                lw=1.8,
                color="black",
                zorder=2,
            )
        )


def _boxes(ax: Any, sheet: _Sheet, nodes: list[Placed]) -> None:
    """A box per action and intention over the timepoints it spans; top level in bold."""
    from matplotlib.patches import FancyBboxPatch

    chars = int(sheet.col_w * 15)  # characters per line at fontsize 7
    for p in nodes:
        x0 = sheet.x(p.column)
        y0, y1 = sheet.y(p.start) + 0.05, sheet.y(p.end) - 0.05
        ax.add_patch(
            FancyBboxPatch(
                (x0, y0),
                sheet.col_w,
                y1 - y0,
                boxstyle="round,pad=0,rounding_size=0.05",
                fc="#eef3fb" if p.column else "#f5f5f5",
                ec="black",
                lw=2.4 if p.top else 0.8,
                zorder=2,
            )
        )
        if len(p.steps) < p.end - p.start:  # interleaved: mark the actions it covers
            for i in p.steps:
                ym = (sheet.y(i) + sheet.y(i + 1)) / 2
                ax.plot([x0 + 0.04], [ym], marker="o", ms=3, color="black", zorder=3)
        ax.text(
            x0 + sheet.col_w / 2,
            (y0 + y1) / 2,
            _box_text(p.tree, chars),
            ha="center",
            va="center",
            fontsize=7,
            weight="bold" if p.top else "normal",
            linespacing=1.1,
            zorder=3,
        )
