#!/usr/bin/env python3
"""Plan recognition on the IPC 2020 total-order HTN domains: the machine's explanation of
each competition plan against the problem's root tasks (issue #37).

Reads a fetched copy of ``panda-planner-dev/ipc2020-domains`` and of
``panda-planner-dev/ipc-2020-plans`` (git directories, read with ``git show``: nothing is
copied into the repository). Every plan under the corpus' ``plans/`` names its domain and
problem on its first two lines; for each total-order domain of the domains copy, the
shortest plans of at most ``--max-actions`` actions, distinct problems first, at most
``--max-plans`` of them, are imported (:func:`neuroceril.formats.hddl_import.import_hddl`:
the plan is checked against the domain on the way) and explained on the emulated backend
(fixed order, paper accounting). Verdicts, all counts:

* top level right: the machine's top-level intentions are the problem's root tasks as
  the plan instantiates them (those that decompose into no action left out);
* tree right: the machine's trees equal the plan's decomposition -- the corpus' plans
  hold the primitive actions only, so there is none to compare with (``-``);
* truth among minimum covers: the exhaustive baseline (:mod:`neuroceril.inference.
  baseline`) finds a minimum cover whose top level is the root tasks (its least number
  of top-level nodes is theirs, and they tile the plan); counted apart where the machine
  chose another minimum cover (ties of parsimony), and the machine's forest is checked to
  be a minimum cover (``baseline.verify``);
* timesteps and attractors per action, medians over the domain's plans.

The neural backend runs the shortest imported plan of each domain (up to
``--neural-max-actions``) and must give the emulated backend's trees. Every domain left
out is named with the importer's error for its first plan: the HDDL feature that stopped
it.

    python3 benchmarks/hddl.py [--max-plans 3] [--max-actions 120] [--domains A,B] [--out DIR]

Writes OUT/hddl.md.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import common  # noqa: E402
from neuroceril.formats.errors import FormatError  # noqa: E402
from neuroceril.formats.hddl import parse_domain, parse_plan, parse_problem  # noqa: E402
from neuroceril.formats.hddl_import import Imported, import_hddl, nullable_tasks  # noqa: E402
from neuroceril.inference import baseline  # noqa: E402
from neuroceril.inference.infer import explain, measured_sizes  # noqa: E402
from neuroceril.vm.machine import MachineError  # noqa: E402

MIRROR = Path("/work/.mirror")
DOMAINS_REPO = MIRROR / "panda-planner-dev+ipc2020-domains" / "repo"
PLANS_REPO = MIRROR / "panda-planner-dev+ipc-2020-plans" / "repo"
# The baseline's caps for one plan: past them its verdict is "undecided", not a failure.
MAX_RECORDS = 200_000


class Corpus:
    """The two fetched git directories, read blob by blob (``git cat-file``)."""

    def __init__(self, domains: Path, plans: Path) -> None:
        self.domains, self.plans = domains, plans
        for repo in (domains, plans):
            if not (repo / "HEAD").exists() and not (repo / ".git").exists():
                raise SystemExit(f"benchmarks/hddl.py: {repo}: not a git directory (fetch it)")
        self._cache: dict[tuple[Path, str], str] = {}

    def _git(self, repo: Path, *args: str, stdin: bytes | None = None) -> bytes:
        return subprocess.run(
            ["git", "--git-dir", str(repo), *args], input=stdin, capture_output=True, check=True
        ).stdout

    def names(self, repo: Path, under: str) -> list[str]:
        return self._git(repo, "ls-tree", "-r", "--name-only", "HEAD", under).decode().split()

    def show(self, repo: Path, path: str) -> str:
        key = (repo, path)
        if key not in self._cache:
            try:
                self._cache[key] = self._git(repo, "show", f"HEAD:{path}").decode("utf-8")
            except subprocess.CalledProcessError:
                self._cache[key] = ""
        return self._cache[key]

    def plan_heads(self) -> list[tuple[str, str, str, int]]:
        """(plan path, domain path, problem path, actions) of every plan under plans/,
        the paths as the plan's first two lines give them (under ipc2020-domains/)."""
        names = self.names(self.plans, "plans/")
        out = self._git(
            self.plans, "cat-file", "--batch", stdin="".join(f"HEAD:{n}\n" for n in names).encode()
        )
        rows, i = [], 0
        for n in names:
            j = out.index(b"\n", i)
            size = int(out[i:j].split()[2])
            lines = out[j + 1 : j + 1 + size].decode("utf-8", "replace").splitlines()
            i = j + 1 + size + 1
            if len(lines) >= 3 and lines[2].strip():
                rows.append((n, lines[0].strip(), lines[1].strip(), lines[2].count(";") + 1))
        return rows


