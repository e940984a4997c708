"""`neuroceril imitate`: explain a demonstration, plan for a world, run the plan in the World
simulator, watch it, and report (text or JSON, optionally a picture).

Takes the parsed command line (:func:`add_parser` defines it); :func:`run` returns the exit
status: 0 the goal was reached, 1 no plan exists (the named error) or the run failed, 2 a
file could not be read (file:line:col) or an option is out of its range, 3 a check-backend
mismatch.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING, Any

from ..formats.demo import Demo
from ..formats.errors import FormatError
from ..formats.kb import KB
from ..formats.outputs import cannot_write, output_problem
from .state import World, format_value

if TYPE_CHECKING:  # (the machine's modules load the engine: only when `imitate` runs)
    from .machine_plan import Fault, Outcome, Step
    from .plan import Command

__all__ = ["add_parser", "run", "outcome_json", "parse_fault"]

FAULT_KINDS = ("move", "slip", "refuse")


def parse_fault(text: str) -> Fault:
    """``AT:KIND[:OBJ:TO]`` (AT the command's index from 0): ``3:slip``, ``0:refuse``,
    ``4:move:c4:table``. Raises argparse.ArgumentTypeError naming what is wrong."""
    from .machine_plan import Fault

    parts = text.split(":")
    if len(parts) < 2 or not parts[0].isdigit() or parts[1] not in FAULT_KINDS:
        raise argparse.ArgumentTypeError(
            f"'{text}': expected AT:KIND[:OBJ:TO], AT a command index, KIND one of "
            f"{', '.join(FAULT_KINDS)}"
        )
    if parts[1] == "move" and len(parts) != 4:
        raise argparse.ArgumentTypeError(
            f"'{text}': a move names the object and where: AT:move:OBJ:TO"
        )
    if parts[1] != "move" and len(parts) != 2:
        raise argparse.ArgumentTypeError(f"'{text}': {parts[1]} takes no object")
    return Fault(int(parts[0]), parts[1], *(parts[2:4] if parts[1] == "move" else ()))


def add_parser(sub: argparse._SubParsersAction, common: Any) -> None:
    """Add the `imitate` subcommand; `common` adds the options it shares with explain
    (backend and seed, layout, accounting, order and window)."""
    p = sub.add_parser(
        "imitate",
        help="explain a demonstration, plan it on the machine for a world, run it",
        description="Explain a demonstration on the machine, plan its intentions on the "
        "same machine for the robot's world, execute the plan in the World simulator "
        "(replanning on the machine where the world diverges) and report the plan, "
        "whether the demonstration's goal was reached and the counts. Exit status: 0 the "
        "goal was reached, 1 no plan exists (the error names the intention and what "
        "failed) or the run failed, 2 an unreadable or malformed file (file:line:col) or "
        "an option out of its range, 3 check-backend mismatch.",
    )
    p.add_argument("demo", help="a demo name in demos/ or a path to a .demo file")
    p.add_argument(
        "--world",
        default=None,
        metavar="WORLD",
        help="a .world file (as in ros/worlds/) laid over the world the demonstration "
        "implies (default: the demonstration's own start)",
    )
    p.add_argument("--kb", default="il", help="a KB name in kb/ or a path (default il)")
    p.add_argument(
        "--planner",
        choices=("machine", "python"),
        default="machine",
        help="machine: lisp/plan.lisp on the machine that explained (default); python: "
        "robot/plan.py, the reference in Python",
    )
    p.add_argument(
        "--fault",
        type=parse_fault,
        action="append",
        default=[],
        metavar="AT:KIND[:OBJ:TO]",
        help="inject a fault into the World simulator at command AT (0-based): slip (a "
        "grasp that fails), refuse (the robot refuses the command), move:OBJ:TO (someone "
        "moves OBJ onto TO after the command); repeatable",
    )
    p.add_argument(
        "--format",
        choices=("text", "json"),
        default="text",
        help="text, or JSON with plan, goal_reached, error, planner, counts (default text)",
    )
    p.add_argument("--picture", metavar="PATH", default=None, help="also draw the run as a PNG")
    p.add_argument(
        "--profile",
        type=_positive,
        nargs="?",
        const=25,
        default=None,
        metavar="N",
        help="also show where each phase's timesteps go: the N LISP functions (default 25) "
        "of most timesteps of their own, and the interpreter's routines (emulated backend "
        "only; JSON: key profile)",
    )
    common(p)


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"'{text}': expected a positive number of functions")
    return int(text)


def _world(args: argparse.Namespace, demo: Demo) -> World | int:
    from .world import load_world, world_for_demo

    if args.world is None:
        return world_for_demo(demo)
    try:
        _, described = load_world(args.world)
    except FormatError as exc:
        print(exc, file=sys.stderr)
        return 2
    except (OSError, UnicodeDecodeError) as exc:
        print(f"neuroceril imitate: cannot read {args.world}: {exc}", file=sys.stderr)
        return 2
    return world_for_demo(demo, described)


def _command(step: Step, world: World) -> Command:
    from .plan import Command

    g = str(step.args[0])
    arm = world.arm_of(g) if world.is_gripper(g) else g
    return Command(step.primitive, arm, tuple(format_value(a) for a in step.args[1:]))


def outcome_json(out: Outcome, start: World, planner: str, explanation: list[str]) -> dict:
    """The JSON document of a run (keys documented in docs/robot.md)."""
    return {
        "planner": planner,
        "explanation": explanation,
        "plan": [_command(s, start).__dict__ for s in out.first_plan],
        "executed": [_command(s, start).__dict__ for s in out.commands],
        "replans": out.replans,
        "goal_reached": out.goal_reached,
        "error": out.error,
        "counts": out.counts,
    }


def _python_plan(demo: Demo, kb: KB, world: World, args: argparse.Namespace) -> Outcome:
    """The reference path: the explanation on the machine, plan.py's plan in Python."""
    from ..inference.infer import explain
    from .machine_plan import Outcome, Step
    from .plan import PlanError, goal_reached, plan
    from .world import goal_of, simulate, world_for_demo

    inf = explain(demo, kb, args.backend, seed=args.seed, layout=args.layout)
    counts = {
        "inference": {k: inf.run.metrics.get(k, 0) for k in ("timesteps", "attractors")},
        "planning": None,
    }
    goal = goal_of(demo, world_for_demo(demo))
    try:
        p = plan(inf.trees, kb, world)
    except PlanError as exc:
        return Outcome([], world, False, str(exc), [], counts, [])
    steps = [Step(s.primitive, s.args) for s in p.steps]
    end = simulate(world, [(s.primitive, s.args) for s in steps])
    reached = not goal or goal_reached(goal, end)
    return Outcome(steps, end, reached, None, [], counts, steps)


def _text(out: Outcome, start: World, planner: str, explanation: list[str]) -> str:
    lines = [f"explanation: {'; '.join(explanation) if explanation else '(none)'}"]
    if out.error is not None and not out.first_plan:
        lines.append(f"no plan: {out.error}")
    else:
        lines.append(f"plan ({planner}, {len(out.first_plan)} commands):")
        lines += [
            f"  {k + 1:3d}  {_command(s, start).label()}" for k, s in enumerate(out.first_plan)
        ]
    for r in out.replans:
        lines.append(f"replanned: {r}")
    if out.replans:
        lines.append(f"executed ({len(out.commands)} commands):")
        lines += [f"  {k + 1:3d}  {_command(s, start).label()}" for k, s in enumerate(out.commands)]
    lines.append(f"goal reached: {'yes' if out.goal_reached else 'no'}")
    for phase, c in out.counts.items():
        if c is not None and (phase != "watching" or c["timesteps"]):
            lines.append(f"{phase}: {c['timesteps']:,} timesteps, {c['attractors']:,} attractors")
    return "\n".join(lines) + "\n"


def _picture(out: Outcome, start: World, path: str, title: str) -> None:
    """The commands run, one lane per arm, replans marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    cmds = [_command(s, start) for s in out.commands]
    arms = sorted({c.arm for c in cmds}) or ["right"]
    fig = Figure(figsize=(max(6.0, 0.9 * len(cmds) + 1), 1.2 + 0.8 * len(arms)), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colours = {
        "move_arm_and_grasp": "#8fbf8f",
        "move_grasped_object": "#8fb0d8",
        "release": "#d8c08f",
        "press_dock_toggle": "#d89a9a",
    }
    for k, c in enumerate(cmds):
        y = arms.index(c.arm)
        ax.barh(y, 0.9, left=k, color=colours.get(c.primitive, "#cccccc"), edgecolor="black")
        ax.text(
            k + 0.45,
            y,
            f"{c.primitive.split('_')[0]}\n{', '.join(c.args)}",
            ha="center",
            va="center",
            fontsize=6,
        )
    ax.set_yticks(range(len(arms)), arms)
    ax.set_xlabel("command")
    verdict = "goal reached" if out.goal_reached else "goal not reached"
    ax.set_title(f"{title}: {verdict}, {len(out.replans)} replans", fontsize=9)
    fig.tight_layout()
    fig.savefig(path)


def run(args: argparse.Namespace, demo: Demo, kb: KB) -> int:
    """Run `neuroceril imitate` (demo and KB already loaded); return the exit status."""
    from ..vm.machine import MachineError
    from .machine_plan import imitate

    if args.order == "fixed" and args.accounting != "paper":
        print(
            "neuroceril imitate: the machine plans from the explanation it keeps in memory: "
            "the paper accounting on the fixed order, or the interleaved order (--accounting "
            "lean keeps no trees in memory)",
            file=sys.stderr,
        )
        return 2
    profile = getattr(args, "profile", None)
    if profile is not None and (args.backend != "emulated" or args.planner != "machine"):
        print(
            "neuroceril imitate: --profile reads the machine's registers as symbols: it needs "
            "--backend emulated and the machine planner",
            file=sys.stderr,
        )
        return 2
    if args.picture is not None:
        problem = output_problem(args.picture)
        if problem is not None:
            return cannot_write("imitate", "--picture", args.picture, problem)
    start = _world(args, demo)
    if isinstance(start, int):
        return start
    try:
        if args.planner == "python":
            out = _python_plan(demo, kb, start, args)
            explanation: list[str] = []
        else:
            out = imitate(
                demo,
                kb,
                start,
                args.backend,
                faults=args.fault,
                seed=args.seed,
                layout=args.layout,
                order=args.order,
                window=args.window,
                profile=profile is not None,
            )
            explanation = out.intentions
    except FormatError as exc:
        print(exc, file=sys.stderr)
        return 2
    except MachineError as exc:
        msg = str(exc)
        print(f"neuroceril imitate: {msg}", file=sys.stderr)
        return 3 if "mismatch" in msg else 1
    if args.format == "json":
        doc = outcome_json(out, start, args.planner, explanation)
        if profile is not None and out.profiles is not None:
            doc["profile"] = {k: p.as_json(profile) for k, p in out.profiles.items()}
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    else:
        sys.stdout.write(_text(out, start, args.planner, explanation))
        if profile is not None and out.profiles is not None:
            for phase, prof in out.profiles.items():
                if prof.timesteps:
                    sys.stdout.write(f"{phase} {prof.table(profile)}\n")
    if args.picture is not None:
        try:
            _picture(out, start, args.picture, demo.title or demo.name)
        except OSError as exc:
            return cannot_write("imitate", "--picture", args.picture, exc.strerror or str(exc))
    if out.error is not None:
        print(f"neuroceril imitate: {out.error}", file=sys.stderr)
        return 1
    return 0 if out.goal_reached else 1
