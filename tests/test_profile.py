"""`neuroceril run --profile`: a run's timesteps by LISP function, read off the emulated
machine's registers (neuroceril.vm.profile); `imitate --profile` is tested with the
planner (tests/test_imitate.py)."""

from __future__ import annotations

import io
import json
from pathlib import Path

from neuroceril.vm.cli_run import run_file

# walk calls itself once an element (tail calls) and once more at the end of the list;
# twice calls it twice, the second a tail call that takes twice's place.
PROGRAM = """(defun walk (l) (if l (walk (cdr l)) 'done))
(defun twice (l) (walk l) (walk l))
(print (twice '(a b c)))
"""


def _run(tmp_path: Path, *extra: str, **kw) -> tuple[int, str, str, dict]:
    src = tmp_path / "p.lisp"
    src.write_text(PROGRAM)
    out, err = io.StringIO(), io.StringIO()
    stats = tmp_path / "s.json"
    code = run_file(str(src), stdout=out, stderr=err, stats_json=str(stats), **kw)
    return code, out.getvalue(), err.getvalue(), json.loads(stats.read_text()) if code == 0 else {}


def test_the_profile_counts_each_call_and_gives_every_timestep_to_a_function(tmp_path) -> None:
    code, out, err, stats = _run(tmp_path, profile=5)
    assert code == 0 and out.split() == ["done"]
    lines = err.splitlines()
    assert lines[0] == f"profile: {stats['timesteps']:,} timesteps"
    rows = {ln.split()[0]: ln.split() for ln in lines[2:] if not ln.startswith("  routine")}
    # name, self, %, total, calls: 4 calls of walk a pass, two passes
    assert rows["walk"][4] == "8" and rows["twice"][4] == "1"
    selfs = [int(rows[n][1].replace(",", "")) for n in ("walk", "twice", "<top>")]
    assert sum(selfs) == stats["timesteps"]
    # twice's total ends where its tail call to walk takes its place: less than walk's
    assert int(rows["twice"][3].replace(",", "")) < int(rows["walk"][3].replace(",", ""))


def test_a_profile_changes_nothing_of_the_run(tmp_path) -> None:
    plain = _run(tmp_path)
    profiled = _run(tmp_path, profile=3)
    assert plain[1] == profiled[1] and plain[3]["timesteps"] == profiled[3]["timesteps"]
    assert plain[2] == "" and profiled[2].startswith("profile:")


def test_the_profile_needs_the_emulated_backend(tmp_path) -> None:
    code, out, err, _ = _run(tmp_path, profile=3, backend="neural")
    assert code == 2 and out == "" and "--backend emulated" in err
