"""benchmarks/scaling.py's measurement: a length's runs are repeated until they are
long enough to time, the fastest kept, and online summaries are what the actions cost."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import scaling  # noqa: E402


def test_online_rows_take_the_fastest_repeat_per_length(monkeypatch):
    monkeypatch.setattr(scaling, "MIN_MEASURED_S", 0.0)
    rows = scaling.online_task(("discards", 9, "paper", (3, 9), "emulated", 2))
    assert [r["act"] for r in rows] == [3, 9]
    assert all(r["repeats"] == 2 and r["agrees_with_batch"] for r in rows)
    # discard_object's three actions cost the same in every cycle: the 9-action mean
    # covers three of them.
    assert rows[1]["mean_timesteps"] == pytest.approx(rows[0]["mean_timesteps"], rel=0.05)
    assert all(r["mean_cpu_ms"] > 0 and r["latency_max_ms"] >= r["latency_wall_ms"] for r in rows)
    (entry,) = scaling.flatness(rows)
    assert entry["mode"] == "online" and entry["lengths"] == [3, 9]
    assert entry["timesteps_net"] == [r["mean_timesteps"] for r in rows]


def test_short_lengths_get_more_runs_until_they_can_be_timed(monkeypatch):
    monkeypatch.setattr(scaling, "MIN_MEASURED_S", 0.05)
    short, whole = scaling.online_task(("discards", 30, "paper", (3, 30), "emulated", 1))
    assert whole["repeats"] >= 1 and short["repeats"] > whole["repeats"]
    batch = scaling.batch_task(("discards", 3, "paper", "emulated", 1))
    assert 1 < batch["runs"] < scaling.MAX_RUNS


def test_online_repeats_that_disagree_are_an_error(monkeypatch):
    monkeypatch.setattr(scaling, "MIN_MEASURED_S", 0.0)
    runs = iter([[1, 2, 3], [1, 2, 4]])
    real = scaling._online_run

    def fake(*args, **kwargs):
        run = real(*args, **kwargs)
        run["steps"] = next(runs)
        return run

    monkeypatch.setattr(scaling, "_online_run", fake)
    with pytest.raises(RuntimeError, match="repeats differ"):
        scaling.online_task(("discards", 3, "paper", (3,), "emulated", 2))