def _in_domains(path: str) -> str:
    """A plan's domain or problem path, relative to the domains repository."""
    return path.split("/", 1)[1] if path.startswith("ipc2020-domains/") else path


@dataclass
class PlanResult:
    plan: str
    actions: int
    top_right: bool
    truth_minimum: bool | None  # None: the baseline's caps were passed
    machine_minimum: bool | None
    timesteps: int
    attractors: int
    namespaces: int
    trees: list[Any] = field(repr=False, default_factory=list)
    imported: Imported | None = field(repr=False, default=None)


@dataclass
class DomainResult:
    name: str
    plans: list[PlanResult] = field(default_factory=list)
    stopped: str = ""  # the importer's error for the first plan, if none imported
    failed: list[str] = field(default_factory=list)  # plans imported, the machine failed
    neural: tuple[str, int, bool, str, int] | None = None  # plan, actions, same, sized, ts


Head = tuple[str, tuple[str, ...]]  # a task's name and arguments
Binding = frozenset[tuple[str, str]]  # the problem's open root arguments (?x) so far


def _head(label: str) -> Head:
    """'t(a, ?x)' -> ('t', ('a', '?x'))."""
    name, _, rest = label.partition("(")
    args = rest.rstrip(")")
    return name, tuple(args.split(", ")) if args else ()


def _unify(root: Head, head: Head, b: Binding) -> Binding | None:
    """Does an intention's head instantiate a root task (its ?x arguments, left open by
    the problem's :htn parameters, the same value wherever they occur)? The binding
    extended, or None."""
    if root[0] != head[0] or len(root[1]) != len(head[1]):
        return None
    got = dict(b)
    for r, v in zip(root[1], head[1]):
        if r.startswith("?"):
            if got.setdefault(r, v) != v:
                return None
        elif r != v:
            return None
    return frozenset(got.items())


def _roots_tile(chart: baseline.Chart, roots: list[str], optional: set[int]) -> set[int]:
    """How many of the root tasks, in order, records of the chart that instantiate them
    may tile the plan with: every root once, but those in `optional` (a task that may
    decompose into nothing, where the plan does not say) may be left out."""
    by_start: dict[int, list[baseline.Node]] = defaultdict(list)
    for node in chart.nodes():
        by_start[node.start].append(node)
    empty: Binding = frozenset()
    reach = {(0, 0, empty)}  # (timepoint, roots used, binding)
    for k, label in enumerate(roots):
        root = _head(label)
        nxt = set()
        for t, u, b in reach:
            for node in by_start[t]:
                got = _unify(root, (node.type, tuple(map(str, node.args))), b)
                if got is not None:
                    nxt.add((node.end, u + 1, got))
        reach = nxt | (reach if k in optional else set())
    return {u for t, u, _ in reach if t == chart.n}


def _matches(top: list[Head], roots: list[str], optional: set[int]) -> bool:
    """Is `top` the root tasks in order, instantiated, some of those in `optional` left
    out?"""
    empty: Binding = frozenset()
    ways = {(0, empty)}  # (how many of top are matched, binding)
    for k, label in enumerate(roots):
        root = _head(label)
        nxt = set()
        for i, b in ways:
            got = _unify(root, top[i], b) if i < len(top) else None
            if got is not None:
                nxt.add((i + 1, got))
        ways = nxt | (ways if k in optional else set())
    return any(i == len(top) for i, _ in ways)


def run_plan(imp: Imported, plan: str, nullable: set[str]) -> PlanResult:
    """Explain one imported plan on the emulated backend and judge it with the baseline.
    Where the plan gives no decomposition, a root task of a `nullable` task may have
    decomposed into nothing: it may be missing from the explanation."""
    demo, kb, truth = imp.demo, imp.kb, imp.truth
    empty = truth["empty_root_tasks"]
    roots = [r for r in truth["root_tasks"] if r not in set(empty or [])]
    optional = (
        set()
        if empty is not None
        else {k for k, r in enumerate(roots) if r.split("(")[0] in nullable}
    )
    inf = explain(demo, kb, "emulated")
    if not inf.ok:
        raise MachineError(inf.stop_message)
    top = [(t.type, tuple(t.args)) for t in inf.trees]
    truth_min: bool | None
    machine_min: bool | None
    try:
        chart = baseline.build_chart(demo, kb, max_records=MAX_RECORDS)
        best, _, _ = baseline._tables(chart)
        truth_min = best[0] in _roots_tile(chart, roots, optional)
        result = baseline.Explanation(demo.name, len(demo.actions), best[0], [], 0, chart)
        machine_min = not baseline.verify(demo, kb, inf.trees, result=result)
    except baseline.BaselineLimitError:
        truth_min = machine_min = None
    return PlanResult(
        plan,
        len(demo.actions),
        _matches(top, roots, optional),
        truth_min,
        machine_min,
        inf.run.metrics["timesteps"],
        inf.run.metrics.get("attractors", 0),
        inf.run.metrics.get("namespaces", 0),
        inf.trees,
        imp,
    )


