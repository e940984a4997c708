"""Sending a plan's commands to a robot: in order, each acknowledged, with a timeout, a
bounded retry and a clean abort. Imports no ROS module (the transport is a callable).

Rules (also in ros/README.md):

* A command is sent only after the previous one was accepted.
* Each attempt waits ``timeout`` seconds for the acknowledgement. No acknowledgement (a
  timeout, or the command interface unreachable) is retried up to ``retries`` times,
  ``backoff`` seconds apart, **with the same command id**: the robot executes an id at most
  once and answers a repeated id with its first outcome (``duplicate``), so a command is
  never executed twice. After the last attempt the plan stops (state ``failed``).
* A rejection (``accepted`` false) is final: the plan stops at once (state ``aborted``),
  and no later command is sent.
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
    """How a plan's execution ended: state succeeded | aborted | failed, the number of
    commands acknowledged, the index of the failing command (-1: none) and why."""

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

    ``label(command)`` names a command in messages; ``log(level, text)`` reports each
    attempt; ``progress(done)`` is called after each acknowledged command; ``stop()`` true
    ends the execution early (state failed).
    """

    def __init__(
        self,
        call: Callable[[Any], Reply],
        *,
        timeout: float = 5.0,
        retries: int = 2,
        backoff: float = 0.2,
        label: Callable[[Any], str] = str,
        log: Callable[[str, str], None] = lambda level, text: None,
        progress: Callable[[int], None] = lambda done: None,
        stop: Callable[[], bool] = lambda: False,
    ) -> None:
        if timeout <= 0:
            raise ValueError(f"timeout must be positive, got {timeout}")
        if retries < 0:
            raise ValueError(f"retries must be >= 0, got {retries}")
        self.call = call
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.label = label
        self.log = log
        self.progress = progress
        self.stop = stop
        self.attempts = 0  # calls made, retries included

    def send_all(self, commands: Sequence[Any]) -> Outcome:
        """Take the commands in order; send them; return the Outcome."""
        for i, cmd in enumerate(commands):
            name = f"command {i} {self.label(cmd)}"
            last = ""
            for attempt in range(self.retries + 1):
                if self.stop():
                    return Outcome("failed", i, i, f"{name}: stopped (shutdown) before sending")
                if attempt:
                    time.sleep(self.backoff)
                self.attempts += 1
                try:
                    reply = call_with_timeout(lambda c=cmd: self.call(c), self.timeout)
                except TimeoutError as err:
                    last = str(err)
                except Exception as err:  # noqa: BLE001 - any transport failure is retried
                    last = f"{type(err).__name__}: {err}"
                else:
                    if not reply.accepted:
                        msg = f"{name} rejected by the robot: {reply.message or 'no reason'}"
                        self.log("error", msg + "; aborting, later commands not sent")
                        return Outcome("aborted", i, i, msg)
                    if reply.duplicate:
                        self.log("warn", f"{name}: acknowledged as a duplicate (executed once)")
                    self.progress(i + 1)
                    break
                self.log("warn", f"{name}: attempt {attempt + 1}/{self.retries + 1}: {last}")
            else:
                msg = (f"{name}: no acknowledgement after {self.retries + 1} attempt(s) "
                       f"({last}); aborting, later commands not sent")
                self.log("error", msg)
                return Outcome("failed", i, i, msg)
        return Outcome("succeeded", len(commands), -1, f"{len(commands)} command(s) executed")
