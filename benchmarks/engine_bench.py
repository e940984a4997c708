#!/usr/bin/env python3
"""Benchmark of the attractor engine (`neuroceril_cpp`) against a dense numpy baseline.

What it measures (one run, one machine):

* activation (y = W x), one store-erase learning event (W += (t - W x) x^T / |x|^2) and
  converge (iterate sign(W x) to a fixed point from a 10%-flipped cue), for
  N = 4096, 16384, 40000 units and K = 500, 1000, 2000, 4000 stored patterns, for
  - ``auto``: an auto-associative connection (no self-connections), built with flash;
  - ``src``: a hetero connection mem->mem whose source is masked by a heaviside context
    region (lam = 0.1, 8 contexts), built with flash from the masked sources;
  - ``srctgt``: the same, with the context also restricting the target rows (each context
    then owns a block of the low-rank store); flash has no masks, so it is built by
    sequential ``net.learn`` events;
* the same operations with a dense float32 N x N numpy matrix (what the authors'
  implementation does). Dense cost does not depend on K, so the baseline is measured once
  per N (its matrix holds min(1000, N/8) flashed attractors so that converge behaves);
* time per sequential ``net.learn`` event as the store fills up to K = 4000 (what a
  running machine does) and the peak RSS of that build;
* peak RSS of every configuration in a fresh subprocess, the representation's size
  (``connection.bytes``) and the effective bandwidth of every operation (bytes of the
  representation it must read / time) against the machine's streaming read bandwidth
  measured in the same run;
* recall (exact, from 10%-flipped cues) against K/N for sequential store-erase and flash.

The verdicts are counts: the bytes each operation must read (the representation's
size: dense 4 N^2 against the low-rank store's float U and bit planes), the
representation's size against 2 GB, recall. Times are medians of repeated calls, each
configuration with the cores other processes used beside: the speed-ups they give are
context, set beside the bytes ratio that decides.

    python3 benchmarks/engine_bench.py [--quick] [--ns N ...] [--ks K ...] [--out DIR]

Writes OUT/engine_bench.md and OUT/engine_bench.png. ``--quick`` is a smoke run with
small N.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import common  # noqa: E402

NAME = "engine_bench"
NUMPY_K_MAX = 1000  # attractors in the dense baseline's matrix (its cost is K-independent)
N_CONTEXTS = 8
LAM = 0.1
FLIP = 0.10


# --------------------------------------------------------------------------- helpers


def proc_status() -> dict:
    """VmRSS / VmHWM of this process in bytes (Linux)."""
    out = {}
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(("VmRSS:", "VmHWM:")):
                    k, v = line.split(":")
                    out[k] = int(v.split()[0]) * 1024
    except OSError:
        import resource

        hwm = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        out = {"VmRSS": hwm, "VmHWM": hwm}
    return out


def random_patterns(rng: np.random.Generator, k: int, n: int) -> np.ndarray:
    """k random bipolar float32 patterns (rows), fast: one random bit per unit."""
    b = rng.integers(0, 256, (k, (n + 7) // 8), dtype=np.uint8)
    bits = np.unpackbits(b, axis=1)[:, :n]
    out = bits.astype(np.float32)
    out *= 2.0
    out -= 1.0
    return out


def flip(p: np.ndarray, frac: float, rng: np.random.Generator) -> np.ndarray:
    cue = p.copy()
    idx = rng.choice(p.size, int(frac * p.size), replace=False)
    cue[idx] *= -1
    return cue


def heaviside_patterns(rng: np.random.Generator, k: int, n: int, lam: float) -> np.ndarray:
    out = np.zeros((k, n), np.float32)
    m = max(1, int(round(lam * n)))
    for i in range(k):
        out[i, rng.choice(n, m, replace=False)] = 1.0
    return out


def timed(fn, setup=None, min_reps=3, max_reps=30, budget=1.0):
    """Runs setup() (untimed) and fn() (timed) repeatedly; returns the list of times."""
    times = []
    t_start = time.perf_counter()
    while len(times) < max_reps:
        if setup is not None:
            setup()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        if len(times) >= min_reps and time.perf_counter() - t_start > budget:
            break
    return times


def med(ts):
    return float(np.median(ts))


def lowrank_bytes_touched(n_rows: int, n_cols: int, rank: int) -> int:
    """Bytes one low-rank activation reads: float U (rows x rank) + two bit planes per term."""
    words = (n_cols + 63) // 64
    return 4 * n_rows * rank + 16 * words * rank


def blas_info() -> list:
    try:
        from threadpoolctl import threadpool_info

        return [
            {
                k: d.get(k)
                for k in (
                    "internal_api",
                    "version",
                    "num_threads",
                    "architecture",
                    "threading_layer",
                    "filepath",
                )
            }
            for d in threadpool_info()
        ]
    except ImportError:
        return [{"note": "threadpoolctl not installed (pip install threadpoolctl)"}]


def ensure_blas_threads():
    """Use OMP_NUM_THREADS cores for BLAS if it is set (a shared machine), else every core
    (OpenBLAS may default lower in some environments)."""
    try:
        from threadpoolctl import threadpool_limits

        cores = int(os.environ.get("OMP_NUM_THREADS") or os.cpu_count() or 1)
        threadpool_limits(limits=cores, user_api="blas")
    except ImportError:
        pass


# --------------------------------------------------------------------------- workers
# Each configuration runs in a fresh interpreter so that its peak RSS is its own.


def w_stream(args) -> dict:
    """Streaming read bandwidth: numpy sum over a large array, on 1 and on all cores."""
    from concurrent.futures import ThreadPoolExecutor

    ensure_blas_threads()
    nbytes = int(args.get("gib", 1.5) * 2**30)
    a = np.ones(nbytes // 4, np.float32)
    res = {"array_bytes": a.nbytes}
    best1 = min(timed(lambda: a.sum(), min_reps=5, max_reps=8, budget=0.5))
    res["sum_1thread_GBps"] = a.nbytes / best1 / 1e9
    nt = os.cpu_count() or 1
    parts = np.array_split(a, nt)
    with ThreadPoolExecutor(nt) as ex:  # numpy releases the GIL inside the reduction

        def par():
            list(ex.map(lambda p: p.sum(), parts))

        bestn = min(timed(par, min_reps=5, max_reps=8, budget=0.5))
    res[f"sum_{nt}threads_GBps"] = a.nbytes / bestn / 1e9
    # A BLAS GEMV over a matrix of the same size: the bound a dense activation can reach.
    n = int(np.sqrt(a.size))
    M = a[: n * n].reshape(n, n)
    x = np.ones(n, np.float32)
    bestg = min(timed(lambda: M @ x, min_reps=5, max_reps=8, budget=0.5))
    res["blas_gemv_GBps"] = M.nbytes / bestg / 1e9
    res["stream_GBps"] = max(
        res[f"sum_{nt}threads_GBps"], res["blas_gemv_GBps"], res["sum_1thread_GBps"]
    )
    return res


def w_check(args) -> dict:
    """The numpy baseline implements the engine's rule: same weights, same outputs."""
    import neuroceril_cpp as nc

    n, k = args["n"], args["k"]
    rng = np.random.default_rng(7)
    out = {}
    for rep in ("lowrank", "dense"):
        net = nc.Network(3)
        mem = net.add_region("mem", n)
        net.add_connection("auto", "mem", "mem", kind="auto", representation=rep)
        W = np.zeros((n, n), np.float32)
        pats = random_patterns(rng, k, n)
        for p in pats:
            mem.set_output(p)
            net.learn("auto")
            np_learn(W, p, p, zero_diag=True)
        probe = random_patterns(rng, 1, n)[0]
        mem.set_output(probe)
        y_engine = net.compute("auto")
        y_np = W @ probe
        out[rep] = {
            "max_abs_weight_diff": float(np.abs(net.connection("auto").weights() - W).max()),
            "max_abs_activation_diff": float(np.abs(y_engine - y_np).max()),
        }
    return out


