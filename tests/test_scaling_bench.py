"""benchmarks/scaling.py's measurement: a length's runs are repeated until they are
long enough to time, the fastest kept, and online summaries are what the actions cost."""

from __future__ import annotations

import sys
import time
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
    runs = iter([[1, 2], [1, 2, 3], [1, 2, 4]])  # the untimed first run, then two
    real = scaling._online_run

    def fake(*args, **kwargs):
        run = real(*args, **kwargs)
        run["steps"] = next(runs)
        return run

    monkeypatch.setattr(scaling, "_online_run", fake)
    with pytest.raises(RuntimeError, match="repeats differ"):
        scaling.online_task(("discards", 3, "paper", (3,), "emulated", 2))


def _row(kind, act, t, ok=True, agrees=True, runs=1):
    row = {"kind": kind, "shape": "towers", "backend": "neural", "accounting": "paper"}
    row.update({"act": act, "ok": ok})
    if kind == "online":
        row.update({"mean_cpu_ms": t, "repeats": runs, "agrees_with_batch": agrees})
    else:
        row.update({"cpu_s": t, "runs": runs, "agrees_with_baseline": agrees})
    return row


def test_rounds_keep_the_fastest_run_and_count_every_run():
    rounds = [
        [_row("batch", 10, 0.5, runs=2), _row("batch", 100, 4.0), _row("online", 10, 40.0)],
        [_row("batch", 10, 0.4, runs=3), _row("batch", 100, 5.0), _row("online", 10, 38.0)],
        [_row("batch", 10, 0.6, runs=2), _row("batch", 100, 4.5), _row("online", 10, 44.0)],
    ]
    rows = {(r["kind"], r["act"]): r for r in scaling.fastest([r for rs in rounds for r in rs])}
    assert rows["batch", 10]["cpu_s"] == 0.4 and rows["batch", 10]["runs"] == 7
    assert rows["batch", 100]["cpu_s"] == 4.0 and rows["batch", 100]["rounds"] == 3
    assert rows["online", 10]["mean_cpu_ms"] == 38.0 and rows["online", 10]["repeats"] == 3


def test_a_failure_or_a_disagreement_in_any_round_is_kept():
    rows = scaling.fastest(
        [
            _row("batch", 10, 0.4),
            _row("batch", 10, 0.3, agrees=False),
            _row("batch", 30, 1.0),
            _row("batch", 30, 9.0, ok=False),
            _row("online", 10, 30.0, agrees=False),
            _row("online", 10, 20.0),
        ]
    )
    by = {(r["kind"], r["act"]): r for r in rows}
    assert by["batch", 10]["agrees_with_baseline"] is False
    assert by["batch", 30]["ok"] is False
    assert by["online", 10]["agrees_with_batch"] is False


def _cut(row, cpu, steps=None):
    steps = steps or [10_000] * (len(cpu) - 1) + [0]
    return {**row, "seg_steps": steps, "seg_cpu": cpu, "seg_wall": cpu}


def test_segments_take_each_segment_at_its_fastest_round():
    # A slow spell (2x) hits a different segment in each round: every whole run is
    # 4.0 s, the segments' least times add up to 3.0 s.
    rounds = [[1.0, 1.0, 1.0, 0.0], [2.0, 1.0, 0.0, 0.0], [1.0, 2.0, 1.0, 0.0]]
    spells = [[2.0, 1.0, 1.0, 0.0], [1.0, 2.0, 1.0, 0.0], [1.0, 1.0, 2.0, 0.0]]
    rows = scaling.fastest([_cut(_row("batch", 30, sum(c)), c) for c in spells])
    (row,) = rows
    assert row["cpu_s"] == 4.0 and row["cpu_s_seg"] == 3.0 and row["wall_s_seg"] == 3.0
    assert "seg_cpu" not in row  # the merged row keeps the sums, not the segments
    # Rounds cut differently (another machine's batches) are not merged segment-wise.
    odd = _cut(_row("batch", 30, 2.0), rounds[1], steps=[10_000, 10_000, 5, 0])
    (row,) = scaling.fastest([_cut(_row("batch", 30, 4.0), spells[0]), odd])
    assert row["cpu_s"] == 2.0 and "cpu_s_seg" not in row
    online = [_cut(_row("online", 2, 1e3 * sum(c) / 2), c, steps=[5, 5]) for c in ([1, 3], [3, 1])]
    (row,) = scaling.fastest(online)
    assert row["mean_cpu_ms"] == 2000.0 and row["mean_cpu_ms_seg"] == 1000.0


