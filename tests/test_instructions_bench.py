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
summary: 0
totals: 1000 400 200 10 30 20 1 7
"""


def test_callgrind_totals_are_read_by_event_with_trailing_zeros():
    # As callgrind writes a run whose instrumentation was switched off before its end:
    # the counts are in totals:, and summary: is 0.
    got = instructions.parse_callgrind(CALLGRIND)
    assert (
        instructions.parse_callgrind(
            CALLGRIND.replace("totals: 1000 400 200 10 30 20 1 7\n", "").replace(
                "summary: 0", "summary: 1000 400 200 10 30 20 1 7"
            )
        )
        == got
    )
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
    [
        "events: Ir Dr\nfn=(1) main\n",
        "summary: 1 2\n",
        "events: Ir\nsummary: 1 2\n",
        "events: Ir\nsummary: 1\ntotals: 1 2\n",
    ],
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


def _measure(task):
    """instructions.measure, skipped where valgrind cannot run this build at all."""
    try:
        return instructions.measure(task)
    except instructions.ValgrindCannotRun as err:
        pytest.skip(str(err))


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_a_run_under_callgrind_counts_the_same_run_as_without():
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.inference.infer import explain

    got = _measure(("towers", 0, "paper", "emulated", instructions.l2_cache(), None))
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


def test_windowed_counts_are_per_timestep_and_judged_against_the_bound():
    rows = []
    for act, ir in ((10, 40_000), (100, 41_000), (1000, 45_000)):
        r = _row(act, ir * 20_000, 40 * 20_000, 0)
        rows.append({**r, "window": 20_000})
    (e,) = instructions.per_timestep(rows)
    assert e["lengths"] == [10, 100, 1000] and e["window"] == [20_000] * 3
    assert e["instructions"] == [40_000, 41_000, 45_000]
    assert e["instructions spread"] == pytest.approx(0.125)
    assert e["LL misses"] == [40, 40, 40]
    settings = {"machine": "m", "lengths": [10, 100, 1000], "neural_max": 0, "window": 20_000}
    md = instructions.markdown([e], settings)
    assert "per timestep of a window of 20,000" in md and "0 of 1 series" in md
    assert "| timesteps |" not in md  # a window's timesteps are fixed, not measured


@pytest.mark.skipif(
    shutil.which("valgrind") is None or shutil.which("callgrind_control") is None,
    reason="valgrind is not installed",
)
def test_a_window_counts_its_timesteps_only():
    pytest.importorskip("neuroceril_cpp")
    start, stop = instructions.window_of("towers", 9, "paper", 20_000)
    whole = _measure(("towers", 9, "paper", "emulated", None, None))
    got = _measure(("towers", 9, "paper", "emulated", None, (start, stop)))
    assert got["ok"] and got["act"] == 9
    # Two batches of progress, on from the first report at or past `start`.
    assert got["window"] == 20_000
    assert start >= instructions.WINDOW_AT * whole["timesteps"]
    # The window is a small part of the run (which also holds the Python start and the
    # build), but the machine's own work: thousands of instructions a timestep.
    assert 1_000 * got["window"] < got["Ir"] < whole["Ir"] / 5
    with pytest.raises(ValueError, match="no window"):
        instructions.window_of("towers", 0, "paper", 10_000_000)
    # A run too short for a window at 70% has it as late as it can, after the setup.
    total = whole["timesteps"] + whole["setup_timesteps"]
    start, stop = instructions.window_of("towers", 9, "paper", 60_000)
    assert whole["setup_timesteps"] <= start < instructions.WINDOW_AT * total
    assert stop - start == 60_000 and stop <= total
