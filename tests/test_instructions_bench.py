"""benchmarks/instructions.py: callgrind's totals are read by event name, a length's
counts are taken per action net of the empty world, and the verdict can fail."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import instructions  # noqa: E402

CALLGRIND = """# callgrind format
version: 1
creator: callgrind-3.19.0
events: Ir Dr Dw I1mr D1mr D1mw ILmr DLmr DLmw
fl=(1) x.c
fn=(1) main
3 5 1
summary: 1000 400 200 10 30 20 1 7
totals: 999 1 1 1 1 1 1 1 1
"""


def test_callgrind_totals_are_read_by_event_with_trailing_zeros():
    got = instructions.parse_callgrind(CALLGRIND)
    assert got == {
        "Ir": 1000,
        "Dr": 400,
        "Dw": 200,
        "I1mr": 10,
        "D1mr": 30,
        "D1mw": 20,
        "ILmr": 1,
        "DLmr": 7,
        "DLmw": 0,
    }


@pytest.mark.parametrize(
    "text",
    ["events: Ir Dr\nfn=(1) main\n", "summary: 1 2\n", "events: Ir\nsummary: 1 2\n"],
)
def test_a_file_that_is_not_callgrinds_is_an_error(text):
    with pytest.raises(ValueError, match="callgrind"):
        instructions.parse_callgrind(text)


def _row(act, ir, miss, steps):
    row = {"shape": "discards", "accounting": "paper", "backend": "emulated", "ok": True}
    counts = dict.fromkeys(instructions.EVENTS, 0)
    counts.update(Ir=ir, DLmr=miss, D1mr=2 * miss)
    return {**row, **counts, "act": act, "timesteps": steps}


def test_counts_are_per_action_net_of_the_empty_world_and_judged_against_the_bound():
    # A fixed part of 1,000 instructions; 100 an action, then 130 at the longest.
    rows = [
        _row(0, 1000, 50, 10),
        _row(10, 2000, 150, 110),
        _row(100, 11000, 1050, 1010),
        _row(1000, 131000, 10050, 10010),
    ]
    (e,) = instructions.per_action(rows)
    assert e["lengths"] == [10, 100, 1000]
    assert e["instructions"] == [100, 100, 130]
    assert e["instructions spread"] == pytest.approx(0.30)
    assert e["LL misses"] == [10, 10, 10] and e["LL misses spread"] == 0
    assert e["timesteps"] == [10, 10, 10]
    md = instructions.markdown([e], {"machine": "m", "lengths": [10, 100, 1000], "neural_max": 0})
    assert "| no |" in md and "0 of 1 series" in md
    rows[-1]["Ir"] = 101_000 + 1000
    (e,) = instructions.per_action(rows)
    md = instructions.markdown([e], {"machine": "m", "lengths": [10, 100, 1000], "neural_max": 0})
    assert "| yes |" in md and "1 of 1 series" in md


def test_a_series_without_its_empty_world_is_left_out():
    assert instructions.per_action([_row(10, 2000, 150, 110)]) == []


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_a_run_under_callgrind_counts_the_same_run_as_without():
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.infer import explain

    got = instructions.measure(("towers", 0, "paper", "emulated", instructions.l2_cache()))
    plain = explain(instructions.scaling.make("towers", 0), instructions.scaling._kb(), "emulated")
    assert got["ok"] and got["act"] == 0
    assert got["timesteps"] == plain.run.metrics["timesteps"] > 0
    # A Python start, a build and a run: well over a hundred million instructions, and
    # misses are a small part of the reads.
    assert got["Ir"] > 1e8 and 0 < got["DLmr"] < got["D1mr"] < got["Dr"]


def test_the_l2_cache_is_read_from_sysfs(tmp_path):
    for i, (level, size) in enumerate([("1", "32K"), ("2", "512K"), ("3", "32M")]):
        d = tmp_path / f"index{i}"
        d.mkdir()
        (d / "level").write_text(level + "\n")
        (d / "size").write_text(size + "\n")
        (d / "ways_of_associativity").write_text("8\n")
        (d / "coherency_line_size").write_text("64\n")
    assert instructions.l2_cache(tmp_path) == "524288,8,64"
    (tmp_path / "index1" / "size").write_text("2M\n")
    assert instructions.l2_cache(tmp_path) == "2097152,8,64"
    (tmp_path / "index1" / "level").write_text("4\n")
    assert instructions.l2_cache(tmp_path) is None
