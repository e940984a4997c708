"""benchmarks/scaling.py's online measurement: repeats keep the fastest run per length,
and the summary is what the actions cost."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import scaling  # noqa: E402


def test_online_rows_take_the_fastest_repeat_per_length():
    rows = scaling.online_task(("discards", 9, "paper", (3, 9), "emulated", 2))
    assert [r["act"] for r in rows] == [3, 9]
    assert all(r["repeats"] == 2 and r["agrees_with_batch"] for r in rows)
    # The same demonstration's first three actions cost what they cost in any run:
    # its timesteps are deterministic, and the 9-action mean covers three cycles of them.
    assert rows[1]["mean_timesteps"] == pytest.approx(rows[0]["mean_timesteps"], rel=0.05)
    assert all(r["mean_cpu_ms"] > 0 and r["latency_max_ms"] >= r["latency_wall_ms"] for r in rows)
    (entry,) = scaling.flatness(rows)
    assert entry["mode"] == "online" and entry["lengths"] == [3, 9]
    assert entry["timesteps_net"] == [r["mean_timesteps"] for r in rows]


def test_online_repeats_that_disagree_are_an_error(monkeypatch):
    runs = iter([[1, 2, 3], [1, 2, 4]])
    real = scaling._online_run

    def fake(*args, **kwargs):
        run = real(*args, **kwargs)
        run["steps"] = next(runs)
        return run

    monkeypatch.setattr(scaling, "_online_run", fake)
    with pytest.raises(RuntimeError, match="repeats differ"):
        scaling.online_task(("discards", 3, "paper", (3,), "emulated", 2))
