"""Program images: s-expressions laid out as memory cells, ready to be learned.

Takes expressions from the reader; returns an :class:`Image` -- the cells (cons cells,
atoms, NIL), their types, car/cdr links and the atom <-> symbol links that the machine
learns into `mem` when it is built. Identical sub-expressions are stored once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..formats.reader import Float, Int, Pos, SList, String, Symbol, pos_of, to_source

__all__ = ["Image", "Cell", "NIL", "atom_type", "load", "symbol_text"]

NIL = "NIL"
SELF_EVALUATING = {"NIL": "nil", "true": "true", "false": "false"}


def symbol_text(x: Any) -> str:
    """Take an atom; return its lexicon symbol. Numbers and strings keep their source
    text, so ``2.0`` prints as written (the authors' machines read numbers as symbols); a
    string's is its source form, quotes and backslashes escaped, so that what the machine
    prints reads back to the same string."""
    if isinstance(x, Symbol):
        return x.name
    if isinstance(x, String):
        return to_source(str(x))
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, (Int, Float)) and x.text is not None:
        return x.text
    if isinstance(x, (int, float)):
        return repr(x) if isinstance(x, float) else str(int(x))
    if isinstance(x, str):
        return x
    raise TypeError(f"not an atom: {x!r}")


def atom_type(x: Any) -> str:
    """The machine type of an atom: symbol, number, string, nil, true or false."""
    if isinstance(x, Symbol):
        return SELF_EVALUATING.get(x.name, "symbol")
    if isinstance(x, String):
        return "string"
    if isinstance(x, (int, float)):
        return "number"
    return "symbol"


@dataclass
class Cell:
    """One memory cell of the image: its name, its machine type ("cons", or an atom's:
    symbol, number, string, nil, true, false), a cons cell's `car` and `cdr` (cell
    names), and an atom's lexicon `symbol`."""

    name: str
    type: str
    car: str | None = None
    cdr: str | None = None
    symbol: str | None = None  # atoms: the lexicon symbol they name


@dataclass
class Image:
    """Cells by name; `atoms` maps a lexicon symbol to its (unique) atom cell."""

    cells: dict[str, Cell] = field(default_factory=dict)
    atoms: dict[str, str] = field(default_factory=dict)
    # Where each cell was written: a list's cell, the position of its '('; a tail's, the
    # position of its first element; an atom's, each occurrence. Identical expressions
    # share a cell, so a cell may have several.
    where: dict[str, list[Pos]] = field(default_factory=dict)
    _conses: dict[tuple[str, str], str] = field(default_factory=dict)
    # (cell, pos) pairs already in `where`: an atom of a long input occurs once an
    # action, and scanning its list for each occurrence made building it quadratic.
    _noted: set[tuple[str, Pos]] = field(default_factory=set)

    def __post_init__(self) -> None:
        if NIL not in self.cells:
            self.cells[NIL] = Cell(NIL, "nil", symbol=NIL)
            self.atoms[NIL] = NIL

    def atom(self, text: str, type_: str = "symbol") -> str:
        """The atom cell of a lexicon symbol (created on first use)."""
        if text == NIL:
            return NIL
        name = self.atoms.get(text)
        if name is None:
            name = f"a:{text}"
            self.cells[name] = Cell(name, type_, symbol=text)
            self.atoms[text] = name
        return name

    def cons(self, car: str, cdr: str) -> str:
        """The cons cell (car . cdr), shared with any identical one already stored."""
        key = (car, cdr)
        name = self._conses.get(key)
        if name is None:
            name = f"c:{len(self._conses)}"
            self.cells[name] = Cell(name, "cons", car=car, cdr=cdr)
            self._conses[key] = name
        return name

    def add(self, expr: Any) -> str:
        """Take an expression; store it and return the name of its cell."""
        if isinstance(expr, (list, SList)):
            tail = NIL
            for i in range(len(expr) - 1, -1, -1):
                tail = self.cons(self.add(expr[i]), tail)
                self._note(tail, pos_of(expr) if i == 0 else pos_of(expr[i]))
            return tail
        name = self.atom(symbol_text(expr), atom_type(expr))
        self._note(name, pos_of(expr))
        return name

    def _note(self, cell: str, pos: Pos | None) -> None:
        if pos is not None and cell != NIL and (cell, pos) not in self._noted:
            self._noted.add((cell, pos))
            self.where.setdefault(cell, []).append(pos)

    def add_list(self, names: list[str]) -> str:
        """A list whose elements are already cells."""
        tail = NIL
        for n in reversed(names):
            tail = self.cons(n, tail)
        return tail

    def symbols(self) -> list[str]:
        """Return the lexicon symbols the image's atoms name, in cell order."""
        return [c.symbol for c in self.cells.values() if c.symbol is not None]


def load(exprs: list[Any]) -> tuple[Image, str]:
    """Lay a program (its top-level expressions) out in memory; returns the image and
    the cell of the list of expressions."""
    image = Image()
    return image, image.add_list([image.add(e) for e in exprs])
