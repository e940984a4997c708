"""The C++ engine through its Python bindings (`neuroceril_cpp`)."""

from __future__ import annotations

import numpy as np
import pytest

nc = pytest.importorskip("neuroceril_cpp")


def flip(pattern: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    cue = pattern.copy()
    idx = rng.choice(pattern.size, int(fraction * pattern.size), replace=False)
    cue[idx] *= -1
    return cue


def memory(n: int, seed: int = 0, representation: str = "auto"):
    net = nc.Network(seed)
    mem = net.add_region("mem", n)
    net.add_connection("auto", "mem", "mem", kind="auto", representation=representation)
    return net, mem


def recall_fraction(n: int, k: int, seed: int, use_flash: bool = False) -> float:
    net, mem = memory(n, seed)
    pats = np.stack([net.pattern("mem") for _ in range(k)])
    if use_flash:
        net.flash("auto", pats, pats)
    else:
        for p in pats:
            mem.set_output(p)
            net.learn("auto")
    rng = np.random.default_rng(seed)
    exact = 0
    for p in pats:
        mem.set_output(flip(p, 0.10, rng))
        net.converge("auto")
        exact += np.array_equal(mem.output, p)
    return exact / k


def test_one_step_attractors_recall_exactly_from_ten_percent_flips():
    assert recall_fraction(2048, 2048 // 32, seed=1) == 1.0
    assert recall_fraction(2048, 2048 // 16, seed=2, use_flash=True) == 1.0


def test_recall_degrades_past_capacity():
    below = recall_fraction(1024, 1024 // 32, seed=3)
    beyond = recall_fraction(1024, 1024 // 4, seed=3)
    assert below == 1.0
    assert beyond < 0.6


def test_store_erase_overwrites_old_association():
    net = nc.Network(4)
    a = net.add_region("a", 512)
    b = net.add_region("b", 512)
    net.add_connection("ab", "a", "b")
    x, y_old, y_new = net.pattern("a"), net.pattern("b"), net.pattern("b")
    a.set_output(x)
    b.set_output(y_old)
    net.learn("ab")
    assert np.array_equal(np.sign(net.compute("ab")), y_old)
    b.set_output(y_new)
    net.learn("ab")
    h = net.compute("ab")
    np.testing.assert_allclose(h, y_new, atol=1e-4)
    # Nothing of the old target is left beyond its chance overlap with the new one.
    assert abs(h @ y_old - y_new @ y_old) < 1e-2
    assert net.connection("ab").rank == 1


def test_context_masks_route_one_source_to_different_targets():
    n = 2000
    net = nc.Network(5)
    mem = net.add_region("mem", n)
    ctx = net.add_region("ctx", n, activation="heaviside", lam=0.25)
    net.add_connection("next", "mem", "mem")
    for name in ("car", "cdr"):
        net.add_symbol("ctx", name)
    sources = [net.pattern("mem") for _ in range(12)]
    targets = {(i, c): net.pattern("mem") for i in range(12) for c in ("car", "cdr")}
    for i, src in enumerate(sources):
        for c in ("car", "cdr"):
            mem.set_output(src)
            mem.set_stash(targets[i, c])
            ctx.set_output(ctx.encode(c))
            net.learn("next", src_context="ctx", tgt_stash=True)
    for i, src in enumerate(sources):
        for c in ("car", "cdr"):
            mem.set_output(src)
            ctx.set_output(ctx.encode(c))
            net.activate("next", src_context="ctx")
            mem.cycle()
            assert np.array_equal(mem.output, targets[i, c]), (i, c)


def test_lowrank_and_dense_agree():
    outs = {}
    for rep in ("dense", "lowrank"):
        net = nc.Network(6)
        a = net.add_region("a", 300)
        b = net.add_region("b", 200)
        net.add_connection("ab", "a", "b", representation=rep)
        rng = np.random.default_rng(0)
        for _ in range(50):
            a.set_output(rng.choice([-1.0, 1.0], 300).astype(np.float32))
            b.set_output(rng.choice([-1.0, 1.0], 200).astype(np.float32))
            net.learn("ab")
        assert net.connection("ab").representation == rep
        probe = rng.choice([-1.0, 1.0], 300).astype(np.float32)
        a.set_output(probe)
        outs[rep] = (net.compute("ab"), net.connection("ab").weights())
    np.testing.assert_allclose(outs["dense"][0], outs["lowrank"][0], atol=1e-4)
    np.testing.assert_allclose(outs["dense"][1], outs["lowrank"][1], atol=1e-5)


def test_lowrank_memory_grows_with_patterns_not_n_squared():
    net, mem = memory(8192)
    for _ in range(64):
        mem.set_output(net.pattern("mem"))
        net.learn("auto")
    conn = net.connection("auto")
    assert conn.representation == "lowrank"
    assert conn.rank == 64
    assert conn.bytes < 0.02 * 8192 * 8192 * 4


def test_state_views_share_engine_memory_and_output_is_read_only():
    net = nc.Network(0)
    r = net.add_region("r", 16)
    out = r.output
    r.set_output(np.ones(16, dtype=np.float32))
    assert np.all(out == 1.0)  # the old view sees the new state: no copy was made
    with pytest.raises(ValueError):
        out[0] = -1.0
    r.drive(np.full(16, -2.0, np.float32))
    assert np.all(r.input == -2.0)
    r.cycle()
    assert np.all(out == -1.0)


def test_same_seed_same_patterns():
    p1 = nc.Network(42).add_region("r", 64)
    a = nc.Network(42)
    b = nc.Network(42)
    c = nc.Network(43)
    for net in (a, b, c):
        net.add_region("r", 256)
    assert np.array_equal(a.pattern("r"), b.pattern("r"))
    assert not np.array_equal(a.pattern("r"), c.pattern("r"))
    assert p1.size == 64


def build_printer(words: list[str], symbolic: bool = False) -> nc.Network:
    """A controller that prints `words` in order and halts, built by flashing symbols."""
    net = nc.Network(9, symbolic=symbolic)
    ctrl = net.add_region("ctrl", 64, code="hadamard")
    net.add_region("lex", 128)
    net.add_region("gates", 16)
    for w in words:
        net.add_symbol("lex", w)
    net.add_connection("ctrl_next", "ctrl", "ctrl")
    net.add_connection("readout", "ctrl", "gates")
    net.add_gate("advance", "activate", connection="ctrl_next", always_open=True)
    for w in words:
        net.add_gate(f"say_{w}", "bias", region="lex", symbol=w)
    net.add_gate("print", "print", region="lex")
    net.add_gate("halt", "halt")
    program = [g for w in words for g in ([f"say_{w}"], ["print"])] + [["halt"]]
    states = [f"s{i}" for i in range(len(program) + 1)]
    for s in states:
        net.add_symbol("ctrl", s)
    for i, open_gates in enumerate(program):
        pattern = -np.ones(16, dtype=np.float32)
        for name in open_gates:
            pattern[net.gates.index(name)] = 1.0
        net.add_symbol("gates", f"G{i}", pattern)
    net.flash_symbols("ctrl_next", states[:-1], states[1:])
    net.flash_symbols("readout", states[:-1], [f"G{i}" for i in range(len(program))])
    net.set_controller("gates", ["readout"])
    ctrl.set_symbol("s0")
    return net


@pytest.mark.parametrize("symbolic", [False, True])
def test_gate_loop_runs_inside_run_and_prints(symbolic):
    words = ["open", "the", "drawer"]
    net = build_printer(words, symbolic)
    res = net.run(1000)
    assert res["reason"] == "halted"
    assert res["steps"] == 2 * len(words) + 1
    assert [sym for _, sym, _ in res["outputs"]] == words
    assert all(sim > 0.99 for _, _, sim in res["outputs"])
    stats = net.stats()
    assert stats["gates"]["print"] == len(words)
    assert stats["gates"]["advance"] == res["steps"]
    assert stats["time"] == res["steps"]


def test_symbolic_tables_emulate_the_linear_maps():
    net = nc.Network(0, symbolic=True)
    for r in ("a", "b", "t"):
        net.add_region(r, 64)
        for s in ("x", "y", "z"):
            net.add_symbol(r, s)
    ctx = net.add_region("ctx", 64, activation="heaviside")
    net.add_symbol("ctx", "car")
    net.add_connection("ab_t", ["a", "b"], "t")
    # (x, x) -> y; (x, absent) -> z: a second source the connection never saw adds nothing.
    net.flash_symbols("ab_t", [("x", "x"), ("x", None)], ["y", "z"])
    a, b, t = net.region("a"), net.region("b"), net.region("t")
    for bval, expected in (("x", "y"), ("z", "z")):
        a.set_symbol("x")
        b.set_symbol(bval)
        net.activate("ab_t")
        net.cycle()
        assert t.symbol == expected
    a.set_symbol("y")  # never learned as a first source: nothing explains it
    net.activate("ab_t")
    net.cycle()
    assert t.symbol == "?"
    # Contexts are part of the key.
    net.add_connection("aa", "a", "a")
    net.flash_symbols("aa", ["x"], ["z"], context_region="ctx", contexts="car")
    a.set_symbol("x")
    ctx.set_symbol("car")
    net.activate("aa", src_context="ctx")
    net.cycle()
    assert a.symbol == "z"
    a.set_symbol("x")
    net.activate("aa")
    net.cycle()
    assert a.symbol == "?"


def test_symbolic_mode_refuses_what_it_cannot_emulate():
    net = nc.Network(0, symbolic=True)
    for r in ("a", "b", "c"):
        net.add_region(r, 16)
        net.add_symbol(r, "x")
    net.add_connection("ac", "a", "c")
    net.add_connection("bc", "b", "c")
    net.flash_symbols("ac", ["x"], ["x"])
    net.add_symbol("b", "y")
    net.add_symbol("c", "y")
    net.flash_symbols("bc", ["x"], ["y"])
    net.region("a").set_symbol("x")
    net.region("b").set_symbol("x")
    net.activate("ac")
    with pytest.raises(nc.EngineError, match="two different inputs"):
        net.activate("bc")
    with pytest.raises(ValueError, match="store-erase"):
        net.add_connection("h", "a", "b", rule="hebbian")


def test_read_gate_consumes_inputs_and_stops_when_they_run_out():
    net = nc.Network(1)
    net.add_region("lex", 64)
    for s in ("a", "b"):
        net.add_symbol("lex", s)
    net.add_gate("read", "read", region="lex", always_open=True)
    net.add_gate("print", "print", region="lex", always_open=True)
    res = net.run(100, ["b", "a", "b"])
    assert res["reason"] == "input_exhausted"
    assert [s for _, s, _ in res["outputs"]] == ["b", "a", "b"]
    assert res["inputs_used"] == 3
    with pytest.raises(KeyError, match="'zz'"):
        net.run(10, ["zz"])


def test_events_record_learning_and_retrieval_times():
    net, mem = memory(512, seed=3)
    net.add_gate("noise", "noise", region="mem")
    net.add_gate("learn", "learn", connection="auto")
    net.add_gate("converge", "converge", connection="auto")
    net.step(["noise"])  # t=0: a fresh pattern appears
    net.step(["learn"])  # t=1: stored as an attractor
    p = mem.output.copy()
    mem.set_output(flip(p, 0.1, np.random.default_rng(0)))
    net.step(["converge"])  # t=2: retrieved
    ev = net.events()
    assert list(ev["t"]) == [1, 2]
    assert list(ev["kind"]) == [0, 1]
    assert list(ev["pattern"]) == [0, 0]
    assert ev["detail"][0] == 1  # new pattern
    assert np.array_equal(mem.output, p)


def test_compare_connection_tests_equality_with_last_stored():
    net = nc.Network(2)
    net.add_region("lex", 256)
    net.add_region("cmp", 64)
    for s in ("x", "y"):
        net.add_symbol("lex", s)
    for s in ("true", "false"):
        net.add_symbol("cmp", s)
    net.add_connection("same", "lex", "cmp", kind="compare")
    lex, cmp_ = net.region("lex"), net.region("cmp")
    lex.set_output(lex.encode("x"))
    net.learn("same")
    for probe, expected in (("x", "true"), ("y", "false")):
        lex.set_output(lex.encode(probe))
        net.activate("same")
        cmp_.cycle()
        assert cmp_.decode_output()[0] == expected


@pytest.mark.parametrize(
    "call, exc, text",
    [
        (lambda n: n.region("nope"), KeyError, "unknown region 'nope'"),
        (lambda n: n.add_connection("c", "nope", "a"), KeyError, "nope"),
        (lambda n: n.region("a").set_output(np.ones(3, np.float32)), ValueError, "size 3"),
        (lambda n: n.region("a").encode("missing"), KeyError, "missing"),
        (lambda n: n.region("a").set_output(np.full(8, np.nan, np.float32)), ValueError, "NaN"),
        (lambda n: n.region("a").set_output(np.full(8, 0.5, np.float32)), ValueError, "0.5"),
        (lambda n: n.add_region("z", 0), ValueError, "at least one unit"),
        (lambda n: n.add_region("a", 4), ValueError, "already exists"),
        (lambda n: n.add_region("q", 4, activation="relu"), ValueError, "activation 'relu'"),
        (
            lambda n: n.add_connection("c", "a", "a", kind="auto", rule="oja"),
            ValueError,
            "rule 'oja'",
        ),
        (
            lambda n: n.flash("ab", np.ones((2, 8), np.float32), np.ones((3, 8), np.float32)),
            ValueError,
            "number of target patterns",
        ),
        (
            lambda n: n.flash("ab", np.ones(8, np.float32), np.ones(8, np.float32)),
            ValueError,
            "2-D",
        ),
        (
            lambda n: n.add_gate("g", "converge", connection="ab"),
            ValueError,
            "not auto-associative",
        ),
        (
            lambda n: n.add_gate("g", "activate", connection="ab", src_context="b"),
            ValueError,
            "heaviside",
        ),
        (lambda n: n.step(["no_such_gate"]), KeyError, "no_such_gate"),
        (lambda n: n.learn("ab"), ValueError, None),
        (
            lambda n: n.add_region("h", 8, code="hadamard", activation="heaviside"),
            ValueError,
            "Hadamard",
        ),
    ],
)
def test_errors_raise_clear_python_exceptions(call, exc, text):
    net = nc.Network(0)
    net.add_region("a", 8)
    net.add_region("b", 8)
    net.add_region("z8", 8, activation="heaviside")
    net.add_connection("ab", "a", "b")
    if text is None:
        # Learning from an all-zero source is refused, not silently ignored.
        net.region("a").set_output(np.ones(8, np.float32))
        net.add_connection("ctxab", "z8", "b")
        with pytest.raises(exc, match="all-zero"):
            net.learn("ctxab")
        return
    with pytest.raises(exc, match=text):
        call(net)
    assert isinstance(nc.UnknownNameError("x"), KeyError)
    assert issubclass(nc.ShapeError, ValueError)


@pytest.mark.parametrize("symbolic", [False, True])
def test_copy_moves_a_pattern_and_two_region_compare_matches(symbolic):
    net = nc.Network(1, symbolic=symbolic)
    a = net.add_region("a", 256)
    b = net.add_region("b", 256)
    cmp_ = net.add_region("cmp", 64)
    rng = np.random.default_rng(0)
    for s in ("x", "y"):
        pattern = rng.choice([-1.0, 1.0], 256).astype(np.float32)
        net.add_symbol("a", s, pattern)  # one pattern space for both registers
        net.add_symbol("b", s, pattern)
    for s in ("true", "false"):
        net.add_symbol("cmp", s)
    net.add_connection("a_to_b", "a", "b", kind="copy")
    net.add_connection("same", ["a", "b"], "cmp", kind="compare")
    a.set_symbol("x")
    b.set_symbol("y")
    net.activate("same")
    net.cycle()
    assert cmp_.symbol == "false"
    net.activate("a_to_b")
    net.cycle()
    assert b.symbol == "x"
    net.activate("same")
    net.cycle()
    assert cmp_.symbol == "true"
    with pytest.raises(ValueError, match="does not learn"):
        net.learn("a_to_b")
    with pytest.raises(ValueError, match="same size"):
        net.add_region("c", 8)
        net.add_connection("bad", "a", "c", kind="copy")
