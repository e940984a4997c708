"""The Table 1 battery: CSV/markdown outputs, figures, fits and the memory-load analysis."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

if __name__ == "__main__":  # run as a script (--pin): the repository's sources
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
from neuroceril.experiments.battery import (  # noqa: E402
    CSV_COLUMNS,
    linear_fit,
    memory_load,
    peak_living_ratio,
    peak_working_set,
)
from neuroceril.formats.paper import TABLE1  # noqa: E402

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
# Per demo and accounting, the counts a run must give, exactly: a change to the program,
# the machine or the accounting that moves any of them shows as a diff of this file
# (regenerate it with `python3 tests/test_battery.py --pin` and explain the diff).
PINNED = Path(__file__).parent / "data" / "table1_counts.csv"
PINNED_COLUMNS = (
    "demo", "accounting", "act", "interp", "timesteps", "setup_timesteps", "attractors",
    "transitions", "bindings", "namespaces", "peak_alive",
)  # fmt: skip


def pinned_record(r) -> dict[str, object]:
    """A battery Row as a line of the pinned table."""
    m = r.inference.run.metrics
    return {
        "demo": r.demo,
        "accounting": r.accounting,
        "act": r.act,
        "interp": r.interp,
        "timesteps": r.timesteps,
        "setup_timesteps": r.setup_timesteps,
        "attractors": r.attr,
        "transitions": r.transit,
        "bindings": r.bindings,
        "namespaces": int(m["namespaces"]),
        "peak_alive": peak_working_set(r.lifespans).living,
    }


def read_pinned() -> dict[tuple[str, str], dict[str, str]]:
    with open(PINNED, newline="") as f:
        return {(rec["demo"], rec["accounting"]): rec for rec in csv.DictReader(f)}


@pytest.fixture(scope="module")
def battery(tmp_path_factory):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.experiments.battery import run_battery

    out = tmp_path_factory.mktemp("battery")
    return run_battery("emulated", out=out, progress=False), out


def test_rows_follow_table1_in_both_accountings_and_every_run_succeeds(battery):
    rows, _ = battery
    assert [(r.accounting, r.demo) for r in rows] == [
        (a, p.demo) for a in ("paper", "lean") for p in TABLE1
    ]
    assert all(r.ok for r in rows)
    for r in rows:
        assert (r.act, r.interp) == (r.paper.act, r.paper.interp)
        assert len(r.lifespans) == r.attr  # one lifespan per attractor learned


def test_the_machine_plans_every_demo_for_its_own_world(battery):
    # imitation on the machine that has just explained: in the demonstrated world the
    # plan is as long as the demonstration, and the simulator finds its goal reached
    rows, out = battery
    paper = [r for r in rows if r.accounting == "paper"]
    assert all(r.planning is not None for r in paper)
    assert all(r.planning is None for r in rows if r.accounting == "lean")
    for r in paper:
        assert r.planning.goal_reached and r.planning.error is None, r.demo
        assert r.planning.commands == r.act, r.demo
        assert r.planning.timesteps > 0 and r.planning.inference_timesteps > 0
    assert "## Planning on the machine" in (out / "table1.md").read_text()


def test_every_count_equals_the_pinned_table(battery):
    rows, _ = battery
    pinned = read_pinned()
    assert set(pinned) == {(r.demo, r.accounting) for r in rows}
    for r in rows:
        want = {
            k: int(v) if k not in ("demo", "accounting") else v
            for k, v in pinned[(r.demo, r.accounting)].items()
        }
        assert pinned_record(r) == want, (r.demo, r.accounting)


def test_the_timesteps_count_the_window_of_the_memories(battery):
    # The table's timesteps start where the memory counts start (the inference's
    # `begin`); the setup before it is apart, and together they are the whole run.
    rows, _ = battery
    for r in rows:
        run = r.inference.run
        assert r.timesteps + r.setup_timesteps == run.timesteps
        assert r.setup_timesteps == run.metrics["setup_timesteps"] > 0
        assert min(b for b, _ in r.lifespans) >= r.setup_timesteps
        assert max(d for _, d in r.lifespans) <= run.timesteps


def test_the_accountings_differ_where_they_should(battery):
    # The paper accounting learns its timeline, one table (an attractor) per timepoint,
    # and keeps the explanation for its TRACE, so more memories are alive at once. Its
    # records are structures as large as the lean program's names: the same
    # transitions. The explanations are the same.
    rows, _ = battery
    paper = {r.demo: r for r in rows if r.accounting == "paper"}
    lean = {r.demo: r for r in rows if r.accounting == "lean"}
    for name, p in paper.items():
        q = lean[name]
        assert p.inference.trees == q.inference.trees
        assert p.attr == q.attr + p.act + 1, name  # timepoints t0 .. t_act
        assert p.transit == q.transit, name
        assert peak_working_set(p.lifespans).living > peak_working_set(q.lifespans).living


def test_csv_has_both_accountings_side_by_side_and_the_published_row(battery):
    rows, out = battery
    with open(out / "table1.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames or ()) == CSV_COLUMNS
        records = list(reader)
    assert CSV_COLUMNS[:3] == ("demo", "act", "paper_interp")
    assert "lean_setup_timesteps" in CSV_COLUMNS and CSV_COLUMNS[-1] == "published_bindings"
    assert len(records) == 11
    pinned = read_pinned()
    for rec, paper in zip(records, TABLE1):
        assert rec["demo"] == paper.demo
        assert int(rec["act"]) == int(rec["published_act"]) == paper.act
        assert int(rec["published_timesteps"]) == paper.timesteps
        assert int(rec["published_bindings"]) == paper.bindings
        for acc in ("paper", "lean"):
            pin = pinned[(paper.demo, acc)]
            assert int(rec[f"{acc}_interp"]) == paper.interp
            for col, key in (("timesteps", "timesteps"), ("attr", "attractors"),
                             ("transit", "transitions"), ("bindings", "bindings"),
                             ("setup_timesteps", "setup_timesteps")):  # fmt: skip
                assert rec[f"{acc}_{col}"] == pin[key], (paper.demo, acc, col)


def test_markdown_reports_both_accountings_with_values(battery):
    rows, out = battery
    md = (out / "table1.md").read_text()
    pinned = read_pinned()
    for paper in TABLE1:
        p, q = pinned[(paper.demo, "paper")], pinned[(paper.demo, "lean")]
        side = (
            f"| {paper.task} | {paper.act} / {paper.act} | {paper.interp} / {paper.interp} / "
            f"{paper.interp} | {int(p['timesteps']):,} / {int(q['timesteps']):,} / "
            f"{paper.timesteps:,} | {int(p['attractors']):,} / {int(q['attractors']):,} / "
            f"{paper.attr:,} |"
        )
        assert side in md, side
    assert "## paper: paper accounting (like for like" in md and "## lean: lean accounting" in md
    r = rows[0]
    ratio = f"| {r.timesteps} | {r.paper.timesteps} | {r.timesteps / r.paper.timesteps:.2f} |"
    assert ratio in md
    assert md.count("R² (ours)") == 2 and "(5% of the inference)" in md
    # The memory-load table: each demo's peak of living memories against its total.
    for r in rows:
        pk = peak_working_set(r.lifespans)
        assert 0 < pk.living < pk.total == r.attr
        assert pk.living == int(pinned[(r.demo, r.accounting)]["peak_alive"])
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


def test_figure8_has_a_column_per_accounting(battery, tmp_path):
    from neuroceril.experiments.battery import figure8

    rows, out = battery
    chosen = [r for r in rows if r.demo == "replace_red_with_spare_1"]
    one = figure8(chosen[:1], tmp_path / "one.png")
    two = out / "figure8_replace_red_with_spare_1.png"

    def width(path: Path) -> int:
        return int.from_bytes(path.read_bytes()[16:20], "big")  # the PNG's IHDR width

    assert width(two) == 2 * width(one)


def test_battery_subcommand_prints_the_table_and_takes_a_figure8_demo(tmp_path, capsys):
    pytest.importorskip("neuroceril_cpp")
    from neuroceril.cli import main

    out = tmp_path / "b"
    args = ["battery", "--out", str(out), "--figure8-demo", "remove_red_drive_1", "--no-progress"]
    assert main([*args, "--accounting", "lean"]) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("# Table 1")
    pin = read_pinned()[("remove_red_drive_1", "lean")]
    assert f"| Remove red drive (1) | 7 / 7 | 3 / 3 | {pin['timesteps']} | 353825 |" in cap.out
    assert "Remove red drive (1) (Figure 8's demo), lean: at most " in cap.out
    assert "## paper:" not in cap.out
    assert (out / "table1.md").read_text() in cap.out
    with open(out / "table1.csv", newline="") as f:
        assert next(csv.reader(f))[:3] == ["demo", "act", "lean_interp"]
    for name in ("table1.csv", "figure7.png", "figure8_remove_red_drive_1.png"):
        assert Path(out / name).stat().st_size > 0


def test_battery_subcommand_rejects_an_unknown_figure8_demo(tmp_path, capsys):
    from neuroceril.cli import main

    assert main(["battery", "--out", str(tmp_path), "--figure8-demo", "nope"]) == 2
    assert "unknown demo 'nope'" in capsys.readouterr().err


if __name__ == "__main__" and "--pin" in sys.argv:
    from neuroceril.experiments.battery import run_battery

    rows = run_battery("emulated", progress=False)
    PINNED.parent.mkdir(exist_ok=True)
    with open(PINNED, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(PINNED_COLUMNS))
        w.writeheader()
        w.writerows(pinned_record(r) for r in rows)
    print(f"wrote {PINNED}: {len(rows)} rows")
