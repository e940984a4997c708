"""The separated memory layout: long-term memory (what the builder flashed) apart from
short-term memory (what a run learns), on every backend and both codes."""

from __future__ import annotations

import pytest

nc = pytest.importorskip("neuroceril_cpp")

from neuroceril.formats.data import demo_path, kb_path  # noqa: E402
from neuroceril.formats.demo import load_demo  # noqa: E402
from neuroceril.formats.kb import load_kb  # noqa: E402
from neuroceril.formats.reader import read_all  # noqa: E402
from neuroceril.inference.infer import explain  # noqa: E402
from neuroceril.vm.build import Sizes, build  # noqa: E402
from neuroceril.vm.machine import Machine, load, run_source  # noqa: E402

# A program that learns as it goes: a definition, a cons per input, a global rebound.
PROGRAM = """
(defun pair (x) (cons x x))
(var last NIL)
(loop (let ((x (read))) (setq last (pair x)) (print last)))
"""
MEMORY = ("mem_auto", "mem_mem", "ns_val", "ns_chk", "ns_auto", "lex_mem")


def ranks(machine: Machine) -> dict[str, int]:
    net = machine.built.net
    return {c: net.connection(c).rank for c in MEMORY}


def test_a_separated_build_freezes_what_it_flashed_and_a_unified_one_does_not():
    image, cell = load(read_all("(print 'a)"))
    separated = build(image, cell, symbolic=False, layout="separated")
    assert separated.net.separated
    assert all(separated.net.connection(c).frozen for c in MEMORY)
    assert separated.net.connection("mem_auto").long_term_keys == len(
        [s for s in separated.net.region("mem").symbols]
    )
    image, cell = load(read_all("(print 'a)"))
    unified = build(image, cell, symbolic=False)
    assert not unified.net.separated
    with pytest.raises(nc.EngineError, match="unified"):
        unified.net.clear_short_term()
    with pytest.raises(ValueError, match="layout"):
        build(image, cell, symbolic=False, layout="split")


@pytest.mark.parametrize("backend", ["emulated", "neural", "check"])
def test_restart_with_a_cleared_short_term_memory_starts_as_built(backend):
    m = Machine(read_all(PROGRAM), backend, layout="separated")
    built = ranks(m) if backend != "emulated" else None
    first = m.feed(read_all("a b"))
    assert first.output == "(a . a)\n(b . b)\n"
    assert first.mismatch is None
    m.restart()
    if built is not None:
        assert ranks(m) == built  # everything the run learned is gone
    again = m.feed(read_all("c d"))
    assert again.mismatch is None, str(again.mismatch)
    assert again.output == "(c . c)\n(d . d)\n"
    # Metrics count from the first timestep: the second run learned what the first did.
    assert again.metrics["attractors"] == 2 * first.metrics["attractors"]
    assert again.timesteps == 2 * first.timesteps


def test_a_unified_machine_keeps_what_it_learned_across_a_restart():
    m = Machine(read_all(PROGRAM), "neural")
    m.feed(read_all("a b"))
    learned = ranks(m)
    m.restart()
    assert ranks(m) == learned
    assert m.feed(read_all("c")).output == "(c . c)\n"
    assert ranks(m)["mem_auto"] > learned["mem_auto"]


@pytest.mark.parametrize("codes", ["orthogonal", "mixed"])
def test_the_layouts_run_a_program_alike(codes):
    sizes = Sizes(mem=2048, ns=4096, codes=codes)
    src = "(defun f (l) (if l (cons (car l) (f (cdr l))) NIL)) (print (f '(a b c)))"
    out = {
        lay: run_source(src, backend="neural", sizes=sizes, layout=lay)
        for lay in ("unified", "separated")
    }
    assert out["unified"].output == out["separated"].output == "(a b c)\n"
    assert out["unified"].metrics == out["separated"].metrics


def test_mixed_codes_keep_random_cells_and_orthogonal_namespaces():
    image, cell = load(read_all("(print 'a)"))
    sizes = Sizes.for_counts(image, 100, 50, codes="mixed")
    orthogonal = Sizes.for_counts(image, 100, 50, codes="orthogonal")
    random = Sizes.for_counts(image, 100, 50, codes="random")
    assert (sizes.mem, sizes.ns) == (random.mem, orthogonal.ns)
    built = build(image, cell, symbolic=False, sizes=sizes)
    assert not built.net.region("mem").spectral
    assert built.net.region("ns").spectral and built.net.region("bctx").spectral


def test_a_battery_demo_explains_alike_in_both_layouts_and_check_is_clean():
    kb = load_kb(kb_path("il"))
    demo = load_demo(demo_path("remove_red_drive_1"))
    unified = explain(demo, kb, "emulated")
    separated = explain(demo, kb, "check", layout="separated")
    assert separated.run.mismatch is None
    assert separated.ok
    assert separated.trees == unified.trees
    assert separated.run.metrics == unified.run.metrics
