"""The nodes' parameters, read and validated once at start-up.  Imports no ROS module:
``get(name, default)`` is passed in (the nodes pass ``rospy.get_param("~" + name, ...)``).

A bad value raises :class:`ParamError` naming the parameter (``~command_timeout: must be
a number > 0, got -1``); the nodes log it as FATAL and exit with status 2, so a
misconfigured bridge never starts and fails later inside a service.  The tables of
parameters, with defaults, are in ros/README.md.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from neuroceril.formats.data import kb_path
from neuroceril.robot.primitives import PRIMITIVES
from neuroceril.vm.build import Sizes

from .convert import Limits
from .journal import default_path

__all__ = [
    "ParamError",
    "Getter",
    "BridgeSettings",
    "SimSettings",
    "bridge_settings",
    "sim_settings",
    "parse_sizes",
    "resolve_kb",
]

Getter = Callable[[str, Any], Any]
BACKENDS = ("emulated", "neural", "check")
PLANNERS = ("machine", "python")
#: a ROS graph resource name, relative, private or global (rosgraph.names' rules)
_NAME = re.compile(r"^[~/]?([A-Za-z][\w]*)(/[A-Za-z][\w]*)*$")


class ParamError(ValueError):
    """A parameter with a bad value; ``str`` is ``~name: what is wrong``."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f"~{name}: {message}")
        self.name = name


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 60 else text[:60] + "..."


def number(
    get: Getter, name: str, default: float, *, minimum: float = 0.0, strict: bool = False
) -> float:
    """Return the parameter as a finite number >= minimum (> minimum when strict)."""
    v = get(name, default)
    if (
        isinstance(v, bool)
        or not isinstance(v, (int, float))
        or not math.isfinite(v)
        or (v <= minimum if strict else v < minimum)
    ):
        raise ParamError(
            name, f"must be a number {'>' if strict else '>='} {minimum:g}, got {_show(v)}"
        )
    return float(v)


