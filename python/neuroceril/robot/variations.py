"""Changed worlds: the demonstrations' worlds, altered, to plan imitation in (issue #36).

A demonstration is explained once; the robot then imitates it in whatever world it finds.
:func:`variations` takes one demonstration (a :class:`DemoCase`: the 11 battery demos of
``demos/`` and the 9 of ``demos/beyond/``, each in its world -- ``ros/worlds/NAME.world``
where there is one, else the world the demonstration implies) and returns changed worlds,
each labelled with what was changed:

==============  ==========================================================================
kind            what changes
==============  ==========================================================================
``original``    nothing: the demonstrated world
``moved``       an object the demonstration grasps starts somewhere else (on the table,
                on a free block, in a slot with room, in the bin)
``distractor``  a new object of the same kind as one the demonstration grasps (a copy of
                its properties, under a new name), somewhere; or a new slot with its
                switch in the drawer
``partial``     the goal partly achieved: the world after the first k of the
                demonstration's N actions (k = N: all of it; mid-intention: a hand holds
                what it had grasped)
``held``        a gripper already holds an object the demonstration grasps
``missing``     an object the demonstration needs is gone (a grasped object, a place it
                puts one, a switch it presses); what rested on it rests where it did
``drawer``      the drawer starts open instead of closed, or closed instead of open
``switch``      a slot's switch in the other state (locked 1.0 / released 2.0)
``arm``         an arm is busy (``available false``): one of them, or both
``combined``    two of the changes above, one after the other
==============  ==========================================================================

Every random choice comes from ``seed``: each demonstration draws from its own
``random.Random(f"{seed}/{name}")``, so the worlds of one demonstration do not depend on
which others are generated. A kind deals its choices (which object moves where, which
one goes missing, after how many actions) from a shuffled deck, so a change repeats only
once the others of its kind were made. A change that does not apply (no drawer in a block world) is
not made; another kind is drawn instead. Worlds are valid world files
(:func:`neuroceril.robot.world.format_world` writes them and
:func:`~neuroceril.robot.world.parse_world` reads them back): every ``at`` names an object
of the world.
"""

from __future__ import annotations

import random
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..formats.data import data_dir, data_root, list_demos
from ..formats.demo import Demo, Value, load_demo
from ..formats.explanation import Tree, parse_explanation
from ..formats.kb import KB, load_kb
from .primitives import Rejected, apply
from .state import World
from .world import goal_of, load_world, world_for_demo

__all__ = [
    "KINDS",
    "DemoCase",
    "ChangedWorld",
    "demo_cases",
    "variations",
    "all_variations",
    "without",
]

#: the kinds of change, in the order :func:`variations` cycles through them
KINDS = (
    "moved",
    "distractor",
    "partial",
    "held",
    "missing",
    "drawer",
    "switch",
    "arm",
    "combined",
)
#: how many worlds per demonstration by default (the original and 15 changed ones): 320
#: for the 20 demonstrations (the issue asks at least 300)
PER_DEMO = 16

_KB_NAMED = re.compile(r"kb/(\w+)\.kb")


@dataclass
class DemoCase:
    """A demonstration to imitate: its name, the Demo, the name of the KB that explains
    it, its world, the .tree file that writes its explanation down (None: the battery,
    whose explanation the exhaustive baseline gives) and the goal it reached."""

    name: str
    demo: Demo
    kb_name: str
    world: World
    tree_path: Path | None = None
    _kb: KB | None = field(default=None, repr=False)
    _trees: list[Tree] | None = field(default=None, repr=False)

    @property
    def kb(self) -> KB:
        """The KB that explains the demonstration (loaded once)."""
        if self._kb is None:
            self._kb = load_kb(data_dir("kb") / f"{self.kb_name}.kb")
        return self._kb

    def trees(self) -> list[Tree]:
        """The explanation's top-level trees (computed once): the .tree file's, else the
        exhaustive baseline's first minimum cover (the machine's trees)."""
        if self._trees is None:
            if self.tree_path is not None:
                text = self.tree_path.read_text(encoding="utf-8")
                self._trees = parse_explanation(text, str(self.tree_path))
            else:
                from ..inference.baseline import explain

                self._trees = list(explain(self.demo, self.kb).trees(0))
        return self._trees

    def goal(self) -> dict[tuple[str, str], Value]:
        """The goal the demonstration reached in its world (:func:`world.goal_of`)."""
        return goal_of(self.demo, self.world)


