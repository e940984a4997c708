"""benchmarks/common.py: the benchmarks' shared arguments, tables and result files."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import common  # noqa: E402


def test_a_table_aligns_formats_and_escapes_its_cells():
    lines = common.table(["demo", "timesteps", "ok"], [["a|b", 12345, True], ["c", None, False]])
    assert lines == [
        "| demo | timesteps | ok |",
        "|:---|---:|---:|",
        "| a\\|b | 12,345 | yes |",
        "| c | - | no |",
    ]
    assert common.table(["x", "y"], [[1.5, "s"]], "rl")[1] == "|---:|:---|"
    with pytest.raises(ValueError, match="a row of 1 cells under 2 columns"):
        common.table(["x", "y"], [[1]])


def test_a_listed_argument_names_its_flag_when_bad(capsys):
    p = common.parser("A benchmark.", "demo")
    assert common.listed(p, "--lengths", "10, 100,", kind=int) == [10, 100]
    assert common.listed(p, "--backends", "neural", ("emulated", "neural")) == ["neural"]
    with pytest.raises(SystemExit):
        common.listed(p, "--lengths", "10,ten", kind=int)
    assert "--lengths: 'ten' is not a valid int" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        common.listed(p, "--backends", "numpy", ("emulated", "neural"))
    assert "--backends: unknown 'numpy'; expected some of emulated, neural" in (
        capsys.readouterr().err
    )


def test_spread_and_range_ignore_what_is_not_positive():
    assert common.spread([2.0, 3.0, 0.0]) == pytest.approx(0.5)
    assert common.spread([7.0]) == 0.0
    assert common.value_range([100.0, 110.0]) == "100-110 (10.0%)"
    assert common.value_range([]) == "-"


def test_the_median_of_repeated_runs_and_its_load_are_kept():
    calls = []
    result, t = common.median_wall(lambda: calls.append(1) or len(calls), 3)
    assert result == 3 and len(t.runs_s) == 3 and t.median_s in t.runs_s
    assert t.cell().endswith(f"(n=3, load {max(t.load):.1f})")


def test_a_report_says_how_it_was_made_and_writes_one_markdown_and_one_picture(tmp_path):
    report = common.Report("demo", "A question", ["--quick", "--out", str(common.RESULTS)])
    assert report.command() == "python3 benchmarks/demo.py --quick"
    report = common.Report("demo", "A question", ["--out", str(tmp_path)], settings="quick.")
    fig, (ax,) = common.figure(3, 2)
    ax.plot([1, 2], [3, 4])
    path = report.write(tmp_path, ["| a |", "|---|"], "It shows a line; weak: two points.", fig)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.md", "demo.png"]
    md = path.read_text()
    assert md.startswith("# A question\n\n`python3 benchmarks/demo.py --out ")
    assert "Machine: " in md and "load average" in md and "Settings: quick." in md
    assert md.index("| a |") < md.index("![A question](demo.png)") < md.index("It shows")