def integer(get: Getter, name: str, default: int, *, minimum: int = 0) -> int:
    """Return the parameter as an integer >= minimum."""
    v = get(name, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise ParamError(name, f"must be an integer >= {minimum}, got {_show(v)}")
    return v


def flag(get: Getter, name: str, default: bool) -> bool:
    """Return the parameter as a boolean (true/false)."""
    v = get(name, default)
    if not isinstance(v, bool):
        raise ParamError(name, f"must be true or false, got {_show(v)}")
    return v


def text(get: Getter, name: str, default: str) -> str:
    """Return the parameter as a string."""
    v = get(name, default)
    if not isinstance(v, str):
        raise ParamError(name, f"must be a string, got {_show(v)}")
    return v


def graph_name(get: Getter, name: str, default: str) -> str:
    """Return the parameter as a legal ROS topic or service name."""
    v = text(get, name, default)
    if not _NAME.match(v):
        raise ParamError(name, f"must be a ROS name like 'baxter/command', got {_show(v)}")
    return v


def parse_sizes(value: Any) -> Sizes | None:
    """Take the ~sizes parameter (a dict, ``"mem=4096,ns=4096"``, or ``auto`` / empty for
    the machine's default); return Sizes (None: default). Raises ParamError naming the
    bad key."""
    if value in (None, "", "auto", {}):
        return None
    if isinstance(value, str):
        pairs = {}
        for part in value.split(","):
            key, sep, num = part.partition("=")
            if not sep:
                raise ParamError("sizes", f"expected key=value, got {_show(part)}")
            pairs[key.strip()] = num.strip()
        value = pairs
    if not isinstance(value, dict):
        raise ParamError("sizes", f"expected a dict or 'mem=N,ns=N', got {_show(value)}")
    # each field converts like its default: int sizes, float factors, str choices
    known = {f.name: type(f.default) for f in fields(Sizes)}
    out: dict[str, Any] = {}
    for key, num in value.items():
        if key not in known:
            raise ParamError(f"sizes.{key}", f"unknown size (known: {', '.join(known)})")
        if known[key] is str:
            out[key] = str(num)
            continue
        try:
            out[key] = known[key](num)
        except (TypeError, ValueError):
            raise ParamError(f"sizes.{key}", f"not a number: {_show(num)}") from None
        if out[key] <= 0:
            raise ParamError(f"sizes.{key}", f"must be > 0, got {_show(num)}")
    try:
        return Sizes(**out)
    except (TypeError, ValueError) as err:
        raise ParamError("sizes", str(err)) from None


def resolve_kb(value: str) -> Path:
    """Take the ~kb parameter (a path, or a bundled KB name); return the file's path
    (ParamError when there is no such file)."""
    p = Path(value)
    if p.suffix == ".kb" or p.exists():
        if not p.is_file():
            raise ParamError("kb", f"no such file {_show(value)}")
        return p
    try:
        bundled = kb_path(value)
    except FileNotFoundError as err:
        raise ParamError("kb", str(err)) from None
    if not bundled.is_file():
        names = ", ".join(sorted(q.stem for q in bundled.parent.glob("*.kb")))
        raise ParamError("kb", f"neither a .kb file nor a bundled KB ({names}): {_show(value)}")
    return bundled


def journal_path(get: Getter, node_name: str) -> Path | None:
    """Return where the journal goes: ``auto`` -> ROS_HOME/neuroceril/<node>.journal,
    ``off`` -> None (no journal), else the path; ParamError when it cannot be written."""
    if get("journal", "auto") is False:
        return None  # _journal:=off on the command line: YAML reads off as false
    v = text(get, "journal", "auto")
    if v == "off":
        return None
    path = default_path(node_name) if v in ("auto", "") else Path(v).expanduser()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ParamError("journal", f"cannot create {path.parent}: {err.strerror}") from None
    if (
        path.is_dir()
        or not os.access(path.parent, os.W_OK)
        or (path.exists() and not os.access(path, os.W_OK))
    ):
        raise ParamError("journal", f"cannot write {path}")
    return path


@dataclass(frozen=True)
class BridgeSettings:
    """The bridge's parameters, validated (ros/README.md has the table)."""

    kb_file: Path
    backend: str
    sizes: Sizes | None
    seed: int
    order: str
    window: int
    command_service: str
    state_service: str
    state_topic: str
    command_timeout: float
    command_retries: int
    retry_backoff: float
    retry_backoff_max: float
    master_check_period: float
    diagnostic_period: float
    journal: Path | None
    limits: Limits
    planner: str = "machine"
    max_replans: int = 8


def planner_choice(get: Getter, order: str) -> str:
    """Return the ~planner parameter: ``machine`` (the default) or ``python``. The
    machine plans from the explanation it builds itself, on the bridge's order (the
    paper accounting on the fixed order, or the interleaved order's own)."""
    v = get("planner", None)
    if v is None or v == "":
        return "machine"
    if v not in PLANNERS:
        raise ParamError("planner", f"unknown planner {_show(v)} ({', '.join(PLANNERS)})")
    return str(v)


def bridge_settings(get: Getter, node_name: str = "/neuroceril/bridge") -> BridgeSettings:
    """Take the parameter getter and the node's name (for the journal's default path);
    return the validated BridgeSettings (ParamError at the first bad parameter)."""
    backend = text(get, "backend", "emulated")
    if backend not in BACKENDS:
        raise ParamError("backend", f"unknown backend {_show(backend)} ({', '.join(BACKENDS)})")
    backoff = number(get, "retry_backoff", 0.5)
    backoff_max = number(get, "retry_backoff_max", 4.0)
    if backoff_max < backoff:
        raise ParamError(
            "retry_backoff_max", f"must be >= ~retry_backoff ({backoff:g}), got {backoff_max:g}"
        )
    order = text(get, "order", "fixed")
    if order not in ("fixed", "interleaved"):
        raise ParamError("order", f"unknown order {_show(order)} (fixed, interleaved)")
    defaults = Limits()
    limits = Limits(
        **{
            f.name: integer(get, f"max_{f.name}", getattr(defaults, f.name), minimum=1)
            for f in fields(Limits)
            if f.name != "quote"
        }
    )
    return BridgeSettings(
        kb_file=resolve_kb(text(get, "kb", "il")),
        backend=backend,
        sizes=parse_sizes(get("sizes", "auto")),
        seed=integer(get, "seed", 0),
        order=order,
        window=integer(get, "window", 6, minimum=1),
        command_service=graph_name(get, "command_service", "baxter/command"),
        state_service=graph_name(get, "state_service", "baxter/get_state"),
        state_topic=graph_name(get, "state_topic", "baxter/state"),
        command_timeout=number(get, "command_timeout", 5.0, strict=True),
        command_retries=integer(get, "command_retries", 4),
        retry_backoff=backoff,
        retry_backoff_max=backoff_max,
        master_check_period=number(get, "master_check_period", 0.5, strict=True),
        diagnostic_period=number(get, "diagnostic_period", 1.0, strict=True),
        journal=journal_path(get, node_name),
        limits=limits,
        planner=planner_choice(get, order),
        max_replans=integer(get, "max_replans", 8),
    )


@dataclass(frozen=True)
class SimSettings:
    """The simulator's parameters, validated."""

    world: str
    demo: str
    reject: tuple[str, ...]
    reply_delay: float
    delayed_replies: int
    master_check_period: float


def sim_settings(get: Getter) -> SimSettings:
    """Take the parameter getter; return the simulator's validated settings."""
    reject = get("reject", [])
    if not isinstance(reject, list) or not all(isinstance(r, str) for r in reject):
        raise ParamError(
            "reject", f"must be a list of primitive names or '#N', got {_show(reject)}"
        )
    for r in reject:
        if r not in PRIMITIVES and not re.fullmatch(r"#\d+", r):
            raise ParamError(
                "reject", f"{_show(r)} is neither a primitive ({', '.join(PRIMITIVES)}) nor '#N'"
            )
    world = text(get, "world", "auto")
    return SimSettings(
        world="" if world in ("auto", "none") else world,
        demo=text(get, "demo", ""),
        reject=tuple(reject),
        reply_delay=number(get, "reply_delay", 0.0),
        delayed_replies=integer(get, "delayed_replies", 0),
        master_check_period=number(get, "master_check_period", 0.5, strict=True),
    )