def np_learn(
    W: np.ndarray,
    x: np.ndarray,
    t: np.ndarray,
    zero_diag: bool,
    method: str = "sger",
    live: np.ndarray | None = None,
) -> None:
    """Dense store-erase: W += (t - W x) x^T / |x|^2, in place.

    The rank-one update is done by one of:
      sger  - BLAS rank-one update of W^T in place (scipy; multi-threaded);
      chunk - numpy outer product into a cache-sized buffer, added row-chunk by row-chunk
              (one BLAS pool only: scipy's second OpenBLAS pool can thrash with numpy's on
              a 2-core machine, which costs ~8 ms per call at small N);
      cols  - with a masked source, only the live columns (fancy indexing in row chunks).
    The benchmark times the variants and keeps the fastest as the baseline.
    """
    u = (t - W @ x) / float(x @ x)
    n_rows, n_cols = W.shape
    if method == "sger":
        from scipy.linalg.blas import sger

        sger(1.0, x, u, a=W.T, overwrite_a=True)
    elif method == "chunk":
        step = max(1, (1 << 18) // n_cols)
        buf = np.empty((step, n_cols), np.float32)
        for r0 in range(0, n_rows, step):
            r1 = min(n_rows, r0 + step)
            b = buf[: r1 - r0]
            np.multiply(u[r0:r1, None], x[None, :], out=b)
            W[r0:r1] += b
    else:
        xl = x[live]
        step = max(1, (8 << 20) // (4 * max(1, live.size)))
        for r0 in range(0, n_rows, step):
            W[r0 : r0 + step, live] += np.outer(u[r0 : r0 + step], xl)
    if zero_diag:
        np.fill_diagonal(W, 0.0)


def np_converge(W: np.ndarray, x: np.ndarray, max_iters: int = 50):
    it = 0
    while it < max_iters:
        nxt = np.where(W @ x >= 0.0, np.float32(1.0), np.float32(-1.0))
        it += 1
        if np.array_equal(nxt, x):
            break
        x = nxt
    return x, it


def w_numpy(args) -> dict:
    """Dense float32 baseline at one N (cost independent of the number of patterns)."""
    ensure_blas_threads()
    n = args["n"]
    kb = min(NUMPY_K_MAX, n // 8)
    rng = np.random.default_rng(11)
    res = {"n": n, "k_in_matrix": kb, "base_rss": proc_status()["VmRSS"]}
    # Closed form of flash for an auto connection: W = X (X^T X)^-1 X^T, zero diagonal
    # (what net.flash stores); built with one float32 GEMM into a preallocated matrix.
    t0 = time.perf_counter()
    X = random_patterns(rng, kb, n).T.copy()  # n x kb
    G = X.T.astype(np.float64) @ X.astype(np.float64)
    A = np.linalg.solve(G, X.T.astype(np.float64)).T.astype(np.float32)  # n x kb
    W = np.empty((n, n), np.float32)
    np.matmul(A, X.T, out=W)
    np.fill_diagonal(W, 0.0)
    del A, G
    res["build_s"] = time.perf_counter() - t0
    res["matrix_bytes"] = W.nbytes
    pats = X.T[:16].copy()
    del X
    quick = args.get("quick", False)
    budget = 0.5 if quick else 2.0

    i = [0]

    def pick():
        i[0] = (i[0] + 1) % len(pats)

    # activation
    ts = timed(lambda: W @ pats[i[0]], pick, min_reps=3, max_reps=15, budget=budget)
    res["activation_s"] = med(ts)
    # converge from 10% flipped cues
    conv_t, conv_it, ok = [], [], 0
    for j in range(3 if not quick else 2):
        cue = flip(pats[j], FLIP, rng)
        t0 = time.perf_counter()
        out, it = np_converge(W, cue)
        conv_t.append(time.perf_counter() - t0)
        conv_it.append(it)
        ok += int(np.array_equal(out, pats[j]))
    res["converge_s"] = med(conv_t)
    res["converge_iters"] = float(np.mean(conv_it))
    res["converge_per_iter_s"] = float(np.sum(conv_t) / np.sum(conv_it))
    res["converge_recall"] = ok / len(conv_t)
    # learning (auto: t = x, zero diagonal)
    fresh = random_patterns(rng, 8, n)
    j = [0]
    variants = {}
    for method in ("sger", "chunk"):

        def learn_auto(method=method):
            np_learn(W, fresh[j[0] % 8], fresh[j[0] % 8], zero_diag=True, method=method)
            j[0] += 1

        variants[method] = med(timed(learn_auto, min_reps=3, max_reps=6, budget=budget))
    res["learn_variants_s"] = variants
    res["learn_variant"] = min(variants, key=variants.get)
    res["learn_s"] = variants[res["learn_variant"]]

    # context-masked source (hetero mem->mem): x * mask_src
    ctx = heaviside_patterns(rng, 2, n, LAM)
    live = np.flatnonzero(ctx[0])
    rows = np.flatnonzero(ctx[1])
    xs = pats[0] * ctx[0]
    tgt = random_patterns(rng, 1, n)[0]
    ts = timed(lambda: W @ xs, min_reps=3, max_reps=15, budget=budget)
    res["src_activation_s"] = med(ts)
    # learning with a masked source: full-width rank-one update, or only the live columns;
    # keep the fastest so the baseline is the best numpy can do with this representation.
    variants = {
        m: med(
            timed(
                lambda m=m: np_learn(W, xs, tgt, zero_diag=False, method=m, live=live),
                min_reps=3,
                max_reps=6,
                budget=budget,
            )
        )
        for m in ("sger", "chunk", "cols")
    }
    res["src_learn_variants_s"] = variants
    res["src_learn_variant"] = min(variants, key=variants.get)
    res["src_learn_s"] = variants[res["src_learn_variant"]]

    # source and target masked: only the target's rows are computed and changed
    def act_rows():
        return W[rows] @ xs

    t_rows = timed(act_rows, min_reps=3, max_reps=15, budget=budget)
    t_fullmask = timed(lambda: (W @ xs) * ctx[1], min_reps=3, max_reps=15, budget=budget)
    res["srctgt_activation_s"] = min(med(t_rows), med(t_fullmask))
    ix = np.ix_(rows, live)
    xl = xs[live]

    def learn_rows():
        u = (tgt[rows] - W[rows] @ xs) / float(xs @ xs)
        W[ix] += np.outer(u, xl)

    res["srctgt_learn_s"] = med(timed(learn_rows, min_reps=3, max_reps=6, budget=budget))
    st = proc_status()
    res["peak_rss"] = st["VmHWM"]
    res["rows_masked"] = int(rows.size)
    res["live_cols"] = int(live.size)
    return res


def w_engine(args) -> dict:
    """One (N, K, mode) configuration of the engine, built and timed in this process."""
    import neuroceril_cpp as nc

    n, k, mode, quick = args["n"], args["k"], args["mode"], args.get("quick", False)
    budget = 0.3 if quick else 1.0
    rng = np.random.default_rng(1000 * n + k)
    res = {"n": n, "k": k, "mode": mode, "base_rss": proc_status()["VmRSS"]}
    net = nc.Network(5)
    mem = net.add_region("mem", n)
    nsamp = 16
    if mode == "auto":
        net.add_connection("auto", "mem", "mem", kind="auto")
        P = random_patterns(rng, k, n)
        t0 = time.perf_counter()
        net.flash("auto", P, P)
        res["build_s"] = time.perf_counter() - t0
        res["build"] = "flash"
        samples = P[rng.choice(k, min(nsamp, k), replace=False)].copy()
        del P
        conn_name = "auto"
    else:
        ctx = net.add_region("ctx", n, activation="heaviside", lam=LAM)
        net.add_connection("next", "mem", "mem")
        C = np.stack([net.pattern("ctx") for _ in range(N_CONTEXTS)])
        S = random_patterns(rng, k, n)
        T = random_patterns(rng, k, n)
        which = np.arange(k) % N_CONTEXTS
        sel = rng.choice(k, min(nsamp, k), replace=False)
        samples = (S[sel].copy(), T[sel].copy(), which[sel].copy())
        t0 = time.perf_counter()
        if mode == "src":
            S *= C[which]  # masked sources, in place
            net.flash("next", S, T)
            res["build"] = "flash"
        else:
            for p in range(k):
                mem.set_output(S[p])
                mem.set_stash(T[p])
                ctx.set_output(C[which[p]])
                net.learn("next", src_context="ctx", tgt_context="ctx", tgt_stash=True)
            res["build"] = "sequential learn"
        res["build_s"] = time.perf_counter() - t0
        del S, T
        conn_name = "next"
    conn = net.connection(conn_name)
    res["representation"] = conn.representation
    res["rank"] = conn.rank
    res["bytes"] = conn.bytes
    st = proc_status()
    res["rss_after_build"] = st["VmRSS"]
    res["peak_rss_build"] = st["VmHWM"]

    i = [0]
    if mode == "auto":

        def set_probe():
            i[0] = (i[0] + 1) % len(samples)
            mem.set_output(samples[i[0]])

        ts = timed(lambda: net.compute("auto"), set_probe, min_reps=5, max_reps=40, budget=budget)
        res["activation_s"] = med(ts)
        # converge from 10% flipped stored patterns
        conv_t, conv_it, ok = [], [], 0
        for j in range(min(len(samples), 4 if quick else 8)):
            mem.set_output(flip(samples[j], FLIP, rng))
            t0 = time.perf_counter()
            it = net.converge("auto")
            conv_t.append(time.perf_counter() - t0)
            conv_it.append(it)
            ok += int(np.array_equal(mem.output, samples[j]))
        res["converge_s"] = med(conv_t)
        res["converge_iters"] = float(np.mean(conv_it))
        res["converge_per_iter_s"] = float(np.sum(conv_t) / np.sum(conv_it))
        res["converge_recall"] = ok / len(conv_t)
        fresh = random_patterns(rng, 10, n)

        def set_fresh():
            i[0] += 1
            mem.set_output(fresh[i[0] % len(fresh)])

        ts = timed(lambda: net.learn("auto"), set_fresh, min_reps=3, max_reps=10, budget=budget)
        res["learn_s"] = med(ts)
    else:
        S_s, T_s, w_s = samples
        tctx = "ctx" if mode == "srctgt" else None

        def set_probe():
            i[0] = (i[0] + 1) % len(S_s)
            mem.set_output(S_s[i[0]])
            ctx.set_output(C[w_s[i[0]]])

        ts = timed(
            lambda: net.compute("next", src_context="ctx", tgt_context=tctx),
            set_probe,
            min_reps=5,
            max_reps=40,
            budget=budget,
        )
        res["activation_s"] = med(ts)
        # recall of the stored (masked) association: sign of the input on the target rows
        ok = 0
        for j in range(len(S_s)):
            mem.set_output(S_s[j])
            ctx.set_output(C[w_s[j]])
            y = net.compute("next", src_context="ctx", tgt_context=tctx)
            if mode == "srctgt":
                m = C[w_s[j]] > 0
                ok += int(np.array_equal(np.where(y[m] >= 0, 1.0, -1.0), T_s[j][m]))
            else:
                ok += int(np.array_equal(np.where(y >= 0, 1.0, -1.0), T_s[j]))
        res["recall"] = ok / len(S_s)
        fresh_s, fresh_t = random_patterns(rng, 10, n), random_patterns(rng, 10, n)

        def set_fresh():
            i[0] += 1
            mem.set_output(fresh_s[i[0] % 10])
            mem.set_stash(fresh_t[i[0] % 10])
            ctx.set_output(C[i[0] % N_CONTEXTS])

        ts = timed(
            lambda: net.learn("next", src_context="ctx", tgt_context=tctx, tgt_stash=True),
            set_fresh,
            min_reps=3,
            max_reps=10,
            budget=budget,
        )
        res["learn_s"] = med(ts)
    res["peak_rss"] = proc_status()["VmHWM"]
    return res


def w_sequential(args) -> dict:
    """Fills an auto connection by sequential net.learn; per-event time at checkpoints."""
    import neuroceril_cpp as nc

    n, kmax, checkpoints = args["n"], args["kmax"], args["checkpoints"]
    rng = np.random.default_rng(n)
    net = nc.Network(2)
    mem = net.add_region("mem", n)
    net.add_connection("auto", "mem", "mem", kind="auto")
    base = proc_status()["VmRSS"]
    chunk = 256
    times = np.empty(kmax)
    t_all = time.perf_counter()
    for c0 in range(0, kmax, chunk):
        P = random_patterns(rng, min(chunk, kmax - c0), n)
        for j, p in enumerate(P):
            mem.set_output(p)
            t0 = time.perf_counter()
            net.learn("auto")
            times[c0 + j] = time.perf_counter() - t0
    total = time.perf_counter() - t_all
    conn = net.connection("auto")
    st = proc_status()
    per = {}
    for ck in checkpoints:
        if ck <= kmax:
            w = times[max(0, ck - 32) : ck]
            per[str(ck)] = float(np.median(w))
    return {
        "n": n,
        "kmax": kmax,
        "learn_s_at_k": per,
        "build_s": total,
        "representation": conn.representation,
        "rank": conn.rank,
        "bytes": conn.bytes,
        "base_rss": base,
        "rss": st["VmRSS"],
        "peak_rss": st["VmHWM"],
    }


def w_capacity(args) -> dict:
    """Exact-recall fraction from 10%-flipped cues vs K/N, sequential store-erase and flash."""
    import neuroceril_cpp as nc

    n, fracs, max_probe = args["n"], args["fracs"], args["max_probe"]
    rows = []
    for f in fracs:
        k = max(1, int(round(f * n)))
        for method in ("sequential", "flash"):
            net = nc.Network(100 + k)
            mem = net.add_region("mem", n)
            net.add_connection("auto", "mem", "mem", kind="auto")
            rng = np.random.default_rng(k)
            P = random_patterns(rng, k, n)
            if method == "flash":
                net.flash("auto", P, P)
            else:
                for p in P:
                    mem.set_output(p)
                    net.learn("auto")
            probe = rng.choice(k, min(k, max_probe), replace=False)
            exact, its, overlap = 0, [], []
            for j in probe:
                mem.set_output(flip(P[j], FLIP, rng))
                its.append(net.converge("auto"))
                out = mem.output
                exact += int(np.array_equal(out, P[j]))
                overlap.append(float(out @ P[j]) / n)
            rows.append(
                {
                    "n": n,
                    "k": k,
                    "k_over_n": k / n,
                    "method": method,
                    "recall": exact / len(probe),
                    "probes": len(probe),
                    "mean_overlap": float(np.mean(overlap)),
                    "mean_iters": float(np.mean(its)),
                    "representation": net.connection("auto").representation,
                }
            )
    return {"n": n, "rows": rows}


WORKERS = {
    "stream": w_stream,
    "check": w_check,
    "numpy": w_numpy,
    "engine": w_engine,
    "seq": w_sequential,
    "capacity": w_capacity,
}


def run_worker(kind: str, args: dict) -> dict:
    """Runs a worker in a fresh interpreter (its peak RSS its own) -> its result, with the
    cores other processes used while it ran (`other_load`: context for its times)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", kind, json.dumps(args)]
    before, t0 = common.busy(), time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    others = common.others(before, common.busy(), time.perf_counter() - t0)
    res = None
    for line in reversed(p.stdout.splitlines()):
        if line.startswith("RESULT "):
            res = json.loads(line[len("RESULT ") :])
            break
    if res is None:
        raise RuntimeError(f"worker {kind} {args} failed (rc={p.returncode}):\n{p.stderr[-3000:]}")
    res["other_load"] = others
    return res


# --------------------------------------------------------------------------- report


def gb(b):
    return b / 1e9


def fmt_t(s):
    if s is None:
        return "–"
    if s < 1e-3:
        return f"{s * 1e6:.0f} µs"
    if s < 1:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def analyse(R: dict) -> dict:
    """Derived numbers: speed-ups, bandwidth fractions, scaling exponents, targets."""
    bw = R["stream"]["stream_GBps"] * 1e9
    base = {d["n"]: d for d in R["numpy"]}
    rows = []
    for e in R["engine"]:
        n, mode = e["n"], e["mode"]
        b = base[n]
        r = dict(e)
        if e["representation"] == "dense":
            touched = 4 * n * n
        elif mode == "srctgt":
            touched = lowrank_bytes_touched(int(round(LAM * n)), n, e["rank"])
        else:
            touched = lowrank_bytes_touched(n, n, e["rank"])
        r["bytes_touched"] = touched
        # What decides: the bytes an operation must read, dense over the engine's (the
        # dense learn reads W x, then reads and writes W: three passes).
        r["fewer_bytes_activation"] = 4 * n * n / touched
        r["fewer_bytes_learn"] = 3 * 4 * n * n / touched
        r["fewer_bytes_converge"] = 4 * n * n / touched
        r["act_bw_frac"] = touched / e["activation_s"] / bw
        # learning reads the store once (the residual W x) and appends one column
        r["learn_bw_frac"] = touched / e["learn_s"] / bw
        pre = "" if mode == "auto" else mode + "_"
        r["np_activation_s"] = b[pre + "activation_s"]
        r["np_learn_s"] = b[pre + "learn_s"]
        r["speedup_activation"] = b[pre + "activation_s"] / e["activation_s"]
        r["speedup_learn"] = b[pre + "learn_s"] / e["learn_s"]
        if mode == "auto":
            r["conv_bw_frac"] = touched / e["converge_per_iter_s"] / bw
            r["np_converge_s"] = b["converge_s"]
            # dense iterations cost the same for any K; compare per iteration so that the
            # two sides' iteration counts (1-3 here) do not blur the ratio
            r["speedup_converge"] = b["converge_per_iter_s"] / e["converge_per_iter_s"]
        rows.append(r)
    for b in R["numpy"]:
        n = b["n"]
        b["act_bw_frac"] = 4 * n * n / b["activation_s"] / bw
        b["learn_bw_frac"] = 3 * 4 * n * n / b["learn_s"] / bw  # read (W x) + read/write (sger)
        b["conv_bw_frac"] = 4 * n * n / b["converge_per_iter_s"] / bw
    # scaling: fit log t = a + s log(N K) over the low-rank auto points
    lr = [r for r in rows if r["mode"] == "auto" and r["representation"] == "lowrank"]
    fits = {}
    if len(lr) >= 3:
        x = np.log([r["n"] * r["rank"] for r in lr])
        for op in ("activation_s", "learn_s", "converge_per_iter_s"):
            y = np.log([r[op] for r in lr])
            fits[op] = float(np.polyfit(x, y, 1)[0])
    nb = sorted(base)
    if len(nb) >= 2:
        fits["numpy_activation_vs_N"] = float(
            np.polyfit(np.log(nb), np.log([base[n]["activation_s"] for n in nb]), 1)[0]
        )
    return {"rows": rows, "fits": fits}


def targets(R: dict, A: dict) -> list:
    """The targets, each judged on a count (bytes read, bytes held, a fitted slope of the
    bytes); the timed speed-up stands beside the bytes ratio as context."""
    out = []
    nmax = max(d["n"] for d in R["numpy"])
    for mode, kcap in (("auto", 2000), ("src", 4000), ("srctgt", 4000)):
        sel = [r for r in A["rows"] if r["n"] == nmax and r["mode"] == mode and r["k"] <= kcap]
        for op in ("activation", "learn", "converge"):
            key, timed_key = "fewer_bytes_" + op, "speedup_" + op
            vals = [(r["k"], r[key], r.get(timed_key)) for r in sel if timed_key in r]
            if not vals:
                continue
            worst = min(vals, key=lambda kv: kv[1])
            fastest = min(v[2] for v in vals)
            out.append(
                {
                    "target": f">= 10x fewer bytes read than dense numpy, {op}, {mode}, "
                    f"N={nmax}, K<={kcap}",
                    "met": worst[1] >= 10,
                    "value": f"min {worst[1]:.1f}x (at K={worst[0]}); timed speed-up min "
                    f"{fastest:.1f}x (context)",
                }
            )
    big = [
        r
        for r in A["rows"]
        if r["n"] == nmax and r["k"] == max(x["k"] for x in A["rows"]) and r["mode"] == "auto"
    ]
    for r in big:
        out.append(
            {
                "target": f"N={nmax}, K={r['k']} region under 2 GB (connection.bytes)",
                "met": r["bytes"] < 2e9,
                "value": f"{gb(r['bytes']):.3f} GB",
            }
        )
    for s in R.get("sequential", []):
        if s["n"] == nmax:
            out.append(
                {
                    "target": f"N={nmax}, K={s['kmax']} built by sequential learning: "
                    f"peak RSS of the whole process under 2 GB",
                    "met": s["peak_rss"] < 2e9,
                    "value": f"{gb(s['peak_rss']):.3f} GB",
                }
            )
    lr = [r for r in A["rows"] if r["mode"] == "auto" and r["representation"] == "lowrank"]
    if len(lr) >= 3:
        # The store's size as the engine reports it (connection.bytes), against N x K.
        x = np.log([r["n"] * r["k"] for r in lr])
        slope = float(np.polyfit(x, np.log([r["bytes"] for r in lr]), 1)[0])
        fits = A["fits"]
        out.append(
            {
                "target": "the store (connection.bytes) grows with N x K (log-log slope ~1), "
                "not N^2",
                "met": 0.7 <= slope <= 1.3,
                "value": f"slope {slope:.2f} vs N*K; timed activation: "
                f"{fits.get('activation_s', float('nan')):.2f} vs N*rank (numpy: "
                f"{fits.get('numpy_activation_vs_N', float('nan')):.2f} vs N; context)",
            }
        )
    return out


def markdown(R: dict, A: dict, T: list) -> str:
    """The result's body: machine, the dense baseline, the engine, sequential learning,
    scaling, capacity and the targets."""
    L = []
    m = R["machine"]
    L.append("## Machine\n")
    L.append(f"- CPU: {m['cpu']} ({m['cores']} cores), Python {m['python']}, numpy {m['numpy']}")
    for b in m["blas"]:
        L.append(f"- BLAS: {b}")
    L.append(
        f"- OPENBLAS_CORETYPE={m['OPENBLAS_CORETYPE']!r}, OMP_NUM_THREADS={m['OMP_NUM_THREADS']!r}"
    )
    s = R["stream"]
    nt = m["cores"]
    L.append(
        f"- streaming read bandwidth: numpy sum {s['sum_1thread_GBps']:.1f} GB/s (1 thread), "
        f"{s.get(f'sum_{nt}threads_GBps', 0):.1f} GB/s ({nt} threads), BLAS GEMV "
        f"{s['blas_gemv_GBps']:.1f} GB/s; bound used below: **{s['stream_GBps']:.1f} GB/s**"
    )
    c = R["check"]
    L.append(
        f"- baseline = engine rule (N={R['check_n']}, {R['check_k']} sequential store-erase "
        f"events): max |W_numpy - W_engine| = {c['lowrank']['max_abs_weight_diff']:.1e} "
        f"(low-rank), {c['dense']['max_abs_weight_diff']:.1e} (dense)"
    )
    L.append(f"- engine module: `{m.get('module')}`")
    worst = max((v for _, v in R.get("contention", [])), default=0.0)
    busy = [t for t, v in R.get("contention", []) if v >= 0.15]
    L.append(
        f"- other processes' CPU use during the measurements: max {worst:.2f} cores"
        + (f"; 0.15 or more during: {', '.join(busy)}" if busy else "")
        + " (times are medians of repeated calls: context)"
    )
    L.append("")
    L.append("## Dense numpy baseline (float32 N x N, cost independent of K)\n")
    L.append(
        "| N | matrix | peak RSS | activation | learn | converge (iters) | per iter | "
        "src: act / learn | src+tgt: act / learn | BW frac act / learn |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for b in R["numpy"]:
        L.append(
            f"| {b['n']} | {gb(b['matrix_bytes']):.2f} GB | {gb(b['peak_rss']):.2f} GB | "
            f"{fmt_t(b['activation_s'])} | {fmt_t(b['learn_s'])} | {fmt_t(b['converge_s'])} "
            f"({b['converge_iters']:.1f}) | {fmt_t(b['converge_per_iter_s'])} | "
            f"{fmt_t(b['src_activation_s'])} / {fmt_t(b['src_learn_s'])} | "
            f"{fmt_t(b['srctgt_activation_s'])} / {fmt_t(b['srctgt_learn_s'])} | "
            f"{b['act_bw_frac']:.0%} / {b['learn_bw_frac']:.0%} |"
        )
    L.append("")
    L.append("## Engine (time per operation, speed-up vs the numpy baseline at the same N)\n")
    L.append(
        "`auto`: auto-associative, flash-built; `src`: hetero mem->mem, source masked by a "
        "heaviside context (lam=0.1), flash-built; `srctgt`: source and target masked, built "
        "by sequential learning. Peak RSS is the fresh process's VmHWM (includes the K x N "
        "pattern arrays and flash's temporaries); RSS after is VmRSS once the patterns are "
        "freed. BW = bytes of the representation an activation must read (float U + bit "
        "planes) / time, as a fraction of the streaming bound.\n"
    )
    L.append(
        "| mode | N | K | rep | rank | bytes | read per activation (x fewer than dense) | "
        "peak RSS | RSS after | build | activation "
        "(x np) | learn (x np) | converge: time, iters, recall (x np/iter) | BW act / learn"
        " / conv |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in A["rows"]:
        conv = "–"
        if r["mode"] == "auto":
            conv = (
                f"{fmt_t(r['converge_s'])}, {r['converge_iters']:.1f}, "
                f"{r['converge_recall']:.0%} ({r['speedup_converge']:.1f}x)"
            )
        elif "recall" in r:
            conv = f"recall {r['recall']:.0%}"
        bwc = f" / {r['conv_bw_frac']:.0%}" if "conv_bw_frac" in r else ""
        L.append(
            f"| {r['mode']} | {r['n']} | {r['k']} | {r['representation']} | {r['rank']} | "
            f"{gb(r['bytes']):.3f} GB | {r['bytes_touched'] / 1e6:,.1f} MB "
            f"({r['fewer_bytes_activation']:.1f}x) | {gb(r['peak_rss']):.2f} GB | "
            f"{gb(r['rss_after_build']):.2f} GB | {fmt_t(r['build_s'])} | "
            f"{fmt_t(r['activation_s'])} ({r['speedup_activation']:.1f}x) | "
            f"{fmt_t(r['learn_s'])} ({r['speedup_learn']:.1f}x) | {conv} | "
            f"{r['act_bw_frac']:.0%} / {r['learn_bw_frac']:.0%}{bwc} |"
        )
    L.append("")
    if R.get("sequential"):
        L.append("## Sequential learning (what a running machine does)\n")
        ks = sorted({int(k) for s in R["sequential"] for k in s["learn_s_at_k"]})
        L.append(
            "| N | "
            + " | ".join(f"learn @K={k}" for k in ks)
            + " | total build | rep | bytes | peak RSS |"
        )
        L.append("|---|" + "---|" * len(ks) + "---|---|---|---|")
        for s in R["sequential"]:
            cells = [fmt_t(s["learn_s_at_k"].get(str(k))) for k in ks]
            L.append(
                f"| {s['n']} | "
                + " | ".join(cells)
                + f" | {fmt_t(s['build_s'])} (K={s['kmax']}) | {s['representation']} | "
                f"{gb(s['bytes']):.3f} GB | {gb(s['peak_rss']):.2f} GB |"
            )
        L.append("")
    if A["fits"]:
        L.append("## Scaling\n")
        f = A["fits"]
        L.append(
            "Log-log slopes of time against N x rank over the low-rank `auto` points "
            "(1 = linear in N x K): "
            + ", ".join(
                f"{k.replace('_s', '')} {v:.2f}" for k, v in f.items() if not k.startswith("numpy")
            )
            + (
                f"; numpy activation vs N: {f['numpy_activation_vs_N']:.2f} (2 = N^2)."
                if "numpy_activation_vs_N" in f
                else "."
            )
        )
        L.append("")
    if R.get("capacity"):
        L.append("## Capacity (exact recall from 10%-flipped cues)\n")
        L.append("| N | K | K/N | sequential store-erase | flash |")
        L.append("|---|---|---|---|---|")
        for cap in R["capacity"]:
            by = {}
            for row in cap["rows"]:
                by.setdefault(row["k"], {})[row["method"]] = row
            for k in sorted(by):
                s_, f_ = by[k].get("sequential"), by[k].get("flash")
                L.append(
                    f"| {cap['n']} | {k} | {k / cap['n']:.4f} | "
                    f"{s_['recall']:.1%} (overlap {s_['mean_overlap']:.3f}) | "
                    f"{f_['recall']:.1%} (overlap {f_['mean_overlap']:.3f}) |"
                )
        L.append("")
    L.append("## Targets (judged on counts; timed figures beside as context)\n")
    L.append("| target | met | value |")
    L.append("|---|---|---|")
    for t in T:
        L.append(f"| {t['target']} | {'yes' if t['met'] else '**no**'} | {t['value']} |")
    L.append("")
    return "\n".join(L)


def plots(R: dict, A: dict) -> Any:
    """One figure: activation time against N x K (engine and dense), every operation of
    the auto connection, and (if measured) recall against load."""
    fig, axes = common.figure(18, 4.8, 1, 3)
    ax = axes[0]
    colors = {}
    for mode, marker in (("auto", "o"), ("src", "s"), ("srctgt", "^")):
        pts = sorted((r for r in A["rows"] if r["mode"] == mode), key=lambda r: (r["n"], r["k"]))
        for n in sorted({r["n"] for r in pts}):
            sub = [r for r in pts if r["n"] == n]
            (line,) = ax.loglog(
                [r["n"] * r["k"] for r in sub],
                [r["activation_s"] for r in sub],
                marker=marker,
                ls="-" if mode == "auto" else "--",
                color=colors.get(n),
                label=f"engine {mode} N={n}",
            )
            colors.setdefault(n, line.get_color())
    ks = sorted({r["k"] for r in A["rows"]})
    for b in R["numpy"]:
        n = b["n"]
        ax.loglog(
            [n * ks[0], n * ks[-1]],
            [b["activation_s"]] * 2,
            ls=":",
            lw=2,
            color=colors.get(n, "k"),
            label=f"numpy dense N={n}",
        )
    nk = np.array(sorted({r["n"] * r["k"] for r in A["rows"]}), float)
    if len(nk):
        bw = R["stream"]["stream_GBps"] * 1e9
        ax.loglog(nk, 4 * nk / bw, color="gray", lw=1, label="bandwidth bound 4 N K bytes")
    ax.set_xlabel("N x K (units x stored patterns)")
    ax.set_ylabel("time per activation (s)")
    ax.set_title("activation cost vs N x K")
    ax.legend(fontsize=6, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[1]
    for op, key in (
        ("activation", "activation_s"),
        ("learn", "learn_s"),
        ("converge/iter", "converge_per_iter_s"),
    ):
        sub = sorted((r for r in A["rows"] if r["mode"] == "auto"), key=lambda r: r["n"] * r["k"])
        ax.loglog(
            [r["n"] * r["k"] for r in sub],
            [r[key] for r in sub],
            marker="o",
            ls="",
            label=f"engine {op}",
        )
    nn = np.array([b["n"] for b in R["numpy"]], float)
    for op, key in (("activation", "activation_s"), ("learn", "learn_s")):
        ax.loglog(nn * nn, [b[key] for b in R["numpy"]], marker="x", label=f"numpy {op} (vs N²)")
    ax.set_xlabel("N x K (engine) / N² (numpy)")
    ax.set_ylabel("time per operation (s)")
    ax.set_title("auto connection: all operations")
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[2]
    if R.get("capacity"):
        for cap in R["capacity"]:
            for method, ls in (("sequential", "-"), ("flash", "--")):
                rows = sorted(
                    (r for r in cap["rows"] if r["method"] == method), key=lambda r: r["k"]
                )
                ax.plot(
                    [r["k_over_n"] for r in rows],
                    [r["recall"] for r in rows],
                    marker="o",
                    ls=ls,
                    label=f"{method}, N={cap['n']}",
                )
        ax.set_xscale("log", base=2)
        ax.set_xlabel("K / N (stored patterns per unit)")
        ax.set_ylabel("exact recall from 10%-flipped cues")
        ax.set_title("capacity: recall vs load")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    return fig


# --------------------------------------------------------------------------- main


def machine_info() -> dict:
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    ensure_blas_threads()
    try:
        import neuroceril_cpp as nc

        st = os.stat(nc.__file__)
        built = time.strftime("%Y-%m-%d %H:%M", time.localtime(st.st_mtime))
        module = f"{nc.__file__} (built {built})"
    except ImportError:
        module = None
    return {
        "module": module,
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": blas_info(),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
    }


def estimate(kind: str, a: dict) -> float:
    """Rough seconds per task, only for the progress bar's ETA."""
    if kind == "numpy":
        n = a["n"]
        return 1 + 2 * n * n * min(NUMPY_K_MAX, n // 8) / 1.2e11 + 12 * 4 * n * n / 2e10
    if kind == "engine":
        n, k = a["n"], a["k"]
        if a["mode"] == "srctgt":
            return 0.5 + 0.4 * n * k * k * 1.0e-10 + k * 1e-4
        return 1 + n * k * k * 2.0e-10 + n * k * 4e-9
    if kind == "seq":
        return 1 + 2 * a["n"] * a["kmax"] ** 2 / 2.0e10
    if kind == "capacity":
        return 1 + a["n"] ** 3 * 1.5e-9 * a["max_probe"] / 128
    return 5


def summary(R: dict, A: dict, T: list) -> str:
    """The paragraph under the picture: the counted targets, the timed context, and what
    is weak."""
    met = sum(t["met"] for t in T)
    act = [r["fewer_bytes_activation"] for r in A["rows"]]
    speed = [r["speedup_activation"] for r in A["rows"]]
    return (
        f"{met} of {len(T)} targets met, each judged on a count. An activation reads "
        f"{min(act):,.1f}x to {max(act):,.1f}x fewer bytes than the dense float32 matrix "
        f"over the configurations measured; timed, it is {min(speed):,.1f}x to "
        f"{max(speed):,.1f}x faster (medians, context). Weak: the dense baseline is numpy "
        "on this machine's BLAS (OMP_NUM_THREADS threads), not the authors' code; bytes "
        "read is the representation's size, a bound that ignores caches (a store that "
        "fits in cache reads faster than memory allows); --quick sizes are far below the "
        "paper's."
    )


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    ap = common.parser(__doc__, NAME, quick="fast smoke run with small N")
    ap.add_argument("--ns", type=int, nargs="*", help="region sizes (default 4096 16384 40000)")
    ap.add_argument(
        "--ks", type=int, nargs="*", help="stored patterns (default 500 1000 2000 4000)"
    )
    ap.add_argument("--modes", nargs="*", default=["auto", "src", "srctgt"])
    ap.add_argument("--no-sequential", action="store_true", help="skip the sequential fills")
    ap.add_argument(
        "--capacity-ns",
        type=int,
        nargs="*",
        help="region sizes of the capacity curve (default 2048; 4096 adds ~1 min)",
    )
    ap.add_argument("--no-capacity", action="store_true", help="skip the capacity curve")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        kind, payload = args.worker
        res = WORKERS[kind](json.loads(payload))
        print("RESULT " + json.dumps(res))
        return 0
    unknown = [m for m in args.modes if m not in ("auto", "src", "srctgt")]
    if unknown:
        ap.error(f"--modes: unknown {', '.join(unknown)}; expected some of auto, src, srctgt")

    ns = args.ns or ([1024, 2048] if args.quick else [4096, 16384, 40000])
    ks = args.ks or ([64, 128] if args.quick else [500, 1000, 2000, 4000])
    cap_ns = args.capacity_ns or ([512] if args.quick else [2048])
    report = common.Report(
        NAME,
        "The attractor engine against a dense numpy baseline",
        argv,
        settings=f"N {', '.join(map(str, ns))}; K {', '.join(map(str, ks))}; modes "
        f"{', '.join(args.modes)}; capacity at N {', '.join(map(str, cap_ns))}"
        + (" (--quick)" if args.quick else "")
        + ".",
    )
    fracs = (
        [1 / 32, 1 / 8, 1 / 2]
        if args.quick
        else [1 / 64, 1 / 32, 1 / 16, 3 / 32, 1 / 8, 3 / 16, 1 / 4, 3 / 8, 1 / 2]
    )
    tasks = [
        ("stream", {"gib": 0.25 if args.quick else 1.5}, "stream"),
        ("check", {"n": 256 if args.quick else 1024, "k": 32 if args.quick else 64}, "check"),
    ]
    for n in ns:
        tasks.append(("numpy", {"n": n, "quick": args.quick}, "numpy"))
    for n in ns:
        for k in ks:
            for mode in args.modes:
                tasks.append(
                    ("engine", {"n": n, "k": k, "mode": mode, "quick": args.quick}, "engine")
                )
    if not args.no_sequential:
        for n in ns:
            tasks.append(("seq", {"n": n, "kmax": max(ks), "checkpoints": ks}, "sequential"))
    if not args.no_capacity:
        for n in cap_ns:
            # past capacity a cue wanders for converge_iters (50) steps: probe fewer at 4096
            tasks.append(
                (
                    "capacity",
                    {
                        "n": n,
                        "fracs": fracs,
                        "max_probe": 64 if args.quick else (256 if n <= 2048 else 128),
                    },
                    "capacity",
                )
            )

    R = {
        "machine": machine_info(),
        "args": {k: v for k, v in vars(args).items() if k != "out"},
        "numpy": [],
        "engine": [],
        "sequential": [],
        "capacity": [],
        "contention": [],
    }
    blas = [
        (b.get("internal_api"), b.get("version"), b.get("num_threads"))
        for b in R["machine"]["blas"]
    ]
    print(
        f"engine benchmark: N={ns} K={ks} modes={args.modes}; BLAS {blas}"
        f"; OPENBLAS_CORETYPE={R['machine']['OPENBLAS_CORETYPE']!r}",
        flush=True,
    )
    total = sum(estimate(k, a) for k, a, _ in tasks)
    with common.progress(total=round(total, 1), unit="est-s") as bar:
        for kind, a, slot in tasks:
            label = (
                kind
                + " "
                + " ".join(f"{k}={v}" for k, v in a.items() if k in ("n", "k", "mode", "kmax"))
            )
            bar.set_description(label)
            res = run_worker(kind, a)
            R["contention"].append((label, res["other_load"]))
            if slot in ("stream", "check"):
                R[slot] = res
            else:
                R[slot].append(res)
            bar.update(estimate(kind, a))
    R["check_n"], R["check_k"] = tasks[1][1]["n"], tasks[1][1]["k"]
    A = analyse(R)
    T = targets(R, A)
    path = report.write(args.out, [markdown(R, A, T)], summary(R, A, T), plots(R, A))
    print(path.read_text())
    return 0 if all(t["met"] for t in T) else 1


if __name__ == "__main__":
    sys.exit(main())