@dataclass(frozen=True)
class ChangedWorld:
    """A world to imitate a demonstration in: the demonstration's name, the kind of
    change (:data:`KINDS`, or ``original``), what was changed, the world, and its
    index among the demonstration's worlds."""

    demo: str
    kind: str
    label: str
    world: World
    index: int

    @property
    def name(self) -> str:
        """``DEMO#INDEX``: names the world in reports and test ids."""
        return f"{self.demo}#{self.index}"


def demo_cases(worlds_dir: Path | None = None) -> list[DemoCase]:
    """Return the battery's demonstrations and those of ``demos/beyond/``, each in its
    world: ``worlds_dir/NAME.world`` (default: ``ros/worlds`` of the source checkout)
    laid over the world the demonstration implies. A beyond demo names its KB in its
    header comment (``kb/NAME.kb``). Raises FileNotFoundError when a beyond demo has no
    world file."""
    worlds = worlds_dir if worlds_dir is not None else data_root("demos") / "ros" / "worlds"
    out = []
    for name in list_demos():
        path = data_dir("demos") / f"{name}.demo"
        out.append(_case(name, path, "il", worlds, None))
    beyond = data_dir("demos") / "beyond"
    for path in sorted(beyond.glob("*.demo")):
        text = path.read_text(encoding="utf-8")
        m = _KB_NAMED.search(text)
        wf = worlds / f"{path.stem}.world"
        if not wf.is_file():
            raise FileNotFoundError(f"{path}: no world file {wf}")
        out.append(_case(path.stem, path, m.group(1) if m else "unordered", worlds, path))
    return out


def _case(name: str, path: Path, kb: str, worlds: Path, beyond: Path | None) -> DemoCase:
    demo = load_demo(path)
    wf = worlds / f"{name}.world"
    world = world_for_demo(demo, load_world(wf)[1] if wf.is_file() else None)
    tree = beyond.with_suffix(".tree") if beyond is not None else None
    return DemoCase(name, demo, kb, world, tree)


# ---------------------------------------------------------------------------- the changes

Change = Callable[["_Maker", World], "tuple[str, World] | None"]


class _Maker:
    """The changes of one demonstration's world, drawing from one random stream."""

    def __init__(self, case: DemoCase, rng: random.Random) -> None:
        self.case, self.rng = case, rng
        # what the demonstration grasps, in the order it first does
        grasped = [str(a.args[1]) for a in case.demo.actions if a.type == "move_arm_and_grasp"]
        self.grasped = list(dict.fromkeys(grasped))
        self.places = list(
            dict.fromkeys(
                str(a.args[1]) for a in case.demo.actions if a.type == "move_grasped_object"
            )
        )
        self.pressed = list(
            dict.fromkeys(
                str(a.args[1]) for a in case.demo.actions if a.type == "press_dock_toggle"
            )
        )
        self.fresh = 0
        self.decks: dict[tuple[str, tuple[Any, ...]], list[Any]] = {}

    def pick(self, items: Sequence[str]) -> str | None:
        """One of ``items`` at random (None when there are none)."""
        return self.rng.choice(list(items)) if items else None

    def deal(self, kind: str, items: Sequence[Any]) -> Any:
        """The next of ``items`` from a shuffled deck kept per kind of change and list of
        items, reshuffled when it runs out: a change repeats only once every other one
        was made (None when there are no items)."""
        if not items:
            return None
        key = (kind, tuple(items))
        deck = self.decks.get(key)
        if not deck:
            deck = list(items)
            self.rng.shuffle(deck)
            self.decks[key] = deck
        return deck.pop()

    def movables(self, world: World) -> list[str]:
        """The objects the demonstration grasps that are in the world, not drawers, not
        held."""
        held = {world.holding(g) for g in world.grippers()}
        return [
            o
            for o in self.grasped
            if o in world.objects and not world.is_drawer(o) and o not in held
        ]

    def destinations(self, world: World, obj: str) -> list[str]:
        """Where ``obj`` may start instead: any object that is not itself, a gripper, a
        switch, a drawer or its housing, nothing resting (transitively) on ``obj``, not
        a held object, and a slot only with room."""
        out = []
        for d in world.objects:
            if d == obj or world.is_gripper(d) or world.is_switch(d) or world.is_drawer(d):
                continue
            if world.identity(d) == "DockCase" or world.holder_of(d) is not None:
                continue
            if _rests_on(world, d, obj) or world.get(obj, "at") == d:
                continue
            if world.identity(d) == "DockSlot":
                inside = [o for o in world.objects if world.get(o, "at") == d and o != obj]
                if len(inside) >= world.slot_capacity(d):
                    continue
            out.append(d)
        return out

    def name(self, base: str, world: World) -> str:
        """A new object name from ``base`` (``base-xN``), not in ``world``."""
        while True:
            self.fresh += 1
            name = f"{base}-x{self.fresh}"
            if name not in world.objects:
                return name