def _rehearsed(pr: PlanResult) -> Any:
    """The network's sizes for a plan from what its emulated run learned."""
    assert pr.imported is not None
    learned = {"attractors": pr.attractors, "namespaces": pr.namespaces}
    return measured_sizes(pr.imported.demo, pr.imported.kb, learned)


def load(corpus: Corpus, plan: str, dom: str, prob: str) -> tuple[Imported, set[str]]:
    """The plan imported, and the domain's nullable tasks."""
    d = parse_domain(corpus.show(corpus.domains, _in_domains(dom)), dom)
    p = parse_problem(corpus.show(corpus.domains, _in_domains(prob)), d, prob)
    return import_hddl(d, p, parse_plan(corpus.show(corpus.plans, plan), plan)), nullable_tasks(d)


def select(rows: list[tuple[str, str, str, int]], max_plans: int, max_actions: int) -> list[Any]:
    """The shortest plans of at most max_actions actions, a plan of each problem before
    a second of any, at most max_plans."""
    fitting = sorted((k, n, dom, prob) for n, dom, prob, k in rows if 0 < k <= max_actions)
    seen: set[str] = set()
    first = [r for r in fitting if not (r[3] in seen or seen.add(r[3]))]
    rest = [r for r in fitting if r not in first]
    return (first + rest)[:max_plans]


def main() -> int:
    p = common.parser(__doc__, "hddl")
    p.add_argument(
        "--domains-repo", type=Path, default=DOMAINS_REPO, help="ipc2020-domains git dir"
    )
    p.add_argument("--plans-repo", type=Path, default=PLANS_REPO, help="ipc-2020-plans git dir")
    p.add_argument("--max-plans", type=int, default=3, help="plans per domain (default 3)")
    p.add_argument("--max-actions", type=int, default=120, help="longest plan (default 120)")
    p.add_argument(
        "--neural-max-actions",
        type=int,
        default=60,
        help="longest plan run on the neural backend (default 60; 0: none)",
    )
    p.add_argument("--domains", default="", help="comma-separated domain names (default all)")
    args = p.parse_args()
    report = common.Report(
        "hddl", "Plan recognition on IPC 2020 total-order HTN domains", sys.argv[1:]
    )
    report.settings = (
        f"at most {args.max_plans} plans a domain, of at most {args.max_actions:,} actions "
        f"(the shortest, distinct problems first); the neural backend on the shortest imported "
        f"plan of each domain up to {args.neural_max_actions} actions; fixed order, paper "
        f"accounting; the baseline's records capped at {MAX_RECORDS:,}."
    )
    corpus = Corpus(args.domains_repo, args.plans_repo)
    domains = sorted(
        {n.split("/")[1] for n in corpus.names(corpus.domains, "total-order/") if n.count("/") >= 2}
    )
    if args.domains:
        wanted = set(common.listed(p, "--domains", args.domains))
        domains = [d for d in domains if d in wanted]
    by_domain: dict[str, list[tuple[str, str, str, int]]] = defaultdict(list)
    for row in corpus.plan_heads():
        parts = row[1].split("/")
        if len(parts) > 2 and parts[1] == "total-order":
            by_domain[parts[2]].append(row)
    results: list[DomainResult] = []
    jobs = [(d, r) for d in domains for r in select(by_domain[d], args.max_plans, args.max_actions)]
    empty = [d for d in domains if not select(by_domain[d], args.max_plans, args.max_actions)]
    res = {d: DomainResult(d) for d in domains}
    for d in empty:
        res[d].stopped = f"no plan of at most {args.max_actions:,} actions in the corpus"
    for d, (_k, plan, dom, prob) in common.progress(jobs, "plans", "plan"):
        r = res[d]
        if r.stopped:
            continue
        try:
            imp, nullable = load(corpus, plan, dom, prob)
        except FormatError as exc:
            if not r.plans:
                r.stopped = str(exc)
            continue
        try:
            r.plans.append(run_plan(imp, Path(plan).name, nullable))
        except (MachineError, FormatError) as exc:
            r.failed.append(f"{Path(plan).name}: {exc}")
    if args.neural_max_actions > 0:
        todo = [r for r in res.values() if r.plans]
        for r in common.progress(todo, "neural", "plan"):
            pr = min(r.plans, key=lambda x: (x.actions, x.plan))
            if pr.actions > args.neural_max_actions or pr.imported is None:
                continue
            sized = "the rule"
            try:
                inf = explain(pr.imported.demo, pr.imported.kb, "neural")
            except MachineError as exc:
                # The sizing rule's per-action counts are the battery's: a KB that tests
                # many more hypotheses an action outgrows them. Say so, and run the
                # network sized from what the emulated run learned.
                r.failed.append(f"{pr.plan} on the neural backend, sized by the rule: {exc}")
                sized = "the emulated run"
                try:
                    inf = explain(pr.imported.demo, pr.imported.kb, "neural", sizes=_rehearsed(pr))
                except MachineError as exc2:
                    r.failed.append(f"{pr.plan} on the neural backend, sized by its run: {exc2}")
                    continue
            if not inf.ok:
                r.failed.append(f"{pr.plan} on the neural backend: {inf.stop_message}")
                continue
            r.neural = (
                pr.plan,
                pr.actions,
                inf.trees == pr.trees,
                sized,
                inf.run.metrics["timesteps"],
            )
    results = [res[d] for d in domains]
    body = _body(results, args)
    done = [r for r in results if r.plans]
    imported = [r for r in results if r.plans or r.failed]
    right = [r for r in done if all(x.top_right for x in r.plans)]
    plans = [x for r in done for x in r.plans]
    ran = [r.neural for r in done if r.neural is not None]
    same = sum(n[2] for n in ran)
    by_run = sum(n[3] != "the rule" for n in ran)
    summary = (
        f"{len(imported)} of {len(results)} total-order domains import and the machine "
        f"explains plans of {len(done)}; on {len(right)} its top level is the root tasks on "
        f"every plan run ({sum(x.top_right for x in plans)} of {len(plans)} plans), and its "
        f"forest is a minimum cover on {sum(bool(x.machine_minimum) for x in plans)}. "
        f"The network gave the emulated backend's trees on {same} of {len(ran)} plans; the "
        f"sizing rule's namespaces were too few for {by_run} of them (KBs that test far more "
        "hypotheses an action than the battery's), which ran sized from their emulated run. "
        "Where the top level is not the root tasks, the "
        "column 'truth among minimum covers' says whether the root tasks are one of the "
        "equally parsimonious explanations (the machine keeps one of them by its tie rule). "
        "The corpus' plans hold primitive actions only, so no tree is compared; the caps "
        "keep plans short (see Settings), so nothing here measures length."
    )
    path = report.write(args.out, body, summary)
    print(path)
    return 0


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else 0.0


