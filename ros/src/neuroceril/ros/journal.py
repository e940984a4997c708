"""The bridge's journal: the demonstration it has acknowledged, on disk, so that a bridge
that is killed and started again carries on where it was (the client does not resend).
Imports no ROS module.

One file of JSON lines.  The first line is the demonstration's environment::

    {"kind": "environment", "demo": "remove_red_drive_1", "stream_id": "...", "objects": {...}}

then one line per acknowledged action, in order, and a last line when the
demonstration ended::

    {"kind": "action", "index": 0, "type": "move_arm_and_grasp", "args": [...],
     "changes": [["right_gripper", "gripping", "dock-body"]]}
    {"kind": "end"}

**Durability.**  A line is written and flushed to the disk (``fdatasync``) *before* the
bridge acknowledges the message, so whatever a client saw acknowledged is in the file.
A new environment replaces the file atomically (written beside it, then renamed).  A
bridge killed in the middle of writing leaves at most one torn last line, which was
never acknowledged: :meth:`Journal.load` stops there and says so.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from neuroceril.formats.demo import Action, Change, Value

__all__ = ["Journal", "Restored", "default_path"]


def default_path(node_name: str, ros_home: str | None = None) -> Path:
    """Take the node's name (``/neuroceril/bridge``) and ROS_HOME (default: the
    environment's, else ``~/.ros``); return ``ROS_HOME/neuroceril/<node>.journal``."""
    home = ros_home or os.environ.get("ROS_HOME") or os.path.join(os.path.expanduser("~"), ".ros")
    stem = node_name.strip("/").replace("/", ".") or "bridge"
    return Path(home) / "neuroceril" / f"{stem}.journal"


@dataclass
class Restored:
    """A journal read back: the demonstration, its objects, the acknowledged actions,
    whether it ended, and ``problem`` (why reading stopped early; None: it did not)."""

    demo: str
    stream_id: str
    objects: dict[str, dict[str, Value]]
    actions: list[Action] = field(default_factory=list)
    ended: bool = False
    problem: str | None = None


def _fsync_dir(path: Path) -> None:
    # the rename is durable only once the directory entry is
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Journal:
    """The journal file at ``path`` (see the module docstring)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def _write_line(self, record: dict[str, Any]) -> None:
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(record, separators=(",", ":")) + "\n")
            fh.flush()
            # the data, not the file's times: the part of fsync an append needs
            os.fdatasync(fh.fileno())

    def start(self, demo: str, stream_id: str, objects: dict[str, dict[str, Value]]) -> None:
        """Take a new demonstration's name, stream id and objects; replace the journal
        with it (atomically)."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(
                json.dumps(
                    {
                        "kind": "environment",
                        "demo": demo,
                        "stream_id": stream_id,
                        "objects": objects,
                    },
                    separators=(",", ":"),
                )
                + "\n"
            )
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)
        _fsync_dir(self.path.parent)

    def append(self, index: int, action: Action) -> None:
        """Take an action's index and the action; append it (durable on return)."""
        self._write_line(
            {
                "kind": "action",
                "index": index,
                "type": action.type,
                "args": list(action.args),
                "changes": [[c.obj, c.prop, c.value] for c in action.changes],
            }
        )

    def end(self) -> None:
        """Record that the demonstration ended."""
        self._write_line({"kind": "end"})

    def clear(self) -> None:
        """Remove the journal (nothing to resume)."""
        self.path.unlink(missing_ok=True)

    def set_aside(self, why: str) -> Path:
        """Rename an unusable journal to ``<name>.bad`` (kept for inspection); return the
        new path."""
        bad = self.path.with_name(self.path.name + ".bad")
        os.replace(self.path, bad)
        with open(bad, "a", encoding="utf-8") as fh:
            fh.write(json.dumps({"kind": "set_aside", "why": why}) + "\n")
        return bad

    def load(self) -> Restored | None:
        """Return the journal's demonstration (None: no journal, or an empty one).

        Raises ValueError when the first line is not a valid environment record."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        lines = text.split("\n")
        if not lines[0].strip():
            return None
        try:
            head = json.loads(lines[0])
            if head.get("kind") != "environment":
                raise ValueError("the first record is not an environment")
            objects = {
                str(o): {str(k): _value(v) for k, v in props.items()}
                for o, props in head["objects"].items()
            }
            out = Restored(str(head["demo"]), str(head.get("stream_id", "")), objects)
        except (ValueError, KeyError, TypeError, AttributeError) as err:
            raise ValueError(f"{self.path}:1: bad environment record ({err})") from None
        for n, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                if rec.get("kind") == "end":
                    out.ended = True
                    continue
                if rec.get("kind") != "action" or rec.get("index") != len(out.actions):
                    raise ValueError(f"expected action {len(out.actions)}")
                out.actions.append(
                    Action(
                        str(rec["type"]),
                        tuple(_value(a) for a in rec["args"]),
                        [Change(str(o), str(p), _value(v)) for o, p, v in rec["changes"]],
                    )
                )
            except (ValueError, KeyError, TypeError, AttributeError) as err:
                torn = n == len(lines)  # the last line, without its newline
                what = "a torn last line (never acknowledged)" if torn else f"a bad record ({err})"
                out.problem = f"{self.path}:{n}: {what}; resumed from the records before it"
                break
        return out


def _value(v: Any) -> Value:
    if isinstance(v, bool) or not isinstance(v, (str, int, float)):
        raise ValueError(f"bad value {v!r}")
    return v
