"""The Table 1 battery: CSV/markdown outputs, figures, fits and the memory-load analysis."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from neuroceril.battery import (
    CSV_COLUMNS,
    linear_fit,
    memory_load,
    peak_living_ratio,
    peak_working_set,
)
from neuroceril.paper import TABLE1

PNG = b"\x89PNG\r\n\x1a\n"


# -- memory load on hand-made lifespans (no machine needed) ------------------------------
# (first learned, last retrieved): one long-lived memory, one short, one never retrieved
# after learning, and one learned late.
SPANS = [(0, 10), (2, 5), (3, 3), (6, 20)]


def test_memory_load_counts_total_and_living_at_given_times():
    t, total, living = memory_load(SPANS, [0, 1, 2, 3, 4, 5, 6, 10, 19, 20, 25])
    assert list(t) == [0, 1, 2, 3, 4, 5, 6, 10, 19, 20, 25]
    assert list(total) == [1, 1, 2, 3, 3, 3, 4, 4, 4, 4, 4]
    # living = learned at or before t and retrieved after t; (3, 3) is never living and a
    # memory is dead at its last retrieval
    assert list(living) == [1, 1, 2, 2, 2, 1, 2, 1, 1, 0, 0]


def test_memory_load_default_times_are_the_event_times():
    t, total, living = memory_load(SPANS)
    assert list(t) == [0, 2, 3, 5, 6, 10, 20]
    assert list(total) == [1, 2, 3, 3, 4, 4, 4]
    assert list(living) == [1, 2, 2, 1, 2, 1, 0]


def test_peak_living_ratio_over_the_whole_run_and_after_a_start():
    whole = peak_living_ratio(SPANS)
    assert (whole.ratio, whole.t, whole.living, whole.total) == (1.0, 0, 1, 1)
    late = peak_living_ratio(SPANS, start=3)
    assert late.ratio == pytest.approx(2 / 3) and (late.t, late.living, late.total) == (3, 2, 3)
    # the window's start counts even when nothing happens there
    mid = peak_living_ratio(SPANS, start=4)
    assert (mid.t, mid.living, mid.total) == (4, 2, 3)
    after = peak_living_ratio(SPANS, start=7)
    assert after.ratio == pytest.approx(2 / 4) and after.t == 7


def test_peak_living_ratio_of_no_memories_is_zero():
    assert peak_living_ratio([]).ratio == 0.0
    t, total, living = memory_load([])
    assert len(t) == len(total) == len(living) == 0


def test_linear_fit_recovers_a_line_and_its_r2():
    fit = linear_fit([1, 2, 3, 4], [3, 5, 7, 9])
    assert (fit.slope, fit.intercept, fit.r2) == pytest.approx((2.0, 1.0, 1.0))
    x = np.array([0.0, 1, 2, 3])
    y = np.array([0.0, 2, 1, 3])
    # numpy's correlation coefficient squared is R² for a least-squares line
    assert linear_fit(x, y).r2 == pytest.approx(np.corrcoef(x, y)[0, 1] ** 2)


# -- the battery on the emulated backend -------------------------------------------------
@pytest.fixture(scope="module")
def battery(tmp_path_factory):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.battery import run_battery

    out = tmp_path_factory.mktemp("battery")
    return run_battery("emulated", out=out, progress=False), out


def test_rows_follow_table1_and_every_run_succeeds(battery):
    rows, _ = battery
    assert [r.demo for r in rows] == [p.demo for p in TABLE1]
    assert all(r.ok for r in rows)
    for r in rows:
        assert (r.act, r.interp) == (r.paper.act, r.paper.interp)
        assert min(r.timesteps, r.attr, r.transit, r.bindings) > 0
        assert len(r.lifespans) == r.attr  # one lifespan per attractor learned


def test_csv_has_the_exact_columns_and_the_papers_act_and_interp(battery):
    _, out = battery
    with open(out / "table1.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == CSV_COLUMNS
        records = list(reader)
    assert CSV_COLUMNS == (
        "demo", "act", "interp", "timesteps", "attr", "transit", "bindings",
        "paper_act", "paper_interp", "paper_timesteps", "paper_attr", "paper_transit",
        "paper_bindings",
    )  # fmt: skip
    assert len(records) == 11
    for rec, paper in zip(records, TABLE1):
        assert rec["demo"] == paper.demo
        assert int(rec["act"]) == int(rec["paper_act"]) == paper.act
        assert int(rec["interp"]) == int(rec["paper_interp"]) == paper.interp
        assert int(rec["paper_timesteps"]) == paper.timesteps
        assert int(rec["paper_bindings"]) == paper.bindings


def test_markdown_reports_the_table_ratios_r2_and_memory_load(battery):
    rows, out = battery
    md = (out / "table1.md").read_text()
    for paper in TABLE1:
        act, interp = f"{paper.act} / {paper.act}", f"{paper.interp} / {paper.interp}"
        assert f"| {paper.task} | {act} | {interp} |" in md
    r = rows[0]
    assert f"| {r.timesteps} | {r.paper.timesteps} | {r.timesteps / r.paper.timesteps:.2f} |" in md
    assert "R² (ours)" in md and "R² (paper)" in md
    assert "(5% of the inference)" in md
    # The memory-load table: each demo's peak of living memories against its total.
    for r in rows:
        pk = peak_working_set(r.lifespans)
        assert 0 < pk.living < pk.total == r.attr
        assert f"| {r.title} | {pk.total} | {pk.living} | {pk.ratio:.1%} |" in md


def test_peak_working_set_is_the_most_alive_at_once_over_all_learned():
    pk = peak_working_set(SPANS)
    # SPANS: at most two alive at once, first at t=2; four memories learned in all.
    assert (pk.living, pk.t, pk.total, pk.start) == (2, 2, len(SPANS), 0)
    assert pk.ratio == 2 / len(SPANS)
    assert peak_working_set([]).living == 0


@pytest.mark.parametrize(
    "name",
    ["figure7.png", "figure8_replace_red_with_spare_1.png", "figure6_replace_red_with_spare_1.png"],
)
def test_figures_are_non_empty_pngs(battery, name):
    _, out = battery
    data = (out / name).read_bytes()
    assert data.startswith(PNG) and len(data) > 10_000


def test_battery_subcommand_prints_the_table_and_takes_a_figure8_demo(tmp_path, capsys):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.cli import main

    out = tmp_path / "b"
    args = ["battery", "--out", str(out), "--figure8-demo", "remove_red_drive_1", "--no-progress"]
    assert main(args) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("# Table 1")
    assert "| Remove red drive (1) | 7 / 7 | 3 / 3 |" in cap.out
    assert "Remove red drive (1) (Figure 8's demo): at most " in cap.out
    assert (out / "table1.md").read_text() in cap.out
    for name in ("table1.csv", "figure7.png", "figure8_remove_red_drive_1.png"):
        assert Path(out / name).stat().st_size > 0


def test_battery_subcommand_rejects_an_unknown_figure8_demo(tmp_path, capsys):
    from neuroceril.cli import main

    assert main(["battery", "--out", str(tmp_path), "--figure8-demo", "nope"]) == 2
    assert "unknown demo 'nope'" in capsys.readouterr().err