def _series(seg, clean=None):
    rows = []
    for act, whole, cut in [(0, 1.0, 1.0), (10, 2.0, 2.0), (100, 16.0, seg)]:
        r = _row("batch", act, whole)
        r.update(timesteps=1000 + 100 * act, attractors=10 + act, wall_s=whole)
        r.update(cpu_s_seg=cut, wall_s_seg=cut, rss_mb=50.0, setup_timesteps=5, ns_units=0)
        r.update(transitions=0, bindings=0, namespaces=0, load=0.0)
        if clean is not None:
            c = clean if act == 100 else cut
            r.update(cpu_s_clean=c, wall_s_clean=c)
        rows.append(r)
    return rows


def _said(judged, clean, raw):
    return (
        f"Flat in {judged} of 1 series (judged); at the fastest clean run of all runs, "
        f"{clean} of 1; on the raw segment times, {raw} of 1."
    )


def test_the_verdict_judges_the_segments_without_probes():
    # Whole runs: 0.1 s/action at 10 actions, 0.15 at 100 (a slow spell); segments 0.105.
    flat = scaling.markdown(_series(11.5), {**_settings(), "accountings": ["paper"]})
    assert _said(1, 1, 1) in flat
    assert "| 100.00-105.00 (5.0%) |" in flat
    steep = scaling.markdown(_series(16.0), _settings())
    assert "Flat in 0 of 1 series" in steep and "seg_net; bound 10%" in steep


def test_the_verdict_judges_the_clean_times_and_shows_the_raw_beside():
    # The 100-action run's segments all ran in a spell of every round (raw 0.16 s per
    # action); its clean runs cost 0.105: flat on the clean times, not on the raw.
    md = scaling.markdown(_series(16.0, clean=11.5), _settings())
    assert _said(1, 1, 0) in md
    assert "clean_net; bound 10%); fastest clean 5.0%; raw 50.0% (cpu_s_seg_net)" in md
    # And a clean time that grows is judged so, whatever the raw one says.
    md = scaling.markdown(_series(11.5, clean=16.0), _settings())
    assert _said(0, 0, 1) in md


def test_a_segment_is_timed_at_its_fastest_clean_run():
    from host_probe import fastest_clean

    nominal = 1.0
    times = [[1.0, 2.0, 3.0], [0.5, 1.0, 4.0], [2.0, 1.5, 5.0]]
    # Run 1 was fastest on part 0 but in a spell by its probes; no run of part 2 is clean.
    probes = [[1.0, 2.0, 1.9], [1.8, 1.1, 2.0], [1.2, 1.0, 1.5]]
    parts, unconfirmed = fastest_clean(times, probes, nominal)
    assert parts == [1.0, 1.0, 3.0] and unconfirmed == 1


def test_the_expected_fastest_draw_is_exact():
    import itertools
    import statistics

    from host_probe import expected_fastest_draw

    rounds = [[1.0, 3.0], [2.0], [4.0, 5.0, 0.5], []]
    every = [min(d) for d in itertools.product(*[r for r in rounds if r])]
    assert expected_fastest_draw(rounds) == pytest.approx(statistics.mean(every))
    assert expected_fastest_draw([[2.0], [1.5], [3.0]]) == 1.5  # one run a round: the fastest
    assert expected_fastest_draw([[7.0, 7.0]]) == 7.0
    assert expected_fastest_draw([[], []]) == float("inf")


def test_clean_draws_draw_a_clean_run_from_each_round():
    from host_probe import clean_draws

    times = [[1.0, 5.0], [3.0, 6.0], [2.0, 7.0], [0.5, 8.0]]
    probes = [[1.0, 2.0], [1.0, 2.0], [1.0, 2.0], [2.0, 2.0]]  # part 1: no clean run
    rounds = [0, 0, 1, 1]
    parts, unconfirmed = clean_draws(times, probes, rounds, 1.0)
    # Part 0: round 0 draws 1.0 or 3.0, round 1 only 2.0 (0.5 ran in a spell).
    assert parts[0] == pytest.approx((1.0 + 2.0) / 2)
    # Part 1: every run drawn, each round from all of its runs.
    assert parts[1] == pytest.approx((5.0 + 6.0) / 2) and unconfirmed == 1


