"""Executing on the machine planner (``~planner machine``): plan, send, watch, replan.
Imports no ROS module: the robot is reached through a :class:`.sender.CommandSender`
and a ``look()`` that returns the world the robot reports, so this runs in the unit
tests against a robot made of :func:`neuroceril.robot.primitives.apply`.

One :class:`~neuroceril.robot.machine_plan.Imitation` (a machine that has explained the
demonstration) plans for the robot's world. Commands go one at a time, as on the Python
path. After each one's outcome (accepted or rejected) the robot's world is looked at
again and the machine is told what changed (``watch``); it answers that the world is as
it predicted, or with the divergence (a refused command, a grasp that failed, an object
moved by someone else) and a new plan from the world seen, which replaces the rest of
the old one. Each replan is reported through ``replanned(index, total, command,
divergence)``. A rejection is therefore not final here: the machine plans around it,
up to ``max_replans`` times per execution.

Indexes are positions in :attr:`WatchedRun.commands`: the commands the robot accepted,
in order, then the rest of the current plan. A rejected command is dropped from it,
and its index is taken by the first command of the new plan.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from neuroceril.formats.demo import Demo
from neuroceril.formats.errors import FormatError, InputError
from neuroceril.formats.kb import KB
from neuroceril.robot.machine_plan import Imitation, Step, changes
from neuroceril.robot.plan import Command, PlanError
from neuroceril.robot.state import World, format_value
from neuroceril.vm.build import Sizes
from neuroceril.vm.machine import MachineError

from .sender import CommandSender, Outcome

__all__ = ["plan_on_machine", "to_command", "Watched", "WatchedRun", "MAX_REPLANS"]

#: replans allowed in one execution (``~max_replans``): a robot that keeps refusing
#: the only plan there is must end the goal rather than loop
MAX_REPLANS = 8


def plan_on_machine(
    demo: Demo,
    kb: KB,
    backend: str,
    world: World,
    seed: int = 0,
    sizes: Sizes | None = None,
    order: str = "fixed",
    window: int = 6,
) -> tuple[Imitation, list[Step]]:
    """Build a planning machine that explains ``demo`` (the actions acknowledged so far)
    and plan for ``world``; return the machine and its steps. Raises PlanError with the
    machine's named error (``no plan for INTENTION: why``), or why the machine stopped."""
    try:
        imi = Imitation(
            demo, kb, backend, seed=seed, sizes=sizes, world=world, order=order, window=window
        )
        planned = imi.plan(world)
    except (MachineError, FormatError, InputError) as err:
        raise PlanError(f"the planning machine stopped: {err}") from None
    if planned.error is not None:
        raise PlanError(planned.error)
    return imi, list(planned.steps)


def to_command(step: Step, world: World) -> Command:
    """Take a machine Step (gripper first) and the world (for the gripper's arm); return
    the robot Command, its arguments as text as the Python planner writes them."""
    gripper = str(step.args[0])
    arm = world.arm_of(gripper) if world.is_gripper(gripper) else gripper
    return Command(step.primitive, arm, tuple(format_value(a) for a in step.args[1:]))


@dataclass(frozen=True)
class Watched:
    """How a watched execution ended: the sender's Outcome (its ``done`` and ``failed``
    index into ``commands``), the commands as they stood at the end, and the divergences
    the machine replanned for, first first."""

    outcome: Outcome
    commands: list[Any]
    replans: list[str]


class WatchedRun:
    """Runs one execution on the machine planner (see the module docstring).

    ``to_msg(command)`` makes the message of a robot Command (with a fresh id: a command
    sent again after a replan must not be answered as a duplicate of the refused one);
    ``look()`` returns the world the robot reports now (PlanError when it cannot be
    had); ``replanned(index, total, command_or_None, divergence)`` hears each replan;
    ``changed(commands)`` hears that the plan was replaced."""

    def __init__(
        self,
        imitation: Imitation,
        sender: CommandSender,
        look: Callable[[], World],
        to_msg: Callable[[Command], Any],
        *,
        max_replans: int = MAX_REPLANS,
        replanned: Callable[[int, int, Any, str], None] = lambda *a: None,
        changed: Callable[[Sequence[Any]], None] = lambda cmds: None,
    ) -> None:
        self.imitation = imitation
        self.sender = sender
        self.look = look
        self.to_msg = to_msg
        self.max_replans = max_replans
        self.replanned = replanned
        self.changed = changed
        self.done: list[Any] = []  # the commands the robot accepted, in order
        self.ahead: list[Any] = []  # the rest of the current plan
        self.replans: list[str] = []

    @property
    def commands(self) -> list[Any]:
        """The commands accepted so far, then the rest of the current plan."""
        return self.done + self.ahead

    def messages(self, steps: Sequence[Step], world: World) -> list[Any]:
        """Take the machine's steps and the world they start from; return the messages."""
        return [self.to_msg(to_command(s, world)) for s in steps]

    def end(self, state: str, failed: int, message: str) -> Watched:
        out = Outcome(state, len(self.done), failed, message)
        return Watched(out, self.commands, list(self.replans))

    def run(self, world: World, commands: Sequence[Any]) -> Watched:
        """Send the machine's first plan (its messages, :meth:`messages`) from ``world``
        (the one it was made for), watching each command; return how it ended."""
        self.done, self.ahead, self.replans = [], list(commands), []
        before = world
        while self.ahead:
            i = len(self.done)
            if self.sender.cancel():
                out = self.sender.preempted(i, len(self.ahead))
                return Watched(out, self.commands, list(self.replans))
            cmd = self.ahead[0]
            end = self.sender.send_one(i, cmd)
            if end is not None and end.state != "aborted":
                return Watched(end, self.commands, list(self.replans))  # no acknowledgement
            ran = end is None
            try:
                seen = self.look()
            except PlanError as err:
                what = "accepted" if ran else "rejected"
                return self.end("failed", i, f"command {i} was {what}; then {err}")
            said = self.imitation.watch(ran, changes(before, seen))
            before = seen
            self.ahead.pop(0)  # the machine's plan moves past it too, run or refused
            if ran:
                self.done.append(cmd)
            if said.diverged is None:
                if not ran:  # the machine always replans a refusal; never send past one
                    return self.end("aborted", i, end.message if end else "rejected")
                continue
            self.replans.append(said.diverged)
            if len(self.replans) > self.max_replans:
                why = f"more than {self.max_replans} replan(s); the last: {said.diverged}"
                if not ran and end is not None:  # the robot keeps refusing: its reason
                    return self.end("aborted", i, f"{end.message}; {why}")
                return self.end("failed", -1, why)
            if said.error is not None:
                self.ahead = []
                self.changed(self.commands)
                self.replanned(len(self.done), len(self.done), None, said.diverged)
                return self.end("failed", -1, f"{said.error} (replanning after {said.diverged})")
            self.ahead = self.messages(said.steps, seen)
            self.changed(self.commands)
            nxt = self.ahead[0] if self.ahead else None
            self.replanned(len(self.done), len(self.commands), nxt, said.diverged)
        n, r = len(self.done), len(self.replans)
        extra = f" ({r} replan(s))" if r else ""
        return self.end("succeeded", -1, f"{n} command(s) executed{extra}")
