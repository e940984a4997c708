"""A short demonstration of the attractor engine: one-step memory and a gated controller.

Takes sizes and a seed; prints what it measured (recall accuracy, timings) and returns
them as a dict. It is the main job until the Table 1 battery exists.
"""

from __future__ import annotations

import time

import numpy as np
from tqdm import tqdm


def attractor_recall(n: int, k: int, seed: int, flips: float = 0.1) -> dict:
    """Store k random patterns in an n-unit region with one learning event each, then
    recall each from a cue with `flips` of its units flipped. Returns the measurements."""
    import neuroceril_cpp as nc

    net = nc.Network(seed)
    mem = net.add_region("mem", n)
    conn = net.add_connection("mem_auto", "mem", "mem", kind="auto")
    patterns = np.stack([net.pattern("mem") for _ in range(k)])
    t0 = time.perf_counter()
    for p in tqdm(patterns, desc=f"store {k} attractors (N={n})", unit="pat", leave=False):
        mem.set_output(p)
        net.learn("mem_auto")
    t_store = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    exact, iters = 0, 0
    t0 = time.perf_counter()
    for p in tqdm(patterns, desc="recall from 10% noise", unit="pat", leave=False):
        cue = p.copy()
        cue[rng.choice(n, int(flips * n), replace=False)] *= -1
        mem.set_output(cue)
        iters += net.converge("mem_auto")
        exact += bool(np.array_equal(mem.output, p))
    t_recall = time.perf_counter() - t0
    return {
        "n": n,
        "k": k,
        "exact_recall": exact / k,
        "mean_iterations": iters / k,
        "store_ms_per_pattern": 1e3 * t_store / k,
        "recall_ms_per_pattern": 1e3 * t_recall / k,
        "representation": conn.representation,
        "weight_mb": conn.bytes / 2**20,
    }


def controller_run(words: list[str], seed: int) -> dict:
    """Build a controller whose learned state sequence prints `words` and halts, and run
    it entirely inside the engine's run loop. Returns the printed symbols and step count."""
    import neuroceril_cpp as nc

    net = nc.Network(seed)
    ctrl = net.add_region("ctrl", 64, code="hadamard")
    net.add_region("lex", 256)
    net.add_region("gates", 64)
    net.add_connection("ctrl_next", "ctrl", "ctrl")
    net.add_connection("readout", "ctrl", "gates")
    net.add_gate("advance", "activate", connection="ctrl_next", always_open=True)
    for w in dict.fromkeys(words):
        net.add_symbol("lex", w)
        net.add_gate(f"say_{w}", "bias", region="lex", symbol=w)
    net.add_gate("print", "print", region="lex")
    net.add_gate("halt", "halt")
    program = [g for w in words for g in ([f"say_{w}"], ["print"])] + [["halt"]]
    states = [f"s{i}" for i in range(len(program) + 1)]
    for s in states:
        net.add_symbol("ctrl", s)
    gates = net.gates
    g = -np.ones((len(program), 64), dtype=np.float32)
    for i, open_gates in enumerate(program):
        for name in open_gates:
            g[i, gates.index(name)] = 1.0
    x = np.stack([ctrl.encode(s) for s in states[:-1]])
    net.flash("ctrl_next", x, np.stack([ctrl.encode(s) for s in states[1:]]))
    net.flash("readout", x, g)
    net.set_controller("gates", ["readout"])
    ctrl.set_output(ctrl.encode("s0"))
    res = net.run(10_000)
    return {
        "printed": [s for _, s, _ in res["outputs"]],
        "steps": res["steps"],
        "reason": res["reason"],
    }


def main(seed: int = 0) -> dict:
    """Run both demonstrations and print a short report; returns the measurements."""
    recall = attractor_recall(8192, 256, seed)
    print(
        f"attractor memory: N={recall['n']}, K={recall['k']} one-step attractors, "
        f"exact recall from 10% flips {100 * recall['exact_recall']:.1f}%, "
        f"{recall['mean_iterations']:.1f} iterations, "
        f"{recall['recall_ms_per_pattern']:.2f} ms per recall, "
        f"{recall['weight_mb']:.1f} MB ({recall['representation']})"
    )
    words = ["grasp", "the", "red", "drive", "and", "discard", "it"]
    run = controller_run(words, seed)
    print(
        f"gated controller: printed {' '.join(run['printed'])!r} in {run['steps']} timesteps "
        f"({run['reason']})"
    )
    return {"recall": recall, "controller": run}
