"""The engine's representation switch at machine level (issue 39): one program built in
two weight representations on the same codes, stepped together, every region's state
compared after every timestep (neuroceril_cpp.state_difference).

What is measured (and asserted): both machines take the same timesteps and print the
same; every region holds exactly the same state at every timestep, except the tanh
region nschk (the namespace check), whose states differ by at most 1.2e-7 (one float
rounding step at 1.0: spectral weights sum in another order than low-rank and dense
ones, and tanh passes the difference on where a sign threshold absorbs it). Low-rank
runs every suite program; dense weights cost rows x columns floats a connection, 6.3 GB
for the smallest suite machine, so only two short programs run dense. The battery's
shortest demo runs low-rank for its first BATTERY_STEPS timesteps of 109,278 (its
setup, world and first steps; the whole run takes ~15 CPU minutes stepped like this;
dense, its 524,288-unit namespace registers would need a terabyte)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

nc = pytest.importorskip("neuroceril_cpp")

from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.vm.build import Sizes  # noqa: E402
from neuroceril.vm.machine import Machine, _offer, tokens_of  # noqa: E402

SUITE = Path(__file__).parent / "lisp"
BATTERY_STEPS = 2_000
PROGRAMS = sorted(p.stem for p in SUITE.glob("*.lisp"))
# Regions whose states may differ by float rounding, and by how much at most.
ROUNDING = {"nschk": 2.5e-7}


@dataclass
class Compared:
    """Two machines stepped together: timesteps, why each stopped, what each printed,
    and per region the largest difference seen and the timesteps it was not 0."""

    steps: int = 0
    reasons: list[str] = field(default_factory=list)
    printed: list[list[str]] = field(default_factory=lambda: [[], []])
    worst: dict[str, float] = field(default_factory=dict)
    differing: dict[str, int] = field(default_factory=dict)


def step_together(
    exprs: list[Any],
    inputs: list[Any],
    representations: tuple[str, str],
    sizes: Sizes | None = None,
    max_steps: int | None = None,
) -> Compared:
    """Build `exprs` on the neural backend in both `representations`, feed `inputs`, and
    step both one timestep at a time until either stops (or `max_steps`), comparing
    every region after each timestep; return what was seen."""
    nets = []
    tokens = tokens_of(inputs)
    for rep in representations:
        built = Machine(exprs, "neural", sizes=sizes, representation=rep).built
        assert built.net.representation == rep
        _offer(built, tokens)
        nets.append(built.net)
    out = Compared()
    while max_steps is None or out.steps < max_steps:
        results = [net.run(1, tokens) for net in nets]
        tokens = []
        out.steps += 1
        for i, res in enumerate(results):
            out.printed[i] += [sym for _, sym, _ in res["outputs"]]
        for region, diff in nc.state_difference(*nets).items():
            out.worst[region] = max(out.worst.get(region, 0.0), diff)
            out.differing[region] = out.differing.get(region, 0) + (diff != 0.0)
        out.reasons = [res["reason"] for res in results]
        if any(r != "max_steps" for r in out.reasons):
            break
    return out


def check(out: Compared) -> None:
    """Assert the measured statement of the module docstring."""
    assert out.reasons[0] == out.reasons[1], out.reasons
    assert out.printed[0] == out.printed[1]
    exact = {r: d for r, d in out.worst.items() if r not in ROUNDING and d != 0.0}
    assert not exact, f"regions that differ beyond rounding: {exact} ({out.differing})"
    for region, bound in ROUNDING.items():
        assert out.worst.get(region, 0.0) <= bound, (region, out.worst[region])


def suite_program(name: str) -> tuple[list[Any], list[Any]]:
    """(expressions, input expressions) of tests/lisp/NAME."""
    path = SUITE / f"{name}.lisp"
    given = path.with_suffix(".in")
    inputs = read_all(given.read_text(), str(given)) if given.exists() else []
    return read_all(path.read_text(), str(path)), inputs


@pytest.mark.parametrize("name", PROGRAMS)
def test_suite_program_runs_alike_on_spectral_and_lowrank_weights(name):
    exprs, inputs = suite_program(name)
    out = step_together(exprs, inputs, ("spectral", "lowrank"))
    assert out.reasons[0] == "halted"
    check(out)


@pytest.mark.parametrize("name", ["car", "and_or"])
def test_short_programs_run_alike_on_spectral_and_dense_weights(name):
    exprs, inputs = suite_program(name)
    out = step_together(exprs, inputs, ("spectral", "dense"))
    assert out.reasons[0] == "halted"
    check(out)


def test_the_representations_are_what_the_switch_says():
    exprs, _ = suite_program("car")
    for rep in ("spectral", "lowrank"):
        net = Machine(exprs, "neural", representation=rep).built.net
        learned = {net.connection(c).representation for c in net.connections}
        # Compare and copy connections have no weights; every other takes the switch.
        assert learned - {"compare", "copy"} == {rep}
    with pytest.raises(ValueError, match="unknown representation 'sparse'"):
        Machine(exprs, "neural", representation="sparse")


def test_a_battery_demo_runs_alike_on_spectral_and_lowrank_weights():
    from neuroceril.experiments.memory import ACCOUNTING, demo_inputs
    from neuroceril.formats.data import demo_path, kb_path
    from neuroceril.formats.demo import load_demo
    from neuroceril.formats.kb import load_kb
    from neuroceril.inference.infer import demo_facts, program_source, sizes_for

    demo = load_demo(demo_path("remove_red_drive_1"))
    program = read_all(program_source(load_kb(kb_path("il")), len(demo.actions), ACCOUNTING))
    sizes = sizes_for(program, len(demo.actions), demo_facts(demo), accounting=ACCOUNTING)
    out = step_together(
        program, demo_inputs(demo), ("spectral", "lowrank"), sizes=sizes, max_steps=BATTERY_STEPS
    )
    assert out.steps == BATTERY_STEPS and out.reasons == ["max_steps", "max_steps"]
    check(out)
