"""Sleep-set reduction vs the full explicit search, side by side in one run (docs/results.md).

    python benchmarks/por.py [--repeat 3] [--budget 30] [--only catalogue|xenonite|rate|why]

1. catalogue: every entry at its own depth, all seven safety properties: states,
   transitions applied, median seconds of `--repeat` runs (full and reduced interleaved) of
   the search alone and with the verdicts (claims, replay, the z3 certificate when the
   states are exhausted), and the verdicts, which must be equal (status and depth) or the
   run stops.
2. xenonite: 1 × 1, 2 × 1 and 2 × 2 to a fixed depth, the same measures, and the length of
   every counterexample (the shortest: its BFS depth; "steps per mission" to the violation).
3. rate: depth reached per minute: Xenonite 2 × 2 and 3 × 1 explored under a time budget of
   `--budget` seconds each, the median of the levels completed, scaled to a minute.
4. why: per reached state of Xenonite 2 × 1 and 2 × 2, seconds listing the enabled steps vs
   applying them, how many pairs of steps of two agents `independent` accepts, and how many
   agent steps change what a state claim reads (the visibility an ample set must respect).
Ratios are reduced / full (below 1: the reduction is cheaper).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time

from promisecheck.proofs.explicit import explore, verdicts_of
from promisecheck.proofs.verdict import VIOLATED
from promisecheck.properties.claims import PROPERTIES
from promisecheck.scenarios.catalogue import CATALOGUE
from promisecheck.scenarios.xenonite import xenonite

XENONITE = ((1, 1, 40), (2, 1, 25), (2, 2, 16))
RATE = ((2, 2), (3, 1))


def _run(scn, depth: int, reduction: str):
    """(seconds of the search, seconds with the verdicts, exploration, verdicts)."""
    t0 = time.perf_counter()
    exp = explore(scn, depth, reduction=reduction)
    t1 = time.perf_counter()
    verdicts = verdicts_of(exp, PROPERTIES)
    return t1 - t0, time.perf_counter() - t0, exp, verdicts


def _side_by_side(name: str, scn, depth: int, repeat: int) -> dict:
    secs: dict[str, list[float]] = {"none": [], "sleep": []}
    search: dict[str, list[float]] = {"none": [], "sleep": []}
    got: dict[str, tuple] = {}
    for _ in range(repeat):
        for red in ("none", "sleep"):
            s0, s, exp, verdicts = _run(scn, depth, red)
            search[red].append(s0)
            secs[red].append(s)
            got[red] = (exp, verdicts)
    (fe, fv), (re, rv) = got["none"], got["sleep"]
    same = [(a.status, a.depth) == (b.status, b.depth) for a, b in zip(fv, rv)]
    if not all(same) or fe.counts != re.counts:
        sys.exit(f"{name}: the reduced search disagrees with the full one")
    cex = {v.property: len(v.trace.steps) for v in fv if v.status == VIOLATED}
    cex_r = {v.property: len(v.trace.steps) for v in rv if v.status == VIOLATED}
    row = {"name": name, "depth": depth, "states": fe.counts[-1],
           "trans_full": fe.transitions, "trans_sleep": re.transitions,
           "s_full": statistics.median(secs["none"]), "s_sleep": statistics.median(secs["sleep"]),
           "search_full": statistics.median(search["none"]),
           "search_sleep": statistics.median(search["sleep"]),
           "cex_full": cex, "cex_sleep": cex_r}
    print(f"| {name} | {depth} | {row['states']} | {row['trans_full']} | {row['trans_sleep']} | "
          f"{row['trans_sleep'] / max(1, row['trans_full']):.2f} | {row['search_full']:.3f} | "
          f"{row['search_sleep']:.3f} | {row['search_sleep'] / max(1e-9, row['search_full']):.2f} | "
          f"{row['s_full']:.3f} | "
          f"{row['s_sleep']:.3f} | {row['s_sleep'] / max(1e-9, row['s_full']):.2f} | "
          f"{_cex_text(cex)} | {_cex_text(cex_r)} |", flush=True)
    return row


def _cex_text(cex: dict[str, int]) -> str:
    return ", ".join(f"{p} {n}" for p, n in cex.items()) or "–"


HEADER = ("| scenario | depth | states (both) | transitions full | transitions sleep | ratio | "
          "search s full | search s sleep | ratio | with verdicts s full | s sleep | ratio | "
          "counterexample steps full | counterexample steps sleep |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def catalogue(repeat: int) -> list[dict]:
    print(HEADER)
    return [_side_by_side(e.name, e.scenario(), e.depth, repeat) for e in CATALOGUE]


def xenonite_sizes(repeat: int) -> list[dict]:
    print(HEADER)
    return [_side_by_side(f"xenonite {r} × {c}", xenonite(robots=r, containers=c), d, repeat)
            for r, c, d in XENONITE]


def rate(repeat: int, budget: float) -> list[dict]:
    print("| scenario | budget s | depth full | depth sleep | depth/min full | depth/min sleep | "
          "ratio | states full | states sleep |\n|---|---|---|---|---|---|---|---|---|")
    rows = []
    for r, c in RATE:
        scn = xenonite(robots=r, containers=c)
        reached: dict[str, list[int]] = {"none": [], "sleep": []}
        states: dict[str, list[int]] = {"none": [], "sleep": []}
        for _ in range(repeat):
            for red in ("none", "sleep"):
                exp = explore(scn, 400, budget=budget, max_states=10_000_000, reduction=red)
                reached[red].append(exp.reached)
                states[red].append(exp.counts[-1])
        f, s = statistics.median(reached["none"]), statistics.median(reached["sleep"])
        row = {"name": f"xenonite {r} × {c}", "full": f, "sleep": s}
        print(f"| xenonite {r} × {c} | {budget:g} | {f:g} | {s:g} | {f * 60 / budget:.1f} | "
              f"{s * 60 / budget:.1f} | {s / max(1, f):.2f} | {statistics.median(states['none']):g} | "
              f"{statistics.median(states['sleep']):g} |", flush=True)
        rows.append(row)
    return rows


def why(sizes=((2, 1, 25), (2, 2, 16))) -> None:
    """Where the time goes and how much commutes: per reached state, listing the enabled steps
    vs applying them (seconds over all states, one pass), and the pairs of enabled steps of
    two agents that `independent` accepts."""
    from collections import Counter

    from promisecheck.model.executive import apply_step, enabled_steps
    from promisecheck.model.independence import independent
    print("| scenario | states | with steps of ≥ 2 agents | pairs of 2 agents | independent | "
          "s listing enabled steps | s applying them | most frequent dependent pairs |\n"
          "|---|---|---|---|---|---|---|---|")
    for r, c, d in sizes:
        scn = xenonite(robots=r, containers=c)
        states = list(explore(scn, d).graph.nodes)
        t_list = t_apply = 0.0
        multi = pairs = indep = 0
        dep: Counter = Counter()
        for s in states:
            t0 = time.perf_counter()
            steps = enabled_steps(scn, s)
            t1 = time.perf_counter()
            for st in steps:
                apply_step(scn, s, st)
            t_list, t_apply = t_list + t1 - t0, t_apply + time.perf_counter() - t1
            agents = {st.agent for st in steps if st.agent is not None}
            multi += len(agents) > 1
            for i, x in enumerate(steps):
                for y in steps[i + 1:]:
                    if None in (x.agent, y.agent) or x.agent == y.agent:
                        continue
                    pairs += 1
                    if independent(scn, s, x, y):
                        indep += 1
                    else:
                        dep["/".join(sorted((x.name, y.name)))] += 1
        top = ", ".join(f"{k} {v}" for k, v in dep.most_common(4))
        print(f"| xenonite {r} × {c} (depth {d}) | {len(states)} | {multi} | {pairs} | {indep} | "
              f"{t_list:.2f} | {t_apply:.2f} | {top} |", flush=True)


def _claim_view(s) -> tuple:
    """What the state claims but deadlock_freedom read (properties/claims.py): goals' identity,
    mode, from-goals, required and acquired sets (promise_graph_acyclic,
    resources_held_exclusively), running flag, plan position and waiting time, phases,
    orphans, locks and the shared facts (timeout_soundness)."""
    goals = tuple(None if ag.goal is None else
                  (ag.goal.slot, ag.goal.formulated_at, ag.goal.mode, ag.goal.from_goals,
                   ag.goal.required, ag.goal.acquired, ag.goal.running, ag.goal.pos,
                   ag.goal.waiting_since) for ag in s.agents)
    return goals, tuple(ag.phase for ag in s.agents), tuple(ag.orphans for ag in s.agents), \
        s.locks, s.shared_facts, tuple(ag.local_facts for ag in s.agents)


def visibility(sizes=((2, 1, 25), (2, 2, 16))) -> None:
    """How much an ample set could keep (C2 alone, before C1 and the cycle proviso): agent
    steps within a second that change what a state claim reads, and the states with steps of
    two agents in which some agent's enabled steps all leave it unchanged."""
    from promisecheck.model.executive import apply_step, enabled_steps
    print("| scenario | agent steps | visible to a state claim | states with steps of ≥ 2 agents | "
          "of them with an agent whose steps are all invisible |\n|---|---|---|---|---|")
    for r, c, d in sizes:
        scn = xenonite(robots=r, containers=c)
        steps_n = visible = multi = candidate = 0
        for s in explore(scn, d).graph.nodes:
            by_agent: dict[int, list[bool]] = {}
            for st in enabled_steps(scn, s):
                if st.agent is None:
                    continue
                seen = _claim_view(apply_step(scn, s, st)) != _claim_view(s)
                by_agent.setdefault(st.agent, []).append(seen)
                steps_n, visible = steps_n + 1, visible + seen
            if len(by_agent) > 1:
                multi += 1
                candidate += any(not any(v) for v in by_agent.values())
        print(f"| xenonite {r} × {c} (depth {d}) | {steps_n} | {visible} | {multi} | {candidate} |",
              flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--budget", type=float, default=30.0)
    ap.add_argument("--only", choices=("catalogue", "xenonite", "rate", "why"), default=None)
    args = ap.parse_args()
    started = time.perf_counter()
    if args.only in (None, "catalogue"):
        rows = catalogue(args.repeat)
        print(f"\ncatalogue totals: transitions ratio "
              f"{sum(r['trans_sleep'] for r in rows) / sum(r['trans_full'] for r in rows):.2f}, "
              f"search seconds ratio "
              f"{sum(r['search_sleep'] for r in rows) / sum(r['search_full'] for r in rows):.2f}, "
              f"with verdicts {sum(r['s_sleep'] for r in rows) / sum(r['s_full'] for r in rows):.2f}\n")
    if args.only in (None, "xenonite"):
        xenonite_sizes(args.repeat)
        print()
    if args.only in (None, "rate"):
        rate(args.repeat, args.budget)
        print()
    if args.only in (None, "why"):
        why()
        print()
        visibility()
    print(f"\n{time.perf_counter() - started:.0f} s in all", file=sys.stderr)


if __name__ == "__main__":
    main()
