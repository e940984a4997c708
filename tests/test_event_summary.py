"""The engine's one-pass event summaries (Network.event_counts, Network.lifespans), which
the machine's metrics use, equal the numpy reference computed from the whole event
arrays (machine._metrics_from_events): on both backends, from every window start, and
on an online run whose events are cleared between feeds. Likewise the light gate_counts
and region_sizes that a run's result reads instead of stats()."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

nc = pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from neuroceril.reader import read_all  # noqa: E402
from neuroceril.vm.machine import Machine, _metrics, _metrics_from_events  # noqa: E402
from test_vm import PROGRAMS  # noqa: E402

if not hasattr(nc.Network, "lifespans"):  # an engine module older than the summaries
    pytest.skip("neuroceril_cpp has no event summaries", allow_module_level=True)

SOURCES = dict((p[0], p[1]) for p in PROGRAMS)


@pytest.mark.parametrize("backend", ["emulated", "neural"])
@pytest.mark.parametrize("name", ["closure", "reverse"])
def test_summaries_equal_the_reference_from_every_window_start(name, backend):
    machine = Machine(read_all(SOURCES[name]), backend)
    machine.feed([])
    built = machine.built
    ev = built.net.events()
    assert len(ev["t"]) > 0
    ts = sorted(set(ev["t"].tolist()))
    # The window's start: before every event, at an event, between events, past all.
    for since in [0, ts[0], ts[len(ts) // 3] + 1, ts[len(ts) // 2], ts[-1], ts[-1] + 1]:
        got, ref = _metrics(built, since), _metrics_from_events(built, since)
        assert got == ref, since
    counts = built.net.event_counts(0)
    assert sum(c[0] for c in counts.values()) == int((ev["kind"] == 0).sum())
    assert sum(c[2] for c in counts.values()) == int((ev["kind"] == 1).sum())
    assert _metrics(built, ts[-1] + 1) == (dict.fromkeys(got[0], 0), [])


def test_summaries_on_an_online_run_with_events_cleared_between_feeds():
    # Online inference clears the events before each feed: the patterns of a window
    # were first learned in earlier ones, whose retrievals must not count there.
    from neuroceril.data import demo_path, kb_path
    from neuroceril.demo import load_demo
    from neuroceril.infer import OnlineInference
    from neuroceril.kb import load_kb

    demo, kb = load_demo(demo_path("remove_red_drive_1")), load_kb(kb_path("il"))
    online = OnlineInference(kb, demo.objects, "emulated")
    net = online.machine.built
    seen = 0
    for action in demo.actions[:6]:
        online.observe(action)
        got, ref = _metrics(net), _metrics_from_events(net)
        assert got == ref
        seen += got[0]["attractors"]
    assert seen > 0


def test_lifespans_rejects_an_unknown_connection():
    machine = Machine(read_all(SOURCES["closure"]), "emulated")
    with pytest.raises(KeyError):
        machine.built.net.lifespans("no_such_connection", 0)


def test_gate_counts_and_region_sizes_equal_what_stats_and_regions_give():
    machine = Machine(read_all(SOURCES["reverse"]), "neural")
    machine.feed([])
    net = machine.built.net
    assert net.gate_counts() == net.stats()["gates"]
    assert sum(net.gate_counts().values()) > 0
    assert net.region_sizes() == {r: net.region(r).size for r in net.regions}
