"""The engine's event summaries (Network.event_counts, Network.lifespans), which the
machine's metrics use, equal the numpy reference computed from the whole event arrays
(machine._metrics_from_events): on both backends, from every window start, from the
print of the window marker, and on an online run whose events are cleared between
feeds. Without the event log (the default) the summaries kept as the events happen give
the same counts, and a window they do not keep is an error, not a wrong count. Likewise
the light gate_counts and region_sizes that a run's result reads instead of stats()."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

nc = pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.vm.machine import Machine, _metrics, _metrics_from_events  # noqa: E402
from test_vm import PROGRAMS  # noqa: E402

if not hasattr(nc.Network, "lifespans"):  # an engine module older than the summaries
    pytest.skip("neuroceril_cpp has no event summaries", allow_module_level=True)

SOURCES = dict((p[0], p[1]) for p in PROGRAMS)


@pytest.mark.parametrize("backend", ["emulated", "neural"])
@pytest.mark.parametrize("name", ["closure", "reverse"])
def test_summaries_equal_the_reference_from_every_window_start(name, backend):
    machine = Machine(read_all(SOURCES[name]), backend, record_events=True)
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
    from neuroceril.formats.data import demo_path, kb_path
    from neuroceril.formats.demo import load_demo
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import OnlineInference

    demo, kb = load_demo(demo_path("remove_red_drive_1")), load_kb(kb_path("il"))
    online = OnlineInference(kb, demo.objects, "emulated")
    net = online.machine.built
    net.net.record_events = True  # from the first action's feed on, which clears first
    seen = 0
    for action in demo.actions[:6]:
        online.observe(action)
        got, ref = _metrics(net), _metrics_from_events(net)
        assert got == ref
        seen += got[0]["attractors"]
    assert seen > 0


# A program that counts from a marker it prints, as the inference program does.
MARKED = """
(defun f (x) (cons x x))
(f 1)
(print '<begin>)
(f 2) (f 3)
(print (f 4))
"""


@pytest.mark.parametrize("backend", ["emulated", "neural"])
def test_the_marked_window_starts_at_the_print_of_begin(backend):
    with_log = Machine(read_all(MARKED), backend, record_events=True)
    res = with_log.feed([])
    net = with_log.built.net
    begin = res.metrics["setup_timesteps"]
    assert begin > 0 and net.marked_since == begin
    got, ref = _metrics(with_log.built, begin), _metrics_from_events(with_log.built, begin)
    assert got == ref and got[0]["attractors"] > 0
    # The same run without the log: the same metrics, from the summaries alone.
    bare = Machine(read_all(MARKED), backend)
    res2 = bare.feed([])
    assert len(bare.built.net.events()["t"]) == 0
    assert (res2.metrics, res2.lifespans) == (res.metrics, res.lifespans)
    assert _metrics(bare.built, begin) == got
    assert _metrics(bare.built, 0) == _metrics_from_events(with_log.built, 0)


def test_a_window_without_summary_or_log_is_an_error():
    machine = Machine(read_all(MARKED), "emulated")
    res = machine.feed([])
    net, begin = machine.built.net, res.metrics["setup_timesteps"]
    for since in (1, begin - 1, begin + 1):
        with pytest.raises(ValueError, match="record_events"):
            net.event_counts(since)
        with pytest.raises(ValueError, match="record_events"):
            net.lifespans("mem_auto", since)
    # Lifespans are kept for the tracked connection only.
    with pytest.raises(ValueError, match="not tracked"):
        net.lifespans("ns_auto", 0)
    net.clear_events()
    assert net.marked_since == -1 and sum(c[0] for c in net.event_counts(0).values()) == 0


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
