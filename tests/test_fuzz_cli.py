"""Property-based tests of every command's arguments (issue 39): a generated argument
vector ends in a result or in a named error with exit status 2 -- a message naming the
option, or the place (file:line:col), and never a traceback.

The commands run in this process (``neuroceril.cli.main``), so that an exception that
escapes is a failure hypothesis shrinks to its smallest argument vector. `run`, `repl`,
`import` and `baseline` run for real, on inputs that finish within their step limits;
the long commands (`explain`, `battery`, `sweep`, `engine-demo`) stop where their work
would begin, and what reached that point is checked against what the engine and the
machine accept. Seeded and bounded by the profiles in conftest.py.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import json
import re
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

hypothesis = pytest.importorskip("hypothesis")
pytest.importorskip("neuroceril_cpp")

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from neuroceril.cli import main  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402

# Runs that execute cost more than argument checks: a third of the profile's examples.
RUNS = settings(max_examples=max(10, settings().max_examples // 3))

WORK = Path(tempfile.mkdtemp(prefix="neuroceril-fuzz-"))
atexit.register(shutil.rmtree, WORK, ignore_errors=True)
A_FILE = WORK / "a_file"  # a file in the way of a folder; never an output
A_FILE.write_text("x")
(WORK / "existing.txt").write_text("x")
PROGRAMS = {
    "ok": "(print 'a)\n",
    "read": "(print (read))\n",
    "uncaught": "(print (frob 'x))\n",
    "rule": "(print (car 'a))\n",
    "syntax": "(print 'a))\n",
    "deep": "(print " + "(car " * 300 + "'(a)" + ")" * 300 + ")\n",
    "overflow": "(defun f (x) (cons x (f x)))\n(f 'a)\n",
}
for _name, _text in PROGRAMS.items():
    (WORK / f"{_name}.lisp").write_text(_text)
TRANSCRIPT = WORK / "t.json"
TRANSCRIPT.write_text(
    json.dumps(
        {
            "name": "demo_small",
            "kind": "demo",
            "steps": [
                {
                    "state": {"box": "Block", "gripping": ["nothing", "nothing"]},
                    "action": "move arm and grasp",
                    "args": [1.0, "box"],
                },
                {
                    "state": {"box": "Block", "gripping": ["box", "nothing"]},
                    "action": "release",
                    "args": [1.0],
                },
            ],
        }
    )
)

# Values an option may be given: in range, out of it, not numbers at all.
NUMBERS = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, -1, 2**24, 2**24 + 1, 2**31, 2**63 - 1, 2**63, 2**64 - 1, 2**64]),
).map(str)
JUNK = st.one_of(
    st.sampled_from(["", " ", "1.5", "1e3", "nan", "inf", "-", "0x10", "4k", "1,2", "é", "--x"]),
    st.text(max_size=6),
)
PATHS = st.sampled_from(
    [
        str(WORK / "out.txt"),
        str(WORK / "missing" / "out.txt"),
        str(A_FILE / "out.txt"),
        str(WORK),
        str(WORK / "existing.txt"),
    ]
)
SMALL_UNITS = st.sampled_from(["1", "64", "256", "257", "300", "512", "1024", "4096", "65536"])


@contextlib.contextmanager
def captured(stdin: str = "") -> Iterator[tuple[io.StringIO, io.StringIO]]:
    """Capture stdout and stderr, and give the command `stdin` as a pipe."""
    out, err = io.StringIO(), io.StringIO()
    saved = sys.stdin
    sys.stdin = io.StringIO(stdin)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            yield out, err
    finally:
        sys.stdin = saved


class Reached(Exception):
    """A long command got past every check of its arguments to where its work begins."""

    def __init__(self, **values: Any) -> None:
        super().__init__(values)
        self.values = values


def run_cli(argv: list[str], stdin: str = "") -> tuple[int, str, str]:
    """Run the command line in this process; return (exit status, stdout, stderr). Any
    exception but SystemExit and Reached escapes: a traceback the user would have seen."""
    with captured(stdin) as (out, err):
        try:
            status = main(argv)
        except SystemExit as exc:  # argparse: 2 for a bad argument, 0 for --help
            status = exc.code if isinstance(exc.code, int) else 1
    return status, out.getvalue(), err.getvalue()


def check_named(status: int, err: str, argv: list[str]) -> None:
    """A refusal (exit 2) says why, naming an option or a place, with no traceback."""
    assert "Traceback" not in err
    if status == 2:
        assert err.strip(), argv
        named = (
            "error: argument " in err  # argparse names the option
            or "error: unrecognized arguments" in err
            or "error: the following arguments are required" in err
            or re.search(r"^neuroceril \S+: (-o|--[a-z0-9-]+)[ :]", err, re.M)  # an option
            or re.search(r"^\S+:\d+:\d+: ", err, re.M)  # file:line:col
            or re.search(r"^neuroceril \S+: .*: no such file", err, re.M)
            or "is too small for" in err  # --mem/--ns, naming the least that builds
        )
        assert named, (argv, err)


def last(argv: list[str], option: str) -> str | None:
    """The value `option` has in `argv`: its last occurrence's, as argparse takes it."""
    at = [i for i, a in enumerate(argv[:-1]) if a == option]
    return argv[at[-1] + 1] if at else None


