"""The network's own counts: on every small program of tests/lisp, what the neural
network counts from its own events and controller (learned attractors, transitions,
bindings, namespaces, the number of times each gate opened, and each attractor's
lifespan) equals what the emulator counts. tests/test_vm.py compares the check
backend's memory metrics; this adds the gate counts and lifespans, and the neural
backend alone, which has no emulator beside it. (The inference program on the CI demo:
tests/test_infer.py.)"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("neuroceril_cpp")

sys.path.insert(0, str(Path(__file__).resolve().parent))
from neuroceril.vm.machine import run_source  # noqa: E402
from test_vm import INPUTS, PROGRAMS  # noqa: E402


@pytest.mark.parametrize("backend", ["neural", "check"])
@pytest.mark.parametrize("name, source, expected", PROGRAMS, ids=[p[0] for p in PROGRAMS])
def test_the_networks_own_counts_equal_the_emulators(name, source, expected, backend):
    emulated = run_source(source, backend="emulated", inputs=INPUTS.get(name))
    run = run_source(source, backend=backend, inputs=INPUTS.get(name))
    assert run.mismatch is None and run.output == expected == emulated.output
    assert run.metrics == emulated.metrics
    assert run.gates == emulated.gates
    assert sum(run.gates.values()) >= run.timesteps > 0
    assert run.lifespans == emulated.lifespans


def test_the_check_backend_counts_on_the_network_not_on_the_emulator():
    # Check steps two networks together: its result must be the neural one's record,
    # not the emulator's. Both records are there, apart; the result is the first.
    from neuroceril.formats.reader import read_all
    from neuroceril.vm.machine import Machine, _metrics

    source = dict((p[0], p[1]) for p in PROGRAMS)["closure"]
    machine = Machine(read_all(source), "check")
    res = machine.feed([])
    neural, emulated = machine.lock.neural, machine.lock.emul
    assert machine.built is neural and not neural.net.symbolic and emulated.net.symbolic
    counted, spans = _metrics(neural)
    assert {k: res.metrics[k] for k in counted} == counted and res.lifespans == spans
    assert _metrics(emulated) == (counted, spans)  # ...which the emulator's equals
    # A record cleared on the network alone shows in the next result: it is the
    # network's that is read.
    neural.net.clear_events()
    again = machine.feed([])
    assert again.metrics["attractors"] == 0 and _metrics(emulated)[0] == counted
