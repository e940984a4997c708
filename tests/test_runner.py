"""Runs as tasks (neuroceril.experiments.runner): a local Dask cluster gives the serial results, a
worker that dies has its task run again, and the battery and sweep commands use it."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))

pytest.importorskip("distributed")
import cloudpickle  # noqa: E402
from neuroceril.experiments.runner import run_tasks  # noqa: E402

# Workers cannot import this test module: send its task functions by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

KB = """(schema (grab_from_empty obj)
  (effect (move_arm_and_grasp g obj))
  (effect (release g)
    (eq (prop g 'gripping) 'none)))"""
DEMO = """(demo d (title "t") (objects (g (gripping none)) (b (identity Block)))
  (actions (step (move_arm_and_grasp g b) (change g gripping b))
           (step (release g) (change g gripping none))))"""


def explain_on_check(seed: int) -> tuple:
    """The 2-action demonstration on the check backend: what a run says about itself."""
    from neuroceril.formats.demo import parse_demo
    from neuroceril.formats.kb import parse_kb
    from neuroceril.inference.infer import explain

    inf = explain(parse_demo(DEMO), parse_kb(KB), "check", seed=seed)
    run = inf.run
    return (
        [t.label() for t in inf.trees],
        run.mismatch is None,
        run.timesteps,
        run.metrics,
        run.sizes["ns"],
    )


def die_first(task: tuple[str, int]) -> int:
    """Kill the worker process the first time this task runs (a marker file says so)."""
    marker, value = task
    if not os.path.exists(marker):
        Path(marker).write_text("died once")
        os._exit(3)
    return value * 10


def test_a_two_worker_local_cluster_gives_the_serial_results():
    seeds = [0, 1]
    serial = run_tasks(explain_on_check, seeds, progress=False)
    parallel = run_tasks(explain_on_check, seeds, workers=2, progress=False)
    assert parallel == serial
    assert all(labels == ["grab_from_empty(b)"] and clean for labels, clean, *_ in serial)


def test_a_task_whose_worker_dies_runs_again(tmp_path):
    tasks = [(str(tmp_path / "marker"), 4), (str(tmp_path / "other"), 5)]
    assert run_tasks(die_first, tasks, workers=2, progress=False) == [40, 50]
    assert (tmp_path / "marker").read_text() == "died once"


def test_workers_must_be_positive():
    with pytest.raises(ValueError, match="at least 1"):
        run_tasks(abs, [1], workers=0)


def test_battery_on_two_workers_equals_the_serial_battery():
    from neuroceril.experiments.battery import run_battery

    serial = run_battery(progress=False, plan=False)
    parallel = run_battery(progress=False, workers=2, plan=False)
    keys = ("demo", "act", "interp", "timesteps", "attr", "transit", "bindings", "reason")
    assert [[getattr(r, k) for k in keys] for r in parallel] == [
        [getattr(r, k) for k in keys] for r in serial
    ]
    assert [r.inference.trees for r in parallel] == [r.inference.trees for r in serial]


def test_sweep_reports_where_an_undersized_network_stops(tmp_path):
    from neuroceril.experiments.sweep import run_sweep, sweep_markdown, write_sweep

    # 0.35: since the namespace registers have a block for every name the input brings,
    # at 0.25 of the rule's size the network is refused before its first timestep
    runs = run_sweep(["remove_red_drive_1"], [0.35, 1.0], progress=False)
    small, roomy = runs
    assert small.outcome == "stopped" and small.timestep > 0 and small.region == "nns"
    assert "pattern space 'ns' is full" in small.detail
    assert roomy.outcome == "clean" and roomy.ns > small.ns
    paths = write_sweep(runs, tmp_path)
    assert paths["png"].stat().st_size > 0
    assert "Smallest clean factor: remove_red_drive_1: x1" in sweep_markdown(runs)