def options(pairs: dict[str, Any]) -> st.SearchStrategy[list[str]]:
    """Argument vectors of some of `pairs` (option -> strategy of values, or None for a
    flag), in any order."""
    items = list(pairs.items())

    def flat(chosen: list[tuple[str, Any]]) -> list[str]:
        argv: list[str] = []
        for opt, value in chosen:
            argv += [opt] if value is None else [opt, value]
        return argv

    one = st.sampled_from(items).flatmap(
        lambda kv: st.just((kv[0], None)) if kv[1] is None else kv[1].map(lambda v: (kv[0], v))
    )
    return st.lists(one, max_size=4).map(flat)


# -- run: executes (emulated unless sizes are given small) --------------------------------
@RUNS
@given(
    st.sampled_from(sorted(PROGRAMS)),
    options(
        {
            "--seed": st.one_of(NUMBERS, JUNK),
            "--mem": st.one_of(SMALL_UNITS, st.sampled_from(["0", "-3", str(2**24 + 1)]), JUNK),
            "--ns": st.one_of(SMALL_UNITS, st.sampled_from(["0", str(2**31)]), JUNK),
            "--max-steps": st.one_of(
                st.integers(min_value=-5, max_value=200_000).map(str), NUMBERS, JUNK
            ),
            "--backend": st.sampled_from(["emulated", "emulated", "neural", "check", "bogus"]),
            "--layout": st.sampled_from(["unified", "separated", "x"]),
            "--input": st.sampled_from([str(WORK / "deep.lisp"), str(WORK / "none.lisp")]),
            "--stats-json": PATHS,
            "--repl": None,
        }
    ),
)
def test_run_arguments_give_a_result_or_a_named_error(program: str, argv: list[str]) -> None:
    full = ["run", str(WORK / f"{program}.lisp"), *argv]
    status, out, err = run_cli(full)
    assert status in (0, 1, 2, 3), (full, status, err)
    check_named(status, err, full)
    stats = last(argv, "--stats-json")
    if status == 0 and stats is not None:
        assert json.loads(Path(stats).read_text())["reason"] in ("halted", "input_exhausted")


# -- repl: executes piped input ------------------------------------------------------------
LINES = st.lists(
    st.one_of(
        st.sampled_from(
            [
                "(defun f (x) (list x x))",
                "(f 'a)",
                "(frob)",
                "(print 'b",
                ")",
                "'" * 300 + "x",
                "(car '(a b))",
                "; a comment",
                "",
                "(halt)",
            ]
        ),
        st.text(alphabet="()'\"; ab\\#", max_size=12),
    ),
    max_size=6,
)


@RUNS
@given(
    LINES,
    options(
        {
            "--seed": st.one_of(NUMBERS, JUNK),
            "--max-steps": st.one_of(
                st.integers(min_value=-2, max_value=400_000).map(str), NUMBERS
            ),
            "--mem": st.one_of(SMALL_UNITS, JUNK),
            "--backend": st.sampled_from(["emulated", "emulated", "emulated", "neural"]),
        }
    ),
)
def test_repl_sessions_report_each_failure_at_its_form(lines: list[str], argv: list[str]) -> None:
    full = ["repl", *argv]
    status, out, err = run_cli(full, "\n".join(lines) + "\n")
    assert status in (0, 1, 2, 3), (full, status, err)
    check_named(status, err, full)
    if "usage:" not in err and not err.startswith("neuroceril repl:"):
        # every message of a session names its place in the input
        for line in err.splitlines():
            assert re.match(r"<repl>:\d+:\d+: ", line), (lines, err)
        assert (status == 0) == (err == "")


# -- import: executes on a small transcript ------------------------------------------------
@RUNS
@given(
    st.sampled_from([str(TRANSCRIPT), str(WORK / "none.json"), str(A_FILE)]),
    st.one_of(PATHS, st.just(str(WORK / "fuzz.demo"))),
    options(
        {
            "--name": st.one_of(JUNK, st.sampled_from(["ok_name", "demo_x", "a b", "NIL"])),
            "--no-serialize": None,
        }
    ),
)
def test_import_arguments_write_a_loadable_demo_or_say_why_not(
    transcript: str, output: str, argv: list[str]
) -> None:
    full = ["import", transcript, "-o", output, *argv]
    status, out, err = run_cli(full)
    assert status in (0, 2), (full, status, err)
    check_named(status, err, full)
    if status == 0:
        demo = load_demo(output)  # what it wrote loads
        assert out == f"wrote {output}: {len(demo.actions)} actions, {len(demo.objects)} objects\n"