def _rests_on(world: World, d: str, obj: str) -> bool:
    """Whether ``d`` rests, directly or through others, on ``obj``."""
    cur, seen = world.get(d, "at"), set()
    while isinstance(cur, str) and cur not in seen:
        if cur == obj:
            return True
        seen.add(cur)
        cur = world.get(cur, "at")
    return False


def _offset_at(world: World, place: str) -> str:
    """The offset an object put on ``place`` gets: next to a fixed non-slot place (the
    table, the bin), else on it (a block, a slot)."""
    return "true" if world.is_fixed(place) and world.identity(place) != "DockSlot" else "false"


def _put(world: World, obj: str, place: str) -> None:
    world.objects[obj]["at"] = place
    world.objects[obj]["offset"] = _offset_at(world, place)


def _moved(mk: _Maker, world: World) -> tuple[str, World] | None:
    pairs = [(o, d) for o in mk.movables(world) for d in mk.destinations(world, o)]
    if not pairs:
        return None
    obj, place = mk.deal("moved", pairs)
    new = world.copy()
    _put(new, obj, place)
    return f"{obj} starts at {place}", new


def _distractor(mk: _Maker, world: World) -> tuple[str, World] | None:
    slots = [o for o in world.objects if world.identity(o) == "DockSlot"]
    if slots and mk.rng.random() < 0.3:
        return _distractor_slot(mk, world, mk.pick(slots) or slots[0])
    like = mk.deal(
        "distractor", [o for o in mk.grasped if o in world.objects and not world.is_drawer(o)]
    )
    if like is None:
        return None
    new = world.copy()
    obj = mk.name(like, world)
    new.objects[obj] = {
        p: v for p, v in world.objects[like].items() if p not in ("at", "offset", "gripping")
    }
    where = mk.pick(mk.destinations(new, obj))
    if where is not None:
        _put(new, obj, where)
    return f"a distractor {obj} like {like}" + (f" at {where}" if where else ""), new


def _distractor_slot(mk: _Maker, world: World, like: str) -> tuple[str, World]:
    """A new slot in ``like``'s drawer, with its switch, locked or released."""
    new = world.copy()
    slot = mk.name(like, world)
    switch = f"{slot}-switch"
    state = mk.rng.choice((1.0, 2.0))
    new.objects[slot] = {
        **{p: v for p, v in world.objects[like].items() if p not in ("switch", "capacity")},
        "switch": switch,
    }
    new.objects[switch] = {"identity": "DockSwitch", "slot": slot, "state": state, "fixed": "true"}
    return f"a distractor slot {slot} (switch {switch} at {state})", new


def _partial(mk: _Maker, world: World) -> tuple[str, World] | None:
    actions = mk.case.demo.actions
    if not actions or world.objects != mk.case.world.objects:
        # a prefix of the demonstration runs in its own world only
        return None
    k = mk.deal("partial", list(range(1, len(actions) + 1)))
    new = world
    for a in actions[:k]:
        new = apply(new, a.type, a.args)
    held = [f"{g} holds {new.holding(g)}" for g in new.grippers() if new.holding(g)]
    return f"after {k} of {len(actions)} demonstrated actions" + (
        f" ({', '.join(held)})" if held else ""
    ), new


def _held(mk: _Maker, world: World) -> tuple[str, World] | None:
    options = {}
    for g in world.grippers():
        for o in mk.movables(world):
            try:
                options[(g, o)] = apply(world, "move_arm_and_grasp", (g, o))
            except Rejected:
                continue
    if not options:
        return None
    g, o = mk.deal("held", list(options))
    new = options[(g, o)]
    return f"{g} already holds {o}", new


def _missing(mk: _Maker, world: World) -> tuple[str, World] | None:
    needed = [o for o in mk.grasped if o in world.objects and not world.is_drawer(o)]
    needed += [
        p
        for p in mk.places
        if p in world.objects and world.identity(p) not in ("DockSlot", "DockCase")
    ]
    needed += [o for o in mk.pressed if o in world.objects]
    held = {world.holding(g) for g in world.grippers()}
    obj = mk.deal("missing", [o for o in dict.fromkeys(needed) if o not in held])
    if obj is None:
        return None
    return f"{obj} is missing", without(world, obj)


