"""The documentation's commands, run, and what they print compared with what the pages
show, so the docs cannot rot.

The convention (docs/development.md): a fenced block whose language is ``console`` is a
transcript. A line starting with ``$ `` is a command (a line ending in ``\\`` goes on on
the next); the lines after it, up to the next command, are what it prints, standard
output and error together. A line that is only ``...`` stands for any number of lines
(none included); ``...`` inside a line stands for any text in it. Trailing spaces and
trailing blank lines do not count. Every command must exit with status 0 (a page that
shows a failure writes ``cmd; echo "exit status $?"``). Blocks in other languages
(``bash``, ``python``) are shown, not run.

Each block runs in a fresh folder that links every top-level entry of the repository
(so ``demos/...`` and ``docs/examples/...`` resolve and files the commands write stay in
the folder), with ``neuroceril`` and ``python3`` meaning this interpreter on the source
under ``python/``, progress bars off (``TQDM_DISABLE``; the lines of a bar drawn anyway
do not count), unbuffered output (so stdout and stderr keep their order) and, for ROS,
a master on a free port. Blocks that need ROS skip where ROS or the catkin workspace is
missing.
"""

from __future__ import annotations

import difflib
import os
import re
import shutil
import socket
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"
ROS_SETUP = REPO / "build" / "ros" / "ws" / "devel" / "setup.bash"
# the pages whose console blocks run: every page of the site, and the README
PAGES = sorted(p for p in DOCS.rglob("*.md")) + [REPO / "README.md"]
TIMEOUT = 300  # seconds a command may take (the battery takes about 15)
_FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})[ \t]*(?P<info>[^`\s]*)")
_ROS = re.compile(r"\b(roslaunch|rosrun|rostopic|roscore|rosservice)\b|build/ros/")
# a tqdm bar: "battery (emulated):  45%|████▌     | 10/22 [00:03<00:04,  2.47task/s]"
_PROGRESS_BAR = re.compile(r".*\d+%\|.*\| *[\d.]+[kMG]?/[\d.?]+[kMG]? \[")
_ESCAPES = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)")


@dataclass
class Command:
    """One ``$`` command of a console block: its line in the page, its text (continuation
    lines joined) and the lines it is expected to print."""

    line: int
    text: str
    expected: list[str] = field(default_factory=list)


@dataclass
class Block:
    """A console block: the page, the line of its opening fence, its commands."""

    path: Path
    line: int
    commands: list[Command]

    @property
    def id(self) -> str:
        return f"{self.path.relative_to(REPO)}:{self.line}"

    @property
    def needs_ros(self) -> bool:
        return any(_ROS.search(c.text) for c in self.commands)


def parse_console_blocks(text: str, path: Path) -> list[Block]:
    """Take a markdown page's text and its path; return its console blocks in order.
    Raises ValueError naming ``file:line`` for a console block that prints before its
    first command, has no command, or is not closed."""
    lines = text.splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, info = m["indent"], m["fence"], m["info"]
        start = i
        body: list[tuple[int, str]] = []
        i += 1
        while i < len(lines):
            stripped = lines[i].strip()
            if stripped.startswith(fence[0] * len(fence)) and stripped.strip(fence[0]) == "":
                break
            raw = lines[i]
            body.append((i + 1, raw[len(indent) :] if raw.startswith(indent) else raw.lstrip()))
            i += 1
        else:
            raise ValueError(f"{path}:{start + 1}: code block never closed")
        i += 1
        if info != "console":
            continue
        commands: list[Command] = []
        pending: Command | None = None  # a command whose text goes on (trailing \)
        for n, line in body:
            if pending is not None:
                pending.text += "\n" + line
                if not line.endswith("\\"):
                    pending = None
            elif line.startswith("$ "):
                commands.append(Command(n, line[2:]))
                if line.endswith("\\"):
                    pending = commands[-1]
            elif not commands:
                if line.strip():
                    raise ValueError(f"{path}:{n}: console block prints before its first $")
            else:
                commands[-1].expected.append(line)
        if not commands:
            raise ValueError(f"{path}:{start + 1}: console block without a $ command")
        blocks.append(Block(path, start + 1, commands))
    return blocks


def _trim(lines: list[str]) -> list[str]:
    out = [ln.rstrip() for ln in lines]
    while out and not out[-1]:
        out.pop()
    return out


def _line_pattern(expected: str) -> re.Pattern[str]:
    return re.compile(".*".join(re.escape(part) for part in expected.split("...")))


def output_matches(expected: list[str], actual: list[str]) -> bool:
    """Take the expected lines (with ``...`` elisions) and the printed lines; return
    whether the printed lines are exactly what is expected (see the module docstring)."""
    exp, act = _trim(expected), _trim(actual)
    patterns = [None if e.strip() == "..." else _line_pattern(e) for e in exp]
    memo: dict[tuple[int, int], bool] = {}

    def fits(i: int, j: int) -> bool:
        # expected lines from i on against printed lines from j on
        if (i, j) in memo:
            return memo[i, j]
        if i == len(exp):
            ok = j == len(act)
        elif patterns[i] is None:  # `...`: skip no line, or one more
            ok = fits(i + 1, j) or (j < len(act) and fits(i, j + 1))
        else:
            ok = j < len(act) and bool(patterns[i].fullmatch(act[j])) and fits(i + 1, j + 1)
        memo[i, j] = ok
        return ok

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 4 * (len(exp) + len(act)) + 100))
    return fits(0, 0)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def _sandbox(folder: Path) -> None:
    """Link every top-level entry of the repository into folder (not .git, out, site)."""
    for entry in REPO.iterdir():
        if entry.name not in {".git", "out", "site"}:
            (folder / entry.name).symlink_to(entry)


def _environment(folder: Path, ros: bool) -> dict[str, str]:
    env = dict(os.environ)
    if not ros:  # the source under test; the ROS nodes run their interpreter's copy
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(REPO / "python"), env.get("PYTHONPATH", "")) if p
        )
    env.update(
        PY=sys.executable,
        PYTHONUNBUFFERED="1",
        TQDM_DISABLE="1",
        MPLBACKEND="Agg",
        OMP_NUM_THREADS="1",
        ROS_MASTER_URI=f"http://localhost:{_free_port()}",
        ROS_HOSTNAME="localhost",
        ROS_HOME=str(folder / ".ros"),
        ROS_LOG_DIR=str(folder / ".ros" / "log"),
    )
    return env


# `neuroceril` and `python3` as a page means them: this interpreter, the source under test
_PREAMBLE = 'neuroceril() { "$PY" -m neuroceril "$@"; }\npython3() { "$PY" "$@"; }\n'


def run_command(command: Command, folder: Path, env: dict[str, str]) -> tuple[int, list[str]]:
    """Run a command with bash in folder; return its exit status and printed lines."""
    try:
        out = subprocess.run(
            ["bash", "-c", _PREAMBLE + command.text],
            cwd=folder,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            timeout=TIMEOUT,
        )
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"{command.text!r} did not finish within {TIMEOUT} s:\n{exc.output!r}")
    text = _ESCAPES.sub("", out.stdout.decode("utf-8", "replace"))
    # a line rewritten in place (\r) shows as its last state; progress bars go
    lines = [ln.rsplit("\r", 1)[-1] for ln in text.removesuffix("\n").split("\n")]
    return out.returncode, [ln for ln in lines if not _PROGRESS_BAR.match(ln)]


def _blocks() -> list[Block]:
    return [b for page in PAGES for b in parse_console_blocks(page.read_text("utf-8"), page)]


BLOCKS = _blocks()


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_console_block_prints_what_the_page_shows(block: Block, tmp_path: Path) -> None:
    if block.needs_ros:
        if shutil.which("roslaunch") is None or shutil.which("roscore") is None:
            pytest.skip("ROS 1 is not installed (scripts/install.sh installs it)")
        if not ROS_SETUP.is_file():
            pytest.skip(f"the catkin workspace is not built ({ROS_SETUP.relative_to(REPO)})")
    _sandbox(tmp_path)
    env = _environment(tmp_path, block.needs_ros)
    for command in block.commands:
        status, printed = run_command(command, tmp_path, env)
        where = f"{block.path.relative_to(REPO)}:{command.line}: $ {command.text}"
        shown = "\n".join(printed)
        assert status == 0, f"{where}\nexit status {status}:\n{shown}"
        if not output_matches(command.expected, printed):
            diff = "\n".join(
                difflib.unified_diff(
                    _trim(command.expected), _trim(printed), "the page", "printed", lineterm=""
                )
            )
            pytest.fail(f"{where}\nprinted something else than the page shows:\n{diff}")


# ------------------------------------------------------------------ the matcher itself


def test_matcher_takes_exact_output_and_catches_a_wrong_line() -> None:
    printed = ["open_dock_drawer(dock-body)", "  release(right_gripper)"]
    assert output_matches(list(printed), printed)
    assert not output_matches(["open_dock_drawer(dock-bodyy)", "  release(right_gripper)"], printed)
    assert not output_matches(["open_dock_drawer(dock-body)", "release(right_gripper)"], printed)


def test_matcher_catches_a_missing_or_an_extra_line() -> None:
    printed = ["a", "b", "c"]
    assert not output_matches(["a", "b"], printed)
    assert not output_matches(["a", "b", "c", "d"], printed)
    assert not output_matches([], printed)
    assert output_matches(["a", "b", "c", "", ""], printed + [""])  # trailing blanks


def test_matcher_ellipsis_lines_and_ellipsis_in_a_line() -> None:
    printed = ["# Table 1", "x", "y", "Wall time: 5.6 s.", "wrote out/"]
    assert output_matches(["# Table 1", "...", "Wall time: ... s.", "wrote out/"], printed)
    assert output_matches(["...", "wrote out/"], printed)
    assert output_matches(["# Table 1", "x", "...", "y", "...", "wrote out/"], printed)
    assert not output_matches(["# Table 1", "...", "Wall time: ... min.", "wrote out/"], printed)
    assert not output_matches(["...", "y", "x", "..."], printed)  # order counts
    assert output_matches(["...", "..."], [])
    assert not output_matches(["a...c"], ["a.c.", "x"])


def test_parser_reads_commands_continuations_and_expected_lines(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    text = (
        "text\n```bash\n$ not run\n```\n"
        "```console\n$ echo a \\\n  b\na b\n$ true\n```\n"
        "!!! note\n    ```console\n    $ echo x\n    x\n    ```\n"
    )
    blocks = parse_console_blocks(text, page)
    assert [(b.line, [(c.line, c.text, c.expected) for c in b.commands]) for b in blocks] == [
        (5, [(6, "echo a \\\n  b", ["a b"]), (9, "true", [])]),
        (12, [(13, "echo x", ["x"])]),
    ]
    with pytest.raises(ValueError, match=r"p\.md:2: console block prints before its first"):
        parse_console_blocks("```console\noutput\n$ cmd\n```\n", page)
    with pytest.raises(ValueError, match=r"p\.md:1: code block never closed"):
        parse_console_blocks("```console\n$ cmd\n", page)


def test_a_wrong_expected_line_fails_the_block(tmp_path: Path) -> None:
    # the whole path: a page whose transcript is wrong must fail its test
    (blk,) = parse_console_blocks("```console\n$ echo actual\nexpected\n```\n", tmp_path / "p.md")
    status, printed = run_command(blk.commands[0], tmp_path, _environment(tmp_path, False))
    assert status == 0 and printed == ["actual"]
    assert not output_matches(blk.commands[0].expected, printed)


def _sections(text: str) -> list[tuple[str, int]]:
    """Take a page's text; return its ``## `` headings outside code blocks, with lines."""
    heads, fence = [], ""
    for n, line in enumerate(text.splitlines(), 1):
        m = _FENCE.match(line)
        if m and (not fence or m["fence"].startswith(fence)):
            fence = "" if fence else m["fence"]
        elif not fence and line.startswith("## "):
            heads.append((line[3:].strip(), n))
    return heads


def test_the_tutorial_shows_a_command_for_every_task() -> None:
    # every section of the tour has a transcript that runs, so none is prose only
    path = DOCS / "tutorial.md"
    text = path.read_text("utf-8")
    heads = _sections(text)
    assert len(heads) >= 6
    lines = [b.line for b in parse_console_blocks(text, path)]
    ends = [n for _, n in heads[1:]] + [len(text.splitlines()) + 1]
    for (title, start), end in zip(heads, ends):
        assert any(start < n < end for n in lines), f"no console block under '## {title}'"
    readme = parse_console_blocks((REPO / "README.md").read_text("utf-8"), REPO / "README.md")
    assert sum(len(b.commands) for b in readme) >= 6