# -- baseline: executes on small demonstrations --------------------------------------------
@RUNS
@given(
    st.sampled_from(["remove_red_drive_1", "remove_red_drive_2", "no_such_demo", str(A_FILE)]),
    options(
        {
            "--kb": st.sampled_from(["il", "no_such_kb", str(A_FILE)]),
            "--all": None,
            "--max-covers": st.one_of(NUMBERS, JUNK),
            "--order": st.sampled_from(["fixed", "interleaved", "sideways"]),
            "--window": st.one_of(st.integers(min_value=-2, max_value=12).map(str), NUMBERS),
        }
    ),
)
def test_baseline_arguments_give_covers_or_a_named_error(demo: str, argv: list[str]) -> None:
    full = ["baseline", demo, *argv]
    status, out, err = run_cli(full)
    assert status in (0, 1, 2), (full, status, err)
    check_named(status, err, full)
    if status == 0:
        assert re.match(r"# \S+: \d+ actions; ", out), out[:200]
        shown = out.count("\n## ")
        limit = int(last(argv, "--max-covers") or 10)
        assert 1 <= shown <= limit


# -- the long commands: checked up to where their work begins -----------------------------
def _reached_explain(demo: Any, kb: Any, **kw: Any) -> Any:
    raise Reached(**kw)


def _reached_battery(**kw: Any) -> Any:
    raise Reached(**kw)


def _reached_sweep(demos: Any, factors: Any, seeds: Any, **kw: Any) -> Any:
    raise Reached(demos=demos, factors=factors, seeds=seeds, **kw)


def _reached_engine_demo(seed: int) -> None:
    raise Reached(seed=seed)


def _engine_takes(seed: int) -> None:
    """The engine accepts the seed (a TypeError here would have been a traceback)."""
    import neuroceril_cpp as nc

    nc.Network(seed=seed)


def run_long(argv: list[str]) -> tuple[int, str, dict[str, Any] | None]:
    """Run a long command with its work replaced by Reached; return (status or -1 if the
    work was reached, stderr, the values its work was given)."""
    import neuroceril.experiments.battery as battery
    import neuroceril.experiments.engine_demo as engine_demo
    import neuroceril.experiments.sweep as sweep
    import neuroceril.inference.infer as infer

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(infer, "explain", _reached_explain)
        mp.setattr(battery, "run_battery", _reached_battery)
        mp.setattr(sweep, "run_sweep", _reached_sweep)
        mp.setattr(engine_demo, "main", _reached_engine_demo)
        try:
            status, _, err = run_cli(argv)
        except Reached as got:
            return -1, "", got.values
    return status, err, None


WORKERS = {
    "--workers": st.one_of(st.integers(min_value=-1, max_value=300).map(str), NUMBERS, JUNK),
    "--cluster-timeout": st.one_of(
        st.sampled_from(["0", "-1", "0.5", "5", "3600", "3601", "nan", "inf"]), JUNK
    ),
    "--no-progress": None,
}


@given(
    st.sampled_from(["explain", "battery", "sweep", "engine-demo"]),
    st.data(),
)
def test_long_commands_refuse_bad_arguments_before_their_work(command: str, data: Any) -> None:
    common = {"--seed": st.one_of(NUMBERS, JUNK)}
    pairs: dict[str, Any] = {
        "explain": {
            **common,
            "--backend": st.sampled_from(["neural", "emulated", "check", "x"]),
            "--kb": st.sampled_from(["il", "nope", str(A_FILE)]),
            "--format": st.sampled_from(["text", "json", "xml"]),
            "--picture": PATHS,
            "--order": st.sampled_from(["fixed", "interleaved", "x"]),
            "--window": st.one_of(NUMBERS, JUNK),
            "--accounting": st.sampled_from(["paper", "lean", "both"]),
            "--layout": st.sampled_from(["unified", "separated", "x"]),
        },
        "battery": {
            **common,
            **WORKERS,
            "--out": PATHS,
            "--figure8-demo": st.sampled_from(["il", "remove_red_drive_1", "nope"]),
            "--accounting": st.sampled_from(["paper", "lean", "both", "x"]),
        },
        "sweep": {
            **WORKERS,
            "--seeds": st.one_of(NUMBERS, JUNK, st.sampled_from(["0,1", "1,-1", ","])),
            "--factors": st.one_of(
                JUNK, st.sampled_from(["0.5,1", "0", "-1", "nan", "inf", "1e400", "1,,2"])
            ),
            "--demos": st.sampled_from(["il", "nope"]),
            "--out": PATHS,
            "--codes": st.sampled_from(["orthogonal", "random", "x"]),
        },
        "engine-demo": common,
    }[command]
    positional = ["remove_red_drive_1"] if command == "explain" else []
    argv = [command, *positional, *data.draw(options(pairs))]
    status, err, reached = run_long(argv)
    if reached is None:
        assert status == 2, (argv, status, err)
        check_named(status, err, argv)
        return
    # What got through is what the work accepts.
    if "seed" in reached:
        _engine_takes(reached["seed"])
    for seed in reached.get("seeds", []):
        _engine_takes(seed)
    if "window" in reached:
        assert isinstance(reached["window"], int) and 1 <= reached["window"] <= 10**6
    if "workers" in reached:
        assert 1 <= reached["workers"] <= 256
    for f in reached.get("factors", None) or []:
        assert 0 < f < float("inf")
    out = reached.get("out")
    if out is not None:
        assert Path(out).is_dir()
