"""An MkDocs hook: Table 1 as the tests pin it, beside the paper's.

The battery's counts are pinned per demo and accounting in ``tests/data/
table1_counts.csv``, which ``tests/test_battery.py`` holds every battery run to. A line
``<!-- table1 -->`` in a page becomes the markdown table of those counts, ours (paper
accounting / lean) against the paper's (``neuroceril.formats.paper.TABLE1``), with the
ratios' ranges under it. So the page shows the counts the code produces today, and a
change that re-pins them changes the page with it. Loaded by ``mkdocs.yml``.
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path
from typing import Any

from mkdocs.exceptions import PluginError

REPO = Path(__file__).resolve().parents[2]
COUNTS = REPO / "tests" / "data" / "table1_counts.csv"
_MARK = re.compile(r"^<!-- table1 -->[ \t]*$", re.M)
COLUMNS = (("timesteps", "timesteps"), ("attractors", "attr"), ("transitions", "transit"))
COLUMNS += (("bindings", "bindings"),)


def _paper() -> dict[str, Any]:
    """Return the paper's Table 1 rows by demo name (from the source under python/)."""
    sys.path.insert(0, str(REPO / "python"))
    try:
        from neuroceril.formats.paper import table1_by_demo
    finally:
        sys.path.remove(str(REPO / "python"))
    return table1_by_demo()


def table1() -> str:
    """Return Table 1 as markdown: each demo's pinned counts, paper accounting / lean /
    the paper's, and a line of the ours-over-paper's ranges per accounting. Raises
    PluginError when the pinned file lacks a demo or an accounting of the paper's."""
    with COUNTS.open(newline="") as f:
        pinned = {(r["demo"], r["accounting"]): r for r in csv.DictReader(f)}
    paper = _paper()
    lines = [
        "| demo | act | interp | timesteps | attractors | transitions | bindings |",
        "|:---|---:|---:|---:|---:|---:|---:|",
    ]
    ratios: dict[str, dict[str, list[float]]] = {"paper": {}, "lean": {}}
    for demo, row in paper.items():
        try:
            ours = [pinned[demo, "paper"], pinned[demo, "lean"]]
        except KeyError as exc:
            raise PluginError(f"{COUNTS}: no pinned counts for {exc.args[0]}") from None
        cells = [row.task, str(row.act), f"{ours[0]['interp']} / {row.interp}"]
        for ours_name, paper_name in COLUMNS:
            theirs = getattr(row, paper_name)
            values = [int(o[ours_name]) for o in ours]
            cells.append(" / ".join(f"{v:,}" for v in [*values, theirs]))
            for acc, v in zip(("paper", "lean"), values):
                ratios[acc].setdefault(ours_name, []).append(v / theirs)
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    for acc, by in ratios.items():
        ranges = ", ".join(f"{k} {min(v):.2f}-{max(v):.2f}" for k, v in by.items())
        lines.append(f"Ours / the paper's over the {len(paper)} demos, {acc} accounting: {ranges}.")
        lines.append("")
    return "\n".join(lines)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Replace a page's ``<!-- table1 -->`` line with the table."""
    if not _MARK.search(markdown):
        return markdown
    return _MARK.sub(lambda _: table1(), markdown)
