"""Where a program's timesteps go: a profile by LISP function, on the emulated backend.

The machine's cost is its timesteps, and a LISP program's timesteps follow what its
functions do (a variable looked up a namespace further up costs about 8 more, a call
with its bindings 100 to 600). :func:`profile_feed` runs a :class:`~.machine.Machine`'s
feed one timestep at a time and attributes each timestep to the closure being evaluated,
read off the machine's own registers: the controller state names the routine, the stack
register (``stk``, whose symbols are the stack positions ``s0, s1, ...``) the depth, and
the form in ``ex`` when `apply` starts names the function called (its head symbol, as
written where it is called: a closure called through a variable is named by the
variable). A closure called at stack depth d runs from its body's first timestep (the
evaluation and binding of its arguments are the caller's) while the depth stays at or
above d; a tail call at the same depth replaces it. Each timestep counts to the innermost
closure's *self* timesteps and once to every distinct function on the stack (*total*),
and to the routine of the interpreter running (lookup, eval, apply, a primitive ...).

Only the emulated backend can be profiled: its registers hold symbols, so reading them
decides nothing and changes nothing (the network's run is the same timestep for
timestep, and so are its counts). Takes a Machine and the expressions to feed; returns
the RunResult the machine's own `feed` would, and adds to a :class:`Profile`.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from .image import Image
from .language import BEGIN

__all__ = ["Profile", "profile_feed", "profile_run", "ProfileError"]


class ProfileError(ValueError):
    """The machine cannot be profiled (not the emulated backend)."""


def _depth(stk: str | None) -> int:
    # stack positions are s0, s1, ...; anything else (a damaged state) counts as the top
    if stk and stk[0] == "s" and stk[1:].isdigit():
        return int(stk[1:])
    return 0


def _text(image: Image, name: str, room: int) -> str:
    """A cell of the image as source text, cut at about `room` characters."""
    cell = image.cells.get(name)
    if cell is None:
        return "?"
    if cell.type != "cons":
        return cell.symbol or cell.type
    parts: list[str] = []
    while cell is not None and cell.type == "cons" and room > 0:
        parts.append(_text(image, cell.car or "", room))
        room -= len(parts[-1]) + 1
        cell = image.cells.get(cell.cdr or "")
    more = " ..." if cell is not None and cell.type == "cons" else ""
    return f"({' '.join(parts)}{more})"


def _callee(image: Image, form: str | None) -> str:
    """The name of the function a form (a cell of the program image) calls: its head
    symbol, or the head expression itself when it is computed."""
    cell = image.cells.get(form or "")
    if cell is None or cell.car is None:
        return "<lambda>"
    head = image.cells.get(cell.car)
    if head is not None and head.type == "symbol" and head.symbol is not None:
        return head.symbol
    return _text(image, cell.car, 20)


@dataclass
class Profile:
    """Timesteps by function: `self_steps` (the innermost closure's), `total_steps`
    (every function on the stack, once), `calls`; by interpreter routine (`routines`);
    and `timesteps`, all those attributed (outside any closure: ``<top>``)."""

    self_steps: Counter[str] = field(default_factory=Counter)
    total_steps: Counter[str] = field(default_factory=Counter)
    calls: Counter[str] = field(default_factory=Counter)
    routines: Counter[str] = field(default_factory=Counter)
    timesteps: int = 0

    def add(self, other: Profile) -> None:
        for mine, theirs in [
            (self.self_steps, other.self_steps),
            (self.total_steps, other.total_steps),
            (self.calls, other.calls),
            (self.routines, other.routines),
        ]:
            mine.update(theirs)
        self.timesteps += other.timesteps

    def table(self, top: int = 25) -> str:
        """The `top` functions by self timesteps, then the interpreter's routines, as
        text."""
        n = max(1, self.timesteps)
        lines = [
            f"profile: {self.timesteps:,} timesteps",
            f"  {'function':<28} {'self':>10} {'%':>6} {'total':>10} {'calls':>8}",
        ]
        for name, s in self.self_steps.most_common(top):
            lines.append(
                f"  {name:<28} {s:>10,} {100 * s / n:>5.1f}% "
                f"{self.total_steps[name]:>10,} {self.calls[name]:>8,}"
            )
        lines.append(f"  {'routine':<28} {'timesteps':>10} {'%':>6}")
        for name, s in self.routines.most_common(12):
            lines.append(f"  {name:<28} {s:>10,} {100 * s / n:>5.1f}%")
        return "\n".join(lines)

    def as_json(self, top: int = 25) -> dict[str, Any]:
        return {
            "timesteps": self.timesteps,
            "functions": [
                {
                    "name": name,
                    "self": s,
                    "total": self.total_steps[name],
                    "calls": self.calls[name],
                }
                for name, s in self.self_steps.most_common(top)
            ],
            "routines": dict(self.routines.most_common()),
        }


def profile_feed(machine: Any, exprs: list[Any], profile: Profile) -> Any:
    """Feed `exprs` to an emulated `machine` as its `feed` does, one timestep at a time,
    adding the timesteps from the feed's first <begin> print on (all of them when it
    prints none, as the machine's counts) to `profile`; return the RunResult."""
    from .machine import _finish, _offer, tokens_of

    tokens = tokens_of(exprs)
    _offer(machine.built, tokens)
    reason, printed = profile_run(machine, tokens, profile)
    res = _finish(machine.built, printed, reason, machine.timesteps)
    machine.halted = res.reason == "halted"
    return res


def profile_run(machine: Any, tokens: list[str], profile: Profile) -> tuple[str, list[Any]]:
    """Run an emulated `machine` on input `tokens` (already offered to its lexicon) as
    its `_run` does, one timestep at a time, adding to `profile`; return the stop reason
    and the printed (timestep, symbol) pairs."""
    if machine.lock is not None or not machine.built.symbolic:
        raise ProfileError("a profile needs the emulated backend (--backend emulated)")
    built = machine.built
    net, image = built.net, built.image
    ctrl, stk, ex = net.region("ctrl"), net.region("stk"), net.region("ex")
    mine = Profile()
    stack: list[tuple[str, int, int]] = []  # (function, depth, timestep it began)
    open_: Counter[str] = Counter()  # function -> its entries on the stack
    printed: list[tuple[int, str]] = []
    pending: dict[int, str] = {}  # depth -> the function the form applied there calls
    entering: dict[int, str] = {}  # depth -> a closure called there, its body not begun
    begun, step, reason = False, 0, "max_steps"
    budget = machine.max_steps

    def pop() -> None:
        name, _, began = stack.pop()
        open_[name] -= 1
        if not open_[name]:
            mine.total_steps[name] += step - began

    while budget > 0:
        out = net.run(1, tokens)
        tokens = []
        machine.timesteps += out["steps"]
        budget -= out["steps"]
        for t, sym, _ in out["outputs"]:
            printed.append((t, sym))
            if sym == BEGIN and not begun:
                begun = True
                mine = Profile()  # the counts start here
                stack = [(n, d, step) for n, d, _ in stack]
        if out["steps"] == 0:
            reason = out["reason"]
            break
        state = ctrl.symbol or ""
        depth = _depth(stk.symbol)
        while stack and stack[-1][1] > depth:
            pop()
        if state == "apply/0":
            pending[depth] = _callee(image, ex.symbol)
        elif state == "apply_closure/0":
            entering[depth] = pending.get(depth, "<lambda>")
        elif state == "body/0" and depth in entering:
            # the callee's body begins (its arguments evaluated and bound: the caller's)
            while stack and stack[-1][1] >= depth:
                pop()
            name = entering.pop(depth)
            stack.append((name, depth, step))
            open_[name] += 1
            mine.calls[name] += 1
        elif entering and max(entering) > depth:  # a call abandoned (an error unwound it)
            entering = {d: n for d, n in entering.items() if d <= depth}
        mine.self_steps[stack[-1][0] if stack else "<top>"] += 1
        mine.routines[state.split("/")[0]] += 1
        mine.timesteps += 1
        step += 1
        if out["reason"] != "max_steps":
            reason = out["reason"]
            break
    while stack:
        pop()
    profile.add(mine)
    return reason, printed
