"""Engine damage and converge's memo (issue 39), through the Python bindings: a lesion
removes the fraction of synapses asked for, on every representation and on the
machine's memory connections, and converge never takes another budget's result."""

from __future__ import annotations

import numpy as np
import pytest

nc = pytest.importorskip("neuroceril_cpp")

from neuroceril.experiments.memory import MEMORY_CONNECTIONS, lesion_memory  # noqa: E402
from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.vm.machine import Machine  # noqa: E402

# The degradation experiment's levels, and 3%: before issue 39 the engine removed
# round(fraction x 16) of 16 colour classes, so all but 5% (which removed 6.25%) were
# undamaged runs.
LEVELS = (0.005, 0.01, 0.02, 0.03, 0.05)


def orthogonal_memory(representation: str, n: int = 512) -> tuple[object, object]:
    """A network with one auto connection on an n-unit orthogonal-code region holding 8
    patterns, in `representation`; return (network, connection)."""
    net = nc.Network(3, representation=representation)
    mem = net.add_region("a", n, code="orthogonal", blocks=2, space="A")
    conn = net.add_connection("auto", "a", "a", kind="auto")
    for k in range(8):
        net.add_symbol("a", f"p{k}")
        mem.set_symbol(f"p{k}")
        net.learn("auto")
    return net, conn


@pytest.mark.parametrize("representation", ["spectral", "lowrank", "dense"])
def test_a_lesion_removes_the_fraction_asked_on_every_representation(representation):
    net, conn = orthogonal_memory(representation)
    assert conn.representation == representation
    n = 512
    x = net.region("a").output.copy()
    intact = net.compute("auto").copy()
    for level in LEVELS:
        conn.set_lesion(level, 11)
        info = conn.lesion
        # Every target unit loses round(level x n) synapses; fraction() counts the removed
        # ones that exist (an auto connection has no self-synapse).
        assert info["per_unit"] == round(level * n)
        assert info["synapses"] == n * (n - 1)
        assert conn.lesioned == pytest.approx(info["removed"] / info["synapses"])
        assert abs(conn.lesioned - level) <= 1 / n, (level, conn.lesioned)
        net.region("a").set_output(x)
        assert not np.allclose(net.compute("auto"), intact)  # it removed something
    conn.set_lesion(0.0)
    assert conn.lesioned == 0.0
    net.region("a").set_output(x)
    np.testing.assert_allclose(net.compute("auto"), intact, rtol=0, atol=1e-5)


def test_a_fraction_below_half_a_synapse_per_unit_is_refused_not_dropped():
    _, conn = orthogonal_memory("spectral", 256)
    with pytest.raises(ValueError, match=r"connection 'auto'.*rounds to none"):
        conn.set_lesion(0.001, 1)  # 0.256 synapses per target unit
    with pytest.raises(ValueError, match=r"connection 'auto'.*\[0, 1\]"):
        conn.set_lesion(1.5, 1)
    assert conn.lesioned == 0.0


def test_the_memory_experiment_lesions_each_memory_connection_by_the_fraction_asked():
    # The smallest suite-sized machine: the connections the degradation experiment damages.
    net = Machine(read_all("(print 'a)"), "neural").built.net
    for level in LEVELS:
        removed = lesion_memory(net, level, seed=0)
        assert set(removed) == set(MEMORY_CONNECTIONS)
        for c, fraction in removed.items():
            sources = sum(net.region(s).size for s in net.connection(c).sources)
            assert abs(fraction - level) <= 1 / sources, (c, level, fraction)
    lesion_memory(net, 0.0, seed=0)
    assert all(net.connection(c).lesioned == 0.0 for c in MEMORY_CONNECTIONS)


def _memo_network() -> tuple[object, np.ndarray]:
    """An orthogonal auto memory of 8 patterns and a start 40 flips from p0."""
    net, _ = orthogonal_memory("spectral", 256)
    rng = np.random.default_rng(3)
    cue = _pattern(net, "p0")
    cue[rng.choice(256, 40, replace=False)] *= -1
    return net, cue


def _pattern(net: object, symbol: str) -> np.ndarray:
    """The pattern of `symbol` in region a (its state left as it was)."""
    region = net.region("a")
    saved = region.output.copy()
    region.set_symbol(symbol)
    p = region.output.copy()
    region.set_output(saved)
    return p


def test_converge_memo_tells_budgets_apart_across_a_learning_event():
    # Keyed on version x 64 + max_iters, converge(70) and -- one learning event (one
    # weight version) later -- converge(6) shared a key, and the second returned the
    # first one's end.
    memoised, start = _memo_network()
    fresh, _ = _memo_network()
    memoised.region("a").set_output(start)
    assert memoised.converge("auto", 70) > 1  # moved, so the memo keeps it
    stale = memoised.region("a").output.copy()
    np.testing.assert_array_equal(stale, _pattern(memoised, "p0"))
    for net in (memoised, fresh):
        net.region("a").set_output(start)
        net.learn("auto")
        net.region("a").set_output(start)
    iters = memoised.converge("auto", 6)
    want = fresh.converge("auto", 6)
    end = fresh.region("a").output
    assert not np.array_equal(end, stale), "the learning event changed nothing: no test"
    np.testing.assert_array_equal(memoised.region("a").output, end)
    assert iters == want