def without(world: World, obj: str) -> World:
    """Take a world and an object of it; return a copy without the object: what rested
    on it rests where it did, and what named it (a slot's switch) no longer does."""
    new = world.copy()
    below = new.objects.pop(obj)
    for props in new.objects.values():
        if props.get("at") == obj:
            if "at" in below:
                props["at"], props["offset"] = below["at"], below.get("offset", "false")
            else:
                props.pop("at")
                props.pop("offset", None)
        for ref in ("switch", "slot", "drawer", "housing"):
            # a slot without its switch is never locked
            if props.get(ref) == obj:
                props.pop(ref)
    return new


def _drawer(mk: _Maker, world: World) -> tuple[str, World] | None:
    held = {world.holding(g) for g in world.grippers()}
    drawer = mk.pick([o for o in world.objects if world.is_drawer(o) and o not in held])
    if drawer is None:
        return None
    new = world.copy()
    was = world.drawer_open(drawer)
    new.objects[drawer]["open"] = "false" if was else "true"
    return f"{drawer} starts {'closed' if was else 'open'}", new


def _switch(mk: _Maker, world: World) -> tuple[str, World] | None:
    switch = mk.deal("switch", [o for o in world.objects if world.is_switch(o)])
    if switch is None:
        return None
    new = world.copy()
    state = 2.0 if world.get(switch, "state") != 2.0 else 1.0
    new.objects[switch]["state"] = state
    return f"{switch} starts at {state}", new


def _arm(mk: _Maker, world: World) -> tuple[str, World] | None:
    grippers = world.grippers()
    if not grippers:
        return None
    busy = grippers if mk.rng.random() < 0.2 else [mk.pick(grippers) or grippers[0]]
    new = world.copy()
    for g in busy:
        new.objects[g]["available"] = "false"
    arms = " and ".join(world.arm_of(g) for g in busy)
    return f"the {arms} arm{'s are' if len(busy) > 1 else ' is'} busy", new


_SINGLE: dict[str, Change] = {
    "moved": _moved,
    "distractor": _distractor,
    "partial": _partial,
    "held": _held,
    "missing": _missing,
    "drawer": _drawer,
    "switch": _switch,
    "arm": _arm,
}


def _combined(mk: _Maker, world: World) -> tuple[str, World] | None:
    first, second = mk.rng.sample(["moved", "distractor", "held", "drawer", "switch"], 2)
    a = _SINGLE[first](mk, world)
    if a is None:
        return None
    b = _SINGLE[second](mk, a[1])
    if b is None:
        return None
    return f"{a[0]}; {b[0]}", b[1]


_CHANGES: dict[str, Change] = {**_SINGLE, "combined": _combined}


def variations(case: DemoCase, seed: int = 0, count: int = PER_DEMO) -> list[ChangedWorld]:
    """Take a demonstration, a seed and how many worlds; return ``count`` different
    worlds: the demonstrated one, then changed ones, cycling through :data:`KINDS` (a
    kind that does not apply, or makes a world already made, gives its turn to another,
    drawn at random). Deterministic in ``seed``; ValueError when the demonstration runs
    out of new changes."""
    if count < 1:
        raise ValueError(f"count must be at least 1, got {count}")
    rng = random.Random(f"{seed}/{case.name}")
    mk = _Maker(case, rng)
    out = [ChangedWorld(case.name, "original", "the demonstrated world", case.world, 0)]
    seen = {_key(case.world)}
    turn = 0
    while len(out) < count:
        kind = KINDS[turn % len(KINDS)]
        turn += 1
        made = _CHANGES[kind](mk, case.world)
        tries = 0
        # a kind that does not apply, or a world made before, gives its turn to another
        while (made is None or _key(made[1]) in seen) and tries < _TRIES:
            kind = rng.choice(KINDS)
            made = _CHANGES[kind](mk, case.world)
            tries += 1
        if made is None or _key(made[1]) in seen:
            raise ValueError(f"{case.name}: no new change in {_TRIES} tries")
        label, world = made
        seen.add(_key(world))
        out.append(ChangedWorld(case.name, kind, label, world, len(out)))
    return out


#: how many draws one new world may take before the demonstration is out of changes
_TRIES = 200


def _key(world: World) -> frozenset:
    return frozenset((o, frozenset(p.items())) for o, p in world.objects.items())


def all_variations(
    seed: int = 0, per_demo: int = PER_DEMO, worlds_dir: Path | None = None
) -> list[tuple[DemoCase, list[ChangedWorld]]]:
    """Take a seed, the worlds per demonstration and where the world files are; return
    every demonstration (:func:`demo_cases`) with its :func:`variations`."""
    return [(c, variations(c, seed, per_demo)) for c in demo_cases(worlds_dir)]
