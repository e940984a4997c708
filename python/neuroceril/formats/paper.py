"""The paper's Table 1 (NeuroCERIL on the CERIL test battery), as typed data.

Columns: Act = actions in the demonstration, Interp = top-level intentions in the
explanation, Timesteps = neural simulation steps, Attr/Transit = learned attractors and
transitions in ``mem``, Bindings = learned variable bindings.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Table1Row", "TABLE1", "table1_by_demo"]


@dataclass(frozen=True)
class Table1Row:
    """One row of Table 1; ``demo`` is our demo file name (without ``.demo``)."""

    demo: str
    task: str
    act: int
    interp: int
    timesteps: int
    attr: int
    transit: int
    bindings: int


TABLE1: tuple[Table1Row, ...] = (
    Table1Row("remove_red_drive_1", "Remove red drive (1)", 7, 3, 353825, 197, 362, 661),
    Table1Row("remove_red_drive_2", "Remove red drive (2)", 10, 4, 490085, 250, 468, 917),
    Table1Row(
        "replace_red_with_spare_1", "Replace red with spare (1)", 14, 6, 653758, 341, 642, 1243
    ),
    Table1Row(
        "replace_red_with_spare_2", "Replace red with spare (2)", 14, 6, 653758, 341, 642, 1243
    ),
    Table1Row(
        "replace_red_with_green_1", "Replace red with green (1)", 15, 7, 668955, 356, 670, 1276
    ),
    Table1Row(
        "replace_red_with_green_2", "Replace red with green (2)", 15, 7, 668955, 356, 670, 1276
    ),
    Table1Row("swap_red_with_green_1", "Swap red with green (1)", 16, 8, 668889, 357, 672, 1278),
    Table1Row("swap_red_with_green_2", "Swap red with green (2)", 16, 8, 668981, 361, 680, 1285),
    Table1Row("il", "Toy blocks (IL)", 24, 8, 1224377, 591, 1150, 2326),
    Table1Row("ai", "Toy blocks (AI)", 30, 10, 1524253, 735, 1434, 2905),
    Table1Row("um", "Toy blocks (UM)", 39, 13, 1975927, 945, 1848, 3763),
)


def table1_by_demo() -> dict[str, Table1Row]:
    """Return Table 1 rows keyed by demo name."""
    return {row.demo: row for row in TABLE1}
