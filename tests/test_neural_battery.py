"""The whole Table 1 battery on the network: alone (with its self-check) and compared with
the emulator step by step, sized by the rule (no rehearsal). About a minute on 2 cores."""

from __future__ import annotations

import pytest
from neuroceril.battery import run_battery


@pytest.fixture(scope="module")
def emulated():
    return {r.demo: r for r in run_battery(progress=False)}


@pytest.mark.parametrize("backend", ["neural", "check"])
def test_every_demo_runs_on_the_network_and_counts_what_the_emulator_counts(backend, emulated):
    rows = run_battery(backend, progress=False, workers=2)
    assert len(rows) == 11
    for r in rows:
        ref = emulated[r.demo]
        # Sized by the rule, no self-check fires and no region decodes wrong...
        assert r.ok and r.error is None, (r.demo, r.reason, r.error)
        # ...the explanation is the emulator's, and the network's own events count what
        # the emulator counts (timesteps, attractors, transitions, bindings).
        assert r.inference.trees == ref.inference.trees, r.demo
        assert (r.timesteps, r.attr, r.transit, r.bindings) == (
            ref.timesteps,
            ref.attr,
            ref.transit,
            ref.bindings,
        ), r.demo
        assert r.inference.run.sizes["mem"] <= 8192  # the rule's sizes, not a rehearsal's
