"""Execution: the bridge's actionlib action ``execute`` (neuroceril/ExecutePlan).

A goal plans the current demonstration for the robot's current world and sends the
commands with :class:`.sender.CommandSender`, with one feedback message per attempt
(index, command, outcome).  ``~planner`` chooses who plans:

* ``machine`` (the default): a fresh planning machine per goal explains the acknowledged
  actions and plans on the machine (:class:`neuroceril.robot.machine_plan.Imitation`);
  after each command's outcome the robot's world is read again and the machine watches
  it, replanning where it diverged (a rejected command included), reported as feedback
  with outcome ``replanned`` (:mod:`.watched`);
* ``python``: :func:`neuroceril.robot.plan.plan` refines the bridge's explanation, and a
  rejected command aborts the goal.

The result says how it ended; the latched ``execution`` topic follows the same progress
for observers that are not the goal's client.

* **One goal at a time.**  A goal that arrives while another runs is *rejected*, with the
  running goal's id in the text; a second client cannot silently stop a robot that is
  moving for the first.  Cancel the running goal first.
* **Cancel** stops the plan before its next command: the command in flight is always
  acknowledged first (a half-sent command would leave the robot in an unknown state), and
  the goal ends *preempted* right after that acknowledgement.  Cancelling again, or
  cancelling a finished goal, changes nothing.
* A goal names the demonstration it means (empty: the current one); a goal for another
  demonstration, or with a negative timeout or retries below -1, is rejected.
* ``demo/end`` with ``execute: true`` runs the same execution without a goal.

Terminal states: succeeded (also 0 commands: the goal already held), planned (dry run) ->
SUCCEEDED; aborted (a command rejected; on the machine planner, rejected past
``~max_replans`` replans), failed (no plan, also after a replan; no acknowledgement) ->
ABORTED; preempted -> PREEMPTED.  Each is also published on ``execution``.

What the executor uses of the bridge is :class:`Host` (the bridge satisfies it), so this
module does not import the bridge.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Protocol

import rospy

from neuroceril import msg as types
from neuroceril import srv
from neuroceril.formats.demo import Demo
from neuroceril.formats.errors import InputError
from neuroceril.formats.explanation import Tree
from neuroceril.formats.kb import KB
from neuroceril.robot.machine_plan import Imitation
from neuroceril.robot.plan import PlanError, plan
from neuroceril.robot.world import World
from neuroceril.vm.machine import MachineError

from .closing import ActionServer, publish
from .convert import command_to_msg, objects_from_msgs, shorten
from .params import BridgeSettings
from .sender import CommandSender, Outcome, Reply, call_with_timeout
from .watched import WatchedRun, plan_on_machine, to_command

__all__ = ["Host", "Request", "Executor"]


class Host(Protocol):
    """What the executor uses of the node that runs it (the bridge): its settings, the KB
    it plans with, the current explanation, and a way to publish the status now."""

    settings: BridgeSettings
    kb: KB

    def snapshot(self) -> tuple[str, list[Tree], int]:
        """Return the current demonstration's name, its explanation and action count."""
        ...

    def demonstration(self) -> Demo | None:
        """Return the current demonstration as acknowledged so far (None: none)."""
        ...

    def diagnostics_changed(self) -> None:
        """An execution changed state: publish the status now."""
        ...


@dataclass(frozen=True)
class Request:
    """What one execution is asked: plan only, which demonstration (empty: the current
    one), and the per-goal timeout and retries (None: the bridge's)."""

    dry_run: bool = False
    demo: str = ""
    timeout: float | None = None
    retries: int | None = None


@dataclass
class Report:
    """How one execution ended (the action's result)."""

    state: str
    message: str
    demo: str = ""
    commands: list[Any] | None = None
    done: int = 0
    failed: int = -1
    skipped: list[str] | None = None


