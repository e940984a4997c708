"""The whole Table 1 battery, in both accountings, on the network: alone (with its
self-check) and compared with the emulator step by step, sized by the rule (no
rehearsal). About two minutes on 2 cores."""

from __future__ import annotations

import pytest
from neuroceril.experiments.battery import run_battery


@pytest.fixture(scope="module")
def emulated():
    return {(r.demo, r.accounting): r for r in run_battery(progress=False)}


@pytest.mark.parametrize("backend", ["neural", "check"])
def test_every_demo_runs_on_the_network_and_counts_what_the_emulator_counts(backend, emulated):
    # the plans on check only: check runs the network in lockstep with the emulator
    rows = run_battery(backend, progress=False, workers=2, plan=backend == "check")
    assert len(rows) == 22  # 11 demos, paper and lean accountings
    for r in rows:
        ref = emulated[(r.demo, r.accounting)]
        # Sized by the rule, no self-check fires and no region decodes wrong...
        assert r.ok and r.error is None, (r.demo, r.reason, r.error)
        # ...the explanation is the emulator's, and the network's own events count what
        # the emulator counts (timesteps, attractors, transitions, bindings, setup).
        assert r.inference.trees == ref.inference.trees, r.demo
        assert (r.timesteps, r.attr, r.transit, r.bindings, r.setup_timesteps) == (
            ref.timesteps,
            ref.attr,
            ref.transit,
            ref.bindings,
            ref.setup_timesteps,
        ), (r.demo, r.accounting)
        # All of its metrics (namespaces too), its gate counts and its lifespans as well.
        run, want = r.inference.run, ref.inference.run
        assert (run.metrics, run.gates, run.lifespans) == (
            want.metrics,
            want.gates,
            want.lifespans,
        ), (r.demo, r.accounting)
        assert r.inference.run.sizes["mem"] <= 8192  # the rule's sizes, not a rehearsal's
        if r.planning is not None:  # imitation: the network plans what the emulator plans
            assert r.planning.goal_reached and r.planning.commands == r.act, r.demo
            assert (r.planning.timesteps, r.planning.attractors) == (
                ref.planning.timesteps,
                ref.planning.attractors,
            ), r.demo
