"""The `neuroceril run` and `neuroceril repl` subcommands."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

from neuroceril.cli import main  # noqa: E402
from neuroceril.vm.repl import repl  # noqa: E402


def write(tmp_path, text: str, name: str = "prog.lisp") -> str:
    """Take source text; write it to a file under tmp_path and return the path."""
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def session(*lines: str, status: int = 0, **kw) -> str:
    """Take REPL input lines (and the exit status the session should end with); return
    everything the session wrote (errors included)."""
    out = io.StringIO()
    assert repl(lines, out, **kw) == status
    return out.getvalue()


# -- run --------------------------------------------------------------------------------
def test_run_prints_the_program_output(tmp_path, capsys):
    path = write(tmp_path, "(defun f (x) (cons x x))\n(print (f 'a))\n(print '(b c))\n")
    assert main(["run", path]) == 0
    cap = capsys.readouterr()
    assert cap.out == "(a . a)\n(b c)\n"
    assert cap.err == ""


def test_run_writes_stats_json(tmp_path, capsys):
    path = write(tmp_path, "(print (cons 'x '(y)))")
    stats = tmp_path / "stats.json"
    assert main(["run", path, "--seed", "3", "--stats-json", str(stats)]) == 0
    data = json.loads(stats.read_text())
    for key in (
        "backend",
        "seed",
        "timesteps",
        "reason",
        "metrics",
        "wall_seconds",
        "timesteps_per_second",
    ):
        assert key in data
    assert data["backend"] == "emulated" and data["seed"] == 3
    assert data["timesteps"] > 0 and data["reason"] == "halted"
    assert set(data["metrics"]) >= {
        "attractors",
        "transitions",
        "bindings",
        "namespaces",
        "timesteps",
    }
    assert data["metrics"]["attractors"] == 1
    assert data["wall_seconds"] > 0 and data["timesteps_per_second"] > 0


def test_run_on_the_check_backend_with_small_memories(tmp_path, capsys):
    path = write(tmp_path, "(print (car '(a b)))")
    assert main(["run", path, "--backend", "check", "--mem", "1024", "--ns", "1024"]) == 0
    assert capsys.readouterr().out == "a\n"


def test_reader_error_is_reported_with_its_location(tmp_path, capsys):
    path = write(tmp_path, "(print 'a)\n\n(foo@bar)\n")
    assert main(["run", path]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.startswith(f"{path}:3:5: unexpected character '@'")
    assert "Traceback" not in cap.err


@pytest.mark.parametrize(
    "source, where, message",
    [
        ("(print 'a)\n(print\n    (car '(a b)\n", "3:5", "unclosed '('"),
        ("(print 'a)\n\n    )", "3:5", "unexpected ')'"),
        ("(print 'a)\n(print ')", "2:8", "quote with nothing to quote"),
        ("(print 'a) '", "1:12", "quote with nothing to quote"),
        ('(print "abc)', "1:8", "unterminated string"),
    ],
    ids=["unclosed", "unexpected-close", "quote-before-close", "quote-at-end", "string"],
)
def test_syntax_errors_exit_2(tmp_path, capsys, source, where, message):
    path = write(tmp_path, source)
    assert main(["run", path]) == 2
    assert capsys.readouterr().err == f"{path}:{where}: {message}\n"


def test_missing_file_exits_2(tmp_path, capsys):
    path = str(tmp_path / "nope.lisp")
    assert main(["run", path]) == 2
    err = capsys.readouterr().err
    assert path in err and "no such file" in err


def test_uncaught_machine_error_exits_1(tmp_path, capsys):
    path = write(tmp_path, "(print 'before)\n(print y)\n(print 'after)\n")
    assert main(["run", path]) == 1
    cap = capsys.readouterr()
    assert cap.out == "before\n"  # the error token goes to stderr, not into the output
    assert "error:unbound-variable" in cap.err


def test_step_limit_exits_1(tmp_path, capsys):
    path = write(tmp_path, "(print 'a)")
    assert main(["run", path, "--max-steps", "5"]) == 1
    assert "max_steps" in capsys.readouterr().err


def test_engine_demo_subcommand_is_kept():
    with pytest.raises(SystemExit) as exc:
        main(["engine-demo", "--help"])
    assert exc.value.code == 0


# -- repl -------------------------------------------------------------------------------
# The REPL is the machine's own: it prints each input's value after what it printed.
def test_repl_definitions_persist_across_inputs():
    assert session("(defun f (x) (cons x x))", "(f 'a)") == "#FUNCTION\n(a . a)\n"


def test_repl_prints_output_then_the_value():
    out = session("(print 'one)", "(var x 'two)", "x")
    assert out == "one\none\ntwo\ntwo\n"


def test_repl_reader_error_is_reported_and_the_session_goes_on():
    out = session("(var x 'a)", "(print x))", "(cons x x)", status=2)
    assert out == "a\n<repl>:2:10: unexpected ')'\n(a . a)\n"


def test_repl_multi_line_input_and_continuation_prompt():
    out = session("(defun f (x)", "  (list x", "        x))", "(f 'b)", prompts=True)
    assert out == "> . . #FUNCTION\n> (b b)\n> \n"


def test_repl_reports_locations_in_session_lines():
    out = session("'a", "(print", "  'b @)", status=2)
    assert out == "a\n<repl>:3:6: unexpected character '@'\n"


def test_repl_uncaught_error_is_reported_at_its_form_and_the_machine_goes_on():
    out = session("'a", "y", "(var y 'b)", "  y", status=1)
    assert out == "a\n<repl>:2:1: uncaught error:unbound-variable\nb\nb\n"


def test_repl_unfinished_input_at_eof_is_reported():
    out = session("'a", "(print 'b", status=2)
    assert out == "a\n<repl>:2:1: unclosed '('\n"


def test_repl_blank_lines_and_comments_are_ignored():
    assert session("", "; just a comment", "   ", "'x") == "x\n"


# The machine's reader makes an unseen token a symbol; numbers, strings and the
# extensions' names mean what they say in a session as in `run --repl`.
def test_repl_script_numbers_strings_and_arithmetic():
    out = session("2", "(print 2)", '"say \\"hi\\""', "(+ 1 2)", "(eq 2 2.0)")
    assert out == '2\n2\n2\n"say \\"hi\\""\n3\nfalse\n'


def test_repl_typed_numbers_rebuild_the_machine_and_keep_the_definitions():
    # With prompts the input is not read ahead: each new number is met as it is typed.
    out = session("(defun f (x) (list x x))", "(f 2)", "(+ 1 (car (f 4)))", prompts=True)
    assert out == "> #FUNCTION\n> (2 2)\n> 5\n> \n"
    # a number is named as written: 2.00 after 2.0 is a name the machine must know too
    assert session("(print 2.0)", "(print 2.00)", prompts=True) == "> 2.0\n2.0\n> 2.00\n2.00\n> \n"


def test_piped_repl_prints_a_number():
    python = str(Path(__file__).resolve().parents[1] / "python")
    done = subprocess.run(
        [sys.executable, "-m", "neuroceril", "repl"],
        input="(print 2)\n",
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": python},
        timeout=120,
    )
    assert (done.returncode, done.stdout, done.stderr) == (0, "2\n2\n", "")
