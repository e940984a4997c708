"""benchmarks/paired.py: a run and its reference take turns on one core, and the host's
factor over a run's window is the reference's time there over its nominal time."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import paired  # noqa: E402


def test_the_baton_lets_one_thread_run_at_a_time():
    baton, log, running = paired.Baton(), [], []

    def work(me):
        baton.wait(me)
        for _ in range(20):
            running.append(me)
            assert len(running) == 1, "two turns at once"
            log.append(me)
            time.sleep(0.001)
            running.pop()
            baton.hand(me)
        baton.finish(me)

    ref = threading.Thread(target=work, args=("reference",))
    ref.start()
    work("subject")
    ref.join(timeout=10)
    assert not ref.is_alive()
    assert log[:6] == ["subject", "reference"] * 3 and len(log) == 40


def _row(act, spans, ref, mode="batch", rnd=0):
    """A measurement: runs (wall, from_t, to_t) and reference turns (j, wall, t)."""
    runs = [
        {"wall_s": w, "cpu_s": w, "from_t": a, "to_t": b, "timesteps": 100 * act + 50}
        for w, a, b in spans
    ]
    turns = [{"j": j, "wall": w, "cpu": w, "t": t} for j, w, t in ref]
    return {
        "mode": mode,
        "shape": "towers",
        "backend": "emulated",
        "accounting": "paper",
        "act": act,
        "ok": True,
        "runs": runs,
        "reference": turns,
        "load": 0.0,
        "round": rnd,
    }


def test_a_spell_is_divided_out_by_the_reference_beside_it():
    # Turn 0 of the reference costs 1.0 and turn 1 2.0 at the nominal speed. The
    # 100-action run ran in a spell at 2x: its reference turns took twice their time.
    fast = _row(10, [(1.0, 0.0, 10.0)], [(0, 1.0, 1.0), (1, 2.0, 2.0), (0, 1.0, 11.0)])
    slow = _row(
        100, [(19.0, 20.0, 40.0)], [(0, 2.0, 21.0), (1, 4.0, 22.0), (0, 1.0, 50.0), (1, 2.0, 51.0)]
    )
    rows = [fast, slow] + [_row(0, [(0.1, 60.0, 61.0)], [(0, 1.0, 60.5), (1, 2.0, 60.7)])] * 3
    nom = paired.nominal(rows)
    assert nom[("batch", "towers", "emulated", "paper", 0)] == 1.0
    assert paired.host_factor(slow, slow["runs"][0], nom) == pytest.approx(2.0)
    # Turns outside a run's window are not its: the one at t=11 is after the 10-action run.
    assert paired.host_factor(fast, fast["runs"][0], nom) == pytest.approx(1.0)
    by = {m["act"]: m for m in paired.measure(rows)}
    assert by[100]["corrected_s"] == pytest.approx(9.5) and by[100]["wall_s"] == 19.0
    (entry,) = paired.series(paired.measure(rows))
    # Net of length 0 (0.1 s): 0.09 s an action at 10 actions, 0.094 at 100, raw 0.189.
    assert entry["corrected_s"] == pytest.approx([0.09, 0.094])
    assert entry["wall_s"] == pytest.approx([0.09, 0.189])
    assert entry["flat"] and entry["corrected_s_spread"] == pytest.approx(0.094 / 0.09 - 1)
    assert entry["wall_s_spread"] == pytest.approx(0.189 / 0.09 - 1)


def test_the_rounds_spread_is_reported_raw_and_corrected():
    one = _row(10, [(1.0, 0.0, 10.0)], [(0, 1.0, 1.0)], mode="online", rnd=0)
    two = _row(10, [(1.5, 0.0, 10.0)], [(0, 1.5, 1.0)], mode="online", rnd=1)
    (entry,) = paired.series(paired.measure([one, two]))
    assert entry["wall_s_rounds"] == pytest.approx(0.5)
    assert entry["corrected_s_rounds"] == pytest.approx(0.0)
    md = paired.markdown(
        paired.measure([one, two]),
        {
            "lengths": [10],
            "shapes": ["towers"],
            "accountings": ["paper"],
            "rounds": 2,
            "core": 0,
            "machine": "test",
        },
    )
    assert "Flat in 0 of 1 series corrected" in md  # one length shows no trend


@pytest.mark.parametrize("mode", ["batch", "online"])
def test_a_paired_run_does_the_same_work_and_times_only_its_own_turns(monkeypatch, mode):
    from neuroceril.inference.infer import explain
    from scaling import _kb, make

    monkeypatch.setattr(paired, "MIN_SUBJECT_S", 0.0)
    t0 = time.perf_counter()
    row = paired.paired_task((mode, "discards", 3, "paper", "emulated", None, 1))
    elapsed = time.perf_counter() - t0
    (run,) = row["runs"]
    if mode == "batch":
        assert run["timesteps"] == explain(make("discards", 3), _kb()).run.metrics["timesteps"]
    # The reference took turns in the window, and its time is not the run's.
    inside = [t for t in row["reference"] if run["from_t"] < t["t"] <= run["to_t"]]
    assert inside and all(t["wall"] > 0 for t in inside)
    assert 0 < run["wall_s"] < run["to_t"] - run["from_t"] - sum(t["wall"] for t in inside) + 1e-3
    assert run["wall_s"] < elapsed


def test_a_run_with_no_reference_turn_in_it_is_left_out_and_counted():
    row = _row(10, [(1.0, 0.0, 10.0), (3.0, 20.0, 30.0)], [(0, 2.0, 5.0), (0, 1.0, 40.0)])
    (m,) = paired.measure([row])
    assert m["unpaired"] == 1 and m["wall_s"] == 2.0
    assert m["corrected_s"] == pytest.approx(0.5) and m["factor"] == pytest.approx(2.0)
