"""benchmarks/scaling.py: online summaries are what the actions cost, repeated runs must
count the same, and flatness is judged on counts (timesteps, attractors per action)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import scaling  # noqa: E402


def test_online_rows_summarise_the_repeats_per_length():
    rows = scaling.online_task(("discards", 9, "paper", (3, 9), "emulated", 2))
    assert [r["act"] for r in rows] == [3, 9]
    assert all(r["repeats"] == 2 and r["agrees_with_batch"] for r in rows)
    # discard_object's three actions cost the same in every cycle: the 9-action mean
    # covers three of them.
    assert rows[1]["mean_timesteps"] == pytest.approx(rows[0]["mean_timesteps"], rel=0.05)
    assert rows[1]["mean_attractors"] == pytest.approx(rows[0]["mean_attractors"], rel=0.05)
    assert all(r["mean_wall_ms"] > 0 and r["latency_max_ms"] >= r["latency_wall_ms"] for r in rows)
    (entry,) = scaling.flatness(rows)
    assert entry["mode"] == "online" and entry["lengths"] == [3, 9]
    assert entry["timesteps_net"] == [r["mean_timesteps"] for r in rows]


def test_online_repeats_that_disagree_are_an_error(monkeypatch):
    runs = iter([[1, 2], [1, 2, 3], [1, 2, 4]])  # the untimed first run, then two
    real = scaling._online_run

    def fake(*args, **kwargs):
        run = real(*args, **kwargs)
        run["steps"] = next(runs)
        return run

    monkeypatch.setattr(scaling, "_online_run", fake)
    with pytest.raises(RuntimeError, match="repeats differ"):
        scaling.online_task(("discards", 3, "paper", (3,), "emulated", 2))


def test_a_batch_run_counts_its_window_and_takes_the_median_wall_time():
    row = scaling.batch_task(("discards", 3, "paper", "emulated", 3))
    assert row["ok"] and row["agrees_with_baseline"] and row["runs"] == 3
    # The window (from `begin`) is the inference's: more than the setup's timesteps,
    # and an attractor or more for each action.
    assert row["timesteps"] > row["setup_timesteps"] > 0
    assert row["attractors"] >= row["act"] == 3
    assert row["wall_s"] > 0 and row["rss_mb"] > 0 and row["load"] >= 0


def _row(act: int, timesteps: int, attractors: int, backend: str = "emulated") -> dict:
    return {
        "kind": "batch",
        "shape": "towers",
        "backend": backend,
        "accounting": "paper",
        "act": act,
        "ok": True,
        "agrees_with_baseline": True,
        "timesteps": timesteps,
        "setup_timesteps": 5,
        "attractors": attractors,
        "transitions": 0,
        "bindings": 0,
        "namespaces": 0,
        "ns_units": 0,
        "wall_s": 0.001 * act + 0.01,
        "rss_mb": 50.0,
        "load": 0.5,
        "runs": 1,
    }


def _series(attractors_at_100: int, backend: str = "emulated") -> list[dict]:
    # 100 timesteps and 1 attractor an action over a fixed part of 1,000 and 10.
    return [
        _row(0, 1000, 10, backend),
        _row(10, 2000, 20, backend),
        _row(100, 11000, attractors_at_100, backend),
    ]


def test_flatness_is_judged_net_of_the_empty_world_on_counts():
    (e,) = scaling.flatness(_series(110))
    assert e["timesteps_net"] == [100, 100] and e["attractors_net"] == [1, 1]
    assert e["timesteps_whole"] == [200, 110]  # whole, the fixed part weighs the short run
    assert scaling.verdict(e) == (True, 0.0, "timesteps")
    # Memory that grows faster than the actions is not flat, whatever the time says.
    (e,) = scaling.flatness(_series(160))
    ok, worst, what = scaling.verdict(e)
    assert not ok and what == "attractors" and worst == pytest.approx(0.5)
    md = "\n".join(scaling.markdown(_series(160), {"repeats": 1, "max_covers": 10}))
    assert "| no (attractors 50%) |" in md and "Flat by counts in 0 of 1 series." in md


def test_one_length_is_no_evidence_of_flatness():
    (e,) = scaling.flatness(_series(110)[:2])
    assert scaling.verdict(e)[0] is False


def test_failures_name_a_stopped_run_a_disagreement_and_other_counts_on_the_network():
    rows = _series(110) + _series(110, "neural")
    assert scaling.failures(rows) == []
    rows[-1] = {**rows[-1], "timesteps": 11001}
    rows[1] = {**rows[1], "agrees_with_baseline": False}
    rows.append({**_row(30, 0, 0), "ok": False, "error": "pattern space full"})
    got = scaling.failures(rows)
    assert got == [
        "batch towers emulated paper 10 actions: its explanation is not the baseline's",
        "batch towers neural paper 100 actions: its counts are not the emulator's",
        "batch towers emulated paper 30 actions: stopped: pattern space full",
    ]
    md = "\n".join(scaling.markdown(rows, {"repeats": 1, "max_covers": 10}))
    assert "- batch towers emulated paper 30 actions: stopped: pattern space full" in md


def test_lengths_that_make_the_same_demonstration_are_run_once():
    # A drawer task is 14 actions: 3 and 9 both make one task.
    assert scaling.distinct("drawers", (0, 3, 9, 30)) == (0, 3, 30)
    assert scaling.distinct("discards", (10, 30)) == (10, 30)


def test_online_is_summarised_after_whole_tasks_as_batch_is():
    # A drawer task is 14 or 10 actions: at 10 and 30 actions the mean would stop inside
    # a task and be 6% apart; after whole tasks (14 and 38, the batch demonstrations)
    # it is the same cost.
    rows = scaling.online_task(("drawers", 30, "paper", (10, 30), "emulated", 1))
    assert [r["act"] for r in rows] == [len(scaling.make("drawers", n).actions) for n in (10, 30)]
    assert [r["act"] for r in rows] == [14, 38]
    short, whole = (r["mean_timesteps"] for r in rows)
    assert abs(short / whole - 1) < 0.02
    demo = scaling.make("drawers", 30)
    assert scaling.whole_lengths("drawers", (10, 1000), demo) == [14, 38]
    shuffled = scaling.Demo(demo.name, demo.title, demo.objects, demo.actions[::-1])
    with pytest.raises(ValueError, match="not a prefix"):
        scaling.whole_lengths("drawers", (10,), shuffled)


def test_the_result_is_one_markdown_and_one_picture(tmp_path):
    assert (
        scaling.main(
            [
                "--lengths",
                "3",
                "--shapes",
                "discards",
                "--accountings",
                "paper",
                "--backends",
                "emulated",
                "--repeats",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scaling.md", "scaling.png"]
    md = (tmp_path / "scaling.md").read_text()
    assert md.startswith("# Cost against demonstration length\n")
    assert "`python3 benchmarks/scaling.py --lengths 3" in md and "load average" in md
    assert "![Cost against demonstration length](scaling.png)" in md
    with pytest.raises(SystemExit):
        scaling.main(["--shapes", "spirals", "--out", str(tmp_path)])
