"""Bad command-line input gets a named error and exit status 2, never a traceback (issue 39).

Each test runs the command line as a subprocess (``python -m neuroceril``, the package
from the source tree), so that what a user sees -- the exit status and stderr, and that
there is no traceback -- is what is checked.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.reader import MAX_DEPTH  # noqa: E402
from neuroceril.robot.importer import TranscriptError, json_positions, load_transcript  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
MAX_SEED = 2**64 - 1


def cli(*args: str, stdin: str | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``python -m neuroceril ARGS`` on the source tree; return the finished process."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "python"), env.get("PYTHONPATH", "")])
    return subprocess.run(
        [sys.executable, "-m", "neuroceril", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=REPO,
    )


def refused(res: subprocess.CompletedProcess, *fragments: str) -> str:
    """Assert that the run ended with exit status 2, a message holding every fragment
    and no traceback; return stderr."""
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    for f in fragments:
        assert f in res.stderr, (f, res.stderr[-2000:])
    return res.stderr


@pytest.fixture
def program(tmp_path: Path) -> str:
    """A small LISP program that prints `a`."""
    path = tmp_path / "prog.lisp"
    path.write_text("(print 'a)\n")
    return str(path)


# -- import: names that are not symbols, objects no action names -----------------------
def _state(left: str = "nothing") -> dict[str, Any]:
    return {"table": "Block", "box": "Block", "sw": "DockSwitch", "gripping": [left, "nothing"]}


SMALL: dict[str, Any] = {
    "name": "demo_small",
    "kind": "demo",
    "steps": [
        {"state": _state(), "action": "move arm and grasp", "args": [1.0, "box"]},
        {"state": _state(left="box"), "action": "release", "args": [1.0]},
        {"state": _state(), "action": "press dock toggle", "args": [2.0, "sw", 1.0]},
    ],
}
NOT_SYMBOLS = ["a b", "123", "1.5", "x(y", "café", "", ";", "#", '"', "'", "none", "true"]


def _write(tmp_path: Path, data: dict[str, Any], name: str = "t.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data, indent=2))
    return path


def _placed(path: Path, where: str) -> str:
    """``file:line:col: where`` of a JSON path in the transcript file."""
    line, col = json_positions(path.read_text())[where]
    return f"{path}:{line}:{col}: {where}: "


def _rename_box(data: dict[str, Any], new: str) -> None:
    for step in data["steps"]:
        step["state"][new] = step["state"].pop("box")
        step["state"]["gripping"] = [new if g == "box" else g for g in step["state"]["gripping"]]
    data["steps"][0]["args"][1] = new


@pytest.mark.parametrize("bad", NOT_SYMBOLS)
def test_import_refuses_an_object_id_that_is_no_symbol_at_its_place(tmp_path, bad) -> None:
    data = copy.deepcopy(SMALL)
    _rename_box(data, bad)
    path = _write(tmp_path, data)
    out = tmp_path / "x.demo"
    err = refused(cli("import", str(path), "-o", str(out)), _placed(path, "steps[0].args[1]"))
    assert f"object id {bad!r}" in err
    assert not out.exists()


@pytest.mark.parametrize("bad", ["my type", "2", "x)", "ünï", "", "none"])
def test_import_refuses_a_type_that_is_no_symbol_at_its_place(tmp_path, bad) -> None:
    data = copy.deepcopy(SMALL)
    for step in data["steps"]:
        step["state"]["box"] = bad
    path = _write(tmp_path, data)
    err = refused(
        cli("import", str(path), "-o", str(tmp_path / "x.demo")),
        _placed(path, "steps[0].state.box"),
    )
    assert f"type {bad!r}" in err


def test_import_refuses_a_changed_type_that_is_no_symbol_where_it_changes(tmp_path) -> None:
    data = copy.deepcopy(SMALL)
    data["steps"][2]["state"]["box"] = "broken box"
    path = _write(tmp_path, data)
    refused(
        cli("import", str(path), "-o", str(tmp_path / "x.demo")),
        _placed(path, "steps[2].state.box"),
        "type 'broken box' is not a symbol",
    )


def test_import_refuses_demo_names_that_are_no_symbols(tmp_path) -> None:
    path = _write(tmp_path, SMALL)
    res = cli("import", str(path), "-o", str(tmp_path / "x.demo"), "--name", "my demo")
    refused(res, "argument --name: demo name 'my demo' is not a symbol")
    data = dict(SMALL, name="demo_")  # nothing left once the prefix is cut
    path = _write(tmp_path, data)
    refused(cli("import", str(path), "-o", str(tmp_path / "x.demo")), _placed(path, "name"))
    # a name taken from the file name says so, and --name gets past it
    data = {k: v for k, v in SMALL.items() if k != "name"}
    path = _write(tmp_path, data, "my demo.json")
    refused(cli("import", str(path), "-o", str(tmp_path / "x.demo")), "(from the file name)")
    res = cli("import", str(path), "-o", str(tmp_path / "x.demo"), "--name", "mine")
    assert res.returncode == 0, res.stderr
    assert load_demo(tmp_path / "x.demo").name == "mine"


def test_import_lists_an_object_that_only_a_change_names_so_the_demo_loads(tmp_path) -> None:
    data = copy.deepcopy(SMALL)
    for step in data["steps"][1:]:  # the table turns to rubble; no action names it
        step["state"]["table"] = "Rubble"
    path = _write(tmp_path, data)
    out = tmp_path / "x.demo"
    res = cli("import", str(path), "-o", str(out))
    assert res.returncode == 0, res.stderr
    demo = load_demo(out)  # before the fix: unknown object 'table'
    assert demo.objects["table"] == {"identity": "Block"}
    assert ("table", "identity", "Rubble") in demo.actions[0].changes
    assert demo == load_transcript(path)
    res = cli("baseline", str(out))
    assert res.returncode == 0 and res.stdout.startswith("# small: 3 actions"), res.stderr


def test_import_never_writes_a_demo_the_demo_reader_refuses(tmp_path, monkeypatch) -> None:
    """Whatever the demo reader comes to refuse, the importer refuses it first, at the
    step the refused action came from (here after serialising reordered the actions)."""
    import neuroceril.robot.importer as importer
    from neuroceril.formats.errors import FormatError

    real = importer.parse_demo

    def stricter(text: str, filename: str = "<string>") -> Any:
        demo = real(text, filename)
        for i, a in enumerate(demo.actions):
            if a.type == "press_dock_toggle":
                raise FormatError("toggles are refused", filename, 9, 1, f"actions[{i}].action")
        return demo

    monkeypatch.setattr(importer, "parse_demo", stricter)
    data = copy.deepcopy(SMALL)
    data["steps"].insert(0, data["steps"].pop())  # the toggle first: steps[0]
    path = _write(tmp_path, data)
    with pytest.raises(TranscriptError) as info:
        load_transcript(path)
    assert str(info.value).startswith(_placed(path, "steps[0]"))
    assert "would not load: actions[0].action: toggles are refused" in str(info.value)


# -- seeds, memory sizes and the step limit ----------------------------------------------
def _command(name: str, program: str) -> list[str]:
    return {
        "run": ["run", program],
        "repl": ["repl"],
        "explain": ["explain", "remove_red_drive_1"],
        "battery": ["battery", "--no-progress"],
        "engine-demo": ["engine-demo"],
    }[name]


@pytest.mark.parametrize("value", ["-1", str(MAX_SEED + 1)])
@pytest.mark.parametrize("command", ["run", "repl", "explain", "battery", "engine-demo"])
def test_a_seed_out_of_the_engines_range_is_an_argument_error(program, command, value) -> None:
    res = cli(*_command(command, program), "--seed", value, stdin="")
    refused(res, "argument --seed:", f"must be 0 to {MAX_SEED}, not {value}")


def test_sweep_seeds_are_checked_like_seeds() -> None:
    res = cli("sweep", "--seeds", f"0,{MAX_SEED + 1}", "--demos", "il")
    refused(res, "argument --seeds:", f"must be 0 to {MAX_SEED}")
    refused(cli("sweep", "--seeds", ","), "argument --seeds:")


def test_the_seed_range_is_the_engines() -> None:
    import neuroceril_cpp as nc

    nc.Network(seed=MAX_SEED)  # the largest seed the command line takes, the engine takes
    with pytest.raises(TypeError):
        nc.Network(seed=MAX_SEED + 1)
    with pytest.raises(TypeError):
        nc.Network(seed=-1)


def test_the_largest_seed_runs(program) -> None:
    res = cli("run", program, "--seed", str(MAX_SEED), "--backend", "neural")
    assert res.returncode == 0 and res.stdout == "a\n", res.stderr


@pytest.mark.parametrize(
    "option, value, fragment",
    [
        ("--mem", "0", "argument --mem: must be 1 to 16777216, not 0"),
        ("--mem", "2147483648", "argument --mem: must be 1 to 16777216, not 2147483648"),
        ("--ns", "-5", "argument --ns: must be 1 to 16777216, not -5"),
        ("--max-steps", "-1", "argument --max-steps: must be 0 to 9223372036854775807, not -1"),
        ("--max-steps", str(2**63), "argument --max-steps: must be 0 to"),
        ("--mem", "4k", "argument --mem: not a whole number: '4k'"),
    ],
)
def test_sizes_and_step_limits_out_of_range_are_argument_errors(program, option, value, fragment):
    refused(cli("run", program, option, value), fragment)
    refused(cli("repl", option, value, stdin=""), fragment)


def _minimum(err: str, option: str) -> int:
    """The least size a message names: '... needs --mem N or more ...'."""
    text = err.split(f"needs {option} ", 1)[1]
    return int(text.split(" ", 1)[0])


def test_memories_too_small_to_build_name_the_least_that_builds(program) -> None:
    err = refused(
        cli("run", program, "--backend", "neural", "--mem", "64"), "--mem 64 is too small"
    )
    least = _minimum(err, "--mem")
    assert 64 < least
    # the least named builds and runs; one unit less does not
    res = cli("run", program, "--backend", "neural", "--mem", str(least))
    assert res.returncode == 0 and res.stdout == "a\n", res.stderr
    refused(cli("run", program, "--backend", "neural", "--mem", str(least - 1)), "too small")
    err = refused(cli("run", program, "--backend", "check", "--ns", "8"), "--ns 8 is too small")
    least = _minimum(err, "--ns")
    res = cli("run", program, "--backend", "check", "--ns", str(least))
    assert res.returncode == 0 and res.stdout == "a\n", res.stderr
    err = refused(
        cli("repl", "--backend", "neural", "--mem", "100", stdin="'a\n"),
        "--mem 100 is too small for a REPL session",
    )
    res = cli("repl", "--backend", "neural", "--mem", str(_minimum(err, "--mem")), stdin="'a\n")
    assert res.returncode == 0 and res.stdout == "a\n", res.stderr


# -- output paths and the cluster ----------------------------------------------------------
def _unwritable(tmp_path: Path) -> list[tuple[str, str]]:
    """Output paths that cannot be written, with what the message says about each."""
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return [
        (str(tmp_path / "missing" / "out.json"), "does not exist"),
        (str(a_file / "out.json"), "is a file, not a folder"),
        (str(tmp_path), "it is a folder"),
    ]


def test_run_stats_json_that_cannot_be_written_is_refused_before_the_run(tmp_path, program):
    for path, why in _unwritable(tmp_path):
        res = cli("run", program, "--stats-json", path)
        refused(res, f"neuroceril run: --stats-json {path}: cannot write: ", why)
        assert res.stdout == ""  # refused before the program ran


def test_explain_picture_that_cannot_be_written_is_refused(tmp_path) -> None:
    for path, why in _unwritable(tmp_path):
        res = cli("explain", "remove_red_drive_1", "--picture", path)
        refused(res, f"neuroceril explain: --picture {path}: cannot write: ", why)
        assert res.stdout == ""


def test_import_output_shares_the_message(tmp_path) -> None:
    transcript = _write(tmp_path, SMALL)
    for path, why in _unwritable(tmp_path):
        res = cli("import", str(transcript), "-o", path)
        refused(res, f"neuroceril import: -o {path}: cannot write: ", why)


@pytest.mark.parametrize("command", ["battery", "sweep"])
def test_an_out_folder_that_cannot_be_made_is_refused_before_the_run(tmp_path, command) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for path in (str(a_file), str(a_file / "deeper")):
        res = cli(command, "--out", path, "--no-progress")
        refused(res, f"neuroceril {command}: --out {path}: cannot write: ", "is a file")


def test_a_cluster_with_no_scheduler_is_a_named_error_within_its_timeout() -> None:
    res = cli(
        "battery", "--cluster", "tcp://127.0.0.1:1", "--cluster-timeout", "1", "--no-progress"
    )
    refused(res, "neuroceril battery: --cluster tcp://127.0.0.1:1: no Dask scheduler answered")
    assert "within 1 s" in res.stderr
    res = cli("sweep", "--cluster", "no-address", "--demos", "il", "--no-progress")
    refused(res, "--cluster no-address: not a scheduler address")
    refused(cli("battery", "--cluster-timeout", "0"), "argument --cluster-timeout")


def test_run_tasks_names_the_address_and_takes_its_timeout_from_the_config() -> None:
    import dask
    from neuroceril.experiments.runner import CONFIG_KEY, ClusterError, run_tasks

    with pytest.raises(ClusterError, match=r"^tcp://127\.0\.0\.1:1: no Dask .* within 0\.5 s"):
        run_tasks(str, [1], cluster="tcp://127.0.0.1:1", connect_timeout=0.5, progress=False)
    with dask.config.set({CONFIG_KEY: "0.25s"}):
        with pytest.raises(ClusterError, match=r"within 0\.25 s"):
            run_tasks(str, [1], cluster="tcp://127.0.0.1:1", progress=False)


# -- nesting -------------------------------------------------------------------------------
def test_a_program_nested_deeper_than_the_readers_limit_is_refused_at_its_place(tmp_path):
    n = 500
    prog = tmp_path / "deep.lisp"
    prog.write_text("(print " + "(car " * n + "'(a)" + ")" * n + ")\n")
    # "(print " is 7 columns, each "(car " 5: the list at depth MAX_DEPTH + 1 opens at
    col = 8 + 5 * (MAX_DEPTH - 1)
    refused(cli("run", str(prog)), f"{prog}:1:{col}: nesting deeper than {MAX_DEPTH} lists")


def test_deep_input_is_refused_at_its_place_in_every_reader(tmp_path, program) -> None:
    deep = tmp_path / "deep.txt"
    deep.write_text("(" * 10_000 + "a" + ")" * 10_000 + "\n")
    reader = tmp_path / "reader.lisp"
    reader.write_text("(print (read))\n")
    at = f":1:{MAX_DEPTH + 1}: nesting deeper than {MAX_DEPTH} lists"
    refused(cli("run", str(reader), "--input", str(deep)), f"{deep}{at}")
    refused(cli("run", "--repl", str(deep)), f"{deep}{at}")
    res = cli("repl", stdin=deep.read_text() + "(print 'z)\n")
    refused(res, f"<repl>{at}")
    assert res.stdout == "z\nz\n"  # the session went on


# -- run: a stop of the machine names the file and the place ----------------------------------
def test_run_names_the_expression_a_stack_overflow_stopped_in(tmp_path) -> None:
    prog = tmp_path / "deep.lisp"
    prog.write_text("(print 'before)\n(defun f (x) (cons x (f x)))\n(print (f 'a))\n")
    res = cli("run", str(prog))
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    # the call (f x) at 2:22, in whose evaluation the stack ran out
    assert res.stderr.startswith(f"{prog}:2:22: the machine stopped: "), res.stderr
    assert "stack overflow" in res.stderr and res.stderr.count("\n") == 1


def test_run_names_the_read_and_the_input_a_stack_overflow_stopped_in(tmp_path) -> None:
    prog = tmp_path / "reader.lisp"
    prog.write_text("(print (read))\n")
    data = tmp_path / "long.txt"
    data.write_text("(" + " ".join(f"a{i}" for i in range(600)) + ")\n")
    res = cli("run", str(prog), "--input", str(data))
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    # the (read) at 1:8, reading the list at 1:1 of the input
    assert res.stderr.startswith(f"{prog}:1:8: the machine stopped reading {data}:1:1: ")
    assert "stack overflow" in res.stderr


def test_run_repl_names_the_form_a_stack_overflow_stopped_in(tmp_path) -> None:
    prog = tmp_path / "session.lisp"
    prog.write_text("(defun f (x) (cons x (f x)))\n'a\n  (f 'a)\n'b\n")
    res = cli("run", "--repl", str(prog))
    assert res.returncode == 1 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.startswith(f"{prog}:3:3: the machine stopped: "), res.stderr
    assert "stack overflow" in res.stderr


# -- the piped REPL --------------------------------------------------------------------------
def test_a_piped_repl_names_the_form_of_an_uncaught_error() -> None:
    res = cli("repl", stdin="(print 'a)\n  (foo)\n(print 'b)\n")
    assert res.returncode == 1
    assert res.stdout == "a\na\nb\nb\n"
    assert res.stderr == "<repl>:2:3: uncaught error:unbound-variable\n"


def test_a_piped_repl_goes_on_after_a_stack_overflow_and_fails_at_the_end() -> None:
    lines = ["(defun f (x) (cons x (f x)))", "(defun h (x) (list x x))", "(f 'a) (h 'b)", "(h 'c)"]
    res = cli("repl", stdin="\n".join(lines) + "\n")
    assert res.returncode == 1, res.stderr
    assert res.stdout == "#FUNCTION\n#FUNCTION\n(b b)\n(c c)\n"  # h defined before the stop
    assert res.stderr.startswith("<repl>:3:1: emulated backend stopped")
    assert "stack overflow" in res.stderr and "the session goes on" in res.stderr
    assert "Traceback" not in res.stderr


def test_a_piped_repl_goes_on_after_the_step_limit() -> None:
    text = "(defun spin (x) (spin x))\n(spin 'a)\n(print 'after)\n"
    res = cli("repl", "--max-steps", "20000", stdin=text)
    assert res.returncode == 1
    assert res.stdout == "#FUNCTION\nafter\nafter\n"
    assert res.stderr.startswith("<repl>:2:1: the machine stopped (max_steps)")


def test_halt_ends_a_piped_repl_as_the_end_of_input_does() -> None:
    res = cli("repl", stdin="(print 'a) (halt) (print 'b)\n(print 'c)\n")
    assert (res.returncode, res.stdout, res.stderr) == (0, "a\na\n", "")


def test_a_clean_piped_repl_exits_0() -> None:
    res = cli("repl", stdin="(defun f (x) (list x))\n(f 'a)\n")
    assert (res.returncode, res.stdout, res.stderr) == (0, "#FUNCTION\n(a)\n", "")


# -- baseline: a small default number of covers -----------------------------------------
def test_baseline_prints_ten_covers_by_default_and_says_how_many_more() -> None:
    res = cli("baseline", "il", "--all")
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("\n## cover ") == 10
    assert res.stdout.rstrip().endswith(
        "(shown: 10 of 6,561; 6,551 more covers: --max-covers N to see more)"
    )
    res = cli("baseline", "il", "--all", "--max-covers", "12")
    assert res.stdout.count("\n## cover ") == 12


# -- explain: a window wider than the demonstration -----------------------------------------
def test_an_interleaved_window_wider_than_the_demonstration_is_its_length() -> None:
    wide = cli("explain", "remove_red_drive_1", "--order", "interleaved", "--window", "1000000")
    exact = cli("explain", "remove_red_drive_1", "--order", "interleaved", "--window", "7")
    assert wide.returncode == 0 and exact.returncode == 0, wide.stderr
    assert wide.stdout == exact.stdout and "discard_object" in wide.stdout
