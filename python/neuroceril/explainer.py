"""Presenting an explanation: indented text, a JSON document, and a Figure 6 style picture.

All three take the :class:`~neuroceril.infer.Inference` that :func:`neuroceril.infer.explain`
returns (the picture also accepts bare trees).  Each node of an explanation covers a
contiguous run of observed actions; with timepoints ``t0..tN`` delimiting the N actions,
a node covering actions i..j-1 spans timepoints ``[t_i, t_j]`` (its *span*).
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .explanation import Tree, format_explanation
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


def _node_json(t: Tree, start: int) -> tuple[dict[str, Any], int]:
    """Take a node and the index of its first action; return its JSON object and the
    index just past its last action."""
    if not t.children:
        return {"action": t.label(), "span": [start, start + 1]}, start + 1
    children = []
    end = start
    for c in t.children:
        obj, end = _node_json(c, end)
        children.append(obj)
    return {"intention": t.label(), "span": [start, end], "children": children}, end


def explanation_json(inf: Inference) -> dict[str, Any]:
    """Take an Inference; return a JSON-ready dict.

    ``top_level``: the top-level labels, e.g. ``"open_dock_drawer(dock-body)"``;
    ``tree``: one object per top-level node -- ``{"intention", "span", "children"}`` for an
    inferred intention and ``{"action", "span"}`` for an observed action (the leaves);
    ``stats``: timesteps, attractors, transitions, bindings of the run; ``reason`` and
    ``error``: how the run stopped.
    """
    tree = []
    pos = 0
    for t in inf.trees:
        obj, pos = _node_json(t, pos)
        tree.append(obj)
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


def place(trees: list[Tree]) -> list[Placed]:
    """Take top-level trees; return every node with its span and column.

    Observed actions are column 0; an intention sits one column right of its highest
    child, so nodes sharing a column never overlap (same-height nodes are never nested).
    """
    out: list[Placed] = []

    def walk(t: Tree, start: int, top: bool) -> tuple[int, int]:
        """Place t (first action at index start); return (end index, column)."""
        if not t.children:
            out.append(Placed(t, start, start + 1, 0, top))
            return start + 1, 0
        end, col = start, 0
        for c in t.children:
            end, ccol = walk(c, end, False)
            col = max(col, ccol)
        out.append(Placed(t, start, end, col + 1, top))
        return end, col + 1

    pos = 0
    for t in trees:
        pos, _ = walk(t, pos, True)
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
    nodes = place(trees)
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
    _column_headers(ax, sheet)
    _timeline(ax, sheet)
    _parsimony_arrows(ax, sheet, nodes)
    _boxes(ax, sheet, nodes)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out


def _column_headers(ax: Any, sheet: _Sheet) -> None:
    labels = ["Observed actions"] + [f"Intentions ({c})" for c in range(1, sheet.n_cols)]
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
    """From each top-level span's end back to its start."""
    from matplotlib.patches import FancyArrowPatch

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