class Executor:
    """Plans and sends; serves the execute action (see the module docstring)."""

    def __init__(self, host: Host) -> None:
        self.host = host
        self.settings = host.settings
        self.busy = threading.Lock()
        self.active: Any = None  # the running goal's handle (None: none, or internal)
        self.cancelled = threading.Event()
        self.state = "idle"  # for /diagnostics: idle | running | the last outcome
        self.executions = 0
        self.commands_sent = 0
        self.replans = 0  # replans on the machine planner, all executions together
        self.last_state: Any = None
        # command ids unique across restarts: the robot executes an id at most once
        node = rospy.get_name().strip("/").replace("/", ".")
        self.run_id = f"{node}-{time.time_ns():x}"
        self.exec_pub = rospy.Publisher("execution", types.Execution, queue_size=10, latch=True)
        rospy.Subscriber(self.settings.state_topic, types.WorldState, self.on_state, queue_size=1)
        self.server = ActionServer(
            "execute", types.ExecutePlanAction, self.on_goal, self.on_cancel, auto_start=False
        )

    def start(self) -> None:
        self.server.start()

    def on_state(self, msg: Any) -> None:
        self.last_state = msg

    # ------------------------------------------------------------------ action
    def on_goal(self, gh: Any) -> None:
        """A new goal: reject it (busy, or bad options) or accept it and run it."""
        goal = gh.get_goal()
        try:
            req = self.request(goal)
        except InputError as err:
            gh.set_rejected(self.result(Report("rejected", str(err))), str(err))
            return
        if not self.busy.acquire(blocking=False):
            running = self.active.get_goal_id().id if self.active is not None else "demo/end"
            text = (
                f"an execution is already running (goal {running}); cancel it first "
                "or wait for its result"
            )
            gh.set_rejected(self.result(Report("rejected", text)), text)
            return
        self.active = gh
        self.cancelled.clear()
        gh.set_accepted("planning")
        threading.Thread(
            target=self.run_goal, args=(gh, req), daemon=True, name="execute-goal"
        ).start()

    def request(self, goal: Any) -> Request:
        """Take an ExecutePlanGoal; return the Request (InputError naming the field)."""
        demo = str(goal.demo)
        current = self.host.snapshot()[0]
        if demo and demo != current:
            raise InputError(
                f"{shorten(demo)} is not the current demonstration "
                f"({shorten(current) if current else 'none'})",
                "goal.demo",
            )
        t = float(goal.command_timeout)
        if not math.isfinite(t) or t < 0:
            raise InputError(
                f"must be >= 0 seconds (0: the bridge's), got {t}", "goal.command_timeout"
            )
        if goal.command_retries < -1:
            raise InputError(
                f"must be >= -1 (-1: the bridge's), got {goal.command_retries}",
                "goal.command_retries",
            )
        return Request(
            bool(goal.dry_run),
            demo,
            t or None,
            None if goal.command_retries == -1 else int(goal.command_retries),
        )

    def on_cancel(self, gh: Any) -> None:
        # actionlib calls this once per goal (it ignores repeats and finished goals)
        if self.active is not None and gh.get_goal_id().id == self.active.get_goal_id().id:
            self.cancelled.set()
            rospy.loginfo(
                "execute: goal %s cancelled; stopping after the command in flight",
                gh.get_goal_id().id,
            )

    def run_goal(self, gh: Any, req: Request) -> None:
        try:

            def feedback(
                i: int, total: int, cmd: Any, outcome: str, attempt: int, message: str
            ) -> None:
                gh.publish_feedback(
                    types.ExecutePlanFeedback(
                        index=i,
                        total=total,
                        command=cmd,
                        outcome=outcome,
                        attempt=attempt,
                        message=message,
                    )
                )

            rep = self.execute(req, feedback)
            res = self.result(rep)
            if rep.state in ("succeeded", "planned"):
                gh.set_succeeded(res, rep.message)
            elif rep.state == "preempted":
                gh.set_canceled(res, rep.message)
            else:
                gh.set_aborted(res, rep.message)
        except Exception as err:  # noqa: BLE001 - never leave a goal (or the topic) running
            rospy.logerr("execute: %s: %s", type(err).__name__, err)
            self.report(self.host.snapshot()[0], "failed", [], 0, -1, f"internal error: {err}")
            gh.set_aborted(self.result(Report("failed", f"internal error: {err}")), str(err))
        finally:
            self.active = None
            self.busy.release()

    def run_internal(self) -> None:
        """Execute without a goal (demo/end with execute true)."""
        if not self.busy.acquire(blocking=False):
            rospy.logerr("demo/end: not executed: an execution is already running")
            return
        self.cancelled.clear()
        try:
            self.execute(Request(), lambda *a: None)
        except Exception as err:  # noqa: BLE001 - keep the node; report it
            rospy.logerr("execute: %s: %s", type(err).__name__, err)
            self.report("", "failed", [], 0, -1, f"internal error: {err}")
        finally:
            self.busy.release()

    @staticmethod
    def result(rep: Report) -> Any:
        return types.ExecutePlanResult(
            state=rep.state,
            message=rep.message,
            demo=rep.demo,
            commands=rep.commands or [],
            done=rep.done,
            failed=rep.failed,
            skipped=rep.skipped or [],
        )

    # ------------------------------------------------------------------ planning, sending
    def fetch_world(self, timeout: float) -> World:
        """Return the robot's current world (state service, else the state topic)."""
        try:
            proxy = rospy.ServiceProxy(self.settings.state_service, srv.GetWorld)
            state = call_with_timeout(proxy, timeout).state
        except Exception as err:  # noqa: BLE001 - unreachable service: use the topic
            if self.last_state is None:
                raise PlanError(
                    f"no world state: {self.settings.state_service} failed ({err}) "
                    f"and nothing was received on {self.settings.state_topic}"
                ) from None
            rospy.logwarn("world from %s (service failed: %s)", self.settings.state_topic, err)
            state = self.last_state
        try:
            return World(objects_from_msgs(state.objects, "state.objects"))
        except InputError as err:
            raise PlanError(f"bad world state from the robot: {err}") from None

    def send(self, command: Any) -> Reply:
        proxy = rospy.ServiceProxy(self.settings.command_service, srv.BaxterCommand)
        r = proxy(command=command)
        return Reply(bool(r.accepted), bool(r.duplicate), str(r.message))

    def report(
        self, demo: str, state: str, commands: list[Any], done: int, failed: int, message: str
    ) -> None:
        """Publish progress on ``execution`` (and remember the state for diagnostics)."""
        self.state = state
        if rospy.is_shutdown():
            return  # the topics are closing; nobody is listening any more
        m = types.Execution(
            demo=demo, state=state, commands=commands, done=done, failed=failed, message=message
        )
        m.header.stamp = rospy.Time.now()
        if publish(self.exec_pub, m):
            self.host.diagnostics_changed()

    def execute(self, req: Request, feedback: Any) -> Report:
        """Plan the current demonstration for the robot's world and send it; return the
        Report. ``feedback(index, total, command, outcome, attempt, message)`` hears every
        attempt, and every replan (outcome ``replanned``, attempt 0)."""
        demo, trees, _ = self.host.snapshot()
        timeout = req.timeout or self.settings.command_timeout
        retries = self.settings.command_retries if req.retries is None else req.retries
        planner = self.settings.planner
        if not trees:
            msg = "nothing to execute: no explanation yet"
            self.report(demo, "failed", [], 0, -1, msg)
            return Report("failed", msg, demo)
        self.report(demo, "running", [], 0, -1, f"planning ({planner})")
        imi: Imitation | None = None
        steps: list[Any] = []
        try:
            world = self.fetch_world(timeout)
            if planner == "machine":
                d = self.host.demonstration()
                if d is None or d.name != demo:
                    raise PlanError(f"demonstration {demo!r} was replaced while planning")
                cfg = self.settings
                imi, steps = plan_on_machine(
                    d,
                    self.host.kb,
                    cfg.backend,
                    world,
                    cfg.seed,
                    cfg.sizes,
                    order=cfg.order,
                    window=cfg.window,
                )
            else:
                p = plan(trees, self.host.kb, world)
        except PlanError as err:
            rospy.logerr("cannot plan %r (%s planner): %s", demo, planner, err)
            self.report(demo, "failed", [], 0, -1, str(err))
            return Report("failed", str(err), demo)
        self.executions += 1
        sent = [0]  # commands made in this execution: each gets its own id

        def to_msg(c: Any) -> Any:
            sent[0] += 1
            return command_to_msg(f"{self.run_id}-{self.executions}-{sent[0] - 1}", c, types)

        if imi is not None:
            cmds = [to_msg(to_command(s, world)) for s in steps]
            skipped: list[str] = []  # the machine plans from the goal; it names no skips
        else:
            cmds = [to_msg(c) for c in p.commands()]
            skipped = [trees[i].label() for i in p.skipped]
        rospy.loginfo(
            "plan for %r (%s planner): %d commands%s",
            demo,
            planner,
            len(cmds),
            f"; not planned (achieved or done): {skipped}" if skipped else "",
        )
        if req.dry_run:
            msg = f"{len(cmds)} command(s) planned"
            self.report(demo, "planned", cmds, 0, -1, msg)
            return Report("planned", msg, demo, cmds, skipped=skipped)
        if not cmds:
            msg = "nothing to do: the demonstration's goal already holds (0 commands)"
            self.report(demo, "succeeded", cmds, 0, -1, msg)
            return Report("succeeded", msg, demo, cmds, skipped=skipped)
        self.report(demo, "running", cmds, 0, -1, f"sending {len(cmds)} command(s)")
        current = [cmds]  # the plan as it stands (a replan replaces its rest)

        def log(level: str, text: str) -> None:
            (rospy.logerr if level == "error" else rospy.logwarn)("%s", text)

        def attempted(i: int, cmd: Any, outcome: str, attempt: int, message: str) -> None:
            self.commands_sent += 1
            rospy.loginfo(
                "command %d/%d %s: %s%s",
                i + 1,
                len(current[0]),
                label(cmd),
                outcome,
                f" ({message})" if message and outcome != "accepted" else "",
            )
            feedback(i, len(current[0]), cmd, outcome, attempt, message)

        def replanned(i: int, total: int, cmd: Any, divergence: str) -> None:
            self.replans += 1
            rospy.logwarn(
                "replanned before command %d: %s; %d command(s) to go",
                i + 1,
                divergence,
                total - i,
            )
            self.report(demo, "running", current[0], i, -1, f"replanned: {divergence}")
            shown = cmd if cmd is not None else types.Command()  # none: no plan from there
            feedback(i, total, shown, "replanned", 0, divergence)

        sender = CommandSender(
            self.send,
            timeout=timeout,
            retries=retries,
            backoff=self.settings.retry_backoff,
            backoff_max=self.settings.retry_backoff_max,
            label=label,
            log=log,
            attempted=attempted,
            cancel=self.cancelled.is_set,
            stop=rospy.is_shutdown,
            progress=lambda d: self.report(demo, "running", current[0], d, -1, "running"),
        )
        if imi is None:
            out: Outcome = sender.send_all(cmds)
        else:
            run = WatchedRun(
                imi,
                sender,
                lambda: self.fetch_world(timeout),
                to_msg,
                max_replans=self.settings.max_replans,
                replanned=replanned,
                changed=lambda c: current.__setitem__(0, list(c)),
            )
            try:
                watched = run.run(world, cmds)
                out, current[0] = watched.outcome, watched.commands
            except MachineError as err:
                out = Outcome("failed", len(run.done), -1, f"the planning machine stopped: {err}")
                current[0] = run.commands
        cmds = current[0]
        self.report(demo, out.state, cmds, out.done, out.failed, out.message)
        (rospy.loginfo if out.state in ("succeeded", "preempted") else rospy.logerr)(
            "execution of %r %s: %s", demo, out.state, out.message
        )
        return Report(out.state, out.message, demo, cmds, out.done, out.failed, skipped)


def label(c: Any) -> str:
    """Name a Command message in logs: ``primitive[arm](args) id=...``."""
    return f"{c.primitive}[{c.arm}]({', '.join(c.args)}) id={c.id}"