def test_a_length_with_more_runs_is_judged_on_the_same_draws():
    import random

    from host_probe import clean_draws, fastest_clean

    # The same work, with the same jitter, in 5 rounds: 40 runs a round (a short length)
    # or 1 (a long one), over 400 segments. The fastest of all runs favours the short
    # length by the jitter; a draw a round does not.
    rng = random.Random(7)

    def runs(per_round):
        n = 5 * per_round
        times = [[1.0 + rng.expovariate(10.0) for _ in range(400)] for _ in range(n)]
        return times, [[1.0] * 400] * n, [i // per_round for i in range(n)]

    short, long = runs(40), runs(1)
    fast_short, fast_long = (sum(fastest_clean(t, p, 1.0)[0]) for t, p, _ in (short, long))
    draw_short, draw_long = (sum(clean_draws(t, p, r, 1.0)[0]) for t, p, r in (short, long))
    assert fast_long / fast_short > 1.015
    assert draw_long / draw_short == pytest.approx(1.0, abs=0.004)


def test_probes_around_a_span_are_the_slower_of_the_neighbours():
    import math

    from host_probe import Probes

    p = Probes()
    p.samples = [(0.0, 1.0), (1.0, 2.0), (2.0, 1.1), (3.0, 1.0)]
    assert p.around([(0.5, 0.9), (1.5, 2.5), (2.2, 2.8), (3.5, 4.0)]) == [2.0, 2.0, 1.1, math.inf]
    assert p.nominal() == 1.0


def _probed_round(cpu, probe):
    row = _cut(_row("batch", 30, sum(cpu)), cpu)
    row.update(runs_cpu=[cpu], runs_wall=[cpu], runs_probe=[probe], probe_nominal_s=min(probe))
    return row


def test_rounds_keep_each_segment_at_its_fastest_clean_run_and_say_how_much_was_not():
    # Round 2 ran in a spell throughout (its probes at 1.8x): its segments are not
    # taken, though faster on segment 1 (a misreading the probe cannot tell apart).
    fast, spell = [1.0, 1.0, 1.0, 0.0], [1.8, 0.9, 1.8, 0.0]
    rows = [
        _probed_round(fast, [1.0, 1.0, 1.0, 1.0]),
        _probed_round(spell, [1.8, 1.8, 1.8, 1.8]),
        _probed_round([1.0, 1.0, 2.0, 0.0], [1.0, 1.0, 2.0, 1.0]),
    ]
    (row,) = scaling.fastest(rows)
    assert row["cpu_s_seg"] == pytest.approx(2.9) and row["cpu_s_clean"] == pytest.approx(3.0)
    # One run a round: the expected fastest of a draw a round is the fastest clean run.
    assert row["cpu_s_draw"] == pytest.approx(3.0)
    assert row["unconfirmed"] == 0.0 and row["clean_share"] == pytest.approx(7 / 12)
    assert row["round_spread_raw"] == pytest.approx(4.5 / 3.0 - 1)
    # Segments 0-2 have unclean runs: 1.8/1.0, 0.9/1.0 and 1.8/1.0 at their fastest.
    assert row["unclean_over_clean"] == pytest.approx(1.8)
    assert "runs_cpu" not in row  # the merged row keeps the sums, not the runs
    # With no clean run of segment 2 it is taken at its fastest and counted.
    rows[0]["runs_probe"] = [[1.0, 1.0, 1.9, 1.0]]
    (row,) = scaling.fastest(rows)
    assert row["cpu_s_clean"] == pytest.approx(3.0)
    assert row["unconfirmed"] == pytest.approx(1.0 / 3.0)


def test_online_lengths_are_judged_on_the_same_runs():
    # Each round ran the whole demonstration once (its first 2 actions: 2.0, 2.0), then
    # shorter runs of those 2 actions with the process warm (1.0). The judged times take
    # the first run of each round; the fastest clean run of all takes the warm ones.
    rows = []
    for first in (2.0, 2.2):
        r = _cut(_row("online", 2, 1e3 * first), [first, first], steps=[5, 5])
        runs = [[first, first], [1.0, 1.0], [1.0, 1.0]]
        r.update(runs_cpu=runs, runs_wall=runs, runs_probe=[[1.0, 1.0]] * 3)
        r.update(probe_nominal_s=1.0, same_runs=1)
        rows.append(r)
    (row,) = scaling.fastest(rows)
    assert row["mean_cpu_ms_draw"] == pytest.approx(2000.0)
    assert row["mean_cpu_ms_clean"] == pytest.approx(1000.0)


def test_a_batch_run_is_cut_into_the_windows_batches(monkeypatch):
    from neuroceril.vm.machine import PROGRESS_BATCH

    monkeypatch.setattr(scaling, "MIN_MEASURED_S", 0.0)
    row = scaling.batch_task(("discards", 3, "paper", "emulated", 1))
    steps = row["seg_steps"]
    # The window's batches: whole ones, the last shorter, and the Python around them.
    assert all(s == PROGRESS_BATCH for s in steps[:-2]) and 0 < steps[-2] <= PROGRESS_BATCH
    assert steps[-1] == 0
    # They hold the counted window (from `begin`) and no more than the setup besides.
    assert row["timesteps"] <= sum(steps) <= row["timesteps"] + row["setup_timesteps"]
    assert sum(row["seg_cpu"]) == pytest.approx(row["cpu_s"], rel=1e-9)
    assert min(row["seg_cpu"][:-1]) > 0
    # Every run's segments are kept with their probes, for `fastest` to choose among.
    assert len(row["runs_cpu"]) == row["runs"] and len(row["runs_probe"][0]) == len(steps)
    assert all(0 < p < 0.1 for p in row["runs_probe"][0]) and row["probe_nominal_s"] > 0


def test_probing_is_kept_out_of_a_batch_runs_window(monkeypatch):
    import host_probe

    monkeypatch.setattr(scaling, "MIN_MEASURED_S", 0.0)
    monkeypatch.setattr(host_probe, "PROBE_EVERY_S", 0.0)  # a probe at every batch
    slow = host_probe.probe

    def probe():
        time.sleep(0.002)
        return slow()

    monkeypatch.setattr(host_probe, "probe", probe)
    row = scaling.batch_task(("discards", 3, "paper", "emulated", 1))
    probes = len(row["seg_steps"]) * 0.002
    # The window's wall time holds no probe: less than the run's by their sleeps.
    assert row["wall_s"] < row["total_wall_s"] - probes
    assert sum(row["seg_wall"]) == pytest.approx(row["wall_s"], rel=1e-9)
    assert max(row["seg_wall"]) < 0.5 * probes + max(row["seg_cpu"]) + 0.01


def _settings():
    return {
        "lengths": [10, 100],
        "shapes": ["towers"],
        "accountings": ["paper"],
        "machine": "test",
        "repeat": 1,
        "max_covers": 10,
    }


def test_each_round_runs_the_tasks_in_another_seeded_order():
    tasks = [("discards", n, "paper", "neural", 1) for n in range(12)]
    first, second, third = (scaling.round_order(tasks, k) for k in range(3))
    assert first == tasks and sorted(second) == sorted(tasks) == sorted(third)
    assert second != tasks and third != second
    assert scaling.round_order(tasks, 2) == third  # seeded: the same order every time


def test_online_is_summarised_after_whole_tasks_as_batch_is(monkeypatch):
    # A drawer task is 14 or 10 actions: at 10 and 30 actions the mean would stop inside
    # a task and be 6% apart; after whole tasks (14 and 38, the batch demonstrations)
    # it is the same cost.
    monkeypatch.setattr(scaling, "MIN_MEASURED_S", 0.0)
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


def test_host_drift_finds_a_cores_slow_share_and_factor():
    import host_drift

    # A quarter of the bins in a spell at 2x, the rest at the nominal with some jitter.
    times = [0.001 * (1.0 + 0.01 * (k % 3)) for k in range(30)] + [0.002] * 10
    got = host_drift.summary(times)
    assert got["nominal_ms"] == pytest.approx(1.0)
    assert got["slow_share"] == pytest.approx(0.25) and got["slow_factor"] == pytest.approx(2.0)
    assert host_drift.summary([0.001] * 8)["slow_share"] == 0.0
