"""benchmarks/within_run.py: batches are timed from the progress marks, each batch (or
online, each action) is taken at its fastest run, and the verdict can fail."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import within_run  # noqa: E402


def test_each_full_batch_costs_its_time_over_its_timesteps():
    marks = [(10.0, 0), (10.5, 100), (11.5, 100), (11.6, 30)]
    assert within_run.batch_costs(marks, 100) == pytest.approx([0.005, 0.01])


def test_each_batch_is_taken_at_its_fastest_run_and_runs_must_agree_in_batches():
    assert within_run.batch_minima([[3.0, 1.0, 5.0], [2.0, 4.0, 5.5]]) == [2.0, 1.0, 5.0]
    with pytest.raises(ValueError, match="differ in batches"):
        within_run.batch_minima([[1.0, 2.0], [1.0]])
    with pytest.raises(ValueError, match="differ in batches"):
        within_run.batch_minima([])


def test_tenths_are_the_means_of_consecutive_parts():
    assert within_run.tenths(list(range(20)), 10) == [0.5 + 2 * i for i in range(10)]
    assert within_run.tenths([1.0, 2.0, 3.0, 4.0, 5.0], 2) == [1.5, 4.0]
    with pytest.raises(ValueError, match="cannot make"):
        within_run.tenths([1.0, 2.0], 10)


def _row(act, minima):
    return {
        "shape": "discards",
        "accounting": "paper",
        "backend": "emulated",
        "act": act,
        "minima": minima,
        "run_means": [sum(minima) / len(minima)] * 2,
    }


def test_a_cost_that_grows_with_the_run_is_not_flat_and_shows_within_the_longest():
    flat = [_row(9, [1.0] * 10), _row(999, [1.0] * 100)]
    # The longest run's cost rises through its window: 1.0 to 1.3, mean 1.15.
    rising = [_row(9, [1.0] * 10), _row(999, [1.0 + 0.3 * i / 99 for i in range(100)])]
    (e,) = within_run.summarise(flat)
    assert e["flat"] and e["spread"] == 0 and e["last_over_first"] == pytest.approx(1.0)
    (e,) = within_run.summarise(rising)
    assert not e["flat"] and e["spread"] == pytest.approx(0.15)
    first, last = 1 + 0.3 * 4.5 / 99, 1 + 0.3 * 94.5 / 99  # tenths' means
    assert e["last_over_first"] == pytest.approx(last / first)
    settings = {"runs": 2, "rounds": 1, "core": 0, "batch": 10, "machine": "m"}
    assert "| no |" in within_run.markdown([e], settings)


def test_rounds_pool_their_runs_batch_by_batch():
    rows = [
        {"shape": "s", "act": 9, "accounting": "a", "backend": "b", "costs": [[3.0, 1.0]]},
        {"shape": "s", "act": 9, "accounting": "a", "backend": "b", "costs": [[2.0, 4.0]]},
        {"shape": "s", "act": 99, "accounting": "a", "backend": "b", "costs": [[5.0] * 3]},
    ]
    short, long_ = sorted(within_run.merge_rounds(rows), key=lambda r: r["act"])
    assert short["minima"] == [2.0, 1.0] and short["rounds"] == 2
    assert short["run_means"] == [2.0, 3.0]
    assert long_["minima"] == [5.0] * 3 and long_["rounds"] == 1


def test_a_real_run_times_every_full_batch_of_its_window():
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.vm.machine import PROGRESS_BATCH

    (row,) = within_run.merge_rounds(
        [within_run.task(("discards", 10, "paper", "emulated", 2, None, "batch"))]
    )
    full = row["timesteps"] // PROGRESS_BATCH
    # The window the marks time starts at the inference's feed, a little before <begin>,
    # where the metrics' timesteps start.
    assert full <= len(row["minima"]) <= full + 1
    assert len(row["run_means"]) == 2
    # Each batch at its fastest: on average no dearer than any one run.
    mean = sum(row["minima"]) / len(row["minima"])
    assert 0 < mean <= min(row["run_means"])


def test_a_real_online_run_times_every_action_and_reports_per_action():
    pytest.importorskip("neuroceril_cpp")
    raw = within_run.task(("discards", 10, "lean", "emulated", 2, None, "online"))
    (row,) = within_run.merge_rounds([raw])
    assert row["mode"] == "online" and len(row["minima"]) == row["act"] == 9
    assert all(c > 0 for c in row["minima"])
    assert sum(row["minima"]) / 9 <= min(row["run_means"])
    (e,) = within_run.summarise([row])
    assert e["unit"] == "ms an action"
    assert e["cost"] == [pytest.approx(1e3 * sum(row["minima"]) / 9)]
    settings = {"mode": "online", "runs": 2, "rounds": 1, "core": 0, "batch": 1, "machine": "m"}
    text = within_run.markdown([e], settings)
    assert "ms an action" in text and "each action at its fastest" in text


def test_batch_and_online_series_are_kept_apart_and_a_bad_mode_is_refused():
    rows = [
        {**_row(9, [1e-3] * 10), "mode": "online"},
        {**_row(9, [2e-7] * 10), "mode": "batch"},
    ]
    batch, online = within_run.summarise(rows)
    assert (batch["mode"], batch["unit"]) == ("batch", "µs a timestep")
    assert batch["cost"] == [pytest.approx(0.2)]
    assert (online["mode"], online["unit"]) == ("online", "ms an action")
    assert online["cost"] == [pytest.approx(1.0)]
    with pytest.raises(ValueError, match="mode 'offline'"):
        within_run.task(("discards", 10, "paper", "emulated", 1, None, "offline"))