def _yes(xs: list[bool | None]) -> str:
    known = [x for x in xs if x is not None]
    out = f"{sum(known)}/{len(xs)}"
    return out + (f" ({len(xs) - len(known)} undecided)" if len(known) < len(xs) else "")


def _body(results: list[DomainResult], args: Any) -> list[str]:
    rows = []
    for r in results:
        if not r.plans:
            continue
        n = [x.actions for x in r.plans]
        rows.append(
            [
                r.name,
                len(r.plans),
                f"{min(n)}/{_median(n):g}/{max(n)}",
                f"{sum(x.top_right for x in r.plans)}/{len(r.plans)}",
                "-",
                _yes([x.truth_minimum for x in r.plans]),
                _yes([x.machine_minimum for x in r.plans]),
                f"{_median([x.timesteps / x.actions for x in r.plans]):,.0f}",
                f"{_median([x.attractors / x.actions for x in r.plans]):,.0f}",
                "-"
                if r.neural is None
                else (
                    f"{r.neural[1]} actions: "
                    f"{'same trees' if r.neural[2] else 'OTHER TREES'}, "
                    f"{r.neural[4] / r.neural[1]:,.0f} ts/action, sized by {r.neural[3]}"
                ),
            ]
        )
    body = [
        "## Imported domains (emulated backend; neural on one plan each)",
        "",
        *common.table(
            [
                "domain",
                "plans",
                "actions min/median/max",
                "top level right",
                "tree right",
                "truth among minimum covers",
                "machine's a minimum cover",
                "timesteps / action",
                "attractors / action",
                "neural (shortest plan)",
            ],
            rows,
            "lrrrrrrrrl",
        ),
        "",
    ]
    failed = [(r.name, f) for r in results for f in r.failed]
    if failed:
        body += [
            "Runs that stopped, each with its error (a neural run the sizing rule stopped ran "
            "again, sized from what its emulated run learned: `infer.measured_sizes`):",
            "",
        ]
        body += [f"- {d}: {f}" for d, f in failed] + [""]
    left = [r for r in results if not r.plans]
    body += [
        "## Domains left out",
        "",
        "Each with the importer's named error for its shortest plan (the feature that "
        "stopped it), or, where the plans imported, why the machine did not explain them:",
        "",
        *common.table(
            ["domain", "stopped by"],
            [[r.name, (r.failed[0] if r.failed else r.stopped) or "-"] for r in left],
            "ll",
        ),
        "",
    ]
    return body


if __name__ == "__main__":
    raise SystemExit(main())
