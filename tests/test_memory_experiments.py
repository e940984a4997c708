"""The memory experiments (neuroceril.experiments.memory, benchmarks/memory.py) at their
smallest: the pieces that could fail -- outcomes, the lifetime's clearing, damage, the
sweep's layout, the probe during a run, and the benchmark's output. About a minute on 2
shared cores."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

nc = pytest.importorskip("neuroceril_cpp")

from neuroceril.experiments.memory import (  # noqa: E402
    ACCOUNTING,
    MEMORY_CONNECTIONS,
    _degradation_task,
    _interference_task,
    _lifetime_task,
    observe,
    run_degradation,
    run_interference,
)
from neuroceril.experiments.sweep import _sweep_task  # noqa: E402
from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.kb import load_kb  # noqa: E402
from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.inference.infer import demo_facts, explain, program_source, sizes_for  # noqa: E402
from neuroceril.vm.build import total_units  # noqa: E402
from neuroceril.vm.machine import Machine  # noqa: E402

DEMO = "remove_red_drive_1"
KB = str(kb_path("il"))


@pytest.fixture(scope="module")
def setup():
    kb = load_kb(kb_path("il"))
    demo = load_demo(demo_path(DEMO))
    program = read_all(program_source(kb, len(demo.actions), ACCOUNTING))
    sizes = sizes_for(program, len(demo.actions), demo_facts(demo), accounting=ACCOUNTING)
    return demo, program, sizes, explain(demo, kb, accounting=ACCOUNTING).trees


def test_observe_tells_a_right_run_from_one_a_lesion_stops(setup):
    demo, program, sizes, reference = setup
    ok = observe(Machine(program, "neural", sizes=sizes), demo, reference)
    assert ok.outcome == "right" and ok.timesteps > 0
    damaged = Machine(program, "neural", sizes=sizes)
    for c in MEMORY_CONNECTIONS:
        damaged.built.net.connection(c).set_lesion(0.3, 1)
    out = observe(damaged, demo, reference)
    assert out.outcome in ("stopped", "wrong") and out.detail  # and why
    if out.outcome == "stopped":
        assert out.timestep >= 0 and out.region  # where, from the self-check
    # A right run is judged against the reference: another reference makes it wrong.
    wrong = observe(Machine(program, "neural", sizes=sizes), demo, reference[:-1])
    assert wrong.outcome == "wrong"


def test_a_separated_lifetime_forgets_each_run_and_a_unified_one_accumulates():
    steps = {
        lay: _lifetime_task((lay, (DEMO, DEMO, DEMO), KB, "orthogonal", 0, 0.1, 24))
        for lay in ("unified", "separated")
    }
    for lay, rows in steps.items():
        assert [r.index for r in rows] == [0, 1, 2, 3]
        assert rows[0].outcome.outcome == "built"
        assert all(r.outcome.outcome == "right" for r in rows[1:]), lay
        assert all(r.fixed == 1.0 for r in rows), lay  # every cell still a fixed point
    sep, uni = steps["separated"], steps["unified"]
    # Cleared between runs: the same stored patterns after every demonstration, and the
    # long-term store recalls exactly what it did as built.
    assert len({r.stored for r in sep[1:]}) == 1 and sep[1].stored > sep[0].stored
    assert all(r.long_term == sep[0].long_term for r in sep)
    # Unified: every demonstration adds its memories to the same weights.
    assert uni[1].stored < uni[2].stored < uni[3].stored
    assert uni[3].stored - uni[2].stored == uni[2].stored - uni[1].stored


def test_the_probe_samples_a_run_and_the_long_term_store_holds_still():
    run = _interference_task((DEMO, KB, "separated", 4096, 0.1, 0, 30_000, 40, "orthogonal"))
    assert run.outcome.outcome == "right" and run.cells == 40
    assert len(run.samples) >= 3  # at build, every 30,000 timesteps, at the end
    t = [s.timestep for s in run.samples]
    assert t == sorted(t) and t[0] == 0
    assert run.samples[-1].stored > run.samples[0].stored
    assert len({s.long_term for s in run.samples}) == 1
    with pytest.raises(ValueError, match="batch"):
        _interference_task((DEMO, KB, "unified", 4096, 0.1, 0, 10, 40, "orthogonal"))
    with pytest.raises(ValueError, match="flip"):
        run_interference(DEMO, [4096], flip=1.5, progress=False)


def test_damage_at_zero_changes_nothing_and_bad_damage_is_refused():
    for lay in ("unified", "separated"):
        for kind in ("noise", "lesion"):
            r = _degradation_task((DEMO, KB, lay, kind, 0.0, 0, 60.0))
            assert r.outcome.outcome == "right" and r.flips == 0, (lay, kind)
    noisy = _degradation_task((DEMO, KB, "separated", "noise", 0.05, 0, 60.0))
    assert noisy.flips > 0 and noisy.outcome.outcome != "right"
    with pytest.raises(ValueError, match="damage"):
        _degradation_task((DEMO, KB, "unified", "heat", 0.1, 0, 60.0))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        run_degradation(DEMO, [2.0], [], [0], progress=False)


def test_a_sweep_runs_a_layout_and_counts_the_network_it_built(setup):
    demo, program, _, _ = setup
    facts = demo_facts(demo)
    sizes = sizes_for(program, len(demo.actions), facts, headroom=1.0, accounting=ACCOUNTING)
    r = _sweep_task((DEMO, KB, "neural", "orthogonal", 1.0, 0, "separated", ACCOUNTING))
    assert r.outcome == "clean" and r.layout == "separated"
    built = Machine(program, "neural", sizes=sizes, layout="separated").built.net
    assert r.units == total_units(program, sizes)
    assert r.units == sum(built.region(n).size for n in built.regions)


def _bench():
    path = Path(__file__).resolve().parent.parent / "benchmarks" / "memory.py"
    spec = importlib.util.spec_from_file_location("memory_bench", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_benchmark_writes_every_table_and_figure_of_the_parts_it_ran(tmp_path, capsys):
    bench = _bench()
    assert bench.main(["--out", str(tmp_path), "--parts", "capacity", "--workers", "1",
                       "--quick", "--no-progress"]) == 0  # fmt: skip
    data = json.loads((tmp_path / "capacity.json").read_text())
    assert data["meta"]["wall_s"] > 0 and "load" in data["meta"]
    assert {r["layout"] for r in data["rows"]} == {"unified", "separated"}
    assert (tmp_path / "capacity.png").stat().st_size > 1000
    md = (tmp_path / "memory.md").read_text()
    assert "## Capacity" in md and "capacity.png" in md
    assert "## Lifetime" not in md  # a part not run is not made up
    with pytest.raises(SystemExit):
        bench.main(["--out", str(tmp_path), "--parts", "capacity,speed"])
    assert "unknown part(s) speed" in capsys.readouterr().err


def test_the_sweep_command_takes_a_layout(tmp_path, capsys):
    from neuroceril.cli import main

    args = ["sweep", "--demos", DEMO, "--factors", "1", "--layout", "separated"]
    assert main([*args, "--out", str(tmp_path), "--no-progress"]) == 0
    assert "separated layout" in (tmp_path / "sweep.md").read_text()
    assert "1/1 clean" in capsys.readouterr().out


def test_a_run_cut_by_its_wall_budget_is_undecided_not_wrong():
    """The degradation curve counts a run still going at its wall budget apart (a slower
    machine is not a wrong one) and one past its timestep budget as not right."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    import memory as bench

    def row(layout: str, outcome: str, detail: str = "") -> dict:
        return {
            "kind": "noise",
            "layout": layout,
            "level": 1e-4,
            "outcome": {"outcome": outcome, "detail": detail},
        }

    rows = [
        row("unified", "right"),
        row("unified", "runaway", "3x the undamaged run's timesteps"),
        row("separated", "right"),
        row("separated", "runaway", "still running after 301 s"),
    ]
    curves = bench._curves(rows, "noise")
    assert curves["unified"] == [(1e-4, 1, 2, 0)]
    assert curves["separated"] == [(1e-4, 1, 1, 1)]
    md = bench.md_degradation(rows, {"wall_s": 1.0, "workers": 1, "load": 0.0, "budget_s": 300})
    assert "| separated | 1/1 +1 cut |" in md and "| unified | 1/2 |" in md


def test_the_wall_budget_is_checked_often_enough_to_hold_within_a_tenth(setup, monkeypatch):
    # The budget was checked every 10,000 timesteps: on a network that takes 1 ms a
    # timestep (a lesioned one took up to 10) a 10 s budget was first seen spent at
    # 20 s. Now the batch between checks follows the run's pace, 1/20 of the budget.
    from types import SimpleNamespace

    from neuroceril.experiments import memory

    demo, program, _, reference = setup
    machine = Machine(program, "emulated")
    net = machine.built.net
    start = net.time
    monkeypatch.setattr(memory, "time", SimpleNamespace(perf_counter=lambda: net.time * 1e-3))
    checks = []
    out = observe(machine, demo, reference, progress=checks.append, budget_s=10.0)
    assert out.outcome == "runaway" and "still running after" in out.detail
    assert 10.0 < out.wall <= 11.0 and net.time - start <= 11_000
    assert len(checks) >= 20 and sum(checks) == net.time - start
