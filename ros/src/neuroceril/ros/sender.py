"""Sending a plan's commands to a robot: in order, each acknowledged, with a timeout, a
bounded retry and a clean abort. Imports no ROS module (the transport is a callable).

Rules (also in ros/README.md):

* A command is sent only after the previous one was accepted.
* Each attempt waits ``timeout`` seconds for the acknowledgement. No acknowledgement (a
  timeout, or the command interface unreachable) is retried up to ``retries`` times
  **with the same command id**: the robot executes an id at most once and answers a
  repeated id with its first outcome (``duplicate``), so a command is never executed
  twice. After the last attempt the plan stops (state ``failed``).
* Retries wait ``backoff`` seconds, doubled after each one up to ``backoff_max``: with
  the defaults (0.5 s, 4 s, 4 retries) a driver that restarts is waited for 7.5 s.
* A rejection (``accepted`` false) is final: the plan stops at once (state ``aborted``),
  and no later command is sent.
* A cancel (``cancel()`` true) stops the plan before the next command is sent, so the
  command in flight is always acknowledged (or given up) first (state ``preempted``).
  It is checked right after each acknowledgement.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["Reply", "Outcome", "CommandSender", "call_with_timeout"]


@dataclass(frozen=True)
class Reply:
    """The robot's acknowledgement of one command."""

    accepted: bool
    duplicate: bool = False
    message: str = ""


@dataclass(frozen=True)
class Outcome:
    """How a plan's execution ended: state succeeded | aborted | failed | preempted, the
    number of commands acknowledged, the index of the failing command (-1: none) and
    why."""

    state: str
    done: int
    failed: int
    message: str


def call_with_timeout(fn: Callable[[], Any], timeout: float) -> Any:
    """Run fn() in a daemon thread; return its result, re-raise its exception, or raise
    TimeoutError after ``timeout`` seconds (the call is then abandoned, not cancelled)."""
    box: dict[str, Any] = {}
    done = threading.Event()

    def run() -> None:
        try:
            box["value"] = fn()
        except BaseException as err:  # noqa: BLE001 - handed to the caller
            box["error"] = err
        finally:
            done.set()

    threading.Thread(target=run, daemon=True, name="command-call").start()
    if not done.wait(timeout):
        raise TimeoutError(f"no reply within {timeout:g} s")
    if "error" in box:
        raise box["error"]
    return box["value"]


class CommandSender:
    """Sends commands through ``call(command) -> Reply`` (see the module docstring).

    ``label(command)`` names a command in messages; ``log(level, text)`` reports problems;
    ``progress(done)`` is called after each acknowledged command; ``attempted(index,
    command, outcome, attempt, message)`` after every attempt, with outcome accepted |
    duplicate | rejected | lost (no acknowledgement, will retry) | failed (no
    acknowledgement, gave up); ``cancel()`` true stops the plan before its next command
    (state preempted); ``stop()`` true (shutdown) ends it early (state failed).
    ``sleep`` waits between retries.
    """

    def __init__(
        self,
        call: Callable[[Any], Reply],
        *,
        timeout: float = 5.0,
        retries: int = 4,
        backoff: float = 0.5,
        backoff_max: float = 4.0,
        label: Callable[[Any], str] = str,
        log: Callable[[str, str], None] = lambda level, text: None,
        progress: Callable[[int], None] = lambda done: None,
        attempted: Callable[[int, Any, str, int, str], None] = lambda *a: None,
        cancel: Callable[[], bool] = lambda: False,
        stop: Callable[[], bool] = lambda: False,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not timeout > 0:
            raise ValueError(f"timeout must be positive, got {timeout}")
        if retries < 0:
            raise ValueError(f"retries must be >= 0, got {retries}")
        if backoff < 0 or backoff_max < backoff:
            raise ValueError(f"need 0 <= backoff <= backoff_max, got {backoff}, {backoff_max}")
        self.call = call
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.backoff_max = backoff_max
        self.label = label
        self.log = log
        self.progress = progress
        self.attempted = attempted
        self.cancel = cancel
        self.stop = stop
        self.sleep = sleep
        self.attempts = 0  # calls made, retries included

    def wait_before(self, attempt: int) -> float:
        """Take a retry's number (1, 2, ...); return the seconds to wait before it."""
        return min(self.backoff * 2 ** (attempt - 1), self.backoff_max)

    def send_all(self, commands: Sequence[Any]) -> Outcome:
        """Take the commands in order; send them; return the Outcome."""
        for i, cmd in enumerate(commands):
            if self.cancel():
                return self.preempted(i, len(commands) - i)
            end = self.send_one(i, cmd)
            if end is not None:
                if end.state == "aborted":
                    self.log("error", end.message + "; aborting, later commands not sent")
                return end
        return Outcome("succeeded", len(commands), -1, f"{len(commands)} command(s) executed")

    @staticmethod
    def preempted(i: int, unsent: int) -> Outcome:
        """The Outcome of a cancel seen before command ``i``, with ``unsent`` not sent."""
        after = f"after command {i - 1} was acknowledged" if i else "before command 0"
        return Outcome("preempted", i, -1, f"cancelled {after}; {unsent} command(s) not sent")

    def send_one(self, i: int, cmd: Any) -> Outcome | None:
        """Send command ``i`` until it is acknowledged, with the retries; return None when
        the robot accepted it (or answered a duplicate), else the Outcome that ends the
        plan as it stands: ``aborted`` (rejected; the caller decides whether that is
        final), ``failed`` (no acknowledgement after the last retry, or a shutdown)."""
        name = f"command {i} {self.label(cmd)}"
        last = ""
        for attempt in range(self.retries + 1):
            if self.stop():
                return Outcome("failed", i, i, f"{name}: stopped (shutdown) before sending")
            if attempt:
                self.sleep(self.wait_before(attempt))
            self.attempts += 1
            try:
                reply = call_with_timeout(lambda c=cmd: self.call(c), self.timeout)
            except TimeoutError as err:
                last = str(err)
            except Exception as err:  # noqa: BLE001 - any transport failure is retried
                last = f"{type(err).__name__}: {err}"
            else:
                if not reply.accepted:
                    self.attempted(i, cmd, "rejected", attempt + 1, reply.message)
                    reason = reply.message or "no reason"
                    return Outcome("aborted", i, i, f"{name} rejected by the robot: {reason}")
                if reply.duplicate:
                    self.log("warn", f"{name}: acknowledged as a duplicate (executed once)")
                self.attempted(
                    i,
                    cmd,
                    "duplicate" if reply.duplicate else "accepted",
                    attempt + 1,
                    reply.message,
                )
                self.progress(i + 1)
                return None
            final = attempt == self.retries
            self.attempted(i, cmd, "failed" if final else "lost", attempt + 1, last)
            self.log("warn", f"{name}: attempt {attempt + 1}/{self.retries + 1}: {last}")
        msg = (
            f"{name}: no acknowledgement after {self.retries + 1} attempt(s) "
            f"({last}); aborting, later commands not sent"
        )
        self.log("error", msg)
        return Outcome("failed", i, i, msg)
