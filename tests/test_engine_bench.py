"""benchmarks/engine_bench.py: a speed-up target is met on the bytes an operation reads,
whatever its time says."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("numpy")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import engine_bench  # noqa: E402


def _row(k: int, fewer: float, faster: float) -> dict:
    row = {"n": 4096, "k": k, "mode": "auto", "representation": "dense", "bytes": 1e8}
    for op in ("activation", "learn", "converge"):
        row[f"fewer_bytes_{op}"] = fewer
        row[f"speedup_{op}"] = faster
    return row


def _targets(rows: list[dict]) -> dict[str, dict]:
    R = {"numpy": [{"n": 4096}], "sequential": []}
    got = engine_bench.targets(R, {"rows": rows, "fits": {}})
    return {t["target"].split(",")[1].strip(): t for t in got if "fewer bytes" in t["target"]}


def test_a_speed_up_is_judged_on_bytes_read_and_timed_only_as_context():
    # Fewer bytes but slower on this host (a busy moment): met.
    met = _targets([_row(500, 12.0, 0.5), _row(1000, 11.0, 0.8)])
    assert met["activation"]["met"] and met["learn"]["met"]
    assert met["activation"]["value"] == (
        "min 11.0x (at K=1000); timed speed-up min 0.5x (context)"
    )
    # Much faster but reading nearly as much as dense: not met.
    unmet = _targets([_row(500, 5.0, 50.0)])
    assert not unmet["activation"]["met"] and not unmet["converge"]["met"]


def test_the_bytes_an_operation_reads_are_dense_over_low_rank():
    n, rank = 4096, 100
    touched = engine_bench.lowrank_bytes_touched(n, n, rank)
    # float U (n x rank) and two bit planes of n bits per term.
    assert touched == 4 * n * rank + 16 * (n // 64) * rank
    R = {
        "stream": {"stream_GBps": 10.0},
        "numpy": [
            {
                "n": n,
                "activation_s": 1e-2,
                "learn_s": 3e-2,
                "converge_s": 2e-2,
                "converge_per_iter_s": 1e-2,
            }
        ],
        "engine": [
            {
                "n": n,
                "k": rank,
                "mode": "auto",
                "representation": "lowrank",
                "rank": rank,
                "activation_s": 1e-3,
                "learn_s": 1e-3,
                "converge_s": 2e-3,
                "converge_per_iter_s": 1e-3,
            }
        ],
    }
    (row,) = engine_bench.analyse(R)["rows"]
    assert row["fewer_bytes_activation"] == pytest.approx(4 * n * n / touched)
    assert row["fewer_bytes_learn"] == pytest.approx(3 * row["fewer_bytes_activation"])
    assert row["speedup_activation"] == pytest.approx(10.0)
