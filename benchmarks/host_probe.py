"""Which timed parts ran while this core was slow: a probe between them.

    tick()                      between timed parts: probe if PROBE_EVERY_S have passed
    around(spans) -> [seconds]  each span's probe: the slower of those just before and after
    clean(probes, nominal)      which probes say the core ran at its nominal speed
    fastest_clean(...)          each part at its fastest clean run of all runs
    clean_draws(...)            each part's expected fastest clean run of one drawn a round

This host's cores are slowed one at a time, by 1.6-2.1x, for spells of seconds to
minutes, and every workload with them. On 2026-12-24, in a noisy hour, a fixed Python
loop ran at 2.1x its best on one core for 74% of 90 s and on the other for 30%, the two
cores' spells uncorrelated (0.10); and on one core the same 10-action run on the
network and on the emulator, a matrix product, a Python loop and a memory gather
slowed and sped up together (the logs of their times correlated at 0.82-0.96). An
hour later, quiet, each core was slow 4-5% of the time, by 1.9x, the cores again
uncorrelated (0.04), the workloads' logs correlated at 0.52-0.86
(benchmarks/host_drift.py, which measures both; benchmarks/results/host-drift.md).
Against a 10% bound, a run of 1,000 actions timed in a spell and one of 10 timed
outside it measure the host. Taking each part of a run at its fastest of several
rounds undoes spells of seconds; it cannot undo one that lasts as long as the rounds.

So a measurement notes how fast its core was: every PROBE_EVERY_S it runs a fixed,
short loop (`probe`, about 0.3 ms, outside the timed parts) and keeps its time. A timed
part is *clean* if the probes on both sides of it ran within CLEAN of the probe's
nominal time (the fastest mode of the probes: in a spell the probe runs 1.6-2.1x
slower, so the two modes are far apart). A clean part is timed at the core's nominal
speed; a part is judged at its clean runs (`fastest_clean`, `clean_draws`).

The probe does not look at the timed parts' own times, so it cannot select a part for
being fast; and it only ever drops runs, so a part is judged on fewer runs, never on a
time it did not take.

The fastest of n runs is lower the larger n is, and a short length gets many more runs
than a long one (its runs are repeated until they can be timed): 50 a round against 1.
So the fastest of all runs favours the short lengths by the host's jitter, which in
the emulator's online runs was most of the growth with length they showed. `clean_draws`
judges every length on the same draws: one run from each round, the fastest of them,
its expectation over the runs each round has (exact, not sampled), which for a length
with one run a round is the fastest of its rounds, as before.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Sequence

PROBE_EVERY_S = 0.05  # seconds between probes: spells last seconds, a probe 0.3 ms
CLEAN = 1.3  # a probe within this of the nominal time ran at the nominal speed
PROBE_LOOP = 8000  # the probe's iterations (about 0.3 ms on this host)


def probe() -> float:
    """The seconds of a fixed integer loop in the interpreter, the faster of two runs
    (the first after a timed part may find its code out of the caches)."""
    best = math.inf
    for _ in range(2):
        t0 = time.perf_counter()
        s = 0
        for i in range(PROBE_LOOP):
            s += i * i
        best = min(best, time.perf_counter() - t0)
    return best


class Probes:
    """A process's probes: (time, seconds) in time order."""

    def __init__(self) -> None:
        self.samples: list[tuple[float, float]] = []
        self._last = -math.inf

    def take(self) -> None:
        t = time.perf_counter()
        self.samples.append((t, probe()))
        self._last = t

    def tick(self) -> None:
        if time.perf_counter() - self._last >= PROBE_EVERY_S:
            self.take()

    def around(self, spans: Sequence[tuple[float, float]]) -> list[float]:
        """Each span's (start, end) probe: the slower of the last probe before it starts
        and the first after it ends (inf where either is missing)."""
        times = [t for t, _ in self.samples]
        out = []
        for a, b in spans:
            i = bisect.bisect_right(times, a) - 1
            j = bisect.bisect_left(times, b)
            if i < 0 or j >= len(times):
                out.append(math.inf)
            else:
                out.append(max(self.samples[i][1], self.samples[j][1]))
        return out

    def nominal(self) -> float:
        """The fastest probe here (inf if none)."""
        return min((v for _, v in self.samples), default=math.inf)


_probes = Probes()


def current() -> Probes:
    """This process's probes."""
    return _probes


def reset() -> Probes:
    """Forget this process's probes (a new measurement); the fresh Probes."""
    global _probes
    _probes = Probes()
    return _probes


def tick() -> None:
    """Probe if PROBE_EVERY_S have passed since the last probe."""
    _probes.tick()


def take() -> None:
    """Probe now."""
    _probes.take()


def nominal(values: Sequence[float], quantile: float = 0.1) -> float:
    """The probe's nominal time among `values` (e.g. every measurement's fastest probe):
    its `quantile`, the fast mode; inf if there are none."""
    vals = sorted(v for v in values if math.isfinite(v))
    if not vals:
        return math.inf
    return vals[min(len(vals) - 1, int(quantile * len(vals)))]


def clean(probes: Sequence[float], nominal_s: float) -> list[bool]:
    """Which probes (each a part's, `Probes.around`) ran at the nominal speed."""
    return [p <= CLEAN * nominal_s for p in probes]


def fastest_clean(
    times: Sequence[Sequence[float]], probes: Sequence[Sequence[float]], nominal_s: float
) -> tuple[list[float], int]:
    """Runs of the same parts (times[run][part], their probes alike) -> each part at its
    fastest clean run, and how many parts had none (those at their fastest run)."""
    flags = [clean(ps, nominal_s) for ps in probes]
    out, unconfirmed = [], 0
    for k in range(len(times[0])):
        ok = [run[k] for run, f in zip(times, flags) if f[k]]
        if not ok:
            unconfirmed += 1
            ok = [run[k] for run in times]
        out.append(min(ok))
    return out, unconfirmed


def expected_fastest_draw(rounds: Sequence[Sequence[float]]) -> float:
    """The expected fastest of one value drawn at random from each round (inf if every
    round is empty; empty rounds are left out). Exact: going up the values, the chance
    that every draw is above is the product of each round's share above."""
    rounds = [r for r in rounds if r]
    if not rounds:
        return math.inf
    above = [len(r) for r in rounds]
    survive, expected = 1.0, 0.0
    for v, i in sorted((v, i) for i, r in enumerate(rounds) for v in r):
        after = survive * (above[i] - 1) / above[i]
        expected += v * (survive - after)
        survive, above[i] = after, above[i] - 1
        if survive == 0.0:
            break
    return expected


def clean_draws(
    times: Sequence[Sequence[float]],
    probes: Sequence[Sequence[float]],
    rounds: Sequence[int],
    nominal_s: float,
) -> tuple[list[float], int]:
    """Runs of the same parts (times[run][part], their probes alike, rounds[run] the
    round each ran in) -> each part's expected fastest of one clean run drawn from each
    round that has one (expected_fastest_draw), and how many parts no round ran clean
    (those drawn from all the runs)."""
    flags = [clean(ps, nominal_s) for ps in probes]
    ids = sorted(set(rounds))
    out, unconfirmed = [], 0
    for k in range(len(times[0])):
        per = [[t[k] for t, f, r in zip(times, flags, rounds) if r == i and f[k]] for i in ids]
        if not any(per):
            unconfirmed += 1
            per = [[t[k] for t, r in zip(times, rounds) if r == i] for i in ids]
        out.append(expected_fastest_draw(per))
    return out, unconfirmed
